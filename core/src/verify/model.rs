//! The model every fit of [`super::offset`], [`super::readout`], [`super::mapping`] and [`super::gains`] shares: where the
//! second frame should show a matched point, given a time offset, a readout
//! time and direction, a gyro scale, OIS and IBIS gains and lags, and a
//! lens-data lag; its robust cost; and one Gauss–Newton fitter over any
//! subset of those parameters.
//!
//! The residual of an observation is the predicted minus the matched point in
//! frame B, px, weighed by the match's information matrix (the inverse of its
//! covariance) under a Cauchy loss of scale 3σ, so that wrong matches and
//! moving objects do not pull. A parameter's formal covariance is s²·(JᵀWJ)⁻¹,
//! s² the weighted residual variance: a covariance that is too small, or a
//! model that does not fit, widens it instead of hiding.

use nalgebra::{DMatrix, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::observe::Observation;
use crate::camera::gyro::GyroPath;
use crate::camera::stabilizers::{Gain, Stabilization};
use crate::lens::Lens;
use crate::schema::header::clip_metadata::ReadoutDirection;
use crate::solve::{Axis, Robust, quadratic};

/// How many σ a difference from the declared value takes to be a finding:
/// the jackknife's σ from ten blocks is itself uncertain by about a quarter,
/// and a clip is tested for a dozen quantities at once, so 3σ would raise
/// false alarms on clean clips.
pub const SIGNIFICANCE: f64 = 4.0;

/// The Cauchy loss's scale, in σ.
pub const CAUCHY_SCALE: f64 = 3.0;

/// One candidate explanation of the telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// The gyro's lateness, µs.
    pub offset_us: f64,
    /// The readout direction (`None`: as declared).
    pub direction: Option<ReadoutDirection>,
    /// The readout time, µs (`None`: as each frame declares).
    pub readout_us: Option<f64>,
    /// The factor on the gyro's rates (1: as recorded).
    pub gyro_scale: f64,
    /// How the OIS record is read.
    pub ois: Gain,
    /// How the IBIS record is read (shift and roll).
    pub ibis: Gain,
    /// Frame n's true lens is the one recorded for frame n + `lens_lag`.
    pub lens_lag: i64,
    /// A constant bias on the gyro's rates, camera axes, rad/s, taken off them
    /// (only the bias fit varies it: the path it finds is integrated again
    /// without the bias, and every later fit reads that path as it is).
    pub bias_rad_s: [f64; 3],
    /// The footage's focal length over the lens's (1: as the lens data says).
    pub focal_scale: f64,
}

impl Model {
    /// The telemetry as recorded, the gyro `offset_us` late.
    pub fn recorded(offset_us: f64) -> Self {
        Self {
            offset_us,
            direction: None,
            readout_us: None,
            gyro_scale: 1.0,
            ois: Gain::RECORDED,
            ibis: Gain::RECORDED,
            lens_lag: 0,
            bias_rad_s: [0.0; 3],
            focal_scale: 1.0,
        }
    }

    /// Whether the points and rays stored in `o` hold under this model: the
    /// stabilizers and lenses taken as recorded, and, when stabilizer shifts
    /// were taken out of `o`, its rows timed as declared (the shifts are read
    /// at the rows' times).
    fn stored_points_hold(&self, o: &Observation) -> bool {
        let stabilized = o.px_per_nm.iter().any(Option::is_some);
        self.ois == Gain::RECORDED
            && self.ibis == Gain::RECORDED
            && self.lens_lag == 0
            && self.focal_scale == 1.0
            && (!stabilized || (self.direction.is_none() && self.readout_us.is_none()))
    }
}

/// A parameter a fit may vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// [`Model::offset_us`].
    Offset,
    /// [`Model::readout_us`] (must be `Some` in the start model).
    Readout,
    /// [`Model::gyro_scale`].
    GyroScale,
    /// The OIS gain's scale.
    OisScale,
    /// The OIS gain's lag.
    OisLag,
    /// The IBIS gain's scale.
    IbisScale,
    /// The IBIS gain's lag.
    IbisLag,
    /// One axis (0 x, 1 y, 2 z, camera axes) of [`Model::bias_rad_s`].
    Bias(usize),
    /// [`Model::focal_scale`].
    FocalScale,
}

