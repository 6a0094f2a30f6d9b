//! Where commands that make a video's worth of pictures (`stabilize`,
//! `undistort` of a clip) put them: an H.264 MP4 that appears only when
//! complete, or a folder of PNGs, each written whole.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use gyrolens_core::clip::Clip;
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::partial::Partial;
use gyrolens_core::render::encode::{EncoderChoice, Preset, VideoWriter};

use crate::Failure;

fn usage(message: String) -> Failure {
    Failure::Usage(anyhow!(message))
}

/// A video being written, or a folder of PNGs.
pub enum FrameSink {
    /// An MP4 written beside its target.
    Video(Box<VideoWriter>, Partial),
    /// `frame_NNNNN.png` files in a folder.
    Pictures(PathBuf),
}

impl FrameSink {
    /// Whether `out` names a folder (else an .mp4), or a usage error.
    pub fn is_folder(out: &Path) -> Result<bool, Failure> {
        let folder = out.as_os_str().to_string_lossy().ends_with('/') || out.is_dir();
        if !folder
            && out
                .extension()
                .is_none_or(|e| !e.eq_ignore_ascii_case("mp4"))
        {
            return Err(usage(format!(
                "{}: write an .mp4, or a folder (ending in /) for PNGs",
                out.display()
            )));
        }
        Ok(folder)
    }

    /// Starts writing pictures of `size` at `fps` to `out`, encoded at
    /// (crf, libx264 preset, encoder) when it is a video.
    pub fn open(
        out: &Path,
        size: (u32, u32),
        fps: f64,
        (crf, preset, encoder): (u8, Preset, EncoderChoice),
    ) -> Result<Self, Failure> {
        if Self::is_folder(out)? {
            std::fs::create_dir_all(out)
                .map_err(|e| usage(format!("cannot create {}: {e}", out.display())))?;
            return Ok(FrameSink::Pictures(out.to_path_buf()));
        }
        let partial = Partial::reserve(out, "part.mp4")
            .map_err(|e| usage(format!("cannot write beside {}: {e}", out.display())))?;
        let writer = VideoWriter::create(partial.path(), size, fps, (crf, preset), encoder)
            .map_err(|e| usage(e.to_string()))?;
        Ok(FrameSink::Video(Box::new(writer), partial))
    }

    /// Adds the picture of `frame` (0-based).
    pub fn write(&mut self, frame: usize, picture: &RgbaImage) -> Result<(), String> {
        match self {
            FrameSink::Video(writer, _) => writer.write(picture).map_err(|e| e.to_string()),
            FrameSink::Pictures(dir) => {
                let path = dir.join(format!("frame_{:05}.png", frame + 1));
                gyrolens_core::partial::write_complete(&path, &picture.encode_png(), &[])
                    .map_err(|e| format!("{}: {e}", path.display()))
            }
        }
    }

    /// Finishes the output; what was written, in words.
    pub fn finish(self, out: &Path, count: usize) -> Result<String, Failure> {
        match self {
            FrameSink::Video(writer, partial) => {
                let encoder = writer.description().to_string();
                writer.finish().map_err(|e| usage(e.to_string()))?;
                partial
                    .finish(out)
                    .map_err(|e| usage(format!("{}: {e}", out.display())))?;
                Ok(format!(
                    "wrote {} ({count} frames, {encoder})",
                    out.display()
                ))
            }
            FrameSink::Pictures(dir) => Ok(format!(
                "wrote {count} PNGs to {} (frame_NNNNN.png, 1-based)",
                dir.display()
            )),
        }
    }
}

/// The clip's frame rate from its video's frame times (30 without).
pub fn frame_rate(clip: &Clip) -> f64 {
    clip.video
        .as_ref()
        .and_then(|v| gyrolens_core::camera::timing::median_step(&v.frame_times_us))
        .map_or(30.0, |us| 1e6 / us)
}
