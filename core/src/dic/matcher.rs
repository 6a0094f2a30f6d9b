//! One match: a template of image A around a point, its ZNCC surface over a
//! search window of image B, the integer peak, its uniqueness, then the
//! sub-pixel position (quadratic fit of the surface, or refinement on the
//! intensities), each with a covariance. Flat, ambiguous and edge-of-window
//! matches are rejected with the reason, never returned as numbers.

use std::sync::OnceLock;

use super::peak::{PeakError, Quadratic, surface_peak};
use super::refine::{RefineError, refine};
use super::spline::Spline;
use super::surface::{Normalization, Surface, correlate};
use crate::images::gray::{GrayImage, SummedArea};

/// An image prepared for matching: its levels, summed-area tables and (made on
/// first use, once for every match into it) its B-spline.
#[derive(Debug)]
pub struct Prepared {
    /// The levels.
    pub image: GrayImage,
    /// Its summed-area tables.
    pub sat: SummedArea,
    spline: OnceLock<Spline>,
}

impl Prepared {
    /// Prepares `image`.
    pub fn new(image: GrayImage) -> Self {
        let sat = SummedArea::new(&image);
        Self {
            image,
            sat,
            spline: OnceLock::new(),
        }
    }

    /// The image's cubic B-spline.
    pub fn spline(&self) -> &Spline {
        self.spline.get_or_init(|| Spline::new(&self.image))
    }
}

/// How the sub-pixel position is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SubPixel {
    /// The thesis's method: a quadratic fitted to the surface around its peak.
    Quadratic(Quadratic),
    /// The quadratic's position refined by Gauss–Newton on the B-spline-interpolated intensities.
    #[default]
    Refined,
}

/// What a match uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Template side, px (odd).
    pub template: usize,
    /// Search radius around the predicted displacement, px.
    pub search: usize,
    /// Correlation normalization.
    pub normalization: Normalization,
    /// Sub-pixel method.
    pub sub_pixel: SubPixel,
    /// Smallest mean squared gradient of the template, (levels/px)².
    pub min_texture: f64,
    /// Smallest peak correlation.
    pub min_correlation: f32,
    /// Smallest ratio of the peak to the best separate peak.
    pub min_peak_ratio: f32,
    /// Largest ratio of the σ along the worst-determined direction to the σ across
    /// it (a template holding a single straight edge fixes only one direction).
    pub max_sigma_ratio: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            template: 21,
            search: 16,
            normalization: Normalization::ZeroMean,
            sub_pixel: SubPixel::Refined,
            min_texture: 10.0,
            min_correlation: 0.5,
            min_peak_ratio: 1.1,
            max_sigma_ratio: 4.0,
        }
    }
}

/// A measured displacement.
#[derive(Debug, Clone, PartialEq)]
pub struct Match {
    /// The template's centre in image A, px.
    pub point: [f64; 2],
    /// Displacement, px: the content at `point` in A is at `point + displacement` in B.
    pub displacement: [f64; 2],
    /// Its covariance, px².
    pub covariance: [[f64; 2]; 2],
    /// 1σ along x and y, px.
    pub sigma: [f64; 2],
    /// Peak correlation.
    pub correlation: f32,
    /// Peak over the best separate peak (∞ when there is none).
    pub peak_ratio: f32,
    /// The template's mean squared gradient, (levels/px)².
    pub texture: f64,
}

