//! The one trait every distortion model implements.

/// A lens distortion model between camera rays and normalized image points
/// (image points before the intrinsic matrix: pixel = (fx·x + cx, fy·y + cy)).
pub trait Projection: Send + Sync {
    /// The proto variant name, e.g. `OpenCVFisheye`.
    fn name(&self) -> &'static str;
    /// The Gyroflow lens-profile model id, e.g. `opencv_fisheye`.
    fn profile_id(&self) -> &'static str;
    /// The coefficients in the proto's layout.
    fn coefficients(&self) -> Vec<f64>;
    /// Ray (camera coordinates, +z forward) → normalized image point; `None`
    /// past the model's radial limit or behind the camera.
    fn project(&self, ray: [f64; 3]) -> Option<[f64; 2]>;
    /// Normalized image point → unit ray and the iterations the inverse took;
    /// `None` outside the usable field of view. Never loops.
    fn unproject(&self, point: [f64; 2]) -> Option<([f64; 3], u32)>;
    /// The angle (radians) up to which the model is usable: where its radial
    /// profile stops increasing, or, for a model with non-radial terms, where its
    /// map starts to fold over (whichever comes first).
    fn radial_limit(&self) -> f64;
    /// The radial profile ρ(θ) (for non-radial models, its radial part).
    fn radius(&self, theta: f64) -> f64;
}

/// A ray at angle `theta` from the axis, along azimuth `phi`.
pub fn ray_at(theta: f64, phi: f64) -> [f64; 3] {
    [
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    ]
}

/// The angle of a ray from the optical axis.
pub fn angle_of(ray: [f64; 3]) -> f64 {
    ray[0].hypot(ray[1]).atan2(ray[2])
}
