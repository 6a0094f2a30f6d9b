//! The picture the preview undistorts, made off the UI thread: a video frame
//! (through the chosen decoder), a still image, or a synthetic target.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, TryRecvError, channel};

use gyrolens_core::clip::Clip;
use gyrolens_core::image::RgbaImage;
use gyrolens_core::lens::Lens;
use gyrolens_core::picture::{
    DecoderPreference, PictureError, TargetPattern, read_still, synthetic_target,
};

use crate::gui::document::Source;
use crate::gui::frames::{SharedFrames, decode_frame};

/// Which picture to show.
#[derive(Debug, Clone, PartialEq)]
pub enum PictureChoice {
    /// The open clip's frame.
    VideoFrame,
    /// A PNG or JPEG file.
    Still(PathBuf),
    /// A planar target imaged through the lens.
    Target(TargetPattern),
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
    Target(TargetPattern, Box<Lens>),
}

/// A finished picture and what made it.
pub struct Made {
    /// The picture.
    pub image: Arc<RgbaImage>,
    /// Which decoder, or what made it, and why (for the UI).
    pub origin: String,
}

/// What a job that died without a result says.
const STOPPED: &str = "making the picture stopped unexpectedly (the decoder failed)";

/// A picture being made.
pub struct Job {
    /// What it is for.
    pub key: PictureKey,
    receiver: Receiver<Result<Made, String>>,
}

impl Job {
    /// Starts making the picture of `key` (the clip is needed for video
    /// frames; `frames` keeps the decoder, and ffmpeg's stream, between jobs).
    pub fn start(
        key: PictureKey,
        clip: Option<Arc<Clip>>,
        frames: SharedFrames,
        notify: impl Fn() + Send + 'static,
    ) -> Self {
        let (sender, receiver) = channel();
        let job_key = key.clone();
        std::thread::spawn(move || {
            let result = make(&job_key, clip.as_deref(), &frames).map_err(|e| e.to_string());
            let _ = sender.send(result);
            notify();
        });
        Self { key, receiver }
    }

    /// The result once it is there (an error if the job died without one,
    /// so the preview never waits for it forever).
    pub fn poll(&self) -> Option<Result<Made, String>> {
        match self.receiver.try_recv() {
            Ok(result) => Some(result),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(STOPPED.into())),
        }
    }

    /// Waits for the result (tests and headless rendering).
    pub fn wait(&self) -> Result<Made, String> {
        self.receiver.recv().unwrap_or_else(|_| Err(STOPPED.into()))
    }
}

fn make(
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
            image: Arc::new(read_still(path)?),
            origin: format!("still image {}", path.display()),
        }),
        PictureKey::Target(pattern, lens) => Ok(Made {
            image: Arc::new(synthetic_target(lens, *pattern, 48.0)),
            origin: format!(
                "synthetic {pattern:?} target imaged through the lens ({}×{})",
                lens.width, lens.height
            ),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_job_that_dies_without_a_result_reports_it() {
        let (sender, receiver) = channel();
        let job = Job {
            key: PictureKey::Still("x.png".into()),
            receiver,
        };
        assert!(job.poll().is_none(), "still running");
        drop(sender);
        let result = job.poll().expect("an answer once the job is gone");
        assert_eq!(result.err().as_deref(), Some(STOPPED));
    }
}
