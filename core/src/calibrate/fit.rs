//! The lens fitted to the board's corners in every view: the intrinsics
//! (fx, fy, cx, cy) and the model's coefficients jointly with each view's
//! pose, by Levenberg–Marquardt (the `levenberg-marquardt` crate), each
//! corner's residual whitened by its covariance. The start is found by
//! trying focal lengths over a wide range with the model's coefficients at
//! zero and every pose taken from the board's homography; corners the fit
//! cannot explain are rejected by a stated rule and listed; the covariance
//! of the intrinsics gives the projection's uncertainty anywhere in the frame.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Matrix3, Owned, Rotation3, Vector3};
use serde::Serialize;

use super::board::Board;
use super::detect::BoardView;
use crate::dic::field::median;
use crate::lens::{Intrinsics, Lens, Model};

/// The lens models a calibration fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Kind {
    /// `OpenCVFisheye`: k₁..k₄.
    Fisheye,
    /// `OpenCVStandard`: k₁, k₂, p₁, p₂, k₃.
    Standard,
    /// `GenericPolynomial` with `terms` coefficients, c₀ = 1 (normalized).
    Generic {
        /// Coefficients in all, c₀ included (2–12).
        terms: usize,
    },
}

/// Why a model name is not understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown model {0:?}: use fisheye (opencv_fisheye), standard (opencv_standard) or generic[:TERMS] (generic_polynomial, 2–12 coefficients with c0 = 1, default 5)"
)]
pub struct UnknownKind(pub String);

impl Kind {
    /// Parses `fisheye`, `standard`, `generic[:TERMS]` or Gyroflow's ids
    /// (`opencv_fisheye`, `opencv_standard`, `generic_polynomial[:TERMS]`).
    pub fn parse(s: &str) -> Result<Self, UnknownKind> {
        let unknown = || UnknownKind(s.to_owned());
        let (name, terms) = match s.split_once(':') {
            Some((n, t)) => (n, Some(t)),
            None => (s, None),
        };
        match (name.to_ascii_lowercase().as_str(), terms) {
            ("fisheye" | "opencv_fisheye", None) => Ok(Kind::Fisheye),
            ("standard" | "opencv_standard", None) => Ok(Kind::Standard),
            ("generic" | "generic_polynomial", terms) => {
                let terms = match terms {
                    None => 5,
                    Some(t) => t.parse::<usize>().map_err(|_| unknown())?,
                };
                (2..=12)
                    .contains(&terms)
                    .then_some(Kind::Generic { terms })
                    .ok_or_else(unknown)
            }
            _ => Err(unknown()),
        }
    }

    /// The model's name for people: "OpenCVFisheye", "GenericPolynomial (5 coefficients)".
    pub fn name(self) -> String {
        match self {
            Kind::Fisheye => "OpenCVFisheye".into(),
            Kind::Standard => "OpenCVStandard".into(),
            Kind::Generic { terms } => format!("GenericPolynomial ({terms} coefficients)"),
        }
    }

    /// The names of the coefficients the model has, in order.
    pub fn coefficient_names(self) -> Vec<String> {
        match self {
            Kind::Fisheye => ["k1", "k2", "k3", "k4"].map(String::from).to_vec(),
            Kind::Standard => ["k1", "k2", "p1", "p2", "k3"].map(String::from).to_vec(),
            Kind::Generic { terms } => (0..terms.clamp(2, 12)).map(|k| format!("c{k}")).collect(),
        }
    }

    /// Gyroflow's model id.
    pub fn id(self) -> &'static str {
        match self {
            Kind::Fisheye => "opencv_fisheye",
            Kind::Standard => "opencv_standard",
            Kind::Generic { .. } => "generic_polynomial",
        }
    }

    /// How many coefficients the fit varies.
    fn free(self) -> usize {
        match self {
            Kind::Fisheye => 4,
            Kind::Standard => 5,
            Kind::Generic { terms } => terms.clamp(2, 12) - 1,
        }
    }

    /// The model's coefficients from the varied ones.
    fn coefficients(self, free: &[f64]) -> Vec<f64> {
        match self {
            Kind::Generic { .. } => std::iter::once(1.0).chain(free.iter().copied()).collect(),
            _ => free.to_vec(),
        }
    }

    /// The model with the varied coefficients `free`.
    fn model(self, free: &[f64]) -> Option<Model> {
        Model::from_parts(self.id(), &self.coefficients(free)).ok()
    }
}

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
}

