//! A run of frames stabilized: each decoded, planned and remapped, handed on
//! (to a video, a folder of PNGs, the app), and its residual motion against
//! the frame before measured.

use crate::clip::Clip;
use crate::dic::matcher::Settings;
use crate::images::rgba::RgbaImage;

use super::frame::Remap;
use super::plan::{StabilizeError, Stabilizer, virtual_turn};
use super::residual::{ResidualFrame, ResidualMotion, residual_motion};

/// One stabilized frame's residual motion against the one before.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameResidual {
    /// The frame, 0-based.
    pub frame: usize,
    /// The motion beyond the virtual camera's (`None`: nothing matched).
    pub motion: Option<ResidualMotion>,
}

/// Why a run of frames could not be stabilized.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A frame could not be planned or remapped.
    #[error(transparent)]
    Stabilize(#[from] StabilizeError),
    /// A frame could not be decoded.
    #[error("frame {frame}: {message}")]
    Decode {
        /// The frame, 1-based.
        frame: usize,
        /// What went wrong.
        message: String,
    },
    /// The frame could not be remapped (the GPU failed, say).
    #[error("frame {frame}: remapping: {message}")]
    Remap {
        /// The frame, 1-based.
        frame: usize,
        /// What went wrong.
        message: String,
    },
    /// The stabilized frame could not be handed on.
    #[error("frame {frame}: {message}")]
    Output {
        /// The frame, 1-based.
        frame: usize,
        /// What went wrong.
        message: String,
    },
}

/// Stabilizes `frames` (0-based) of `clip`, whose pictures `picture(n)`
/// supplies, through `remap`, handing each to `output(n, picture)` and calling
/// `progress(done, total, residual)` after each (the residual motion against
/// the frame before; `None` for the first); the residual motions, in order.
#[allow(clippy::too_many_arguments)]
pub fn stabilize_frames(
    clip: &Clip,
    stabilizer: &Stabilizer,
    frames: std::ops::Range<usize>,
    picture: &mut dyn FnMut(usize) -> Result<RgbaImage, String>,
    output: &mut dyn FnMut(usize, &RgbaImage) -> Result<(), String>,
    progress: &mut dyn FnMut(usize, usize, Option<&FrameResidual>),
    remap: &mut dyn Remap,
) -> Result<Vec<FrameResidual>, RunError> {
    let total = frames.len();
    let mut residuals = Vec::new();
    // The frame before, made ready for matching once for both its pairs.
    let mut previous: Option<(usize, ResidualFrame)> = None;
    let settings = Settings::default();
    for (done, n) in frames.enumerate() {
        let recorded = picture(n).map_err(|message| RunError::Decode {
            frame: n + 1,
            message,
        })?;
        let plan = stabilizer.plan(clip, n)?;
        let stabilized = remap
            .remap(&recorded, &plan)
            .map_err(|message| RunError::Remap {
                frame: n + 1,
                message,
            })?;
        output(n, &stabilized).map_err(|message| RunError::Output {
            frame: n + 1,
            message,
        })?;
        let frame = ResidualFrame::new(&stabilized);
        let residual = previous.as_ref().map(|(p, before)| FrameResidual {
            frame: n,
            motion: virtual_turn(stabilizer, *p, n)
                .and_then(|turn| residual_motion(before, &frame, &plan.output, &turn, &settings)),
        });
        progress(done + 1, total, residual.as_ref());
        residuals.extend(residual);
        previous = Some((n, frame));
    }
    Ok(residuals)
}
