//! `LensFunPoly5`: r_d = r·(1 + k₁·r² + k₂·r⁴).

use super::TanPolynomial;
use crate::lens::radial::{self, RadialModel};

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

impl RadialModel for Poly5 {
    const NAME: &'static str = "LensFunPoly5";
    const PROFILE_ID: &'static str = "poly5";
    fn coefficient_list(&self) -> Vec<f64> {
        self.k.to_vec()
    }
    fn limit(&self) -> f64 {
        self.limit
    }
}
