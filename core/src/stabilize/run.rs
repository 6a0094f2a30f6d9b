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
///
/// A frame's residual is measured on a thread of its own while the next
/// frame is decoded and remapped (the two overlap; each waits for the other
/// at most once a frame), so `progress` hears of a frame once the next one
/// is remapped, or at the end.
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
    let settings = Settings::default();
    std::thread::scope(|scope| {
        // The frame before's matching: its residual, and the frame made ready
        // for matching once for both its pairs.
        let mut pending: Option<std::thread::ScopedJoinHandle<'_, Measured>> = None;
        let mut finish = |pending: Option<std::thread::ScopedJoinHandle<'_, Measured>>,
                          residuals: &mut Vec<FrameResidual>|
         -> Option<(usize, ResidualFrame)> {
            let measured = pending?.join().ok()?;
            progress(measured.done, total, measured.residual.as_ref());
            residuals.extend(measured.residual);
            Some(measured.frame)
        };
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
            let previous = finish(pending.take(), &mut residuals);
            let turn = previous
                .as_ref()
                .map(|(p, _)| virtual_turn(stabilizer, *p, n));
            let output_camera = plan.output;
            pending = Some(scope.spawn(move || {
                let frame = ResidualFrame::new(&stabilized);
                let residual = previous.zip(turn).map(|((_, before), turn)| FrameResidual {
                    frame: n,
                    motion: turn.and_then(|turn| {
                        residual_motion(&before, &frame, &output_camera, &turn, &settings)
                    }),
                });
                Measured {
                    done: done + 1,
                    residual,
                    frame: (n, frame),
                }
            }));
        }
        finish(pending.take(), &mut residuals);
        Ok(residuals)
    })
}

/// A frame's matching, done.
struct Measured {
    /// Frames done with it.
    done: usize,
    /// Its residual against the frame before (`None` for the first).
    residual: Option<FrameResidual>,
    /// The frame (0-based), ready for the next pair.
    frame: (usize, ResidualFrame),
}
