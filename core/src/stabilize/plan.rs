//! What stabilizing a frame takes, line by line: for each line along the
//! readout (rows, or columns for a sideways readout) the rotation from the
//! virtual camera's ray to the real camera's at the time that line was
//! exposed, and the OIS/IBIS shift and roll applied then. An output pixel's
//! ray goes through the line's rotation, the lens, then the stabilizers; the
//! line it lands on fixes the time, so the lookup is repeated from there
//! (three rounds settle it to far under a thousandth of a line).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

use crate::camera::axes::AxisMapping;
use crate::camera::axes::declared_mapping;
use crate::camera::error::CameraError;
use crate::camera::orientation::{CameraTrack, OrientationError, OrientationSource};
use crate::camera::rows::frame_lens;
use crate::camera::stabilizers::{Gain, Stabilization};
use crate::camera::timing::readout_fraction;
use crate::camera::timing::{ReadoutOrder, exposure_us};
use crate::clip::Clip;
use crate::lens::undistort::output_intrinsics;
use crate::lens::{Intrinsics, Lens};
use crate::schema::header::clip_metadata::ReadoutDirection;

use super::smooth::{Smoothing, virtual_path};

/// Rounds of the line lookup (each puts the time at the line found by the last).
pub const LINE_ROUNDS: usize = 3;

/// A readout that replaces the declared one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readout {
    /// The direction lines are read in (`None`: as declared).
    pub direction: Option<ReadoutDirection>,
    /// First to last line, µs (`None`: as each frame declares).
    pub readout_us: Option<f64>,
}

/// How to stabilize: where the orientation comes from, how the virtual camera
/// follows, and how the telemetry is read (declared, or corrected: an offset,
/// a mapping, a readout, stabilizer gains, such as `verify` estimates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilizeSettings {
    /// The orientation's source.
    pub source: OrientationSource,
    /// The virtual camera's path.
    pub smoothing: Smoothing,
    /// The frame (0-based) a locked camera holds, and the smoother's start.
    pub reference_frame: usize,
    /// How late the orientation's clock is, ms: a row exposed at t is turned
    /// by the orientation recorded at t + offset.
    pub offset_ms: f64,
    /// The IMU mapping the gyro is read under (`None`: as declared).
    pub mapping: Option<AxisMapping>,
    /// The factor on the gyro's rates (1: as recorded; 57.3 for a gyro
    /// written in rad/s); the quaternions are taken as they are.
    pub gyro_scale: f64,
    /// The gyro's constant bias taken off its samples, °/s per raw axis
    /// (integrated, an uncorrected 1 °/s turns a locked view 9° in 9 s).
    pub gyro_bias_dps: [f64; 3],
    /// Whether the virtual camera's roll is held level with the world's up
    /// as the accelerometer's gravity shows it (a horizon lock).
    pub horizon: bool,
    /// The readout (`None`: as each frame declares).
    pub readout: Option<Readout>,
    /// OIS and IBIS compensation and how their records are read (`None`: off).
    pub stabilizers: Option<(Gain, Gain)>,
    /// The output's field-of-view scale (> 1 shows more, < 1 crops).
    pub fov_scale: f64,
}

impl Default for StabilizeSettings {
    fn default() -> Self {
        Self {
            source: OrientationSource::Quaternions,
            smoothing: Smoothing::Locked,
            reference_frame: 0,
            offset_ms: 0.0,
            mapping: None,
            gyro_scale: 1.0,
            gyro_bias_dps: [0.0; 3],
            horizon: false,
            readout: None,
            stabilizers: Some((Gain::RECORDED, Gain::RECORDED)),
            fov_scale: 1.0,
        }
    }
}

/// `q` (camera-to-world, OpenCV camera axes: y down) turned about its own
/// optical axis so that the picture's up lies in the plane of the optical
/// axis and the world's `up`; looking straight up or down, as it is.
pub fn level(q: &UnitQuaternion<f64>, up: &Vector3<f64>) -> UnitQuaternion<f64> {
    let forward = q * Vector3::z();
    let wanted = up - forward * up.dot(&forward);
    if wanted.norm() < 1e-3 {
        return *q;
    }
    let current = q * -Vector3::y();
    let angle = current
        .cross(&wanted)
        .dot(&forward)
        .atan2(current.dot(&wanted));
    UnitQuaternion::from_scaled_axis(forward * angle) * q
}

