//! The physical truth of a synthetic clip: when each row is read, where the camera
//! points, what the lens is at each frame, and how far OIS and IBIS move the
//! image. The telemetry (`synth`) and the pixels (`render`) are both computed
//! from it, so they agree exactly wherever no fault is planted.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use super::SynthConfig;
use crate::camera::axes;
use crate::camera::axes::GRAVITY_MPS2;
use crate::camera::timing::ReadoutOrder;
use crate::lens::{Fisheye, Lens, Model};
use crate::synth::motion::CameraPath;

/// Sensor of the synthetic camera: full width, px.
pub const SENSOR_WIDTH_PX: u32 = 4000;
/// Sensor of the synthetic camera: full height, px.
pub const SENSOR_HEIGHT_PX: u32 = 3000;
/// Pixel pitch of the synthetic sensor, nm (square pixels).
pub const PIXEL_PITCH_NM: u32 = 1550;
/// Focal length of the default synthetic lens, mm.
pub const DEFAULT_FOCAL_LENGTH_MM: f64 = 2.8;
/// Coefficients of the default synthetic `OpenCVFisheye` lens.
pub const DEFAULT_FISHEYE_K: [f32; 4] = [0.048, -0.012, 0.0031, -0.0006];
/// How a stabilizer (OIS or IBIS) moves the image.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Stabilizer {
    /// Cancels `gain` of the path's shake (0.6 = 60 %): image shift, and for
    /// IBIS the roll too.
    Compensating {
        /// Fraction of the shake cancelled.
        gain: f64,
    },
    /// A constant displacement of the image content and, for IBIS, a sensor roll.
    Fixed {
        /// Content displacement, px, +x right.
        x_px: f64,
        /// Content displacement, px, +y down.
        y_px: f64,
        /// Sensor rotation, deg, counterclockwise seen from the lens toward the sensor.
        roll_deg: f64,
    },
}

/// The truth every synthetic clip is made from.
#[derive(Debug, Clone)]
pub struct Truth {
    cfg: SynthConfig,
    path: CameraPath,
    lens: Lens,
    crop: [f64; 4],
}

