//! The outlier rule: a corner whose whitened distance passes
//! [`OUTLIER_SIGMAS`] × the residual scale (and [`OUTLIER_SIGMAS`] of its own
//! σ) is rejected, the scale being the kept corners' median distance over a
//! 2-D unit Gaussian's (so a few gross misses cannot hide behind the scale
//! they inflate); a view left with fewer than [`MIN_VIEW_CORNERS`] cannot fix
//! its own pose and is left out whole.

use nalgebra::DVector;

use super::problem::Seen;
use crate::dic::field::median;

/// A corner a rule rejects: its Mahalanobis distance beyond this many times
/// the fit's residual scale (and beyond this many σ of its own covariance).
pub const OUTLIER_SIGMAS: f64 = 5.0;

/// The fewest corners a view keeps after the outlier rule to stay in the fit
/// (its pose has six parameters).
pub const MIN_VIEW_CORNERS: usize = 6;

/// The median distance of a 2-D unit Gaussian from its centre, √(2 ln 2).
const RAYLEIGH_MEDIAN: f64 = 1.177_410_022_515_474_7;

/// The most rounds of rejection and refit.
pub(super) const REJECTION_ROUNDS: usize = 4;

/// The corners `keep` marks.
pub(super) fn kept_corners(all: &[Seen], keep: &[bool]) -> Vec<Seen> {
    all.iter()
        .zip(keep)
        .filter(|&(_, &k)| k)
        .map(|(s, _)| *s)
        .collect()
}

/// Which of `all` the rule keeps, given the residuals `r` (two whitened
/// components a corner) of a fit over the corners `keep` marks, among
/// `views` views.
pub(super) fn keep(all: &[Seen], r: &DVector<f64>, keep: &[bool], views: usize) -> Vec<bool> {
    let distance = |k: usize| r[2 * k].hypot(r[2 * k + 1]);
    let mut kept_distances: Vec<f64> = (0..all.len()).filter(|&k| keep[k]).map(distance).collect();
    let scale = median(&mut kept_distances).unwrap_or(f64::INFINITY) / RAYLEIGH_MEDIAN;
    let limit = OUTLIER_SIGMAS * scale.max(1.0);
    let mut next: Vec<bool> = (0..all.len()).map(|k| distance(k) <= limit).collect();
    for v in 0..views {
        let here = all
            .iter()
            .zip(&next)
            .filter(|&(s, &k)| k && s.view == v)
            .count();
        if here < MIN_VIEW_CORNERS {
            for (s, k) in all.iter().zip(next.iter_mut()) {
                if s.view == v {
                    *k = false;
                }
            }
        }
    }
    next
}
