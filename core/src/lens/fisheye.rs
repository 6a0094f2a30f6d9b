//! `OpenCVFisheye`: θ_d = θ·(1 + k₁θ² + k₂θ⁴ + k₃θ⁶ + k₄θ⁸), ρ = θ_d
//! (OpenCV's `cv::fisheye` model, exactly 4 coefficients).

use super::radial::{self, RadialModel, RadialProfile};

/// The OpenCV fisheye model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fisheye {
    /// k₁..k₄.
    pub k: [f64; 4],
    limit: f64,
}

impl Fisheye {
    /// The model with coefficients k₁..k₄.
    pub fn new(k: [f64; 4]) -> Self {
        let mut m = Self { k, limit: 0.0 };
        m.limit = radial::radial_limit(&m);
        m
    }
}

impl RadialProfile for Fisheye {
    fn rho(&self, t: f64) -> f64 {
        let t2 = t * t;
        let [k1, k2, k3, k4] = self.k;
        t * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
    }
    fn drho(&self, t: f64) -> f64 {
        let t2 = t * t;
        let [k1, k2, k3, k4] = self.k;
        1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)))
    }
    fn max_theta(&self) -> f64 {
        std::f64::consts::PI
    }
}

impl RadialModel for Fisheye {
    const NAME: &'static str = "OpenCVFisheye";
    const PROFILE_ID: &'static str = "opencv_fisheye";
    fn coefficient_list(&self) -> Vec<f64> {
        self.k.to_vec()
    }
    fn limit(&self) -> f64 {
        self.limit
    }
}
