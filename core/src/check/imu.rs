//! IMU rules (timestamps, gaps, coverage, units, stuck and saturated axes) and
//! the cross-stream timestamp rules (overlap with the frames, µs scale).

use super::context::{Context, FrameCtx, median};
use super::{Location, Sink};
use crate::streams::Series;

/// Shortest run of one repeated value that counts as a stuck axis.
const STUCK_RUN: usize = 100;
/// Shortest run at the axis's extreme that counts as saturation.
const SATURATION_RUN: usize = 3;

pub fn check(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    missing_timestamps(ctx, sink);
    let imu = &ctx.clip.streams.imu;
    let loc = |i: usize| Location {
        frame: Some(imu.frame[i] as usize + 1),
        sample: Some(i),
        field: Some(format!("frame.imu[{}]", imu.entry[i])),
        offset: None,
        time_us: Some(imu.time_us[i]),
    };
    // Monotonic, duplicates, gaps: over the samples that carry timestamps.
    let stamped: Vec<usize> = (0..imu.len()).filter(|&i| imu.timestamp_given[i]).collect();
    let declared_period = ctx
        .meta
        .map(|m| m.imu_sample_rate)
        .filter(|r| *r > 0)
        .map(|r| 1e6 / f64::from(r));
    let measured_period = median(
        stamped
            .windows(2)
            .map(|w| imu.time_us[w[1]] - imu.time_us[w[0]])
            .filter(|d| *d > 0.0)
            .collect(),
    );
    let period = declared_period.or(measured_period);
    for w in stamped.windows(2) {
        let (a, b) = (w[0], w[1]);
        let dt = imu.time_us[b] - imu.time_us[a];
        if dt == 0.0 && imu.values[a] == imu.values[b] {
            sink.emit(
                "IMU_DUPLICATE_SAMPLE",
                format!("sample {b} repeats sample {a} (same time and values)"),
                loc(b),
            );
        } else if dt <= 0.0 {
            sink.emit(
                "IMU_TIMESTAMP_NOT_MONOTONIC",
                format!(
                    "timestamp goes from {} to {} µs ({dt:+.1} µs)",
                    imu.time_us[a], imu.time_us[b]
                ),
                Location {
                    field: Some(format!("frame.imu[{}].sample_timestamp_us", imu.entry[b])),
                    ..loc(b)
                },
            );
        } else if let Some(p) = period
            && dt > 3.0 * p
        {
            sink.emit(
                "IMU_GAP",
                format!(
                    "{dt:.0} µs between samples, {:.1} nominal periods of {p:.1} µs",
                    dt / p
                ),
                loc(b),
            );
        }
    }
    coverage(ctx, imu, &stamped, sink);
    units(ctx, sink);
    gravity_direction(ctx, sink);
    stuck_and_saturated(imu, sink);
    cross_stream(ctx, sink);
}

/// Multi-sample entries must stamp every sample (IMU, quaternions, OIS, IBIS, GPS).
fn missing_timestamps(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    fn report(
        ctx: &Context<'_>,
        f: &FrameCtx<'_>,
        code: &'static str,
        name: &str,
        stamps: &[bool],
        sink: &mut Sink<'_>,
    ) {
        if stamps.len() > 1
            && let Some(i) = stamps.iter().position(|g| !g)
        {
            let missing = stamps.iter().filter(|g| !**g).count();
            sink.emit(
                code,
                format!(
                    "{missing} of {} {name} samples in this frame have no sample_timestamp_us",
                    stamps.len()
                ),
                ctx.at(f, format!("frame.{name}[{i}].sample_timestamp_us")),
            );
        }
    }
    let mut stamps = Vec::new();
    for f in &ctx.frames {
        let m = f.meta;
        let mut run = |code, name, given: &mut dyn Iterator<Item = bool>| {
            stamps.clear();
            stamps.extend(given);
            report(ctx, f, code, name, &stamps, sink);
        };
        run(
            "IMU_TIMESTAMP_MISSING",
            "imu",
            &mut m.imu.iter().map(|s| s.sample_timestamp_us.is_some()),
        );
        run(
            "QUATERNION_TIMESTAMP_MISSING",
            "quaternions",
            &mut m
                .quaternions
                .iter()
                .map(|s| s.sample_timestamp_us.is_some()),
        );
        run(
            "OIS_TIMESTAMP_MISSING",
            "ois",
            &mut m.ois.iter().map(|s| s.sample_timestamp_us.is_some()),
        );
        run(
            "IBIS_TIMESTAMP_MISSING",
            "ibis",
            &mut m.ibis.iter().map(|s| s.sample_timestamp_us.is_some()),
        );
        run(
            "GPS_TIMESTAMP_MISSING",
            "gps",
            &mut m.gps.iter().map(|s| s.sample_timestamp_us.is_some()),
        );
    }
}

