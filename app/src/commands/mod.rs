//! The command-line subcommands, each a thin layer over `gyrolens-core`.

pub mod boxes;
pub mod calibrate;
pub mod check;
pub mod convert;
pub mod dic;
pub mod export;
pub mod fix;
pub mod frames;
pub mod info;
pub mod inject;
pub mod lens;
pub mod recover;
pub mod render;
pub mod stabilize;
pub mod synth;
pub mod verify;

use gyrolens_core::images::limits::PixelLimit;
use std::io::{self, BufWriter, Write};
use std::path::Path;

use anyhow::Context as _;
use gyrolens_core::clip::{Clip, ClipError};

use crate::Failure;
use crate::progress::Reporter;

/// Opens and decodes a clip, with a progress bar on a terminal.
pub fn open_clip(path: &Path) -> Result<Clip, Failure> {
    let mut reporter = Reporter::new("decoding");
    Clip::open(path, &mut |p| reporter.update(p)).map_err(|e| match e {
        ClipError::Io { .. } | ClipError::Directory(_) => Failure::Usage(e.into()),
        other => Failure::Unreadable(other.into()),
    })
}

/// Puts the lens profile at `profile` on every frame of `clip` (`--lens`);
/// what changed, in words. A folder for `profile` is a library: its best
/// match for the clip is taken.
pub fn with_lens(clip: &mut Clip, profile: &Path) -> Result<Vec<String>, Failure> {
    let mut said = Vec::new();
    let chosen = if profile.is_dir() {
        let (best, why) = lens::best_match(clip, profile)?;
        said.push(why);
        best
    } else {
        profile.to_path_buf()
    };
    let lens = lens::load(&chosen, 1)?;
    said.extend(gyrolens_core::lens::apply::apply_profile(clip, &lens));
    Ok(said)
}

/// A clip's video frames decoded one at a time (in colour or grey), through the
/// decoder chosen automatically (ffmpeg when there is one, else the built-in).
pub struct ClipPictures(gyrolens_core::media::frames::FrameReader);

impl ClipPictures {
    /// The frames of `clip`, read from `path`.
    pub fn open(path: &Path, clip: &Clip) -> Result<Self, Failure> {
        use gyrolens_core::media::frames::{DecoderPreference, FrameReader};
        let codec = clip
            .video
            .as_ref()
            .map(|v| v.codec.clone())
            .ok_or_else(|| {
                Failure::Unreadable(anyhow::anyhow!("{} has no video track", path.display()))
            })?;
        FrameReader::open_file(path, &codec, DecoderPreference::Auto)
            .map(Self)
            .map_err(|e| Failure::Unreadable(e.into()))
    }

    /// Has ffmpeg scale frames wider than `max_width` down to it.
    pub fn limit_width(&mut self, max_width: Option<u32>) {
        self.0.limit_width(max_width);
    }

    /// Frame `index` (0-based) of `clip`, in colour.
    pub fn rgba(
        &mut self,
        clip: &Clip,
        index: usize,
    ) -> Result<gyrolens_core::images::rgba::RgbaImage, String> {
        self.0.clip_frame(clip, index).map_err(|e| e.to_string())
    }

    /// Frame `index` (0-based) of `clip`, grey.
    pub fn gray(
        &mut self,
        clip: &Clip,
        index: usize,
    ) -> Result<gyrolens_core::images::gray::GrayImage, String> {
        Ok(gyrolens_core::images::gray::GrayImage::from_rgba(
            &self.rgba(clip, index)?,
        ))
    }
}

/// Refuses to write `output` when it is one of `inputs` (usage error).
pub fn refuse_overwriting(output: &Path, inputs: &[&Path]) -> Result<(), Failure> {
    gyrolens_core::partial::refuse_input(output, inputs).map_err(|e| Failure::Usage(e.into()))
}

/// Whether two output paths name one file: the same existing file, or the
/// same absolute path.
pub fn same_target(a: &Path, b: &Path) -> bool {
    gyrolens_core::partial::same_file(a, b)
        || matches!((std::path::absolute(a), std::path::absolute(b)), (Ok(x), Ok(y)) if x == y)
}

/// Where a command writes: standard output, or a file that appears only when
/// complete (written beside it under a hidden name, flushed, synced and
/// renamed, so a failure half way leaves whatever was there before).
pub struct Output {
    writer: Box<dyn Write>,
    file: Option<(gyrolens_core::partial::Partial, std::path::PathBuf)>,
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.writer.flush()
    }
}

/// A buffered writer to `path` (refused when it is one of `inputs`, by file
/// identity), or to standard output when no path is given.
pub fn output(path: Option<&Path>, inputs: &[&Path]) -> Result<Output, Failure> {
    Ok(match path {
        Some(p) => {
            refuse_overwriting(p, inputs)?;
            let (partial, file) = gyrolens_core::partial::Partial::create(p, "part")
                .with_context(|| format!("cannot create {}", p.display()))?;
            Output {
                writer: Box::new(BufWriter::with_capacity(1 << 20, file)),
                file: Some((partial, p.to_path_buf())),
            }
        }
        None => Output {
            writer: Box::new(BufWriter::with_capacity(1 << 20, io::stdout().lock())),
            file: None,
        },
    })
}

/// Finishes writing (a file is synced and renamed into place), treating a
/// closed pipe (`| head`) as success.
pub fn finish(mut out: Output) -> Result<(), Failure> {
    match out.writer.flush() {
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => return Ok(()),
        other => other?,
    }
    drop(out.writer);
    if let Some((partial, target)) = out.file {
        partial
            .finish(&target)
            .with_context(|| format!("cannot write {}", target.display()))?;
    }
    Ok(())
}

/// Writes `bytes` to `path` as [`output`] does: never over one of `inputs`,
/// and only whole.
pub fn write_file(path: &Path, bytes: &[u8], inputs: &[&Path]) -> Result<(), Failure> {
    let mut out = output(Some(path), inputs)?;
    out.write_all(bytes)
        .with_context(|| format!("cannot write {}", path.display()))?;
    finish(out)
}

/// Maps a write error, treating a closed pipe as success.
pub fn written(result: io::Result<()>) -> Result<(), Failure> {
    match result {
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}

/// Parses `--max-pixels`: the largest picture decoded, in megapixels.
pub fn parse_pixel_limit(text: &str) -> Result<PixelLimit, String> {
    match text.trim().parse::<f64>() {
        Ok(mp) if mp.is_finite() && mp > 0.0 => Ok(PixelLimit::megapixels(mp)),
        _ => Err(format!(
            "expected a positive number of megapixels, got '{text}'"
        )),
    }
}

/// The 0-based frame range of `--frames A-B` (1-based, inclusive) over `count` frames.
pub fn frame_range(text: &str, count: usize) -> Result<std::ops::Range<usize>, Failure> {
    let bad = || {
        Failure::Usage(anyhow::anyhow!(
            "--frames {text:?}: use A-B, 1-based and inclusive, e.g. 1-30"
        ))
    };
    let (a, b) = text.split_once('-').ok_or_else(bad)?;
    let (a, b) = (
        a.trim().parse::<usize>().map_err(|_| bad())?,
        b.trim().parse::<usize>().map_err(|_| bad())?,
    );
    if a == 0 || b < a {
        return Err(bad());
    }
    if b > count {
        return Err(Failure::Usage(anyhow::anyhow!(
            "--frames {text}: the clip has {count} frames"
        )));
    }
    Ok(a - 1..b)
}
