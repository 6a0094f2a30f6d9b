//! Known camera motion: orientation, angular velocity and position as closed-form
//! functions of time, for synthetic telemetry and rendered ground-truth clips.
//!
//! A path is a smooth part (the intended motion: a pan, a walk's heading) plus a
//! shake (what a stabilizer removes), both as yaw ψ, pitch φ and roll ρ in
//! degrees. In OpenCV camera axes (x right, y down, z forward) the camera-to-world
//! rotation is R = R_y(ψ)·R_x(φ)·R_z(ρ): positive yaw turns right, positive
//! pitch tilts up, positive roll turns the picture clockwise about the optical
//! axis. The world's down is +y. Every quantity (orientation, angular velocity,
//! position, acceleration) is exact at any instant: the angular velocity comes
//! from the angle rates analytically, not by differencing.

use std::f64::consts::PI;
use std::fmt;

use nalgebra::{Rotation3, Vector3};

/// A named kind of camera motion.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "preset", rename_all = "snake_case")]
pub enum MotionPreset {
    /// No motion at all.
    Still,
    /// Hand-held shake (0.5–9 Hz) with a slow pan.
    Handheld,
    /// Walking: step bob and sway, a drifting heading, moving forward.
    Walking,
    /// A fast pan to the right, reaching `rate_dps` within a quarter second, with light shake.
    FastPan {
        /// Final yaw rate, deg/s.
        rate_dps: f64,
    },
    /// Sinusoidal vibration on every axis (a drone or a car mount).
    Vibration {
        /// Frequency, Hz.
        hz: f64,
        /// Amplitude on yaw and pitch (roll gets half), deg.
        amplitude_deg: f64,
    },
    /// A constant angular velocity in camera axes (x right, y down, z forward), deg/s.
    ConstantRate {
        /// Rate about each camera axis, deg/s.
        rate_dps: [f64; 3],
    },
}

/// Why a preset name is not understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown motion preset {0:?}: use still, handheld, walking, fast-pan[:DPS], vibration[:HZ[:DEG]] or rate:X,Y,Z (deg/s about camera x right, y down, z forward)"
)]
pub struct UnknownPreset(pub String);

impl MotionPreset {
    /// Parses `still`, `handheld`, `walking`, `fast-pan[:DPS]`, `vibration[:HZ[:DEG]]`
    /// or `rate:X,Y,Z`.
    pub fn parse(s: &str) -> Result<Self, UnknownPreset> {
        let err = || UnknownPreset(s.to_string());
        let mut parts = s.split(':');
        let name = parts.next().unwrap_or_default();
        let nums: Vec<&str> = parts.collect();
        let num = |i: usize, default: f64| -> Result<f64, UnknownPreset> {
            match nums.get(i) {
                None => Ok(default),
                Some(t) => t
                    .trim_end_matches("Hz")
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(err),
            }
        };
        let preset = match name {
            "still" if nums.is_empty() => MotionPreset::Still,
            "handheld" if nums.is_empty() => MotionPreset::Handheld,
            "walking" if nums.is_empty() => MotionPreset::Walking,
            "fast-pan" if nums.len() <= 1 => MotionPreset::FastPan {
                rate_dps: num(0, 120.0)?,
            },
            "vibration" if nums.len() <= 2 => MotionPreset::Vibration {
                hz: num(0, 30.0)?,
                amplitude_deg: num(1, 0.15)?,
            },
            "rate" if nums.len() == 1 => {
                let v: Vec<f64> = nums[0]
                    .split(',')
                    .map(|t| t.parse::<f64>().ok().filter(|v| v.is_finite()))
                    .collect::<Option<_>>()
                    .ok_or_else(err)?;
                let rate_dps: [f64; 3] = v.try_into().map_err(|_| err())?;
                MotionPreset::ConstantRate { rate_dps }
            }
            _ => return Err(err()),
        };
        match preset {
            MotionPreset::Vibration { hz, .. } if hz <= 0.0 => Err(err()),
            p => Ok(p),
        }
    }
}

impl fmt::Display for MotionPreset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MotionPreset::Still => write!(f, "still"),
            MotionPreset::Handheld => write!(f, "handheld"),
            MotionPreset::Walking => write!(f, "walking"),
            MotionPreset::FastPan { rate_dps } => write!(f, "fast-pan:{rate_dps}"),
            MotionPreset::Vibration { hz, amplitude_deg } => {
                write!(f, "vibration:{hz}:{amplitude_deg}")
            }
            MotionPreset::ConstantRate { rate_dps: r } => {
                write!(f, "rate:{},{},{}", r[0], r[1], r[2])
            }
        }
    }
}

