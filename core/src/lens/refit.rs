//! Refitting one lens model into another over the field of view the frame
//! sees, by linear least squares in pixel units.
//!
//! Every target is linear in its coefficients once its paraxial slope is fixed:
//! the source's slope s₀ = ρ'(0) becomes c₀ (GenericPolynomial) or is folded into
//! fx, fy (the others, whose leading term is 1 by definition), so the results are
//! normalized by construction and the projection in pixels is unchanged.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::lens::projection::Projection;
use crate::lens::{Fisheye, Generic, Intrinsics, Lens, Model, Poly3, Poly5, PtLens, Standard};

/// Largest number of GenericPolynomial terms.
pub const MAX_TERMS: usize = 12;
/// Default worst-residual tolerance of `auto`, px.
pub const DEFAULT_TOLERANCE_PX: f64 = 0.05;
/// Angles sampled for the least-squares system.
const FIT_SAMPLES: usize = 160;
/// Angles sampled to measure the residual (denser than the fit).
const CHECK_SAMPLES: usize = 400;

/// How many GenericPolynomial terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Terms {
    /// Exactly this many (1–12).
    Fixed(usize),
    /// The fewest whose worst residual is under the tolerance (px).
    Auto {
        /// Worst residual allowed, px.
        tolerance_px: f64,
    },
}

/// The model to fit into.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// GenericPolynomial.
    Generic(Terms),
    /// OpenCVFisheye.
    Fisheye,
    /// LensFunPoly3.
    Poly3,
    /// LensFunPoly5.
    Poly5,
    /// LensFunPTLens.
    PtLens,
}

impl Target {
    /// Every model a refit can go into, GenericPolynomial with `terms`.
    pub fn all(terms: Terms) -> [Target; 5] {
        [
            Target::Generic(terms),
            Target::Fisheye,
            Target::Poly3,
            Target::Poly5,
            Target::PtLens,
        ]
    }

    /// The model's name in the proto ("GenericPolynomial", "LensFunPoly3").
    pub fn name(self) -> &'static str {
        match self {
            Target::Generic(_) => "GenericPolynomial",
            Target::Fisheye => "OpenCVFisheye",
            Target::Poly3 => "LensFunPoly3",
            Target::Poly5 => "LensFunPoly5",
            Target::PtLens => "LensFunPTLens",
        }
    }

    /// Whether `other` is the same model (GenericPolynomial whatever its terms).
    pub fn same_model(self, other: Target) -> bool {
        std::mem::discriminant(&self) == std::mem::discriminant(&other)
    }

    /// Parses a model name (`generic`, `generic_polynomial`, `fisheye`, `opencv_fisheye`,
    /// `poly3`, `poly5`, `ptlens`) with the term setting for generic.
    pub fn parse(name: &str, terms: Terms) -> Option<Self> {
        Some(match name.to_ascii_lowercase().as_str() {
            "generic" | "generic_polynomial" | "genericpolynomial" => Target::Generic(terms),
            "fisheye" | "opencv_fisheye" | "opencvfisheye" => Target::Fisheye,
            "poly3" | "lensfunpoly3" => Target::Poly3,
            "poly5" | "lensfunpoly5" => Target::Poly5,
            "ptlens" | "lensfunptlens" => Target::PtLens,
            _ => return None,
        })
    }
}

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// The range reaches past what the target can represent.
    #[error(
        "the fit range reaches {range_deg:.1}° but {target} only projects rays below 90°; pass a smaller --max-angle"
    )]
    RangeBeyondTarget {
        /// The range.
        range_deg: f64,
        /// The target.
        target: &'static str,
    },
    /// The term count is out of bounds.
    #[error("GenericPolynomial takes 1 to {MAX_TERMS} terms, got {0}")]
    Terms(usize),
    /// The range is empty or invalid.
    #[error("the fit range is empty ({range_deg}°): {why}")]
    EmptyRange {
        /// The range.
        range_deg: f64,
        /// What made it empty.
        why: String,
    },
    /// The least-squares system could not be solved.
    #[error("the least-squares system is singular")]
    Singular,
}

/// One point of the residual curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ResidualPoint {
    /// Ray angle, degrees.
    pub theta_deg: f64,
    /// Image radius of the source at that angle, px.
    pub radius_px: f64,
    /// Target minus source radius, px.
    pub error_px: f64,
}

