//! The gyro fitted to the observations. For a time offset τ (the gyro's clock
//! minus the frames': a gyro τ late stamps a motion at t as t + τ) the gyro's
//! rotation between the two rows' times carries the first point's ray to where
//! the second frame should show it; the residual against the matched point is
//! weighed by the match's covariance, with a Cauchy loss (scale 3σ) so that
//! wrong matches and moving objects do not pull.
//!
//! τ is found by a grid search, then Gauss–Newton on the re-weighted squares;
//! its σ is the larger of √(s² / Σ JᵀWJ), s² the weighted residual variance
//! (so a covariance that is too small, or a model that does not fit, widens σ
//! rather than hiding), and a block jackknife over runs of frames (matches of
//! one frame pair share errors, which the first form would count as independent). When the motion cannot fix τ (a still camera) σ says so and the
//! estimate is marked not observable. Axis mappings are ranked by their best
//! cost over τ: the margin between the best and the next, in units of s², says
//! whether the ranking can be trusted.

use super::model::{
    Context, Param, SIGNIFICANCE, Weighted, cost, fit, jackknife_sigma, spread, usable,
};
use super::observe::Observation;
use crate::camera::gyro::GyroPath;

/// The most observations a fit uses.
pub const FIT_OBSERVATIONS: usize = 10_000;
/// The cost difference, in units of the residual variance, that makes a ranking
/// confident (a 5σ difference).
pub const CONFIDENT_MARGIN: f64 = 25.0;
/// An offset whose σ exceeds this is not observable, ms.
pub const OBSERVABLE_SIGMA_MS: f64 = 1.0;

/// The usable observations within ±`range_us` of offset, at most
/// [`FIT_OBSERVATIONS`] spread evenly: beyond that more matches of the same
/// frames add work, not knowledge (the jackknife σ says what they know).
pub fn fit_set<'a>(
    observations: &'a [Observation],
    path: &GyroPath,
    range_us: f64,
) -> Vec<Weighted<'a>> {
    let all = usable(observations, path, range_us);
    spread(&all, FIT_OBSERVATIONS)
}

/// A fitted time offset.
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetEstimate {
    /// The gyro's lateness, ms (positive: its samples are stamped late).
    pub offset_ms: f64,
    /// Its 1σ, ms.
    pub sigma_ms: f64,
    /// Whether the motion fixes it: σ ≤ [`OBSERVABLE_SIGMA_MS`] and no other
    /// offset fits nearly as well ([`OffsetEstimate::ambiguity_margin`] ≥
    /// [`CONFIDENT_MARGIN`]).
    pub observable: bool,
    /// How far the motion stands above the gyro's noise.
    pub excitation: Excitation,
    /// How much worse the best other valley of the cost curve (beyond 2 ms +
    /// 3σ from the estimate) fits, in units of the residual variance: a still
    /// camera or a constant pan leaves the cost flat but for the gyro's noise,
    /// whose local minima a curvature-based σ would take for knowledge.
    pub ambiguity_margin: f64,
    /// The robust cost at the estimate.
    pub cost: f64,
    /// The weighted residual variance s² (1 when the covariances are honest and the model fits).
    pub residual_variance: f64,
    /// Observations used.
    pub used: usize,
    /// The cost against the offset (ms, cost) over the searched range.
    pub curve: Vec<(f64, f64)>,
}

/// Fits the time offset within ±`range_ms`, searching on a `step_ms` grid first.
pub fn estimate_offset(
    observations: &[Observation],
    ctx: &Context<'_>,
    range_ms: f64,
    step_ms: f64,
) -> Option<OffsetEstimate> {
    fit_offset(observations, ctx, (0.0, range_ms, step_ms), true)
}

/// [`estimate_offset`] within ±`range_ms` of `center_ms` (a window of a
/// drifting clip searched around what the windows before it say).
pub fn estimate_offset_around(
    observations: &[Observation],
    ctx: &Context<'_>,
    center_ms: f64,
    range_ms: f64,
    step_ms: f64,
) -> Option<OffsetEstimate> {
    fit_offset(observations, ctx, (center_ms, range_ms, step_ms), true)
}

