//! Container rules (track layout, 1:1 sample-to-frame, decode failures) and
//! the `Main` message rules.

use super::context::Context;
use super::{Location, Sink};
use crate::clip::{SampleError, SampleErrorKind};
use crate::container::ContainerProblem;
use crate::schema::{MAGIC_STRING, PROTOCOL_VERSION};

/// Reports each container problem at its box path and offset.
pub fn problems(problems: &[ContainerProblem], sink: &mut Sink<'_>) {
    for p in problems {
        sink.emit(
            "CONTAINER_MALFORMED",
            format!("{}: {}", p.path, p.message),
            Location {
                field: Some(p.path.clone()),
                offset: Some(p.offset),
                ..Location::default()
            },
        );
    }
}

/// Reports each sample that could not be decoded.
pub fn sample_errors(errors: &[SampleError], sink: &mut Sink<'_>) {
    for e in errors {
        let code = if e.kind == SampleErrorKind::Empty {
            "EMPTY_SAMPLE"
        } else {
            "SAMPLE_DECODE_FAILED"
        };
        sink.emit(
            code,
            format!(
                "sample {} ({} bytes at offset {}): {}",
                e.index, e.size, e.offset, e.message
            ),
            Location {
                sample: Some(e.index),
                offset: Some(e.offset),
                ..Location::default()
            },
        );
    }
}

pub fn check(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    let clip = ctx.clip;
    problems(&clip.movie.problems, sink);
    let track = clip.telemetry_track();
    let track_loc = || Location {
        field: Some(format!("{}/mdia", track.box_path)),
        offset: Some(track.offset),
        ..Location::default()
    };
    if let Some(imported) = &clip.imported {
        sink.emit(
            "TELEMETRY_IMPORTED",
            format!(
                "no Gyroflow telemetry track: the camera's own telemetry ({}{}) was read by telemetry-parser and is checked as Gyroflow messages on the video's frames",
                imported.format,
                imported
                    .model
                    .as_deref()
                    .map_or(String::new(), |m| format!(", {m}"))
            ),
            Location::default(),
        );
    } else if let Some(recovery) = &clip.recovery {
        sink.emit(
            "RECOVERED_WITHOUT_INDEX",
            recovery.describe(),
            Location::default(),
        );
        for damaged in &recovery.scan.damaged {
            sink.emit(
                "SAMPLE_DECODE_FAILED",
                format!(
                    "the message at offset {} does not survive whole: {}",
                    damaged.offset, damaged.reason
                ),
                Location {
                    offset: Some(damaged.offset),
                    ..Location::default()
                },
            );
        }
        let unlisted = recovery.scan.damaged_count - recovery.scan.damaged.len();
        if unlisted > 0 {
            sink.emit(
                "SAMPLE_DECODE_FAILED",
                format!(
                    "{unlisted} more messages do not survive whole (only the first {} are listed)",
                    recovery.scan.damaged.len()
                ),
                Location::default(),
            );
        }
    } else if clip.telemetry.sample_entry != "gyrf" {
        sink.emit(
            "TELEMETRY_SAMPLE_ENTRY_NOT_GYRF",
            format!(
                "telemetry track {} has sample entry '{}', expected 'gyrf' (found by: {})",
                track.track_id,
                clip.telemetry.sample_entry,
                clip.telemetry.rule.describe()
            ),
            track_loc(),
        );
    }
    if &track.handler_type.0 != b"meta" && clip.recovery.is_none() && clip.imported.is_none() {
        sink.emit(
            "TELEMETRY_HANDLER_NOT_META",
            format!(
                "telemetry track {} has handler '{}', expected 'meta'",
                track.track_id, track.handler_type
            ),
            track_loc(),
        );
    }
    if clip.telemetry_candidates.len() > 1 {
        let ids: Vec<String> = clip
            .telemetry_candidates
            .iter()
            .map(|c| clip.movie.tracks[c.track_index].track_id.to_string())
            .collect();
        sink.emit(
            "MULTIPLE_TELEMETRY_TRACKS",
            format!(
                "{} tracks carry telemetry (tracks {}); track {} is the one read",
                ids.len(),
                ids.join(", "),
                track.track_id
            ),
            Location::default(),
        );
    }
    match &clip.video {
        None => sink.emit(
            "NO_VIDEO_TRACK",
            "the file has no video track, so the 1:1 sample-to-frame relation cannot be checked"
                .into(),
            Location::default(),
        ),
        Some(video) => {
            if video.frame_count != track.samples.len() {
                sink.emit(
                    "SAMPLE_COUNT_MISMATCH",
                    format!(
                        "telemetry track has {} samples but the video track has {} frames",
                        track.samples.len(),
                        video.frame_count
                    ),
                    track_loc(),
                );
            }
            let half_period = ctx
                .period_us
                .or_else(|| video.frame_rate.map(|r| 1e6 / r))
                .unwrap_or(0.0)
                / 2.0;
            let movie_ts = clip.movie.movie_timescale;
            for (i, (s, frame_time)) in track.samples.iter().zip(&video.frame_times_us).enumerate()
            {
                let t = track.presentation_time_us(s, movie_ts);
                if (t - frame_time).abs() > half_period && half_period > 0.0 {
                    sink.emit(
                        "SAMPLE_TIME_MISMATCH",
                        format!(
                            "sample {i} plays at {:.1} ms but video frame {} at {:.1} ms ({:+.1} ms, more than half a frame period)",
                            t / 1e3,
                            i + 1,
                            frame_time / 1e3,
                            (t - frame_time) / 1e3
                        ),
                        Location {
                            frame: Some(i + 1),
                            sample: Some(i),
                            offset: Some(s.offset),
                            ..Location::default()
                        },
                    );
                }
            }
        }
    }
    sample_errors(&clip.decode_errors, sink);
    main_rules(ctx, sink);
}

