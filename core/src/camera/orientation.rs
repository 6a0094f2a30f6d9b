//! The camera's orientation over time, in the lens's (OpenCV) camera axes:
//! from the fused quaternions (the spec's `quats_rotation` applied by
//! conjugation), or from the raw gyro integrated under an IMU mapping (the
//! spec's `imu_rotation` applied after it).

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

use crate::camera::axes::{AxisMapping, GRAVITY_MPS2, camera_from_body};
use crate::camera::gyro::{GyroPath, raw_gyro};
use crate::clip::Clip;
use crate::schema::Quaternion as ProtoQuaternion;

/// Where the camera's orientation comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OrientationSource {
    /// The fused quaternions the camera recorded.
    Quaternions,
    /// The raw gyro, integrated.
    Gyro,
}

impl OrientationSource {
    /// The name used on the command line and in the app.
    pub fn name(self) -> &'static str {
        match self {
            OrientationSource::Quaternions => "quaternions",
            OrientationSource::Gyro => "gyro",
        }
    }
}

/// Why a clip has no orientation from the chosen source.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OrientationError {
    /// Fewer than two usable quaternion samples.
    #[error(
        "the clip has fewer than two usable quaternion samples (frame.quaternions[]); try the gyro"
    )]
    NoQuaternions,
    /// Fewer than two usable gyro samples.
    #[error("the clip has fewer than two usable gyro samples (frame.imu[].gyroscope_*)")]
    NoGyro,
}