/// Why a clip, or one of its frames, cannot be stabilized.
#[derive(Debug, thiserror::Error)]
pub enum StabilizeError {
    /// No orientation from the chosen source.
    #[error(transparent)]
    Orientation(#[from] OrientationError),
    /// The frame's timing or lens is unusable.
    #[error(transparent)]
    Frame(#[from] CameraError),
    /// A horizon lock was asked of a clip whose accelerometer shows no gravity.
    #[error(
        "the horizon cannot be held: the accelerometer does not read gravity (none recorded, or it reads no steady 9.8 m/s²)"
    )]
    NoGravity,
    /// The frame has no usable timestamps.
    #[error("frame {0}: no usable start/end timestamps")]
    NoTiming(usize),
    /// The picture is not the size the plan was made for.
    #[error("the picture is {got:?} px, the plan was made for {planned:?} px")]
    Size {
        /// The picture's size.
        got: (u32, u32),
        /// The plan's.
        planned: (u32, u32),
    },
}

/// When a frame's lines were exposed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FrameTiming {
    /// The first line's exposure midpoint, µs.
    first_line_us: f64,
    /// First to last line, µs.
    readout_us: f64,
}

impl FrameTiming {
    fn at(&self, fraction: f64) -> f64 {
        self.first_line_us + fraction * self.readout_us
    }
}

/// A clip's stabilization: its camera track, the virtual camera's path, and
/// the stabilizers' record, for pictures of one size.
#[derive(Debug, Clone)]
pub struct Stabilizer {
    track: CameraTrack,
    stabilization: Stabilization,
    settings: StabilizeSettings,
    size: (u32, u32),
    direction: ReadoutDirection,
    timing: Vec<Option<FrameTiming>>,
    virtual_path: Vec<Option<UnitQuaternion<f64>>>,
}

impl Stabilizer {
    /// The stabilization of `clip` for pictures of `size` px under `settings`.
    pub fn new(
        clip: &Clip,
        size: (u32, u32),
        settings: StabilizeSettings,
    ) -> Result<Self, StabilizeError> {
        let mapping = settings.mapping.unwrap_or_else(|| declared_mapping(clip));
        let track = CameraTrack::from_clip(
            clip,
            settings.source,
            mapping,
            (settings.gyro_scale, settings.gyro_bias_dps),
        )?;
        let meta = clip.header().and_then(|h| h.clip.as_ref());
        let declared = meta.map_or(ReadoutDirection::TopToBottom, |m| {
            m.frame_readout_direction()
        });
        let direction = settings
            .readout
            .and_then(|r| r.direction)
            .unwrap_or(declared);
        let timing: Vec<Option<FrameTiming>> = (0..clip.frames.len())
            .map(|n| {
                let f = clip.frame(n)?;
                let (start, end) = (f.start_timestamp_us, f.end_timestamp_us);
                if !(start.is_finite() && end.is_finite()) {
                    return None;
                }
                let exposure = exposure_us(f, meta).map_or(0.0, |(e, _)| e);
                let exposure = if exposure.is_finite() { exposure } else { 0.0 };
                Some(FrameTiming {
                    first_line_us: start - exposure / 2.0,
                    readout_us: settings
                        .readout
                        .and_then(|r| r.readout_us)
                        .unwrap_or(end - start),
                })
            })
            .collect();
        let offset_us = settings.offset_ms * 1e3;
        let centres: Vec<(usize, (f64, UnitQuaternion<f64>))> = timing
            .iter()
            .enumerate()
            .filter_map(|(n, t)| t.map(|t| (n, (t.at(0.5), track.at(t.at(0.5) + offset_us)))))
            .collect();
        let samples: Vec<(f64, UnitQuaternion<f64>)> = centres.iter().map(|c| c.1).collect();
        let reference = centres
            .iter()
            .position(|c| c.0 >= settings.reference_frame)
            .unwrap_or(0);
        let up = if settings.horizon {
            Some(
                track
                    .world_up(clip, mapping)
                    .ok_or(StabilizeError::NoGravity)?,
            )
        } else {
            None
        };
        let mut path = vec![None; timing.len()];
        for ((n, _), q) in centres
            .iter()
            .zip(virtual_path(&samples, settings.smoothing, reference))
        {
            path[*n] = Some(match up {
                Some(up) => level(&q, &up),
                None => q,
            });
        }
        Ok(Self {
            track,
            stabilization: Stabilization::from_clip(clip, size),
            settings,
            size,
            direction,
            timing,
            virtual_path: path,
        })
    }

