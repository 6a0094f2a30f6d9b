//! A lens profile about to be written, planned once for every front end:
//! the profile (a profile source keeps its other fields, a refit gets its
//! own identifier), what is wrong with it as typed warnings, and the one
//! rule both the CLI and the app follow: a refit that misses its tolerance
//! or folds over is refused unless the user forces it; the rest are warned
//! of. Each front end words its own advice (a flag, a field) by the
//! warning's kind.

use super::Lens;
use super::gyroflow::poly3_radial_limit_fails;
use super::refit::FitResult;
use super::source::LoadedLens;
use crate::profile::LensProfile;

/// What is wrong with a profile about to be written.
#[derive(Debug, Clone, PartialEq)]
pub enum ExportWarning {
    /// The refit's worst residual is over its tolerance.
    OverTolerance {
        /// The refit's model.
        model: &'static str,
        /// Its worst residual, px.
        worst_px: f64,
        /// Its RMS residual, px.
        rms_px: f64,
        /// The tolerance, px.
        tolerance_px: f64,
    },
    /// The refit's r(θ) is not monotonic over its range: it folds over.
    NotMonotonic {
        /// The refit's model.
        model: &'static str,
    },
    /// A poly3 profile with k1 < 0, whose radial limit Gyroflow 1.6 computes wrongly.
    Poly3RadialLimit,
    /// The profile has no focal length.
    NoFocalLength,
    /// The identifier is the source profile's: Gyroflow takes the two for one.
    SourceIdentifier,
}

impl ExportWarning {
    /// Whether the warning refuses the export unless the user forces it.
    pub fn blocks(&self) -> bool {
        matches!(self, Self::OverTolerance { .. } | Self::NotMonotonic { .. })
    }

    /// What is wrong, in words, without a front end's advice.
    pub fn message(&self) -> String {
        match self {
            Self::OverTolerance {
                model,
                worst_px,
                rms_px,
                tolerance_px,
            } => format!(
                "the refit into {model} has its worst residual at {worst_px:.3} px, over the {tolerance_px} px tolerance (RMS {rms_px:.3} px)"
            ),
            Self::NotMonotonic { model } => {
                format!("the refit into {model} is not monotonic over the fit range: it folds over")
            }
            Self::Poly3RadialLimit => "this poly3 profile has k1 < 0: Gyroflow 1.6 computes its radial limit wrongly and renders the whole frame as background; export GenericPolynomial instead".to_owned(),
            Self::NoFocalLength => "the profile has no focal length".to_owned(),
            Self::SourceIdentifier => "the identifier is the source profile's: Gyroflow would take the two for one profile".to_owned(),
        }
    }
}

/// What an export is asked for.
pub struct ExportRequest<'a> {
    /// Where the lens came from (its facts, its profile).
    pub source: &'a LoadedLens,
    /// The lens to write (the source's, or a refit of it).
    pub lens: Lens,
    /// Its RMS error for the profile, px.
    pub rms_px: f64,
    /// The refit it is, with the tolerance it was asked to meet (px).
    pub fit: Option<(&'a FitResult, f64)>,
    /// A focal length to set, mm.
    pub focal_length_mm: Option<f64>,
    /// An identifier to set.
    pub identifier: Option<String>,
}

/// Why no profile could be planned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExportError {
    /// The focal length is no length.
    #[error("the focal length takes a length in mm above 0, got {0}")]
    FocalLength(f64),
}

/// A profile ready to write, and what is wrong with it.
#[derive(Debug, Clone)]
pub struct ExportPlan {
    /// The profile.
    pub profile: LensProfile,
    /// What is wrong with it.
    pub warnings: Vec<ExportWarning>,
}

impl ExportPlan {
    /// Plans the export `request` asks for.
    pub fn new(request: ExportRequest<'_>) -> Result<Self, ExportError> {
        let mut lens = request.lens;
        if let Some(mm) = request.focal_length_mm {
            if !(mm.is_finite() && mm > 0.0) {
                return Err(ExportError::FocalLength(mm));
            }
            lens.focal_length_mm = Some(mm);
        }
        let mut profile = request.source.export_profile(&lens, request.rms_px);
        if let Some(id) = request.identifier.filter(|i| !i.trim().is_empty()) {
            profile.identifier = Some(id.trim().to_owned());
        }
        let mut warnings = Vec::new();
        if let Some((f, tolerance_px)) = request.fit {
            if !(f.worst_px <= tolerance_px) {
                warnings.push(ExportWarning::OverTolerance {
                    model: f.model,
                    worst_px: f.worst_px,
                    rms_px: f.rms_px,
                    tolerance_px,
                });
            }
            if !f.monotonic {
                warnings.push(ExportWarning::NotMonotonic { model: f.model });
            }
        }
        if poly3_radial_limit_fails(&profile) {
            warnings.push(ExportWarning::Poly3RadialLimit);
        }
        if profile.focal_length.flatten().is_none() {
            warnings.push(ExportWarning::NoFocalLength);
        }
        let source_id = request
            .source
            .profile
            .as_ref()
            .and_then(|p| p.identifier.as_deref());
        if source_id.is_some() && source_id == profile.identifier.as_deref() {
            warnings.push(ExportWarning::SourceIdentifier);
        }
        Ok(Self { profile, warnings })
    }

    /// Why the export is refused unless forced (the blocking warnings, in
    /// words), `None` when it may be written.
    pub fn refusal(&self) -> Option<String> {
        let blocking: Vec<String> = self
            .warnings
            .iter()
            .filter(|w| w.blocks())
            .map(ExportWarning::message)
            .collect();
        (!blocking.is_empty()).then(|| blocking.join("; "))
    }
}