/// The part of an OpenCVStandard source that a radial model cannot express.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NonRadialResidual {
    /// Worst displacement over the image from tangential, prism and tilt terms, px.
    pub worst_px: f64,
    /// RMS of the same, px.
    pub rms_px: f64,
}

/// A fit and how good it is.
#[derive(Debug, Clone, Serialize)]
pub struct FitResult {
    /// Target model name.
    pub model: &'static str,
    /// Its coefficients in the proto's layout.
    pub coefficients: Vec<f64>,
    /// fx, fy, cx, cy of the fitted lens, px.
    pub fx: f64,
    /// See `fx`.
    pub fy: f64,
    /// See `fx`.
    pub cx: f64,
    /// See `fx`.
    pub cy: f64,
    /// Focal length in mm, scaled with fx when the slope was folded.
    pub focal_length_mm: Option<f64>,
    /// The fitted range: rays from 0 to this angle, degrees.
    pub max_angle_deg: f64,
    /// Worst |error| over the range, px.
    pub worst_px: f64,
    /// RMS error over the range, px.
    pub rms_px: f64,
    /// Radius → error, 100 points.
    pub residual_curve: Vec<ResidualPoint>,
    /// Whether the fitted ρ(θ) increases over the whole range.
    pub monotonic: bool,
    /// For `auto`: the worst residual of each term count tried.
    pub terms_tried: Vec<(usize, f64)>,
    /// Whether `auto` met its tolerance.
    pub met_tolerance: bool,
    /// For OpenCVStandard sources: what the radial fit leaves out.
    pub non_radial: Option<NonRadialResidual>,
    /// The fitted lens itself.
    #[serde(skip)]
    pub lens: Lens,
}

/// ρ'(0) from ρ at a tiny angle (ρ(0) = 0 for every model; at θ = 1e-9 every
/// higher-order term is far below f64 precision).
fn paraxial_slope(p: &dyn Projection) -> f64 {
    let h = 1e-9;
    p.radius(h) / h
}

/// Solves min ‖A x − y‖ by SVD on column-normalized A.
fn least_squares(a: &DMatrix<f64>, y: &DVector<f64>) -> Result<DVector<f64>, FitError> {
    let mut scaled = a.clone();
    let norms: Vec<f64> = (0..a.ncols())
        .map(|j| a.column(j).norm().max(1e-300))
        .collect();
    for (j, n) in norms.iter().enumerate() {
        scaled.column_mut(j).unscale_mut(*n);
    }
    let svd = scaled.svd(true, true);
    let x = svd.solve(y, 1e-14).map_err(|_| FitError::Singular)?;
    Ok(DVector::from_iterator(
        x.len(),
        x.iter().zip(&norms).map(|(v, n)| v / n),
    ))
}

/// Fits `basis` columns to `y(θ) − leading(θ)` over the sample angles.
fn fit_columns(
    thetas: &[f64],
    y: impl Fn(f64) -> f64,
    basis: &[&dyn Fn(f64) -> f64],
) -> Result<Vec<f64>, FitError> {
    if basis.is_empty() {
        return Ok(Vec::new());
    }
    let a = DMatrix::from_fn(thetas.len(), basis.len(), |i, j| basis[j](thetas[i]));
    let rhs = DVector::from_iterator(thetas.len(), thetas.iter().map(|&t| y(t)));
    Ok(least_squares(&a, &rhs)?.iter().copied().collect())
}

/// The source radial profile scaled to a unit paraxial slope.
struct Normalized<'a> {
    source: &'a dyn Projection,
    slope: f64,
}

impl Normalized<'_> {
    fn rho(&self, theta: f64) -> f64 {
        self.source.radius(theta) / self.slope
    }
}

