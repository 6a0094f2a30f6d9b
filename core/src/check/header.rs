//! Header rules: camera and clip metadata.

use super::Sink;
use super::context::Context;
use crate::schema::Quaternion;
use crate::schema::header::clip_metadata::ReadoutDirection;

/// How far from 1 a quaternion norm may be in the header.
const UNIT_TOLERANCE: f32 = 1e-3;

fn norm(q: &Quaternion) -> f32 {
    (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z).sqrt()
}

/// Whether `s` is three characters of XYZxyz naming each axis once.
pub fn valid_imu_orientation(s: &str) -> bool {
    let chars: Vec<char> = s.chars().collect();
    if chars.len() != 3 || !chars.iter().all(|c| "XYZxyz".contains(*c)) {
        return false;
    }
    let mut axes: Vec<char> = chars.iter().map(|c| c.to_ascii_uppercase()).collect();
    axes.sort_unstable();
    axes == ['X', 'Y', 'Z']
}

pub fn check(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    if let Some(c) = ctx.camera {
        if c.camera_brand.trim().is_empty() || c.camera_model.trim().is_empty() {
            let field = if c.camera_brand.trim().is_empty() {
                "header.camera.camera_brand"
            } else {
                "header.camera.camera_model"
            };
            sink.emit(
                "CAMERA_IDENTITY_EMPTY",
                format!(
                    "camera brand {:?} / model {:?}: both should name the camera",
                    c.camera_brand, c.camera_model
                ),
                ctx.header_at(field),
            );
        }
        if c.pixel_pitch_x_nm != 0 && c.pixel_pitch_y_nm == 0 {
            sink.emit(
                "PIXEL_PITCH_Y_MISSING",
                format!("pixel_pitch_x_nm is {} but pixel_pitch_y_nm is unset (REQUIRED; equal to x for square pixels)", c.pixel_pitch_x_nm),
                ctx.header_at("header.camera.pixel_pitch_y_nm"),
            );
        }
        if c.sensor_pixel_width == 0 || c.sensor_pixel_height == 0 {
            sink.emit(
                "SENSOR_SIZE_ZERO",
                format!(
                    "sensor size is {}×{} px",
                    c.sensor_pixel_width, c.sensor_pixel_height
                ),
                ctx.header_at("header.camera.sensor_pixel_width"),
            );
        }
        if let Some(o) = &c.imu_orientation
            && !valid_imu_orientation(o)
        {
            sink.emit(
                "IMU_ORIENTATION_INVALID",
                format!("imu_orientation is {o:?}: expected three of XYZxyz, each axis once (e.g. \"XYZ\", \"Xyz\", \"yXz\")"),
                ctx.header_at("header.camera.imu_orientation"),
            );
        }
        for (q, field) in [
            (&c.imu_rotation, "header.camera.imu_rotation"),
            (&c.quats_rotation, "header.camera.quats_rotation"),
        ] {
            if let Some(q) = q
                && (norm(q) - 1.0).abs() > UNIT_TOLERANCE
            {
                sink.emit(
                    "HEADER_ROTATION_NOT_UNIT",
                    format!("{field} has norm {:.6}, expected 1", norm(q)),
                    ctx.header_at(field),
                );
            }
        }
        for (text, code, field) in [
            (
                &c.additional_data,
                "ADDITIONAL_DATA_INVALID_JSON",
                "header.camera.additional_data",
            ),
            (
                &c.lens_profile,
                "LENS_PROFILE_INVALID_JSON",
                "header.camera.lens_profile",
            ),
        ] {
            if let Some(text) = text
                && text.trim_start().starts_with('{')
                && let Err(e) = serde_json::from_str::<serde_json::Value>(text)
            {
                sink.emit(
                    code,
                    format!("{field} starts with {{ but is not valid JSON: {e}"),
                    ctx.header_at(field),
                );
            }
        }
    }
    let Some(m) = ctx.meta else { return };
    if m.frame_width == 0 || m.frame_height == 0 {
        sink.emit(
            "FRAME_SIZE_ZERO",
            format!("frame size is {}×{} px", m.frame_width, m.frame_height),
            ctx.header_at("header.clip.frame_width"),
        );
    }
    let rates = [
        ("record_frame_rate", m.record_frame_rate),
        ("sensor_frame_rate", m.sensor_frame_rate),
        ("file_frame_rate", m.file_frame_rate),
    ];
    for (name, rate) in rates {
        if !(rate > 0.0 && rate.is_finite()) {
            sink.emit(
                "FRAME_RATE_INVALID",
                format!("{name} is {rate}"),
                ctx.header_at(format!("header.clip.{name}")),
            );
        }
    }
    let positive: Vec<f32> = rates.iter().map(|r| r.1).filter(|r| *r > 0.0).collect();
    if positive.len() == 3
        && positive
            .iter()
            .any(|r| (r - positive[0]).abs() > 0.01 * positive[0])
    {
        sink.emit(
            "FRAME_RATE_INCONSISTENT",
            format!(
                "record {} fps, sensor {} fps, file {} fps differ",
                m.record_frame_rate, m.sensor_frame_rate, m.file_frame_rate
            ),
            ctx.header_at("header.clip.record_frame_rate"),
        );
    }
    if let Some(video_rate) = ctx.clip.video.as_ref().and_then(|v| v.frame_rate)
        && m.file_frame_rate > 0.0
        && (f64::from(m.file_frame_rate) - video_rate).abs() > 0.01 * video_rate
    {
        sink.emit(
            "FILE_FRAME_RATE_MISMATCH",
            format!(
                "file_frame_rate is {} fps but the video track plays at {video_rate:.3} fps",
                m.file_frame_rate
            ),
            ctx.header_at("header.clip.file_frame_rate"),
        );
    }
    if let Some(period) = ctx.period_us {
        let expected = ctx.frames.len() as f64 * period;
        if !ctx.frames.is_empty() && (m.duration_us - expected).abs() > period {
            sink.emit(
                "DURATION_MISMATCH",
                format!(
                    "duration_us is {:.0} µs but {} frames × {period:.1} µs = {expected:.0} µs",
                    m.duration_us,
                    ctx.frames.len()
                ),
                ctx.header_at("header.clip.duration_us"),
            );
        }
    }
    if m.rotation_degrees % 90 != 0 {
        sink.emit(
            "ROTATION_NOT_MULTIPLE_OF_90",
            format!("rotation_degrees is {}", m.rotation_degrees),
            ctx.header_at("header.clip.rotation_degrees"),
        );
    }
    if let Some(measured) = ctx.clip.streams.imu.median_rate_hz()
        && m.imu_sample_rate > 0
    {
        let declared = f64::from(m.imu_sample_rate);
        if (measured - declared).abs() > 0.05 * declared {
            sink.emit(
                "IMU_RATE_MISMATCH",
                format!(
                    "imu_sample_rate is {declared} Hz but the IMU timestamps say {measured:.1} Hz"
                ),
                ctx.header_at("header.clip.imu_sample_rate"),
            );
        }
    }
    let readouts: Vec<f64> = ctx
        .frames
        .iter()
        .map(|f| f.meta.end_timestamp_us - f.meta.start_timestamp_us)
        .collect();
    if let Some(measured) = super::context::median(readouts)
        && m.frame_readout_time_us > 0.0
        && (measured - m.frame_readout_time_us).abs() > 0.02 * m.frame_readout_time_us
    {
        sink.emit(
            "READOUT_TIME_MISMATCH",
            format!(
                "frame_readout_time_us is {} µs but end − start is {measured:.1} µs (median)",
                m.frame_readout_time_us
            ),
            ctx.header_at("header.clip.frame_readout_time_us"),
        );
    }
    if let Some(period) = ctx.period_us
        && m.frame_readout_time_us > period
    {
        sink.emit(
            "READOUT_LONGER_THAN_FRAME",
            format!(
                "frame_readout_time_us is {} µs, longer than the frame period {period:.1} µs",
                m.frame_readout_time_us
            ),
            ctx.header_at("header.clip.frame_readout_time_us"),
        );
    }
    match ReadoutDirection::try_from(m.frame_readout_direction) {
        Err(_) => sink.emit(
            "READOUT_DIRECTION_INVALID",
            format!(
                "frame_readout_direction is {}, not one of 0–3",
                m.frame_readout_direction
            ),
            ctx.header_at("header.clip.frame_readout_direction"),
        ),
        Ok(d @ (ReadoutDirection::RightToLeft | ReadoutDirection::LeftToRight)) => {
            let first = if d == ReadoutDirection::RightToLeft {
                "the right column (visual column frame_width − 1)"
            } else {
                "the left column (visual column 0)"
            };
            sink.emit(
                "READOUT_HORIZONTAL",
                format!(
                    "readout is horizontal: value {} = {} in this schema, so the first-read line is {first}; some consumers swap 2 and 3",
                    m.frame_readout_direction,
                    d.as_str_name()
                ),
                ctx.header_at("header.clip.frame_readout_direction"),
            );
        }
        Ok(_) => {}
    }
}
