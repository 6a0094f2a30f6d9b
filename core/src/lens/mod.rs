//! Lens math shared by the checker and the lens tools: coefficient layouts of
//! each distortion model, the `GenericPolynomial` projection, and the focal
//! length relation between millimetres and pixels.

pub mod generic;

use crate::schema::LensData;
use crate::schema::lens_data::Distortion;

/// The coefficients of a distortion variant (empty for `NoDistortion`).
pub fn coefficients(d: &Distortion) -> &[f32] {
    match d {
        Distortion::NoDistortion(_) => &[],
        Distortion::OpencvFisheye(c) => &c.coefficients,
        Distortion::OpencvStandard(c) => &c.coefficients,
        Distortion::LensfunPoly3(c) => &c.coefficients,
        Distortion::LensfunPoly5(c) => &c.coefficients,
        Distortion::LensfunPtlens(c) => &c.coefficients,
        Distortion::GenericPolynomial(c) => &c.coefficients,
    }
}

/// The coefficient counts a model allows, per the proto; `None` for any count.
pub fn allowed_coefficient_counts(d: &Distortion) -> Option<&'static [usize]> {
    match d {
        Distortion::NoDistortion(_) => Some(&[0]),
        Distortion::OpencvFisheye(_) => Some(&[4]),
        Distortion::OpencvStandard(_) => Some(&[4, 5, 8, 12, 14]),
        Distortion::LensfunPoly3(_) => Some(&[1]),
        Distortion::LensfunPoly5(_) => Some(&[2]),
        Distortion::LensfunPtlens(_) => Some(&[3]),
        Distortion::GenericPolynomial(_) => None,
    }
}

/// fx, fy, cx, cy of a row-major 3×3 intrinsic matrix, if it has 9 values.
pub fn intrinsics(lens: &LensData) -> Option<[f64; 4]> {
    let k = &lens.camera_intrinsic_matrix;
    (k.len() == 9).then(|| [k[0], k[4], k[2], k[5]].map(f64::from))
}

/// `f_x_pixels = focal_length_mm · output_width / sensor_width_used_mm`, where
/// `sensor_width_used_mm = pixel_pitch_x_nm · crop_width / 1e6` (the proto's
/// RELATIONSHIP TO camera_intrinsic_matrix).
pub fn focal_px_from_mm(
    focal_length_mm: f64,
    output_width_px: f64,
    pixel_pitch_x_nm: f64,
    crop_width_px: f64,
) -> f64 {
    focal_length_mm * output_width_px / (pixel_pitch_x_nm * crop_width_px / 1e6)
}