    /// The settings it was made with.
    pub fn settings(&self) -> &StabilizeSettings {
        &self.settings
    }

    /// The virtual camera's orientation (camera-to-world) for `frame`.
    pub fn virtual_orientation(&self, frame: usize) -> Option<UnitQuaternion<f64>> {
        self.virtual_path.get(frame).copied().flatten()
    }

    /// The plan of `frame` (0-based) of `clip`.
    pub fn plan(&self, clip: &Clip, frame: usize) -> Result<FramePlan, StabilizeError> {
        let timing = self
            .timing
            .get(frame)
            .copied()
            .flatten()
            .ok_or(StabilizeError::NoTiming(frame + 1))?;
        let view = self
            .virtual_orientation(frame)
            .ok_or(StabilizeError::NoTiming(frame + 1))?;
        let lens = frame_lens(clip, frame, self.size)?;
        let meta = clip.frame(frame).ok_or(CameraError::NoFrame(frame + 1))?;
        let along_rows = ReadoutOrder::of(self.direction).vertical;
        let (w, h) = self.size;
        let count = if along_rows { h } else { w }.max(1);
        let offset_us = self.settings.offset_ms * 1e3;
        let lines = (0..count)
            .map(|line| {
                let l = f64::from(line);
                let fraction = readout_fraction(self.direction, [l, l], w, h);
                let t = timing.at(fraction);
                let camera = self.track.at(t + offset_us);
                let rotation = (camera.inverse() * view).to_rotation_matrix().into_inner();
                let (shift_px, roll_deg) = self
                    .settings
                    .stabilizers
                    .and_then(|gains| self.stabilization.applied(meta, t, gains))
                    .unwrap_or(([0.0; 2], 0.0));
                let (sin, cos) = roll_deg.to_radians().sin_cos();
                LineTransform {
                    rotation,
                    shift_px,
                    roll: [cos, sin],
                }
            })
            .collect();
        Ok(FramePlan {
            frame,
            output: output_intrinsics(&lens, self.settings.fov_scale),
            lens,
            size: self.size,
            along_rows,
            lines,
        })
    }
}

/// One line's transform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineTransform {
    /// Virtual camera ray → real camera ray.
    pub rotation: Matrix3<f64>,
    /// The stabilizers' image shift, px (source = output + shift).
    pub shift_px: [f64; 2],
    /// The IBIS roll's cos and sin.
    pub roll: [f64; 2],
}

/// How one frame is stabilized.
#[derive(Debug, Clone)]
pub struct FramePlan {
    /// The frame, 0-based.
    pub frame: usize,
    /// The frame's lens at the pictures' size.
    pub lens: Lens,
    /// The output pinhole camera.
    pub output: Intrinsics,
    /// The pictures' size, px.
    pub size: (u32, u32),
    /// Whether lines are rows (else columns).
    pub along_rows: bool,
    /// One transform per line, in visual order (row or column 0 first).
    pub lines: Vec<LineTransform>,
}

impl FramePlan {
    /// The transform at fractional line `l`, linear between lines, held at the ends.
    pub fn line_at(&self, l: f64) -> LineTransform {
        let last = self.lines.len().saturating_sub(1);
        let l = if l.is_nan() {
            0.0
        } else {
            l.clamp(0.0, last as f64)
        };
        let i = (l.floor() as usize).min(last.saturating_sub(1));
        let (a, b) = (self.lines[i], self.lines[(i + 1).min(last)]);
        let f = l - i as f64;
        let mix = |x: f64, y: f64| x + (y - x) * f;
        LineTransform {
            rotation: a.rotation + (b.rotation - a.rotation) * f,
            shift_px: [
                mix(a.shift_px[0], b.shift_px[0]),
                mix(a.shift_px[1], b.shift_px[1]),
            ],
            roll: [mix(a.roll[0], b.roll[0]), mix(a.roll[1], b.roll[1])],
        }
    }