/// A corner a rule rejects: its Mahalanobis distance beyond this many times
/// the fit's residual scale (and beyond this many σ of its own covariance).
pub const OUTLIER_SIGMAS: f64 = 5.0;

/// The fewest views a calibration takes.
pub const MIN_VIEWS: usize = 3;

/// The fewest corners a view keeps after the outlier rule to stay in the fit
/// (its pose has six parameters).
pub const MIN_VIEW_CORNERS: usize = 6;

/// One corner as the fit sees it.
#[derive(Debug, Clone, Copy)]
struct Seen {
    view: usize,
    grid: [u32; 2],
    board: Vector3<f64>,
    px: [f64; 2],
    /// W with WᵀW = Σ⁻¹: the residual whitened is W·e.
    whiten: [[f64; 2]; 2],
}

/// The least-squares problem: x = fx, fy, cx, cy, coefficients, then each
/// view's rotation vector and translation.
#[derive(Clone)]
struct Problem<'a> {
    kind: Kind,
    size: [u32; 2],
    seen: &'a [Seen],
    x: DVector<f64>,
}

/// A residual for a corner the lens cannot project: large, finite.
const UNPROJECTABLE: f64 = 1e4;

impl Problem<'_> {
    fn intrinsics(&self) -> usize {
        4 + self.kind.free()
    }

    fn lens(&self, x: &DVector<f64>) -> Option<Lens> {
        let n = self.intrinsics();
        let model = self.kind.model(&x.as_slice()[4..n])?;
        Some(Lens {
            model,
            k: Intrinsics {
                fx: x[0],
                fy: x[1],
                cx: x[2],
                cy: x[3],
            },
            width: self.size[0],
            height: self.size[1],
            focal_length_mm: None,
        })
    }

    fn pose(&self, x: &DVector<f64>, view: usize) -> (Rotation3<f64>, Vector3<f64>) {
        let at = self.intrinsics() + 6 * view;
        let r = Vector3::new(x[at], x[at + 1], x[at + 2]);
        let t = Vector3::new(x[at + 3], x[at + 4], x[at + 5]);
        (Rotation3::new(r), t)
    }

    /// The projection of `s` under `x`, px.
    fn project(&self, x: &DVector<f64>, lens: &Lens, s: &Seen) -> Option<[f64; 2]> {
        let (r, t) = self.pose(x, s.view);
        let p = r * s.board + t;
        if !(p.z > 0.0) {
            return None;
        }
        lens.project_px([p.x, p.y, p.z])
    }

    /// The whitened residual of `s` under `x`.
    fn residual(&self, x: &DVector<f64>, lens: Option<&Lens>, s: &Seen) -> [f64; 2] {
        let Some(q) = lens.and_then(|lens| self.project(x, lens, s)) else {
            return [UNPROJECTABLE; 2];
        };
        let e = [q[0] - s.px[0], q[1] - s.px[1]];
        let w = s.whiten;
        [
            w[0][0] * e[0] + w[0][1] * e[1],
            w[1][0] * e[0] + w[1][1] * e[1],
        ]
    }

    fn all_residuals(&self, x: &DVector<f64>) -> DVector<f64> {
        let lens = self.lens(x);
        let mut out = DVector::zeros(2 * self.seen.len());
        for (k, s) in self.seen.iter().enumerate() {
            let r = self.residual(x, lens.as_ref(), s);
            out[2 * k] = r[0];
            out[2 * k + 1] = r[1];
        }
        out
    }

    /// A forward-difference step for parameter `j`.
    fn step(&self, j: usize) -> f64 {
        let n = self.intrinsics();
        if j < 4 {
            1e-6 * self.x[j].abs().max(1.0)
        } else if j < n {
            1e-7
        } else {
            1e-8
        }
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        Some(self.all_residuals(&self.x))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let m = 2 * self.seen.len();
        let n = self.x.len();
        let base = self.all_residuals(&self.x);
        let mut j = DMatrix::zeros(m, n);
        // The intrinsics move every corner; a view's pose only its own.
        for p in 0..self.intrinsics() {
            let h = self.step(p);
            let mut x = self.x.clone();
            x[p] += h;
            let moved = self.all_residuals(&x);
            for r in 0..m {
                j[(r, p)] = (moved[r] - base[r]) / h;
            }
        }
        let lens = self.lens(&self.x);
        let mut x = self.x.clone();
        for (k, s) in self.seen.iter().enumerate() {
            let first = self.intrinsics() + 6 * s.view;
            for p in first..first + 6 {
                let h = self.step(p);
                x[p] += h;
                let moved = self.residual(&x, lens.as_ref(), s);
                x[p] = self.x[p];
                j[(2 * k, p)] = (moved[0] - base[2 * k]) / h;
                j[(2 * k + 1, p)] = (moved[1] - base[2 * k + 1]) / h;
            }
        }
        Some(j)
    }
}

