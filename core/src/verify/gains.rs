//! The telemetry's gains fitted to the pixels: the factor the gyro's rates
//! need (a gyro written in rad/s, or with a wrong sensitivity), and for OIS and
//! IBIS the factor on their record (−1: the sign is reversed) and its lag.
//!
//! Each is fitted with the time offset free, from the model of
//! [`super::model`]; σ is the larger of the formal one and the block
//! jackknife's. OIS and IBIS are fitted together when both are recorded: their
//! shifts often follow the same shake, so only the IBIS roll tells them
//! apart, and a joint fit's σ says when it cannot.

use serde::Serialize;

use super::model::{
    Context, Fitted, Model, Param, SIGNIFICANCE, Weighted, cost, fit, jackknife, jackknife_sigma,
    spread,
};
use super::observe::Observation;
use super::offset::{Excitation, MIN_EXCITATION, OBSERVABLE_SIGMA_MS, OffsetEstimate, fit_set};
use crate::camera::stabilizers::Gain;

/// A gyro-scale σ above this is not observable.
pub const OBSERVABLE_SCALE_SIGMA: f64 = 0.02;
/// A stabilizer-scale σ above this leaves the scale unobservable (its sign
/// may still be known: |scale| > 4σ).
pub const OBSERVABLE_GAIN_SIGMA: f64 = 0.05;
/// A stabilizer-lag σ above this is not observable, ms.
pub const OBSERVABLE_LAG_SIGMA_MS: f64 = 1.0;
/// The most observations the stabilizer fit uses (each residual unprojects
/// both points again).
const GAIN_OBSERVATIONS: usize = 4000;

/// The fitted factor on the gyro's rates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GyroScaleEstimate {
    /// True rate over recorded rate (1: right; 57.3: the gyro is in rad/s).
    pub scale: f64,
    /// Its 1σ.
    pub sigma: f64,
    /// The offset fitted with it, ms.
    pub offset_ms: f64,
    /// Whether the motion fixes it (σ ≤ [`OBSERVABLE_SCALE_SIGMA`] × scale)
    /// and nothing confounds it.
    pub observable: bool,
    /// Whether the gyro's rate stands [`MIN_EXCITATION`] × above its noise
    /// (a still camera's gyro shows only noise, which no picture follows).
    pub excited: bool,
    /// Whether the stabilizer records had to be corrected first: a gain
    /// fitted to them trades against the gyro's scale (a shift of the picture
    /// looks like a small turn), so the scale is then not observable.
    pub confounded: bool,
}

impl GyroScaleEstimate {
    /// Whether the picture confidently moves less than half what the gyro
    /// predicts (scale + 4σ < 0.5): in-camera stabilization, a view held by a
    /// gimbal, or a gyro that is not this camera's. Then nothing timed
    /// against the gyro can be measured from the pictures.
    pub fn picture_not_following(&self) -> bool {
        self.excited && self.scale.abs() + SIGNIFICANCE * self.sigma < NOT_FOLLOWING_SCALE
    }

    /// Whether the rates are off by more than 2 % and 4σ.
    pub fn differs(&self) -> bool {
        let gap = (self.scale - 1.0).abs();
        self.observable && gap > SIGNIFICANCE * self.sigma && gap > 0.02
    }
}

/// Below this fitted scale (and 4σ) the picture does not follow the gyro.
pub const NOT_FOLLOWING_SCALE: f64 = 0.5;

/// Fits the gyro scale with the offset: a coarse search over scales (rad/s
/// and deg/s confusions included) and offsets within ±`range_ms`, then
/// Gauss–Newton.
pub fn estimate_gyro_scale(
    observations: &[Observation],
    ctx: &Context<'_>,
    offset: &OffsetEstimate,
    range_ms: f64,
) -> Option<GyroScaleEstimate> {
    let confounded = ctx.assumed.ois != Gain::RECORDED || ctx.assumed.ibis != Gain::RECORDED;
    let set = fit_set(observations, ctx.path, range_ms * 1e3 + 1e3);
    let coarse = spread(&set, 1000);
    let degrees = 180.0 / std::f64::consts::PI;
    let scales = [1.0 / degrees, 0.5, 1.0, 2.0, degrees];
    let mut starts: Vec<Model> = vec![ctx.start(offset.offset_ms * 1e3)];
    for &gyro_scale in &scales {
        let steps = (range_ms / 2.0).ceil() as i64;
        starts.extend((-steps..=steps).map(|k| Model {
            gyro_scale,
            ..ctx.start((k as f64 * 2e3).clamp(-range_ms * 1e3, range_ms * 1e3))
        }));
    }
    let start = starts
        .into_iter()
        .map(|m| (cost(&coarse, ctx, &m), m))
        .min_by(|a, b| a.0.total_cmp(&b.0))?
        .1;
    let free = [Param::Offset, Param::GyroScale];
    let fitted = fit(&set, ctx, start, &free, 12)?;
    let scale = fitted.model.gyro_scale;
    let excited = Excitation::of(&set, ctx.path).rate >= MIN_EXCITATION;
    let sigma = fitted.sigma(1).max(jackknife_sigma(&set, |rest| {
        fit(rest, ctx, fitted.model, &free, 4).map_or(scale, |f| f.model.gyro_scale)
    }));
    Some(GyroScaleEstimate {
        scale,
        sigma,
        offset_ms: fitted.model.offset_us * 1e-3,
        observable: sigma <= OBSERVABLE_SCALE_SIGMA * scale.abs().max(1e-9)
            && !confounded
            && excited,
        excited,
        confounded,
    })
}

