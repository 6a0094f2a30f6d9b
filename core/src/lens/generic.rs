//! `GenericPolynomial`: ρ(θ) = Σ cᵢ θ^(i+1), a dimensionless normalized radius
//! that each axis scales by its own pixel focal length.

use super::radial::{self, RadialModel, RadialProfile};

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

impl RadialModel for Generic {
    const NAME: &'static str = "GenericPolynomial";
    const PROFILE_ID: &'static str = "generic_polynomial";
    fn coefficient_list(&self) -> Vec<f64> {
        self.c.clone()
    }
    fn limit(&self) -> f64 {
        self.limit
    }
}
