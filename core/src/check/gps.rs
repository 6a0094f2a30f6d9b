//! GPS rules: ranges, velocity self-consistency, accuracy placeholders, fix flags.

use super::Sink;
use super::context::Context;
use crate::schema::gps_data::FixType;

/// Speed disagreement allowed, m/s (plus 2 %).
const SPEED_TOLERANCE_MPS: f64 = 0.2;
/// Course disagreement allowed, degrees.
const TRACK_TOLERANCE_DEG: f64 = 2.0;
/// Below this ground speed the course is meaningless.
const MIN_SPEED_FOR_TRACK_MPS: f64 = 0.5;

pub fn check(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    for f in &ctx.frames {
        for (i, g) in f.meta.gps.iter().enumerate() {
            let at = |name: &str| ctx.at(f, format!("frame.gps[{i}].{name}"));
            if !(-90.0..=90.0).contains(&g.latitude_degrees) {
                sink.emit(
                    "GPS_LATITUDE_OUT_OF_RANGE",
                    format!("latitude_degrees is {}", g.latitude_degrees),
                    at("latitude_degrees"),
                );
            }
            if !(-180.0..=180.0).contains(&g.longitude_degrees) {
                sink.emit(
                    "GPS_LONGITUDE_OUT_OF_RANGE",
                    format!("longitude_degrees is {}", g.longitude_degrees),
                    at("longitude_degrees"),
                );
            }
            if let Some(t) = g.track_degrees
                && !(0.0..360.0).contains(&t)
            {
                sink.emit(
                    "GPS_TRACK_OUT_OF_RANGE",
                    format!("track_degrees is {t}, outside [0, 360)"),
                    at("track_degrees"),
                );
            }
            if let (Some(e), Some(n)) = (g.velocity_east_mps, g.velocity_north_mps) {
                let (e, n) = (f64::from(e), f64::from(n));
                let speed = e.hypot(n);
                if let Some(s) = g.speed_mps
                    && (f64::from(s) - speed).abs() > SPEED_TOLERANCE_MPS + 0.02 * speed
                {
                    sink.emit(
                        "GPS_VELOCITY_INCONSISTENT",
                        format!("speed_mps is {s} but √(east² + north²) = {speed:.3} m/s"),
                        at("speed_mps"),
                    );
                }
                if let Some(t) = g.track_degrees
                    && speed >= MIN_SPEED_FOR_TRACK_MPS
                {
                    let expected = (e.atan2(n).to_degrees() + 360.0) % 360.0;
                    let diff = (f64::from(t) - expected + 540.0) % 360.0 - 180.0;
                    if diff.abs() > TRACK_TOLERANCE_DEG {
                        sink.emit(
                            "GPS_VELOCITY_INCONSISTENT",
                            format!("track_degrees is {t} but atan2(east, north) = {expected:.1}°"),
                            at("track_degrees"),
                        );
                    }
                }
            }
            for (value, name) in [
                (g.horizontal_accuracy_m, "horizontal_accuracy_m"),
                (g.vertical_accuracy_m, "vertical_accuracy_m"),
                (g.speed_accuracy_mps, "speed_accuracy_mps"),
            ] {
                if value == Some(0.0) {
                    sink.emit(
                        "GPS_ACCURACY_ZERO",
                        format!("{name} is 0, which reads as perfect accuracy, not unknown"),
                        at(name),
                    );
                }
            }
            if let Some(fix) = g.fix_type.and_then(|v| FixType::try_from(v).ok()) {
                let has_fix = matches!(fix, FixType::Fix2D | FixType::Fix3D | FixType::Rtk);
                if (has_fix && !g.is_acquired) || (fix == FixType::NoFix && g.is_acquired) {
                    sink.emit(
                        "GPS_FIX_INCONSISTENT",
                        format!(
                            "fix_type is {} but is_acquired is {}",
                            fix.as_str_name(),
                            g.is_acquired
                        ),
                        at("is_acquired"),
                    );
                }
            }
        }
    }
}
