//! Sub-pixel refinement by inverse-compositional Gauss–Newton (IC-GN) on
//! interpolated intensities, with the zero-normalized SSD criterion:
//!
//! C(p) = Σ [ (f(x) − f̄) − k·(g(x + p) − ḡ) ]²,  k = Δf / Δg,
//!
//! f the template (image A at whole pixels), g image B read through its cubic
//! B-spline at x + p, f̄ and ḡ the means and Δf, Δg the root sums of squares of
//! the deviations. Fitting the gain and offset this way makes the cost the one
//! ZNCC maximizes; iterating on the intensities instead of on the correlation
//! surface removes the quadratic fit's peak-locking.
//!
//! The inverse-compositional step linearizes the template, not B: the step Δp
//! minimizing Σ [f(x + Δp) − f̄ − k·(g(x + p) − ḡ)]² is
//! Δp = −H⁻¹ Σ ∇f(x)·r(x), H = Σ ∇f ∇fᵀ, and the warp is composed with its
//! inverse, p ← p − Δp (translation). H and ∇f are computed once per match, and
//! since every template pixel shares p's fraction, B is resampled with one set of
//! spline weights: an iteration costs a separable 4-tap filter over the template.
//!
//! The covariance is s²·H⁻¹, with s² = Σ r² / (n − 4) the residual variance
//! (n pixels; two translations, gain and offset fitted): at the optimum
//! ∂r/∂p = −k∇g ≈ −∇f, and r holds the noise of both images as seen through the fit.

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

/// The template's values less their mean, their gradients, and the inverse of
/// H = Σ ∇f ∇fᵀ: what IC-GN computes once per match.
struct Template {
    centred: Vec<f64>,
    gradients: Vec<[f64; 2]>,
    deviation: f64,
    h_inverse: Matrix2<f64>,
}

impl Template {
    fn new(a: &Spline, origin: [usize; 2], side: usize) -> Result<Self, RefineError> {
        let n = side * side;
        let (mut values, mut gradients) = (vec![0.0; n], vec![[0.0; 2]; n]);
        if !a.gradient_grid(origin, side, side, &mut values, &mut gradients) {
            return Err(RefineError::OutOfArea);
        }
        let h = gradients.iter().fold(Matrix2::zeros(), |h, g| {
            let g = Vector2::new(g[0], g[1]);
            h + g * g.transpose()
        });
        let mean = values.iter().sum::<f64>() / n as f64;
        let centred: Vec<f64> = values.iter().map(|v| v - mean).collect();
        let deviation = centred.iter().map(|v| v * v).sum::<f64>().sqrt();
        let h_inverse = h.try_inverse().ok_or(RefineError::Singular)?;
        if !(deviation > 0.0) {
            return Err(RefineError::Singular);
        }
        Ok(Self {
            centred,
            gradients,
            deviation,
            h_inverse,
        })
    }
}

/// Refines `start` for the `side × side` template of image A (its spline `a`)
/// whose top-left pixel is `origin`, in image B (its spline `b`).
pub fn refine(
    a: &Spline,
    origin: [usize; 2],
    side: usize,
    b: &Spline,
    start: [f64; 2],
) -> Result<Refined, RefineError> {
    const MAX_ITERATIONS: u32 = 12;
    const STEP_DONE_PX: f64 = 1e-4;
    let template = Template::new(a, origin, side)?;
    let n = side * side;
    let mut g = vec![0.0; n];
    let mut p = start;
    for iteration in 1..=MAX_ITERATIONS {
        let corner = [origin[0] as f64 + p[0], origin[1] as f64 + p[1]];
        if !b.sample_grid(corner, side, side, &mut g) {
            return Err(RefineError::OutOfArea);
        }
        let mean = g.iter().sum::<f64>() / n as f64;
        let deviation = g
            .iter()
            .map(|v| (v - mean) * (v - mean))
            .sum::<f64>()
            .sqrt();
        if !(deviation > 0.0) {
            return Err(RefineError::Singular);
        }
        let k = template.deviation / deviation;
        let (mut gradient_sum, mut rss) = (Vector2::zeros(), 0.0);
        for ((f, grad), v) in template.centred.iter().zip(&template.gradients).zip(&g) {
            let r = f - k * (v - mean);
            gradient_sum += Vector2::new(grad[0], grad[1]) * r;
            rss += r * r;
        }
        let step = -(template.h_inverse * gradient_sum);
        p = [p[0] - step[0], p[1] - step[1]];
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(RefineError::Singular);
        }
        if step[0].hypot(step[1]) < STEP_DONE_PX {
            let s2 = rss / (n as f64 - 4.0);
            let c = template.h_inverse * s2;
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
