//! Where a lens comes from: a clip's lens data at a frame, or a Gyroflow
//! profile; with the facts a profile written from it needs.

use super::check::SensorGeometry;
use super::gyroflow::{Reading, as_gyroflow_applies, prepare_for_export};
use super::{Lens, LensError};
use crate::clip::Clip;
use crate::profile::{LensProfile, ProfileError, ProfileFacts};
use crate::schema::header::clip_metadata::ReadoutDirection;

/// A lens and what is known about it.
#[derive(Debug, Clone)]
pub struct LoadedLens {
    /// The lens.
    pub lens: Lens,
    /// Camera facts for profiles written from it.
    pub facts: ProfileFacts,
    /// Pixel pitch and crop, when known (for the focal-length check).
    pub sensor: Option<SensorGeometry>,
    /// The profile it was read from, if any (kept so an export keeps its other fields).
    pub profile: Option<LensProfile>,
    /// Where it came from, in words.
    pub origin: String,
    /// How a profile's camera matrix was read, in words ("as written", or
    /// what Gyroflow's reading changed); empty for a clip.
    pub reading: Vec<String>,
}

/// Why no lens could be had.
#[derive(Debug, thiserror::Error)]
pub enum LensSourceError {
    /// The frame does not exist.
    #[error("frame {frame} does not exist: the clip has {frames} frames")]
    NoFrame {
        /// Requested, 1-based.
        frame: usize,
        /// Frames in the clip.
        frames: usize,
    },
    /// The frame has no lens data.
    #[error("frame {0} has no lens data")]
    NoLens(usize),
    /// The clip has no header with the frame size.
    #[error("the clip has no header, so the frame size is unknown")]
    NoHeader,
    /// The lens data is unusable.
    #[error("frame {frame}: {error}")]
    Lens {
        /// The frame.
        frame: usize,
        /// Why.
        error: LensError,
    },
    /// The profile is unusable.
    #[error("{0}")]
    Profile(#[from] ProfileError),
}

/// What a clip's header says of its camera, for profiles made from it:
/// brand, model, lens, frame rate, readout time and direction, crop factor
/// (`None` without a header's clip metadata).
pub fn clip_facts(clip: &Clip) -> Option<ProfileFacts> {
    let header = clip.header()?;
    let clip_meta = header.clip.as_ref()?;
    let camera = header.camera.as_ref();
    Some(ProfileFacts {
        camera_brand: camera.map(|c| c.camera_brand.clone()).unwrap_or_default(),
        camera_model: camera.map(|c| c.camera_model.clone()).unwrap_or_default(),
        lens_model: camera.map(|c| c.lens_model.clone()).unwrap_or_default(),
        fps: Some(f64::from(clip_meta.record_frame_rate)).filter(|f| *f > 0.0),
        frame_readout_time_ms: Some(clip_meta.frame_readout_time_us / 1000.0).filter(|t| *t > 0.0),
        frame_readout_direction: ReadoutDirection::try_from(clip_meta.frame_readout_direction)
            .ok()
            .map(|d| d.as_str_name().to_owned()),
        crop_factor: camera.and_then(|c| c.crop_factor).map(f64::from),
        note: String::new(),
        rms_error: 0.0,
    })
}

/// The first lens entry of 1-based frame `frame` of a clip.
pub fn lens_from_clip(clip: &Clip, frame: usize) -> Result<LoadedLens, LensSourceError> {
    let meta = clip
        .frame(frame.wrapping_sub(1))
        .ok_or(LensSourceError::NoFrame {
            frame,
            frames: clip.frames.len(),
        })?;
    let data = meta.lens.first().ok_or(LensSourceError::NoLens(frame))?;
    let header = clip.header().ok_or(LensSourceError::NoHeader)?;
    let clip_meta = header.clip.as_ref().ok_or(LensSourceError::NoHeader)?;
    let lens = Lens::from_lens_data(data, clip_meta.frame_width, clip_meta.frame_height)
        .map_err(|error| LensSourceError::Lens { frame, error })?;
    let camera = header.camera.as_ref();
    let facts = ProfileFacts {
        note: format!(
            "exported by gyrolens from {} (frame {frame})",
            std::path::Path::new(&clip.file_name)
                .file_name()
                .map_or_else(
                    || clip.file_name.clone(),
                    |f| f.to_string_lossy().into_owned()
                )
        ),
        ..clip_facts(clip).unwrap_or_default()
    };
    let sensor = match (camera, meta.crop_width) {
        (Some(c), Some(w)) if c.pixel_pitch_x_nm > 0 => Some(SensorGeometry {
            pixel_pitch_x_nm: f64::from(c.pixel_pitch_x_nm),
            crop_width_px: f64::from(w),
        }),
        _ => None,
    };
    Ok(LoadedLens {
        lens,
        facts,
        sensor,
        profile: None,
        origin: format!("{} frame {frame}", clip.file_name),
        reading: Vec::new(),
    })
}

/// The lens of a Gyroflow profile, as Gyroflow applies it.
pub fn lens_from_profile(profile: LensProfile, name: &str) -> Result<LoadedLens, LensSourceError> {
    lens_from_profile_read(profile, name, Reading::Gyroflow)
}

/// The lens of a Gyroflow profile, in the given reading.
pub fn lens_from_profile_read(
    profile: LensProfile,
    name: &str,
    reading: Reading,
) -> Result<LoadedLens, LensSourceError> {
    let written = profile.lens()?;
    let (lens, notes) = match reading {
        Reading::Gyroflow => {
            let (lens, changes) = as_gyroflow_applies(&profile, &written);
            let notes = if changes.is_empty() {
                vec!["as Gyroflow applies it, which is as written".to_owned()]
            } else {
                changes
                    .into_iter()
                    .map(|c| format!("as Gyroflow applies it: {c}"))
                    .collect()
            };
            (lens, notes)
        }
        Reading::AsWritten => (written, vec!["as written in the file".to_owned()]),
    };
    let file_name = std::path::Path::new(name)
        .file_name()
        .map_or_else(|| name.to_owned(), |f| f.to_string_lossy().into_owned());
    let facts = ProfileFacts {
        camera_brand: profile.camera_brand.clone().unwrap_or_default(),
        camera_model: profile.camera_model.clone().unwrap_or_default(),
        lens_model: profile.lens_model.clone().unwrap_or_default(),
        fps: profile.fps,
        frame_readout_time_ms: profile.frame_readout_time.flatten(),
        frame_readout_direction: profile.frame_readout_direction.clone().flatten(),
        crop_factor: profile.crop_factor.flatten(),
        note: format!("refit by gyrolens from {file_name}"),
        rms_error: profile.params().and_then(|p| p.rms_error).unwrap_or(0.0),
    };
    Ok(LoadedLens {
        lens,
        facts,
        sensor: None,
        profile: Some(profile),
        origin: name.to_owned(),
        reading: notes,
    })
}

/// Why a profile file gave no lens.
#[derive(Debug, thiserror::Error)]
pub enum ProfileFileError {
    /// The file cannot be read.
    #[error("cannot read {path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        error: std::io::Error,
    },
    /// The file is no lens profile (not text, not a profile, unusable numbers).
    #[error("{path}: {why}")]
    NotAProfile {
        /// The file.
        path: String,
        /// Why.
        why: String,
    },
}

