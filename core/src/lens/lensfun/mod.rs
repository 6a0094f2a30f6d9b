//! The Lensfun models Poly3, Poly5 and PTLens.
//!
//! Lensfun itself measures r in units of half the image's smaller side; the
//! proto does not say what r is normalized by. Gyroflow, the consumer, applies
//! these models to normalized camera coordinates (x/z, y/z), so r = tan θ here
//! and the distorted radius is scaled by fx, fy like every other model.

pub mod poly3;
pub mod poly5;
pub mod ptlens;

use std::f64::consts::FRAC_PI_2;

use crate::lens::radial::RadialProfile;

/// A Lensfun model as a polynomial in r = tan θ: ρ = r·f(r). Every such model
/// is a [`RadialProfile`] in θ, inverted in r where it is a plain polynomial.
pub trait TanPolynomial: Send + Sync {
    /// ρ as a function of r.
    fn of_r(&self, r: f64) -> f64;
    /// dρ/dr.
    fn slope_r(&self, r: f64) -> f64;
    /// The terms `(coefficient, power)` beyond the linear one, for the starting guess.
    fn terms(&self) -> Vec<(f64, i32)>;
}

/// A starting r for ρ(r) = rho: the smallest of rho and, for each positive
/// higher term c·rⁿ, the r at which that term alone reaches rho (far out the
/// highest term dominates; near the axis ρ ≈ r).
fn guess(m: &dyn TanPolynomial, rho: f64) -> f64 {
    m.terms()
        .into_iter()
        .filter(|(c, _)| *c > 0.0)
        .map(|(c, n)| (rho / c).powf(1.0 / f64::from(n)))
        .fold(rho, f64::min)
}

impl<T: TanPolynomial> RadialProfile for T {
    fn rho(&self, theta: f64) -> f64 {
        self.of_r(theta.tan())
    }
    /// dρ/dθ = dρ/dr · sec²θ.
    fn drho(&self, theta: f64) -> f64 {
        self.slope_r(theta.tan()) / theta.cos().powi(2)
    }
    fn max_theta(&self) -> f64 {
        MAX_THETA
    }
    fn invert(&self, r: f64, limit: f64) -> Option<(f64, u32)> {
        invert(self, r, limit)
    }
}

/// Inverts a tan-polynomial model in r = tan θ, where it is a plain polynomial
/// (solving in θ near 90° is badly conditioned).
fn invert(m: &dyn TanPolynomial, rho: f64, limit: f64) -> Option<(f64, u32)> {
    if !(rho >= 0.0) || !rho.is_finite() {
        return None;
    }
    if rho == 0.0 {
        return Some((0.0, 0));
    }
    let (r, iterations) = crate::lens::radial::solve_increasing(
        &|r| m.of_r(r),
        &|r| m.slope_r(r),
        rho,
        limit.tan(),
        guess(m, rho),
    )?;
    Some((r.atan(), iterations))
}

/// These models live in x/z, y/z: only rays in front of the camera.
const MAX_THETA: f64 = FRAC_PI_2;