/// Each frame's rows expose over `[start − exposure, end]`: IMU samples must reach both ends.
fn coverage(
    ctx: &Context<'_>,
    imu: &Series<crate::streams::ImuValue>,
    stamped: &[usize],
    sink: &mut Sink<'_>,
) {
    let mut times: Vec<f64> = stamped.iter().map(|&i| imu.time_us[i]).collect();
    if times.is_empty() {
        return;
    }
    times.sort_by(f64::total_cmp);
    for f in &ctx.frames {
        let a = f.meta.start_timestamp_us - f.exposure_us.unwrap_or(0.0);
        let b = f.meta.end_timestamp_us;
        let before = times.partition_point(|t| *t <= a) > 0;
        let after = times.partition_point(|t| *t < b) < times.len();
        if !(before && after) {
            let side = match (before, after) {
                (false, false) => "either end",
                (false, true) => "the start",
                _ => "the end",
            };
            sink.emit(
                "IMU_COVERAGE",
                format!("no IMU sample covers {side} of the row-exposure span [{a:.0}, {b:.0}] µs"),
                ctx.at(f, "frame.imu"),
            );
        }
    }
}

/// Rotation rate from consecutive quaternions, deg/s (median), to compare with the gyro.
fn quaternion_rate_dps(ctx: &Context<'_>) -> Option<f64> {
    let q = &ctx.clip.streams.quaternions;
    let rates: Vec<f64> = (1..q.len())
        .filter(|&i| q.timestamp_given[i] && q.timestamp_given[i - 1])
        .filter_map(|i| {
            let dt = (q.time_us[i] - q.time_us[i - 1]) * 1e-6;
            let (a, b) = (q.values[i - 1], q.values[i]);
            let dot: f64 = (0..4)
                .map(|k| f64::from(a[k]) * f64::from(b[k]))
                .sum::<f64>()
                .abs()
                .min(1.0);
            (dt > 0.0 && dot.is_finite()).then(|| (2.0 * dot.acos() / dt).to_degrees())
        })
        .collect();
    median(rates)
}

fn units(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    let imu = &ctx.clip.streams.imu;
    if imu.len() < 10 {
        return;
    }
    let norm = |v: [f32; 3]| v.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>().sqrt();
    let gyro = median(imu.values.iter().map(|v| norm(v.gyro_dps)).collect());
    if let (Some(gyro), Some(quat)) = (gyro, quaternion_rate_dps(ctx))
        && quat > 1.0
    {
        let ratio = gyro / quat;
        if (1.0 / 100.0..1.0 / 30.0).contains(&ratio) {
            sink.emit(
                "GYRO_UNIT_SUSPECT",
                format!("median |gyro| is {gyro:.3} but the quaternions turn at {quat:.1} deg/s ({ratio:.4}×, near 1/57.3): the gyro looks like rad/s"),
                Location { field: Some("frame.imu.gyroscope_x".into()), ..Location::default() },
            );
        }
    }
    let mean_accel = imu.values.iter().map(|v| norm(v.accel_mps2)).sum::<f64>() / imu.len() as f64;
    if (0.5..1.5).contains(&mean_accel) {
        sink.emit(
            "ACCEL_UNIT_SUSPECT",
            format!("mean |a| is {mean_accel:.3}: near 1 (g), expected about 9.81 m/s²"),
            Location {
                field: Some("frame.imu.accelerometer_x".into()),
                ..Location::default()
            },
        );
    }
}