impl Param {
    /// The parameter's value in `m`.
    pub fn value(self, m: &Model) -> f64 {
        match self {
            Param::Offset => m.offset_us,
            Param::Readout => m.readout_us.unwrap_or(0.0),
            Param::GyroScale => m.gyro_scale,
            Param::OisScale => m.ois.scale,
            Param::OisLag => m.ois.lag_us,
            Param::IbisScale => m.ibis.scale,
            Param::IbisLag => m.ibis.lag_us,
            Param::Bias(k) => m.bias_rad_s[k.min(2)],
            Param::FocalScale => m.focal_scale,
        }
    }

    fn set(self, m: &mut Model, v: f64) {
        match self {
            Param::Offset => m.offset_us = v,
            Param::Readout => m.readout_us = Some(v.max(0.0)),
            Param::GyroScale => m.gyro_scale = v,
            Param::OisScale => m.ois.scale = v,
            Param::OisLag => m.ois.lag_us = v,
            Param::IbisScale => m.ibis.scale = v,
            Param::IbisLag => m.ibis.lag_us = v,
            Param::Bias(k) => m.bias_rad_s[k.min(2)] = v,
            Param::FocalScale => m.focal_scale = v.max(0.05),
        }
    }

    /// The central-difference step and the largest step per iteration.
    fn steps(self) -> (f64, f64) {
        match self {
            Param::Offset | Param::OisLag | Param::IbisLag => (20.0, 2e3),
            Param::Readout => (50.0, 5e3),
            Param::GyroScale | Param::OisScale | Param::IbisScale | Param::FocalScale => {
                (1e-3, 0.5)
            }
            // 0.01 °/s and 2 °/s.
            Param::Bias(_) => (1.7e-4, 0.035),
        }
    }

    /// A step below this has converged.
    fn tolerance(self) -> f64 {
        match self {
            Param::Offset | Param::OisLag | Param::IbisLag => 0.01,
            Param::Readout => 0.05,
            Param::GyroScale | Param::OisScale | Param::IbisScale | Param::FocalScale => 1e-6,
            Param::Bias(_) => 1e-7,
        }
    }
}

/// The lens of every frame, as recorded.
#[derive(Debug, Clone)]
pub struct FrameLenses {
    first: usize,
    lenses: Vec<Lens>,
}

impl FrameLenses {
    /// The lenses of frames `first`, `first + 1`, … (0-based).
    pub fn new(first: usize, lenses: Vec<Lens>) -> Self {
        Self { first, lenses }
    }

    /// One lens for every frame.
    pub fn constant(lens: Lens) -> Self {
        Self::new(0, vec![lens])
    }

    /// The lens recorded for frame `frame + lag`, held at the ends.
    pub fn at(&self, frame: usize, lag: i64) -> &Lens {
        let wanted = frame as i64 + lag - self.first as i64;
        let last = self.lenses.len().saturating_sub(1) as i64;
        &self.lenses[wanted.clamp(0, last) as usize]
    }

    /// The spread of the recorded focal length over the frames, relative to its median:
    /// (max − min) / median, 0 when it never changes.
    pub fn focal_spread(&self) -> f64 {
        let mut f: Vec<f64> = self.lenses.iter().map(|l| l.k.fx).collect();
        f.sort_by(f64::total_cmp);
        match (f.first(), f.last()) {
            (Some(lo), Some(hi)) if f[f.len() / 2] > 0.0 => (hi - lo) / f[f.len() / 2],
            _ => 0.0,
        }
    }
}

/// What the model is evaluated against.
#[derive(Clone, Copy)]
pub struct Context<'a> {
    /// The integrated gyro, under the mapping being tested.
    pub path: &'a GyroPath,
    /// The frames' lenses.
    pub lenses: &'a FrameLenses,
    /// The stabilizers' record.
    pub stabilization: &'a Stabilization,
    /// How the telemetry is read beyond what a fit varies (the stabilizer
    /// gains and lens lag established so far; its offset is not used).
    pub assumed: Model,
}

