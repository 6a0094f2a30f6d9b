//! The decoded clip: header, frames, per-sample decode errors, container facts
//! and the streams, from one MP4 file.

use std::path::Path;

use prost::Message as _;
use serde::Serialize;

use crate::container::recover::{
    Recovery, missing_frames, recovered_track, scan_telemetry, scanned_times_us,
};
use crate::container::{
    BoxTree, ContainerProblem, DiscoveryRule, Movie, SampleRef, TelemetryCandidate, Track,
    find_telemetry_tracks,
};
use crate::schema::{FrameMetadata, Header, Main};
use crate::source::{ByteSource, FileSource};
use crate::streams::Streams;

/// Why a file cannot be read as a clip at all.
#[derive(Debug, thiserror::Error)]
pub enum ClipError {
    /// The file could not be opened or read.
    #[error("cannot read {path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The path is a directory.
    #[error("{0} is a directory, not a clip")]
    Directory(String),
    /// The file has no readable `moov`.
    #[error("{0}")]
    NotAMovie(String),
    /// No track carries Gyroflow telemetry.
    #[error(
        "no Gyroflow telemetry track among {tracks} (looked for handler 'meta' with sample entry 'gyrf', 'gpmd' named 'GyroflowTelemetry', or a first sample starting with 'GyroflowProtobuf'){problems}"
    )]
    NoTelemetryTrack {
        /// What tracks there are, e.g. "2 tracks: #1 vide/avc1, #2 soun/mp4a".
        tracks: String,
        /// The container problems that may explain it, as text ("" when none).
        problems: String,
        /// The same problems, located.
        located: Vec<ContainerProblem>,
    },
    /// The file holds a camera's own telemetry that could not be read.
    #[error("{name}: {error}")]
    Import {
        /// The file.
        name: String,
        /// Why.
        error: crate::imported::read::ImportError,
    },
    /// A telemetry track exists but not one of its samples could be decoded.
    #[error(
        "telemetry track {track_id} has {sample_count} samples and none could be decoded{problems}"
    )]
    NoReadableSample {
        /// The telemetry track.
        track_id: u32,
        /// Samples in its sample table.
        sample_count: usize,
        /// Container problems and the first sample errors, as text.
        problems: String,
        /// The container problems, located.
        located: Vec<ContainerProblem>,
        /// The sample errors.
        sample_errors: Vec<SampleError>,
    },
}

/// "; container problems: …" listing the first few problems, or "" when there are none.
fn problems_text(movie: &Movie, errors: &[SampleError]) -> String {
    let mut items: Vec<String> = movie
        .problems
        .iter()
        .map(|p| format!("{} at offset {}: {}", p.path, p.offset, p.message))
        .collect();
    items.extend(
        errors
            .iter()
            .map(|e| format!("sample {} at offset {}: {}", e.index, e.offset, e.message)),
    );
    if items.is_empty() {
        return String::new();
    }
    let more = items.len().saturating_sub(5);
    items.truncate(5);
    let tail = if more > 0 {
        format!("; and {more} more")
    } else {
        String::new()
    };
    format!("; problems: {}{tail}", items.join("; "))
}

/// What went wrong with one telemetry sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleErrorKind {
    /// The sample has zero bytes.
    Empty,
    /// The sample's bytes lie (partly) past the end of the file.
    PastEndOfFile,
    /// The bytes are not a valid `Main` protobuf message.
    Protobuf,
}

/// A telemetry sample that could not be decoded.
#[derive(Debug, Clone, Serialize)]
pub struct SampleError {
    /// 0-based sample index in the telemetry track.
    pub index: usize,
    /// Byte offset of the sample in the file.
    pub offset: u64,
    /// Sample size in bytes.
    pub size: u32,
    /// What kind of failure.
    pub kind: SampleErrorKind,
    /// The decoder's (or reader's) message.
    pub message: String,
}

