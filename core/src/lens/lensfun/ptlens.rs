//! `LensFunPTLens`: r_d = r·(a·r³ + b·r² + c·r + 1).

use super::TanPolynomial;
use crate::lens::radial::{self, RadialModel};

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

impl RadialModel for PtLens {
    const NAME: &'static str = "LensFunPTLens";
    const PROFILE_ID: &'static str = "ptlens";
    fn coefficient_list(&self) -> Vec<f64> {
        self.abc.to_vec()
    }
    fn limit(&self) -> f64 {
        self.limit
    }
}