/// Builds the target model of `target` with a given generic term count.
fn fit_model(
    target: Target,
    terms: usize,
    src: &Normalized<'_>,
    thetas: &[f64],
) -> Result<Model, FitError> {
    let tan_powers = |p: i32| move |t: f64| t.tan().powi(p);
    Ok(match target {
        Target::Generic(_) => {
            let powers: Vec<Box<dyn Fn(f64) -> f64>> = (2..=terms)
                .map(|p| Box::new(move |t: f64| t.powi(p as i32)) as Box<dyn Fn(f64) -> f64>)
                .collect();
            let basis: Vec<&dyn Fn(f64) -> f64> = powers.iter().map(|b| b.as_ref()).collect();
            let rest = fit_columns(thetas, |t| src.rho(t) - t, &basis)?;
            let mut c = vec![1.0];
            c.extend(rest);
            Model::Generic(Generic::new(c))
        }
        Target::Fisheye => {
            let (b3, b5, b7, b9) = (
                |t: f64| t.powi(3),
                |t: f64| t.powi(5),
                |t: f64| t.powi(7),
                |t: f64| t.powi(9),
            );
            let k = fit_columns(thetas, |t| src.rho(t) - t, &[&b3, &b5, &b7, &b9])?;
            Model::Fisheye(Fisheye::new([k[0], k[1], k[2], k[3]]))
        }
        Target::Poly3 => {
            let b3 = tan_powers(3);
            let k = fit_columns(thetas, |t| src.rho(t) - t.tan(), &[&b3])?;
            Model::Poly3(Poly3::new(k[0]))
        }
        Target::Poly5 => {
            let (b3, b5) = (tan_powers(3), tan_powers(5));
            let k = fit_columns(thetas, |t| src.rho(t) - t.tan(), &[&b3, &b5])?;
            Model::Poly5(Poly5::new([k[0], k[1]]))
        }
        Target::PtLens => {
            let (b4, b3, b2) = (tan_powers(4), tan_powers(3), tan_powers(2));
            let k = fit_columns(thetas, |t| src.rho(t) - t.tan(), &[&b4, &b3, &b2])?;
            Model::PtLens(PtLens::new([k[0], k[1], k[2]]))
        }
    })
}

/// Worst and RMS pixel error of `model` against the source over `[0, max]`.
fn residuals(
    model: &Model,
    src: &Normalized<'_>,
    px_per_unit: f64,
    max: f64,
) -> (f64, f64, Vec<ResidualPoint>) {
    let p = model.projection();
    let mut worst: f64 = 0.0;
    let mut sum_sq = 0.0;
    let mut curve = Vec::with_capacity(100);
    for i in 0..=CHECK_SAMPLES {
        let t = max * i as f64 / CHECK_SAMPLES as f64;
        let err = (p.radius(t) - src.rho(t)) * px_per_unit;
        worst = worst.max(err.abs());
        sum_sq += err * err;
        if i % (CHECK_SAMPLES / 100) == 0 {
            curve.push(ResidualPoint {
                theta_deg: t.to_degrees(),
                radius_px: src.rho(t) * px_per_unit,
                error_px: err,
            });
        }
    }
    (worst, (sum_sq / (CHECK_SAMPLES + 1) as f64).sqrt(), curve)
}

/// Displacement from the non-radial terms of an OpenCVStandard lens, over a grid of its image.
fn non_radial(source: &Lens, m: &Standard) -> NonRadialResidual {
    const GRID: usize = 33;
    let (w, h) = (f64::from(source.width), f64::from(source.height));
    let mut worst: f64 = 0.0;
    let mut sum_sq = 0.0;
    let mut n = 0;
    for j in 0..GRID {
        for i in 0..GRID {
            let px = [
                w * i as f64 / (GRID - 1) as f64,
                h * j as f64 / (GRID - 1) as f64,
            ];
            let Some(ray) = source.unproject_px(px) else {
                continue;
            };
            let (a, b) = (ray[0] / ray[2], ray[1] / ray[2]);
            let full = m.distort(a, b, false);
            let radial = m.distort(a, b, true);
            let d =
                ((full[0] - radial[0]) * source.k.fx).hypot((full[1] - radial[1]) * source.k.fy);
            worst = worst.max(d);
            sum_sq += d * d;
            n += 1;
        }
    }
    NonRadialResidual {
        worst_px: worst,
        rms_px: if n > 0 {
            (sum_sq / f64::from(n)).sqrt()
        } else {
            0.0
        },
    }
}