/// A decoded telemetry sample.
#[derive(Debug, Clone)]
pub struct DecodedSample {
    /// 0-based sample index in the telemetry track.
    pub index: usize,
    /// Byte offset in the file.
    pub offset: u64,
    /// Size in bytes.
    pub size: u32,
    /// Presentation time of the sample in the container, µs.
    pub container_time_us: f64,
    /// The decoded message, exactly as in the file.
    pub message: Main,
}

/// A frame: a decoded sample that carries `FrameMetadata`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct FrameRef {
    /// Index into `Clip::samples`.
    pub sample: usize,
    /// Presentation time of the video frame with the same index, µs, when a video track exists.
    pub video_time_us: Option<f64>,
}

/// Facts about the video track, needed to check the 1:1 sample-to-frame rule.
#[derive(Debug, Clone, Serialize)]
pub struct VideoInfo {
    /// Index into `Movie::tracks`.
    pub track_index: usize,
    /// `tkhd` track id.
    pub track_id: u32,
    /// Codec fourcc of the first sample entry, e.g. `avc1`.
    pub codec: String,
    /// Coded width in px.
    pub width: u32,
    /// Coded height in px.
    pub height: u32,
    /// Number of frames (samples).
    pub frame_count: usize,
    /// Frame presentation times in µs, in display order.
    pub frame_times_us: Vec<f64>,
    /// Mean frame rate from the presentation times, fps.
    pub frame_rate: Option<f64>,
    /// Duration from the media header, µs.
    pub duration_us: f64,
}

/// Facts about the telemetry track.
#[derive(Debug, Clone, Serialize)]
pub struct TelemetryInfo {
    /// Index into `Movie::tracks`.
    pub track_index: usize,
    /// `tkhd` track id.
    pub track_id: u32,
    /// Which rule found it.
    pub rule: DiscoveryRule,
    /// Sample entry fourcc.
    pub sample_entry: String,
    /// Number of samples in the track.
    pub sample_count: usize,
    /// Total telemetry bytes.
    pub total_bytes: u64,
}

/// Progress of a long decode, for progress bars.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Samples decoded so far.
    pub done: usize,
    /// Samples in all.
    pub total: usize,
}

/// A whole decoded clip.
#[derive(Debug, Clone)]
pub struct Clip {
    /// File name as given.
    pub file_name: String,
    /// File size in bytes.
    pub file_size: u64,
    /// The box tree (top level and containers).
    pub tree: BoxTree,
    /// The movie: tracks, timescales, sample tables, container problems.
    pub movie: Movie,
    /// Every track that looks like telemetry (the first is the one decoded).
    pub telemetry_candidates: Vec<TelemetryCandidate>,
    /// The decoded telemetry track.
    pub telemetry: TelemetryInfo,
    /// The video track, if any.
    pub video: Option<VideoInfo>,
    /// The decoded samples, in sample order.
    pub samples: Vec<DecodedSample>,
    /// Samples that could not be decoded.
    pub decode_errors: Vec<SampleError>,
    /// Index into `samples` of the first sample with a header.
    pub header_sample: Option<usize>,
    /// Samples that carry `FrameMetadata`, in sample order.
    pub frames: Vec<FrameRef>,
    /// The streams, flattened.
    pub streams: Streams,
    /// How the telemetry was recovered when the index could not be used.
    pub recovery: Option<Recovery>,
    /// Where the telemetry came from when the file has none in the Gyroflow
    /// format: the camera's own, imported.
    pub imported: Option<ImportedFrom>,
}

/// The camera's own telemetry a clip's messages were made from.
#[derive(Debug, Clone, Serialize)]
pub struct ImportedFrom {
    /// The format ("GoPro").
    pub format: String,
    /// The camera model, when the file names it.
    pub model: Option<String>,
    /// The camera's settings as the format names them.
    pub settings: Vec<(String, String)>,
    /// Where each value came from, in words.
    pub provenance: Vec<String>,
}

/// Largest run of adjacent samples read from the file in one go.
const READ_RUN_BYTES: u64 = 8 << 20;
/// Largest single sample accepted.
const MAX_SAMPLE_BYTES: u32 = 256 << 20;

