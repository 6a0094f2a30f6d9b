//! Sub-pixel refinement by Gauss–Newton on interpolated intensities, with the
//! zero-normalized SSD criterion:
//!
//! C(p) = Σ [ (f(x) − f̄) − k·(g(x + p) − ḡ) ]²,  k = Δf / Δg,
//!
//! f the template (image A at whole pixels), g image B read through its cubic
//! B-spline at x + p, f̄ and ḡ the means and Δf, Δg the root sums of squared
//! deviations. The closed-form gain k and the removed means make
//! C = 2Δf²(1 − ZNCC): the criterion ZNCC maximizes, free of gain and offset.
//! Iterating on the intensities rather than on the correlation surface removes
//! the quadratic fit's peak-locking.
//!
//! The step is the efficient second-order one (ESM, Benhimane & Malis): the
//! Jacobian of the residual is the mean of the template's and B's gradients,
//! J = −(∇f(x) + k∇g(x + p)) / 2, Δp = −(JᵀJ)⁻¹ Jᵀ r, p ← p + Δp. It converges
//! in about three steps from the quadratic fit's start, also where the two
//! frames are blurred differently (motion blur changes from frame to frame):
//! there the inverse-compositional step, whose Hessian comes from the template
//! alone, crawls (0.7× per step measured on the demo clip), and the
//! forward-additive one, from B's alone, lands less accurately (RMS 0.0073 px
//! against 0.0068 on shifted speckle). Every template pixel shares p's fraction,
//! so reading B and its gradient is two horizontal and three vertical 4-tap
//! filters over the template. Steps that swing back and forth along a weakly
//! determined direction (a factor −ρ each) are shortened to the swing's fixed
//! point, 1/(1 + ρ) of the step. It stops when a step is below 1/20 of the match's
//! own σ (or 10⁻⁴ px): a further step would move it by far less than its
//! uncertainty.
//!
//! The covariance is s²·H_f⁻¹, with s² = Σ r² / (n − 4) the residual variance
//! (n pixels; two translations, gain and offset fitted; r holds the noise of
//! both images as seen through the fit) and H_f = Σ ∇f ∇fᵀ the template's own
//! gradients at whole pixels (at the optimum k∇g(x + p) ≈ ∇f(x)). Measured on
//! exactly shifted speckle, error/σ has a standard deviation of 1.02.

use nalgebra::{Matrix2, Vector2};

use super::spline::Spline;

/// A refined displacement.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// Displacement, px: content at A(x) is at B(x + d).
    pub displacement: [f64; 2],
    /// Its covariance, px².
    pub covariance: [[f64; 2]; 2],
    /// Residual σ, levels of A.
    pub residual_sigma: f64,
    /// Iterations taken.
    pub iterations: u32,
}

/// Why a refinement failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum RefineError {
    /// The template left the interpolated area.
    #[error("the template moved out of the image")]
    OutOfArea,
    /// The normal equations were singular (no texture).
    #[error("the normal equations are singular (no texture to fix the position)")]
    Singular,
    /// No convergence.
    #[error("no convergence after {0} iterations")]
    NoConvergence(u32),
}

/// Refines `start` for the `side × side` template whose top-left pixel is
/// `origin` in image A (its spline `a`), in image B (its spline `b`, same
/// coordinates).
pub fn refine(
    a: &Spline,
    origin: [usize; 2],
    side: usize,
    b: &Spline,
    start: [f64; 2],
) -> Result<Refined, RefineError> {
    const MAX_ITERATIONS: u32 = 20;
    const STEP_DONE_PX: f64 = 1e-4;
    const STEP_OF_SIGMA: f64 = 0.05;
    let n = side * side;
    let (mut f, mut f_gradients) = (vec![0f32; n], vec![[0f32; 2]; n]);
    let whole = [origin[0] as f64, origin[1] as f64];
    if !a.gradient_grid(whole, side, side, &mut f, &mut f_gradients) {
        return Err(RefineError::OutOfArea);
    }
    let f_mean = f.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64;
    let f: Vec<f64> = f.iter().map(|&v| f64::from(v) - f_mean).collect();
    let f_deviation = f.iter().map(|v| v * v).sum::<f64>().sqrt();
    let h_f = f_gradients.iter().fold(Matrix2::zeros(), |h, g| {
        let g = Vector2::new(f64::from(g[0]), f64::from(g[1]));
        h + g * g.transpose()
    });
    let h_f_inverse = h_f.try_inverse().ok_or(RefineError::Singular)?;
    if !(f_deviation > 0.0) {
        return Err(RefineError::Singular);
    }
    let (mut g, mut gradients) = (vec![0f32; n], vec![[0f32; 2]; n]);
    let mut p = start;
    let mut previous_step: Option<Vector2<f64>> = None;
    for iteration in 1..=MAX_ITERATIONS {
        let corner = [origin[0] as f64 + p[0], origin[1] as f64 + p[1]];
        if !b.gradient_grid(corner, side, side, &mut g, &mut gradients) {
            return Err(RefineError::OutOfArea);
        }
        let g_mean = g.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64;
        let g_deviation = g
            .iter()
            .map(|&v| (f64::from(v) - g_mean).powi(2))
            .sum::<f64>()
            .sqrt();
        if !(g_deviation > 0.0) {
            return Err(RefineError::Singular);
        }
        let k = f_deviation / g_deviation;
        let ([mut hxx, mut hxy, mut hyy], [mut bx, mut by], mut rss) = ([0.0; 3], [0.0; 2], 0.0);
        for (((fv, gv), grad), f_grad) in f.iter().zip(&g).zip(&gradients).zip(&f_gradients) {
            let r = fv - k * (f64::from(*gv) - g_mean);
            let (jx, jy) = (
                -0.5 * (f64::from(f_grad[0]) + k * f64::from(grad[0])),
                -0.5 * (f64::from(f_grad[1]) + k * f64::from(grad[1])),
            );
            hxx += jx * jx;
            hxy += jx * jy;
            hyy += jy * jy;
            bx += jx * r;
            by += jy * r;
            rss += r * r;
        }
        let h_inverse = Matrix2::new(hxx, hxy, hxy, hyy)
            .try_inverse()
            .ok_or(RefineError::Singular)?;
        let mut step = -(h_inverse * Vector2::new(bx, by));
        // Where the frames differ by more than a shift (rotation, changing blur)
        // along a weakly determined direction, the steps can swing back and forth,
        // each a factor ρ of the last: then the fixed point is 1/(1 + ρ) of the way.
        if let Some(previous) = previous_step {
            let rho = -step.dot(&previous) / previous.norm_squared();
            if rho > 0.25 {
                step /= 1.0 + rho.min(4.0);
            }
        }
        previous_step = Some(step);
        p = [p[0] + step[0], p[1] + step[1]];
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(RefineError::Singular);
        }
        let s2 = rss / (n as f64 - 4.0);
        let c = h_f_inverse * s2;
        // Done once the step is small beside the match's own σ (or absolutely small):
        // further steps would move it by much less than its uncertainty.
        let sigma_min = c[(0, 0)].min(c[(1, 1)]).max(0.0).sqrt();
        if step[0].hypot(step[1]) < (STEP_OF_SIGMA * sigma_min).max(STEP_DONE_PX) {
            return Ok(Refined {
                displacement: p,
                covariance: [[c[(0, 0)], c[(0, 1)]], [c[(1, 0)], c[(1, 1)]]],
                residual_sigma: s2.sqrt(),
                iterations: iteration,
            });
        }
    }
    Err(RefineError::NoConvergence(MAX_ITERATIONS))
}