/// One sinusoid of an angle: amplitude (deg), frequency (Hz), phase (rad).
type Wave = (f64, f64, f64);

/// An angle as a function of time: sinusoids plus a closed-form trend.
#[derive(Debug, Clone, Default, PartialEq)]
struct Angle {
    waves: Vec<Wave>,
    /// Constant rate, deg/s.
    rate: f64,
    /// A ramp to `ramp_rate` deg/s with time constant `ramp_tau` s: v·(t − τ·tanh(t/τ)).
    ramp_rate: f64,
    ramp_tau: f64,
}

impl Angle {
    fn waves(waves: &[Wave]) -> Self {
        Self {
            waves: waves.to_vec(),
            ..Self::default()
        }
    }

    /// (value deg, rate deg/s) at `t` seconds.
    fn at(&self, t: f64) -> (f64, f64) {
        let mut value = self.rate * t;
        let mut rate = self.rate;
        for &(a, hz, phase) in &self.waves {
            let w = 2.0 * PI * hz;
            value += a * (w * t + phase).sin();
            rate += a * w * (w * t + phase).cos();
        }
        if self.ramp_tau > 0.0 {
            let x = t / self.ramp_tau;
            value += self.ramp_rate * (t - self.ramp_tau * x.tanh());
            rate += self.ramp_rate * x.tanh().powi(2);
        }
        (value, rate)
    }
}

/// Yaw, pitch, roll of one part of a path.
#[derive(Debug, Clone, Default, PartialEq)]
struct Angles([Angle; 3]);

impl Angles {
    /// ([ψ, φ, ρ] deg, their rates deg/s).
    fn at(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let v = self.0.each_ref().map(|a| a.at(t));
        (v.map(|x| x.0), v.map(|x| x.1))
    }
}

/// A translation component: sinusoids per world axis (m, Hz, rad) plus a velocity (m/s).
#[derive(Debug, Clone, Default, PartialEq)]
struct Translation {
    waves: [Vec<Wave>; 3],
    velocity: [f64; 3],
}

/// A camera path: exact orientation, angular velocity, position and acceleration.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraPath {
    preset: MotionPreset,
    smooth: Angles,
    shake: Angles,
    translation: Translation,
    translation_scale: f64,
}

/// R = R_y(ψ)·R_x(φ)·R_z(ρ) of angles in degrees.
fn rotation_of(angles: [f64; 3]) -> Rotation3<f64> {
    let [yaw, pitch, roll] = angles.map(f64::to_radians);
    Rotation3::from_axis_angle(&Vector3::y_axis(), yaw)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), pitch)
        * Rotation3::from_axis_angle(&Vector3::z_axis(), roll)
}

/// Angular velocity in camera axes (rad/s) of R_y(ψ)·R_x(φ)·R_z(ρ) with rates in deg/s.
fn body_rate_of(angles: [f64; 3], rates: [f64; 3]) -> Vector3<f64> {
    let [_, pitch, roll] = angles.map(f64::to_radians);
    let [dyaw, dpitch, droll] = rates.map(f64::to_radians);
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), roll);
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), pitch);
    rz.inverse() * (rx.inverse() * Vector3::new(0.0, dyaw, 0.0))
        + rz.inverse() * Vector3::new(dpitch, 0.0, 0.0)
        + Vector3::new(0.0, 0.0, droll)
}

