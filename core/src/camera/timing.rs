//! The spec's timing formulas: exposure precedence, per-row readout instants,
//! and the span OIS/IBIS samples must cover.

use crate::schema::FrameMetadata;
use crate::schema::header::ClipMetadata;
use crate::schema::header::clip_metadata::ReadoutDirection;

/// Which field an exposure time came from, in the spec's precedence order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ExposureSource {
    /// `exposure_time_us` (most authoritative).
    ExposureTime,
    /// `shutter_speed_numerator / shutter_speed_denominator`.
    ShutterSpeed,
    /// `shutter_angle_degrees` with `ClipMetadata.sensor_frame_rate`.
    ShutterAngle,
}

/// Exposure time of a frame in µs per the proto's EXPOSURE PRECEDENCE:
/// `exposure_time_us`, then the shutter-speed fraction, then the shutter angle
/// over `sensor_frame_rate`. `None` when no usable field is present.
pub fn exposure_us(
    frame: &FrameMetadata,
    clip: Option<&ClipMetadata>,
) -> Option<(f64, ExposureSource)> {
    if let Some(t) = frame.exposure_time_us {
        return Some((t, ExposureSource::ExposureTime));
    }
    if let (Some(num), Some(den)) = (
        frame.shutter_speed_numerator,
        frame.shutter_speed_denominator,
    ) && den != 0
    {
        return Some((
            f64::from(num) / f64::from(den) * 1e6,
            ExposureSource::ShutterSpeed,
        ));
    }
    let angle = frame.shutter_angle_degrees?;
    let rate = f64::from(clip?.sensor_frame_rate);
    (rate > 0.0).then(|| {
        (
            f64::from(angle) / 360.0 * 1e6 / rate,
            ExposureSource::ShutterAngle,
        )
    })
}

/// The median of the positive, finite steps between consecutive `times`
/// (a frame period that one dropped or doubled frame does not move).
pub fn median_step(times: &[f64]) -> Option<f64> {
    let mut steps: Vec<f64> = times
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    steps.sort_by(f64::total_cmp);
    steps.get(steps.len() / 2).copied()
}

/// How a readout direction orders a frame's lines: the one place the four
/// directions are told apart (row timing, the rolling-shutter view, the
/// renderer and the stabilizer all ask it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadoutOrder {
    /// Lines are rows (read along the height); else columns.
    pub vertical: bool,
    /// The last visual line (bottom row, right column) is read first.
    pub reversed: bool,
}

impl ReadoutOrder {
    /// The order `direction` reads lines in.
    pub fn of(direction: ReadoutDirection) -> Self {
        use ReadoutDirection::*;
        Self {
            vertical: matches!(direction, TopToBottom | BottomToTop),
            reversed: matches!(direction, BottomToTop | RightToLeft),
        }
    }

    /// How many lines a `width × height` frame has in this order.
    pub fn lines(self, width: u32, height: u32) -> u32 {
        if self.vertical { height } else { width }
    }

    /// The readout-order position of the visual point `[x, y]` of a frame
    /// of `lines` lines: its line counted from the first read, continuous.
    pub fn position(self, [x, y]: [f64; 2], lines: u32) -> f64 {
        let visual = if self.vertical { y } else { x };
        self.flip(visual, lines)
    }

    /// The visual line (top-down row, left-right column) at readout-order
    /// position `position` of `lines` lines; the inverse of [`Self::position`].
    pub fn visual(self, position: f64, lines: u32) -> f64 {
        self.flip(position, lines)
    }

    fn flip(self, v: f64, lines: u32) -> f64 {
        if self.reversed {
            f64::from(lines.max(1) - 1) - v
        } else {
            v
        }
    }

    /// The first line read, in words ("top row first").
    pub fn first_line(self) -> &'static str {
        match (self.vertical, self.reversed) {
            (true, false) => "top row first",
            (true, true) => "bottom row first",
            (false, false) => "left column first",
            (false, true) => "right column first",
        }
    }

    /// What a line is called: "row" or "column".
    pub fn line_name(self) -> &'static str {
        if self.vertical { "row" } else { "column" }
    }
}

/// Number of rows N in readout order: frame height for vertical readout, width for horizontal.
pub fn readout_row_count(clip: &ClipMetadata) -> u32 {
    ReadoutOrder::of(clip.frame_readout_direction()).lines(clip.frame_width, clip.frame_height)
}

/// `row_readout_instant(r) = start + r/(N−1)·(end − start)` for a row index in readout order.
pub fn row_readout_instant_us(frame: &FrameMetadata, row: u32, rows: u32) -> f64 {
    if rows < 2 {
        return frame.start_timestamp_us;
    }
    let fraction = f64::from(row) / f64::from(rows - 1);
    frame.start_timestamp_us + fraction * (frame.end_timestamp_us - frame.start_timestamp_us)
}

/// `[start − exposure/2, end − exposure/2]`: the row-exposure-midpoint span that
/// OIS and IBIS samples must cover (the proto's SAMPLE-COVERAGE REQUIREMENT).
pub fn exposure_midpoint_span_us(frame: &FrameMetadata, exposure_us: f64) -> (f64, f64) {
    (
        frame.start_timestamp_us - exposure_us / 2.0,
        frame.end_timestamp_us - exposure_us / 2.0,
    )
}

/// Which stream a readout mark belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum MarkStream {
    /// An IMU sample.
    Imu,
    /// An OIS sample.
    Ois,
    /// An IBIS sample.
    Ibis,
}

