//! Exports that stream: a clip's telemetry read run by run through its
//! index, each run decoded on one thread while the run before is formatted
//! and written on another, in memory that does not grow with the clip. The
//! rows and lines are those of the whole-clip export ([`super::csv`],
//! [`super::jsonl`]); a file this cannot stream (no sound index, the header
//! not in the first sample) is exported whole instead.

use std::io::{self, Write};
use std::ops::Range;
use std::sync::mpsc::sync_channel;

use super::csv::{CsvFrame, CsvFrames, CsvStream, write_csv_header, write_csv_rows};
use super::jsonl::write_jsonl;
use super::selection::Selection;
use crate::clip::{DecodedSample, SampleError, VideoInfo, decode_sample_range};
use crate::container::telemetry::find_telemetry_tracks;
use crate::container::{BoxTree, Movie};
use crate::schema::Main;
use crate::schema::header::ClipMetadata;
use crate::source::ByteSource;
use crate::streams::Streams;

/// Samples decoded per run.
const RUN_SAMPLES: usize = 256;

/// Runs decoded ahead of the one being written.
const RUNS_AHEAD: usize = 2;

/// Decode failures whose details a report keeps (the rest are counted).
const ERRORS_KEPT: usize = 64;

/// What a streamed export writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamedFormat {
    /// One JSON `Main` per line.
    Jsonl,
    /// One CSV stream.
    Csv(CsvStream),
}

/// Which samples a streamed export keeps.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StreamedSelection {
    /// Video frames, 0-based, half-open (`None`: all).
    pub frames: Option<Range<usize>>,
    /// Seconds since the first frame's start, inclusive (`None`: all).
    pub seconds: Option<(f64, f64)>,
}

/// What a streamed export did.
#[derive(Debug, Clone, Default)]
pub struct StreamedReport {
    /// Samples decoded.
    pub samples: usize,
    /// The first samples that did not decode.
    pub decode_errors: Vec<SampleError>,
    /// How many did not decode, in all.
    pub decode_error_count: usize,
}

/// Why an export did not stream.
#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    /// The file cannot be streamed: export it whole (nothing was written).
    #[error("not streamed: {0}")]
    NotStreamable(String),
    /// Writing failed part way.
    #[error(transparent)]
    Io(#[from] io::Error),
}

/// A clip opened for a streamed export: its index read, no sample decoded.
pub struct StreamedClip<'a> {
    source: &'a (dyn ByteSource + Sync),
    movie: Movie,
    track_index: usize,
    video: Option<VideoInfo>,
}

impl<'a> StreamedClip<'a> {
    /// Reads the index of `source`; `NotStreamable` when it has no sound index
    /// with a Gyroflow telemetry track.
    pub fn open(source: &'a (dyn ByteSource + Sync)) -> Result<Self, StreamError> {
        let tree = BoxTree::read(source);
        let movie = Movie::read(source, &tree);
        if movie.moov_offset.is_none() {
            return Err(StreamError::NotStreamable("no index (moov)".into()));
        }
        let track_index = find_telemetry_tracks(source, &movie)
            .first()
            .map(|c| c.track_index)
            .ok_or_else(|| StreamError::NotStreamable("no Gyroflow telemetry track".into()))?;
        let video = VideoInfo::of_movie(&movie);
        Ok(Self {
            source,
            movie,
            track_index,
            video,
        })
    }

    /// Video frames or telemetry samples, whichever are more (what frame
    /// numbers are checked against).
    pub fn frame_count(&self) -> usize {
        let samples = self.movie.tracks[self.track_index].samples.len();
        self.video
            .as_ref()
            .map_or(samples, |v| v.frame_count.max(samples))
    }

    /// Writes `format` of the samples `selection` keeps to `out`, decoding
    /// ahead on a second thread.
    pub fn export(
        &self,
        format: StreamedFormat,
        selection: &StreamedSelection,
        out: &mut dyn Write,
    ) -> Result<StreamedReport, StreamError> {
        let track = &self.movie.tracks[self.track_index];
        let total = track.samples.len();
        let timescale = self.movie.movie_timescale;
        std::thread::scope(|scope| {
            let (send, runs) = sync_channel::<(Vec<DecodedSample>, Vec<SampleError>)>(RUNS_AHEAD);
            scope.spawn(move || {
                for start in (0..total).step_by(RUN_SAMPLES) {
                    let range = start..(start + RUN_SAMPLES).min(total);
                    let run =
                        decode_sample_range(self.source, track, range, timescale, &mut |_| {});
                    // The writer stopped (it failed, or will export whole).
                    if send.send(run).is_err() {
                        return;
                    }
                }
            });
            let mut writer = RunWriter::new(format, selection, self.frame_times());
            for (samples, errors) in runs {
                writer.write_run(&samples, errors, out)?;
            }
            writer.finish(out)
        })
    }