/// The lens of the Gyroflow profile in the file at `path`, in `reading`,
/// named `name` (its origin in words); what the app and the CLI both read
/// profiles with.
pub fn read_profile_file(
    path: &std::path::Path,
    name: &str,
    reading: Reading,
) -> Result<LoadedLens, ProfileFileError> {
    let name = name.to_owned();
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|error| ProfileFileError::Io {
        path: shown.clone(),
        error,
    })?;
    let not_a_profile = |why: String| ProfileFileError::NotAProfile {
        path: shown.clone(),
        why,
    };
    let text = crate::export::jsonl::utf8_text(&bytes)
        .map_err(|e| not_a_profile(format!("not a lens profile: {e}")))?;
    let profile = LensProfile::from_json(text).map_err(|e| not_a_profile(e.to_string()))?;
    lens_from_profile_read(profile, &name, reading).map_err(|e| not_a_profile(e.to_string()))
}

impl LoadedLens {
    /// The Gyroflow profile to write for `lens` (this lens, or a fit of it) with
    /// RMS error `rms_px`: a profile source keeps every other field of its
    /// profile; a clip source gets a new profile from its facts.
    pub fn export_profile(&self, lens: &Lens, rms_px: f64) -> LensProfile {
        match &self.profile {
            Some(p) => {
                let mut p = p.clone();
                let refit = lens.model != self.lens.model;
                p.set_lens(lens, rms_px);
                p.calibrator_version = Some(format!("gyrolens {}", env!("CARGO_PKG_VERSION")));
                p.note = Some(self.facts.note.clone());
                // The profile is made today, whenever its source was.
                p.date = Some(crate::profile::today());
                if refit {
                    // Another model is another profile: it gets its own identifier.
                    let base = p
                        .identifier
                        .clone()
                        .filter(|i| !i.is_empty())
                        .unwrap_or_else(|| crate::profile::identifier(&self.facts, lens));
                    p.identifier = Some(refit_identifier(&base, lens));
                }
                prepare_for_export(&mut p, lens);
                p
            }
            None => {
                let facts = ProfileFacts {
                    rms_error: rms_px,
                    ..self.facts.clone()
                };
                let mut p = crate::profile::new_profile(lens, &facts);
                if lens.model != self.lens.model {
                    p.identifier = p.identifier.map(|base| refit_identifier(&base, lens));
                }
                prepare_for_export(&mut p, lens);
                p
            }
        }
    }
}

/// A refit's identifier: `base`, its model and its number of terms (a
/// 1-term and a 4-term refit are two profiles).
fn refit_identifier(base: &str, lens: &Lens) -> String {
    format!(
        "{base}-{}-{}",
        crate::profile::profile_model_id(&lens.model).replace('_', "-"),
        lens.model.projection().coefficients().len()
    )
}
