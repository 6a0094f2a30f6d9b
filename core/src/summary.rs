//! A readable summary of a clip (what `gyrolens info` prints): camera, lens,
//! clip header, streams with counts and measured rates, video and container facts.

use serde::Serialize;

use crate::clip::{Clip, SampleError};
use crate::container::{ContainerProblem, Edit};
use crate::streams::Series;

/// One stream's presence, count and rate.
#[derive(Debug, Clone, Serialize)]
pub struct StreamSummary {
    /// Stream name: imu, quaternions, ois, ibis, eis, gps, lens.
    pub name: &'static str,
    /// Number of samples.
    pub count: usize,
    /// Frames that carry at least one sample.
    pub frames_with_samples: usize,
    /// Measured mean rate in Hz (over samples with their own timestamps).
    pub measured_rate_hz: Option<f64>,
    /// Samples without `sample_timestamp_us`.
    pub without_timestamp: usize,
}

fn stream<T>(name: &'static str, series: &Series<T>) -> StreamSummary {
    // Frames come in order, so each change of frame starts a new one.
    let frames_with_samples = usize::from(!series.frame.is_empty())
        + series.frame.windows(2).filter(|w| w[0] != w[1]).count();
    StreamSummary {
        name,
        count: series.len(),
        frames_with_samples,
        measured_rate_hz: series.measured_rate_hz(),
        without_timestamp: series.timestamp_given.iter().filter(|g| !**g).count(),
    }
}

/// The telemetry track's facts.
#[derive(Debug, Clone, Serialize)]
pub struct TrackSummary {
    /// Track id.
    pub track_id: u32,
    /// Which rule found the track, in words.
    pub found_by: &'static str,
    /// Sample entry fourcc.
    pub sample_entry: String,
    /// Handler type.
    pub handler: String,
    /// Handler name.
    pub handler_name: String,
    /// Samples.
    pub samples: usize,
    /// Telemetry bytes.
    pub bytes: u64,
    /// Media timescale.
    pub timescale: u32,
    /// Edit list.
    pub edits: Vec<Edit>,
    /// Other tracks that also look like telemetry.
    pub other_candidates: Vec<u32>,
}

/// Summary of the video track.
#[derive(Debug, Clone, Serialize)]
pub struct VideoSummary {
    /// Track id.
    pub track_id: u32,
    /// Codec fourcc.
    pub codec: String,
    /// Width in px.
    pub width: u32,
    /// Height in px.
    pub height: u32,
    /// Frames.
    pub frames: usize,
    /// Measured frame rate.
    pub frame_rate: Option<f64>,
    /// Duration in µs.
    pub duration_us: f64,
    /// Edit list.
    pub edits: Vec<Edit>,
}

/// The whole summary; serializes as `gyrolens info --json`.
#[derive(Debug, Clone, Serialize)]
pub struct ClipSummary {
    /// File name.
    pub file: String,
    /// File size in bytes.
    pub file_size: u64,
    /// Whether the file uses movie fragments.
    pub fragmented: bool,
    /// The header as canonical JSON (camera and clip metadata), if any sample had one.
    pub header: Option<serde_json::Value>,
    /// The lens of the first frame as canonical JSON.
    pub first_lens: Option<serde_json::Value>,
    /// Telemetry track facts.
    pub telemetry: TrackSummary,
    /// Video track facts.
    pub video: Option<VideoSummary>,
    /// Frames (samples with FrameMetadata).
    pub frames: usize,
    /// First frame's start and last frame's end timestamp, µs.
    pub time_range_us: Option<(f64, f64)>,
    /// Mean frame rate from the frames' start timestamps.
    pub measured_frame_rate: Option<f64>,
    /// Mean `end − start` over frames, µs.
    pub measured_readout_us: Option<f64>,
    /// Streams, in a fixed order.
    pub streams: Vec<StreamSummary>,
    /// Samples that failed to decode.
    pub decode_errors: Vec<SampleError>,
    /// Container problems.
    pub container_problems: Vec<ContainerProblem>,
    /// How the telemetry was recovered, when the index could not be used.
    pub recovery: Option<crate::container::recover::Recovery>,
}

impl ClipSummary {
    /// Summarizes a decoded clip.
    pub fn of(clip: &Clip) -> Self {
        let track = clip.telemetry_track();
        let s = &clip.streams;
        let frames: Vec<_> = (0..clip.frames.len())
            .filter_map(|n| clip.frame(n))
            .collect();
        let time_range_us = match (frames.first(), frames.last()) {
            (Some(a), Some(b)) => Some((a.start_timestamp_us, b.end_timestamp_us)),
            _ => None,
        };
        let measured_frame_rate = match (frames.first(), frames.last()) {
            (Some(a), Some(b))
                if frames.len() > 1 && b.start_timestamp_us > a.start_timestamp_us =>
            {
                Some(
                    (frames.len() - 1) as f64 * 1e6 / (b.start_timestamp_us - a.start_timestamp_us),
                )
            }
            _ => None,
        };
        let measured_readout_us = (!frames.is_empty()).then(|| {
            frames
                .iter()
                .map(|f| f.end_timestamp_us - f.start_timestamp_us)
                .sum::<f64>()
                / frames.len() as f64
        });
        ClipSummary {
            file: clip.file_name.clone(),
            file_size: clip.file_size,
            fragmented: clip.movie.fragmented,
            recovery: clip.recovery.clone(),
            header: clip.header().and_then(|h| serde_json::to_value(h).ok()),
            first_lens: clip
                .frame(0)
                .and_then(|f| f.lens.first())
                .and_then(|l| serde_json::to_value(l).ok()),
            telemetry: TrackSummary {
                track_id: track.track_id,
                found_by: clip.telemetry.rule.describe(),
                sample_entry: clip.telemetry.sample_entry.clone(),
                handler: track.handler_type.to_string(),
                handler_name: track.handler_name.clone(),
                samples: clip.telemetry.sample_count,
                bytes: clip.telemetry.total_bytes,
                timescale: track.timescale,
                edits: track.edits.clone(),
                other_candidates: clip.telemetry_candidates[1..]
                    .iter()
                    .map(|c| clip.movie.tracks[c.track_index].track_id)
                    .collect(),
            },
            video: clip.video.as_ref().map(|v| VideoSummary {
                track_id: v.track_id,
                codec: v.codec.clone(),
                width: v.width,
                height: v.height,
                frames: v.frame_count,
                frame_rate: v.frame_rate,
                duration_us: v.duration_us,
                edits: clip.movie.tracks[v.track_index].edits.clone(),
            }),
            frames: clip.frames.len(),
            time_range_us,
            measured_frame_rate,
            measured_readout_us,
            streams: vec![
                stream("imu", &s.imu),
                stream("quaternions", &s.quaternions),
                stream("ois", &s.ois),
                stream("ibis", &s.ibis),
                stream("eis", &s.eis),
                stream("gps", &s.gps),
                stream("lens", &s.lens),
            ],
            decode_errors: clip.decode_errors.clone(),
            container_problems: clip.movie.problems.clone(),
        }
    }
}
