//! `GenericPolynomial`: ρ(θ) = Σ cᵢ θ^(i+1), a dimensionless normalized radius
//! that each axis scales by its own pixel focal length.

use super::projection::Projection;
use super::radial::{self, RadialProfile};

/// The generic polynomial model.
#[derive(Debug, Clone, PartialEq)]
pub struct Generic {
    /// c₀, c₁, …: the coefficient of θ^(i+1) at index i.
    pub c: Vec<f64>,
    limit: f64,
}

impl Generic {
    /// The model with coefficients `c` (c₀ first).
    pub fn new(c: Vec<f64>) -> Self {
        let mut m = Self { c, limit: 0.0 };
        m.limit = radial::radial_limit(&m);
        m
    }
}

/// Σ cᵢ θ^(i+1), by Horner.
pub fn radius(c: &[f64], theta: f64) -> f64 {
    theta * c.iter().rev().fold(0.0, |acc, &ci| acc * theta + ci)
}

/// d/dθ Σ cᵢ θ^(i+1).
pub fn slope(c: &[f64], theta: f64) -> f64 {
    c.iter()
        .enumerate()
        .rev()
        .fold(0.0, |acc, (i, &ci)| acc * theta + (i as f64 + 1.0) * ci)
}

impl RadialProfile for Generic {
    fn rho(&self, theta: f64) -> f64 {
        radius(&self.c, theta)
    }
    fn drho(&self, theta: f64) -> f64 {
        slope(&self.c, theta)
    }
    fn max_theta(&self) -> f64 {
        std::f64::consts::PI
    }
}

impl Projection for Generic {
    fn name(&self) -> &'static str {
        "GenericPolynomial"
    }
    fn profile_id(&self) -> &'static str {
        "generic_polynomial"
    }
    fn coefficients(&self) -> Vec<f64> {
        self.c.clone()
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
        self.rho(theta)
    }
}