/// W with WᵀW = Σ⁻¹ for a 2×2 covariance (Cholesky of the inverse), or the
/// identity for one that is not positive definite.
fn whitening(c: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    if !(det > 0.0 && c[0][0] > 0.0) {
        return [[1.0, 0.0], [0.0, 1.0]];
    }
    // Σ⁻¹ = [[a, b], [b, d]] = LLᵀ, W = Lᵀ.
    let (a, b, d) = (c[1][1] / det, -c[0][1] / det, c[0][0] / det);
    let l11 = a.sqrt();
    let l21 = b / l11;
    let l22 = (d - l21 * l21).max(0.0).sqrt();
    [[l11, l21], [0.0, l22]]
}

/// The board-to-camera pose of one view from its homography onto the
/// normalized image plane (the rays of `lens`), or `None` when too few of its
/// corners unproject in front of the camera.
fn homography_pose(lens: &Lens, seen: &[&Seen]) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let pairs: Vec<([f64; 2], [f64; 2])> = seen
        .iter()
        .filter_map(|s| {
            let ray = lens.unproject_px(s.px)?;
            (ray[2] > 0.2 * (ray[0].hypot(ray[1])).max(1e-9))
                .then(|| ([s.board.x, s.board.y], [ray[0] / ray[2], ray[1] / ray[2]]))
        })
        .collect();
    if pairs.len() < 4 {
        return None;
    }
    // DLT on data scaled to unit spread.
    let scale = |pts: Vec<[f64; 2]>| {
        let n = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p[0]).sum::<f64>() / n,
            pts.iter().map(|p| p[1]).sum::<f64>() / n,
        );
        let spread = pts
            .iter()
            .map(|p| (p[0] - mx).hypot(p[1] - my))
            .sum::<f64>()
            / n;
        let s = if spread > 0.0 {
            2f64.sqrt() / spread
        } else {
            1.0
        };
        Matrix3::new(s, 0.0, -s * mx, 0.0, s, -s * my, 0.0, 0.0, 1.0)
    };
    let tb = scale(pairs.iter().map(|p| p.0).collect());
    let ti = scale(pairs.iter().map(|p| p.1).collect());
    let mut a = DMatrix::zeros(2 * pairs.len(), 9);
    for (k, (b, i)) in pairs.iter().enumerate() {
        let pb = tb * Vector3::new(b[0], b[1], 1.0);
        let pi = ti * Vector3::new(i[0], i[1], 1.0);
        let (x, y, u, v) = (pb.x, pb.y, pi.x, pi.y);
        let rows = [
            [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u],
            [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v],
        ];
        for (r, row) in rows.iter().enumerate() {
            for (c, value) in row.iter().enumerate() {
                a[(2 * k + r, c)] = *value;
            }
        }
    }
    let svd = (a.transpose() * &a).symmetric_eigen();
    let smallest = svd.eigenvalues.imin();
    let h = svd.eigenvectors.column(smallest);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let hm = ti.try_inverse()? * hn * tb;
    let (h1, h2, h3) = (hm.column(0), hm.column(1), hm.column(2));
    let mut lambda = 1.0 / h1.norm();
    if (h3 * lambda).z < 0.0 {
        lambda = -lambda;
    }
    let (r1, r2) = (h1 * lambda, h2 * lambda);
    let r = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    // The nearest rotation.
    let svd = r.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    let rotation = Rotation3::from_matrix_unchecked(rot);
    Some((rotation.scaled_axis(), Vector3::from(h3 * lambda)))
}

