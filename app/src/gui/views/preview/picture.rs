//! The picture the preview undistorts, made off the UI thread: a video frame
//! (through the chosen decoder), a still image, or a synthetic target.

use std::path::PathBuf;
use std::sync::Arc;

use gyrolens_core::clip::Clip;
use gyrolens_core::images::limits::PixelLimit;
use gyrolens_core::images::rgba::{ImageError, RgbaImage};
use gyrolens_core::lens::Lens;
use gyrolens_core::media::error::PictureError;
use gyrolens_core::media::frames::DecoderPreference;
use gyrolens_core::media::still::read_still;
use gyrolens_core::render::target::{FlatTarget, synthetic_target};

use crate::gui::state::document::Source;
use crate::gui::state::frames::{SharedFrames, decode_frame};

/// Which picture to show.
#[derive(Debug, Clone, PartialEq)]
pub enum PictureChoice {
    /// The open clip's frame.
    VideoFrame,
    /// A PNG or JPEG file.
    Still(PathBuf),
    /// A planar target imaged through the lens.
    Target(FlatTarget),
}

/// Everything a picture depends on: a new key means a new picture.
#[derive(Debug, Clone, PartialEq)]
pub enum PictureKey {
    /// Frame `frame` of `source` through `decoder`.
    Video {
        /// The clip.
        source: Source,
        /// 0-based frame.
        frame: usize,
        /// The decoder preference.
        decoder: DecoderPreference,
    },
    /// A still image file.
    Still(PathBuf),
    /// A target through a lens.
    Target(FlatTarget, Box<Lens>),
}

/// A finished picture and what made it.
pub struct Made {
    /// The picture.
    pub image: Arc<RgbaImage>,
    /// Which decoder, or what made it, and why (for the UI).
    pub origin: String,
}

/// Makes the picture of `key` (run as a task; the clip is needed for video
/// frames; `frames` keeps the decoder, and ffmpeg's stream, between pictures).
pub fn make(key: &PictureKey, clip: Option<&Clip>, frames: &SharedFrames) -> Result<Made, String> {
    made(key, clip, frames).map_err(|e| e.to_string())
}

fn made(
    key: &PictureKey,
    clip: Option<&Clip>,
    frames: &SharedFrames,
) -> Result<Made, PictureError> {
    match key {
        PictureKey::Video {
            source,
            frame,
            decoder,
        } => {
            let clip = clip.ok_or(PictureError::NoVideo)?;
            let decoded = decode_frame(source, clip, frames, *frame, *decoder)?;
            Ok(Made {
                image: Arc::new(decoded.image),
                origin: decoded.origin,
            })
        }
        PictureKey::Still(path) => Ok(Made {
            image: Arc::new(read_still(path, PixelLimit::default())?),
            origin: format!("still image {}", path.display()),
        }),
        PictureKey::Target(pattern, lens) => Ok(Made {
            image: {
                // The size comes from a profile or a clip's header: any number.
                PixelLimit::default()
                    .check(u64::from(lens.width), u64::from(lens.height))
                    .map_err(|message| ImageError::TooLarge {
                        path: "the lens's calibration size".into(),
                        message,
                    })?;
                Arc::new(synthetic_target(lens, *pattern, 48.0))
            },
            origin: format!(
                "synthetic {pattern:?} target imaged through the lens ({}×{})",
                lens.width, lens.height
            ),
        }),
    }
}
