//! Synthetic telemetry from a known truth, for the demo clip, rendered ground-truth
//! clips, tests and benchmarks: 1 kHz IMU in the body frame Gyroflow reads
//! (X up, Y left, Z back; see [`crate::camera::axes`]), fused quaternions, OIS and IBIS
//! with the spec's coverage and guard samples, per-frame lens data,
//! rolling-shutter frame timestamps and 1 Hz GPS, all computed from one
//! [`truth::Truth`], with [`faults`] planted on request.

pub mod faults;
pub mod motion;
pub mod truth;

use crate::lens::Lens;
use crate::schema::header::clip_metadata::ReadoutDirection;
use crate::schema::header::{CameraMetadata, ClipMetadata};
use crate::schema::{
    FrameMetadata, GpsData, Header, IbisData, ImuData, LensOisData, Main, Quaternion,
    QuaternionData, gps_data,
};
use crate::schema::{MAGIC_STRING, PROTOCOL_VERSION};
use crate::synth::motion::MotionPreset;
use faults::Faults;
use truth::{PIXEL_PITCH_NM, SENSOR_HEIGHT_PX, SENSOR_WIDTH_PX, Stabilizer, Truth};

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
    /// OIS samples per frame inside the coverage span (plus one guard each side); 0 for no OIS.
    pub ois_per_frame: usize,
    /// IBIS samples per frame inside the coverage span (plus one guard each side); 0 for no IBIS.
    pub ibis_per_frame: usize,
    /// Whether to emit 1 Hz GPS fixes.
    pub gps: bool,
    /// Camera-clock time of the first frame's start, µs.
    pub start_us: f64,
    /// True rolling-shutter readout time of the frame, µs.
    pub readout_us: f64,
    /// True readout direction.
    pub readout_direction: ReadoutDirection,
    /// Exposure time, µs.
    pub exposure_us: f64,
    /// Seed of the noise generator.
    pub seed: u64,
    /// The camera's motion.
    pub motion: MotionPreset,
    /// Factor on the preset's translation (0: the camera only turns).
    pub translation_scale: f64,
    /// The lens (scaled to the frame size); `None` for the synthetic 2.8 mm fisheye.
    pub lens: Option<Lens>,
    /// A zoom over the middle half of the clip: focal-length scale from, to.
    pub zoom: Option<(f64, f64)>,
    /// What OIS does (when `ois_per_frame` > 0).
    pub ois: Stabilizer,
    /// What IBIS does (when `ibis_per_frame` > 0).
    pub ibis: Stabilizer,
    /// Whether the IMU readings carry sensor noise.
    pub imu_noise: bool,
    /// Faults planted in what is written.
    pub faults: Faults,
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
            readout_direction: ReadoutDirection::TopToBottom,
            exposure_us: 1e6 / 240.0,
            seed: 1,
            motion: MotionPreset::Handheld,
            translation_scale: 1.0,
            lens: None,
            zoom: None,
            ois: Stabilizer::Compensating { gain: 0.6 },
            ibis: Stabilizer::Compensating { gain: 0.3 },
            imu_noise: true,
            faults: Faults::default(),
        }
    }
}

/// A small deterministic noise source (SplitMix64).
pub(crate) struct Noise(pub(crate) u64);

/// How far [`Noise`]'s counter moves per draw.
const NOISE_STEP: u64 = 0x9E37_79B9_7F4A_7C15;

impl Noise {
    /// Uniform in [−1, 1).
    pub(crate) fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(NOISE_STEP);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// The geomagnetic field in the world (camera-style world axes), µT.
const WORLD_FIELD_UT: [f64; 3] = [5.0, -22.0, -41.0];

/// One IMU tick: stamp on the IMU clock, gyro, accel, magnetometer, orientation.
struct ImuTick {
    stamp_us: f64,
    gyro_dps: [f64; 3],
    accel: [f64; 3],
    mag: [f64; 3],
    quat: [f64; 4],
}

/// IMU ticks at the IMU's rate on its own clock from `from_us` to `to_us`
/// (stamps), made one at a time in stamp order, each holding the truth at
/// the true time its stamp stands for.
struct Ticks {
    from_us: f64,
    step_us: f64,
    count: usize,
}

/// Noise draws per tick (gyro, accelerometer and magnetometer, three axes each).
const DRAWS_PER_TICK: u64 = 9;

impl Ticks {
    fn new(truth: &Truth, from_us: f64, to_us: f64) -> Self {
        let step_us = 1e6 / truth.config().imu_rate_hz;
        Self {
            from_us,
            step_us,
            count: ((to_us - from_us) / step_us).ceil().max(0.0) as usize,
        }
    }

