//! The gyro's constant bias from the IMU alone, two ways, in the raw IMU
//! axes (the accelerometer shares them):
//! - **still stretches**: a second or more over which every axis's rate,
//!   averaged over a tenth of a second, stays within the noise of such an
//!   average (vibration averages out of it) and reads under 2 °/s: the camera
//!   is not turning, so the mean is the bias. A turn that slow held that
//!   steadily (a motorized slider) would pass for one; the pixels tell.
//! - **gravity**: over half-second chunks whose acceleration is gravity's
//!   size (no thrust, no hand jerk), the direction of gravity must turn as
//!   the gyro says the camera turned; a bias turns it further, by b × g per
//!   second. This sees the two axes across gravity, never the one along it.
//!
//! Each gives a σ per axis (infinite where it sees nothing); they are
//! combined by inverse variance.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use serde::Serialize;

use crate::camera::axes::GRAVITY_MPS2;
use crate::camera::noise::white_noise;
use crate::clip::Clip;

/// How a bias was measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum BiasSource {
    /// From stretches where the camera was still.
    Still,
    /// From the accelerometer's gravity.
    Gravity,
    /// Both, combined.
    Combined,
}

/// A bias per raw IMU axis with its σ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensorBias {
    /// The bias, °/s per raw axis.
    pub dps: [f64; 3],
    /// Its 1σ, °/s (infinite: that axis is not seen).
    pub sigma_dps: [f64; 3],
    /// Where it came from.
    pub source: BiasSource,
    /// Seconds of data it rests on (still time, or gravity chunks' span).
    pub seconds: f64,
}

/// One IMU sample in raw axes: time µs, gyro °/s, accelerometer m/s² if read.
pub type RawSample = (f64, [f64; 3], Option<[f64; 3]>);

/// The averaging time of the still test, µs.
const AVERAGE_US: f64 = 100_000.0;
/// The shortest still stretch, in averages (1 s).
const STILL_AVERAGES: usize = 10;
/// The fastest turn a still stretch may read, °/s.
const STILL_RATE_DPS: f64 = 2.0;
/// The gravity chunk, µs.
const CHUNK_US: f64 = 500_000.0;

