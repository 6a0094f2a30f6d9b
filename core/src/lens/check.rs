//! Normalization checks of a `GenericPolynomial` lens (used by `gyrolens lens
//! show` and by the checker's lens rules): focal length present, c₀ near 1, no
//! trailing zeros, monotonic over the frame's field of view, focal length
//! consistent with fx, the closest reference projection, and a normalized
//! proposal when c₀ ≠ 1.

use serde::Serialize;

use super::generic::{self, Generic};
use super::projection::Projection;
use super::{Intrinsics, Lens, Model, focal_px_from_mm};

/// The range of c₀ the proto calls reasonable.
pub const C0_RANGE: std::ops::RangeInclusive<f64> = 0.8..=1.2;
/// Relative disagreement allowed between fx and the focal length in mm.
pub const FOCAL_TOLERANCE: f64 = 0.02;

/// The number of trailing zero coefficients (never counting c₀).
pub fn trailing_zeros(c: &[f64]) -> usize {
    if c.len() < 2 {
        return 0;
    }
    c[1..].iter().rev().take_while(|v| **v == 0.0).count()
}

/// Normalized radius of the farthest image corner, with per-axis focal lengths.
pub fn corner_radius(k: &Intrinsics, width: u32, height: u32) -> f64 {
    let (w, h) = (f64::from(width), f64::from(height));
    [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
        .iter()
        .map(|(u, v)| ((u - k.cx) / k.fx).hypot((v - k.cy) / k.fy))
        .fold(0.0, f64::max)
}

/// Whether r(θ) increases all the way out to the image corner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Monotonicity {
    /// Normalized radius of the farthest corner.
    pub corner_radius: f64,
    /// Where r(θ) stops increasing, radians.
    pub radial_limit: f64,
    /// r at the radial limit.
    pub reach: f64,
    /// Whether `reach ≥ corner_radius`.
    pub monotonic: bool,
}

/// Checks that a generic polynomial stays increasing over the frame.
pub fn monotonicity(c: &[f64], k: &Intrinsics, width: u32, height: u32) -> Monotonicity {
    let corner_radius = corner_radius(k, width, height);
    let g = Generic::new(c.to_vec());
    let radial_limit = g.radial_limit();
    let reach = generic::radius(c, radial_limit);
    Monotonicity {
        corner_radius,
        radial_limit,
        reach,
        monotonic: reach >= corner_radius,
    }
}

/// fx against the focal length in mm through pixel pitch and crop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FocalConsistency {
    /// fx of the intrinsic matrix, px.
    pub fx_px: f64,
    /// `focal_length_mm · width / (pitch · crop_width / 1e6)`, px.
    pub expected_px: f64,
    /// fx / expected − 1.
    pub relative_error: f64,
    /// Whether it is within [`FOCAL_TOLERANCE`].
    pub consistent: bool,
}

/// Compares fx with the focal length in mm, when pitch and crop are known.
pub fn focal_consistency(
    fx_px: f64,
    focal_length_mm: f64,
    width_px: f64,
    pitch_x_nm: f64,
    crop_width_px: f64,
) -> Option<FocalConsistency> {
    if !(pitch_x_nm > 0.0 && crop_width_px > 0.0 && fx_px > 0.0 && focal_length_mm > 0.0) {
        return None;
    }
    let expected_px = focal_px_from_mm(focal_length_mm, width_px, pitch_x_nm, crop_width_px);
    let relative_error = fx_px / expected_px - 1.0;
    Some(FocalConsistency {
        fx_px,
        expected_px,
        relative_error,
        consistent: relative_error.abs() <= FOCAL_TOLERANCE,
    })
}

/// A reference projection ρ(θ).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reference {
    /// ρ = θ.
    Equidistant,
    /// ρ = tan θ.
    Rectilinear,
    /// ρ = 2 tan(θ/2).
    Stereographic,
    /// ρ = 2 sin(θ/2).
    Equisolid,
    /// ρ = sin θ.
    Orthographic,
}

impl Reference {
    /// Every reference projection.
    pub const ALL: [Reference; 5] = [
        Reference::Equidistant,
        Reference::Rectilinear,
        Reference::Stereographic,
        Reference::Equisolid,
        Reference::Orthographic,
    ];

    /// ρ(θ), or `None` where the projection is not defined (θ ≥ 90° for
    /// rectilinear and orthographic).
    pub fn rho(self, theta: f64) -> Option<f64> {
        let half_pi = std::f64::consts::FRAC_PI_2;
        match self {
            Reference::Equidistant => Some(theta),
            Reference::Rectilinear => (theta < half_pi).then(|| theta.tan()),
            Reference::Stereographic => Some(2.0 * (theta / 2.0).tan()),
            Reference::Equisolid => Some(2.0 * (theta / 2.0).sin()),
            Reference::Orthographic => (theta <= half_pi).then(|| theta.sin()),
        }
    }

    /// The name as shown to users.
    pub fn name(self) -> &'static str {
        match self {
            Reference::Equidistant => "equidistant",
            Reference::Rectilinear => "rectilinear",
            Reference::Stereographic => "stereographic",
            Reference::Equisolid => "equisolid",
            Reference::Orthographic => "orthographic",
        }
    }
}

/// How far a reference projection is from the lens at the image corner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReferenceDistance {
    /// The reference.
    pub reference: Reference,
    /// Distance at the farthest corner in px (`None` where the reference is undefined there).
    pub corner_error_px: Option<f64>,
}