/// Why a point was not matched.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Rejection {
    /// The template or its search window leaves an image.
    #[error("the template or its search window leaves the image")]
    OffImage,
    /// Too little texture to correlate.
    #[error("flat template: mean squared gradient {texture:.2} (levels/px)², below {limit}")]
    Flat {
        /// The template's texture.
        texture: f64,
        /// The limit.
        limit: f64,
    },
    /// The best peak is on the search window's edge (the true one may lie beyond it).
    #[error("the peak is on the search window's edge at ({dx}, {dy}) px")]
    EdgeOfWindow {
        /// Its displacement, px.
        dx: i64,
        /// Its displacement, px.
        dy: i64,
    },
    /// The peak correlation is too low.
    #[error("peak correlation {correlation:.3}, below {limit}")]
    LowCorrelation {
        /// The peak.
        correlation: f32,
        /// The limit.
        limit: f32,
    },
    /// Another peak is nearly as high (a periodic or repeated texture).
    #[error("ambiguous: a separate peak reaches 1/{ratio:.3} of the best")]
    Ambiguous {
        /// Best over second best.
        ratio: f32,
    },
    /// Only one direction is determined: the template holds a straight edge (the aperture problem).
    #[error(
        "aperture: σ {along:.3} px along the least-determined direction, {across:.3} px across it"
    )]
    Aperture {
        /// σ along the least-determined direction, px.
        along: f64,
        /// σ across it, px.
        across: f64,
    },
    /// No sub-pixel peak could be fitted.
    #[error("sub-pixel peak: {0}")]
    Peak(#[from] PeakError),
    /// The refinement failed.
    #[error("refinement: {0}")]
    Refine(#[from] RefineError),
}

impl Rejection {
    /// A short name of the reason, for counts and legends.
    pub fn kind(&self) -> &'static str {
        match self {
            Rejection::OffImage => "off the image",
            Rejection::Flat { .. } => "flat",
            Rejection::EdgeOfWindow { .. } => "edge of the window",
            Rejection::LowCorrelation { .. } => "low correlation",
            Rejection::Ambiguous { .. } => "ambiguous",
            Rejection::Aperture { .. } => "aperture (single edge)",
            Rejection::Peak(_) => "no peak fit",
            Rejection::Refine(_) => "refinement failed",
        }
    }
}

/// The template's mean squared central-difference gradient.
fn texture(t: &GrayImage) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for y in 1..t.height.saturating_sub(1) {
        for x in 1..t.width.saturating_sub(1) {
            let gx = f64::from(t.at(x + 1, y) - t.at(x - 1, y)) / 2.0;
            let gy = f64::from(t.at(x, y + 1) - t.at(x, y - 1)) / 2.0;
            sum += gx * gx + gy * gy;
            n += 1;
        }
    }
    sum / n.max(1) as f64
}

/// The best peak over the highest local maximum at least 3 px away (∞ when none is positive).
fn peak_ratio(surface: &Surface, best: (f32, i64, i64)) -> f32 {
    let side = surface.side();
    let r = surface.radius as i64;
    let v = &surface.values;
    let (bx, by) = ((best.1 + r) as usize, (best.2 + r) as usize);
    let mut second = f32::NEG_INFINITY;
    for y in 0..side {
        for x in 0..side {
            let value = v[y * side + x];
            // Only a value above the best separate peak so far can replace it (NaN never).
            if !(value > second) || x.abs_diff(bx).max(y.abs_diff(by)) < 3 {
                continue;
            }
            let rows = y.saturating_sub(1)..=(y + 1).min(side - 1);
            let is_local_max = rows.into_iter().all(|j| {
                (x.saturating_sub(1)..=(x + 1).min(side - 1)).all(|i| !(v[j * side + i] > value))
            });
            if is_local_max {
                second = value;
            }
        }
    }
    if second > 0.0 {
        best.0 / second
    } else {
        f32::INFINITY
    }
}

/// Rejects a covariance whose σ along its worst direction exceeds `limit` × the σ across it.
fn check_aperture(covariance: &[[f64; 2]; 2], limit: f64) -> Result<(), Rejection> {
    let [[a, b], [_, d]] = *covariance;
    let (mean, half) = ((a + d) / 2.0, (((a - d) / 2.0).powi(2) + b * b).sqrt());
    let (along, across) = ((mean + half).max(0.0).sqrt(), (mean - half).max(0.0).sqrt());
    if along <= limit * across {
        Ok(())
    } else {
        Err(Rejection::Aperture { along, across })
    }
}