/// Gyro magnitude below which a sample counts as still, deg/s.
const STILL_GYRO_DPS: f64 = 5.0;
/// How far |a| may be from g in a still sample, m/s².
const STILL_ACCEL_SLACK: f64 = 0.5;
/// Still time needed before the gravity direction is judged, µs.
const STILL_NEEDED_US: f64 = 200_000.0;
/// Angle between the measured up and body +X above which the rule reports, deg.
const UP_TOLERANCE_DEG: f64 = 30.0;

/// The body axis (±X, ±Y, ±Z) nearest to a direction.
fn nearest_axis(v: [f64; 3]) -> &'static str {
    let k = (0..3)
        .max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))
        .unwrap_or(0);
    match (k, v[k] >= 0.0) {
        (0, true) => "+X",
        (0, false) => "−X",
        (1, true) => "+Y",
        (1, false) => "−Y",
        (2, true) => "+Z",
        _ => "−Z",
    }
}

/// While the camera is still the accelerometer reads the up direction; in
/// Gyroflow's body frame (X up, Y left, Z back) a level camera reads +X.
fn gravity_direction(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    let imu = &ctx.clip.streams.imu;
    let orientation = ctx
        .camera
        .and_then(|c| c.imu_orientation.as_deref())
        .and_then(|s| crate::camera::axes::AxisMapping::parse(s).ok())
        .unwrap_or(crate::camera::axes::AxisMapping::IDENTITY);
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let mut sum = [0.0; 3];
    let (mut still_us, mut first) = (0.0, None);
    for i in 1..imu.len() {
        let v = &imu.values[i];
        let gyro = norm(v.gyro_dps.map(f64::from));
        let accel = v.accel_mps2.map(f64::from);
        let dt = imu.time_us[i] - imu.time_us[i - 1];
        if gyro < STILL_GYRO_DPS
            && (norm(accel) - crate::camera::axes::GRAVITY_MPS2).abs() < STILL_ACCEL_SLACK
            && dt > 0.0
            && dt < 100_000.0
        {
            let body = orientation.apply(accel);
            for k in 0..3 {
                sum[k] += body[k] * dt;
            }
            still_us += dt;
            first.get_or_insert(i);
        }
    }
    let Some(first) = first else { return };
    if still_us < STILL_NEEDED_US || norm(sum) == 0.0 {
        return;
    }
    let up = sum.map(|c| c / norm(sum));
    let angle = up[0].clamp(-1.0, 1.0).acos().to_degrees();
    if angle > UP_TOLERANCE_DEG {
        sink.emit(
            "ACCEL_UP_AXIS",
            format!(
                "over {:.1} s of still camera the accelerometer (after imu_orientation {orientation}) points along body {} ({up:.2?}), {angle:.0}° from +X: Gyroflow reads the body as X up, Y left, Z back, so a level camera reads about (+9.81, 0, 0)",
                still_us / 1e6,
                nearest_axis(up),
            ),
            Location {
                frame: Some(imu.frame[first] as usize + 1),
                sample: Some(first),
                field: Some("frame.imu.accelerometer_x".into()),
                offset: None,
                time_us: Some(imu.time_us[first]),
            },
        );
    }
}