impl Clip {
    /// Opens and decodes a file.
    pub fn open(path: &Path, progress: &mut dyn FnMut(Progress)) -> Result<Self, ClipError> {
        if path.is_dir() {
            return Err(ClipError::Directory(path.display().to_string()));
        }
        let source = FileSource::open(path).map_err(|error| ClipError::Io {
            path: path.display().to_string(),
            error,
        })?;
        Self::read(&path.display().to_string(), &source, progress)
    }

    /// Decodes a clip from any byte source. When the index cannot be used
    /// (no or a cut `moov`, no readable telemetry track), the telemetry is
    /// recovered by scanning the data, and [`Clip::recovery`] says so.
    pub fn read(
        file_name: &str,
        source: &dyn ByteSource,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<Self, ClipError> {
        let tree = BoxTree::read(source);
        let movie = Movie::read(source, &tree);
        let indexed = if movie.moov_offset.is_none() {
            let why = crate::container::sniff::why_not_a_movie(file_name, source, &tree);
            Err(Box::new((ClipError::NotAMovie(why), tree, movie)))
        } else {
            Self::indexed(file_name, source, tree, movie, progress)
        };
        match indexed {
            Ok(clip) => Ok(clip),
            // A sound index without Gyroflow telemetry: the camera's own, if
            // it wrote any (scanning all its bytes for messages would find
            // nothing, slowly).
            Err(failed)
                if matches!(failed.0, ClipError::NoTelemetryTrack { .. })
                    && failed.2.problems.is_empty() =>
            {
                let (error, tree, movie) = *failed;
                match Self::imported(file_name, source, tree, movie) {
                    Ok(Some(clip)) => Ok(clip),
                    Ok(None) => Err(error),
                    Err(e) => Err(e),
                }
            }
            Err(failed) => match recovered(source, &failed.2) {
                Some((track, recovery)) => {
                    let (error, tree, mut movie) = *failed;
                    let video = VideoInfo::of_movie(&movie);
                    movie.tracks.push(track);
                    let telemetry = TelemetryCandidate {
                        track_index: movie.tracks.len() - 1,
                        rule: DiscoveryRule::ScannedData,
                    };
                    let (samples, decode_errors) = decode_samples(
                        source,
                        &movie.tracks[telemetry.track_index],
                        movie.movie_timescale,
                        progress,
                    );
                    let mut clip = Self::assemble(
                        file_name,
                        source,
                        tree,
                        movie,
                        vec![telemetry],
                        video,
                        samples,
                        decode_errors,
                    );
                    clip.recovery = Some(Recovery {
                        why: lowercase_start(
                            &error.to_string().replace(&format!("{file_name}: "), ""),
                        ),
                        ..recovery
                    });
                    Ok(clip)
                }
                // No messages in the data either: a log the camera wrote in its own format?
                None if matches!(failed.0, ClipError::NotAMovie(_)) => {
                    let (error, tree, movie) = *failed;
                    match Self::imported(file_name, source, tree, movie) {
                        Ok(Some(clip)) => Ok(clip),
                        Ok(None) | Err(_) => Err(error),
                    }
                }
                None => Err(failed.0),
            },
        }
    }

    /// The clip from the camera's own telemetry, laid out as Gyroflow
    /// messages on the video's frames; `None` when the file holds none
    /// telemetry-parser knows.
    fn imported(
        file_name: &str,
        source: &dyn ByteSource,
        tree: BoxTree,
        mut movie: Movie,
    ) -> Result<Option<Self>, ClipError> {
        use crate::imported::messages::{Frames, messages};
        let telemetry = crate::imported::read::read_camera(file_name, source).map_err(|error| {
            ClipError::Import {
                name: file_name.to_owned(),
                error,
            }
        })?;
        let Some(telemetry) = telemetry else {
            return Ok(None);
        };
        let video = VideoInfo::of_movie(&movie);
        let frames = match &video {
            Some(v) => Frames {
                starts_us: v.frame_times_us.clone(),
                size: (v.width, v.height),
            },
            None => Frames::for_log(&telemetry),
        };
        let messages = messages(&telemetry, &frames, None);
        let mut track = imported_track(&messages, &frames.starts_us);
        track.track_id = movie.tracks.iter().map(|t| t.track_id).max().unwrap_or(0) + 1;
        movie.tracks.push(track);
        let candidate = TelemetryCandidate {
            track_index: movie.tracks.len() - 1,
            rule: DiscoveryRule::Imported,
        };
        let samples: Vec<DecodedSample> = messages
            .into_iter()
            .enumerate()
            .map(|(index, message)| DecodedSample {
                index,
                offset: 0,
                size: message.encoded_len() as u32,
                container_time_us: frames.starts_us.get(index).copied().unwrap_or(0.0),
                message,
            })
            .collect();
        let mut clip = Self::assemble(
            file_name,
            source,
            tree,
            movie,
            vec![candidate],
            video,
            samples,
            Vec::new(),
        );
        clip.imported = Some(ImportedFrom {
            format: telemetry.format,
            model: telemetry.model,
            settings: telemetry.settings,
            provenance: telemetry.provenance,
        });
        Ok(Some(clip))
    }

    /// Decodes a clip through its index; on failure, gives back the tree and
    /// movie for recovery.
    fn indexed(
        file_name: &str,
        source: &dyn ByteSource,
        tree: BoxTree,
        movie: Movie,
        progress: &mut dyn FnMut(Progress),
    ) -> Result<Self, Box<(ClipError, BoxTree, Movie)>> {
        let telemetry_candidates = find_telemetry_tracks(source, &movie);
        let Some(chosen) = telemetry_candidates.first().copied() else {
            let error = ClipError::NoTelemetryTrack {
                tracks: describe_tracks(&movie.tracks),
                problems: problems_text(&movie, &[]),
                located: movie.problems.clone(),
            };
            return Err(Box::new((error, tree, movie)));
        };
        let track = &movie.tracks[chosen.track_index];
        let video = VideoInfo::of_movie(&movie);
        let (samples, decode_errors) =
            decode_samples(source, track, movie.movie_timescale, progress);
        if samples.is_empty() {
            let error = ClipError::NoReadableSample {
                track_id: track.track_id,
                sample_count: track.samples.len(),
                problems: problems_text(&movie, &decode_errors),
                located: movie.problems.clone(),
                sample_errors: decode_errors,
            };
            return Err(Box::new((error, tree, movie)));
        }
        Ok(Self::assemble(
            file_name,
            source,
            tree,
            movie,
            telemetry_candidates,
            video,
            samples,
            decode_errors,
        ))
    }

    /// The clip from its decoded samples; the first candidate is the telemetry.
    #[allow(clippy::too_many_arguments)]
    fn assemble(
        file_name: &str,
        source: &dyn ByteSource,
        tree: BoxTree,
        movie: Movie,
        telemetry_candidates: Vec<TelemetryCandidate>,
        video: Option<VideoInfo>,
        samples: Vec<DecodedSample>,
        decode_errors: Vec<SampleError>,
    ) -> Self {
        let chosen = telemetry_candidates[0];
        let track = &movie.tracks[chosen.track_index];
        let telemetry = TelemetryInfo {
            track_index: chosen.track_index,
            track_id: track.track_id,
            rule: chosen.rule,
            sample_entry: track
                .first_entry_fourcc()
                .map(|f| f.to_string())
                .unwrap_or_default(),
            sample_count: track.samples.len(),
            total_bytes: track.samples.iter().map(|s| u64::from(s.size)).sum(),
        };
        let header_sample = samples.iter().position(|s| s.message.header.is_some());
        let frame_times = video.as_ref().map(|v| &v.frame_times_us);
        let frames: Vec<FrameRef> = samples
            .iter()
            .enumerate()
            .filter(|(_, s)| s.message.frame.is_some())
            .map(|(i, s)| FrameRef {
                sample: i,
                video_time_us: frame_times.and_then(|t| t.get(s.index).copied()),
            })
            .collect();
        let streams = streams_of(&samples, header_sample, &frames);
        Clip {
            file_name: file_name.to_owned(),
            file_size: source.len(),
            tree,
            movie,
            telemetry_candidates,
            telemetry,
            video,
            samples,
            decode_errors,
            header_sample,
            frames,
            streams,
            recovery: None,
            imported: None,
        }
    }

    /// Lays the streams out again from the messages (after they were changed,
    /// e.g. a lens profile put on every frame).
    pub fn refresh_streams(&mut self) {
        self.streams = streams_of(&self.samples, self.header_sample, &self.frames);
    }

    /// The header of the first sample that has one.
    pub fn header(&self) -> Option<&Header> {
        self.header_sample
            .and_then(|i| self.samples[i].message.header.as_ref())
    }

    /// The `FrameMetadata` of frame `n` (0-based).
    pub fn frame(&self, n: usize) -> Option<&FrameMetadata> {
        let sample = self.frames.get(n)?.sample;
        self.samples[sample].message.frame.as_ref()
    }

    /// The video frame (0-based) frame `n` belongs to: its sample's index in
    /// the telemetry track, one sample per video frame, so that a sample that
    /// could not be decoded shifts nothing after it.
    pub fn video_frame(&self, n: usize) -> Option<usize> {
        Some(self.samples[self.frames.get(n)?.sample].index)
    }

    /// The telemetry track.
    pub fn telemetry_track(&self) -> &Track {
        &self.movie.tracks[self.telemetry.track_index]
    }

    /// The raw messages in sample order (decode failures left out).
    pub fn messages(&self) -> impl Iterator<Item = &Main> {
        self.samples.iter().map(|s| &s.message)
    }
}

/// The telemetry found by scanning the data, as a track standing for the
/// index and what the scan found; `None` when no intact message was found.
fn recovered(source: &dyn ByteSource, movie: &Movie) -> Option<(Track, Recovery)> {
    let scan = scan_telemetry(source);
    if scan.samples.is_empty() {
        return None;
    }
    let times = scanned_times_us(source, &scan);
    let mut track = recovered_track(&scan.samples, &times);
    track.track_id = movie.tracks.iter().map(|t| t.track_id).max().unwrap_or(0) + 1;
    let missing = missing_frames(&times);
    Some((
        track,
        Recovery {
            why: String::new(),
            scan,
            missing,
        },
    ))
}

/// The streams of the frames' messages.
fn streams_of(
    samples: &[DecodedSample],
    header_sample: Option<usize>,
    frames: &[FrameRef],
) -> Streams {
    let clip_meta = header_sample
        .and_then(|i| samples[i].message.header.as_ref())
        .and_then(|h| h.clip.as_ref());
    let frame_metadata: Vec<&FrameMetadata> = frames
        .iter()
        .filter_map(|f| samples[f.sample].message.frame.as_ref())
        .collect();
    let mut streams = Streams::with_capacity_for(&frame_metadata);
    for (n, frame) in frame_metadata.iter().enumerate() {
        streams.push_frame(n as u32, frame, clip_meta);
    }
    streams
}

/// The track the imported messages would have as a Gyroflow track: one
/// sample per frame at the frame's time (µs), no bytes in the file.
fn imported_track(messages: &[Main], times_us: &[f64]) -> Track {
    let ticks: Vec<u64> = times_us.iter().map(|t| t.max(0.0).round() as u64).collect();
    let period = crate::camera::timing::median_step(times_us)
        .unwrap_or(0.0)
        .round() as u32;
    let samples = messages
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let decode_time = ticks.get(i).copied().unwrap_or(0);
            SampleRef {
                offset: 0,
                size: m.encoded_len() as u32,
                decode_time,
                duration: ticks.get(i + 1).map_or(period, |n| {
                    u32::try_from(n.saturating_sub(decode_time)).unwrap_or(u32::MAX)
                }),
                composition_offset: 0,
                entry_index: 0,
                fragment: None,
                sync: true,
            }
        })
        .collect::<Vec<_>>();
    let media_duration = samples
        .last()
        .map_or(0, |s: &SampleRef| s.decode_time + u64::from(s.duration));
    Track {
        track_id: 0,
        box_path: "(imported from the camera's own telemetry)".into(),
        offset: 0,
        handler_type: crate::container::FourCc(*b"meta"),
        handler_name: String::new(),
        timescale: 1_000_000,
        media_duration,
        display_size: (0, 0),
        sample_entries: Vec::new(),
        edits: Vec::new(),
        samples,
        chunk_count: 0,
        uses_co64: false,
        avc_config: None,
        coded_entry: None,
    }
}

