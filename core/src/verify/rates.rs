//! The camera's angular rate as the pictures measure it, pair by pair, to set
//! beside the gyro's: for each frame pair the constant rate ω whose rotation
//! over each match's own interval (its two rows' exposure times, so the
//! rolling shutter is respected) carries the first ray to the matched point,
//! fitted by Gauss–Newton with Cauchy weights, with its covariance s²·H⁻¹.

use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;

use super::model::{CAUCHY_SCALE, FrameLenses, information};
use super::observe::Observation;
use crate::camera::axes::{AxisMapping, body_from_camera};
use crate::solve::{Axis, Robust};

/// The rate one frame pair measures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairRate {
    /// Frame A, 0-based.
    pub frame_a: usize,
    /// The middle of the pair's matched rows' times, camera clock µs.
    pub time_us: f64,
    /// The rate, body axes (X up, Y left, Z back), deg/s.
    pub body_dps: [f64; 3],
    /// Its 1σ per axis, deg/s.
    pub sigma_dps: [f64; 3],
    /// Matches used.
    pub matches: usize,
}

/// Where `o`'s first ray lands in B after turning at `omega` (camera axes, rad/s).
fn predicted(o: &Observation, lenses: &FrameLenses, omega: &Vector3<f64>) -> Option<[f64; 2]> {
    let dt = (o.time_b_us - o.time_a_us) * 1e-6;
    let turn = UnitQuaternion::from_scaled_axis(-omega * dt);
    let ray = turn * Vector3::from(o.ray_a);
    let q = lenses.at(o.frame_b, 0).project_px([ray.x, ray.y, ray.z])?;
    Some([q[0] - o.point_b[0], q[1] - o.point_b[1]])
}

/// Fits one pair's rate; `None` with fewer than six usable matches or a singular system.
fn fit_pair(pair: &[&Observation], lenses: &FrameLenses) -> Option<PairRate> {
    let weighted: Vec<(&Observation, [[f64; 2]; 2])> = pair
        .iter()
        .filter_map(|o| information(&o.covariance).map(|w| (*o, w)))
        .collect();
    if weighted.len() < 6 {
        return None;
    }
    let axes = [Axis {
        step: 1e-3,
        limit: f64::INFINITY,
        tolerance: 1e-7,
    }; 3];
    let problem = Robust {
        observations: &weighted,
        axes: &axes,
        cauchy_scale: CAUCHY_SCALE,
        get: &|omega: &Vector3<f64>, k| omega[k],
        set: &|omega: &mut Vector3<f64>, k, v| omega[k] = v,
        residual: &|(o, w): &(&Observation, [[f64; 2]; 2]), omega: &Vector3<f64>| {
            predicted(o, lenses, omega).map(|e| (e, *w))
        },
    };
    let solution = problem.solve(Vector3::zeros(), 12, 4)?;
    let (omega, covariance) = (solution.state, solution.covariance);
    let mean_time = weighted
        .iter()
        .map(|(o, _)| 0.5 * (o.time_a_us + o.time_b_us))
        .sum::<f64>()
        / weighted.len() as f64;
    let body = body_from_camera([omega.x, omega.y, omega.z]).map(f64::to_degrees);
    let sigma_camera = [0, 1, 2].map(|k| covariance[(k, k)].max(0.0).sqrt());
    let sigma = body_from_camera(sigma_camera).map(|s| s.abs().to_degrees());
    Some(PairRate {
        frame_a: pair[0].frame_a,
        time_us: mean_time,
        body_dps: body,
        sigma_dps: sigma,
        matches: weighted.len(),
    })
}

/// The rate each frame pair of `observations` measures (pairs in frame order).
pub fn pixel_rates(observations: &[Observation], lenses: &FrameLenses) -> Vec<PairRate> {
    use rayon::prelude::*;
    let mut pairs: Vec<Vec<&Observation>> = Vec::new();
    for o in observations {
        match pairs.last_mut() {
            Some(pair) if pair[0].frame_a == o.frame_a && pair[0].frame_b == o.frame_b => {
                pair.push(o)
            }
            _ => pairs.push(vec![o]),
        }
    }
    pairs
        .par_iter()
        .filter_map(|pair| fit_pair(pair, lenses))
        .collect()
}

/// The gyro's rates in body axes under `mapping` (time µs, deg/s), each
/// sample's time moved back by the fitted lateness `offset_us` so that it
/// lines up with the frames.
pub fn gyro_rates(
    raw: &[(f64, [f64; 3])],
    mapping: AxisMapping,
    offset_us: f64,
) -> Vec<(f64, [f64; 3])> {
    raw.iter()
        .map(|&(t, r)| (t - offset_us, mapping.apply(r)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::axes::camera_from_body;
    use crate::lens::fisheye::Fisheye;
    use crate::lens::{Lens, Model};

    #[test]
    fn a_turn_at_a_known_rate_is_measured_at_that_rate() {
        // Rays turned by a constant body rate over each match's own interval
        // (rows 0–8 ms apart as a rolling shutter makes them) give the rate back.
        let fisheye = Model::Fisheye(Fisheye::new([0.05, -0.01, 0.002, 0.0]));
        let lens = Lens::centred(fisheye, 500.0, 640, 480, None);
        let lenses = FrameLenses::constant(lens.clone());
        let body = [12.0, -30.0, 5.0];
        let omega = Vector3::from(camera_from_body(body.map(f64::to_radians)));
        let observations: Vec<Observation> = (0..40)
            .map(|i| {
                let point = [40.0 + 14.0 * f64::from(i), 30.0 + 10.0 * f64::from(i)];
                let ray = lens.unproject_px(point).unwrap();
                let norm = Vector3::from(ray).norm();
                let (ta, tb) = (1e4 + 200.0 * f64::from(i), 4.3e4 + 210.0 * f64::from(i));
                let turned = UnitQuaternion::from_scaled_axis(-omega * ((tb - ta) * 1e-6))
                    * Vector3::from(ray);
                let b = lens.project_px([turned.x, turned.y, turned.z]).unwrap();
                Observation {
                    frame_a: 3,
                    frame_b: 4,
                    point_a: point,
                    point_b: b,
                    covariance: [[1e-4, 0.0], [0.0, 1e-4]],
                    ray_a: ray.map(|v| v / norm),
                    time_a_us: ta,
                    time_b_us: tb,
                    readout_fraction: [0.0, 0.0],
                    declared_readout_us: [8000.0, 8000.0],
                    seen: [point, b],
                    frame_size: [640, 480],
                    px_per_nm: [None, None],
                }
            })
            .collect();
        let rates = pixel_rates(&observations, &lenses);
        assert_eq!(rates.len(), 1);
        let r = &rates[0];
        for (got, want) in r.body_dps.iter().zip(body) {
            assert!((got - want).abs() < 1e-3, "{r:?}");
        }
        assert_eq!(r.frame_a, 3);
        assert_eq!(r.matches, 40);
    }
}