/// Where a sample falls on the frame: the visual row (or column, for horizontal
/// readout) whose exposure midpoint is the sample's time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ReadoutMark {
    /// The stream.
    pub stream: MarkStream,
    /// Visual row (top-down) or column (left-right) index, fractional.
    pub line: f64,
}

/// The rows (columns) of `frame` at which its IMU, OIS and IBIS samples fall:
/// row r's exposure midpoint is `row_readout_instant(r) − exposure/2`, so a
/// sample at t marks r = (t + exposure/2 − start)/(end − start)·(N − 1).
/// Samples without a timestamp, or outside the frame's rows, give no mark.
pub fn readout_marks(frame: &FrameMetadata, clip: &ClipMetadata) -> Vec<ReadoutMark> {
    let rows = readout_row_count(clip);
    let span = frame.end_timestamp_us - frame.start_timestamp_us;
    if rows < 2 || !(span > 0.0) {
        return Vec::new();
    }
    let half_exposure = exposure_us(frame, Some(clip)).map_or(0.0, |(e, _)| e / 2.0);
    let last = f64::from(rows - 1);
    let order = ReadoutOrder::of(clip.frame_readout_direction());
    let times = frame
        .imu
        .iter()
        .map(|s| (MarkStream::Imu, s.sample_timestamp_us))
        .chain(
            frame
                .ois
                .iter()
                .map(|s| (MarkStream::Ois, s.sample_timestamp_us)),
        )
        .chain(
            frame
                .ibis
                .iter()
                .map(|s| (MarkStream::Ibis, s.sample_timestamp_us)),
        );
    times
        .filter_map(|(stream, t)| {
            let r = (t? + half_exposure - frame.start_timestamp_us) / span * last;
            let line = order.visual(r, rows);
            (0.0..=last)
                .contains(&line)
                .then_some(ReadoutMark { stream, line })
        })
        .collect()
}

/// The fraction of the readout at which the visual point `(x, y)` of a
/// `width × height` frame is read.
pub fn readout_fraction(
    direction: ReadoutDirection,
    [x, y]: [f64; 2],
    width: u32,
    height: u32,
) -> f64 {
    let order = ReadoutOrder::of(direction);
    let lines = order.lines(width, height);
    if lines > 1 {
        order.position([x, y], lines) / f64::from(lines - 1)
    } else {
        0.0
    }
}

/// When the row holding `point` was exposed: its readout instant
/// start + f·(end − start), less half the exposure.
pub fn exposure_time_us(frame: &FrameMetadata, exposure: f64, fraction: f64) -> f64 {
    frame.start_timestamp_us + fraction * (frame.end_timestamp_us - frame.start_timestamp_us)
        - exposure / 2.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readout_fraction_follows_the_direction() {
        use ReadoutDirection as D;
        let p = [99.0, 30.0];
        assert_eq!(readout_fraction(D::TopToBottom, p, 100, 61), 0.5);
        assert_eq!(readout_fraction(D::BottomToTop, p, 100, 61), 0.5);
        assert_eq!(readout_fraction(D::LeftToRight, p, 100, 61), 1.0);
        assert_eq!(readout_fraction(D::RightToLeft, p, 100, 61), 0.0);
        assert_eq!(readout_fraction(D::TopToBottom, [0.0, 0.0], 1, 1), 0.0);
    }

    #[test]
    fn a_row_is_exposed_half_an_exposure_before_it_is_read() {
        let frame = FrameMetadata {
            start_timestamp_us: 1000.0,
            end_timestamp_us: 9000.0,
            ..FrameMetadata::default()
        };
        assert_eq!(exposure_time_us(&frame, 2000.0, 0.25), 2000.0);
    }
    use crate::schema::{ImuData, LensOisData};

    #[test]
    fn the_median_step_ignores_a_dropped_frame_and_bad_stamps() {
        let t = [0.0, 33.0, 66.0, 132.0, 165.0, f64::NAN, 198.0];
        assert_eq!(median_step(&t), Some(33.0));
        assert_eq!(median_step(&[5.0]), None);
        assert_eq!(median_step(&[5.0, 5.0, 4.0]), None);
    }

    #[test]
    fn marks_sit_on_the_row_exposed_at_the_sample_time() {
        // 1001 rows read in 10 ms with a 2 ms exposure: row r's exposure
        // midpoint is 1000 + 10·r − 1000 µs.
        let frame = FrameMetadata {
            start_timestamp_us: 1000.0,
            end_timestamp_us: 11000.0,
            exposure_time_us: Some(2000.0),
            imu: vec![ImuData {
                sample_timestamp_us: Some(3000.0),
                ..Default::default()
            }],
            ois: vec![
                LensOisData {
                    sample_timestamp_us: Some(-500.0),
                    ..Default::default()
                },
                LensOisData {
                    sample_timestamp_us: None,
                    ..Default::default()
                },
            ],
            ..Default::default()
        };
        let mut clip = ClipMetadata {
            frame_width: 1920,
            frame_height: 1001,
            ..Default::default()
        };
        let marks = readout_marks(&frame, &clip);
        assert_eq!(marks.len(), 1, "{marks:?}");
        assert_eq!(marks[0].stream, MarkStream::Imu);
        assert!((marks[0].line - 300.0).abs() < 1e-9, "{marks:?}");
        clip.set_frame_readout_direction(ReadoutDirection::BottomToTop);
        assert!((readout_marks(&frame, &clip)[0].line - 700.0).abs() < 1e-9);
    }
}
