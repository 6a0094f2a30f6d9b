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

use nalgebra::Vector3;
use rayon::prelude::*;

use super::gyro::GyroPath;
use super::observe::Observation;
use crate::axes::AxisMapping;
use crate::lens::Lens;
use crate::schema::header::clip_metadata::ReadoutDirection;

/// The most observations a fit uses.
pub const FIT_OBSERVATIONS: usize = 20_000;
/// The Cauchy loss's scale, in σ.
const CAUCHY_SCALE: f64 = 3.0;
/// An offset whose σ exceeds this is not observable, ms.
pub const OBSERVABLE_SIGMA_MS: f64 = 1.0;
/// The cost difference, in units of the residual variance, that makes a mapping
/// ranking confident (a 5σ difference).
pub const CONFIDENT_MARGIN: f64 = 25.0;

/// The residual (predicted − measured point in B, px) of one observation at offset `offset_us`.
fn residual(o: &Observation, path: &GyroPath, lens: &Lens, offset_us: f64) -> Option<[f64; 2]> {
    residual_at(o, path, lens, offset_us, [o.time_a_us, o.time_b_us])
}

/// [`residual`] with the two rows' times given.
fn residual_at(
    o: &Observation,
    path: &GyroPath,
    lens: &Lens,
    offset_us: f64,
    [time_a, time_b]: [f64; 2],
) -> Option<[f64; 2]> {
    let ra = path.orientation(time_a + offset_us)?;
    let rb = path.orientation(time_b + offset_us)?;
    let ray = rb.inverse() * (ra * Vector3::from(o.ray_a));
    let q = lens.project_px([ray.x, ray.y, ray.z])?;
    Some([q[0] - o.point_b[0], q[1] - o.point_b[1]])
}