/// The bias from still stretches; `None` when none is found.
pub fn from_still(samples: &[RawSample], noise_dps: f64) -> Option<SensorBias> {
    let averages = averages(samples, AVERAGE_US);
    if averages.len() < STILL_AVERAGES {
        return None;
    }
    let per_average = samples.len() as f64 / averages.len() as f64;
    // The scatter a 0.1 s mean of white noise has, with room for the
    // quantization and the slow wander of a real gyro.
    let allowed = (4.0 * noise_dps / per_average.max(1.0).sqrt()).max(0.05);
    let mut means: Vec<[f64; 3]> = Vec::new();
    let mut seconds = 0.0;
    for run in averages.windows(STILL_AVERAGES).step_by(STILL_AVERAGES) {
        let mean: [f64; 3] =
            std::array::from_fn(|k| run.iter().map(|a| a[k]).sum::<f64>() / run.len() as f64);
        let steady = run
            .iter()
            .all(|a| (0..3).all(|k| (a[k] - mean[k]).abs() <= 3.0 * allowed));
        let slow = mean.iter().map(|v| v * v).sum::<f64>().sqrt() < STILL_RATE_DPS;
        if steady && slow {
            means.push(mean);
            seconds += STILL_AVERAGES as f64 * AVERAGE_US * 1e-6;
        }
    }
    if means.is_empty() {
        return None;
    }
    let n = means.len() as f64;
    let dps: [f64; 3] = std::array::from_fn(|k| means.iter().map(|m| m[k]).sum::<f64>() / n);
    let sigma_dps = std::array::from_fn(|k| {
        // The scatter between stretches (a bias that wanders shows here),
        // never below one stretch's own noise.
        let spread = if means.len() > 1 {
            (means.iter().map(|m| (m[k] - dps[k]).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            allowed
        };
        spread.max(allowed / (STILL_AVERAGES as f64).sqrt()) / n.sqrt()
    });
    Some(SensorBias {
        dps,
        sigma_dps,
        source: BiasSource::Still,
        seconds,
    })
}

/// The mean gyro rate over consecutive stretches of `span_us`.
fn averages(samples: &[RawSample], span_us: f64) -> Vec<[f64; 3]> {
    chunks(samples, span_us)
        .into_iter()
        .map(|c| {
            let n = c.len() as f64;
            std::array::from_fn(|k| c.iter().map(|s| s.1[k]).sum::<f64>() / n)
        })
        .collect()
}

/// `samples` cut into consecutive stretches of `span_us` (time ordered; a
/// stretch with fewer than two samples is dropped).
fn chunks(samples: &[RawSample], span_us: f64) -> Vec<&[RawSample]> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=samples.len() {
        let end = i == samples.len() || samples[i].0 - samples[start].0 >= span_us;
        if end {
            if i - start >= 2 {
                out.push(&samples[start..i]);
            }
            start = i;
        }
    }
    out
}

/// The bias from the accelerometer's gravity; `None` with fewer than four
/// chunks of gravity-sized acceleration.
pub fn from_gravity(samples: &[RawSample]) -> Option<SensorBias> {
    struct Chunk {
        /// Mid time, µs.
        time_us: f64,
        /// Gravity's direction (unit).
        up: Vector3<f64>,
        /// The gyro's turn from the chunk's start to its middle and from the middle to its end.
        halves: (UnitQuaternion<f64>, UnitQuaternion<f64>),
    }
    let turn = |part: &[RawSample]| {
        part.windows(2).fold(UnitQuaternion::identity(), |q, w| {
            let dt = (w[1].0 - w[0].0) * 1e-6;
            let rate = (Vector3::from(w[0].1) + Vector3::from(w[1].1)) * 0.5;
            q * UnitQuaternion::from_scaled_axis(rate.map(f64::to_radians) * dt)
        })
    };
    let mut list: Vec<Chunk> = Vec::new();
    for c in chunks(samples, CHUNK_US) {
        let accel: Vec<Vector3<f64>> = c.iter().filter_map(|s| s.2.map(Vector3::from)).collect();
        if accel.len() < 4 || accel.iter().any(|a| !a.iter().all(|v| v.is_finite())) {
            continue;
        }
        let mean = accel.iter().sum::<Vector3<f64>>() / accel.len() as f64;
        if (mean.norm() - GRAVITY_MPS2).abs() > 0.05 * GRAVITY_MPS2 {
            continue;
        }
        let mid = c.len() / 2;
        list.push(Chunk {
            time_us: c[mid].0,
            up: mean.normalize(),
            halves: (turn(&c[..=mid]), turn(&c[mid..])),
        });
    }
    // Each pair of neighbouring chunks: r = u₁ − Rᵀu₀ = −T [Rᵀu₀]ₓ b.
    let mut rows: Vec<(Matrix3<f64>, Vector3<f64>)> = Vec::new();
    for pair in list.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let t = (b.time_us - a.time_us) * 1e-6;
        if !(t > 0.0 && t < 2.0 * CHUNK_US * 1e-6) {
            continue;
        }
        let rotation = a.halves.1 * b.halves.0;
        let predicted = rotation.inverse() * a.up;
        rows.push((-t * predicted.cross_matrix(), b.up - predicted));
    }
    if rows.len() < 3 {
        return None;
    }
    let solve = |weights: &[f64]| {
        let mut ata = Matrix3::zeros();
        let mut atr = Vector3::zeros();
        for ((a, r), w) in rows.iter().zip(weights) {
            ata += a.transpose() * a * *w;
            atr += a.transpose() * r * *w;
        }
        (ata, atr)
    };
    // Least squares, then once more with Cauchy weights so that a gust does not pull.
    let mut weights = vec![1.0; rows.len()];
    let mut b = Vector3::zeros();
    let mut ata = Matrix3::zeros();
    for _ in 0..3 {
        let (m, v) = solve(&weights);
        ata = m;
        let regular = m + Matrix3::identity() * 1e-9 * m.trace().max(1e-12);
        b = regular.try_inverse()? * v;
        let residuals: Vec<f64> = rows
            .iter()
            .map(|(a, r)| (r - a * b).norm_squared())
            .collect();
        let mut sorted = residuals.clone();
        sorted.sort_by(f64::total_cmp);
        let scale2 = sorted[sorted.len() / 2].max(1e-12);
        weights = residuals
            .iter()
            .map(|e| 1.0 / (1.0 + e / (9.0 * scale2)))
            .collect();
    }
    // σ² from the residual scatter over the information; an axis along
    // gravity has none.
    let dof = (3 * rows.len()).saturating_sub(3).max(1) as f64;
    let s2 = rows
        .iter()
        .zip(&weights)
        .map(|((a, r), w)| w * (r - a * b).norm_squared())
        .sum::<f64>()
        / dof;
    let eigen = ata.symmetric_eigen();
    let largest = eigen.eigenvalues.max().max(1e-30);
    let mut covariance = Matrix3::zeros();
    for k in 0..3 {
        let value = eigen.eigenvalues[k];
        let v = eigen.eigenvectors.column(k);
        let inverse = if value > 1e-6 * largest {
            1.0 / value
        } else {
            f64::INFINITY
        };
        covariance += v * v.transpose() * inverse;
    }
    let sigma_dps = std::array::from_fn(|k| {
        let v = covariance[(k, k)] * s2;
        if v.is_finite() {
            v.sqrt().to_degrees()
        } else {
            f64::INFINITY
        }
    });
    Some(SensorBias {
        dps: std::array::from_fn(|k| b[k].to_degrees()),
        sigma_dps,
        source: BiasSource::Gravity,
        seconds: (list.last()?.time_us - list.first()?.time_us) * 1e-6,
    })
}