/// Camera (OpenCV axes) ↔ body (X up, Y left, Z back) as a matrix: its own inverse.
fn body_matrix() -> Matrix3<f64> {
    Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// The sensor crop a `width × height` frame reads: full sensor width, the frame's aspect.
fn sensor_crop(width: u32, height: u32) -> [f64; 4] {
    let w = f64::from(SENSOR_WIDTH_PX);
    let h = (w * f64::from(height) / f64::from(width.max(1))).min(f64::from(SENSOR_HEIGHT_PX));
    [0.0, (f64::from(SENSOR_HEIGHT_PX) - h) / 2.0, w, h]
}

/// The default lens: an `OpenCVFisheye` of 2.8 mm on the synthetic sensor.
fn default_lens(width: u32, height: u32, crop_width: f64) -> Lens {
    let sensor_width_mm = f64::from(PIXEL_PITCH_NM) * crop_width / 1e6;
    let f_px = DEFAULT_FOCAL_LENGTH_MM * f64::from(width) / sensor_width_mm;
    // Stored as f32 in the proto: use the f32 values so telemetry and pixels agree exactly.
    Lens::centred(
        Model::Fisheye(Fisheye::new(DEFAULT_FISHEYE_K.map(f64::from))),
        f64::from(f_px as f32),
        width,
        height,
        Some(DEFAULT_FOCAL_LENGTH_MM),
    )
}

/// A lens as the proto stores it (f32 intrinsics and coefficients), so that the
/// pixels are made with exactly the lens the telemetry declares.
fn as_stored(lens: &Lens) -> Lens {
    let data = lens.to_lens_data();
    Lens::from_lens_data(&data, lens.width, lens.height).unwrap_or_else(|_| lens.clone())
}

impl Truth {
    /// The truth of a configuration.
    pub fn new(cfg: &SynthConfig) -> Self {
        let crop = sensor_crop(cfg.width, cfg.height);
        let lens = match &cfg.lens {
            Some(l) => {
                let mut l = l.scaled_to(cfg.width, cfg.height);
                if l.focal_length_mm.is_none() {
                    let sensor_width_mm = f64::from(PIXEL_PITCH_NM) * crop[2] / 1e6;
                    l.focal_length_mm = Some(l.k.fx * sensor_width_mm / f64::from(cfg.width));
                }
                as_stored(&l)
            }
            None => default_lens(cfg.width, cfg.height, crop[2]),
        };
        Self {
            cfg: cfg.clone(),
            path: CameraPath::new(cfg.motion, cfg.translation_scale),
            lens,
            crop,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &SynthConfig {
        &self.cfg
    }

    /// The camera path.
    pub fn path(&self) -> &CameraPath {
        &self.path
    }

    /// The sensor crop [x, y, width, height] in sensor px.
    pub fn crop(&self) -> [f64; 4] {
        self.crop
    }

    /// Seconds on the path's clock of a camera-clock time in µs (0 at the first frame's start).
    pub fn path_time_s(&self, t_us: f64) -> f64 {
        (t_us - self.cfg.start_us) * 1e-6
    }

    /// Start (first-read row's readout instant) of frame `i` (0-based), µs.
    pub fn frame_start_us(&self, i: usize) -> f64 {
        self.cfg.start_us + i as f64 * 1e6 / self.cfg.fps
    }

    /// Readout instant of line `r` in readout order of frame `i`, µs (the spec's formula).
    pub fn readout_instant_us(&self, i: usize, r: f64) -> f64 {
        let n = f64::from(self.lines()).max(2.0);
        self.frame_start_us(i) + r / (n - 1.0) * self.cfg.readout_us
    }

    /// The number of lines read in sequence: rows, or columns for horizontal readout.
    pub fn lines(&self) -> u32 {
        ReadoutOrder::of(self.cfg.readout_direction).lines(self.cfg.width, self.cfg.height)
    }

    /// The readout-order index of the line holding pixel (x, y).
    pub fn readout_line(&self, x: u32, y: u32) -> u32 {
        self.readout_position([f64::from(x), f64::from(y)]).max(0.0) as u32
    }

    /// The readout-order position of a point in the image, continuous: a row (or
    /// column) index counted from the first-read line.
    pub fn readout_position(&self, px: [f64; 2]) -> f64 {
        ReadoutOrder::of(self.cfg.readout_direction).position(px, self.lines())
    }

    /// Focal-length scale at `t_us` (1 unless a zoom is configured): a smooth step
    /// from the zoom's first to its second value over the middle half of the clip.
    pub fn focal_scale(&self, t_us: f64) -> f64 {
        let Some((from, to)) = self.cfg.zoom else {
            return 1.0;
        };
        let duration = self.cfg.frames as f64 / self.cfg.fps;
        let x = ((self.path_time_s(t_us) / duration - 0.25) / 0.5).clamp(0.0, 1.0);
        from + (to - from) * x * x * (3.0 - 2.0 * x)
    }

    /// The lens of frame `i`, zoom applied at the frame's centre of capture.
    pub fn lens_at(&self, i: usize) -> Lens {
        let t = self.frame_start_us(i) + self.cfg.readout_us / 2.0 - self.cfg.exposure_us / 2.0;
        let s = self.focal_scale(t);
        if s == 1.0 {
            return self.lens.clone();
        }
        let mut lens = self.lens.clone();
        lens.k.fx *= s;
        lens.k.fy *= s;
        lens.focal_length_mm = lens.focal_length_mm.map(|f| f * s);
        as_stored(&lens)
    }

    /// The lens without zoom.
    pub fn base_lens(&self) -> &Lens {
        &self.lens
    }

    /// Camera-to-world rotation at `t_us` (OpenCV camera axes, world down = +y).
    pub fn camera_to_world(&self, t_us: f64) -> Rotation3<f64> {
        self.path.rotation(self.path_time_s(t_us))
    }

    /// Camera position in the world at `t_us`, m.
    pub fn position_m(&self, t_us: f64) -> Vector3<f64> {
        self.path.position(self.path_time_s(t_us))
    }

    /// The gyro's true reading at `t_us` in the body frame, deg/s.
    pub fn gyro_dps(&self, t_us: f64) -> [f64; 3] {
        let w = self.path.angular_velocity(self.path_time_s(t_us));
        axes::body_from_camera([w.x, w.y, w.z]).map(f64::to_degrees)
    }

    /// The accelerometer's true reading at `t_us` in the body frame, m/s²: the
    /// specific force (acceleration minus gravity) in body axes.
    pub fn accel_mps2(&self, t_us: f64) -> [f64; 3] {
        let t = self.path_time_s(t_us);
        let gravity = Vector3::new(0.0, GRAVITY_MPS2, 0.0);
        let f = self.path.rotation(t).inverse() * (self.path.acceleration(t) - gravity);
        axes::body_from_camera([f.x, f.y, f.z])
    }

    /// A world-fixed vector (camera-style world axes) seen in the body frame at `t_us`.
    pub fn world_in_body(&self, t_us: f64, v: [f64; 3]) -> [f64; 3] {
        let c = self.camera_to_world(t_us).inverse() * Vector3::from(v);
        axes::body_from_camera([c.x, c.y, c.z])
    }

    /// The body's orientation in the world at `t_us` as (w, x, y, z), Hamilton:
    /// body-frame axes in a body-style world (X up, Y left, Z back when level),
    /// identity for a level camera looking along the world's forward.
    pub fn body_quaternion(&self, t_us: f64) -> [f64; 4] {
        let c = body_matrix();
        let r = c * self.camera_to_world(t_us).matrix() * c;
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        [q.w, q.i, q.j, q.k]
    }

    /// Pixels of image content per nm on the sensor, x and y (the spec's formula).
    pub fn px_per_nm(&self) -> [f64; 2] {
        let pitch = f64::from(PIXEL_PITCH_NM);
        [
            f64::from(self.cfg.width) / (self.crop[2] * pitch),
            f64::from(self.cfg.height) / (self.crop[3] * pitch),
        ]
    }

    /// Image displacement (px) a stabilizer cancelling `gain` of the shake makes at `t_us`.
    fn compensation_px(&self, t_us: f64, gain: f64) -> [f64; 2] {
        // A small camera rotation α moves the content at the centre by (−f·α_y, f·α_x);
        // the stabilizer moves it back by `gain` of that.
        let a = self.path.shake(self.path_time_s(t_us));
        let k = &self.lens.k;
        [gain * k.fx * a.y, -gain * k.fy * a.x]
    }

    /// OIS image-content displacement at `t_us`, px (0 when the clip has no OIS).
    pub fn ois_px(&self, t_us: f64) -> [f64; 2] {
        if self.cfg.ois_per_frame == 0 {
            return [0.0; 2];
        }
        match self.cfg.ois {
            Stabilizer::Compensating { gain } => self.compensation_px(t_us, gain),
            Stabilizer::Fixed { x_px, y_px, .. } => [x_px, y_px],
        }
    }

    /// IBIS image-content displacement at `t_us`, px (0 when the clip has no IBIS).
    pub fn ibis_px(&self, t_us: f64) -> [f64; 2] {
        if self.cfg.ibis_per_frame == 0 {
            return [0.0; 2];
        }
        match self.cfg.ibis {
            Stabilizer::Compensating { gain } => self.compensation_px(t_us, gain),
            Stabilizer::Fixed { x_px, y_px, .. } => [x_px, y_px],
        }
    }

    /// IBIS sensor roll at `t_us`, deg, counterclockwise seen from the lens toward
    /// the sensor (about +z camera); the content turns the other way by as much.
    pub fn ibis_roll_deg(&self, t_us: f64) -> f64 {
        if self.cfg.ibis_per_frame == 0 {
            return 0.0;
        }
        match self.cfg.ibis {
            // The camera rolling by α_z turns the content by −α_z; the sensor follows it.
            Stabilizer::Compensating { gain } => {
                -gain * self.path.shake(self.path_time_s(t_us)).z.to_degrees()
            }
            Stabilizer::Fixed { roll_deg, .. } => roll_deg,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::header::clip_metadata::ReadoutDirection;
    use crate::synth::motion::MotionPreset;

    #[test]
    fn a_level_still_camera_feels_gravity_on_plus_x_and_has_identity_orientation() {
        let truth = Truth::new(&SynthConfig {
            motion: MotionPreset::Still,
            ..SynthConfig::default()
        });
        let a = truth.accel_mps2(1e6);
        assert!((a[0] - GRAVITY_MPS2).abs() < 1e-12 && a[1].abs() < 1e-12 && a[2].abs() < 1e-12);
        assert!(truth.gyro_dps(1e6).iter().all(|g| *g == 0.0));
        let q = truth.body_quaternion(2e6);
        assert!((q[0].abs() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_body_quaternion_turns_at_the_gyro_rate() {
        // q(t+h) ≈ q(t) ⊗ exp(ω_body·h/2): the file's quaternions follow its gyro.
        let truth = Truth::new(&SynthConfig::default());
        let t = 1.4e6;
        let h = 10.0;
        let q = |t| {
            let [w, x, y, z] = truth.body_quaternion(t);
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
        };
        // The vector part of a near-identity quaternion is sin(θ/2)·axis.
        let dq = q(t - h).inverse() * q(t + h);
        let d = dq.imag() * dq.w.signum() / (h * 1e-6);
        let g = Vector3::from(truth.gyro_dps(t).map(f64::to_radians));
        assert!((d - g).norm() < 1e-6, "{d} vs {g}");
    }

    #[test]
    fn rows_are_read_in_the_configured_direction() {
        let truth = Truth::new(&SynthConfig {
            readout_direction: ReadoutDirection::BottomToTop,
            ..SynthConfig::default()
        });
        assert_eq!(truth.readout_line(5, 359), 0);
        assert_eq!(truth.readout_line(5, 0), 359);
        let last = truth.readout_instant_us(0, 359.0) - truth.frame_start_us(0);
        assert!((last - truth.config().readout_us).abs() < 1e-9);
    }

    #[test]
    fn a_zoom_steps_smoothly_from_its_first_to_its_second_scale() {
        let truth = Truth::new(&SynthConfig {
            frames: 100,
            zoom: Some((1.0, 1.5)),
            ..SynthConfig::default()
        });
        let f0 = truth.lens_at(0).k.fx;
        let f99 = truth.lens_at(99).k.fx;
        assert!((f99 / f0 - 1.5).abs() < 1e-6, "{}", f99 / f0);
        let mid = truth.lens_at(50).k.fx / f0;
        assert!(mid > 1.2 && mid < 1.3, "{mid}");
    }
}