fn main_rules(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    let clip = ctx.clip;
    let sample_loc = |index: usize, offset: u64, field: &str| Location {
        sample: Some(index),
        offset: Some(offset),
        field: Some(field.to_owned()),
        ..Location::default()
    };
    let first_header = clip.header();
    for (i, s) in clip.samples.iter().enumerate() {
        let m = &s.message;
        if m.magic_string != MAGIC_STRING {
            sink.emit(
                "MAGIC_STRING_WRONG",
                format!(
                    "sample {} has magic_string {:?}, expected {MAGIC_STRING:?}",
                    s.index, m.magic_string
                ),
                sample_loc(s.index, s.offset, "magic_string"),
            );
        }
        if m.protocol_version != PROTOCOL_VERSION {
            sink.emit(
                "PROTOCOL_VERSION_UNSUPPORTED",
                format!(
                    "sample {} has protocol_version {}, expected {PROTOCOL_VERSION}",
                    s.index, m.protocol_version
                ),
                sample_loc(s.index, s.offset, "protocol_version"),
            );
        }
        if i == 0 && m.header.is_none() {
            let elsewhere = clip
                .header_sample
                .map(|h| format!("; the first header is in sample {}", clip.samples[h].index))
                .unwrap_or_else(|| "; no sample has one".into());
            sink.emit(
                "FIRST_SAMPLE_NO_HEADER",
                format!(
                    "the first sample (index {}) has no header{elsewhere}",
                    s.index
                ),
                sample_loc(s.index, s.offset, "header"),
            );
        }
        if Some(i) != clip.header_sample
            && let Some(h) = &m.header
        {
            let same = first_header == Some(h);
            sink.emit(
                "HEADER_REPEATED",
                format!(
                    "sample {} repeats the header ({})",
                    s.index,
                    if same {
                        "identical to the first"
                    } else {
                        "and it differs from the first"
                    }
                ),
                sample_loc(s.index, s.offset, "header"),
            );
        }
        if m.frame.is_none() {
            sink.emit(
                "SAMPLE_WITHOUT_FRAME",
                format!("sample {} has no FrameMetadata", s.index),
                sample_loc(s.index, s.offset, "frame"),
            );
        }
    }
}
