//! The camera's orientation from its gyro: body-frame rates (deg/s, each the
//! rate at its timestamp) integrated to camera-to-world rotations in the lens's
//! (OpenCV) axes, readable at any time inside the samples' span.
//!
//! Between samples i and i + 1 the rate is taken as linear in time, so the
//! rotation over [tᵢ, t] is exp(ω̄·(t − tᵢ)) with ω̄ the mean rate over that
//! stretch, ωᵢ + (ωᵢ₊₁ − ωᵢ)·(t − tᵢ)/(2Δt). Holding each sample until the next
//! instead would shift the path by half a sample period: a 0.5 ms bias of the
//! time offset at 1 kHz.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::camera::axes::camera_from_body;
use crate::clip::Clip;

/// A gyro's integrated orientation path.
#[derive(Debug, Clone)]
pub struct GyroPath {
    times_us: Vec<f64>,
    /// The mean sample interval, µs: where a time's sample is first looked for.
    mean_step_us: f64,
    rates: Vec<Vector3<f64>>,
    orientations: Vec<UnitQuaternion<f64>>,
    /// The white noise per sample, rad/s (see [`GyroPath::noise_rad_s`]).
    noise_rad_s: f64,
}

impl GyroPath {
    /// Integrates `samples` (time µs, body-frame rate deg/s), skipping any whose
    /// time does not increase or whose rate is not finite; `None` with fewer
    /// than two usable samples.
    pub fn integrate(samples: impl IntoIterator<Item = (f64, [f64; 3])>) -> Option<Self> {
        let mut times_us = Vec::new();
        let mut rates = Vec::new();
        for (t, dps) in samples {
            let increasing = times_us.last().is_none_or(|&last| t > last);
            if t.is_finite() && increasing && dps.iter().all(|v| v.is_finite()) {
                times_us.push(t);
                rates.push(Vector3::from(camera_from_body(dps.map(f64::to_radians))));
            }
        }
        if times_us.len() < 2 {
            return None;
        }
        let mut orientations = Vec::with_capacity(times_us.len());
        orientations.push(UnitQuaternion::identity());
        for i in 1..times_us.len() {
            let dt = (times_us[i] - times_us[i - 1]) * 1e-6;
            let mean = (rates[i - 1] + rates[i]) * 0.5;
            let step = rotation(mean * dt);
            orientations.push(orientations[i - 1] * step);
        }
        let mean_step_us =
            (times_us[times_us.len() - 1] - times_us[0]) / (times_us.len() - 1) as f64;
        let noise_rad_s = white_noise_rad_s(&rates);
        Some(Self {
            times_us,
            mean_step_us,
            rates,
            orientations,
            noise_rad_s,
        })
    }

    /// How many samples are stamped at or before `t_us`: guessed from the
    /// mean interval and walked a few samples to the right place (the fits
    /// ask millions of times), searched by halves when the stamps are uneven.
    fn samples_up_to(&self, t_us: f64) -> usize {
        let times = &self.times_us;
        let guess = ((t_us - times[0]) / self.mean_step_us).floor();
        if !(guess >= 0.0) {
            return times.partition_point(|&s| s <= t_us);
        }
        let mut i = (guess as usize).saturating_add(1).min(times.len());
        for _ in 0..8 {
            if i > 0 && times[i - 1] > t_us {
                i -= 1;
            } else if i < times.len() && times[i] <= t_us {
                i += 1;
            } else {
                return i;
            }
        }
        times.partition_point(|&s| s <= t_us)
    }

    /// The rate at `t_us` (camera axes, rad/s), linear between samples and
    /// held at the ends.
    pub fn rate(&self, t_us: f64) -> Vector3<f64> {
        let i = self.samples_up_to(t_us);
        if i == 0 {
            return self.rates[0];
        }
        if i == self.times_us.len() {
            return self.rates[i - 1];
        }
        let (t0, t1) = (self.times_us[i - 1], self.times_us[i]);
        let f = (t_us - t0) / (t1 - t0);
        self.rates[i - 1] + (self.rates[i] - self.rates[i - 1]) * f
    }

    /// The gyro's own white noise, rad/s per sample: the median over the
    /// three axes of each one's spectral floor ([`crate::camera::noise`]), so
    /// that motion and vibration, which the pictures see, are not counted.
    pub fn noise_rad_s(&self) -> f64 {
        self.noise_rad_s
    }

    /// The time span covered, µs.
    pub fn span_us(&self) -> (f64, f64) {
        (self.times_us[0], self.times_us[self.times_us.len() - 1])
    }

    /// The camera-to-world rotation at `t_us` (the first sample's orientation is
    /// the identity), or `None` outside the samples' span.
    pub fn orientation(&self, t_us: f64) -> Option<UnitQuaternion<f64>> {
        let (first, last) = self.span_us();
        if !(t_us >= first && t_us <= last) {
            return None;
        }
        let i = self.samples_up_to(t_us).saturating_sub(1);
        let i = i.min(self.times_us.len() - 2);
        let dt = (self.times_us[i + 1] - self.times_us[i]) * 1e-6;
        let into = (t_us - self.times_us[i]) * 1e-6;
        let mean = self.rates[i] + (self.rates[i + 1] - self.rates[i]) * (into / (2.0 * dt));
        Some(self.orientations[i] * rotation(mean * into))
    }
}