/// Matches the template of `a` centred on `point` (integer px) in `b`, searching
/// around `predicted` (px).
pub fn match_point(
    a: &Prepared,
    b: &Prepared,
    point: [usize; 2],
    predicted: [i64; 2],
    settings: &Settings,
) -> Result<Match, Rejection> {
    let half = settings.template / 2;
    let side = 2 * half + 1;
    let (Some(x0), Some(y0)) = (point[0].checked_sub(half), point[1].checked_sub(half)) else {
        return Err(Rejection::OffImage);
    };
    let template = a
        .image
        .patch(x0, y0, side, side)
        .ok_or(Rejection::OffImage)?;
    let tex = texture(&template);
    if !(tex >= settings.min_texture) {
        return Err(Rejection::Flat {
            texture: tex,
            limit: settings.min_texture,
        });
    }
    let (Ok(ax), Ok(ay)) = (i64::try_from(x0), i64::try_from(y0)) else {
        return Err(Rejection::OffImage);
    };
    let (Some(bx), Some(by)) = (ax.checked_add(predicted[0]), ay.checked_add(predicted[1])) else {
        return Err(Rejection::OffImage);
    };
    // A search wider than the picture leaves it whatever the point.
    let Ok(r) = i64::try_from(settings.search) else {
        return Err(Rejection::OffImage);
    };
    if settings.search > b.image.width.max(b.image.height) {
        return Err(Rejection::OffImage);
    }
    if bx.checked_sub(r).is_none_or(|v| v < 0) || by.checked_sub(r).is_none_or(|v| v < 0) {
        return Err(Rejection::OffImage);
    }
    let surface = correlate(
        &template,
        &b.image,
        &b.sat,
        (bx as usize, by as usize),
        settings.search,
        settings.normalization,
    );
    let best = surface.maximum().ok_or(Rejection::OffImage)?;
    if best.1.abs() == r || best.2.abs() == r {
        return Err(Rejection::EdgeOfWindow {
            dx: best.1 + predicted[0],
            dy: best.2 + predicted[1],
        });
    }
    if !(best.0 >= settings.min_correlation) {
        return Err(Rejection::LowCorrelation {
            correlation: best.0,
            limit: settings.min_correlation,
        });
    }
    let ratio = peak_ratio(&surface, best);
    if !(ratio >= settings.min_peak_ratio) {
        return Err(Rejection::Ambiguous { ratio });
    }
    let quadratic = match settings.sub_pixel {
        SubPixel::Quadratic(q) => q,
        SubPixel::Refined => Quadratic::SixTerm,
    };
    let peak = surface_peak(&surface, 1, f32::NEG_INFINITY, quadratic)?;
    let coarse = [
        peak.position[0] + predicted[0] as f64,
        peak.position[1] + predicted[1] as f64,
    ];
    let limit = settings.max_sigma_ratio;
    let (displacement, covariance) = match settings.sub_pixel {
        SubPixel::Quadratic(_) => {
            check_aperture(&peak.covariance, limit)?;
            (coarse, peak.covariance)
        }
        SubPixel::Refined => {
            // A pronounced single edge shows in the peak's shape already; refining
            // along it would only wander (Gauss–Newton swings along a valley). The
            // quadratic's σs are rougher than the refinement's, hence the looser
            // limit first; the refined covariance is held to the limit itself.
            check_aperture(&peak.covariance, 2.0 * limit)?;
            let refined = refine(a.spline(), [x0, y0], side, b.spline(), coarse)?;
            check_aperture(&refined.covariance, limit)?;
            (refined.displacement, refined.covariance)
        }
    };
    Ok(Match {
        point: [point[0] as f64, point[1] as f64],
        displacement,
        covariance,
        sigma: [
            covariance[0][0].max(0.0).sqrt(),
            covariance[1][1].max(0.0).sqrt(),
        ],
        correlation: best.0,
        peak_ratio: ratio,
        texture: tex,
    })
}