/// The IMU's bias from what it alone shows: the still stretches and the
/// gravity estimate combined per axis by inverse variance (`None`: neither).
pub fn from_imu(samples: &[RawSample], noise_dps: f64) -> Option<SensorBias> {
    let still = from_still(samples, noise_dps);
    let gravity = from_gravity(samples);
    match (still, gravity) {
        (Some(a), Some(b)) => {
            let mut dps = [0.0; 3];
            let mut sigma_dps = [f64::INFINITY; 3];
            for k in 0..3 {
                let (wa, wb) = (weight(a.sigma_dps[k]), weight(b.sigma_dps[k]));
                if wa + wb > 0.0 {
                    dps[k] = (wa * a.dps[k] + wb * b.dps[k]) / (wa + wb);
                    sigma_dps[k] = (wa + wb).sqrt().recip();
                }
            }
            Some(SensorBias {
                dps,
                sigma_dps,
                source: BiasSource::Combined,
                seconds: a.seconds.max(b.seconds),
            })
        }
        (a, b) => a.or(b),
    }
}

/// A bias below this is no finding and is not taken off, °/s (a good MEMS
/// gyro's turn-on bias is of this order).
pub const BIAS_TOLERANCE_DPS: f64 = 0.05;
/// A bias σ above this leaves the axis unknown, °/s.
pub const OBSERVABLE_BIAS_SIGMA_DPS: f64 = 0.1;

/// Whether a bias of `dps` ± `sigma_dps` is known to exceed
/// [`BIAS_TOLERANCE_DPS`] (by 4σ, with σ at most [`OBSERVABLE_BIAS_SIGMA_DPS`]).
pub fn bias_known(dps: f64, sigma_dps: f64) -> bool {
    sigma_dps <= OBSERVABLE_BIAS_SIGMA_DPS
        && dps.abs() > 4.0 * sigma_dps
        && dps.abs() > BIAS_TOLERANCE_DPS
}

impl SensorBias {
    /// The bias to take off each raw axis: the known axes' values, 0 elsewhere.
    pub fn removable_dps(&self) -> [f64; 3] {
        std::array::from_fn(|k| {
            if bias_known(self.dps[k], self.sigma_dps[k]) {
                self.dps[k]
            } else {
                0.0
            }
        })
    }
}

