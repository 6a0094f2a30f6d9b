//! How uncertain a fitted lens is: the intrinsics' covariance from the fit's
//! information matrix, and the projection's 1σ it gives at any pixel.

use levenberg_marquardt::LeastSquaresProblem;
use nalgebra::{DMatrix, DVector};

use super::kind::Kind;
use super::problem::Problem;
use crate::lens::{Intrinsics, Lens};

/// The intrinsics' covariance (fx, fy, cx, cy, then the coefficients) at the
/// solution `x` of `problem`, the residual variance, and the line delay's
/// variance when it is fitted (µs²); `None` when the information matrix
/// cannot be inverted.
pub(super) fn intrinsics_covariance(
    problem: &Problem<'_>,
    x: &DVector<f64>,
) -> Option<(DMatrix<f64>, f64, Option<f64>)> {
    let j = problem.jacobian()?;
    let r = problem.all_residuals(x);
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
    let inverse = information.try_inverse()?;
    let n = problem.intrinsics();
    // The corners' noise carried through the fit (their covariances are
    // the noise's); what the model or the corners miss beyond the noise
    // shows in the residual variance and in the cross-validation, not here.
    let covariance = inverse.view((0, 0), (n, n)).into_owned();
    let line_delay = problem.line_delay_index().map(|k| inverse[(k, k)]);
    Some((covariance, residual_variance, line_delay))
}

/// The 1σ of the projection (px, the root of the covariance's trace) of the
/// ray `lens` (a fit of `kind` whose intrinsics have `covariance`) sees at
/// pixel `px`: how far the intrinsics' uncertainty moves where that
/// direction lands. `None` where the lens sees nothing.
pub fn projection_sigma_px(
    kind: Kind,
    lens: &Lens,
    covariance: &DMatrix<f64>,
    px: [f64; 2],
) -> Option<f64> {
    let ray = lens.unproject_px(px)?;
    let n = covariance.nrows();
    let free = n - 4;
    let coefficients = lens.model.projection().coefficients();
    let varied: Vec<f64> = match kind {
        Kind::Generic { .. } => coefficients[1..].to_vec(),
        _ => coefficients,
    };
    let mut x: Vec<f64> = vec![lens.k.fx, lens.k.fy, lens.k.cx, lens.k.cy];
    x.extend(varied.iter().take(free));
    let project = |x: &[f64]| -> Option<[f64; 2]> {
        let lens = Lens {
            model: kind.model(&x[4..])?,
            k: Intrinsics {
                fx: x[0],
                fy: x[1],
                cx: x[2],
                cy: x[3],
            },
            ..lens.clone()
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
    let c = &jac * covariance * jac.transpose();
    Some((c[(0, 0)] + c[(1, 1)]).max(0.0).sqrt())
}
