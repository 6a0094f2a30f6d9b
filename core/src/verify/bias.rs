//! The gyro's constant bias measured from the pixels: a rate the gyro reads
//! while the picture does not turn. Integrated, a bias of 1 °/s turns the
//! virtual camera 9° in 9 s; over one frame pair it is a small turn that a
//! fit of the offset alone would try to explain by moving the offset (on a
//! pan, a bias along the pan looks like the motion stamped elsewhere).
//!
//! It is fitted with the offset free, from the best offset of a grid search;
//! σ per axis is the larger of the formal one and the block jackknife's. The
//! bias is reported in the raw IMU axes (what the telemetry records, so the
//! value can be taken off the samples) under the mapping the fit used.

use serde::Serialize;

use super::model::{Context, Param, cost, fit, jackknife, spread};
use super::observe::Observation;
use super::offset::fit_set;
use crate::camera::axes::{AxisMapping, body_from_camera};
use crate::camera::bias::{OBSERVABLE_BIAS_SIGMA_DPS, bias_known};

/// The most observations the bias fit uses (four parameters at once).
const BIAS_OBSERVATIONS: usize = 3000;

/// The gyro's bias as the pictures see it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BiasEstimate {
    /// The bias per raw IMU axis, °/s (what the gyro reads when still).
    pub raw_dps: [f64; 3],
    /// Its 1σ per raw axis, °/s.
    pub sigma_dps: [f64; 3],
    /// The offset fitted with it, ms.
    pub offset_ms: f64,
    /// Whether each raw axis's bias is observable (σ ≤ [`OBSERVABLE_BIAS_SIGMA_DPS`]).
    pub observable: [bool; 3],
}

impl BiasEstimate {
    /// Whether raw axis `k`'s bias is known to exceed [`crate::camera::bias::BIAS_TOLERANCE_DPS`] (by 4σ).
    fn known(&self, k: usize) -> bool {
        self.observable[k] && bias_known(self.raw_dps[k], self.sigma_dps[k])
    }

    /// Whether any axis's bias is known to exceed the tolerance.
    pub fn significant(&self) -> bool {
        (0..3).any(|k| self.known(k))
    }

    /// The bias to take off each raw axis: the known axes' values, 0 elsewhere.
    pub fn removable_dps(&self) -> [f64; 3] {
        std::array::from_fn(|k| if self.known(k) { self.raw_dps[k] } else { 0.0 })
    }
}

/// Fits the bias with the offset within ±`range_ms` under `ctx` (whose path
/// integrates the raw gyro under `mapping`). `None` with too few matches.
pub fn estimate_bias(
    observations: &[Observation],
    ctx: &Context<'_>,
    mapping: AxisMapping,
    range_ms: f64,
) -> Option<BiasEstimate> {
    let range_us = range_ms * 1e3;
    let set = spread(
        &fit_set(observations, ctx.path, range_us + 1e3),
        BIAS_OBSERVATIONS,
    );
    if set.len() < 12 {
        return None;
    }
    let coarse = spread(&set, 1000);
    let steps = range_ms.ceil() as i64;
    let start = (-steps..=steps)
        .map(|k| ctx.start((k as f64 * 1e3).clamp(-range_us, range_us)))
        .map(|m| (cost(&coarse, ctx, &m), m))
        .min_by(|a, b| a.0.total_cmp(&b.0))?
        .1;
    let free = [
        Param::Offset,
        Param::Bias(0),
        Param::Bias(1),
        Param::Bias(2),
    ];
    let fitted = fit(&set, ctx, start, &free, 10)?;
    let jack = jackknife(&set, |rest| {
        fit(rest, ctx, fitted.model, &free, 4).map_or(fitted.model.bias_rad_s.to_vec(), |f| {
            f.model.bias_rad_s.to_vec()
        })
    });
    let camera_sigma: [f64; 3] = std::array::from_fn(|k| {
        let jk = jack.as_ref().map_or(0.0, |j| j[k]);
        fitted.sigma(k + 1).max(jk).to_degrees()
    });
    let camera_dps = fitted.model.bias_rad_s.map(f64::to_degrees);
    // Camera axes to body axes to raw axes: the maps only permute and negate
    // axes, so each σ goes with its axis.
    let to_raw = |v: [f64; 3], signed: bool| {
        let body = body_from_camera(v);
        let raw = mapping.inverse().apply(body);
        if signed { raw } else { raw.map(f64::abs) }
    };
    let raw_dps = to_raw(camera_dps, true);
    let sigma_dps = to_raw(camera_sigma, false);
    Some(BiasEstimate {
        raw_dps,
        sigma_dps,
        offset_ms: fitted.model.offset_us * 1e-3,
        observable: sigma_dps.map(|s| s <= OBSERVABLE_BIAS_SIGMA_DPS),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_known_axes_beyond_the_tolerance_are_removed() {
        let e = BiasEstimate {
            raw_dps: [0.9, 0.03, -0.4],
            sigma_dps: [0.02, 0.001, 0.2],
            offset_ms: 0.0,
            observable: [true, true, false],
        };
        assert!(e.significant());
        assert_eq!(e.removable_dps(), [0.9, 0.0, 0.0]);
    }
}
