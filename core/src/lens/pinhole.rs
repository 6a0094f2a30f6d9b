//! `NoDistortion`: the pinhole (rectilinear) projection ρ = tan θ.

use super::projection::Projection;
use super::radial::{self, RadialProfile};

/// The pinhole model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pinhole;

impl RadialProfile for Pinhole {
    fn rho(&self, theta: f64) -> f64 {
        theta.tan()
    }
    fn drho(&self, theta: f64) -> f64 {
        1.0 / theta.cos().powi(2)
    }
    fn max_theta(&self) -> f64 {
        std::f64::consts::FRAC_PI_2
    }
}

/// Where the pinhole is taken to end: a ray at 89.9° already lands 570 focal lengths out.
const PINHOLE_LIMIT: f64 = 89.9 * std::f64::consts::PI / 180.0;

impl Projection for Pinhole {
    fn name(&self) -> &'static str {
        "NoDistortion"
    }
    fn profile_id(&self) -> &'static str {
        "opencv_standard"
    }
    fn coefficients(&self) -> Vec<f64> {
        Vec::new()
    }
    fn project(&self, ray: [f64; 3]) -> Option<[f64; 2]> {
        (ray[2] > 0.0).then(|| [ray[0] / ray[2], ray[1] / ray[2]])
    }
    fn unproject(&self, point: [f64; 2]) -> Option<([f64; 3], u32)> {
        let n = (point[0] * point[0] + point[1] * point[1] + 1.0).sqrt();
        Some(([point[0] / n, point[1] / n, 1.0 / n], 0))
    }
    fn radial_limit(&self) -> f64 {
        PINHOLE_LIMIT
    }
    fn radius(&self, theta: f64) -> f64 {
        radial::RadialProfile::rho(self, theta)
    }
}