    /// The video's frame times, µs, when it has a video.
    fn frame_times(&self) -> &[f64] {
        self.video.as_ref().map_or(&[], |v| &v.frame_times_us)
    }
}

/// The state carried from run to run.
struct RunWriter<'a> {
    format: StreamedFormat,
    wanted: &'a StreamedSelection,
    frame_times: &'a [f64],
    /// The header and the selection in camera time, once the first run is read.
    started: Option<(Main, Selection)>,
    /// Whether a JSONL line was written (the first carries the header).
    lines: bool,
    report: StreamedReport,
}

impl<'a> RunWriter<'a> {
    fn new(format: StreamedFormat, wanted: &'a StreamedSelection, frame_times: &'a [f64]) -> Self {
        Self {
            format,
            wanted,
            frame_times,
            started: None,
            lines: false,
            report: StreamedReport::default(),
        }
    }

    /// Takes the header and the time origin from the first run (refusing a
    /// file whose first sample does not carry the header) and writes the
    /// CSV header row.
    fn start(&mut self, samples: &[DecodedSample], out: &mut dyn Write) -> Result<(), StreamError> {
        let first = samples
            .first()
            .filter(|s| s.index == 0 && s.message.header.is_some())
            .ok_or_else(|| {
                StreamError::NotStreamable("the first sample does not carry the header".into())
            })?;
        let origin = samples
            .iter()
            .find_map(|s| s.message.frame.as_ref())
            .map(|f| f.start_timestamp_us)
            .ok_or_else(|| StreamError::NotStreamable("the first run holds no frame".into()))?;
        let selection = Selection {
            frames: self.wanted.frames.clone(),
            time_us: self
                .wanted
                .seconds
                .map(|(a, b)| (origin + a * 1e6, origin + b * 1e6)),
        };
        let header = Main {
            header: first.message.header.clone(),
            ..Main::default()
        };
        if let StreamedFormat::Csv(stream) = self.format {
            write_csv_header(stream, out)?;
        }
        self.started = Some((header, selection));
        Ok(())
    }

    fn write_run(
        &mut self,
        samples: &[DecodedSample],
        errors: Vec<SampleError>,
        out: &mut dyn Write,
    ) -> Result<(), StreamError> {
        if self.started.is_none() {
            self.start(samples, out)?;
        }
        let Some((header, selection)) = &self.started else {
            return Ok(());
        };
        self.report.samples += samples.len();
        self.report.decode_error_count += errors.len();
        let room = ERRORS_KEPT.saturating_sub(self.report.decode_errors.len());
        self.report
            .decode_errors
            .extend(errors.into_iter().take(room));
        match self.format {
            StreamedFormat::Jsonl => {
                for s in samples.iter().filter(|s| selection.keeps(s)) {
                    if !self.lines && s.message.header.is_none() {
                        let mut first = s.message.clone();
                        first.header.clone_from(&header.header);
                        write_jsonl([&first], out)?;
                    } else {
                        write_jsonl([&s.message], out)?;
                    }
                    self.lines = true;
                }
            }
            StreamedFormat::Csv(stream) => {
                let clip_meta: Option<&ClipMetadata> =
                    header.header.as_ref().and_then(|h| h.clip.as_ref());
                let frames: Vec<CsvFrame<'_>> = samples
                    .iter()
                    .filter_map(|s| {
                        Some(CsvFrame {
                            video_frame: s.index,
                            metadata: s.message.frame.as_ref()?,
                            video_time_us: self.frame_times.get(s.index).copied(),
                        })
                    })
                    .collect();
                let metadata: Vec<_> = frames.iter().map(|f| f.metadata).collect();
                let mut streams = Streams::with_capacity_for(&metadata);
                for (n, f) in frames.iter().enumerate() {
                    streams.push_frame(n as u32, f.metadata, clip_meta);
                }
                let run = CsvFrames {
                    streams: &streams,
                    frames,
                };
                write_csv_rows(&run, stream, selection, out)?;
            }
        }
        Ok(())
    }

