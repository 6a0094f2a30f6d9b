//! Corrections put on a clip's messages: the gyro's samples (and its
//! quaternions) restamped by the clock model and laid into the frames their
//! new times fall in, header fields set, values scaled, stabilizer records
//! read again through their gains, lens data moved between frames.

use super::FixError;
use super::corrections::{ClockFix, Corrections, GainFix};
use crate::camera::axes::{AxisMapping, declared_mapping};
use crate::camera::stabilizers::interpolate;
use crate::clip::Clip;
use crate::schema::header::clip_metadata::ReadoutDirection;
use crate::schema::{FrameMetadata, ImuData, QuaternionData};

/// Checks `c` before anything is changed: every value finite and in range,
/// every name one the format knows, each message naming its field.
fn validate(clip: &Clip, c: &Corrections) -> Result<(), FixError> {
    let bad = |field: &str, why: String| Err(FixError::Invalid(format!("{field}: {why}")));
    if let Some(clock) = &c.clock {
        if clock.pieces.is_empty() {
            return bad("clock", "no piece".into());
        }
        for p in &clock.pieces {
            if !(p.from_s.is_finite() && p.offset_ms.abs() < 1e6 && p.ms_per_min.abs() < 6e4) {
                return bad(
                    "clock",
                    format!(
                        "offset {} ms, drift {} ms/min from {} s is not a clock (|offset| < 10⁶ ms, |drift| < 6·10⁴ ms/min)",
                        p.offset_ms, p.ms_per_min, p.from_s
                    ),
                );
            }
        }
    }
    if let Some(m) = &c.imu_orientation
        && let Err(e) = AxisMapping::parse(m)
    {
        return bad("imu_orientation", e.to_string());
    }
    if let Some(r) = c.readout_us
        && !(r.is_finite() && (0.0..=1e6).contains(&r))
    {
        return bad(
            "readout_us",
            format!("{r} is not a readout time (0 to 10⁶ µs)"),
        );
    }
    if let Some(d) = &c.readout_direction
        && ReadoutDirection::from_str_name(d).is_none()
    {
        return bad(
            "readout_direction",
            format!("{d:?} is not TopToBottom, BottomToTop, LeftToRight or RightToLeft"),
        );
    }
    if let Some(s) = c.gyro_scale
        && !(s.is_finite() && s.abs() > 1e-6 && s.abs() < 1e6)
    {
        return bad(
            "gyro_scale",
            format!("{s} is not a factor (10⁻⁶ < |s| < 10⁶)"),
        );
    }
    if let Some(b) = c.gyro_bias_dps
        && b.iter().any(|v| !(v.is_finite() && v.abs() < 1e5))
    {
        return bad(
            "gyro_bias_dps",
            format!("{b:?} is not a bias (|b| < 10⁵ °/s)"),
        );
    }
    for (name, g) in [("ois", &c.ois), ("ibis", &c.ibis)] {
        if let Some(g) = g
            && !(g.scale.is_finite() && g.scale.abs() < 1e3 && g.lag_ms.abs() < 1e4)
        {
            return bad(
                name,
                format!(
                    "scale {}, lag {} ms is not a gain (|scale| < 10³, |lag| < 10⁴ ms)",
                    g.scale, g.lag_ms
                ),
            );
        }
    }
    if let Some(k) = c.lens_lag_frames
        && k.unsigned_abs() as usize >= clip.frames.len().max(1)
    {
        return bad(
            "lens_lag_frames",
            format!("{k} frames is more than the clip's {}", clip.frames.len()),
        );
    }
    Ok(())
}

/// Each frame's metadata, mutably, in frame order.
fn frames_mut(clip: &mut Clip) -> Vec<&mut FrameMetadata> {
    let wanted: Vec<usize> = clip.frames.iter().map(|f| f.sample).collect();
    let mut by_sample: Vec<Option<&mut FrameMetadata>> = clip
        .samples
        .iter_mut()
        .map(|s| s.message.frame.as_mut())
        .collect();
    wanted
        .into_iter()
        .filter_map(|i| by_sample.get_mut(i).and_then(Option::take))
        .collect()
}