    /// Where output pixel (u, v) samples the recorded picture, px; `None` when
    /// its ray misses the lens.
    pub fn source_position(&self, u: f64, v: f64) -> Option<[f64; 2]> {
        self.source_position_near(u, v, None)
    }

    /// [`source_position`](Self::source_position) started from `near`, the
    /// source position of a neighbouring output pixel: its line is a far
    /// better first guess than the output's own, so one round fewer brings
    /// the same precision (the remap's mesh, node after node along a row).
    pub fn source_position_near(&self, u: f64, v: f64, near: Option<[f64; 2]>) -> Option<[f64; 2]> {
        let o = &self.output;
        let ray = Vector3::new((u - o.cx) / o.fx, (v - o.cy) / o.fy, 1.0);
        let (cx, cy) = (self.lens.k.cx, self.lens.k.cy);
        // The coordinate the lines are read along.
        let k = usize::from(self.along_rows);
        let (mut line, rounds) = match near {
            Some(p) => (p[k], LINE_ROUNDS - 1),
            None => ([u, v][k], LINE_ROUNDS),
        };
        let mut seen = None;
        for _ in 0..rounds {
            let t = self.line_at(line);
            let r = t.rotation * ray;
            let [px, py] = self.lens.project_px([r.x, r.y, r.z])?;
            let [cos, sin] = t.roll;
            let (dx, dy) = (px - cx, py - cy);
            let s = [
                cos * dx + sin * dy + cx + t.shift_px[0],
                -sin * dx + cos * dy + cy + t.shift_px[1],
            ];
            line = s[k];
            seen = Some(s);
        }
        seen
    }
}

