//! `LensFunPoly5`: r_d = r·(1 + k₁·r² + k₂·r⁴).

use super::{MAX_THETA, TanPolynomial, drho, rho};
use crate::lens::projection::Projection;
use crate::lens::radial::{self, RadialProfile};

/// The Poly5 model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly5 {
    /// k₁, k₂.
    pub k: [f64; 2],
    limit: f64,
}

impl Poly5 {
    /// The model with coefficients k₁, k₂.
    pub fn new(k: [f64; 2]) -> Self {
        let mut m = Self { k, limit: 0.0 };
        m.limit = radial::radial_limit(&m);
        m
    }
}

impl TanPolynomial for Poly5 {
    fn of_r(&self, r: f64) -> f64 {
        let r2 = r * r;
        r * (1.0 + r2 * (self.k[0] + r2 * self.k[1]))
    }
    fn slope_r(&self, r: f64) -> f64 {
        let r2 = r * r;
        1.0 + r2 * (3.0 * self.k[0] + 5.0 * r2 * self.k[1])
    }
    fn terms(&self) -> Vec<(f64, i32)> {
        vec![(self.k[0], 3), (self.k[1], 5)]
    }
}

impl RadialProfile for Poly5 {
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

impl Projection for Poly5 {
    fn name(&self) -> &'static str {
        "LensFunPoly5"
    }
    fn profile_id(&self) -> &'static str {
        "poly5"
    }
    fn coefficients(&self) -> Vec<f64> {
        self.k.to_vec()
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
