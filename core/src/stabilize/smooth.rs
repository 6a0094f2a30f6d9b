//! The virtual camera's path: the orientation each stabilized frame is seen
//! from. Locked holds one frame's orientation for the whole clip; low-pass
//! follows the camera with a time constant, run forward and then backward
//! (exponential slerp both ways) so that the smoothed path does not lag.

use nalgebra::UnitQuaternion;

/// How the virtual camera follows the real one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Smoothing {
    /// A fixed orientation: the reference frame's.
    Locked,
    /// A low-pass with this time constant, s (0 follows the camera exactly).
    LowPass {
        /// The time constant, s.
        time_constant_s: f64,
    },
}

/// The virtual orientation of each of `samples` (time µs, camera-to-world),
/// time-ordered; `reference` (an index into `samples`) is the frame a locked
/// camera holds.
pub fn virtual_path(
    samples: &[(f64, UnitQuaternion<f64>)],
    smoothing: Smoothing,
    reference: usize,
) -> Vec<UnitQuaternion<f64>> {
    let Some(&(_, held)) = samples.get(reference.min(samples.len().saturating_sub(1))) else {
        return Vec::new();
    };
    match smoothing {
        Smoothing::Locked => vec![held; samples.len()],
        Smoothing::LowPass { time_constant_s } => {
            let tau = time_constant_s.max(0.0) * 1e6;
            let step = |from: &UnitQuaternion<f64>, to: &UnitQuaternion<f64>, dt: f64| {
                let follow = if tau > 0.0 {
                    1.0 - (-dt.abs() / tau).exp()
                } else {
                    1.0
                };
                from.try_slerp(to, follow, 1e-12).unwrap_or(*to)
            };
            let mut forward: Vec<UnitQuaternion<f64>> = Vec::with_capacity(samples.len());
            for (i, (t, q)) in samples.iter().enumerate() {
                let next = match forward.last() {
                    Some(prev) => step(prev, q, t - samples[i - 1].0),
                    None => *q,
                };
                forward.push(next);
            }
            let mut out = forward.clone();
            for i in (0..samples.len().saturating_sub(1)).rev() {
                out[i] = step(&out[i + 1], &forward[i], samples[i + 1].0 - samples[i].0);
            }
            out
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn turning(rate: f64, n: usize) -> Vec<(f64, UnitQuaternion<f64>)> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 33_333.0;
                (
                    t,
                    UnitQuaternion::from_scaled_axis(Vector3::new(0.0, rate * t * 1e-6, 0.0)),
                )
            })
            .collect()
    }

    #[test]
    fn a_locked_camera_holds_the_reference_frame() {
        let s = turning(0.5, 10);
        let v = virtual_path(&s, Smoothing::Locked, 3);
        assert!(v.iter().all(|q| (q.inverse() * s[3].1).angle() < 1e-15));
    }

    #[test]
    fn a_steady_pan_passes_the_two_way_low_pass_unchanged_inside() {
        // A constant-rate turn is a straight line: a zero-phase exponential
        // smoother leaves it alone away from the ends.
        let s = turning(0.4, 200);
        let v = virtual_path(
            &s,
            Smoothing::LowPass {
                time_constant_s: 0.2,
            },
            0,
        );
        for i in 80..120 {
            let error = (v[i].inverse() * s[i].1).angle();
            assert!(error < 1e-6, "frame {i}: {error} rad off the pan");
        }
    }

    #[test]
    fn shake_is_taken_out_and_a_zero_time_constant_follows() {
        // ±0.02 rad alternating every frame (15 Hz) under a 0.5 s smoother: the
        // two passes each divide it by about (2τ/Δt), leaving well under 1 %.
        let s: Vec<_> = (0..400)
            .map(|i| {
                let a = if i % 2 == 0 { 0.02 } else { -0.02 };
                (
                    i as f64 * 33_333.0,
                    UnitQuaternion::from_scaled_axis(Vector3::new(a, 0.0, 0.0)),
                )
            })
            .collect();
        let v = virtual_path(
            &s,
            Smoothing::LowPass {
                time_constant_s: 0.5,
            },
            0,
        );
        for q in &v[150..250] {
            assert!(q.angle() < 2e-4, "{} rad left", q.angle());
        }
        let exact = virtual_path(
            &s,
            Smoothing::LowPass {
                time_constant_s: 0.0,
            },
            0,
        );
        assert!(
            exact
                .iter()
                .zip(&s)
                .all(|(a, b)| (a.inverse() * b.1).angle() < 1e-12)
        );
        assert!(virtual_path(&[], Smoothing::Locked, 0).is_empty());
    }
}
