//! `LensFunPoly3`: r_d = r·(1 + k₁·r²).

use super::{MAX_THETA, TanPolynomial, drho, rho};
use crate::lens::projection::Projection;
use crate::lens::radial::{self, RadialProfile};

/// The Poly3 model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly3 {
    /// k₁.
    pub k1: f64,
    limit: f64,
}

impl Poly3 {
    /// The model with coefficient k₁.
    pub fn new(k1: f64) -> Self {
        let mut m = Self { k1, limit: 0.0 };
        m.limit = radial::radial_limit(&m);
        m
    }
}

impl TanPolynomial for Poly3 {
    fn of_r(&self, r: f64) -> f64 {
        r * (1.0 + self.k1 * r * r)
    }
    fn slope_r(&self, r: f64) -> f64 {
        1.0 + 3.0 * self.k1 * r * r
    }
    fn terms(&self) -> Vec<(f64, i32)> {
        vec![(self.k1, 3)]
    }
}

impl RadialProfile for Poly3 {
    fn rho(&self, theta: f64) -> f64 {
        rho(self, theta)
    }
    fn drho(&self, theta: f64) -> f64 {
        drho(self, theta)
    }
    fn max_theta(&self) -> f64 {
        MAX_THETA
    }
    fn invert(&self, r: f64, limit: f64) -> Option<(f64, u32)> {
        super::invert(self, r, limit)
    }
}

impl Projection for Poly3 {
    fn name(&self) -> &'static str {
        "LensFunPoly3"
    }
    fn profile_id(&self) -> &'static str {
        "poly3"
    }
    fn coefficients(&self) -> Vec<f64> {
        vec![self.k1]
    }
    fn project(&self, ray: [f64; 3]) -> Option<[f64; 2]> {
        radial::project(self, ray, self.limit)
    }
    fn unproject(&self, point: [f64; 2]) -> Option<([f64; 3], u32)> {
        radial::unproject(self, point, self.limit)
    }
    fn radial_limit(&self) -> f64 {
        self.limit
    }
    fn radius(&self, theta: f64) -> f64 {
        RadialProfile::rho(self, theta)
    }
}
