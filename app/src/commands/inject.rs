//! `gyrolens inject`: mux JSONL telemetry into a video.

use std::fs::File;
use std::io::Read as _;
use std::path::Path;

use anyhow::Context as _;
use gyrolens_core::container::{InjectOptions, WriteError, inject_with};
use gyrolens_core::export::jsonl::{
    JsonlError, read_jsonl_numbered, utf8_text, validate_for_inject,
};
use gyrolens_core::source::FileSource;

use crate::Failure;

/// Reads the telemetry, writes the output, reports what was written.
pub fn run(
    video: &Path,
    telemetry: &Path,
    out_path: &Path,
    options: InjectOptions,
) -> Result<(), Failure> {
    let mut bytes = Vec::new();
    if telemetry == Path::new("-") {
        std::io::stdin()
            .read_to_end(&mut bytes)
            .context("cannot read standard input")?;
    } else {
        File::open(telemetry)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .with_context(|| format!("cannot read {}", telemetry.display()))?;
    }
    let not_telemetry = |e: JsonlError| {
        Failure::Unreadable(
            anyhow::Error::new(e)
                .context(format!("{} is not JSONL telemetry", telemetry.display())),
        )
    };
    let numbered = utf8_text(&bytes)
        .and_then(read_jsonl_numbered)
        .map_err(not_telemetry)?;
    if !options.force {
        validate_for_inject(&numbered).map_err(|e| {
            Failure::Unreadable(anyhow::Error::new(e).context(format!(
                "{} would make a file its own checker fails (--force writes it anyway)",
                telemetry.display()
            )))
        })?;
    }
    let messages: Vec<_> = numbered.into_iter().map(|(_, m)| m).collect();
    let source =
        FileSource::open(video).with_context(|| format!("cannot read {}", video.display()))?;
    let mut inputs = vec![video];
    if telemetry != Path::new("-") {
        inputs.push(telemetry);
    }
    let mut out = super::output(Some(out_path), &inputs)?;
    let report = inject_with(&source, &messages, options, &mut out).map_err(|e| match e {
        WriteError::Io(_) => Failure::Usage(e.into()),
        other => Failure::Unreadable(
            anyhow::Error::new(other).context(format!("cannot inject into {}", video.display())),
        ),
    })?;
    // Nothing is at `out_path` until the whole file is written.
    super::finish(out)?;
    eprintln!(
        "wrote {}: telemetry track {} with {} samples ({} bytes) for {} video frames; {} bytes in all{}",
        out_path.display(),
        report.track_id,
        report.samples,
        report.telemetry_bytes,
        report.video_frames,
        report.output_bytes,
        report.replaced.map_or_else(String::new, |id| format!(
            " (track {id}, the telemetry it had, is gone; its samples stay in the file, unreferenced)"
        ))
    );
    Ok(())
}
