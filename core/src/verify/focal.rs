//! Does the lens fit the footage? The factor on the lens's focal length that
//! makes the pictures' motion agree with the gyro's, fitted with the offset.
//!
//! A turn about the optical axis moves the picture the same whatever the
//! focal length; a turn about the other two axes moves it in proportion to
//! it. So the focal-length scale and the gyro's scale are told apart by
//! rolls: with the gyro's scale free as well, a clip that only pans leaves
//! the two traded against each other (a large σ), and the fit with the gyro
//! held at its recorded scale is what remains. A profile made for another
//! field of view (a GoPro's Wide on Medium footage) shows as a scale far from 1.

use serde::Serialize;

use super::model::{Context, Model, Param, SIGNIFICANCE, cost, fit, jackknife, spread};
use super::observe::Observation;
use super::offset::{Excitation, MIN_EXCITATION, OffsetEstimate, fit_set};
use crate::camera::stabilizers::Gain;

/// A focal-scale σ above this, relative, is not observable.
pub const OBSERVABLE_FOCAL_SIGMA: f64 = 0.03;
/// A focal scale within this of 1 is no finding (a profile's focal length is
/// rarely known better).
pub const FOCAL_TOLERANCE: f64 = 0.03;
/// The most observations the fits use.
const FOCAL_OBSERVATIONS: usize = 3000;

/// The footage's focal length over the lens's, as the pictures show it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FocalScaleEstimate {
    /// The factor with the gyro at its recorded scale.
    pub scale: f64,
    /// Its 1σ.
    pub sigma: f64,
    /// Whether the motion fixes it (σ ≤ [`OBSERVABLE_FOCAL_SIGMA`] × scale,
    /// the gyro's rate well above its noise) and no corrected stabilizer
    /// record confounds it.
    pub observable: bool,
    /// The factor with the gyro's scale free too, and its σ.
    pub joint_scale: f64,
    /// Its 1σ (large when the clip has too little roll to tell the two apart).
    pub joint_sigma: f64,
    /// The gyro's scale of that joint fit, and its σ.
    pub joint_gyro_scale: (f64, f64),
}

impl FocalScaleEstimate {
    /// Whether the lens's focal length is off by more than
    /// [`FOCAL_TOLERANCE`] and 4σ: the profile does not fit the footage.
    pub fn differs(&self) -> bool {
        let gap = (self.scale - 1.0).abs();
        self.observable && gap > FOCAL_TOLERANCE && gap > SIGNIFICANCE * self.sigma
    }
}

/// Fits the focal-length scale with the offset, from `offset`, within
/// ±`range_ms`. `None` with too few matches.
pub fn estimate_focal_scale(
    observations: &[Observation],
    ctx: &Context<'_>,
    offset: &OffsetEstimate,
    range_ms: f64,
) -> Option<FocalScaleEstimate> {
    let set = spread(
        &fit_set(observations, ctx.path, range_ms * 1e3 + 1e3),
        FOCAL_OBSERVATIONS,
    );
    if set.len() < 12 {
        return None;
    }
    let coarse = spread(&set, 1000);
    let start = [0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.15, 1.3, 1.45, 1.6, 1.8, 2.0]
        .into_iter()
        .map(|focal_scale| Model {
            focal_scale,
            ..ctx.start(offset.offset_ms * 1e3)
        })
        .map(|m| (cost(&coarse, ctx, &m), m))
        .min_by(|a, b| a.0.total_cmp(&b.0))?
        .1;
    let held = [Param::Offset, Param::FocalScale];
    let fitted = fit(&set, ctx, start, &held, 12)?;
    let jack = jackknife(&set, |rest| {
        fit(rest, ctx, fitted.model, &held, 4).map_or(vec![fitted.model.focal_scale], |f| {
            vec![f.model.focal_scale]
        })
    });
    let scale = fitted.model.focal_scale;
    let sigma = fitted.sigma(1).max(jack.map_or(0.0, |j| j[0]));
    let free = [Param::Offset, Param::FocalScale, Param::GyroScale];
    let joint = fit(&set, ctx, fitted.model, &free, 10)?;
    let joint_jack = jackknife(&set, |rest| {
        fit(rest, ctx, joint.model, &free, 4)
            .map_or(vec![joint.model.focal_scale, joint.model.gyro_scale], |f| {
                vec![f.model.focal_scale, f.model.gyro_scale]
            })
    });
    let jj = joint_jack.unwrap_or_else(|| vec![0.0, 0.0]);
    let excited = Excitation::of(&set, ctx.path).rate >= MIN_EXCITATION;
    // A stabilizer record whose gain had to be fitted trades against the
    // focal length (a shift of the picture looks like a turn seen through
    // another lens), as it does against the gyro's scale.
    let confounded = ctx.assumed.ois != Gain::RECORDED || ctx.assumed.ibis != Gain::RECORDED;
    Some(FocalScaleEstimate {
        scale,
        sigma,
        observable: excited && !confounded && sigma <= OBSERVABLE_FOCAL_SIGMA * scale.abs(),
        joint_scale: joint.model.focal_scale,
        joint_sigma: joint.sigma(1).max(jj[0]),
        joint_gyro_scale: (joint.model.gyro_scale, joint.sigma(2).max(jj[1])),
    })
}