/// The turn that takes a ray of frame `a`'s virtual camera to frame `b`'s.
pub fn virtual_turn(stabilizer: &Stabilizer, a: usize, b: usize) -> Option<UnitQuaternion<f64>> {
    Some(stabilizer.virtual_orientation(b)?.inverse() * stabilizer.virtual_orientation(a)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{SynthConfig, synthesize_clip};

    #[test]
    fn levelling_takes_the_roll_off_and_keeps_the_view_direction() {
        // The world's up is the camera's −y at rest (OpenCV axes, y down).
        let up = -Vector3::y();
        let pan = UnitQuaternion::from_scaled_axis(Vector3::y() * 0.4);
        let tilt = UnitQuaternion::from_scaled_axis(Vector3::x() * -0.2);
        let level_view = pan * tilt;
        for roll_deg in [-25.0f64, -3.0, 0.0, 7.0, 40.0] {
            let rolled =
                level_view * UnitQuaternion::from_scaled_axis(Vector3::z() * roll_deg.to_radians());
            let got = level(&rolled, &up);
            assert!(got.angle_to(&level_view) < 1e-9, "roll {roll_deg}");
            assert!(((got * Vector3::z()) - (rolled * Vector3::z())).norm() < 1e-12);
        }
        let straight_down =
            UnitQuaternion::from_scaled_axis(Vector3::x() * -std::f64::consts::FRAC_PI_2);
        assert_eq!(level(&straight_down, &up), straight_down);
    }

    fn clip(config: &SynthConfig) -> Clip {
        synthesize_clip(config).unwrap()
    }

    #[test]
    fn a_still_camera_without_stabilizers_is_plain_undistortion() {
        let config = SynthConfig {
            frames: 4,
            motion: crate::synth::motion::MotionPreset::Still,
            ois_per_frame: 0,
            ibis_per_frame: 0,
            imu_noise: false,
            ..SynthConfig::default()
        };
        let clip = clip(&config);
        let size = (config.width, config.height);
        let s = Stabilizer::new(&clip, size, StabilizeSettings::default()).unwrap();
        let plan = s.plan(&clip, 2).unwrap();
        let out = output_intrinsics(&plan.lens, 1.0);
        for (u, v) in [(10.0, 20.0), (640.0, 360.0), (1200.0, 700.0)] {
            let expected = crate::lens::undistort::source_position(&plan.lens, &out, u, v).unwrap();
            let got = plan.source_position(u, v).unwrap();
            assert!(
                (got[0] - expected[0]).abs() < 1e-6 && (got[1] - expected[1]).abs() < 1e-6,
                "({u}, {v}): {got:?} vs {expected:?}"
            );
        }
    }

    #[test]
    fn the_line_found_is_the_line_whose_time_was_used() {
        let config = SynthConfig {
            frames: 6,
            imu_noise: false,
            ..SynthConfig::default()
        };
        let clip = clip(&config);
        let size = (config.width, config.height);
        let s = Stabilizer::new(&clip, size, StabilizeSettings::default()).unwrap();
        let plan = s.plan(&clip, 4).unwrap();
        assert_eq!(plan.lines.len(), config.height as usize);
        for (u, v) in [(100.0, 50.0), (640.0, 360.0), (1100.0, 690.0)] {
            let seen = plan.source_position(u, v).unwrap();
            // Mapped once more with the time of the line it landed on: no change.
            let t = plan.line_at(seen[1]);
            let o = &plan.output;
            let r = t.rotation * Vector3::new((u - o.cx) / o.fx, (v - o.cy) / o.fy, 1.0);
            let p = plan.lens.project_px([r.x, r.y, r.z]).unwrap();
            let [cos, sin] = t.roll;
            let (cx, cy) = (plan.lens.k.cx, plan.lens.k.cy);
            let again = -sin * (p[0] - cx) + cos * (p[1] - cy) + cy + t.shift_px[1];
            assert!(
                (again - seen[1]).abs() < 1e-3,
                "({u}, {v}): {again} vs {}",
                seen[1]
            );
        }
    }

    #[test]
    fn a_start_from_the_neighbour_is_as_close_to_the_fixed_point_with_a_round_fewer() {
        // Rolling shutter 4× the default, the camera shaking.
        let base = SynthConfig::default();
        let config = SynthConfig {
            frames: 6,
            readout_us: base.readout_us * 4.0,
            ..base
        };
        let clip = clip(&config);
        let size = (config.width, config.height);
        let s = Stabilizer::new(&clip, size, StabilizeSettings::default()).unwrap();
        let plan = s.plan(&clip, 4).unwrap();
        // The fixed point: rounds until nothing moves.
        let converged = |u: f64, v: f64| {
            let mut p = plan.source_position(u, v);
            for _ in 0..8 {
                p = plan.source_position_near(u, v, p);
            }
            p.unwrap()
        };
        let (mut cold, mut warm) = (0.0f64, 0.0f64);
        for v in (0..size.1).step_by(37) {
            let mut near = None;
            for u in (0..size.0).step_by(4) {
                let (u, v) = (f64::from(u), f64::from(v));
                let truth = converged(u, v);
                let distance = |p: [f64; 2]| (p[0] - truth[0]).hypot(p[1] - truth[1]);
                cold = cold.max(distance(plan.source_position(u, v).unwrap()));
                near = plan.source_position_near(u, v, near);
                warm = warm.max(distance(near.unwrap()));
            }
        }
        // 5.5e-9 px and 2.0e-7 px here: both far under the mesh's 0.01 px.
        assert!(
            cold < 1e-5 && warm < 1e-5,
            "{cold} px, {warm} px from the fixed point"
        );
    }

    #[test]
    fn a_frame_without_timing_is_an_error_naming_it() {
        let config = SynthConfig {
            frames: 3,
            ..SynthConfig::default()
        };
        let clip = clip(&config);
        let s = Stabilizer::new(
            &clip,
            (config.width, config.height),
            StabilizeSettings::default(),
        )
        .unwrap();
        assert!(matches!(s.plan(&clip, 7), Err(StabilizeError::NoTiming(8))));
    }
}
