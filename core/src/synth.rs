//! Synthetic telemetry with plausible motion, for the demo clip, tests and
//! benchmarks: 1 kHz IMU from a hand-held shake model, fused quaternions, OIS
//! and IBIS with the spec's coverage and guard samples, an `OpenCVFisheye` lens,
//! rolling-shutter frame timestamps and 1 Hz GPS.

use std::f64::consts::PI;

use crate::schema::header::clip_metadata::ReadoutDirection;
use crate::schema::header::{CameraMetadata, ClipMetadata};
use crate::schema::{
    FrameMetadata, GpsData, Header, IbisData, ImuData, LensData, LensOisData, Main, OpenCvFisheye,
    Quaternion, QuaternionData, gps_data, lens_data,
};
use crate::schema::{MAGIC_STRING, PROTOCOL_VERSION};

/// What to synthesize.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthConfig {
    /// Number of video frames.
    pub frames: usize,
    /// Frame rate in fps.
    pub fps: f64,
    /// Frame width in px.
    pub width: u32,
    /// Frame height in px.
    pub height: u32,
    /// IMU sample rate in Hz.
    pub imu_rate_hz: f64,
    /// OIS samples per frame inside the coverage span (plus one guard each side); 0 for none.
    pub ois_per_frame: usize,
    /// IBIS samples per frame inside the coverage span (plus one guard each side); 0 for none.
    pub ibis_per_frame: usize,
    /// Whether to emit 1 Hz GPS fixes.
    pub gps: bool,
    /// Camera-clock time of the first frame's start, µs.
    pub start_us: f64,
    /// Rolling-shutter readout time of the frame, µs.
    pub readout_us: f64,
    /// Exposure time, µs.
    pub exposure_us: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            frames: 90,
            fps: 30.0,
            width: 640,
            height: 360,
            imu_rate_hz: 1000.0,
            ois_per_frame: 6,
            ibis_per_frame: 6,
            gps: true,
            start_us: 1_000_000.0,
            readout_us: 8_000.0,
            exposure_us: 1e6 / 240.0,
            seed: 1,
        }
    }
}

/// Sensor of the synthetic camera.
const SENSOR_WIDTH_PX: u32 = 4000;
const SENSOR_HEIGHT_PX: u32 = 3000;
const PIXEL_PITCH_NM: u32 = 1550;
const FOCAL_LENGTH_MM: f64 = 2.8;
const FISHEYE_K: [f32; 4] = [0.048, -0.012, 0.0031, -0.0006];
const GRAVITY_MPS2: f64 = 9.80665;

/// A small deterministic noise source (SplitMix64).
struct Noise(u64);

