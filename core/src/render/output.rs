//! A whole ground-truth clip on disk: frames rendered one at a time into an
//! H.264 video, the telemetry of the same truth injected as the spec's track,
//! the truth JSON beside it. The output appears only when complete (it is
//! written to a temporary file beside it and renamed).

use std::io::{BufWriter, Write};
use std::path::Path;

use super::encode::{EncodeError, EncoderChoice, Preset, VideoWriter};
use super::record::TruthRecord;
use super::{RenderConfig, Renderer};
use crate::container::{WriteError, inject};
use crate::partial::Partial;
use crate::source::FileSource;
use crate::synth::synthesize;

/// How the video is encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VideoSettings {
    /// Which encoder.
    pub encoder: EncoderChoice,
    /// libx264's constant rate factor (OpenH264 gets a comparable bit rate).
    pub crf: u8,
}

impl Default for VideoSettings {
    fn default() -> Self {
        Self {
            encoder: EncoderChoice::Auto,
            crf: 18,
        }
    }
}

/// What was written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClipReport {
    /// Frames rendered.
    pub frames: usize,
    /// Size of the output, bytes.
    pub bytes: u64,
    /// Which encoder made the video.
    pub encoder: String,
}

/// Why a clip could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ClipError {
    /// Encoding the video failed.
    #[error(transparent)]
    Encode(#[from] EncodeError),
    /// Muxing the telemetry failed.
    #[error("cannot add the telemetry track: {0}")]
    Inject(#[from] WriteError),
    /// A file could not be written.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        error: std::io::Error,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ClipError + '_ {
    move |error| ClipError::Io {
        path: path.display().to_string(),
        error,
    }
}

/// Renders the clip of `config` to `out` (and its truth to `truth_json`), calling
/// `progress(done, total)` after each frame.
pub fn write_clip(
    config: &RenderConfig,
    out: &Path,
    truth_json: Option<&Path>,
    video: VideoSettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<ClipReport, ClipError> {
    let synth = &config.synth;
    let mut renderer = Renderer::new(config);
    let video_path = Partial::reserve(out, "video.mp4").map_err(io_err(out))?;
    let mut writer = VideoWriter::create(
        video_path.path(),
        (synth.width, synth.height),
        synth.fps,
        (video.crf, Preset::Medium),
        video.encoder,
    )?;
    let encoder = writer.description().to_string();
    for i in 0..synth.frames {
        let frame = renderer.render_frame(i);
        writer.write(&frame)?;
        progress(i + 1, synth.frames);
    }
    writer.finish()?;
    let messages = synthesize(synth);
    let source = FileSource::open(video_path.path()).map_err(io_err(video_path.path()))?;
    let (partial, file) = Partial::create(out, "part").map_err(io_err(out))?;
    let mut writer = BufWriter::new(file);
    inject(&source, &messages, false, &mut writer)?;
    let file = writer
        .into_inner()
        .map_err(|e| io_err(partial.path())(e.into_error()))?;
    file.sync_all().map_err(io_err(partial.path()))?;
    partial.finish(out).map_err(io_err(out))?;
    if let Some(path) = truth_json {
        let (partial, mut f) = Partial::create(path, "part").map_err(io_err(path))?;
        f.write_all(TruthRecord::of(&renderer).to_json().as_bytes())
            .map_err(io_err(partial.path()))?;
        partial.finish(path).map_err(io_err(path))?;
    }
    let bytes = std::fs::metadata(out).map_err(io_err(out))?.len();
    Ok(ClipReport {
        frames: synth.frames,
        bytes,
        encoder,
    })
}
