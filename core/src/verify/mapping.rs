//! The IMU axis mapping measured by the pictures: all 48 mappings fitted and
//! ranked, with the margin between the best and the next that says whether
//! the ranking can be trusted.

use super::model::Context;
use super::observe::Observation;
use super::offset::{CONFIDENT_MARGIN, OffsetEstimate, fit_offset};
use crate::camera::axes::AxisMapping;
use crate::camera::gyro::GyroPath;

/// One axis mapping's fit.
#[derive(Debug, Clone, PartialEq)]
pub struct MappingScore {
    /// The mapping (raw → body), as an `imu_orientation` string names it.
    pub mapping: AxisMapping,
    /// Its fitted offset.
    pub offset: OffsetEstimate,
}

/// The ranking of the 48 axis mappings.
#[derive(Debug, Clone, PartialEq)]
pub struct MappingRanking {
    /// Every mapping that could be fitted, best (lowest cost) first.
    pub scores: Vec<MappingScore>,
    /// The cost difference between the second and the best, in units of the
    /// best's residual variance.
    pub margin: f64,
    /// Whether the margin reaches [`CONFIDENT_MARGIN`] (and the best's offset is observable).
    pub confident: bool,
}

impl MappingRanking {
    /// The best mapping when it is confidently not `declared`.
    pub fn contradicts(&self, declared: AxisMapping) -> Option<AxisMapping> {
        let best = self.scores.first()?.mapping;
        (self.confident && best != declared).then_some(best)
    }
}

/// Fits every axis mapping to the raw gyro `raw` (time µs, raw deg/s) and ranks them.
pub fn rank_mappings(
    observations: &[Observation],
    raw: &[(f64, [f64; 3])],
    ctx: &Context<'_>,
    range_ms: f64,
    step_ms: f64,
) -> MappingRanking {
    let mut scores: Vec<MappingScore> = AxisMapping::all()
        .into_iter()
        .filter_map(|mapping| {
            let path = GyroPath::integrate(raw.iter().map(|&(t, r)| (t, mapping.apply(r))))?;
            let ctx = Context {
                path: &path,
                ..*ctx
            };
            let offset = fit_offset(observations, &ctx, (0.0, range_ms, step_ms), false)?;
            Some(MappingScore { mapping, offset })
        })
        .collect();
    scores.sort_by(|a, b| a.offset.cost.total_cmp(&b.offset.cost));
    let margin = match scores.as_slice() {
        [best, second, ..] => {
            (second.offset.cost - best.offset.cost) / best.offset.residual_variance.max(1e-12)
        }
        _ => 0.0,
    };
    let confident =
        margin >= CONFIDENT_MARGIN && scores.first().is_some_and(|s| s.offset.observable);
    MappingRanking {
        scores,
        margin,
        confident,
    }
}
