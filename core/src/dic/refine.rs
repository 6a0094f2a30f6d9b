//! Sub-pixel refinement by Gauss–Newton on interpolated intensities: the
//! displacement d, a gain α and an offset β minimizing
//! Σ (α·T(x) + β − B(x + d))² over the template, B read through its cubic
//! B-spline (value and gradient). Fitting the gain and offset makes the cost the
//! zero-normalized SSD, the same criterion ZNCC maximizes; iterating on the
//! intensities rather than on the correlation surface removes the quadratic
//! fit's peak-locking.
//!
//! The covariance is s²·(JᵀJ)⁻¹ (the displacement block), with s² the residual
//! variance over n − 4 degrees of freedom: the noise of both images, as seen
//! through the fit.

use nalgebra::{Matrix4, Vector4};

use super::gray::GrayImage;
use super::spline::Spline;

/// A refined displacement.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// Displacement, px: content at A(x) is at B(x + d).
    pub displacement: [f64; 2],
    /// Its covariance, px².
    pub covariance: [[f64; 2]; 2],
    /// Gain α and offset β of B against the template.
    pub gain_offset: [f64; 2],
    /// Residual σ, levels.
    pub residual_sigma: f64,
    /// Iterations taken.
    pub iterations: u32,
}

/// Why a refinement failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum RefineError {
    /// The template left the interpolated area.
    #[error("the template moved out of the search area")]
    OutOfArea,
    /// The normal equations were singular (no texture).
    #[error("the normal equations are singular (no texture to fix the position)")]
    Singular,
    /// No convergence.
    #[error("no convergence after {0} iterations")]
    NoConvergence(u32),
}

/// Refines `start` for `template`, whose top-left pixel is at `origin` in the
/// coordinates of `spline` (a patch of image B).
pub fn refine(
    template: &GrayImage,
    spline: &Spline,
    origin: [f64; 2],
    start: [f64; 2],
) -> Result<Refined, RefineError> {
    const MAX_ITERATIONS: u32 = 12;
    const STEP_DONE_PX: f64 = 1e-4;
    let mut d = start;
    let (mut gain, mut offset) = (1.0, 0.0);
    for iteration in 1..=MAX_ITERATIONS {
        let mut jtj = Matrix4::zeros();
        let mut jtr = Vector4::zeros();
        let mut rss = 0.0;
        for j in 0..template.height {
            for i in 0..template.width {
                let (x, y) = (origin[0] + i as f64 + d[0], origin[1] + j as f64 + d[1]);
                if !spline.contains(x, y) {
                    return Err(RefineError::OutOfArea);
                }
                let (b, g) = spline.sample(x, y);
                let t = f64::from(template.at(i, j));
                let r = gain * t + offset - b;
                let jac = Vector4::new(-g[0], -g[1], t, 1.0);
                jtj += jac * jac.transpose();
                jtr += jac * r;
                rss += r * r;
            }
        }
        let inverse = jtj.try_inverse().ok_or(RefineError::Singular)?;
        let step = -inverse * jtr;
        d = [d[0] + step[0], d[1] + step[1]];
        gain += step[2];
        offset += step[3];
        if step[0].hypot(step[1]) < STEP_DONE_PX {
            let n = (template.width * template.height) as f64;
            let s2 = rss / (n - 4.0);
            return Ok(Refined {
                displacement: d,
                covariance: [
                    [s2 * inverse[(0, 0)], s2 * inverse[(0, 1)]],
                    [s2 * inverse[(1, 0)], s2 * inverse[(1, 1)]],
                ],
                gain_offset: [gain, offset],
                residual_sigma: s2.sqrt(),
                iterations: iteration,
            });
        }
    }
    Err(RefineError::NoConvergence(MAX_ITERATIONS))
}
