//! The lens fitted to the board's corners in every view: the intrinsics
//! (fx, fy, cx, cy) and the model's coefficients ([`super::kind`]) jointly
//! with each view's pose, by Levenberg–Marquardt ([`super::problem`]), from
//! a start found over a wide range of focal lengths ([`super::seed`]);
//! corners the fit cannot explain are rejected by a stated rule and listed
//! ([`super::outliers`]); the covariance of the intrinsics gives the
//! projection's uncertainty anywhere in the frame ([`super::covariance`]).
//! Timed views of a rolling-shutter video are fitted with the board moving
//! within each frame and the line delay beside the lens ([`super::motion`]).

use std::time::{Duration, Instant};

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned, Vector3};
use serde::Serialize;

use super::board::Board;
use super::covariance::{intrinsics_covariance, projection_sigma_px};
use super::detect::BoardView;
use super::kind::Kind;
use super::motion::{Motion, Timing};
use super::outliers::{self, REJECTION_ROUNDS, kept_corners};
use super::problem::{MIN_VIEWS, Problem, Seen, whitening};
use super::seed::start;
use crate::camera::timing::ReadoutOrder;
use crate::lens::Lens;

/// One view's part of the fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViewFit {
    /// Its corners used (outliers left out).
    pub corners: usize,
    /// Their reprojection rms, px (NaN when the view was left out whole).
    pub rms_px: f64,
    /// The board's rotation into the camera (axis × angle, rad).
    pub rotation: [f64; 3],
    /// The board's origin in the camera, m.
    pub translation_m: [f64; 3],
}

/// One corner's reprojection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CornerResidual {
    /// The view it is in.
    pub view: usize,
    /// Its (column, row).
    pub grid: [u32; 2],
    /// Where it was seen, px.
    pub seen: [f64; 2],
    /// The fitted projection minus the seen position, px.
    pub error: [f64; 2],
    /// Its Mahalanobis distance under its covariance.
    pub distance: f64,
    /// Whether the rule rejected it.
    pub outlier: bool,
}

/// A rolling shutter's line delay, fitted with the lens.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LineDelay {
    /// The time from one line's reading to the next's, µs; negative when
    /// the lines are read in the order opposite to the one assumed.
    pub us: f64,
    /// Its σ from the corners' noise, µs.
    pub noise_sigma_us: f64,
    /// Its σ from the views' spread (when each group of views is left out,
    /// [`super::spread`]), µs, when it was measured.
    pub views_sigma_us: Option<f64>,
    /// The lines a frame has in the order assumed.
    pub lines: u32,
    /// The frame period, ms.
    pub period_ms: f64,
    /// How many views had a neighbouring frame to tell their motion.
    pub moving_views: usize,
}

/// How small the readout's σ must be, as a share of the frame period, for
/// the readout to be stated: past it the views did not move enough to
/// tell it, and it is "not observable".
pub const READOUT_OBSERVABLE_PERIODS: f64 = 0.1;

impl LineDelay {
    /// Its σ as reported: the noise's and the views' spread, µs.
    pub fn sigma_us(&self) -> f64 {
        self.noise_sigma_us
            .hypot(self.views_sigma_us.unwrap_or(0.0))
    }

    /// The frame's readout time (first line to last), ms, signed as [`Self::us`].
    pub fn readout_ms(&self) -> f64 {
        self.us * f64::from(self.lines.max(1) - 1) * 1e-3
    }

    /// The readout's σ, ms.
    pub fn readout_sigma_ms(&self) -> f64 {
        self.sigma_us() * f64::from(self.lines.max(1) - 1) * 1e-3
    }

    /// Whether the readout is within 2σ of none: as a global shutter reads.
    pub fn none_within_noise(&self) -> bool {
        self.readout_ms().abs() < 2.0 * self.readout_sigma_ms()
    }

    /// The order the lines were read in, as measured: `assumed`, the other
    /// way round when the line delay came out negative beyond 2σ.
    pub fn measured_order(&self, assumed: ReadoutOrder) -> ReadoutOrder {
        ReadoutOrder {
            reversed: assumed.reversed != (self.us < -2.0 * self.sigma_us()),
            ..assumed
        }
    }

