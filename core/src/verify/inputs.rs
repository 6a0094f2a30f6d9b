//! What `verify` refuses before any fit: telemetry no camera could have
//! recorded (a gyro rate past any gyro's range, a timestamp that is not a
//! number or runs backwards, a lens whose focal length or coefficients are
//! absurd). Fitted against such values, every estimate would be confident
//! and wrong, and the blame would land on whatever fit moved the most; so
//! the first bad value is named, with its place, instead.

use std::ops::Range;

use super::observe::VerifyError;
use crate::clip::Clip;
use crate::lens::coefficients;

/// The fastest rate a gyro sample may claim, °/s: 25 times the widest
/// range gyros are made with (±4,000 °/s).
pub const MAX_RATE_DPS: f64 = 100_000.0;

/// The largest magnitude of a lens's intrinsic value (px) or coefficient.
pub const MAX_LENS_VALUE: f64 = 1e6;

/// The first value of `clip` over `frames` (0-based) that no camera could
/// have recorded, as an error naming its place.
pub fn screen(clip: &Clip, frames: Range<usize>) -> Result<(), VerifyError> {
    let unusable = |place: String, message: String| VerifyError::Unusable { place, message };
    let mut previous: Option<f64> = None;
    let mut span = (f64::INFINITY, f64::NEG_INFINITY);
    for n in frames.clone() {
        let Some(f) = clip.frame(n) else { continue };
        let t = f.start_timestamp_us;
        if !t.is_finite() {
            return Err(unusable(
                format!("frame {}, start_timestamp_us", n + 1),
                format!("{t} is not a time"),
            ));
        }
        if let Some(p) = previous.filter(|&p| t <= p) {
            return Err(unusable(
                format!("frame {}, start_timestamp_us", n + 1),
                format!(
                    "{t} µs is not after frame {n}'s {p} µs: the frames' times must run forward"
                ),
            ));
        }
        previous = Some(t);
        span = (span.0.min(t), span.1.max(t));
        for (k, lens) in f.lens.iter().enumerate() {
            let place = |what: &str, j: usize| format!("frame {}, lens[{k}].{what}[{j}]", n + 1);
            for (j, &v) in lens.camera_intrinsic_matrix.iter().enumerate() {
                let v = f64::from(v);
                if !(v.abs() <= MAX_LENS_VALUE) {
                    return Err(unusable(
                        place("camera_intrinsic_matrix", j),
                        format!("{v} is no lens's value (at most {MAX_LENS_VALUE:e} in size)"),
                    ));
                }
            }
            for (j, &c) in lens.distortion.iter().flat_map(coefficients).enumerate() {
                let c = f64::from(c);
                if !(c.abs() <= MAX_LENS_VALUE) {
                    return Err(unusable(
                        place("coefficients", j),
                        format!(
                            "{c} is no lens's coefficient (at most {MAX_LENS_VALUE:e} in size)"
                        ),
                    ));
                }
            }
        }
    }
    // The gyro over the frames' time and a second either side.
    let imu = &clip.streams.imu;
    for (i, (&t, v)) in imu.time_us.iter().zip(&imu.values).enumerate() {
        let place = || {
            format!(
                "IMU sample {} (frame {}, imu[{}])",
                i + 1,
                imu.frame.get(i).map_or(0, |&f| f + 1),
                imu.entry.get(i).copied().unwrap_or(0)
            )
        };
        if !t.is_finite() {
            return Err(unusable(place(), format!("its time {t} is not a time")));
        }
        if t < span.0 - 1e6 || t > span.1 + 1e6 {
            continue;
        }
        for (axis, &rate) in ["x", "y", "z"].iter().zip(&v.gyro_dps) {
            let rate = f64::from(rate);
            if !(rate.abs() <= MAX_RATE_DPS) {
                return Err(unusable(
                    format!("{}, gyroscope_{axis}", place()),
                    format!(
                        "{rate} °/s is past any gyro's range (at most {MAX_RATE_DPS:.0} °/s is taken)"
                    ),
                ));
            }
        }
    }
    Ok(())
}