/// `text` with its first letter in lower case, to continue a sentence.
fn lowercase_start(text: &str) -> String {
    let mut chars = text.chars();
    chars.next().map_or_else(String::new, |c| {
        c.to_lowercase().collect::<String>() + chars.as_str()
    })
}

/// "3 tracks: #1 vide/avc1, #2 soun/mp4a, #3 meta/mebx".
pub fn describe_tracks(tracks: &[Track]) -> String {
    if tracks.is_empty() {
        return "0 tracks".to_owned();
    }
    let list: Vec<String> = tracks
        .iter()
        .map(|t| {
            let entry = t
                .first_entry_fourcc()
                .map(|f| f.to_string())
                .unwrap_or_else(|| "-".into());
            format!("#{} {}/{}", t.track_id, t.handler_type, entry)
        })
        .collect();
    format!("{} tracks: {}", tracks.len(), list.join(", "))
}

impl VideoInfo {
    /// The movie's first video track (`vide` handler), with its frame times
    /// and rate; `None` when it has none.
    pub fn of_movie(movie: &Movie) -> Option<VideoInfo> {
        let (track_index, track) = movie
            .tracks
            .iter()
            .enumerate()
            .find(|(_, t)| &t.handler_type.0 == b"vide")?;
        let entry = track.sample_entries.first();
        let frame_times_us = track.sorted_presentation_times_us(movie.movie_timescale);
        let frame_rate = match (frame_times_us.first(), frame_times_us.last()) {
            (Some(first), Some(last)) if frame_times_us.len() > 1 && last > first => {
                Some((frame_times_us.len() - 1) as f64 * 1e6 / (last - first))
            }
            _ => None,
        };
        Some(VideoInfo {
            track_index,
            track_id: track.track_id,
            codec: entry.map(|e| e.fourcc.to_string()).unwrap_or_default(),
            width: u32::from(entry.and_then(|e| e.width).unwrap_or(track.display_size.0)),
            height: u32::from(entry.and_then(|e| e.height).unwrap_or(track.display_size.1)),
            frame_count: track.samples.len(),
            frame_times_us,
            frame_rate,
            duration_us: track.media_duration as f64 * 1e6 / f64::from(track.timescale.max(1)),
        })
    }
}

