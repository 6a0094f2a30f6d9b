//! The frames' readout measured by the pictures: its time fitted together
//! with the offset, and the four readout directions ranked.

use super::model::{Context, Model, Param, SIGNIFICANCE, fit, jackknife_sigma, spread};
use super::observe::Observation;
use super::offset::{CONFIDENT_MARGIN, Excitation, MIN_EXCITATION, OffsetEstimate, fit_set};
use crate::schema::header::clip_metadata::ReadoutDirection;

/// The most observations the readout-direction ranking uses.
const RANKING_OBSERVATIONS: usize = 4_000;

/// The frames' readout time fitted together with the offset.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadoutEstimate {
    /// The readout time, µs.
    pub readout_us: f64,
    /// Its 1σ, µs.
    pub sigma_us: f64,
    /// What the frames declare (their median end − start), µs.
    pub declared_us: f64,
    /// The offset fitted with it, ms.
    pub offset_ms: f64,
    /// Whether the motion fixes it (σ ≤ [`OBSERVABLE_READOUT_SIGMA_US`]).
    pub observable: bool,
}

/// A readout time whose σ exceeds this is not observable, µs.
pub const OBSERVABLE_READOUT_SIGMA_US: f64 = 500.0;

impl ReadoutEstimate {
    /// Whether the measured readout differs from the declared one by more
    /// than 4σ and max(2 %, 0.1 ms).
    pub fn differs(&self) -> bool {
        let gap = (self.readout_us - self.declared_us).abs();
        self.observable
            && gap > SIGNIFICANCE * self.sigma_us
            && gap > (0.02 * self.declared_us).max(100.0)
    }
}

/// Fits the readout time and the offset together by Gauss–Newton (Cauchy
/// weights) from the declared readout and `offset`; σ the larger of the formal
/// one and the block jackknife's.
pub fn estimate_readout(
    observations: &[Observation],
    ctx: &Context<'_>,
    offset: &OffsetEstimate,
    range_ms: f64,
) -> Option<ReadoutEstimate> {
    let set = fit_set(observations, ctx.path, range_ms * 1e3 + 5e3);
    if set.len() < 3 {
        return None;
    }
    let mut declared: Vec<f64> = set.iter().map(|(o, _)| o.declared_readout_us[0]).collect();
    declared.sort_by(f64::total_cmp);
    let declared_us = declared[declared.len() / 2];
    let start = Model {
        readout_us: Some(declared_us),
        ..ctx.start(offset.offset_ms * 1e3)
    };
    let free = [Param::Offset, Param::Readout];
    let fitted = fit(&set, ctx, start, &free, 12)?;
    let readout = fitted.model.readout_us.unwrap_or(declared_us);
    let sigma_us = fitted.sigma(1).max(jackknife_sigma(&set, |rest| {
        fit(rest, ctx, fitted.model, &free, 4)
            .and_then(|f| f.model.readout_us)
            .unwrap_or(readout)
    }));
    Some(ReadoutEstimate {
        readout_us: readout,
        sigma_us,
        declared_us,
        offset_ms: fitted.model.offset_us * 1e-3,
        observable: sigma_us <= OBSERVABLE_READOUT_SIGMA_US
            && Excitation::of(&set, ctx.path).rate >= MIN_EXCITATION,
    })
}

/// One readout direction's fit.
#[derive(Debug, Clone, PartialEq)]
pub struct DirectionScore {
    /// The direction.
    pub direction: ReadoutDirection,
    /// Its robust cost with the offset and readout time fitted.
    pub cost: f64,
    /// The readout time fitted with it, µs.
    pub readout_us: f64,
}

/// The four readout directions ranked.
#[derive(Debug, Clone, PartialEq)]
pub struct DirectionRanking {
    /// Best (lowest cost) first.
    pub scores: Vec<DirectionScore>,
    /// The second's cost over the best's, in units of the best's residual variance.
    pub margin: f64,
    /// Whether the margin reaches [`CONFIDENT_MARGIN`].
    pub confident: bool,
}

/// Fits the offset and readout time for each readout direction and ranks them.
pub fn rank_directions(
    observations: &[Observation],
    ctx: &Context<'_>,
    offset: &OffsetEstimate,
    range_ms: f64,
) -> DirectionRanking {
    // A ranking needs a margin, not precision: at most RANKING_OBSERVATIONS
    // (each residual may unproject both points again, the stabilizers read
    // at the moved rows' times).
    let all = fit_set(observations, ctx.path, range_ms * 1e3 + 5e3);
    let set = spread(&all, RANKING_OBSERVATIONS);
    let declared = set
        .first()
        .map_or(8000.0, |(o, _)| o.declared_readout_us[0]);
    let mut fits: Vec<(DirectionScore, f64)> = [
        ReadoutDirection::TopToBottom,
        ReadoutDirection::BottomToTop,
        ReadoutDirection::LeftToRight,
        ReadoutDirection::RightToLeft,
    ]
    .into_iter()
    .filter_map(|direction| {
        let start = Model {
            direction: Some(direction),
            readout_us: Some(declared),
            ..ctx.start(offset.offset_ms * 1e3)
        };
        let fitted = fit(&set, ctx, start, &[Param::Offset, Param::Readout], 12)?;
        Some((
            DirectionScore {
                direction,
                cost: fitted.cost,
                readout_us: fitted.model.readout_us.unwrap_or(declared),
            },
            fitted.residual_variance,
        ))
    })
    .collect();
    fits.sort_by(|a, b| a.0.cost.total_cmp(&b.0.cost));
    let margin = match fits.as_slice() {
        [(best, s2), (second, _), ..] => (second.cost - best.cost) / s2.max(1e-12),
        _ => 0.0,
    };
    DirectionRanking {
        scores: fits.into_iter().map(|f| f.0).collect(),
        margin,
        confident: margin >= CONFIDENT_MARGIN
            && Excitation::of(&set, ctx.path).rate >= MIN_EXCITATION,
    }
}

impl DirectionRanking {
    /// The best direction when it is confidently not `declared`.
    pub fn contradicts(&self, declared: ReadoutDirection) -> Option<ReadoutDirection> {
        let best = self.scores.first()?.direction;
        (self.confident && best != declared).then_some(best)
    }
}