impl CameraPath {
    /// The path of a preset. `translation_scale` multiplies the preset's own
    /// translation (0 for a camera that only turns).
    pub fn new(preset: MotionPreset, translation_scale: f64) -> Self {
        let mut smooth = Angles::default();
        let mut shake = Angles::default();
        let mut translation = Translation::default();
        match preset {
            MotionPreset::Still => {}
            MotionPreset::Handheld => {
                shake = Angles([
                    Angle::waves(&[(0.55, 1.1, 0.5), (0.09, 5.3, 1.7), (0.022, 8.3, 0.3)]),
                    Angle::waves(&[(0.7, 1.3, 0.0), (0.12, 4.7, 1.0), (0.025, 9.1, 2.0)]),
                    Angle::waves(&[(0.5, 0.9, 1.1), (0.06, 3.9, 2.2), (0.012, 7.7, 0.9)]),
                ]);
                smooth.0[0] = Angle::waves(&[(6.0, 0.05, 0.0)]);
                translation.waves = [
                    vec![(0.004, 0.8, 0.2)],
                    vec![(0.003, 1.2, 1.0)],
                    vec![(0.005, 0.5, 2.0)],
                ];
            }
            MotionPreset::Walking => {
                shake = Angles([
                    Angle::waves(&[(0.8, 0.9, 0.0), (0.15, 2.7, 0.4)]),
                    Angle::waves(&[(1.2, 1.8, 0.3), (0.25, 3.6, 1.2)]),
                    Angle::waves(&[(1.5, 0.9, 1.4), (0.2, 2.7, 0.1)]),
                ]);
                smooth.0[0].rate = 3.0;
                translation.waves = [
                    vec![(0.02, 0.9, 0.0)],
                    vec![(0.025, 1.8, 0.3)],
                    vec![(0.008, 1.8, 1.9)],
                ];
                translation.velocity = [0.0, 0.0, 1.3];
            }
            MotionPreset::FastPan { rate_dps } => {
                smooth.0[0] = Angle {
                    ramp_rate: rate_dps,
                    ramp_tau: 0.25,
                    ..Angle::default()
                };
                shake = Angles([
                    Angle::waves(&[(0.08, 6.1, 0.3)]),
                    Angle::waves(&[(0.12, 4.3, 1.1)]),
                    Angle::waves(&[(0.05, 3.1, 2.0)]),
                ]);
            }
            MotionPreset::Vibration { hz, amplitude_deg } => {
                shake = Angles([
                    Angle::waves(&[(amplitude_deg, hz, 0.0)]),
                    Angle::waves(&[(amplitude_deg, hz * 1.07, 1.3)]),
                    Angle::waves(&[(amplitude_deg / 2.0, hz * 0.93, 2.1)]),
                ]);
            }
            MotionPreset::ConstantRate { .. } => {}
        }
        Self {
            preset,
            smooth,
            shake,
            translation,
            translation_scale,
        }
    }

    /// The preset the path was made from.
    pub fn preset(&self) -> MotionPreset {
        self.preset
    }

    /// Camera-to-world rotation at `t` seconds (OpenCV camera axes).
    pub fn rotation(&self, t: f64) -> Rotation3<f64> {
        if let MotionPreset::ConstantRate { rate_dps } = self.preset {
            let w = Vector3::from(rate_dps.map(f64::to_radians));
            return Rotation3::from_scaled_axis(w * t);
        }
        let (a, _) = self.smooth.at(t);
        let (b, _) = self.shake.at(t);
        rotation_of([a[0] + b[0], a[1] + b[1], a[2] + b[2]])
    }

    /// The smooth part alone (what a stabilizer keeps), camera to world.
    pub fn smooth_rotation(&self, t: f64) -> Rotation3<f64> {
        if let MotionPreset::ConstantRate { .. } = self.preset {
            return self.rotation(t);
        }
        rotation_of(self.smooth.at(t).0)
    }

    /// Angular velocity at `t` in camera axes, rad/s (the body rate: Ṙ = R·[ω]×).
    pub fn angular_velocity(&self, t: f64) -> Vector3<f64> {
        if let MotionPreset::ConstantRate { rate_dps } = self.preset {
            return Vector3::from(rate_dps.map(f64::to_radians));
        }
        let (a, da) = self.smooth.at(t);
        let (b, db) = self.shake.at(t);
        body_rate_of(
            [a[0] + b[0], a[1] + b[1], a[2] + b[2]],
            [da[0] + db[0], da[1] + db[1], da[2] + db[2]],
        )
    }

    /// The shake at `t`: the rotation vector (camera axes, rad) of R_smooth⁻¹·R.
    pub fn shake(&self, t: f64) -> Vector3<f64> {
        (self.smooth_rotation(t).inverse() * self.rotation(t)).scaled_axis()
    }

    /// Camera position in the world at `t`, m.
    pub fn position(&self, t: f64) -> Vector3<f64> {
        let tr = &self.translation;
        let p: [f64; 3] = std::array::from_fn(|i| {
            tr.velocity[i] * t
                + tr.waves[i]
                    .iter()
                    .map(|&(a, hz, ph)| a * (2.0 * PI * hz * t + ph).sin())
                    .sum::<f64>()
        });
        Vector3::from(p) * self.translation_scale
    }