/// The start: the focal length (tried from 0.2 to 6 × the width) whose
/// homography poses, with the coefficients at zero, reproject best.
fn start(kind: Kind, size: [u32; 2], seen: &[Seen], views: usize) -> Option<DVector<f64>> {
    let n = 4 + kind.free();
    let mut best: Option<(f64, DVector<f64>)> = None;
    let width = f64::from(size[0]);
    for k in 0..26 {
        let f = width * 0.2 * 1.15f64.powi(k);
        let mut x = DVector::zeros(n + 6 * views);
        x[0] = f;
        x[1] = f;
        x[2] = width / 2.0;
        x[3] = f64::from(size[1]) / 2.0;
        let problem = Problem {
            kind,
            size,
            seen,
            x: x.clone(),
        };
        let lens = problem.lens(&x)?;
        // A view whose homography fails here starts a metre ahead, facing
        // the camera; its corners then weigh in the median as misses.
        let mut posed = 0;
        for v in 0..views {
            let mine: Vec<&Seen> = seen.iter().filter(|s| s.view == v).collect();
            let (r, t) = match homography_pose(&lens, &mine) {
                Some(pose) => {
                    posed += 1;
                    pose
                }
                None => (Vector3::zeros(), Vector3::new(0.0, 0.0, 1.0)),
            };
            for (i, value) in r.iter().chain(t.iter()).enumerate() {
                x[n + 6 * v + i] = *value;
            }
        }
        if posed < MIN_VIEWS.min(views) {
            continue;
        }
        let mut errors: Vec<f64> = seen
            .iter()
            .map(|s| {
                problem
                    .project(&x, &lens, s)
                    .map_or(f64::INFINITY, |q| (q[0] - s.px[0]).hypot(q[1] - s.px[1]))
            })
            .collect();
        errors.sort_by(f64::total_cmp);
        let median = errors[errors.len() / 2];
        if median.is_finite() && best.as_ref().is_none_or(|b| median < b.0) {
            best = Some((median, x));
        }
    }
    best.map(|b| b.1)
}

/// The corners `keep` marks.
fn kept_corners(all: &[Seen], keep: &[bool]) -> Vec<Seen> {
    all.iter()
        .zip(keep)
        .filter(|&(_, &k)| k)
        .map(|(s, _)| *s)
        .collect()
}

/// The median distance of a 2-D unit Gaussian from its centre, √(2 ln 2).
const RAYLEIGH_MEDIAN: f64 = 1.177_410_022_515_474_7;

/// The most rounds of rejection and refit.
const REJECTION_ROUNDS: usize = 4;

/// Fits `kind` to the corners of `views` (each a [`BoardView`] of `board`)
/// in frames of `size` (width, height).
pub fn calibrate(
    views: &[BoardView],
    board: &Board,
    size: [u32; 2],
    kind: Kind,
) -> Result<Calibration, CalibrationError> {
    if views.len() < MIN_VIEWS {
        return Err(CalibrationError::TooFewViews {
            views: views.len(),
            needed: MIN_VIEWS,
        });
    }
    let all: Vec<Seen> = views
        .iter()
        .enumerate()
        .flat_map(|(v, view)| {
            view.corners.iter().map(move |c| Seen {
                view: v,
                grid: c.grid,
                board: Vector3::from(board.point(c.grid[0], c.grid[1])),
                px: c.corner.position,
                whiten: whitening(c.corner.covariance),
            })
        })
        .collect();
    let x = start(kind, size, &all, views.len()).ok_or(CalibrationError::NoStart)?;
    let solve = |seen: &[Seen], x: DVector<f64>| {
        let problem = Problem {
            kind,
            size,
            seen,
            x,
        };
        let (solved, _) = LevenbergMarquardt::new()
            .with_patience(200)
            .minimize(problem);
        solved.x
    };
    let mut x = solve(&all, x);
    // The rule: a corner whose whitened distance passes OUTLIER_SIGMAS × the
    // residual scale (and OUTLIER_SIGMAS of its own σ) is rejected, the scale
    // being the kept corners' median distance over a 2-D unit Gaussian's
    // (so a few gross misses cannot hide behind the scale they inflate); a
    // view left with fewer than MIN_VIEW_CORNERS cannot fix its own pose
    // and is left out whole. Refitted until the rejections settle.
    let mut keep = vec![true; all.len()];
    for _ in 0..REJECTION_ROUNDS {
        let r = Problem {
            kind,
            size,
            seen: &all,
            x: x.clone(),
        }
        .all_residuals(&x);
        let distance = |k: usize| r[2 * k].hypot(r[2 * k + 1]);
        let mut kept_distances: Vec<f64> =
            (0..all.len()).filter(|&k| keep[k]).map(distance).collect();
        let scale = median(&mut kept_distances).unwrap_or(f64::INFINITY) / RAYLEIGH_MEDIAN;
        let limit = OUTLIER_SIGMAS * scale.max(1.0);
        let mut next: Vec<bool> = (0..all.len()).map(|k| distance(k) <= limit).collect();
        for v in 0..views.len() {
            let here = all
                .iter()
                .zip(&next)
                .filter(|&(s, &k)| k && s.view == v)
                .count();
            if here < MIN_VIEW_CORNERS {
                for (s, k) in all.iter().zip(next.iter_mut()) {
                    if s.view == v {
                        *k = false;
                    }
                }
            }
        }
        if next == keep {
            break;
        }
        keep = next;
        let kept: Vec<Seen> = kept_corners(&all, &keep);
        x = solve(&kept, x);
    }
    let kept = kept_corners(&all, &keep);
    summarize(kind, size, views.len(), &all, &kept, &keep, x)
}