/// A sample's time: its own stamp, or the middle of its frame's readout.
fn time_of(stamp: Option<f64>, frame: &FrameMetadata) -> f64 {
    stamp.unwrap_or((frame.start_timestamp_us + frame.end_timestamp_us) / 2.0)
}

/// Restamps the IMU and quaternion samples by `clock` and lays each into the
/// frame whose start its new time precedes (as a camera lays them: frame n
/// holds what was sampled before frame n + 1 began). Returns (samples
/// restamped, samples now in another frame).
fn restamp(frames: &mut [&mut FrameMetadata], clock: &ClockFix) -> (usize, usize) {
    let Some(origin) = frames.first().map(|f| f.start_timestamp_us) else {
        return (0, 0);
    };
    let new_time = |t: f64| clock.frame_time_us(t, origin);
    let mut imu: Vec<(f64, usize, ImuData)> = Vec::new();
    let mut quats: Vec<(f64, usize, QuaternionData)> = Vec::new();
    for (n, f) in frames.iter_mut().enumerate() {
        for mut s in std::mem::take(&mut f.imu) {
            let t = new_time(time_of(s.sample_timestamp_us, f));
            s.sample_timestamp_us = Some(t);
            imu.push((t, n, s));
        }
        for mut q in std::mem::take(&mut f.quaternions) {
            let t = new_time(time_of(q.sample_timestamp_us, f));
            q.sample_timestamp_us = Some(t);
            quats.push((t, n, q));
        }
    }
    let count = imu.len() + quats.len();
    imu.sort_by(|a, b| a.0.total_cmp(&b.0));
    quats.sort_by(|a, b| a.0.total_cmp(&b.0));
    let starts: Vec<f64> = frames.iter().map(|f| f.start_timestamp_us).collect();
    // The frame a time falls in: the last whose start it does not precede
    // (the first holds everything before it).
    let frame_of = |t: f64| starts.partition_point(|&s| s <= t).saturating_sub(1);
    let mut moved = 0;
    for (t, was, s) in imu {
        let n = frame_of(t);
        moved += usize::from(n != was);
        frames[n].imu.push(s);
    }
    for (t, was, q) in quats {
        let n = frame_of(t);
        moved += usize::from(n != was);
        frames[n].quaternions.push(q);
    }
    (count, moved)
}

/// Reads every OIS sample (or IBIS sample, `ibis`) again through `gain`: the
/// value at its own time becomes `scale` × the old record at that time plus
/// the lag. Returns the samples changed.
fn regain(frames: &mut [&mut FrameMetadata], gain: GainFix, ibis: bool) -> usize {
    let g = gain.gain();
    let mut record: Vec<(f64, [f64; 3])> = Vec::new();
    for f in frames.iter() {
        if ibis {
            for s in &f.ibis {
                let v = [s.shift_x_nm, s.shift_y_nm, s.roll_angle_degrees];
                record.push((time_of(s.sample_timestamp_us, f), v.map(f64::from)));
            }
        } else {
            for s in &f.ois {
                let v = [s.shift_x_nm, s.shift_y_nm, 0.0];
                record.push((time_of(s.sample_timestamp_us, f), v.map(f64::from)));
            }
        }
    }
    record.sort_by(|a, b| a.0.total_cmp(&b.0));
    let at = |t: f64| interpolate(&record, t + g.lag_us).map(|v| (v * g.scale) as f32);
    let mut changed = 0;
    for f in frames.iter_mut() {
        let (start, end) = (f.start_timestamp_us, f.end_timestamp_us);
        let mid = (start + end) / 2.0;
        if ibis {
            for s in &mut f.ibis {
                let v = at(s.sample_timestamp_us.unwrap_or(mid));
                (s.shift_x_nm, s.shift_y_nm, s.roll_angle_degrees) = (v[0], v[1], v[2]);
                changed += 1;
            }
        } else {
            for s in &mut f.ois {
                let v = at(s.sample_timestamp_us.unwrap_or(mid));
                (s.shift_x_nm, s.shift_y_nm) = (v[0], v[1]);
                changed += 1;
            }
        }
    }
    changed
}