    /// Whether the views tell the readout: its σ under
    /// [`READOUT_OBSERVABLE_PERIODS`] of the frame period.
    pub fn observable(&self) -> bool {
        self.readout_sigma_ms() < READOUT_OBSERVABLE_PERIODS * self.period_ms
            && self.readout_ms().is_finite()
    }
}

/// A fitted lens.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// The model fitted.
    pub kind: Kind,
    /// The lens.
    #[serde(skip)]
    pub lens: Lens,
    /// Reprojection rms over the corners used, px.
    pub rms_px: f64,
    /// The worst reprojection error of a corner used, px.
    pub worst_px: f64,
    /// Each view's part.
    pub views: Vec<ViewFit>,
    /// Every corner's reprojection, outliers included.
    pub residuals: Vec<CornerResidual>,
    /// How many corners the rule rejected.
    pub outliers: usize,
    /// The whitened residual's variance per degree of freedom (1 when the
    /// corners' covariances are honest and the model fits).
    pub residual_variance: f64,
    /// The covariance of fx, fy, cx, cy and the varied coefficients: the
    /// corners' noise carried through the fit.
    #[serde(skip)]
    pub covariance: DMatrix<f64>,
    /// The covariance of the parameters' spread over the views (when each
    /// view is left out in turn, [`super::spread`]), when a session measured
    /// it: what the noise does not explain (a detector's bias, a board that
    /// is not flat, a model too simple). The σ reported are those of the
    /// two covariances' sum.
    #[serde(skip)]
    pub view_covariance: Option<DMatrix<f64>>,
    /// The line delay, when the views were timed (a rolling-shutter fit).
    pub line_delay: Option<LineDelay>,
}

/// Why no lens could be fitted.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
pub enum CalibrationError {
    /// Too few usable views.
    #[error("{views} usable views (at least {needed})")]
    TooFewViews {
        /// Views given.
        views: usize,
        /// The least a fit needs.
        needed: usize,
    },
    /// No focal length explained the views.
    #[error("no start: no focal length from 0.2 to 6 × the width explains the views")]
    NoStart,
    /// The fit ended with a lens that cannot project the corners.
    #[error("the fit did not converge to a lens that projects the corners")]
    Diverged,
    /// The fit ran past its wall-clock budget.
    #[error(
        "the fit of {views} views took longer than {seconds:.0} s and was stopped (fewer views, or views that see the board better, fit faster)"
    )]
    OverBudget {
        /// The budget, s.
        seconds: f64,
        /// Views fitted.
        views: usize,
    },
}

/// About the most evaluations of the residuals one fit may make: each step
/// solves the whole problem (a fit that converges takes tens of steps).
const MAX_EVALUATIONS: usize = 1000;

/// The longest one calibration's fits may take together.
pub const FIT_BUDGET: Duration = Duration::from_secs(60);

/// The problem under a deadline: past it, or at parameters that are not
/// finite, it has no residuals, which ends the minimiser.
struct Budgeted<'a> {
    problem: Problem<'a>,
    deadline: Instant,
}

impl Budgeted<'_> {
    /// Whether the minimiser may go on at the current parameters.
    fn going(&self) -> bool {
        Instant::now() <= self.deadline && self.problem.x.iter().all(|v| v.is_finite())
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Budgeted<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.problem.set_params(x);
    }

    fn params(&self) -> DVector<f64> {
        self.problem.params()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.going().then(|| self.problem.residuals()).flatten()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.going().then(|| self.problem.jacobian()).flatten()
    }
}

/// Fits `kind` to the corners of `views` (each a [`BoardView`] of `board`)
/// in frames of `size` (width, height), within [`FIT_BUDGET`].
pub fn calibrate(
    views: &[BoardView],
    board: &Board,
    size: [u32; 2],
    kind: Kind,
) -> Result<Calibration, CalibrationError> {
    calibrate_within(views, board, size, kind, FIT_BUDGET)
}

/// [`calibrate`] stopped with [`CalibrationError::OverBudget`] once its fits
/// have taken `budget`.
pub fn calibrate_within(
    views: &[BoardView],
    board: &Board,
    size: [u32; 2],
    kind: Kind,
    budget: Duration,
) -> Result<Calibration, CalibrationError> {
    calibrate_timed(views, None, board, size, kind, budget)
}