/// Reads and decodes every sample of the telemetry track, reading runs of
/// adjacent samples at once and recording each failure without stopping.
fn decode_samples(
    source: &dyn ByteSource,
    track: &Track,
    movie_timescale: u32,
    progress: &mut dyn FnMut(Progress),
) -> (Vec<DecodedSample>, Vec<SampleError>) {
    decode_sample_range(
        source,
        track,
        0..track.samples.len(),
        movie_timescale,
        progress,
    )
}

/// [`decode_samples`] of the samples of `range` only (indices stay the track's).
pub(crate) fn decode_sample_range(
    source: &dyn ByteSource,
    track: &Track,
    range: std::ops::Range<usize>,
    movie_timescale: u32,
    progress: &mut dyn FnMut(Progress),
) -> (Vec<DecodedSample>, Vec<SampleError>) {
    let total = range.end.min(track.samples.len());
    let mut decoded = Vec::with_capacity(total.saturating_sub(range.start));
    let mut errors = Vec::new();
    let mut buffer = Vec::new();
    let mut i = range.start;
    while i < total {
        let run = adjacent_run(&track.samples[i..total], source.len());
        if run == 0 {
            let s = &track.samples[i];
            errors.push(unreadable(i, s, source.len()));
            i += 1;
            continue;
        }
        let first = &track.samples[i];
        let last = &track.samples[i + run - 1];
        let run_len = last.offset + u64::from(last.size) - first.offset;
        buffer.resize(run_len as usize, 0);
        if let Err(e) = source.read_exact_at(first.offset, &mut buffer) {
            for (k, s) in track.samples[i..i + run].iter().enumerate() {
                errors.push(SampleError {
                    index: i + k,
                    offset: s.offset,
                    size: s.size,
                    kind: SampleErrorKind::PastEndOfFile,
                    message: format!("cannot read the sample: {e}"),
                });
            }
            i += run;
            continue;
        }
        for (k, s) in track.samples[i..i + run].iter().enumerate() {
            let index = i + k;
            let start = (s.offset - first.offset) as usize;
            let bytes = &buffer[start..start + s.size as usize];
            if bytes.is_empty() {
                errors.push(SampleError {
                    index,
                    offset: s.offset,
                    size: 0,
                    kind: SampleErrorKind::Empty,
                    message: "empty sample (0 bytes)".into(),
                });
                continue;
            }
            match Main::decode(bytes) {
                Ok(mut message) => decoded.push(DecodedSample {
                    index,
                    offset: s.offset,
                    size: s.size,
                    container_time_us: track.presentation_time_us(s, movie_timescale),
                    message: {
                        trim(&mut message);
                        message
                    },
                }),
                Err(e) => errors.push(SampleError {
                    index,
                    offset: s.offset,
                    size: s.size,
                    kind: SampleErrorKind::Protobuf,
                    message: format!("not a valid Main message: {e}"),
                }),
            }
        }
        i += run;
        progress(Progress { done: i, total });
    }
    (decoded, errors)
}

