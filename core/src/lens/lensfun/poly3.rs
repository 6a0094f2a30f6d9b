//! `LensFunPoly3`: r_d = r·(1 + k₁·r²).

use super::TanPolynomial;
use crate::lens::radial::{self, RadialModel};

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

impl RadialModel for Poly3 {
    const NAME: &'static str = "LensFunPoly3";
    const PROFILE_ID: &'static str = "poly3";
    fn coefficient_list(&self) -> Vec<f64> {
        vec![self.k1]
    }
    fn limit(&self) -> f64 {
        self.limit
    }
}