impl Context<'_> {
    /// The assumed model with the gyro `offset_us` late.
    pub fn start(&self, offset_us: f64) -> Model {
        Model {
            offset_us,
            ..self.assumed
        }
    }
}

/// An observation with its information matrix.
pub type Weighted<'a> = (&'a Observation, [[f64; 2]; 2]);

/// The inverse of a 2 × 2 covariance, or `None` when it is not positive definite.
pub fn information(c: &[[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    (det > 0.0 && c[0][0] > 0.0).then(|| {
        [
            [c[1][1] / det, -c[0][1] / det],
            [-c[1][0] / det, c[0][0] / det],
        ]
    })
}

/// The observations usable at every offset within ±`range_us`, with their information matrices.
pub fn usable<'a>(
    observations: &'a [Observation],
    path: &GyroPath,
    range_us: f64,
) -> Vec<Weighted<'a>> {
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

/// The two rows' times under `m`.
fn times(o: &Observation, m: &Model) -> [f64; 2] {
    match (m.direction, m.readout_us) {
        (None, None) => [o.time_a_us, o.time_b_us],
        (None, Some(r)) => o.times_with_readout(r),
        (Some(d), r) => o.times_with(d, r.unwrap_or(o.declared_readout_us[0])),
    }
}

/// The residual (predicted − measured point in B, px) of `o` under `m`.
pub fn residual(o: &Observation, ctx: &Context<'_>, m: &Model) -> Option<[f64; 2]> {
    let [time_a, time_b] = times(o, m);
    let ra = ctx.path.orientation(time_a + m.offset_us)?;
    let rb = ctx.path.orientation(time_b + m.offset_us)?;
    let mut turn: UnitQuaternion<f64> = rb.inverse() * ra;
    if m.gyro_scale != 1.0 {
        turn = turn.powf(m.gyro_scale);
    }
    if m.bias_rad_s != [0.0; 3] {
        // The rates less the bias: to first order, the turn over the pair
        // less the bias's turn over the same time.
        let dt = (time_b - time_a) * 1e-6;
        turn = UnitQuaternion::from_scaled_axis(Vector3::from(m.bias_rad_s) * dt) * turn;
    }
    let lens_b = ctx.lenses.at(o.frame_b, m.lens_lag);
    let (ray_a, point_b) = if m.stored_points_hold(o) {
        (Vector3::from(o.ray_a), o.point_b)
    } else {
        let (_, ray_a, point_b) = unstabilized(o, ctx, m, [time_a, time_b])?;
        (Vector3::from(ray_a), point_b)
    };
    let ray = turn * ray_a;
    let q = project_scaled(lens_b, [ray.x, ray.y, ray.z], m.focal_scale)?;
    Some([q[0] - point_b[0], q[1] - point_b[1]])
}

/// `lens.project_px` with the focal length `scale` times the lens's.
fn project_scaled(lens: &Lens, ray: [f64; 3], scale: f64) -> Option<[f64; 2]> {
    if scale == 1.0 {
        return lens.project_px(ray);
    }
    let [x, y] = lens.model.projection().project(ray)?;
    Some([
        scale * lens.k.fx * x + lens.k.cx,
        scale * lens.k.fy * y + lens.k.cy,
    ])
}

/// `lens.unproject_px` with the focal length `scale` times the lens's.
fn unproject_scaled(lens: &Lens, px: [f64; 2], scale: f64) -> Option<[f64; 3]> {
    if scale == 1.0 {
        return lens.unproject_px(px);
    }
    let p = [
        (px[0] - lens.k.cx) / (scale * lens.k.fx),
        (px[1] - lens.k.cy) / (scale * lens.k.fy),
    ];
    lens.model.projection().unproject(p).map(|(ray, _)| ray)
}

/// The points of `o` with the stabilizers' shifts taken out as `m` reads them,
/// its rows seen at `times`: the point in A, its ray through A's lens, and the
/// point in B.
fn unstabilized(
    o: &Observation,
    ctx: &Context<'_>,
    m: &Model,
    [time_a, time_b]: [f64; 2],
) -> Option<([f64; 2], [f64; 3], [f64; 2])> {
    let remove = |k: usize, lens: &Lens, t: f64| {
        ctx.stabilization
            .remove_with(
                o.px_per_nm[k],
                o.seen[k],
                t,
                [lens.k.cx, lens.k.cy],
                (m.ois, m.ibis),
            )
            .0
    };
    let lens_a = ctx.lenses.at(o.frame_a, m.lens_lag);
    let point_a = remove(0, lens_a, time_a);
    let ray_a = unproject_scaled(lens_a, point_a, m.focal_scale)?;
    let point_b = remove(1, ctx.lenses.at(o.frame_b, m.lens_lag), time_b);
    Some((point_a, ray_a, point_b))
}

/// `observations` with their stored points re-read as `ctx.assumed` reads the
/// stabilizers, and the model under which they then hold: a fit of the offset
/// alone (the mapping ranking) need not take the shifts out at every step.
/// Unchanged when the assumed model reads the stabilizers as recorded, lags
/// the lenses or re-times the rows (the shifts then move with the fit).
pub fn with_stabilizers_read(
    observations: &[Observation],
    ctx: &Context<'_>,
) -> (Vec<Observation>, Model) {
    let m = ctx.assumed;
    let recorded = Model {
        ois: Gain::RECORDED,
        ibis: Gain::RECORDED,
        ..m
    };
    if recorded == m || m.lens_lag != 0 || m.direction.is_some() || m.readout_us.is_some() {
        return (observations.to_vec(), m);
    }
    let read = observations
        .iter()
        .filter_map(|o| {
            let (point_a, ray_a, point_b) = unstabilized(o, ctx, &m, [o.time_a_us, o.time_b_us])?;
            let norm = (ray_a[0] * ray_a[0] + ray_a[1] * ray_a[1] + ray_a[2] * ray_a[2]).sqrt();
            Some(Observation {
                point_a,
                ray_a: ray_a.map(|v| v / norm),
                point_b,
                ..o.clone()
            })
        })
        .collect();
    (read, recorded)
}

/// The robust cost Σ c²·ln(1 + d²/c²) under `m` (d² the Mahalanobis distance);
/// an observation the model cannot place costs as a distance of 1000σ.
pub fn cost(set: &[Weighted<'_>], ctx: &Context<'_>, m: &Model) -> f64 {
    let c2 = CAUCHY_SCALE * CAUCHY_SCALE;
    set.par_iter()
        .map(|(o, w)| match residual(o, ctx, m) {
            Some(e) => c2 * (quadratic(w, e, e) / c2).ln_1p(),
            None => c2 * (1e6f64).ln_1p(),
        })
        .sum()
}

/// A fitted model.
#[derive(Debug, Clone)]
pub struct Fitted {
    /// The model at the end.
    pub model: Model,
    /// The free parameters' covariance, s²·(JᵀWJ)⁻¹, in their units (µs, 1).
    pub covariance: DMatrix<f64>,
    /// The weighted residual variance s² (1 when the covariances are honest and the model fits).
    pub residual_variance: f64,
    /// The robust cost at the end.
    pub cost: f64,
    /// Observations the model could place.
    pub used: usize,
}

impl Fitted {
    /// The formal 1σ of free parameter `k`.
    pub fn sigma(&self, k: usize) -> f64 {
        let v = self.covariance[(k, k)];
        if v.is_finite() && v >= 0.0 {
            v.sqrt()
        } else {
            f64::INFINITY
        }
    }
}

/// Gauss–Newton with Cauchy weights w = 1 / (1 + d²/c²) on the `free`
/// parameters of `start`, at most `iterations` steps ([`crate::solve`]).
/// `None` when fewer than three observations can be placed.
pub fn fit(
    set: &[Weighted<'_>],
    ctx: &Context<'_>,
    start: Model,
    free: &[Param],
    iterations: usize,
) -> Option<Fitted> {
    let axes: Vec<Axis> = free
        .iter()
        .map(|p| {
            let (step, limit) = p.steps();
            Axis {
                step,
                limit,
                tolerance: p.tolerance(),
            }
        })
        .collect();
    let problem = Robust {
        observations: set,
        axes: &axes,
        cauchy_scale: CAUCHY_SCALE,
        get: &|m: &Model, k| free[k].value(m),
        set: &|m: &mut Model, k, v| free[k].set(m, v),
        residual: &|(o, w): &Weighted<'_>, m: &Model| residual(o, ctx, m).map(|e| (e, *w)),
    };
    let solution = problem.solve(start, iterations, 3)?;
    Some(Fitted {
        model: solution.state,
        covariance: solution.covariance,
        residual_variance: solution.residual_variance,
        cost: cost(set, ctx, &solution.state),
        used: solution.used,
    })
}

/// The block-jackknife σ of fitted quantities, the blocks up to ten runs of
/// consecutive frames: matches of one frame pair share its errors (the
/// codec's, the scene's), so their count overstates what they know; the
/// scatter of the fits that leave one block out does not. `refit(rest)` fits
/// the quantities without a block. `None` with fewer than three blocks.
pub fn jackknife<'a>(
    set: &[Weighted<'a>],
    refit: impl Fn(&[Weighted<'a>]) -> Vec<f64>,
) -> Option<Vec<f64>> {
    let mut frames: Vec<usize> = set.iter().map(|(o, _)| o.frame_a).collect();
    frames.sort_unstable();
    frames.dedup();
    let blocks = frames.len().min(10);
    if blocks < 3 {
        return None;
    }
    let block_of = |frame: usize| frames.partition_point(|&f| f < frame) * blocks / frames.len();
    let fits: Vec<Vec<f64>> = (0..blocks)
        .map(|b| {
            let rest: Vec<Weighted<'a>> = set
                .iter()
                .filter(|(o, _)| block_of(o.frame_a) != b)
                .copied()
                .collect();
            refit(&rest)
        })
        .collect();
    let n = blocks as f64;
    let columns = fits.iter().map(Vec::len).min().unwrap_or(0);
    Some(
        (0..columns)
            .map(|k| {
                let mean = fits.iter().map(|f| f[k]).sum::<f64>() / n;
                let spread: f64 = fits.iter().map(|f| (f[k] - mean).powi(2)).sum();
                ((n - 1.0) / n * spread).sqrt()
            })
            .collect(),
    )
}

/// At most `at_most` of `items`, spread evenly over them (all of them when
/// there are no more): a fit's work grows with its set, while matches of the
/// same frames beyond a few thousand add little knowledge.
pub fn spread<T: Clone>(items: &[T], at_most: usize) -> Vec<T> {
    let n = items.len();
    if n <= at_most {
        return items.to_vec();
    }
    (0..at_most)
        .map(|i| items[i * n / at_most].clone())
        .collect()
}

/// [`jackknife`] of one quantity; 0 with fewer than three blocks.
pub fn jackknife_sigma<'a>(set: &[Weighted<'a>], refit: impl Fn(&[Weighted<'a>]) -> f64) -> f64 {
    jackknife(set, |rest| vec![refit(rest)]).map_or(0.0, |s| s[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spread_takes_at_most_its_count_evenly() {
        let items: Vec<usize> = (0..10).collect();
        assert_eq!(spread(&items, 20), items);
        assert_eq!(spread(&items, 10), items);
        assert_eq!(spread(&items, 4), [0, 2, 5, 7]);
        assert_eq!(spread(&items, 1), [0]);
        assert!(spread(&items, 0).is_empty());
        let many: Vec<usize> = (0..19_643).collect();
        let taken = spread(&many, 10_000);
        assert_eq!(taken.len(), 10_000);
        assert!(taken.windows(2).all(|w| (1..=2).contains(&(w[1] - w[0]))));
    }
}
