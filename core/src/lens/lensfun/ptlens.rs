//! `LensFunPTLens`: r_d = r·(a·r³ + b·r² + c·r + 1).

use super::{MAX_THETA, TanPolynomial, drho, rho};
use crate::lens::projection::Projection;
use crate::lens::radial::{self, RadialProfile};

/// The PTLens model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PtLens {
    /// a, b, c.
    pub abc: [f64; 3],
    limit: f64,
}

impl PtLens {
    /// The model with coefficients a, b, c.
    pub fn new(abc: [f64; 3]) -> Self {
        let mut m = Self { abc, limit: 0.0 };
        m.limit = radial::radial_limit(&m);
        m
    }
}

impl TanPolynomial for PtLens {
    fn of_r(&self, r: f64) -> f64 {
        let [a, b, c] = self.abc;
        r * (1.0 + r * (c + r * (b + r * a)))
    }
    fn slope_r(&self, r: f64) -> f64 {
        let [a, b, c] = self.abc;
        1.0 + r * (2.0 * c + r * (3.0 * b + r * 4.0 * a))
    }
    fn terms(&self) -> Vec<(f64, i32)> {
        vec![(self.abc[2], 2), (self.abc[1], 3), (self.abc[0], 4)]
    }
}

impl RadialProfile for PtLens {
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

impl Projection for PtLens {
    fn name(&self) -> &'static str {
        "LensFunPTLens"
    }
    fn profile_id(&self) -> &'static str {
        "ptlens"
    }
    fn coefficients(&self) -> Vec<f64> {
        self.abc.to_vec()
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