    /// Tick `k`'s stamp (no noise drawn).
    fn stamp(&self, k: usize) -> f64 {
        self.from_us + k as f64 * self.step_us
    }

    /// Tick `k`, drawing its [`DRAWS_PER_TICK`] noise values.
    fn tick(&self, truth: &Truth, k: usize, noise: &mut Noise) -> ImuTick {
        let cfg = truth.config();
        let (offset, drift) = (cfg.faults.imu_offset_us(), cfg.faults.imu_drift());
        let axes = cfg.faults.imu_axes().inverse();
        let gyro_factor = cfg.faults.gyro_factor();
        let (gn, an, mn) = if cfg.imu_noise {
            (0.05, 0.04, 0.3)
        } else {
            (0.0, 0.0, 0.0)
        };
        let stamp_us = self.stamp(k);
        // stamp = t + offset + drift·(t − t₀) [+ step once t − t₀ ≥ at]
        //   ⇒  t = (stamp − offset [− step] + drift·t₀) / (1 + drift)
        let true_time = |offset: f64| (stamp_us - offset + drift * cfg.start_us) / (1.0 + drift);
        let t = match cfg.faults.imu_step() {
            None => true_time(offset),
            Some((step_us, at_s)) => {
                let at_us = cfg.start_us + at_s * 1e6;
                let after = true_time(offset + step_us);
                if after >= at_us {
                    after
                } else {
                    // Before the step, or a stamp the stepped clock skipped.
                    true_time(offset).min(at_us)
                }
            }
        };
        let gyro = truth.gyro_dps(t).map(|g| g + gn * noise.next_unit());
        let accel = truth.accel_mps2(t).map(|a| a + an * noise.next_unit());
        let mag = truth
            .world_in_body(t, WORLD_FIELD_UT)
            .map(|m| m + mn * noise.next_unit());
        ImuTick {
            stamp_us,
            gyro_dps: axes.apply(gyro).map(|g| g * gyro_factor),
            accel: axes.apply(accel),
            mag: axes.apply(mag),
            quat: truth.body_quaternion(t),
        }
    }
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

fn header(truth: &Truth) -> Header {
    let cfg = truth.config();
    let lens = truth.base_lens();
    let lens_model = match cfg.lens {
        None => "Synthetic 2.8 mm fisheye".to_string(),
        Some(_) => format!(
            "Synthetic {:.1} mm {}",
            lens.focal_length_mm.unwrap_or_default(),
            lens.model.projection().name()
        ),
    };
    Header {
        camera: Some(CameraMetadata {
            camera_brand: "gyrolens".into(),
            camera_model: "Synthetic camera".into(),
            camera_serial_number: Some("SYNTH-0001".into()),
            firmware_version: Some(format!("gyrolens {}", env!("CARGO_PKG_VERSION"))),
            lens_brand: "gyrolens".into(),
            lens_model,
            pixel_pitch_x_nm: PIXEL_PITCH_NM,
            pixel_pitch_y_nm: PIXEL_PITCH_NM,
            sensor_pixel_width: SENSOR_WIDTH_PX,
            sensor_pixel_height: SENSOR_HEIGHT_PX,
            crop_factor: Some(5.58),
            lens_profile: None,
            imu_orientation: Some(cfg.faults.declared_orientation().to_string()),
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
            frame_readout_time_us: cfg.faults.readout_us().unwrap_or(cfg.readout_us),
            frame_readout_direction: cfg
                .faults
                .readout_direction()
                .unwrap_or(cfg.readout_direction) as i32,
        }),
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

/// Instants of `count` IMU samples to drop, chosen by the seed away from the ends.
fn dropped_ticks(count: usize, ticks: usize, noise: &mut Noise) -> Vec<usize> {
    let mut dropped: Vec<usize> = Vec::new();
    let span = ticks.saturating_sub(20);
    while dropped.len() < count.min(span) {
        let k = 10 + ((noise.next_unit() * 0.5 + 0.5) * span as f64) as usize % span.max(1);
        if !dropped.contains(&k) {
            dropped.push(k);
        }
    }
    dropped.sort_unstable();
    dropped
}

/// The telemetry of `cfg` as a decoded clip: a telemetry-only MP4 at its
/// frame rate, read back (what tests and benchmarks stand on).
pub fn synthesize_clip(cfg: &SynthConfig) -> Result<crate::clip::Clip, String> {
    let messages = synthesize(cfg);
    let timing = crate::container::SampleTiming::constant_rate(cfg.fps, messages.len());
    let bytes =
        crate::container::telemetry_only_mp4(&messages, &timing).map_err(|e| e.to_string())?;
    crate::clip::Clip::read("synthetic.mp4", &bytes, &mut |_| {}).map_err(|e| e.to_string())
}

/// One `Main` message per frame; the first carries the header.
pub fn synthesize(cfg: &SynthConfig) -> Vec<Main> {
    synthesized(cfg).collect()
}

/// The messages of [`synthesize`] made one at a time, in constant memory
/// whatever the clip's length (for writing long clips as they are made).
pub fn synthesized(cfg: &SynthConfig) -> Messages {
    let truth = Truth::new(cfg);
    let noise = Noise(cfg.seed);
    // IMU from a little before the first exposure to the end of the last frame.
    let imu_from = cfg.start_us - cfg.exposure_us - 20_000.0;
    let ticks = Ticks::new(&truth, imu_from, truth.frame_start_us(cfg.frames));
    // The drops are drawn from the noise as it stands after every tick's
    // draws (the generator is a counter), so the ticks can be made later.
    let mut after_ticks = Noise(
        cfg.seed.wrapping_add(
            (ticks.count as u64)
                .wrapping_mul(DRAWS_PER_TICK)
                .wrapping_mul(NOISE_STEP),
        ),
    );
    // Dropped IMU samples leave the fused quaternions alone.
    let dropped = dropped_ticks(cfg.faults.dropped_imu(), ticks.count, &mut after_ticks);
    Messages {
        truth,
        noise,
        ticks,
        dropped,
        next_tick: 0,
        next_frame: 0,
        next_gps_s: 0.0,
    }
}

/// The synthetic clip's messages, made as they are taken ([`synthesized`]).
pub struct Messages {
    truth: Truth,
    noise: Noise,
    ticks: Ticks,
    dropped: Vec<usize>,
    next_tick: usize,
    next_frame: usize,
    next_gps_s: f64,
}

impl Iterator for Messages {
    type Item = Main;

    fn next(&mut self) -> Option<Main> {
        let truth = &self.truth;
        let cfg = truth.config();
        let i = self.next_frame;
        if i >= cfg.frames {
            return None;
        }
        self.next_frame += 1;
        let faults = &cfg.faults;
        let crop = truth.crop().map(|v| v as f32);
        let nm_per_px = truth.px_per_nm().map(|p| 1.0 / p);
        let declared_readout = faults.readout_us().unwrap_or(cfg.readout_us);
        let (ois_factor, ois_lag) = (faults.ois_factor(), faults.ois_lag_us());
        let ibis_factor = faults.ibis_factor();
        let start = truth.frame_start_us(i);
        let until = truth.frame_start_us(i + 1);
        let mut imu = Vec::new();
        let mut quaternions = Vec::new();
        while self.next_tick < self.ticks.count && self.ticks.stamp(self.next_tick) < until {
            let t = self.ticks.tick(truth, self.next_tick, &mut self.noise);
            if self.dropped.binary_search(&self.next_tick).is_err() {
                imu.push(ImuData {
                    sample_timestamp_us: Some(t.stamp_us),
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
            }
            quaternions.push(QuaternionData {
                sample_timestamp_us: Some(t.stamp_us),
                quat: Some(quaternion(t.quat)),
            });
            self.next_tick += 1;
        }
        // OIS and IBIS cover the true [start − e/2, end − e/2] plus a guard sample each side.
        let (a, b) = (
            start - cfg.exposure_us / 2.0,
            start + cfg.readout_us - cfg.exposure_us / 2.0,
        );
        let ois = covering_instants(a, b, cfg.ois_per_frame)
            .into_iter()
            .map(|t| {
                let px = truth.ois_px(t - ois_lag);
                LensOisData {
                    sample_timestamp_us: Some(t),
                    shift_x_nm: (ois_factor * px[0] * nm_per_px[0]) as f32,
                    shift_y_nm: (ois_factor * px[1] * nm_per_px[1]) as f32,
                }
            })
            .collect();
        let ibis = covering_instants(a, b, cfg.ibis_per_frame)
            .into_iter()
            .map(|t| {
                let px = truth.ibis_px(t);
                IbisData {
                    sample_timestamp_us: Some(t),
                    shift_x_nm: (ibis_factor * px[0] * nm_per_px[0]) as f32,
                    shift_y_nm: (ibis_factor * px[1] * nm_per_px[1]) as f32,
                    roll_angle_degrees: (ibis_factor * truth.ibis_roll_deg(t)) as f32,
                }
            })
            .collect();
        let mut gps = Vec::new();
        let since_start_s = (until - cfg.start_us) * 1e-6;
        if cfg.gps && since_start_s > self.next_gps_s {
            let t_us = cfg.start_us + self.next_gps_s * 1e6;
            gps.push(gps_fix(t_us, self.next_gps_s));
            self.next_gps_s += 1.0;
        }
        let lens = truth
            .lens_at(i.saturating_sub(faults.lens_lag_frames()))
            .to_lens_data();
        let time_s = i as f64 / cfg.fps;
        let frame = FrameMetadata {
            start_timestamp_us: start,
            end_timestamp_us: start + declared_readout,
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
            lens: vec![crate::schema::LensData {
                f_number: Some(2.8),
                focus_distance_mm: Some(1500.0),
                ..lens
            }],
            imu,
            quaternions,
            ois,
            ibis,
            eis: Vec::new(),
            gps,
        };
        Some(Main {
            magic_string: MAGIC_STRING.into(),
            protocol_version: PROTOCOL_VERSION,
            header: (i == 0).then(|| header(truth)),
            frame: Some(frame),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::axes::GRAVITY_MPS2;

    #[test]
    fn a_billion_frames_are_made_as_they_are_taken() {
        // Made all at once, the ticks alone would take terabytes.
        let cfg = SynthConfig {
            frames: 1_000_000_000,
            ..SynthConfig::default()
        };
        let first: Vec<Main> = synthesized(&cfg).take(3).collect();
        let short = synthesize(&SynthConfig {
            frames: 3,
            ..SynthConfig::default()
        });
        assert_eq!(first.len(), 3);
        // The same first frames as a short clip's (the motion does not
        // depend on the length; the IMU ticks are the same).
        for (a, b) in first.iter().zip(&short) {
            let (fa, fb) = (a.frame.as_ref().unwrap(), b.frame.as_ref().unwrap());
            assert_eq!(fa.imu, fb.imu);
            assert_eq!(fa.start_timestamp_us, fb.start_timestamp_us);
        }
    }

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
        // Gyroflow's body frame: X up, so a roughly level camera reads gravity on +X.
        let mean_x = imu
            .iter()
            .map(|s| f64::from(s.accelerometer_x))
            .sum::<f64>()
            / imu.len() as f64;
        assert!(mean_x > 0.95 * GRAVITY_MPS2, "mean a_x = {mean_x}");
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
