//! The calibration's least-squares problem for the `levenberg-marquardt`
//! crate: x = fx, fy, cx, cy, the model's coefficients, then each view's
//! rotation vector and translation (then, for a rolling shutter, the line
//! delay, µs: [`super::motion`]); each corner's residual whitened by its
//! covariance, so a unit residual is one σ.

use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DMatrix, DVector, Dyn, Owned, Rotation3, Vector3};

use super::kind::Kind;
use super::motion::Motion;
use crate::lens::{Intrinsics, Lens};

/// The fewest views a calibration takes.
pub const MIN_VIEWS: usize = 3;

/// One corner as the fit sees it.
#[derive(Debug, Clone, Copy)]
pub(super) struct Seen {
    pub(super) view: usize,
    pub(super) grid: [u32; 2],
    pub(super) board: Vector3<f64>,
    pub(super) px: [f64; 2],
    /// Its line's readout position from the frame's middle line, lines (0
    /// when the views are not timed).
    pub(super) line: f64,
    /// W with WᵀW = Σ⁻¹: the residual whitened is W·e.
    pub(super) whiten: [[f64; 2]; 2],
}

/// The least-squares problem: x = fx, fy, cx, cy, coefficients, then each
/// view's rotation vector and translation, and with `motion` the line
/// delay last.
#[derive(Clone)]
pub(super) struct Problem<'a> {
    pub(super) kind: Kind,
    pub(super) size: [u32; 2],
    pub(super) seen: &'a [Seen],
    pub(super) x: DVector<f64>,
    /// How the views move within their frames (a rolling shutter), or
    /// `None` when every line of a view sees one pose.
    pub(super) motion: Option<&'a Motion>,
}

/// A residual for a corner the lens cannot project: large, finite.
const UNPROJECTABLE: f64 = 1e4;

impl Problem<'_> {
    pub(super) fn intrinsics(&self) -> usize {
        4 + self.kind.free()
    }

    pub(super) fn lens(&self, x: &DVector<f64>) -> Option<Lens> {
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

    pub(super) fn pose(&self, x: &DVector<f64>, view: usize) -> (Rotation3<f64>, Vector3<f64>) {
        let at = self.intrinsics() + 6 * view;
        let r = Vector3::new(x[at], x[at + 1], x[at + 2]);
        let t = Vector3::new(x[at + 3], x[at + 4], x[at + 5]);
        (Rotation3::new(r), t)
    }

    /// Where the line delay (µs) is in x, when it is fitted.
    pub(super) fn line_delay_index(&self) -> Option<usize> {
        self.motion.map(|_| self.x.len() - 1)
    }

    /// The board's pose when the line of `s` was read.
    fn pose_seen(&self, x: &DVector<f64>, s: &Seen) -> (Rotation3<f64>, Vector3<f64>) {
        match self.motion {
            Some(motion) => {
                let tau = x[x.len() - 1] * 1e-6 * s.line;
                motion.pose_at(s.view, tau, |v| self.pose(x, v))
            }
            None => self.pose(x, s.view),
        }
    }

    /// The projection of `s` under `x`, px.
    pub(super) fn project(&self, x: &DVector<f64>, lens: &Lens, s: &Seen) -> Option<[f64; 2]> {
        let (r, t) = self.pose_seen(x, s);
        let p = r * s.board + t;
        if !(p.z > 0.0) {
            return None;
        }
        lens.project_px([p.x, p.y, p.z])
    }

    /// The whitened residual of `s` under `x`.
    pub(super) fn residual(&self, x: &DVector<f64>, lens: Option<&Lens>, s: &Seen) -> [f64; 2] {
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

    pub(super) fn all_residuals(&self, x: &DVector<f64>) -> DVector<f64> {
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
        } else if Some(j) == self.line_delay_index() {
            1e-3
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
        // The intrinsics and the line delay move every corner; a view's
        // pose only its own and (moving) its neighbours' in time.
        for p in (0..self.intrinsics()).chain(self.line_delay_index()) {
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
            let knots: Vec<usize> = match self.motion {
                Some(motion) => motion.knots(s.view).collect(),
                None => vec![s.view],
            };
            let columns = knots.iter().flat_map(|v| {
                let first = self.intrinsics() + 6 * v;
                first..first + 6
            });
            for p in columns {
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
pub(super) fn whitening(c: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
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