impl FitResult {
    /// The term counts `auto` tried with each one's worst residual in px, as
    /// "1: 104.0217, 2: 11.6685, …"; `None` for a fit that tried one count.
    pub fn terms_tried_list(&self) -> Option<String> {
        (!self.terms_tried.is_empty()).then(|| {
            self.terms_tried
                .iter()
                .map(|(n, w)| format!("{n}: {w:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        })
    }
}

/// Refits `source` into `target` over rays from the axis to `max_angle`
/// (radians; default: the angle of the farthest image corner).
pub fn refit(source: &Lens, target: Target, max_angle: Option<f64>) -> Result<FitResult, FitError> {
    let sp = source.model.projection();
    let wanted = max_angle.unwrap_or_else(|| source.field_of_view_half_angle());
    let limit = sp.radial_limit();
    let max = wanted.min(limit);
    if !(max > 0.0) {
        let why = if !(limit > 0.0) {
            format!(
                "the source's radial limit is {}°: its r(θ) stops increasing from the axis on, so no ray maps one to one (check the coefficients' signs)",
                limit.to_degrees()
            )
        } else {
            match max_angle {
                Some(_) => format!("--max-angle is {}°", wanted.to_degrees()),
                None => format!(
                    "the image corner's ray angle is {}° (fx, fy or the size make it so)",
                    wanted.to_degrees()
                ),
            }
        };
        return Err(FitError::EmptyRange {
            range_deg: max.to_degrees(),
            why,
        });
    }
    let tan_based = matches!(target, Target::Poly3 | Target::Poly5 | Target::PtLens);
    if tan_based && max >= 89.0f64.to_radians() {
        return Err(FitError::RangeBeyondTarget {
            range_deg: max.to_degrees(),
            target: target.name(),
        });
    }
    let slope = paraxial_slope(sp);
    let src = Normalized { source: sp, slope };
    // Spaced as max·sin(πi/2n): denser towards the edge of the range, where errors grow.
    let thetas: Vec<f64> = (1..=FIT_SAMPLES)
        .map(|i| max * (std::f64::consts::FRAC_PI_2 * i as f64 / FIT_SAMPLES as f64).sin())
        .collect();
    let k = Intrinsics {
        fx: source.k.fx * slope,
        fy: source.k.fy * slope,
        ..source.k
    };
    let px_per_unit = k.fx.abs().max(k.fy.abs());
    let candidates: Vec<usize> = match target {
        Target::Generic(Terms::Fixed(n)) if (1..=MAX_TERMS).contains(&n) => vec![n],
        Target::Generic(Terms::Fixed(n)) => return Err(FitError::Terms(n)),
        Target::Generic(Terms::Auto { .. }) => (1..=MAX_TERMS).collect(),
        _ => vec![0],
    };
    let tolerance = match target {
        Target::Generic(Terms::Auto { tolerance_px }) => tolerance_px,
        _ => f64::INFINITY,
    };
    let mut tried = Vec::new();
    let mut best: Option<(Model, f64, f64, Vec<ResidualPoint>)> = None;
    for n in candidates {
        let model = fit_model(target, n, &src, &thetas)?;
        let (worst, rms, curve) = residuals(&model, &src, px_per_unit, max);
        tried.push((n, worst));
        let better = best.as_ref().is_none_or(|b| worst < b.1);
        let done = worst <= tolerance;
        if better || done {
            best = Some((model, worst, rms, curve));
        }
        if done {
            break;
        }
    }
    let (model, worst, rms, curve) = best.ok_or(FitError::Singular)?;
    let monotonic = model.projection().radial_limit() >= max * (1.0 - 1e-9);
    let lens = Lens {
        model,
        k,
        width: source.width,
        height: source.height,
        focal_length_mm: source.focal_length_mm.map(|f| f * slope),
    };
    let p = lens.model.projection();
    Ok(FitResult {
        model: p.name(),
        coefficients: p.coefficients(),
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
        focal_length_mm: lens.focal_length_mm,
        max_angle_deg: max.to_degrees(),
        worst_px: worst,
        rms_px: rms,
        residual_curve: curve,
        monotonic,
        met_tolerance: worst <= tolerance || !matches!(target, Target::Generic(Terms::Auto { .. })),
        terms_tried: if matches!(target, Target::Generic(Terms::Auto { .. })) {
            tried
        } else {
            Vec::new()
        },
        non_radial: match &source.model {
            Model::Standard(m) => Some(non_radial(source, m)),
            _ => None,
        },
        lens,
    })
}