/// One stabilizer's record fitted to the pixels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GainEstimate {
    /// The factor on the record (1: right; −1: sign reversed).
    pub scale: f64,
    /// Its 1σ.
    pub scale_sigma: f64,
    /// How late the record is, ms.
    pub lag_ms: f64,
    /// Its 1σ, ms.
    pub lag_sigma_ms: f64,
    /// The largest image shift the record makes, px.
    pub largest_shift_px: f64,
    /// Whether the sign is known (|scale| > 4σ, [`SIGNIFICANCE`]).
    pub sign_known: bool,
    /// Whether the scale is (σ ≤ [`OBSERVABLE_GAIN_SIGMA`]).
    pub scale_observable: bool,
    /// Whether the lag is (σ ≤ [`OBSERVABLE_LAG_SIGMA_MS`]).
    pub lag_observable: bool,
}

impl GainEstimate {
    /// Whether the record's sign is reversed.
    pub fn sign_reversed(&self) -> bool {
        self.sign_known && self.scale < 0.0
    }

    /// Whether the record's magnitude is off by more than 5 % and 4σ.
    pub fn scale_differs(&self) -> bool {
        let gap = (self.scale.abs() - 1.0).abs();
        self.scale_observable && gap > SIGNIFICANCE * self.scale_sigma && gap > 0.05
    }

    /// Whether the record is stamped off by more than 1 ms and 4σ.
    pub fn lag_differs(&self) -> bool {
        self.lag_observable
            && self.lag_ms.abs() > SIGNIFICANCE * self.lag_sigma_ms
            && self.lag_ms.abs() > 1.0
    }
}

/// The OIS and IBIS fits (`None`: not recorded, or not removable).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct StabilizerEstimates {
    /// The OIS record's gain.
    pub ois: Option<GainEstimate>,
    /// The IBIS record's gain (shift and roll).
    pub ibis: Option<GainEstimate>,
    /// The time offset fitted together with the gains, ms (the one a reading
    /// of the records with these gains goes with).
    pub offset_ms: f64,
}