/// Puts `corrections` on `clip`'s messages (its streams laid out again);
/// what changed, a line each. Nothing changes when a correction is invalid.
pub fn apply(clip: &mut Clip, corrections: &Corrections) -> Result<Vec<String>, FixError> {
    validate(clip, corrections)?;
    let c = corrections;
    let mut said = Vec::new();
    let declared = declared_mapping(clip);
    if let Some(m) = &c.imu_orientation {
        let mapping = AxisMapping::parse(m).expect("validated");
        for s in &mut clip.samples {
            if let Some(camera) = s.message.header.as_mut().and_then(|h| h.camera.as_mut()) {
                camera.imu_orientation = Some(mapping.to_string());
            }
        }
        said.push(format!(
            "header.camera.imu_orientation: {declared} → {mapping}"
        ));
    }
    let direction = c
        .readout_direction
        .as_deref()
        .and_then(ReadoutDirection::from_str_name);
    for s in &mut clip.samples {
        let Some(meta) = s.message.header.as_mut().and_then(|h| h.clip.as_mut()) else {
            continue;
        };
        if let Some(d) = direction {
            said.push(format!(
                "header.clip.frame_readout_direction: {} → {}",
                meta.frame_readout_direction().as_str_name(),
                d.as_str_name()
            ));
            meta.set_frame_readout_direction(d);
        }
        if let Some(r) = c.readout_us {
            said.push(format!(
                "header.clip.frame_readout_time_us: {:.1} → {r:.1}",
                meta.frame_readout_time_us
            ));
            meta.frame_readout_time_us = r;
        }
    }
    let mut frames = frames_mut(clip);
    if let Some(r) = c.readout_us {
        for f in frames.iter_mut() {
            f.end_timestamp_us = f.start_timestamp_us + r;
        }
        said.push(format!(
            "frame.end_timestamp_us: start + {:.3} ms on {} frames",
            r * 1e-3,
            frames.len()
        ));
    }
    if c.gyro_bias_dps.is_some() || c.gyro_scale.is_some() {
        let bias = c.gyro_bias_dps.unwrap_or([0.0; 3]);
        let scale = c.gyro_scale.unwrap_or(1.0);
        let mut count = 0;
        for f in frames.iter_mut() {
            for s in &mut f.imu {
                let g = [&mut s.gyroscope_x, &mut s.gyroscope_y, &mut s.gyroscope_z];
                for (k, v) in g.into_iter().enumerate() {
                    *v = ((f64::from(*v) - bias[k]) * scale) as f32;
                }
                count += 1;
            }
        }
        said.push(format!(
            "frame.imu[].gyroscope_*: (recorded − [{:+.3}, {:+.3}, {:+.3}] °/s) × {scale:.4} on {count} samples",
            bias[0], bias[1], bias[2]
        ));
    }
    if let Some(clock) = &c.clock {
        let (count, moved) = restamp(&mut frames, clock);
        let first = clock.pieces[0];
        said.push(format!(
            "frame.imu[].sample_timestamp_us and frame.quaternions[]: {count} samples restamped (the gyro {:+.3} ms at the first frame, {:+.3} ms/min{}), {moved} now in another frame",
            -first.offset_ms,
            -first.ms_per_min,
            if clock.pieces.len() > 1 {
                format!(", in {} pieces", clock.pieces.len())
            } else {
                String::new()
            }
        ));
    }
    for (gain, ibis, name) in [(c.ois, false, "ois"), (c.ibis, true, "ibis")] {
        if let Some(g) = gain {
            let changed = regain(&mut frames, g, ibis);
            said.push(format!(
                "frame.{name}[]: {changed} samples read × {:.3}, {:+.3} ms later",
                g.scale, g.lag_ms
            ));
        }
    }
    if let Some(k) = c.lens_lag_frames {
        let old: Vec<_> = frames.iter().map(|f| f.lens.clone()).collect();
        let last = old.len().saturating_sub(1) as i64;
        for (n, f) in frames.iter_mut().enumerate() {
            f.lens
                .clone_from(&old[(n as i64 + k).clamp(0, last) as usize]);
        }
        said.push(format!(
            "frame.lens: frame n takes the lens recorded for frame n {k:+}"
        ));
    }
    clip.refresh_streams();
    Ok(said)
}