/// The bias `clip`'s IMU shows over its whole record ([`from_imu`]), the
/// gyro's noise measured from its spectrum.
pub fn of_clip(clip: &Clip) -> Option<SensorBias> {
    let imu = &clip.streams.imu;
    let samples: Vec<RawSample> = imu
        .time_us
        .iter()
        .zip(&imu.values)
        .map(|(&t, v)| {
            let accel = v.accel_mps2.map(f64::from);
            (
                t,
                v.gyro_dps.map(f64::from),
                accel.iter().all(|a| a.is_finite()).then_some(accel),
            )
        })
        .collect();
    let rates: Vec<[f64; 3]> = samples.iter().map(|s| s.1).collect();
    // The median axis's, as the fits take it (see `GyroPath::noise_rad_s`).
    let mut noise_dps = white_noise(&rates)?;
    noise_dps.sort_by(f64::total_cmp);
    from_imu(&samples, noise_dps[1].max(1e-6))
}

/// 1/σ², 0 for an infinite σ.
fn weight(sigma: f64) -> f64 {
    if sigma.is_finite() && sigma > 0.0 {
        1.0 / (sigma * sigma)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera turning at `rate(t)` (rad/s, raw axes) with gravity along
    /// `up` at the start, sampled at 400 Hz for `seconds`: the gyro reads the
    /// rate plus `bias_dps` and a small deterministic ripple, the
    /// accelerometer gravity as the turned camera sees it.
    fn recording(
        seconds: f64,
        rate: impl Fn(f64) -> Vector3<f64>,
        bias_dps: [f64; 3],
        up: Vector3<f64>,
    ) -> Vec<RawSample> {
        let dt = 1.0 / 400.0;
        let mut orientation = UnitQuaternion::identity();
        let mut out = Vec::new();
        let steps = (seconds / dt) as usize;
        for i in 0..steps {
            let t = i as f64 * dt;
            let w = rate(t);
            let ripple = 0.02 * ((i * 7919) % 13) as f64 - 0.12;
            let gyro = std::array::from_fn(|k| w[k].to_degrees() + bias_dps[k] + ripple);
            let accel = orientation.inverse() * (up * GRAVITY_MPS2);
            out.push((t * 1e6, gyro, Some([accel.x, accel.y, accel.z])));
            orientation *= UnitQuaternion::from_scaled_axis(w * dt);
        }
        out
    }

    #[test]
    fn gravity_sees_the_bias_across_it_and_not_along_it() {
        let bias = [0.4, 0.9, -0.85];
        let samples = recording(
            12.0,
            |t| {
                Vector3::new(
                    0.3 * (0.9 * t).sin(),
                    0.05 * (0.4 * t).cos(),
                    0.1 * (1.3 * t).sin(),
                )
            },
            bias,
            Vector3::x(),
        );
        let got = from_gravity(&samples).expect("gravity chunks");
        for k in [1, 2] {
            assert!(
                (got.dps[k] - bias[k]).abs() < 0.05 && got.sigma_dps[k] < 0.05,
                "axis {k}: {got:?}"
            );
        }
        // Gravity lies along X: its bias is known only as far as the camera
        // tipped, far worse than the others.
        assert!(got.sigma_dps[0] > 3.0 * got.sigma_dps[1], "{got:?}");
    }

    #[test]
    fn a_still_camera_reads_its_bias_and_a_turning_one_none() {
        let bias = [0.25, 0.8, -0.9];
        let still = recording(5.0, |_| Vector3::zeros(), bias, Vector3::x());
        let got = from_still(&still, 0.05).expect("still stretches");
        for ((got_b, sigma), want) in got.dps.iter().zip(got.sigma_dps).zip(bias) {
            assert!((got_b - want).abs() < 0.01, "{got:?}");
            assert!(sigma < 0.02, "{got:?}");
        }
        assert!((got.seconds - 5.0).abs() < 1.01);
        let turning = recording(
            5.0,
            |t| Vector3::new(0.0, 0.4 * t.sin(), 0.0),
            bias,
            Vector3::x(),
        );
        assert!(from_still(&turning, 0.05).is_none());
    }

    #[test]
    fn the_two_estimates_combine_by_their_weights() {
        let bias = [0.1, 0.6, -0.3];
        let samples = recording(8.0, |_| Vector3::zeros(), bias, Vector3::x());
        let got = from_imu(&samples, 0.05).expect("an estimate");
        assert_eq!(got.source, BiasSource::Combined);
        for (got_b, want) in got.dps.iter().zip(bias) {
            assert!((got_b - want).abs() < 0.01, "{got:?}");
        }
        assert!(from_imu(&samples[..10], 0.05).is_none());
    }
}