/// The distances as text, nearest first: "equidistant 17.95 px, stereographic
/// 31.80 px, …", with `-` where a reference is undefined at the corner.
pub fn references_text(references: &[ReferenceDistance]) -> String {
    references
        .iter()
        .map(|r| match r.corner_error_px {
            Some(e) => format!("{} {e:.2} px", r.reference.name()),
            None => format!("{} -", r.reference.name()),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Distances of every reference projection from `lens` at its farthest corner,
/// nearest first. The comparison is along the corner's direction, in pixels.
pub fn reference_distances(lens: &Lens) -> Vec<ReferenceDistance> {
    let k = lens.k;
    let (w, h) = (f64::from(lens.width), f64::from(lens.height));
    let corner = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
        .into_iter()
        .max_by(|a, b| {
            let ra = ((a.0 - k.cx) / k.fx).hypot((a.1 - k.cy) / k.fy);
            let rb = ((b.0 - k.cx) / k.fx).hypot((b.1 - k.cy) / k.fy);
            ra.total_cmp(&rb)
        })
        .unwrap_or((w, h));
    let (dx, dy) = ((corner.0 - k.cx) / k.fx, (corner.1 - k.cy) / k.fy);
    let r = dx.hypot(dy);
    let theta = lens
        .unproject_px([corner.0, corner.1])
        .map(super::projection::angle_of);
    // Pixels per unit of normalized radius along the corner's direction.
    let px_per_unit = if r > 0.0 {
        (k.fx * dx / r).hypot(k.fy * dy / r)
    } else {
        k.fx
    };
    let mut out: Vec<ReferenceDistance> = Reference::ALL
        .iter()
        .map(|&reference| ReferenceDistance {
            reference,
            corner_error_px: theta
                .and_then(|t| reference.rho(t))
                .map(|rho| (rho - r).abs() * px_per_unit),
        })
        .collect();
    out.sort_by(|a, b| {
        a.corner_error_px
            .unwrap_or(f64::INFINITY)
            .total_cmp(&b.corner_error_px.unwrap_or(f64::INFINITY))
    });
    out
}

/// The lens with c₀ folded into the focal lengths: fx' = c₀·fx, cᵢ' = cᵢ/c₀, and
/// the focal length in mm scaled the same way; the projection is unchanged.
pub fn normalized(lens: &Lens) -> Option<Lens> {
    let Model::Generic(g) = &lens.model else {
        return None;
    };
    let c0 = *g.c.first()?;
    if c0 == 0.0 || !c0.is_finite() {
        return None;
    }
    let c = g.c.iter().map(|v| v / c0).collect();
    Some(Lens {
        model: Model::Generic(Generic::new(c)),
        k: Intrinsics {
            fx: lens.k.fx * c0,
            fy: lens.k.fy * c0,
            ..lens.k
        },
        focal_length_mm: lens.focal_length_mm.map(|f| f * c0),
        ..lens.clone()
    })
}

/// Camera facts the focal-length consistency check needs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorGeometry {
    /// Horizontal pixel pitch, nm.
    pub pixel_pitch_x_nm: f64,
    /// Crop width on the sensor, px.
    pub crop_width_px: f64,
}

/// Every normalization check of a GenericPolynomial lens.
#[derive(Debug, Clone, Serialize)]
pub struct Normalization {
    /// Whether focal_length_mm is set (REQUIRED for this model).
    pub focal_length_mm_present: bool,
    /// c₀.
    pub c0: f64,
    /// Whether c₀ lies in [0.8, 1.2].
    pub c0_in_range: bool,
    /// Trailing zero coefficients.
    pub trailing_zeros: usize,
    /// Monotonic over the frame.
    pub monotonicity: Monotonicity,
    /// fx against focal_length_mm, when the sensor geometry is known.
    pub focal_consistency: Option<FocalConsistency>,
    /// Reference projections, nearest first.
    pub references: Vec<ReferenceDistance>,
    /// c₀ folded into fx/fy when c₀ ≠ 1: the coefficients and the new focal lengths.
    pub proposed_coefficients: Option<Vec<f64>>,
    /// The proposal's fx, fy in px and focal length in mm.
    pub proposed_focal: Option<(f64, f64, Option<f64>)>,
}

/// Runs every check on a GenericPolynomial lens; `None` for other models.
pub fn normalization(lens: &Lens, sensor: Option<SensorGeometry>) -> Option<Normalization> {
    let Model::Generic(g) = &lens.model else {
        return None;
    };
    let c0 = g.c.first().copied().unwrap_or(0.0);
    let proposal = (c0 != 1.0).then(|| normalized(lens)).flatten();
    Some(Normalization {
        focal_length_mm_present: lens.focal_length_mm.is_some(),
        c0,
        c0_in_range: C0_RANGE.contains(&c0),
        trailing_zeros: trailing_zeros(&g.c),
        monotonicity: monotonicity(&g.c, &lens.k, lens.width, lens.height),
        focal_consistency: match (sensor, lens.focal_length_mm) {
            (Some(s), Some(f)) => focal_consistency(
                lens.k.fx,
                f,
                f64::from(lens.width),
                s.pixel_pitch_x_nm,
                s.crop_width_px,
            ),
            _ => None,
        },
        references: reference_distances(lens),
        proposed_coefficients: proposal
            .as_ref()
            .map(|p| p.model.projection().coefficients()),
        proposed_focal: proposal
            .as_ref()
            .map(|p| (p.k.fx, p.k.fy, p.focal_length_mm)),
    })
}