/// The inverse of a 2 × 2 covariance, or `None` when it is not positive definite.
fn information(c: &[[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    (det > 0.0 && c[0][0] > 0.0).then(|| {
        [
            [c[1][1] / det, -c[0][1] / det],
            [-c[1][0] / det, c[0][0] / det],
        ]
    })
}

fn quadratic(w: &[[f64; 2]; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * (w[0][0] * b[0] + w[0][1] * b[1]) + a[1] * (w[1][0] * b[0] + w[1][1] * b[1])
}

/// The observations usable at every offset within ±`range_us`, with their information matrices.
fn usable<'a>(
    observations: &'a [Observation],
    path: &GyroPath,
    range_us: f64,
) -> Vec<(&'a Observation, [[f64; 2]; 2])> {
    let (first, last) = path.span_us();
    observations
        .iter()
        .filter(|o| {
            let (lo, hi) = (o.time_a_us.min(o.time_b_us), o.time_a_us.max(o.time_b_us));
            lo - range_us >= first && hi + range_us <= last
        })
        .filter_map(|o| information(&o.covariance).map(|w| (o, w)))
        .collect()
}

/// The robust cost Σ c²·ln(1 + d²/c²) at `offset_us` (d² the Mahalanobis distance).
fn cost(
    set: &[(&Observation, [[f64; 2]; 2])],
    path: &GyroPath,
    lens: &Lens,
    offset_us: f64,
) -> f64 {
    let c2 = CAUCHY_SCALE * CAUCHY_SCALE;
    set.par_iter()
        .map(|(o, w)| match residual(o, path, lens, offset_us) {
            Some(e) => c2 * (quadratic(w, e, e) / c2).ln_1p(),
            None => c2 * (1e6f64).ln_1p(),
        })
        .sum()
}

/// The sums of one Gauss–Newton step on τ.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    jtwe: f64,
    jtwj: f64,
    weighted_d2: f64,
    n: f64,
}

/// Gauss–Newton on τ with Cauchy weights w = 1 / (1 + d²/c²) from `start_us`:
/// each step at most `limits.0`, τ within ±`limits.1`. The final τ and the sums
/// at it.
fn gauss_newton(
    set: &[(&Observation, [[f64; 2]; 2])],
    path: &GyroPath,
    lens: &Lens,
    start_us: f64,
    limits: (f64, f64),
    iterations: usize,
) -> (f64, Sums) {
    let (c2, h) = (CAUCHY_SCALE * CAUCHY_SCALE, 20.0);
    let mut tau_us = start_us;
    let mut sums = Sums::default();
    for _ in 0..iterations {
        sums = set
            .par_iter()
            .filter_map(|(o, w)| {
                let e = residual(o, path, lens, tau_us)?;
                let plus = residual(o, path, lens, tau_us + h)?;
                let minus = residual(o, path, lens, tau_us - h)?;
                let j = [
                    (plus[0] - minus[0]) / (2.0 * h),
                    (plus[1] - minus[1]) / (2.0 * h),
                ];
                let d2 = quadratic(w, e, e);
                let weight = 1.0 / (1.0 + d2 / c2);
                Some(Sums {
                    jtwe: weight * quadratic(w, j, e),
                    jtwj: weight * quadratic(w, j, j),
                    weighted_d2: weight * d2,
                    n: 1.0,
                })
            })
            .reduce(Sums::default, |a, b| Sums {
                jtwe: a.jtwe + b.jtwe,
                jtwj: a.jtwj + b.jtwj,
                weighted_d2: a.weighted_d2 + b.weighted_d2,
                n: a.n + b.n,
            });
        if !(sums.jtwj > 0.0) {
            break;
        }
        let step = -sums.jtwe / sums.jtwj;
        tau_us = (tau_us + step.clamp(-limits.0, limits.0)).clamp(-limits.1, limits.1);
        if step.abs() < 1e-3 {
            break;
        }
    }
    (tau_us, sums)
}

/// The block-jackknife σ of a fitted quantity, the blocks up to ten runs of
/// consecutive frames: matches of one frame pair share its errors (the
/// codec's, the scene's), so their count overstates what they know; the
/// scatter of the fits that leave one block out does not. `refit(rest)` fits
/// the quantity without a block. 0 with fewer than three blocks.
fn jackknife_sigma<'a>(
    set: &[(&'a Observation, [[f64; 2]; 2])],
    refit: impl Fn(&[(&'a Observation, [[f64; 2]; 2])]) -> f64,
) -> f64 {
    let mut frames: Vec<usize> = set.iter().map(|(o, _)| o.frame_a).collect();
    frames.sort_unstable();
    frames.dedup();
    let blocks = frames.len().min(10);
    if blocks < 3 {
        return 0.0;
    }
    let block_of = |frame: usize| frames.partition_point(|&f| f < frame) * blocks / frames.len();
    let fits: Vec<f64> = (0..blocks)
        .map(|b| {
            let rest: Vec<(&Observation, [[f64; 2]; 2])> = set
                .iter()
                .filter(|(o, _)| block_of(o.frame_a) != b)
                .copied()
                .collect();
            refit(&rest)
        })
        .collect();
    let mean = fits.iter().sum::<f64>() / blocks as f64;
    let spread = fits.iter().map(|f| (f - mean).powi(2)).sum::<f64>();
    ((blocks as f64 - 1.0) / blocks as f64 * spread).sqrt()
}

/// A fitted time offset.
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetEstimate {
    /// The gyro's lateness, ms (positive: its samples are stamped late).
    pub offset_ms: f64,
    /// Its 1σ, ms.
    pub sigma_ms: f64,
    /// Whether the motion fixes it (σ ≤ [`OBSERVABLE_SIGMA_MS`]).
    pub observable: bool,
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
    path: &GyroPath,
    lens: &Lens,
    range_ms: f64,
    step_ms: f64,
) -> Option<OffsetEstimate> {
    fit_offset(observations, path, lens, (range_ms, step_ms), true)
}

/// [`estimate_offset`], with the jackknife σ (`jackknife`) or the formal one
/// alone (enough to rank mappings, and a tenth of the work).
fn fit_offset(
    observations: &[Observation],
    path: &GyroPath,
    lens: &Lens,
    (range_ms, step_ms): (f64, f64),
    jackknife: bool,
) -> Option<OffsetEstimate> {
    let range_us = range_ms * 1e3;
    let all = usable(observations, path, range_us + 1e3);
    // At most FIT_OBSERVATIONS, spread evenly: beyond that more matches of the
    // same frames add work, not knowledge (the jackknife σ says what they know).
    let spread = (all.len() / FIT_OBSERVATIONS).max(1);
    let set: Vec<(&Observation, [[f64; 2]; 2])> = all.into_iter().step_by(spread).collect();
    if set.len() < 3 || !(step_ms > 0.0) {
        return None;
    }
    // The grid search on at most a few thousand observations spread evenly;
    // Gauss–Newton on all of them.
    let stride = (set.len() / 3000).max(1);
    let coarse: Vec<(&Observation, [[f64; 2]; 2])> = set.iter().step_by(stride).copied().collect();
    let steps = (range_ms / step_ms).ceil() as i64;
    let curve: Vec<(f64, f64)> = (-steps..=steps)
        .map(|k| {
            let ms = (k as f64 * step_ms).clamp(-range_ms, range_ms);
            (ms, cost(&coarse, path, lens, ms * 1e3) * stride as f64)
        })
        .collect();
    let best = curve.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1))?;
    let limits = (step_ms * 1e3, range_us);
    let (tau_us, sums) = gauss_newton(&set, path, lens, best.0 * 1e3, limits, 8);
    let residual_variance = sums.weighted_d2 / (sums.n - 1.0).max(1.0);
    let formal_us = if sums.jtwj > 0.0 {
        (residual_variance / sums.jtwj).sqrt()
    } else {
        f64::INFINITY
    };
    let sigma_us = if jackknife {
        formal_us.max(jackknife_sigma(&set, |rest| {
            gauss_newton(rest, path, lens, tau_us, limits, 4).0
        }))
    } else {
        formal_us
    };
    let sigma_ms = sigma_us * 1e-3;
    Some(OffsetEstimate {
        offset_ms: tau_us * 1e-3,
        sigma_ms,
        observable: sigma_ms <= OBSERVABLE_SIGMA_MS,
        cost: cost(&set, path, lens, tau_us),
        residual_variance,
        used: set.len(),
        curve,
    })
}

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

/// Fits the readout time and the offset together by Gauss–Newton (Cauchy
/// weights) from the declared readout and `offset`; σ from s²·(JᵀWJ)⁻¹.
pub fn estimate_readout(
    observations: &[Observation],
    path: &GyroPath,
    lens: &Lens,
    offset: &OffsetEstimate,
    range_ms: f64,
) -> Option<ReadoutEstimate> {
    let all = usable(observations, path, range_ms * 1e3 + 5e3);
    let spread = (all.len() / FIT_OBSERVATIONS).max(1);
    let set: Vec<(&Observation, [[f64; 2]; 2])> = all.into_iter().step_by(spread).collect();
    if set.len() < 3 {
        return None;
    }
    let mut declared: Vec<f64> = set.iter().map(|(o, _)| o.declared_readout_us[0]).collect();
    declared.sort_by(f64::total_cmp);
    let declared_us = declared[declared.len() / 2];
    let start = (offset.offset_ms * 1e3, declared_us);
    let (tau, readout, formal_us, _) = readout_gauss_newton(&set, path, lens, None, start, 12)?;
    let sigma_us = formal_us.max(jackknife_sigma(&set, |rest| {
        readout_gauss_newton(rest, path, lens, None, (tau, readout), 4).map_or(readout, |f| f.1)
    }));
    Some(ReadoutEstimate {
        readout_us: readout,
        sigma_us,
        declared_us,
        offset_ms: tau * 1e-3,
        observable: sigma_us <= OBSERVABLE_READOUT_SIGMA_US,
    })
}

/// Gauss–Newton on (τ, readout) from `start` (µs, µs), rows read in
/// `direction` (`None`: as declared): the final pair, the readout's formal σ
/// s²·(JᵀWJ)⁻¹, and the robust cost and s² at the end.
fn readout_gauss_newton(
    set: &[(&Observation, [[f64; 2]; 2])],
    path: &GyroPath,
    lens: &Lens,
    direction: Option<ReadoutDirection>,
    start: (f64, f64),
    iterations: usize,
) -> Option<(f64, f64, f64, (f64, f64))> {
    let c2 = CAUCHY_SCALE * CAUCHY_SCALE;
    let (mut tau, mut readout) = start;
    let (h_tau, h_readout) = (20.0, 50.0);
    let mut result = None;
    for _ in 0..iterations {
        // Σ JᵀWJ (xx, xy, yy), Σ JᵀWe (x, y), Σ w·d², n.
        let sums = set
            .par_iter()
            .filter_map(|(o, w)| {
                let at = |dt: f64, dr: f64| {
                    let times = match direction {
                        Some(d) => o.times_with(d, readout + dr),
                        None => o.times_with_readout(readout + dr),
                    };
                    residual_at(o, path, lens, tau + dt, times)
                };
                let e = at(0.0, 0.0)?;
                let (tp, tm) = (at(h_tau, 0.0)?, at(-h_tau, 0.0)?);
                let (rp, rm) = (at(0.0, h_readout)?, at(0.0, -h_readout)?);
                let jt = [
                    (tp[0] - tm[0]) / (2.0 * h_tau),
                    (tp[1] - tm[1]) / (2.0 * h_tau),
                ];
                let jr = [
                    (rp[0] - rm[0]) / (2.0 * h_readout),
                    (rp[1] - rm[1]) / (2.0 * h_readout),
                ];
                let d2 = quadratic(w, e, e);
                let weight = 1.0 / (1.0 + d2 / c2);
                Some([
                    weight * quadratic(w, jt, jt),
                    weight * quadratic(w, jt, jr),
                    weight * quadratic(w, jr, jr),
                    weight * quadratic(w, jt, e),
                    weight * quadratic(w, jr, e),
                    weight * d2,
                    1.0,
                ])
            })
            .reduce(|| [0.0; 7], |a, b| std::array::from_fn(|k| a[k] + b[k]));
        let [xx, xy, yy, bx, by, wd2, n] = sums;
        let det = xx * yy - xy * xy;
        if !(det > 0.0) || n < 3.0 {
            return None;
        }
        let (step_tau, step_readout) = (-(yy * bx - xy * by) / det, -(xx * by - xy * bx) / det);
        tau += step_tau.clamp(-2e3, 2e3);
        readout = (readout + step_readout.clamp(-5e3, 5e3)).max(0.0);
        let s2 = wd2 / (n - 2.0).max(1.0);
        result = Some((tau, readout, (s2 * xx / det).sqrt(), (0.0, s2)));
        if step_tau.abs() < 0.01 && step_readout.abs() < 0.05 {
            break;
        }
    }
    let (tau, readout, sigma, (_, s2)) = result?;
    let cost: f64 = set
        .par_iter()
        .map(|(o, w)| {
            let times = match direction {
                Some(d) => o.times_with(d, readout),
                None => o.times_with_readout(readout),
            };
            match residual_at(o, path, lens, tau, times) {
                Some(e) => c2 * (quadratic(w, e, e) / c2).ln_1p(),
                None => c2 * (1e6f64).ln_1p(),
            }
        })
        .sum();
    Some((tau, readout, sigma, (cost, s2)))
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
    path: &GyroPath,
    lens: &Lens,
    offset: &OffsetEstimate,
    range_ms: f64,
) -> DirectionRanking {
    let all = usable(observations, path, range_ms * 1e3 + 5e3);
    let spread = (all.len() / FIT_OBSERVATIONS).max(1);
    let set: Vec<(&Observation, [[f64; 2]; 2])> = all.into_iter().step_by(spread).collect();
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
        let start = (offset.offset_ms * 1e3, declared);
        let (_, readout_us, _, (cost, s2)) =
            readout_gauss_newton(&set, path, lens, Some(direction), start, 12)?;
        Some((
            DirectionScore {
                direction,
                cost,
                readout_us,
            },
            s2,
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
        confident: margin >= CONFIDENT_MARGIN,
    }
}

/// One axis mapping's fit.
#[derive(Debug, Clone, PartialEq)]
pub struct MappingScore {
    /// The mapping (raw → body), as an `imu_orientation` string names it.
    pub mapping: AxisMapping,
    /// Its fitted offset.
    pub offset: OffsetEstimate,
}

/// The ranking of the 48 axis mappings.
#[derive(Debug, Clone, PartialEq)]
pub struct MappingRanking {
    /// Every mapping that could be fitted, best (lowest cost) first.
    pub scores: Vec<MappingScore>,
    /// The cost difference between the second and the best, in units of the
    /// best's residual variance.
    pub margin: f64,
    /// Whether the margin reaches [`CONFIDENT_MARGIN`] (and the best's offset is observable).
    pub confident: bool,
}

/// Fits every axis mapping to the raw gyro `raw` (time µs, raw deg/s) and ranks them.
pub fn rank_mappings(
    observations: &[Observation],
    raw: &[(f64, [f64; 3])],
    lens: &Lens,
    range_ms: f64,
    step_ms: f64,
) -> MappingRanking {
    let mut scores: Vec<MappingScore> = AxisMapping::all()
        .into_iter()
        .filter_map(|mapping| {
            let path = GyroPath::integrate(raw.iter().map(|&(t, r)| (t, mapping.apply(r))))?;
            let offset = fit_offset(observations, &path, lens, (range_ms, step_ms), false)?;
            Some(MappingScore { mapping, offset })
        })
        .collect();
    scores.sort_by(|a, b| a.offset.cost.total_cmp(&b.offset.cost));
    let margin = match scores.as_slice() {
        [best, second, ..] => {
            (second.offset.cost - best.offset.cost) / best.offset.residual_variance.max(1e-12)
        }
        _ => 0.0,
    };
    let confident =
        margin >= CONFIDENT_MARGIN && scores.first().is_some_and(|s| s.offset.observable);
    MappingRanking {
        scores,
        margin,
        confident,
    }
}
