//! `gyrolens recover`: a readable movie from a recording cut short.

use std::path::Path;

use anyhow::Context as _;
use gyrolens_core::container::{BoxTree, Movie, WriteError};
use gyrolens_core::rebuild::{RebuildReport, Reference, rebuild};
use gyrolens_core::source::FileSource;

use crate::Failure;

/// Scans `input`, writes what survives to `out_path`, reports what it wrote.
pub fn run(input: &Path, reference: Option<&Path>, out_path: &Path) -> Result<(), Failure> {
    let source =
        FileSource::open(input).with_context(|| format!("cannot read {}", input.display()))?;
    let reference_video = match reference {
        Some(path) => {
            let good = FileSource::open(path)
                .with_context(|| format!("cannot read the reference {}", path.display()))?;
            let movie = Movie::read(&good, &BoxTree::read(&good));
            let video = Reference::from_movie(&movie)
                .map_err(|why| Failure::Unreadable(anyhow::anyhow!("{}: {why}", path.display())))?;
            Some(video)
        }
        None => None,
    };
    let mut inputs = vec![input];
    inputs.extend(reference);
    let mut out = super::output(Some(out_path), &inputs)?;
    let report = rebuild(&source, reference_video.as_ref(), &mut out).map_err(|e| match e {
        WriteError::Io(_) => Failure::Usage(e.into()),
        other => Failure::Unreadable(
            anyhow::Error::new(other).context(format!("cannot recover {}", input.display())),
        ),
    })?;
    super::finish(out)?;
    let video = match report.video_frames {
        Some(frames) => format!(
            "{frames} video frames ({} keyframes) with the reference's {} setup ({}){}",
            report.keyframes,
            report.codec.map_or("video", |c| c.name()),
            report.proof.as_ref().map_or_else(String::new, |p| p.describe()),
            match report.missing_video_frames {
                0 => String::new(),
                n => format!(
                    " ({n} lost from the data: their places are left empty, so the frames after them keep their times)"
                ),
            }
        ),
        None => "no video (give --reference GOOD.mp4, a complete recording from the same camera and mode, to rebuild it)".into(),
    };
    let damaged = if report.damaged_samples > 0 {
        format!(
            "; {} damaged telemetry message{} left out",
            report.damaged_samples,
            if report.damaged_samples == 1 { "" } else { "s" }
        )
    } else {
        String::new()
    };
    eprintln!(
        "wrote {}: {} telemetry samples and {video}{}{damaged}; {} bytes",
        out_path.display(),
        report.telemetry_samples,
        audio(&report),
        report.output_bytes
    );
    Ok(())
}

/// What became of the reference's audio, for the report's line.
fn audio(report: &RebuildReport) -> String {
    let left_out = match report.left_out_bytes {
        0 => String::new(),
        n => format!(
            "; {n} bytes between the samples are neither video, audio nor telemetry (another track's, or damaged) and were left out"
        ),
    };
    match (&report.audio_frames, &report.audio_refused) {
        (Some(frames), _) => format!(
            "; {frames} AAC audio frames ({:.3} s) carried across{left_out}",
            report.audio_seconds
        ),
        (None, Some(why)) => format!("; no audio: {why}{left_out}"),
        (None, None) => left_out,
    }
}
