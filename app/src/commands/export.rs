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
    let mut out = output(out_path)?;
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