/// [`estimate_offset`] within ±`range_ms` of `center_ms`, on a `step_ms`
/// grid, with the jackknife σ (`jackknife`) or the formal one alone (enough
/// to rank mappings, and a tenth of the work).
pub(super) fn fit_offset(
    observations: &[Observation],
    ctx: &Context<'_>,
    (center_ms, range_ms, step_ms): (f64, f64, f64),
    jackknife: bool,
) -> Option<OffsetEstimate> {
    let range_us = range_ms * 1e3;
    let (lo_ms, hi_ms) = (center_ms - range_ms, center_ms + range_ms);
    let set = fit_set(
        observations,
        ctx.path,
        range_us + center_ms.abs() * 1e3 + 1e3,
    );
    if set.len() < 3 || !(step_ms > 0.0) || !center_ms.is_finite() {
        return None;
    }
    // The grid search on at most a few thousand observations spread evenly;
    // Gauss–Newton on all of them.
    let coarse = spread(&set, 3000);
    let scale = set.len() as f64 / coarse.len() as f64;
    let steps = (range_ms / step_ms).ceil() as i64;
    let curve: Vec<(f64, f64)> = (-steps..=steps)
        .map(|k| {
            let ms = (center_ms + k as f64 * step_ms).clamp(lo_ms, hi_ms);
            let m = ctx.start(ms * 1e3);
            (ms, cost(&coarse, ctx, &m) * scale)
        })
        .collect();
    let best = curve.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1))?;
    let fitted = fit(&set, ctx, ctx.start(best.0 * 1e3), &[Param::Offset], 8)?;
    let tau_us = fitted.model.offset_us.clamp(lo_ms * 1e3, hi_ms * 1e3);
    let formal_us = fitted.sigma(0);
    let sigma_us = if jackknife {
        formal_us.max(jackknife_sigma(&set, |rest| {
            fit(rest, ctx, fitted.model, &[Param::Offset], 4).map_or(tau_us, |f| f.model.offset_us)
        }))
    } else {
        formal_us
    };
    let sigma_ms = sigma_us * 1e-3;
    let exclusion_ms = 2.0 + 3.0 * sigma_ms;
    let elsewhere = next_valley(&curve, tau_us * 1e-3, exclusion_ms);
    let ambiguity_margin = (elsewhere - best.1) / fitted.residual_variance.max(1e-12);
    let excitation = Excitation::of(&set, ctx.path);
    Some(OffsetEstimate {
        offset_ms: tau_us * 1e-3,
        sigma_ms,
        observable: sigma_ms <= OBSERVABLE_SIGMA_MS
            && ambiguity_margin >= CONFIDENT_MARGIN
            && excitation.change >= MIN_CHANGE,
        excitation,
        ambiguity_margin,
        cost: fitted.cost,
        residual_variance: fitted.residual_variance,
        used: set.len(),
        curve,
    })
}

/// The lowest cost of `curve` in another valley than the one at `best_ms`:
/// its local minima (and ends lower than their neighbour) farther than
/// `exclusion_ms` from it. A curve that only rises away from the best has
/// no other valley: then its lower end stands for one (the flank of the
/// best's valley says how sharp it is, which its σ already tells).
fn next_valley(curve: &[(f64, f64)], best_ms: f64, exclusion_ms: f64) -> f64 {
    let far = |ms: f64| (ms - best_ms).abs() > exclusion_ms;
    let n = curve.len();
    let valleys = (0..n)
        .filter(|&i| far(curve[i].0))
        .filter(|&i| {
            let c = curve[i].1;
            (i == 0 || curve[i - 1].1 >= c) && (i + 1 == n || curve[i + 1].1 >= c)
        })
        .map(|i| curve[i].1)
        .fold(f64::INFINITY, f64::min);
    if valleys.is_finite() {
        return valleys;
    }
    match (curve.first(), curve.last()) {
        (Some(a), Some(b)) => a.1.min(b.1),
        _ => f64::INFINITY,
    }
}

impl OffsetEstimate {
    /// Whether the gyro is off by more than [`OFFSET_TOLERANCE_MS`] and 4σ.
    pub fn significant(&self) -> bool {
        self.observable
            && self.offset_ms.abs() > SIGNIFICANCE * self.sigma_ms
            && self.offset_ms.abs() > OFFSET_TOLERANCE_MS
    }
}

/// How far above its noise the gyro's signal must stand for a fit to be
/// observable (see [`Excitation`]).
pub const MIN_EXCITATION: f64 = 10.0;

/// How far above its noise the change of the gyro's rate between a match's
/// two rows must stand for the time offset to be observable: the gyro's
/// noise alone gives 1 (a still camera, a constant pan), and the offset's
/// σ and its ambiguity margin guard the rest.
pub const MIN_CHANGE: f64 = 4.0;

/// How much the motion stands above the gyro's noise over a set of matches:
/// a still camera's or a constant pan's gyro shows little but its noise,
/// which a fit would otherwise align with the pictures' own errors.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Excitation {
    /// RMS rate at the matches' rows over the noise (what the readout time, the
    /// gyro scale and the mapping need).
    pub rate: f64,
    /// RMS change of rate between each match's two rows over the noise of
    /// such a change, √2σ (what the time offset needs).
    pub change: f64,
}

impl Excitation {
    /// The excitation of `set` under `path`.
    pub fn of(set: &[Weighted<'_>], path: &GyroPath) -> Self {
        let noise = path.noise_rad_s().max(1e-9);
        let n = set.len().max(1) as f64;
        let (mut rate, mut change) = (0.0, 0.0);
        for (o, _) in set {
            let (a, b) = (path.rate(o.time_a_us), path.rate(o.time_b_us));
            rate += (0.5 * (a + b)).norm_squared();
            change += (b - a).norm_squared();
        }
        Self {
            rate: (rate / n).sqrt() / noise,
            change: (change / n).sqrt() / (2f64.sqrt() * noise),
        }
    }
}

/// A time offset within this is no finding (Android's camera–gyro
/// certification passes at 1 ms), ms.
pub const OFFSET_TOLERANCE_MS: f64 = 1.0;