/// [`calibrate_within`], and with `timing` (each view's frame time) the
/// board's motion within each frame and the line delay fitted too: first
/// as if every line were read at once, then from there with the motion.
pub fn calibrate_timed(
    views: &[BoardView],
    timing: Option<&Timing>,
    board: &Board,
    size: [u32; 2],
    kind: Kind,
    budget: Duration,
) -> Result<Calibration, CalibrationError> {
    if views.len() < MIN_VIEWS {
        return Err(CalibrationError::TooFewViews {
            views: views.len(),
            needed: MIN_VIEWS,
        });
    }
    let timing = timing.filter(|t| t.times_s.len() == views.len());
    let lines = timing.map_or(0, |t| t.order.lines(size[0], size[1]));
    let middle = f64::from(lines.max(1) - 1) / 2.0;
    let all: Vec<Seen> = views
        .iter()
        .enumerate()
        .flat_map(|(v, view)| {
            view.corners.iter().map(move |c| Seen {
                view: v,
                grid: c.grid,
                board: Vector3::from(board.point(c.grid[0], c.grid[1])),
                px: c.corner.position,
                line: timing.map_or(0.0, |t| t.order.position(c.corner.position, lines) - middle),
                whiten: whitening(c.corner.covariance),
            })
        })
        .collect();
    let x = start(kind, size, &all, views.len()).ok_or(CalibrationError::NoStart)?;
    let deadline = Instant::now() + budget;
    let motion = timing.map(Motion::new);
    let solve = |seen: &[Seen], x: DVector<f64>, motion: Option<&Motion>| {
        let problem = Budgeted {
            problem: Problem {
                kind,
                size,
                seen,
                x,
                motion,
            },
            deadline,
        };
        // The minimiser's evaluations are bounded: patience × (parameters + 1).
        let patience = (MAX_EVALUATIONS / (problem.problem.x.len() + 1)).clamp(1, 200);
        let (solved, _) = LevenbergMarquardt::new()
            .with_patience(patience)
            .minimize(problem);
        if Instant::now() > deadline {
            return Err(CalibrationError::OverBudget {
                seconds: budget.as_secs_f64(),
                views: views.len(),
            });
        }
        if solved.problem.x.iter().any(|v| !v.is_finite()) {
            return Err(CalibrationError::Diverged);
        }
        Ok(solved.problem.x)
    };
    let mut x = solve(&all, x, None)?;
    if let Some(motion) = motion.as_ref() {
        // From the still fit, the line delay (µs) starting at none.
        x = x.push(0.0);
        x = solve(&all, x, Some(motion))?;
    }
    // Rejected by the rule of [`super::outliers`], refitted until the rejections settle.
    let mut keep = vec![true; all.len()];
    for _ in 0..REJECTION_ROUNDS {
        let r = Problem {
            kind,
            size,
            seen: &all,
            x: x.clone(),
            motion: motion.as_ref(),
        }
        .all_residuals(&x);
        let next = outliers::keep(&all, &r, &keep, views.len());
        if next == keep {
            break;
        }
        keep = next;
        let kept: Vec<Seen> = kept_corners(&all, &keep);
        x = solve(&kept, x, motion.as_ref())?;
    }
    let kept = kept_corners(&all, &keep);
    let timed = match (timing, motion.as_ref()) {
        (Some(t), Some(m)) => Some((t, m)),
        _ => None,
    };
    summarize(kind, size, views.len(), &all, &kept, &keep, x, timed)
}