/// Gives back the spare capacity that decoding left in the repeated fields
/// (a Vec grown one push at a time holds up to twice what it needs).
fn trim(message: &mut Main) {
    if let Some(f) = message.frame.as_mut() {
        f.imu.shrink_to_fit();
        f.quaternions.shrink_to_fit();
        f.ois.shrink_to_fit();
        f.ibis.shrink_to_fit();
        f.eis.shrink_to_fit();
        f.gps.shrink_to_fit();
        f.lens.shrink_to_fit();
    }
}

/// How many samples from the start of `samples` are back to back in the file,
/// inside it, and together no larger than one read.
fn adjacent_run(samples: &[SampleRef], file_len: u64) -> usize {
    let fits = |s: &SampleRef| {
        s.size <= MAX_SAMPLE_BYTES
            && s.offset
                .checked_add(u64::from(s.size))
                .is_some_and(|end| end <= file_len)
    };
    let Some(first) = samples.first().filter(|s| fits(s)) else {
        return 0;
    };
    let mut end = first.offset + u64::from(first.size);
    let mut n = 1;
    for s in &samples[1..] {
        if s.offset != end || !fits(s) || end + u64::from(s.size) - first.offset > READ_RUN_BYTES {
            break;
        }
        end += u64::from(s.size);
        n += 1;
    }
    n
}

fn unreadable(index: usize, s: &SampleRef, file_len: u64) -> SampleError {
    let message = if s.size > MAX_SAMPLE_BYTES {
        format!(
            "sample claims {} bytes, more than the {MAX_SAMPLE_BYTES}-byte limit",
            s.size
        )
    } else {
        format!(
            "sample at offset {} with {} bytes extends past the end of the file ({file_len} bytes)",
            s.offset, s.size
        )
    };
    SampleError {
        index,
        offset: s.offset,
        size: s.size,
        kind: SampleErrorKind::PastEndOfFile,
        message,
    }
}