fn stuck_and_saturated(imu: &Series<crate::streams::ImuValue>, sink: &mut Sink<'_>) {
    const AXES: [&str; 6] = [
        "gyroscope_x",
        "gyroscope_y",
        "gyroscope_z",
        "accelerometer_x",
        "accelerometer_y",
        "accelerometer_z",
    ];
    for (axis, name) in AXES.iter().enumerate() {
        let value = |i: usize| {
            let v = &imu.values[i];
            if axis < 3 {
                v.gyro_dps[axis]
            } else {
                v.accel_mps2[axis - 3]
            }
        };
        let extreme = (0..imu.len())
            .map(|i| value(i).abs())
            .fold(0.0f32, f32::max);
        let mut start = 0;
        while start < imu.len() {
            let mut end = start + 1;
            while end < imu.len() && value(end) == value(start) {
                end += 1;
            }
            let run = end - start;
            let v = value(start);
            let saturated = run >= SATURATION_RUN && v.abs() == extreme && extreme > 0.0;
            if saturated || run >= STUCK_RUN {
                let loc = Location {
                    frame: Some(imu.frame[start] as usize + 1),
                    sample: Some(start),
                    field: Some(format!("frame.imu[{}].{name}", imu.entry[start])),
                    offset: None,
                    time_us: Some(imu.time_us[start]),
                };
                if saturated {
                    sink.emit(
                        "IMU_SATURATION",
                        format!("{name} sits at its extreme {v} for {run} samples"),
                        loc,
                    );
                } else {
                    sink.emit(
                        "IMU_AXIS_STUCK",
                        format!("{name} reads {v} for {run} samples in a row"),
                        loc,
                    );
                }
            }
            start = end;
        }
    }
}

/// A stream's stamped time range.
fn stamped_range<T>(s: &Series<T>) -> Option<(f64, f64, usize)> {
    let times: Vec<f64> = s
        .time_us
        .iter()
        .zip(&s.timestamp_given)
        .filter_map(|(t, g)| g.then_some(*t))
        .collect();
    let min = times.iter().copied().fold(f64::INFINITY, f64::min);
    let max = times.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (!times.is_empty()).then_some((min, max, times.len()))
}

fn cross_stream(ctx: &Context<'_>, sink: &mut Sink<'_>) {
    let Some((first, last)) = ctx.frame_span_us() else {
        return;
    };
    let frame_span = last - first;
    let s = &ctx.clip.streams;
    let ranges = [
        ("imu", stamped_range(&s.imu)),
        ("quaternions", stamped_range(&s.quaternions)),
        ("ois", stamped_range(&s.ois)),
        ("ibis", stamped_range(&s.ibis)),
        ("eis", stamped_range(&s.eis)),
        ("gps", stamped_range(&s.gps)),
        ("lens", stamped_range(&s.lens)),
    ];
    let margin = ctx.period_us.unwrap_or(0.0) * 2.0 + 1e6;
    for (name, range) in ranges {
        let Some((min, max, count)) = range else {
            continue;
        };
        let loc = Location {
            field: Some(format!("frame.{name}.sample_timestamp_us")),
            time_us: Some(min),
            ..Location::default()
        };
        let span = max - min;
        if count >= 3 && frame_span > 0.0 && span > 0.0 {
            let ratio = span / frame_span;
            if !(0.01..=100.0).contains(&ratio) {
                let unit = if ratio < 1.0 {
                    "milliseconds"
                } else {
                    "nanoseconds"
                };
                sink.emit(
                    "TIMESTAMP_SCALE_SUSPECT",
                    format!("{name} timestamps span {span:.0} but the frames span {frame_span:.0} µs ({ratio:.4}×): they look like {unit}"),
                    loc,
                );
                continue;
            }
        }
        if max < first - margin || min > last + margin {
            sink.emit(
                "STREAM_OUTSIDE_FRAMES",
                format!("{name} timestamps [{min:.0}, {max:.0}] µs do not overlap the frames [{first:.0}, {last:.0}] µs"),
                loc,
            );
        }
    }
}