/// The calibration's results at the solution `x` (with `timed`, of a fit
/// with motion).
#[allow(clippy::too_many_arguments)]
fn summarize(
    kind: Kind,
    size: [u32; 2],
    views: usize,
    all: &[Seen],
    kept: &[Seen],
    keep: &[bool],
    x: DVector<f64>,
    timed: Option<(&Timing, &Motion)>,
) -> Result<Calibration, CalibrationError> {
    let problem = Problem {
        kind,
        size,
        seen: kept,
        x: x.clone(),
        motion: timed.map(|(_, m)| m),
    };
    let lens = problem.lens(&x).ok_or(CalibrationError::Diverged)?;
    let mut residuals = Vec::with_capacity(all.len());
    for (s, &used) in all.iter().zip(keep) {
        // A rejected corner the lens cannot project at all is listed as
        // infinitely far; a used one means the fit failed.
        let error = match problem.project(&x, &lens, s) {
            Some(q) => [q[0] - s.px[0], q[1] - s.px[1]],
            None if !used => [f64::INFINITY; 2],
            None => return Err(CalibrationError::Diverged),
        };
        let r = problem.residual(&x, Some(&lens), s);
        residuals.push(CornerResidual {
            view: s.view,
            grid: s.grid,
            seen: s.px,
            error,
            distance: r[0].hypot(r[1]),
            outlier: !used,
        });
    }
    let used: Vec<&CornerResidual> = residuals.iter().filter(|r| !r.outlier).collect();
    let squared = |r: &CornerResidual| r.error[0] * r.error[0] + r.error[1] * r.error[1];
    let rms_px = (used.iter().map(|r| squared(r)).sum::<f64>() / used.len().max(1) as f64).sqrt();
    let worst_px = used.iter().map(|r| squared(r).sqrt()).fold(0.0, f64::max);
    let view_fits = (0..views)
        .map(|v| {
            let mine: Vec<&&CornerResidual> = used.iter().filter(|r| r.view == v).collect();
            let (r, t) = problem.pose(&x, v);
            ViewFit {
                corners: mine.len(),
                // NaN for a view left out whole.
                rms_px: (mine.iter().map(|r| squared(r)).sum::<f64>() / mine.len() as f64).sqrt(),
                rotation: r.scaled_axis().into(),
                translation_m: t.into(),
            }
        })
        .collect();
    let (covariance, residual_variance, line_variance) =
        intrinsics_covariance(&problem, &x).ok_or(CalibrationError::Diverged)?;
    let line_delay = timed.map(|(timing, motion)| LineDelay {
        us: x[x.len() - 1],
        noise_sigma_us: line_variance.unwrap_or(f64::NAN).max(0.0).sqrt(),
        views_sigma_us: None,
        lines: timing.order.lines(size[0], size[1]),
        period_ms: timing.period_s * 1e3,
        moving_views: motion.moving_views(),
    });
    Ok(Calibration {
        kind,
        lens,
        rms_px,
        worst_px,
        views: view_fits,
        residuals,
        outliers: keep.iter().filter(|&&k| !k).count(),
        residual_variance,
        covariance,
        view_covariance: None,
        line_delay,
    })
}

impl Calibration {
    /// The 1σ of the projection (px) of the ray the fitted lens sees at
    /// pixel `px` ([`projection_sigma_px`]).
    pub fn projection_sigma_px(&self, px: [f64; 2]) -> Option<f64> {
        projection_sigma_px(self.kind, &self.lens, &self.reported_covariance(), px)
    }

    /// The covariance the σ reported come from: the noise's, and the
    /// views' spread when it was measured.
    pub fn reported_covariance(&self) -> DMatrix<f64> {
        match &self.view_covariance {
            Some(v) if v.shape() == self.covariance.shape() => &self.covariance + v,
            _ => self.covariance.clone(),
        }
    }

    /// The fitted parameters in the covariance's order: fx, fy, cx, cy and
    /// the varied coefficients.
    pub fn parameters(&self) -> Vec<f64> {
        let k = self.lens.k;
        let coefficients = self.lens.model.projection().coefficients();
        let fixed = coefficients.len().saturating_sub(self.kind.free());
        [k.fx, k.fy, k.cx, k.cy]
            .into_iter()
            .chain(coefficients.into_iter().skip(fixed))
            .collect()
    }

    /// Parameter `k`'s σ as reported (from [`Calibration::reported_covariance`]).
    pub fn sigma(&self, k: usize) -> f64 {
        if k >= self.covariance.nrows() {
            return f64::NAN;
        }
        let views = match &self.view_covariance {
            Some(v) if v.shape() == self.covariance.shape() => v[(k, k)],
            _ => 0.0,
        };
        (self.noise_sigma(k).powi(2) + views).max(0.0).sqrt()
    }

    /// Parameter `k`'s σ from the corners' noise alone.
    pub fn noise_sigma(&self, k: usize) -> f64 {
        if k < self.covariance.nrows() {
            self.covariance[(k, k)].max(0.0).sqrt()
        } else {
            f64::NAN
        }
    }
}