/// Fits the OIS and IBIS records' scale and lag with the offset.
pub fn estimate_stabilizers(
    observations: &[Observation],
    ctx: &Context<'_>,
    offset: &OffsetEstimate,
    range_ms: f64,
) -> StabilizerEstimates {
    let (has_ois, has_ibis) = ctx.stabilization.recorded();
    let removable = observations.iter().any(|o| o.px_per_nm[0].is_some());
    if !removable || !(has_ois || has_ibis) {
        return StabilizerEstimates::default();
    }
    let all = fit_set(observations, ctx.path, range_ms * 1e3 + 5e3);
    let set = spread(&all, GAIN_OBSERVATIONS);
    // The readout time is free too: a wrong one moves the rows, whose times
    // the records are read at, and a lag would take up what it moves.
    let mut free = vec![Param::Offset, Param::Readout];
    if has_ois {
        free.extend([Param::OisScale, Param::OisLag]);
    }
    if has_ibis {
        free.extend([Param::IbisScale, Param::IbisLag]);
    }
    let start = Model {
        readout_us: ctx.assumed.readout_us.or_else(|| declared_readout_us(&set)),
        ..ctx.start(offset.offset_ms * 1e3)
    };
    // The scales first (the lags are only defined once the scales are near):
    // then everything together.
    let scales: Vec<Param> = free
        .iter()
        .copied()
        .filter(|p| !matches!(p, Param::OisLag | Param::IbisLag | Param::Readout))
        .collect();
    let Some(near) = fit(&set, ctx, start, &scales, 8) else {
        return StabilizerEstimates::default();
    };
    let Some(fitted) = fit(&set, ctx, near.model, &free, 10) else {
        return StabilizerEstimates::default();
    };
    let sigmas = jackknife_sigmas(&set, ctx, &fitted, &free);
    let points: Vec<(f64, Option<[f64; 2]>)> = set
        .iter()
        .map(|(o, _)| (o.time_a_us, o.px_per_nm[0]))
        .collect();
    let (ois_shift, ibis_shift) = ctx.stabilization.largest_shift(&points);
    let estimate = |scale: Param, lag: Param, largest_shift_px: f64| {
        let k = free.iter().position(|p| *p == scale)?;
        let l = free.iter().position(|p| *p == lag)?;
        let (scale_sigma, lag_sigma_us) = (sigmas[k], sigmas[l]);
        let scale = scale.value(&fitted.model);
        Some(GainEstimate {
            scale,
            scale_sigma,
            lag_ms: lag.value(&fitted.model) * 1e-3,
            lag_sigma_ms: lag_sigma_us * 1e-3,
            largest_shift_px,
            sign_known: scale.abs() > SIGNIFICANCE * scale_sigma,
            scale_observable: scale_sigma <= OBSERVABLE_GAIN_SIGMA,
            lag_observable: lag_sigma_us * 1e-3 <= OBSERVABLE_LAG_SIGMA_MS,
        })
    };
    StabilizerEstimates {
        ois: estimate(Param::OisScale, Param::OisLag, ois_shift),
        ibis: estimate(Param::IbisScale, Param::IbisLag, ibis_shift),
        offset_ms: fitted.model.offset_us * 1e-3,
    }
}

/// `offset` refitted with every quantity `ctx`'s reading corrected (a readout
/// time, a gyro scale, stabilizer gains) free beside it: fixed at their fitted
/// values they would hide their trade-off with the offset (a late OIS record
/// and a late gyro move the picture alike), and its σ would be too small.
/// σ is the larger of the conditional one and the joint fit's.
pub fn offset_with_corrections(
    observations: &[Observation],
    ctx: &Context<'_>,
    offset: OffsetEstimate,
    range_ms: f64,
) -> OffsetEstimate {
    let reading = ctx.assumed;
    let mut free = vec![Param::Offset];
    if reading.readout_us.is_some() {
        free.push(Param::Readout);
    }
    if reading.gyro_scale != 1.0 {
        free.push(Param::GyroScale);
    }
    if reading.ois != Gain::RECORDED {
        free.extend([Param::OisScale, Param::OisLag]);
    }
    if reading.ibis != Gain::RECORDED {
        free.extend([Param::IbisScale, Param::IbisLag]);
    }
    if free.len() == 1 {
        return offset;
    }
    let all = fit_set(observations, ctx.path, range_ms * 1e3 + 5e3);
    let set = spread(&all, GAIN_OBSERVATIONS);
    let Some(fitted) = fit(&set, ctx, ctx.start(offset.offset_ms * 1e3), &free, 10) else {
        return offset;
    };
    let sigma_ms = offset
        .sigma_ms
        .max(jackknife_sigmas(&set, ctx, &fitted, &free)[0] * 1e-3);
    OffsetEstimate {
        offset_ms: fitted.model.offset_us * 1e-3,
        sigma_ms,
        observable: offset.observable && sigma_ms <= OBSERVABLE_SIGMA_MS,
        ..offset
    }
}

/// The median readout time the frames of `set` declare, µs.
fn declared_readout_us(set: &[Weighted<'_>]) -> Option<f64> {
    let mut declared: Vec<f64> = set.iter().map(|(o, _)| o.declared_readout_us[0]).collect();
    declared.sort_by(f64::total_cmp);
    declared.get(declared.len() / 2).copied()
}

/// Each free parameter's σ: the larger of the formal one and the block
/// jackknife's (all of them refitted without each block).
fn jackknife_sigmas(
    set: &[Weighted<'_>],
    ctx: &Context<'_>,
    fitted: &Fitted,
    free: &[Param],
) -> Vec<f64> {
    let values = |m: &Model| free.iter().map(|p| p.value(m)).collect::<Vec<f64>>();
    let spread = jackknife(set, |rest| {
        fit(rest, ctx, fitted.model, free, 4)
            .map_or_else(|| values(&fitted.model), |f| values(&f.model))
    })
    .unwrap_or_default();
    (0..free.len())
        .map(|k| fitted.sigma(k).max(spread.get(k).copied().unwrap_or(0.0)))
        .collect()
}