    /// Camera acceleration in the world at `t`, m/s².
    pub fn acceleration(&self, t: f64) -> Vector3<f64> {
        let tr = &self.translation;
        let a: [f64; 3] = std::array::from_fn(|i| {
            tr.waves[i]
                .iter()
                .map(|&(a, hz, ph)| {
                    let w = 2.0 * PI * hz;
                    -a * w * w * (w * t + ph).sin()
                })
                .sum::<f64>()
        });
        Vector3::from(a) * self.translation_scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn presets() -> Vec<MotionPreset> {
        [
            "still",
            "handheld",
            "walking",
            "fast-pan:90",
            "vibration:45:0.2",
            "rate:1,-20,3",
        ]
        .iter()
        .map(|s| MotionPreset::parse(s).unwrap())
        .collect()
    }

    #[test]
    fn presets_parse_and_print_back() {
        for p in presets() {
            assert_eq!(MotionPreset::parse(&p.to_string()), Ok(p));
        }
        assert_eq!(
            MotionPreset::parse("vibration:60"),
            Ok(MotionPreset::Vibration {
                hz: 60.0,
                amplitude_deg: 0.15
            })
        );
        for bad in [
            "",
            "shaky",
            "still:3",
            "vibration:0",
            "rate:1,2",
            "fast-pan:x",
        ] {
            assert!(MotionPreset::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn angular_velocity_is_the_derivative_of_the_rotation() {
        // R(t+h) ≈ R(t)·exp([ω]× h): compare ω with a central difference.
        for p in presets() {
            let path = CameraPath::new(p, 1.0);
            for &t in &[0.0, 0.37, 1.91, 4.2] {
                let h = 1e-5;
                // The skew part of a near-identity rotation is sin θ·axis: no acos, no cancellation.
                let m = (path.rotation(t - h).inverse() * path.rotation(t + h)).into_inner();
                let d = Vector3::new(
                    m[(2, 1)] - m[(1, 2)],
                    m[(0, 2)] - m[(2, 0)],
                    m[(1, 0)] - m[(0, 1)],
                ) / (4.0 * h);
                let w = path.angular_velocity(t);
                assert!(
                    (d - w).norm() < 1e-6 * (1.0 + w.norm()),
                    "{p} at {t}: {d} vs {w}"
                );
            }
        }
    }

    #[test]
    fn acceleration_is_the_second_derivative_of_the_position() {
        let path = CameraPath::new(MotionPreset::Walking, 1.0);
        for &t in &[0.1, 0.8, 2.3] {
            let h = 1e-3;
            let d =
                (path.position(t + h) - 2.0 * path.position(t) + path.position(t - h)) / (h * h);
            assert!(
                (d - path.acceleration(t)).norm() < 1e-4,
                "{d} vs {}",
                path.acceleration(t)
            );
        }
        assert_eq!(
            CameraPath::new(MotionPreset::Walking, 0.0)
                .position(1.0)
                .norm(),
            0.0
        );
    }

    #[test]
    fn positive_yaw_turns_right_and_positive_pitch_tilts_up() {
        let forward = Vector3::z();
        let right = rotation_of([10.0, 0.0, 0.0]) * forward;
        assert!(right.x > 0.0);
        let up = rotation_of([0.0, 10.0, 0.0]) * forward;
        assert!(up.y < 0.0, "world down is +y");
    }

    #[test]
    fn a_constant_rate_path_turns_at_that_rate() {
        let path = CameraPath::new(MotionPreset::parse("rate:0,30,0").unwrap(), 0.0);
        let angle = path.rotation(2.0).angle().to_degrees();
        assert!((angle - 60.0).abs() < 1e-9);
        assert!(path.shake(1.0).norm() < 1e-12);
    }

    #[test]
    fn the_shake_is_small_and_the_smooth_part_carries_the_pan() {
        let path = CameraPath::new(MotionPreset::FastPan { rate_dps: 100.0 }, 0.0);
        assert!(path.shake(2.0).norm().to_degrees() < 0.3);
        // ψ(1 s) = v·(t − τ·tanh(t/τ)) with τ = 0.25 s.
        let turned = path.smooth_rotation(1.0).angle().to_degrees();
        let expected = 100.0 * (1.0 - 0.25 * 4.0f64.tanh());
        assert!((turned - expected).abs() < 1e-9, "{turned} vs {expected}");
    }
}