/// The calibration's results at the solution `x`.
fn summarize(
    kind: Kind,
    size: [u32; 2],
    views: usize,
    all: &[Seen],
    kept: &[Seen],
    keep: &[bool],
    x: DVector<f64>,
) -> Result<Calibration, CalibrationError> {
    let problem = Problem {
        kind,
        size,
        seen: kept,
        x: x.clone(),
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
    let j = problem.jacobian().ok_or(CalibrationError::Diverged)?;
    let r = problem.all_residuals(&x);
    let dof = (r.len() as f64 - x.len() as f64).max(1.0);
    let residual_variance = r.norm_squared() / dof;
    let mut information = j.transpose() * &j;
    // A view whose corners were all left out leaves its pose free and
    // unseen: those parameters are decoupled from the rest, so a unit there
    // makes the matrix invertible without touching the intrinsics' block.
    for c in 0..information.ncols() {
        if information[(c, c)] == 0.0 {
            information[(c, c)] = 1.0;
        }
    }
    let inverse = information
        .try_inverse()
        .ok_or(CalibrationError::Diverged)?;
    let n = problem.intrinsics();
    // The corners' noise carried through the fit (their covariances are
    // the noise's); what the model or the corners miss beyond the noise
    // shows in the residual variance and in the cross-validation, not here.
    let covariance = inverse.view((0, 0), (n, n)).into_owned();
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
    })
}

impl Calibration {
    /// The 1σ of the projection (px, the root of the covariance's trace) of the
    /// ray the fitted lens sees at pixel `px`: how far the intrinsics'
    /// uncertainty moves where that direction lands. `None` where the lens
    /// sees nothing.
    pub fn projection_sigma_px(&self, px: [f64; 2]) -> Option<f64> {
        let ray = self.lens.unproject_px(px)?;
        let n = self.covariance.nrows();
        let free = n - 4;
        let coefficients = self.lens.model.projection().coefficients();
        let varied: Vec<f64> = match self.kind {
            Kind::Generic { .. } => coefficients[1..].to_vec(),
            _ => coefficients,
        };
        let mut x: Vec<f64> = vec![
            self.lens.k.fx,
            self.lens.k.fy,
            self.lens.k.cx,
            self.lens.k.cy,
        ];
        x.extend(varied.iter().take(free));
        let project = |x: &[f64]| -> Option<[f64; 2]> {
            let lens = Lens {
                model: self.kind.model(&x[4..])?,
                k: Intrinsics {
                    fx: x[0],
                    fy: x[1],
                    cx: x[2],
                    cy: x[3],
                },
                ..self.lens.clone()
            };
            lens.project_px(ray)
        };
        let base = project(&x)?;
        let mut jac = DMatrix::zeros(2, n);
        for p in 0..n {
            let h = if p < 4 {
                1e-6 * x[p].abs().max(1.0)
            } else {
                1e-7
            };
            let mut moved = x.clone();
            moved[p] += h;
            let q = project(&moved)?;
            jac[(0, p)] = (q[0] - base[0]) / h;
            jac[(1, p)] = (q[1] - base[1]) / h;
        }
        let c = &jac * &self.covariance * jac.transpose();
        Some((c[(0, 0)] + c[(1, 1)]).max(0.0).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_names_parse_as_people_and_gyroflow_write_them() {
        assert_eq!(Kind::parse("fisheye"), Ok(Kind::Fisheye));
        assert_eq!(Kind::parse("OpenCV_Fisheye"), Ok(Kind::Fisheye));
        assert_eq!(Kind::parse("opencv_standard"), Ok(Kind::Standard));
        assert_eq!(Kind::parse("generic"), Ok(Kind::Generic { terms: 5 }));
        assert_eq!(
            Kind::parse("generic_polynomial:8"),
            Ok(Kind::Generic { terms: 8 })
        );
        for bad in [
            "generic:1",
            "generic:13",
            "generic:x",
            "fisheye:4",
            "poly",
            "",
        ] {
            assert!(Kind::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(
            Kind::Generic { terms: 3 }.coefficient_names(),
            ["c0", "c1", "c2"]
        );
    }
}
