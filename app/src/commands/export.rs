//! `gyrolens export`: JSONL or per-stream CSV.

use std::path::Path;

use gyrolens_core::clip::{Clip, SampleError};
use gyrolens_core::export::csv::{CsvStream, write_csv_selected};
use gyrolens_core::export::jsonl::write_jsonl;
use gyrolens_core::export::selection::{Selection, selected_messages};
use gyrolens_core::export::streamed::{
    StreamError, StreamedClip, StreamedFormat, StreamedSelection,
};
use gyrolens_core::source::FileSource;

use super::{finish, open_clip, output, written};
use crate::{ExportFormat, Failure, StreamName};

/// What `gyrolens export` was asked for.
pub struct ExportArgs<'a> {
    /// The clip.
    pub file: &'a Path,
    /// JSONL or CSV.
    pub format: ExportFormat,
    /// The CSV stream.
    pub stream: Option<StreamName>,
    /// `--frames A-B`.
    pub frames: Option<&'a str>,
    /// `--from`, s since the first frame.
    pub from: Option<f64>,
    /// `--to`, s since the first frame.
    pub to: Option<f64>,
    /// The output (standard output without).
    pub out_path: Option<&'a Path>,
}

/// What `--frames`, `--from` and `--to` keep, over `count` video frames.
fn wanted(count: usize, args: &ExportArgs<'_>) -> Result<StreamedSelection, Failure> {
    let frames = args
        .frames
        .map(|text| super::frame_range(text, count))
        .transpose()?;
    for (name, v) in [("--from", args.from), ("--to", args.to)] {
        if v.is_some_and(|s| !s.is_finite() || s < 0.0) {
            return Err(Failure::Usage(anyhow::anyhow!(
                "{name} must be a time ≥ 0 s"
            )));
        }
    }
    let seconds = match (args.from, args.to) {
        (None, None) => None,
        (from, to) => {
            let (a, b) = (from.unwrap_or(0.0), to.unwrap_or(f64::INFINITY));
            if b < a {
                return Err(Failure::Usage(anyhow::anyhow!("--to comes before --from")));
            }
            Some((a, b))
        }
    };
    Ok(StreamedSelection { frames, seconds })
}

/// The selection `--frames`, `--from` and `--to` make on `clip`.
fn selection(clip: &Clip, args: &ExportArgs<'_>) -> Result<Selection, Failure> {
    let count = clip
        .video
        .as_ref()
        .map_or(clip.telemetry.sample_count, |v| {
            v.frame_count.max(clip.telemetry.sample_count)
        });
    let wanted = wanted(count, args)?;
    let origin = clip.frame(0).map_or(0.0, |f| f.start_timestamp_us);
    Ok(Selection {
        frames: wanted.frames,
        time_us: wanted
            .seconds
            .map(|(a, b)| (origin + a * 1e6, origin + b * 1e6)),
    })
}

/// The CSV stream `--stream` names (IMU without).
fn csv_stream(name: Option<StreamName>) -> CsvStream {
    match name.unwrap_or(StreamName::Imu) {
        StreamName::Imu => CsvStream::Imu,
        StreamName::Quaternions => CsvStream::Quaternions,
        StreamName::Ois => CsvStream::Ois,
        StreamName::Ibis => CsvStream::Ibis,
        StreamName::Gps => CsvStream::Gps,
        StreamName::Eis => CsvStream::Eis,
        StreamName::Lens => CsvStream::Lens,
        StreamName::Frames => CsvStream::Frames,
    }
}

/// Exports a clip with a sound index run by run, decoding ahead on a second
/// thread in constant memory; `None` when the file is not streamed (nothing
/// was written: export it whole).
fn streamed(args: &ExportArgs<'_>) -> Option<Result<(), Failure>> {
    let source = FileSource::open(args.file).ok()?;
    let clip = StreamedClip::open(&source).ok()?;
    let format = match args.format {
        ExportFormat::Jsonl => StreamedFormat::Jsonl,
        ExportFormat::Csv => StreamedFormat::Csv(csv_stream(args.stream)),
    };
    let run = || -> Result<Option<()>, Failure> {
        let selection = wanted(clip.frame_count(), args)?;
        let mut out = output(args.out_path, &[args.file])?;
        match clip.export(format, &selection, &mut out) {
            Ok(report) => {
                if let Some(notice) = skipped(
                    &report.decode_errors,
                    report.decode_error_count,
                    args.format,
                ) {
                    eprintln!("{notice}");
                }
                finish(out)?;
                Ok(Some(()))
            }
            Err(StreamError::NotStreamable(_)) => Ok(None),
            Err(StreamError::Io(e)) => {
                written(Err(e))?;
                Ok(Some(()))
            }
        }
    };
    run().transpose()
}

/// Runs the export.
pub fn run(args: &ExportArgs<'_>) -> Result<(), Failure> {
    if args.format == ExportFormat::Jsonl && args.stream.is_some() {
        return Err(Failure::Usage(anyhow::anyhow!(
            "--stream selects a CSV stream; JSONL always holds every message"
        )));
    }
    if let Some(done) = streamed(args) {
        return done;
    }
    let clip = open_clip(args.file)?;
    let selection = selection(&clip, args)?;
    if let Some(notice) = skipped(&clip.decode_errors, clip.decode_errors.len(), args.format) {
        eprintln!("{notice}");
    }
    let mut out = output(args.out_path, &[args.file])?;
    match args.format {
        ExportFormat::Jsonl => {
            let messages = selected_messages(&clip, &selection);
            written(write_jsonl(&messages, &mut out))?
        }
        ExportFormat::Csv => {
            let stream = csv_stream(args.stream);
            written(write_csv_selected(&clip, stream, &selection, &mut out))?;
        }
    }
    finish(out)
}

/// What the export leaves out: the samples that do not decode (each one
/// video frame; rows keep their own frame numbers, JSONL has no line for them).
fn skipped(errors: &[SampleError], count: usize, format: ExportFormat) -> Option<String> {
    const LISTED: usize = 5;
    if count == 0 {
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
    let more = count.saturating_sub(list.len());
    let how = match format {
        ExportFormat::Jsonl => "JSONL has no line for them",
        ExportFormat::Csv => "the other rows keep their video frame numbers",
    };
    Some(format!(
        "gyrolens: skipped {count} telemetry sample{} that {} not decode ({how}): {}{}",
        if count == 1 { "" } else { "s" },
        if count == 1 { "does" } else { "do" },
        list.join("; "),
        if more > 0 {
            format!("; and {more} more")
        } else {
            String::new()
        }
    ))
}
