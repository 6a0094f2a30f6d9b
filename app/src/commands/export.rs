//! `gyrolens export`: JSONL or per-stream CSV.

use std::path::Path;

use gyrolens_core::export::{CsvStream, write_csv, write_jsonl};

use super::{finish, open_clip, output, written};
use crate::{ExportFormat, Failure, StreamName};

/// Runs the export.
pub fn run(
    file: &Path,
    format: ExportFormat,
    stream: Option<StreamName>,
    out_path: Option<&Path>,
) -> Result<(), Failure> {
    if format == ExportFormat::Jsonl && stream.is_some() {
        return Err(Failure::Usage(anyhow::anyhow!(
            "--stream selects a CSV stream; JSONL always holds every message"
        )));
    }
    let clip = open_clip(file)?;
    if let Some(notice) = skipped(&clip, format) {
        eprintln!("{notice}");
    }
    let mut out = output(out_path, &[file])?;
    match format {
        ExportFormat::Jsonl => written(write_jsonl(clip.messages(), &mut out))?,
        ExportFormat::Csv => {
            let stream = match stream.unwrap_or(StreamName::Imu) {
                StreamName::Imu => CsvStream::Imu,
                StreamName::Quaternions => CsvStream::Quaternions,
                StreamName::Ois => CsvStream::Ois,
                StreamName::Ibis => CsvStream::Ibis,
                StreamName::Gps => CsvStream::Gps,
                StreamName::Frames => CsvStream::Frames,
            };
            written(write_csv(&clip, stream, &mut out))?;
        }
    }
    finish(out)
}

/// What the export leaves out: the samples that do not decode (each one
/// video frame; rows keep their own frame numbers, JSONL has no line for them).
fn skipped(clip: &gyrolens_core::clip::Clip, format: ExportFormat) -> Option<String> {
    const LISTED: usize = 5;
    let errors = &clip.decode_errors;
    if errors.is_empty() {
        return None;
    }
    let list: Vec<String> = errors
        .iter()
        .take(LISTED)
        .map(|e| {
            format!(
                "sample {} (video frame {}) at byte {}: {}",
                e.index + 1,
                e.index + 1,
                e.offset,
                e.message
            )
        })
        .collect();
    let more = errors.len().saturating_sub(LISTED);
    let how = match format {
        ExportFormat::Jsonl => "JSONL has no line for them",
        ExportFormat::Csv => "the other rows keep their video frame numbers",
    };
    Some(format!(
        "gyrolens: skipped {} telemetry sample{} that {} not decode ({how}): {}{}",
        errors.len(),
        if errors.len() == 1 { "" } else { "s" },
        if errors.len() == 1 { "does" } else { "do" },
        list.join("; "),
        if more > 0 {
            format!("; and {more} more")
        } else {
            String::new()
        }
    ))
}
