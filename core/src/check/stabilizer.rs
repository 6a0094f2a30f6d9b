//! OIS and IBIS rules: sample coverage of the row-exposure-midpoint span,
//! guard samples, per-frame degeneration, pixel conversion, plausible ranges.

use super::Sink;
use super::context::{Context, FrameCtx};
use crate::camera::timing::exposure_midpoint_span_us;

/// Largest plausible IBIS roll in degrees.
const MAX_IBIS_ROLL_DEG: f32 = 5.0;

/// The codes of one stabilizer stream.
struct Codes {
    name: &'static str,
    coverage: &'static str,
    guard: &'static str,
    single: &'static str,
    pitch: &'static str,
    exceeds: &'static str,
}

const OIS: Codes = Codes {
    name: "ois",
    coverage: "OIS_COVERAGE",
    guard: "OIS_NO_GUARD",
    single: "OIS_SINGLE_SAMPLE",
    pitch: "OIS_PIXEL_PITCH_MISSING",
    exceeds: "OIS_SHIFT_EXCEEDS_SENSOR",
};

const IBIS: Codes = Codes {
    name: "ibis",
    coverage: "IBIS_COVERAGE",
    guard: "IBIS_NO_GUARD",
    single: "IBIS_SINGLE_SAMPLE",
    pitch: "IBIS_PIXEL_PITCH_MISSING",
    exceeds: "IBIS_SHIFT_EXCEEDS_SENSOR",
};

pub fn check(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    let mut pitch_reported = [false; 2];
    for f in &ctx.frames {
        let ois: Vec<(Option<f64>, [f32; 2])> = f
            .meta
            .ois
            .iter()
            .map(|s| (s.sample_timestamp_us, [s.shift_x_nm, s.shift_y_nm]))
            .collect();
        let ibis: Vec<(Option<f64>, [f32; 2])> = f
            .meta
            .ibis
            .iter()
            .map(|s| (s.sample_timestamp_us, [s.shift_x_nm, s.shift_y_nm]))
            .collect();
        stream(ctx, f, &OIS, &ois, &mut pitch_reported[0], sink);
        stream(ctx, f, &IBIS, &ibis, &mut pitch_reported[1], sink);
        for (i, s) in f.meta.ibis.iter().enumerate() {
            if s.roll_angle_degrees.abs() > MAX_IBIS_ROLL_DEG {
                sink.emit(
                    "IBIS_ROLL_IMPLAUSIBLE",
                    format!(
                        "roll_angle_degrees is {}°, beyond ±{MAX_IBIS_ROLL_DEG}°",
                        s.roll_angle_degrees
                    ),
                    ctx.at(f, format!("frame.ibis[{i}].roll_angle_degrees")),
                );
            }
        }
    }
}

fn stream(
    ctx: &Context<'_>,
    f: &FrameCtx<'_>,
    codes: &Codes,
    samples: &[(Option<f64>, [f32; 2])],
    pitch_reported: &mut bool,
    sink: &mut Sink<'_>,
) {
    if samples.is_empty() {
        return;
    }
    let name = codes.name;
    if let Some(c) = ctx.camera
        && (c.pixel_pitch_x_nm == 0 || c.pixel_pitch_y_nm == 0)
        && !*pitch_reported
    {
        *pitch_reported = true;
        sink.emit(
            codes.pitch,
            format!("{name} shifts are in nm but pixel pitch is {}×{} nm: they cannot be converted to pixels", c.pixel_pitch_x_nm, c.pixel_pitch_y_nm),
            ctx.header_at("header.camera.pixel_pitch_x_nm"),
        );
    }
    if let Some(c) = ctx.camera
        && c.pixel_pitch_x_nm > 0
        && c.pixel_pitch_y_nm > 0
    {
        let limit = [
            f64::from(c.sensor_pixel_width) * f64::from(c.pixel_pitch_x_nm),
            f64::from(c.sensor_pixel_height) * f64::from(c.pixel_pitch_y_nm),
        ];
        if let Some(i) = samples
            .iter()
            .position(|(_, s)| (0..2).any(|k| limit[k] > 0.0 && f64::from(s[k].abs()) > limit[k]))
        {
            let s = samples[i].1;
            sink.emit(
                codes.exceeds,
                format!(
                    "shift ({}, {}) nm exceeds the sensor ({:.0} × {:.0} nm)",
                    s[0], s[1], limit[0], limit[1]
                ),
                ctx.at(f, format!("frame.{name}[{i}].shift_x_nm")),
            );
        }
    }
    if samples.len() == 1 {
        sink.emit(
            codes.single,
            format!("one {name} sample in this frame: correction degenerates to per-frame (no rolling-shutter compensation)"),
            ctx.at(f, format!("frame.{name}")),
        );
        return;
    }
    let Some(exposure) = f.exposure_us else {
        return;
    };
    if samples.iter().any(|(t, _)| t.is_none()) {
        return;
    }
    let (a, b) = exposure_midpoint_span_us(f.meta, exposure);
    let times: Vec<f64> = samples.iter().filter_map(|(t, _)| *t).collect();
    let min = times.iter().copied().fold(f64::INFINITY, f64::min);
    let max = times.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if min > a || max < b {
        sink.emit(
            codes.coverage,
            format!(
                "{name} samples span [{min:.1}, {max:.1}] µs but must cover [{a:.1}, {b:.1}] µs"
            ),
            ctx.at(f, format!("frame.{name}")),
        );
    } else if !(min < a && max > b) {
        let side = if min < a {
            "after the end"
        } else if max > b {
            "before the start"
        } else {
            "on either side"
        };
        sink.emit(
            codes.guard,
            format!("no {name} guard sample {side} of [{a:.1}, {b:.1}] µs"),
            ctx.at(f, format!("frame.{name}")),
        );
    }
}
