//! Frame rules: numbering, timestamps, period, exposure, crop, zoom.

use super::Sink;
use super::context::Context;

/// Relative disagreement allowed between exposure fields.
const EXPOSURE_TOLERANCE: f64 = 0.02;
/// Relative frame-period deviation from the median that counts as jitter.
const JITTER_TOLERANCE: f64 = 0.05;

pub fn check(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    if let Some(first) = ctx.frames.first()
        && first.meta.frame_number != 1
    {
        sink.emit(
            "FRAME_NUMBER_NOT_ONE",
            format!(
                "the first frame has frame_number {}, expected 1",
                first.meta.frame_number
            ),
            ctx.at(first, "frame.frame_number"),
        );
    }
    for w in ctx.frames.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if b.meta.frame_number != a.meta.frame_number.wrapping_add(1) {
            sink.emit(
                "FRAME_NUMBER_NOT_CONSECUTIVE",
                format!(
                    "frame_number goes from {} to {}",
                    a.meta.frame_number, b.meta.frame_number
                ),
                ctx.at(b, "frame.frame_number"),
            );
        }
        if b.meta.start_timestamp_us <= a.meta.start_timestamp_us {
            sink.emit(
                "FRAME_START_NOT_INCREASING",
                format!(
                    "start_timestamp_us goes from {} to {} µs",
                    a.meta.start_timestamp_us, b.meta.start_timestamp_us
                ),
                ctx.at(b, "frame.start_timestamp_us"),
            );
        }
        if b.meta.end_timestamp_us <= a.meta.end_timestamp_us {
            sink.emit(
                "FRAME_END_NOT_INCREASING",
                format!(
                    "end_timestamp_us goes from {} to {} µs",
                    a.meta.end_timestamp_us, b.meta.end_timestamp_us
                ),
                ctx.at(b, "frame.end_timestamp_us"),
            );
        }
        if let Some(period) = ctx.period_us {
            let p = b.meta.start_timestamp_us - a.meta.start_timestamp_us;
            if p > 0.0 && (p - period).abs() > JITTER_TOLERANCE * period {
                sink.emit(
                    "FRAME_PERIOD_JITTER",
                    format!(
                        "frame period is {p:.1} µs, {:+.1} % from the median {period:.1} µs",
                        (p / period - 1.0) * 100.0
                    ),
                    ctx.at(b, "frame.start_timestamp_us"),
                );
            }
        }
    }
    let sensor = ctx
        .camera
        .map(|c| (c.sensor_pixel_width as f32, c.sensor_pixel_height as f32));
    let sensor_rate = ctx
        .meta
        .map(|m| f64::from(m.sensor_frame_rate))
        .filter(|r| *r > 0.0);
    for f in &ctx.frames {
        let m = f.meta;
        if m.end_timestamp_us < m.start_timestamp_us {
            sink.emit(
                "FRAME_END_BEFORE_START",
                format!(
                    "end_timestamp_us {} is before start_timestamp_us {}",
                    m.end_timestamp_us, m.start_timestamp_us
                ),
                ctx.at(f, "frame.end_timestamp_us"),
            );
        }
        if m.shutter_speed_denominator == Some(0) {
            sink.emit(
                "SHUTTER_DENOMINATOR_ZERO",
                "shutter_speed_denominator is 0".into(),
                ctx.at(f, "frame.shutter_speed_denominator"),
            );
        }
        // Every exposure field that is present, in precedence order: its
        // name, the exposure it gives, and the field a finding points at (a
        // shutter speed at its denominator, as the rules above do).
        let mut stated: Vec<(&str, f64, &str)> = Vec::new();
        if let Some(t) = m.exposure_time_us {
            stated.push(("exposure_time_us", t, "exposure_time_us"));
        }
        if let (Some(n), Some(d)) = (m.shutter_speed_numerator, m.shutter_speed_denominator)
            && d != 0
        {
            stated.push((
                "shutter_speed",
                f64::from(n) / f64::from(d) * 1e6,
                "shutter_speed_denominator",
            ));
        }
        if let (Some(angle), Some(rate)) = (m.shutter_angle_degrees, sensor_rate) {
            stated.push((
                "shutter_angle_degrees",
                f64::from(angle) / 360.0 * 1e6 / rate,
                "shutter_angle_degrees",
            ));
        }
        if let Some(&(first_name, first, _)) = stated.first() {
            for &(name, value, field) in &stated[1..] {
                if (value - first).abs() > EXPOSURE_TOLERANCE * first.abs().max(1e-9) {
                    sink.emit(
                        "EXPOSURE_INCONSISTENT",
                        format!("{first_name} gives {first:.1} µs but {name} gives {value:.1} µs"),
                        ctx.at(f, format!("frame.{field}")),
                    );
                }
            }
        }
        match (f.exposure_us, ctx.period_us) {
            (Some(e), Some(period)) if e > period * 1.001 => sink.emit(
                "EXPOSURE_LONGER_THAN_FRAME",
                format!("exposure is {e:.1} µs, longer than the frame period {period:.1} µs"),
                ctx.at(f, "frame.exposure_time_us"),
            ),
            (None, _) => sink.emit(
                "EXPOSURE_MISSING",
                "no exposure_time_us, shutter speed or shutter angle: row exposure midpoints are unknown".into(),
                ctx.at(f, "frame.exposure_time_us"),
            ),
            _ => {}
        }
        let crop = [m.crop_x, m.crop_y, m.crop_width, m.crop_height];
        if let (Some((sw, sh)), [Some(x), Some(y), Some(w), Some(h)]) = (sensor, crop)
            && sw > 0.0
            && sh > 0.0
            && (x < 0.0 || y < 0.0 || w <= 0.0 || h <= 0.0 || x + w > sw + 0.5 || y + h > sh + 0.5)
        {
            sink.emit(
                "CROP_OUTSIDE_SENSOR",
                format!("crop ({x}, {y}) {w}×{h} is not inside the {sw}×{sh} sensor"),
                ctx.at(f, "frame.crop_x"),
            );
        }
        if (!m.ois.is_empty() || !m.ibis.is_empty())
            && (m.crop_width.is_none() || m.crop_height.is_none())
        {
            sink.emit(
                "CROP_MISSING",
                "the frame has OIS/IBIS shifts but no crop_width/crop_height to convert them to pixels".into(),
                ctx.at(f, "frame.crop_width"),
            );
        }
        if let Some(z) = m.digital_zoom_ratio
            && (z <= 0.0 || z.is_nan())
        {
            sink.emit(
                "DIGITAL_ZOOM_NOT_POSITIVE",
                format!("digital_zoom_ratio is {z}"),
                ctx.at(f, "frame.digital_zoom_ratio"),
            );
        }
    }
}
