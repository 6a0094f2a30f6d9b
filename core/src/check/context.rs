//! What every rule needs, computed once: the header parts, the frames with
//! their file offsets and exposures, and the nominal frame period.

use crate::camera::timing::exposure_us;
use crate::clip::Clip;
use crate::schema::FrameMetadata;
use crate::schema::header::{CameraMetadata, ClipMetadata};

use super::Location;

/// One frame as the rules see it.
pub struct FrameCtx<'a> {
    /// 1-based frame number in the clip (not `frame_number`).
    pub n: usize,
    /// Index of the telemetry sample.
    pub sample: usize,
    /// Byte offset of the sample.
    pub offset: u64,
    /// The metadata.
    pub meta: &'a FrameMetadata,
    /// Exposure in µs by the spec's precedence, if known.
    pub exposure_us: Option<f64>,
}

/// The clip and what the rules derive from it.
pub struct Context<'a> {
    /// The clip.
    pub clip: &'a Clip,
    /// Camera metadata of the header.
    pub camera: Option<&'a CameraMetadata>,
    /// Clip metadata of the header.
    pub meta: Option<&'a ClipMetadata>,
    /// The frames in order.
    pub frames: Vec<FrameCtx<'a>>,
    /// Median of the frame start differences, µs.
    pub period_us: Option<f64>,
}

/// The median of some values (NaN-free), or `None` when there are none.
pub fn median(mut values: Vec<f64>) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mid = values.len() / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

impl<'a> Context<'a> {
    /// Derives the context of a clip.
    pub fn new(clip: &'a Clip) -> Self {
        let header = clip.header();
        let camera = header.and_then(|h| h.camera.as_ref());
        let meta = header.and_then(|h| h.clip.as_ref());
        let frames: Vec<FrameCtx<'a>> = clip
            .frames
            .iter()
            .enumerate()
            .filter_map(|(i, f)| {
                let s = &clip.samples[f.sample];
                let m = s.message.frame.as_ref()?;
                Some(FrameCtx {
                    n: i + 1,
                    sample: s.index,
                    offset: s.offset,
                    meta: m,
                    exposure_us: exposure_us(m, meta).map(|(t, _)| t),
                })
            })
            .collect();
        let period_us = median(
            frames
                .windows(2)
                .map(|w| w[1].meta.start_timestamp_us - w[0].meta.start_timestamp_us)
                .filter(|d| d.is_finite() && *d > 0.0)
                .collect(),
        )
        .or_else(|| {
            meta.map(|m| f64::from(m.record_frame_rate))
                .filter(|r| *r > 0.0)
                .map(|r| 1e6 / r)
        });
        Self {
            clip,
            camera,
            meta,
            frames,
            period_us,
        }
    }

    /// A location at a frame and field.
    pub fn at(&self, frame: &FrameCtx<'_>, field: impl Into<String>) -> Location {
        Location {
            frame: Some(frame.n),
            sample: Some(frame.sample),
            field: Some(field.into()),
            offset: Some(frame.offset),
            time_us: Some(frame.meta.start_timestamp_us),
        }
    }

    /// A location at a header field (in the sample that carries the header).
    pub fn header_at(&self, field: impl Into<String>) -> Location {
        let sample = self.clip.header_sample.map(|i| &self.clip.samples[i]);
        Location {
            frame: None,
            sample: sample.map(|s| s.index),
            field: Some(field.into()),
            offset: sample.map(|s| s.offset),
            time_us: None,
        }
    }

    /// The first and last frame times: first start, last end.
    pub fn frame_span_us(&self) -> Option<(f64, f64)> {
        let first = self.frames.first()?;
        let last = self.frames.last()?;
        Some((first.meta.start_timestamp_us, last.meta.end_timestamp_us))
    }
}
