//! What `gyrolens lens show` reports about a lens.

use serde::Serialize;

use super::Lens;
use super::check::{
    Normalization, ReferenceDistance, SensorGeometry, normalization, reference_distances,
};

/// Full angles of view, degrees (`None` where an edge is outside the model).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FieldOfView {
    /// Between the left and right edge midpoints.
    pub horizontal_deg: Option<f64>,
    /// Between the top and bottom edge midpoints.
    pub vertical_deg: Option<f64>,
    /// Between opposite corners.
    pub diagonal_deg: Option<f64>,
    /// The farthest corner's angle from the optical axis.
    pub corner_half_angle_deg: f64,
}

/// A lens, described.
#[derive(Debug, Clone, Serialize)]
pub struct LensSummary {
    /// Model name.
    pub model: &'static str,
    /// Coefficients.
    pub coefficients: Vec<f64>,
    /// fx, px.
    pub fx: f64,
    /// fy, px.
    pub fy: f64,
    /// cx, px.
    pub cx: f64,
    /// cy, px.
    pub cy: f64,
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Focal length, mm.
    pub focal_length_mm: Option<f64>,
    /// Angles of view.
    pub field_of_view: FieldOfView,
    /// Where the model stops being usable, degrees.
    pub radial_limit_deg: f64,
    /// Reference projections, nearest first.
    pub references: Vec<ReferenceDistance>,
    /// For GenericPolynomial: the normalization checks.
    pub normalization: Option<Normalization>,
}

fn angle_between(lens: &Lens, a: [f64; 2], b: [f64; 2]) -> Option<f64> {
    let (ra, rb) = (lens.unproject_px(a)?, lens.unproject_px(b)?);
    let dot: f64 = (0..3).map(|k| ra[k] * rb[k]).sum();
    Some(dot.clamp(-1.0, 1.0).acos().to_degrees())
}

/// Describes `lens`.
pub fn summarize(lens: &Lens, sensor: Option<SensorGeometry>) -> LensSummary {
    let (w, h) = (f64::from(lens.width), f64::from(lens.height));
    let p = lens.model.projection();
    let field_of_view = FieldOfView {
        horizontal_deg: angle_between(lens, [0.0, lens.k.cy], [w, lens.k.cy]),
        vertical_deg: angle_between(lens, [lens.k.cx, 0.0], [lens.k.cx, h]),
        diagonal_deg: angle_between(lens, [0.0, 0.0], [w, h]),
        corner_half_angle_deg: lens.field_of_view_half_angle().to_degrees(),
    };
    LensSummary {
        model: p.name(),
        coefficients: p.coefficients(),
        fx: lens.k.fx,
        fy: lens.k.fy,
        cx: lens.k.cx,
        cy: lens.k.cy,
        width: lens.width,
        height: lens.height,
        focal_length_mm: lens.focal_length_mm,
        field_of_view,
        radial_limit_deg: p.radial_limit().to_degrees(),
        references: reference_distances(lens),
        normalization: normalization(lens, sensor),
    }
}