/// The median over the axes of the white noise of `rates`; on fewer samples
/// than a spectrum takes, the second differences' (dᵢ = ωᵢ − (ωᵢ₋₁ + ωᵢ₊₁)/2,
/// of variance 1.5σ² for white noise; robust, by the median absolute value).
fn white_noise_rad_s(rates: &[Vector3<f64>]) -> f64 {
    let values: Vec<[f64; 3]> = rates.iter().map(|r| [r.x, r.y, r.z]).collect();
    let mut per_axis = crate::camera::noise::white_noise(&values).unwrap_or_else(|| {
        std::array::from_fn(|k| {
            let mut d: Vec<f64> = values
                .windows(3)
                .map(|w| (w[1][k] - 0.5 * (w[0][k] + w[2][k])).abs())
                .collect();
            d.sort_by(f64::total_cmp);
            d.get(d.len() / 2)
                .map_or(0.0, |m| m * 1.4826 / 1.5f64.sqrt())
        })
    });
    per_axis.sort_by(f64::total_cmp);
    per_axis[1]
}

/// The rotation by the vector `v` (axis × angle, rad). A gyro turns the camera
/// by well under a tenth of a radian between samples, where the half-angle's
/// cosine and sin(x)/x series to x⁶ are exact to 10⁻¹⁵; they spare the square
/// root and the trigonometry that the fits would otherwise pay millions of
/// times. Larger turns take the closed form.
fn rotation(v: Vector3<f64>) -> UnitQuaternion<f64> {
    let half = v * 0.5;
    let h2 = half.norm_squared();
    if h2 > 0.0025 {
        return UnitQuaternion::from_scaled_axis(v);
    }
    let cos = 1.0 - h2 / 2.0 * (1.0 - h2 / 12.0 * (1.0 - h2 / 30.0));
    let sinc = 1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0));
    UnitQuaternion::new_unchecked(Quaternion::from_parts(cos, half * sinc))
}

/// The clip's gyro samples (time µs, raw deg/s), in time order as stored.
pub fn raw_gyro(clip: &Clip) -> Vec<(f64, [f64; 3])> {
    let imu = &clip.streams.imu;
    imu.time_us
        .iter()
        .zip(&imu.values)
        .map(|(&t, v)| (t, v.gyro_dps.map(f64::from)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::SynthConfig;
    use crate::synth::truth::Truth;

    #[test]
    fn the_small_angle_rotation_is_the_closed_form() {
        for (angle, axis) in [
            (0.0, [1.0, 0.0, 0.0]),
            (1e-7, [0.0, 1.0, 0.0]),
            (0.01, [0.3, -0.5, 0.8]),
            (0.0999, [-0.7, 0.1, 0.2]),
            (0.1001, [0.2, 0.9, -0.4]),
            (1.5, [0.0, 0.0, -1.0]),
        ] {
            let v = Vector3::from(axis).normalize() * angle;
            let expected = UnitQuaternion::from_scaled_axis(v);
            let got = rotation(v);
            assert!((expected.inverse() * got).angle() < 1e-14, "{angle}");
            assert!((got.into_inner().norm() - 1.0).abs() < 1e-14, "{angle}");
        }
    }

    #[test]
    fn the_integrated_gyro_turns_as_the_true_camera_does() {
        let config = SynthConfig {
            frames: 30,
            imu_noise: false,
            ..SynthConfig::default()
        };
        let truth = Truth::new(&config);
        let t0 = truth.frame_start_us(0);
        let samples = (0..1000).map(|i| {
            let t = t0 + f64::from(i) * 1000.0;
            (t, truth.gyro_dps(t))
        });
        let path = GyroPath::integrate(samples).expect("a path");
        let start = truth.camera_to_world(t0);
        let mut turned = 0.0f64;
        for t in [12_345.6, 250_000.0, 511_111.1, 998_000.0].map(|d| t0 + d) {
            let expected =
                UnitQuaternion::from_rotation_matrix(&(start.inverse() * truth.camera_to_world(t)));
            let got = path.orientation(t).unwrap();
            let error = (expected.inverse() * got).angle();
            turned = turned.max(expected.angle());
            assert!(error < 2e-5, "at {t}: {error} rad off");
        }
        assert!(turned > 0.01, "the camera turned ({turned} rad)");
        assert!(path.orientation(t0 - 1.0).is_none());
        assert!(path.orientation(t0 + 999_001.0).is_none());
    }

    #[test]
    fn a_time_finds_its_sample_on_even_and_uneven_stamps() {
        // Even stamps, then a gap of 40 samples, then jittered ones.
        let mut stamps: Vec<f64> = (0..100).map(|i| f64::from(i) * 1000.0).collect();
        stamps
            .extend((0..100).map(|i| 140_000.0 + f64::from(i) * 1000.0 + f64::from(i % 7) * 90.0));
        let path = GyroPath::integrate(stamps.iter().map(|&t| (t, [1.0, 2.0, 3.0]))).unwrap();
        let mut t = -2500.0;
        while t < 250_000.0 {
            let expected = stamps.partition_point(|&s| s <= t);
            assert_eq!(path.samples_up_to(t), expected, "at {t}");
            t += 137.3;
        }
        for t in [
            0.0,
            99_000.0,
            140_000.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            assert_eq!(
                path.samples_up_to(t),
                stamps.partition_point(|&s| s <= t),
                "at {t}"
            );
        }
    }

    #[test]
    fn unusable_samples_are_skipped() {
        let samples = [
            (0.0, [0.0, 0.0, 90.0]),
            (0.0, [1.0, 1.0, 1.0]),
            (500.0, [f64::NAN, 0.0, 0.0]),
            (1000.0, [0.0, 0.0, 90.0]),
        ];
        let path = GyroPath::integrate(samples).unwrap();
        // 90 °/s about body Z (camera −z) for 1 ms.
        let q = path.orientation(1000.0).unwrap();
        let expected =
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 0.0, -1e-3 * 90f64.to_radians()));
        assert!((q.inverse() * expected).angle() < 1e-12);
        assert!(GyroPath::integrate([(0.0, [0.0; 3])]).is_none());
    }
}