    fn finish(self, out: &mut dyn Write) -> Result<StreamedReport, StreamError> {
        if self.started.is_none() {
            return Err(StreamError::NotStreamable(
                "the track has no samples".into(),
            ));
        }
        out.flush()?;
        Ok(self.report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clip::Clip;
    use crate::container::{SampleTiming, telemetry_only_mp4};
    use crate::export::csv::write_csv_selected;
    use crate::export::selection::selected_messages;
    use crate::synth::{SynthConfig, synthesize};

    const STREAMS: [CsvStream; 8] = [
        CsvStream::Imu,
        CsvStream::Quaternions,
        CsvStream::Ois,
        CsvStream::Ibis,
        CsvStream::Gps,
        CsvStream::Eis,
        CsvStream::Lens,
        CsvStream::Frames,
    ];

    /// The whole-clip export of `format` under `wanted`.
    fn whole(bytes: &[u8], format: StreamedFormat, wanted: &StreamedSelection) -> Vec<u8> {
        let clip = Clip::read("c.mp4", &bytes, &mut |_| {}).unwrap();
        let origin = clip.frame(0).map_or(0.0, |f| f.start_timestamp_us);
        let selection = Selection {
            frames: wanted.frames.clone(),
            time_us: wanted
                .seconds
                .map(|(a, b)| (origin + a * 1e6, origin + b * 1e6)),
        };
        let mut out = Vec::new();
        match format {
            StreamedFormat::Jsonl => {
                write_jsonl(&selected_messages(&clip, &selection), &mut out).unwrap()
            }
            StreamedFormat::Csv(stream) => {
                write_csv_selected(&clip, stream, &selection, &mut out).unwrap()
            }
        }
        out
    }

    fn streamed(bytes: &[u8], format: StreamedFormat, wanted: &StreamedSelection) -> Vec<u8> {
        let source: &(dyn ByteSource + Sync) = &bytes;
        let clip = StreamedClip::open(source).unwrap();
        let mut out = Vec::new();
        clip.export(format, wanted, &mut out).unwrap();
        out
    }

    #[test]
    fn a_streamed_export_writes_what_the_whole_clip_export_writes() {
        // Longer than two runs, with GPS, and a sample that does not decode.
        let messages = synthesize(&SynthConfig {
            frames: 700,
            gps: true,
            ..SynthConfig::default()
        });
        let mut file =
            telemetry_only_mp4(&messages, &SampleTiming::constant_rate(30.0, 700)).unwrap();
        let good = Clip::read("good.mp4", &&file[..], &mut |_| {}).unwrap();
        let s = &good.samples[300];
        file[s.offset as usize..(s.offset + u64::from(s.size)) as usize].fill(0xff);
        let demo =
            std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo.mp4")).unwrap();
        let selections = [
            StreamedSelection::default(),
            StreamedSelection {
                frames: Some(250..520),
                seconds: None,
            },
            StreamedSelection {
                frames: None,
                seconds: Some((1.5, 12.25)),
            },
        ];
        let formats =
            std::iter::once(StreamedFormat::Jsonl).chain(STREAMS.map(StreamedFormat::Csv));
        for format in formats {
            for wanted in &selections {
                for (name, bytes) in [("synthetic", &file), ("demo", &demo)] {
                    let (a, b) = (
                        whole(bytes, format, wanted),
                        streamed(bytes, format, wanted),
                    );
                    assert!(
                        a == b,
                        "{name} {format:?} {wanted:?}: {} vs {} bytes",
                        a.len(),
                        b.len()
                    );
                }
            }
        }
        let source: &(dyn ByteSource + Sync) = &&file[..];
        let report = StreamedClip::open(source)
            .unwrap()
            .export(
                StreamedFormat::Jsonl,
                &StreamedSelection::default(),
                &mut io::sink(),
            )
            .unwrap();
        assert_eq!((report.samples, report.decode_error_count), (699, 1));
        assert_eq!(report.decode_errors[0].index, 300);
    }

    #[test]
    fn a_file_without_an_index_is_not_streamed() {
        let source: &(dyn ByteSource + Sync) = &&b"not a movie at all"[..];
        assert!(matches!(
            StreamedClip::open(source),
            Err(StreamError::NotStreamable(_))
        ));
    }
}
