//! The "measured vs declared" table of the report.

use serde::Serialize;

use super::context::{Context, median};

/// One quantity: what the header (or container) declares and what the data shows.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// What is compared.
    pub quantity: &'static str,
    /// Declared value.
    pub declared: Option<f64>,
    /// Measured value.
    pub measured: Option<f64>,
    /// Unit of both.
    pub unit: &'static str,
    /// Where each side comes from.
    pub note: &'static str,
}

fn row(
    quantity: &'static str,
    declared: Option<f64>,
    measured: Option<f64>,
    unit: &'static str,
    note: &'static str,
) -> Comparison {
    Comparison {
        quantity,
        declared,
        measured,
        unit,
        note,
    }
}

/// Builds the table.
pub fn table(ctx: &Context<'_>) -> Vec<Comparison> {
    let m = ctx.meta;
    let video = ctx.clip.video.as_ref();
    let track = ctx.clip.telemetry_track();
    let measured_rate = ctx.period_us.map(|p| 1e6 / p);
    let readout = median(
        ctx.frames
            .iter()
            .map(|f| f.meta.end_timestamp_us - f.meta.start_timestamp_us)
            .collect(),
    );
    let exposure = median(ctx.frames.iter().filter_map(|f| f.exposure_us).collect());
    let sample_offset = video.map(|v| {
        let movie_ts = ctx.clip.movie.movie_timescale;
        track
            .samples
            .iter()
            .zip(&v.frame_times_us)
            .map(|(s, t)| (track.presentation_time_us(s, movie_ts) - t).abs())
            .fold(0.0, f64::max)
    });
    vec![
        row(
            "frame rate",
            m.map(|m| f64::from(m.record_frame_rate)),
            measured_rate,
            "fps",
            "record_frame_rate vs frame start timestamps",
        ),
        row(
            "file frame rate",
            m.map(|m| f64::from(m.file_frame_rate)),
            video.and_then(|v| v.frame_rate),
            "fps",
            "file_frame_rate vs video track",
        ),
        row(
            "IMU rate",
            m.map(|m| f64::from(m.imu_sample_rate)),
            ctx.clip.streams.imu.median_rate_hz(),
            "Hz",
            "imu_sample_rate vs median IMU interval",
        ),
        row(
            "readout time",
            m.map(|m| m.frame_readout_time_us),
            readout,
            "µs",
            "frame_readout_time_us vs median end − start",
        ),
        row(
            "duration",
            m.map(|m| m.duration_us),
            ctx.period_us.map(|p| p * ctx.frames.len() as f64),
            "µs",
            "duration_us vs frames × period",
        ),
        row(
            "frame count",
            video.map(|v| v.frame_count as f64),
            Some(track.samples.len() as f64),
            "frames",
            "video frames vs telemetry samples",
        ),
        row(
            "sample timing",
            Some(0.0),
            sample_offset,
            "µs",
            "largest |telemetry sample time − video frame time|",
        ),
        row(
            "exposure",
            None,
            exposure,
            "µs",
            "median exposure by the spec's precedence",
        ),
    ]
}
