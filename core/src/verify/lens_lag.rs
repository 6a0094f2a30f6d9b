//! Whether the lens data lags the pictures: during a zoom the recorded focal
//! length of frame n may be that of frame n − L. Each lag L within ±
//! [`LAGS`] frames is fitted (the offset free) and the costs ranked; with lens
//! data that never changes the lag is not observable.

use serde::Serialize;

use super::model::{Context, Model, Param, fit, spread};
use super::observe::Observation;
use super::offset::{CONFIDENT_MARGIN, OffsetEstimate, fit_set};

/// The lags tried, ± frames.
pub const LAGS: i64 = 4;
/// A recorded focal length that varies by less than this (relative) over the
/// clip leaves the lag unobservable.
pub const OBSERVABLE_FOCAL_SPREAD: f64 = 0.005;
/// The most observations the ranking uses (each residual unprojects both points again).
const LAG_OBSERVATIONS: usize = 3000;

/// One lag's fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LensLagScore {
    /// Frame n's true lens is the one recorded for frame n + `frames`: a
    /// positive lag means the lens data is written that many frames late.
    pub frames: i64,
    /// Its robust cost with the offset fitted.
    pub cost: f64,
}

/// The lens-data lags ranked.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LensLagRanking {
    /// Best (lowest cost) first; empty when not observable.
    pub scores: Vec<LensLagScore>,
    /// The recorded focal length's spread over the frames, relative.
    pub focal_spread: f64,
    /// Whether the lens data changes enough to tell.
    pub observable: bool,
    /// The second's cost over the best's, in units of the best's residual variance.
    pub margin: f64,
    /// Whether the margin reaches [`CONFIDENT_MARGIN`].
    pub confident: bool,
}

/// Ranks the lens-data lags within ±[`LAGS`] frames.
pub fn rank_lens_lags(
    observations: &[Observation],
    ctx: &Context<'_>,
    offset: &OffsetEstimate,
    range_ms: f64,
) -> LensLagRanking {
    let focal_spread = ctx.lenses.focal_spread();
    let mut ranking = LensLagRanking {
        scores: Vec::new(),
        focal_spread,
        observable: focal_spread >= OBSERVABLE_FOCAL_SPREAD,
        margin: 0.0,
        confident: false,
    };
    if !ranking.observable {
        return ranking;
    }
    let all = fit_set(observations, ctx.path, range_ms * 1e3 + 1e3);
    let set = spread(&all, LAG_OBSERVATIONS);
    let mut fits: Vec<(LensLagScore, f64)> = (-LAGS..=LAGS)
        .filter_map(|frames| {
            let start = Model {
                lens_lag: frames,
                ..ctx.start(offset.offset_ms * 1e3)
            };
            let fitted = fit(&set, ctx, start, &[Param::Offset], 4)?;
            Some((
                LensLagScore {
                    frames,
                    cost: fitted.cost,
                },
                fitted.residual_variance,
            ))
        })
        .collect();
    fits.sort_by(|a, b| a.0.cost.total_cmp(&b.0.cost));
    ranking.margin = match fits.as_slice() {
        [(best, s2), (second, _), ..] => (second.cost - best.cost) / s2.max(1e-12),
        _ => 0.0,
    };
    ranking.confident = ranking.margin >= CONFIDENT_MARGIN;
    ranking.scores = fits.into_iter().map(|f| f.0).collect();
    ranking
}