/// The body frame's axes in camera axes and back (the map is its own inverse;
/// see [`crate::camera::axes`]).
fn body_axes() -> Matrix3<f64> {
    Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// A body-frame rotation re-expressed in camera axes.
fn camera_rotation(body: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let c = body_axes();
    let m = c * body.to_rotation_matrix().matrix() * c;
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// A unit quaternion from the schema's, `None` unless finite and non-zero.
fn unit(q: &ProtoQuaternion) -> Option<UnitQuaternion<f64>> {
    unit_wxyz([q.w, q.x, q.y, q.z])
}

/// A unit quaternion from (w, x, y, z), `None` unless finite and non-zero.
fn unit_wxyz(wxyz: [f32; 4]) -> Option<UnitQuaternion<f64>> {
    let [w, x, y, z] = wxyz.map(f64::from);
    let q = Quaternion::new(w, x, y, z);
    (q.coords.iter().all(|c| c.is_finite()) && q.norm() > 1e-6)
        .then(|| UnitQuaternion::new_normalize(q))
}

/// The camera-to-world rotation of a clip's camera at any time.
#[derive(Debug, Clone)]
pub enum CameraTrack {
    /// Time-ordered quaternion samples (µs, camera-to-world in camera axes),
    /// slerped between, held at the ends.
    Quaternions(Vec<(f64, UnitQuaternion<f64>)>),
    /// The integrated gyro, held at the ends of its span; `rotation` is the
    /// header's `imu_rotation` in camera axes (identity when absent).
    Gyro {
        /// The integrated path.
        path: GyroPath,
        /// The rigid rotation applied after the axis mapping.
        rotation: UnitQuaternion<f64>,
    },
}

impl CameraTrack {
    /// The track of `clip` from `source`; the gyro is read under `mapping`,
    /// `bias_dps` (raw axes) taken off its samples and its rates multiplied by
    /// `gyro_scale` (1: as recorded).
    pub fn from_clip(
        clip: &Clip,
        source: OrientationSource,
        mapping: AxisMapping,
        (gyro_scale, bias_dps): (f64, [f64; 3]),
    ) -> Result<Self, OrientationError> {
        let camera = clip.header().and_then(|h| h.camera.as_ref());
        match source {
            OrientationSource::Quaternions => {
                let rotation = camera
                    .and_then(|c| c.quats_rotation.as_ref())
                    .and_then(unit);
                let q = &clip.streams.quaternions;
                let mut samples: Vec<(f64, UnitQuaternion<f64>)> = q
                    .time_us
                    .iter()
                    .zip(&q.values)
                    .filter(|(t, _)| t.is_finite())
                    .filter_map(|(&t, v)| {
                        let body = unit_wxyz(*v)?;
                        let body = match rotation {
                            Some(r) => r * body * r.inverse(),
                            None => body,
                        };
                        Some((t, camera_rotation(&body)))
                    })
                    .collect();
                samples.sort_by(|a, b| a.0.total_cmp(&b.0));
                samples.dedup_by(|b, a| b.0 <= a.0);
                // One hemisphere, so that neighbours slerp the short way.
                for i in 1..samples.len() {
                    if samples[i].1.coords.dot(&samples[i - 1].1.coords) < 0.0 {
                        samples[i].1 = UnitQuaternion::new_unchecked(-samples[i].1.into_inner());
                    }
                }
                if samples.len() < 2 {
                    return Err(OrientationError::NoQuaternions);
                }
                Ok(CameraTrack::Quaternions(samples))
            }
            OrientationSource::Gyro => {
                let path = GyroPath::integrate(raw_gyro(clip).into_iter().map(|(t, r)| {
                    let r = std::array::from_fn(|k| r[k] - bias_dps[k]);
                    (t, mapping.apply(r).map(|v| v * gyro_scale))
                }))
                .ok_or(OrientationError::NoGyro)?;
                let rotation = camera
                    .and_then(|c| c.imu_rotation.as_ref())
                    .and_then(unit)
                    .map_or_else(UnitQuaternion::identity, |r| camera_rotation(&r));
                Ok(CameraTrack::Gyro { path, rotation })
            }
        }
    }

    /// The world's up direction (in the track's world axes): the
    /// accelerometer's reading (its specific force points up, away from
    /// gravity) turned into the world by the track at each sample and averaged,
    /// so that thrust and hand motion average out. `None` without an
    /// accelerometer reading gravity's size within a fifth on average.
    pub fn world_up(&self, clip: &Clip, mapping: AxisMapping) -> Option<Vector3<f64>> {
        let mounting = clip
            .header()
            .and_then(|h| h.camera.as_ref())
            .and_then(|c| c.imu_rotation.as_ref())
            .and_then(unit)
            .map_or_else(UnitQuaternion::identity, |r| camera_rotation(&r));
        let imu = &clip.streams.imu;
        let (mut sum, mut size, mut n) = (Vector3::zeros(), 0.0, 0usize);
        for (&t, v) in imu.time_us.iter().zip(&imu.values) {
            let a = v.accel_mps2.map(f64::from);
            if !(t.is_finite() && a.iter().all(|x| x.is_finite())) {
                continue;
            }
            let camera = mounting * Vector3::from(camera_from_body(mapping.apply(a)));
            sum += self.at(t) * camera;
            size += camera.norm();
            n += 1;
        }
        let mean_size = size / n.max(1) as f64;
        let up = sum / n.max(1) as f64;
        (n > 0 && (mean_size / GRAVITY_MPS2 - 1.0).abs() < 0.2 && up.norm() > 0.5 * GRAVITY_MPS2)
            .then(|| up.normalize())
    }

    /// The first and last time covered, µs.
    pub fn span_us(&self) -> (f64, f64) {
        match self {
            CameraTrack::Quaternions(s) => (s[0].0, s[s.len() - 1].0),
            CameraTrack::Gyro { path, .. } => path.span_us(),
        }
    }

    /// The camera-to-world rotation at `t_us`, held at the ends of the span.
    pub fn at(&self, t_us: f64) -> UnitQuaternion<f64> {
        let (first, last) = self.span_us();
        let t = if t_us.is_nan() {
            first
        } else {
            t_us.clamp(first, last)
        };
        match self {
            CameraTrack::Quaternions(s) => {
                let i = s.partition_point(|x| x.0 <= t).clamp(1, s.len() - 1);
                let ((t0, a), (t1, b)) = (s[i - 1], s[i]);
                let f = if t1 > t0 {
                    ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                a.try_slerp(&b, f, 1e-12).unwrap_or(a)
            }
            CameraTrack::Gyro { path, rotation } => {
                // The mounting's rotation turns the IMU's frame into the body's:
                // a body orientation is R·G·R⁻¹.
                let g = path.orientation(t).unwrap_or_else(UnitQuaternion::identity);
                rotation * g * rotation.inverse()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::axes::declared_mapping;
    use crate::synth::{SynthConfig, synthesize_clip};
    use nalgebra::Vector3;

    fn clip() -> Clip {
        let config = SynthConfig {
            frames: 20,
            imu_noise: false,
            ..SynthConfig::default()
        };
        synthesize_clip(&config).unwrap()
    }

    #[test]
    fn the_quaternions_and_the_integrated_gyro_turn_alike() {
        let clip = clip();
        let mapping = declared_mapping(&clip);
        let q = CameraTrack::from_clip(
            &clip,
            OrientationSource::Quaternions,
            mapping,
            (1.0, [0.0; 3]),
        )
        .unwrap();
        let g = CameraTrack::from_clip(&clip, OrientationSource::Gyro, mapping, (1.0, [0.0; 3]))
            .unwrap();
        let (first, last) = g.span_us();
        let t0 = first + 10_000.0;
        let mut turned = 0.0f64;
        for k in 1..20 {
            let t = t0 + (last - first - 20_000.0) * f64::from(k) / 20.0;
            let dq = q.at(t0).inverse() * q.at(t);
            let dg = g.at(t0).inverse() * g.at(t);
            turned = turned.max(dq.angle());
            let error = (dq.inverse() * dg).angle();
            assert!(error < 2e-4, "at {t}: {error} rad apart");
        }
        assert!(turned > 0.01, "the camera turned ({turned} rad)");
    }

    #[test]
    fn a_mounting_rotation_is_a_change_of_axes() {
        // A rotation R about any axis makes the same turn about R's image of the axis.
        let r = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 0.9));
        let body = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, 0.25));
        let turned = r * body * r.inverse();
        assert!((turned.angle() - 0.25f64).abs() < 1e-12);
        let axis = turned.axis().unwrap().into_inner();
        let expected = r * Vector3::z();
        assert!((axis - expected).norm() < 1e-12);
        // Body Z is camera −z: the same turn in camera axes.
        let c = camera_rotation(&body);
        assert!((c.scaled_axis() - Vector3::new(0.0, 0.0, -0.25)).norm() < 1e-12);
    }

    #[test]
    fn a_clip_without_samples_says_which_are_missing() {
        let mut clip = clip();
        clip.streams.quaternions = Default::default();
        let m = declared_mapping(&clip);
        assert_eq!(
            CameraTrack::from_clip(&clip, OrientationSource::Quaternions, m, (1.0, [0.0; 3]))
                .unwrap_err(),
            OrientationError::NoQuaternions
        );
    }
}