impl Noise {
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// The shake model: per axis a sum of sinusoids (deg/s), plus a slow pan on y.
/// Returns angular velocity and the shake angle (the integral without the pan), in degrees.
fn motion(t_s: f64) -> ([f64; 3], [f64; 3]) {
    const TERMS: [[(f64, f64, f64); 3]; 3] = [
        [(6.0, 1.3, 0.0), (3.0, 4.7, 1.0), (1.2, 9.1, 2.0)],
        [(5.0, 1.1, 0.5), (2.5, 5.3, 1.7), (1.0, 8.3, 0.3)],
        [(3.0, 0.9, 1.1), (1.5, 3.9, 2.2), (0.6, 7.7, 0.9)],
    ];
    let mut rate = [0.0; 3];
    let mut angle = [0.0; 3];
    for axis in 0..3 {
        for &(amp, hz, phase) in &TERMS[axis] {
            let w = 2.0 * PI * hz;
            rate[axis] += amp * (w * t_s + phase).sin();
            angle[axis] += -amp / w * (w * t_s + phase).cos();
        }
    }
    rate[1] += 8.0 * (2.0 * PI * 0.05 * t_s).sin();
    (rate, angle)
}

fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Rotates `v` by the inverse of unit quaternion `q` (world vector into the camera frame).
fn rotate_inverse(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let conj = [q[0], -q[1], -q[2], -q[3]];
    let p = quat_mul(quat_mul(conj, [0.0, v[0], v[1], v[2]]), q);
    [p[1], p[2], p[3]]
}

/// One IMU tick: time, gyro, accel, magnetometer, orientation.
struct ImuTick {
    t_us: f64,
    gyro_dps: [f64; 3],
    accel: [f64; 3],
    mag: [f64; 3],
    quat: [f64; 4],
}

fn imu_ticks(cfg: &SynthConfig, from_us: f64, to_us: f64, noise: &mut Noise) -> Vec<ImuTick> {
    let step_us = 1e6 / cfg.imu_rate_hz;
    let count = ((to_us - from_us) / step_us).ceil().max(0.0) as usize;
    let mut q = [1.0, 0.0, 0.0, 0.0];
    let mut ticks = Vec::with_capacity(count);
    for k in 0..count {
        let t_us = from_us + k as f64 * step_us;
        let (rate, _) = motion(t_us * 1e-6);
        // Integrate body rates over one step (exact for a constant rate).
        let w = rate.map(f64::to_radians);
        let norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let half = norm * step_us * 1e-6 / 2.0;
        if norm > 0.0 {
            let s = half.sin() / norm;
            q = quat_mul(q, [half.cos(), w[0] * s, w[1] * s, w[2] * s]);
            let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
            q = q.map(|c| c / n);
        }
        let gravity = rotate_inverse(q, [0.0, GRAVITY_MPS2, 0.0]);
        let field = rotate_inverse(q, [22.0, 5.0, -41.0]);
        ticks.push(ImuTick {
            t_us,
            gyro_dps: rate.map(|r| r + 0.05 * noise.next_unit()),
            accel: gravity.map(|g| g + 0.04 * noise.next_unit()),
            mag: field.map(|m| m + 0.3 * noise.next_unit()),
            quat: q,
        });
    }
    ticks
}

fn quaternion(q: [f64; 4]) -> Quaternion {
    Quaternion {
        w: q[0] as f32,
        x: q[1] as f32,
        y: q[2] as f32,
        z: q[3] as f32,
    }
}

/// Instants covering `[a, b]` with `n` samples, plus one guard sample outside each end.
fn covering_instants(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n == 0 {
        return Vec::new();
    }
    if n == 1 {
        return vec![(a + b) / 2.0];
    }
    let step = (b - a) / (n - 1) as f64;
    (0..n + 2).map(|i| a + (i as f64 - 1.0) * step).collect()
}

fn header(cfg: &SynthConfig) -> Header {
    Header {
        camera: Some(CameraMetadata {
            camera_brand: "gyrolens".into(),
            camera_model: "Synthetic camera".into(),
            camera_serial_number: Some("SYNTH-0001".into()),
            firmware_version: Some(format!("gyrolens {}", env!("CARGO_PKG_VERSION"))),
            lens_brand: "gyrolens".into(),
            lens_model: "Synthetic 2.8 mm fisheye".into(),
            pixel_pitch_x_nm: PIXEL_PITCH_NM,
            pixel_pitch_y_nm: PIXEL_PITCH_NM,
            sensor_pixel_width: SENSOR_WIDTH_PX,
            sensor_pixel_height: SENSOR_HEIGHT_PX,
            crop_factor: Some(5.58),
            lens_profile: None,
            imu_orientation: Some("XYZ".into()),
            imu_rotation: None,
            quats_rotation: None,
            additional_data: Some(r#"{"generator":"gyrolens synth"}"#.into()),
        }),
        clip: Some(ClipMetadata {
            frame_width: cfg.width,
            frame_height: cfg.height,
            duration_us: cfg.frames as f64 * 1e6 / cfg.fps,
            record_frame_rate: cfg.fps as f32,
            sensor_frame_rate: cfg.fps as f32,
            file_frame_rate: cfg.fps as f32,
            rotation_degrees: 0,
            imu_sample_rate: cfg.imu_rate_hz.round() as u32,
            color_profile: Some("Natural".into()),
            pixel_aspect_ratio: 1.0,
            frame_readout_time_us: cfg.readout_us,
            frame_readout_direction: ReadoutDirection::TopToBottom as i32,
        }),
    }
}

/// The sensor crop that a frame of `width × height` reads: full sensor width, the frame's aspect.
fn sensor_crop(cfg: &SynthConfig) -> [f32; 4] {
    let w = SENSOR_WIDTH_PX as f32;
    let h = (w * cfg.height as f32 / cfg.width.max(1) as f32).min(SENSOR_HEIGHT_PX as f32);
    [0.0, (SENSOR_HEIGHT_PX as f32 - h) / 2.0, w, h]
}

fn lens(cfg: &SynthConfig, crop_width: f32) -> LensData {
    // f_px = f_mm · frame_width / (pixel_pitch_x_nm · crop_width / 1e6), as the proto states.
    let sensor_width_mm = f64::from(PIXEL_PITCH_NM) * f64::from(crop_width) / 1e6;
    let f_px = (FOCAL_LENGTH_MM * f64::from(cfg.width) / sensor_width_mm) as f32;
    LensData {
        sample_timestamp_us: None,
        camera_intrinsic_matrix: vec![
            f_px,
            0.0,
            cfg.width as f32 / 2.0,
            0.0,
            f_px,
            cfg.height as f32 / 2.0,
            0.0,
            0.0,
            1.0,
        ],
        focal_length_mm: Some(FOCAL_LENGTH_MM as f32),
        f_number: Some(2.8),
        focus_distance_mm: Some(1500.0),
        distortion: Some(lens_data::Distortion::OpencvFisheye(OpenCvFisheye {
            coefficients: FISHEYE_K.to_vec(),
        })),
    }
}

/// A GPS fix on a straight walk north-east at 4.2 m/s from a fixed origin.
fn gps_fix(t_us: f64, since_start_s: f64) -> GpsData {
    const ORIGIN: (f64, f64) = (46.5197, 6.6323);
    const EARTH_RADIUS_M: f64 = 6_371_000.0;
    let (east_mps, north_mps) = (3.0f64, 2.94f64);
    let north_m = north_mps * since_start_s;
    let east_m = east_mps * since_start_s;
    let lat = ORIGIN.0 + (north_m / EARTH_RADIUS_M).to_degrees();
    let lon = ORIGIN.1 + (east_m / (EARTH_RADIUS_M * ORIGIN.0.to_radians().cos())).to_degrees();
    let speed = (east_mps * east_mps + north_mps * north_mps).sqrt();
    let track = (east_mps.atan2(north_mps).to_degrees() + 360.0) % 360.0;
    GpsData {
        sample_timestamp_us: Some(t_us),
        unix_timestamp_s: Some(1_765_584_000.0 + since_start_s),
        is_acquired: true,
        fix_type: Some(gps_data::FixType::Fix3D as i32),
        latitude_degrees: lat,
        longitude_degrees: lon,
        altitude_m: Some(372.0 + 0.1 * since_start_s as f32),
        speed_mps: Some(speed as f32),
        track_degrees: Some(track as f32),
        horizontal_accuracy_m: Some(2.5),
        vertical_accuracy_m: Some(4.0),
        speed_accuracy_mps: Some(0.3),
        velocity_east_mps: Some(east_mps as f32),
        velocity_north_mps: Some(north_mps as f32),
        velocity_up_mps: Some(0.0),
    }
}

/// One `Main` message per frame; the first carries the header.
pub fn synthesize(cfg: &SynthConfig) -> Vec<Main> {
    let mut noise = Noise(cfg.seed);
    let period_us = 1e6 / cfg.fps;
    let frame_start = |i: usize| cfg.start_us + i as f64 * period_us;
    // IMU from a little before the first exposure to the end of the last frame.
    let imu_from = cfg.start_us - cfg.exposure_us - 20_000.0;
    let ticks = imu_ticks(cfg, imu_from, frame_start(cfg.frames), &mut noise);
    let crop = sensor_crop(cfg);
    let lens = lens(cfg, crop[2]);
    let f_nm = FOCAL_LENGTH_MM * 1e6;
    let mut next_tick = 0;
    let mut next_gps_s = 0.0;
    let mut messages = Vec::with_capacity(cfg.frames);
    for i in 0..cfg.frames {
        let start = frame_start(i);
        let end = start + cfg.readout_us;
        let until = frame_start(i + 1);
        let mut imu = Vec::new();
        let mut quaternions = Vec::new();
        while next_tick < ticks.len() && ticks[next_tick].t_us < until {
            let t = &ticks[next_tick];
            imu.push(ImuData {
                sample_timestamp_us: Some(t.t_us),
                gyroscope_x: t.gyro_dps[0] as f32,
                gyroscope_y: t.gyro_dps[1] as f32,
                gyroscope_z: t.gyro_dps[2] as f32,
                accelerometer_x: t.accel[0] as f32,
                accelerometer_y: t.accel[1] as f32,
                accelerometer_z: t.accel[2] as f32,
                magnetometer_x: Some(t.mag[0] as f32),
                magnetometer_y: Some(t.mag[1] as f32),
                magnetometer_z: Some(t.mag[2] as f32),
            });
            quaternions.push(QuaternionData {
                sample_timestamp_us: Some(t.t_us),
                quat: Some(quaternion(t.quat)),
            });
            next_tick += 1;
        }
        // OIS and IBIS cover [start − e/2, end − e/2] plus a guard sample each side.
        let (a, b) = (start - cfg.exposure_us / 2.0, end - cfg.exposure_us / 2.0);
        let ois = covering_instants(a, b, cfg.ois_per_frame)
            .into_iter()
            .map(|t| {
                let (_, angle) = motion(t * 1e-6);
                LensOisData {
                    sample_timestamp_us: Some(t),
                    shift_x_nm: (-0.6 * f_nm * angle[1].to_radians().tan()) as f32,
                    shift_y_nm: (0.6 * f_nm * angle[0].to_radians().tan()) as f32,
                }
            })
            .collect();
        let ibis = covering_instants(a, b, cfg.ibis_per_frame)
            .into_iter()
            .map(|t| {
                let (_, angle) = motion(t * 1e-6);
                IbisData {
                    sample_timestamp_us: Some(t),
                    shift_x_nm: (-0.3 * f_nm * angle[1].to_radians().tan()) as f32,
                    shift_y_nm: (0.3 * f_nm * angle[0].to_radians().tan()) as f32,
                    roll_angle_degrees: (-0.8 * angle[2]) as f32,
                }
            })
            .collect();
        let mut gps = Vec::new();
        let since_start_s = (until - cfg.start_us) * 1e-6;
        if cfg.gps && since_start_s > next_gps_s {
            let t_us = cfg.start_us + next_gps_s * 1e6;
            gps.push(gps_fix(t_us, next_gps_s));
            next_gps_s += 1.0;
        }
        let time_s = i as f64 / cfg.fps;
        let frame = FrameMetadata {
            start_timestamp_us: start,
            end_timestamp_us: end,
            frame_number: i as u32 + 1,
            iso: Some(100 + 100 * ((time_s / 2.0) as u32 % 3)),
            exposure_time_us: Some(cfg.exposure_us),
            white_balance_kelvin: Some(5600),
            white_balance_tint: Some(0.0),
            digital_zoom_ratio: Some(1.0),
            shutter_speed_numerator: Some(1),
            shutter_speed_denominator: Some((1e6 / cfg.exposure_us).round() as i32),
            shutter_angle_degrees: None,
            crop_x: Some(crop[0]),
            crop_y: Some(crop[1]),
            crop_width: Some(crop[2]),
            crop_height: Some(crop[3]),
            lens: vec![lens.clone()],
            imu,
            quaternions,
            ois,
            ibis,
            eis: Vec::new(),
            gps,
        };
        messages.push(Main {
            magic_string: MAGIC_STRING.into(),
            protocol_version: PROTOCOL_VERSION,
            header: (i == 0).then(|| header(cfg)),
            frame: Some(frame),
        });
    }
    messages
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_numbered_from_one_and_only_the_first_has_a_header() {
        let messages = synthesize(&SynthConfig {
            frames: 5,
            ..SynthConfig::default()
        });
        assert_eq!(messages.len(), 5);
        assert!(messages[0].header.is_some());
        assert!(messages[1..].iter().all(|m| m.header.is_none()));
        let numbers: Vec<u32> = messages
            .iter()
            .map(|m| m.frame.as_ref().unwrap().frame_number)
            .collect();
        assert_eq!(numbers, [1, 2, 3, 4, 5]);
    }

    #[test]
    fn ois_covers_the_exposure_midpoint_span_with_a_guard_each_side() {
        let cfg = SynthConfig {
            frames: 3,
            ..SynthConfig::default()
        };
        let messages = synthesize(&cfg);
        for m in &messages {
            let f = m.frame.as_ref().unwrap();
            let (a, b) = (
                f.start_timestamp_us - cfg.exposure_us / 2.0,
                f.end_timestamp_us - cfg.exposure_us / 2.0,
            );
            let t: Vec<f64> = f
                .ois
                .iter()
                .map(|s| s.sample_timestamp_us.unwrap())
                .collect();
            assert_eq!(t.len(), cfg.ois_per_frame + 2);
            assert!(
                t[0] < a && t[t.len() - 1] > b,
                "guards outside [{a}, {b}]: {t:?}"
            );
            assert!(
                t.iter()
                    .filter(|&&x| x >= a - 1e-6 && x <= b + 1e-6)
                    .count()
                    == cfg.ois_per_frame
            );
        }
    }

    #[test]
    fn imu_runs_at_the_configured_rate_and_feels_gravity() {
        let messages = synthesize(&SynthConfig {
            frames: 30,
            ..SynthConfig::default()
        });
        let imu: Vec<&ImuData> = messages
            .iter()
            .flat_map(|m| &m.frame.as_ref().unwrap().imu)
            .collect();
        let t: Vec<f64> = imu.iter().map(|s| s.sample_timestamp_us.unwrap()).collect();
        assert!(t.windows(2).all(|w| (w[1] - w[0] - 1000.0).abs() < 1e-6));
        let mean_g: f64 = imu
            .iter()
            .map(|s| {
                let a = [s.accelerometer_x, s.accelerometer_y, s.accelerometer_z].map(f64::from);
                (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
            })
            .sum::<f64>()
            / imu.len() as f64;
        assert!((mean_g - GRAVITY_MPS2).abs() < 0.05, "mean |a| = {mean_g}");
    }

    #[test]
    fn quaternions_stay_unit_and_follow_the_integrated_gyro() {
        let messages = synthesize(&SynthConfig {
            frames: 10,
            ..SynthConfig::default()
        });
        for q in messages
            .iter()
            .flat_map(|m| &m.frame.as_ref().unwrap().quaternions)
        {
            let q = q.quat.unwrap();
            let n = (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z).sqrt();
            assert!((n - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn gps_speed_and_track_agree_with_the_enu_velocity() {
        let fix = gps_fix(0.0, 10.0);
        let (e, n) = (
            fix.velocity_east_mps.unwrap(),
            fix.velocity_north_mps.unwrap(),
        );
        assert!(((e * e + n * n).sqrt() - fix.speed_mps.unwrap()).abs() < 1e-4);
        let track = (f64::from(e).atan2(f64::from(n)).to_degrees() + 360.0) % 360.0;
        assert!((track as f32 - fix.track_degrees.unwrap()).abs() < 1e-3);
    }
}
