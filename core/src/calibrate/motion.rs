//! A video's views in time, for a rolling-shutter camera: each line of a
//! frame is read at its own instant, so a board moving before the camera is
//! seen at a different pose on every line. As Kalibr's rolling-shutter
//! calibration does (after Oth et al., CVPR 2013), the board's pose is a
//! smooth function of time and each corner is projected at its own line's
//! instant, the line delay fitted with the lens. Here the function is local:
//! each frame's pose is a knot, and within a frame the pose follows the
//! polynomial through the frame's knot and its neighbours' in the same run
//! of consecutive frames (a quadratic through three, a line through two), in
//! the tangent space of the frame's own rotation.

use nalgebra::{Rotation3, Vector3};

use crate::camera::timing::ReadoutOrder;

/// When each view was taken and how its lines were read.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// Each view's frame time, s (one clock; only differences matter).
    pub times_s: Vec<f64>,
    /// The frame period, s.
    pub period_s: f64,
    /// The order the sensor reads lines in (a negative line delay fitted
    /// means the other way).
    pub order: ReadoutOrder,
}

impl Timing {
    /// The timing of the views `indices` pick, in that order.
    pub fn subset(&self, indices: &[usize]) -> Self {
        Self {
            times_s: indices.iter().map(|&k| self.times_s[k]).collect(),
            period_s: self.period_s,
            order: self.order,
        }
    }

    /// The runs of consecutive frames: views (by index) whose times follow
    /// each other by at most 1.5 frame periods, each run in time order,
    /// runs in order of their first view.
    pub fn runs(&self) -> Vec<Vec<usize>> {
        let mut order: Vec<usize> = (0..self.times_s.len()).collect();
        order.sort_by(|&a, &b| self.times_s[a].total_cmp(&self.times_s[b]));
        let period = self.period_s;
        let mut runs: Vec<Vec<usize>> = Vec::new();
        for k in order {
            match runs.last_mut() {
                Some(run)
                    if run
                        .last()
                        .is_some_and(|&p| self.times_s[k] - self.times_s[p] <= 1.5 * period) =>
                {
                    run.push(k)
                }
                _ => runs.push(vec![k]),
            }
        }
        runs.sort_by_key(|r| r[0]);
        runs
    }
}

/// The units views are left out in: each view alone, or with `timing`
/// each run of consecutive frames (a long run in pieces of [`KNOTS`]).
pub(super) fn units(views: usize, timing: Option<&Timing>) -> Vec<Vec<usize>> {
    match timing {
        Some(t) if t.times_s.len() == views => t
            .runs()
            .iter()
            .flat_map(|run| run.chunks(KNOTS).map(<[usize]>::to_vec))
            .collect(),
        _ => (0..views).map(|k| vec![k]).collect(),
    }
}

/// The most knots a view's motion is interpolated through: a polynomial of
/// degree four, whose velocity errs by (ωh)⁴/30 of a motion at ω rad/s
/// sampled every h s (a quadratic's by (ωh)²/6: 0.2 % of the readout on a
/// board swung at 0.5 Hz and filmed at 30 fps, as rendered).
pub const KNOTS: usize = 5;

/// How each view's pose moves within its frame: the knots (views) it is
/// interpolated from and their times relative to the view's own.
#[derive(Debug, Clone)]
pub(super) struct Motion {
    /// Per view: its knots, itself first, with their times from its own, s.
    knots: Vec<Vec<(usize, f64)>>,
}

impl Motion {
    /// The knots of every view of `timing`: itself and up to
    /// [`KNOTS`] − 1 of the nearest in time of its run.
    pub(super) fn new(timing: &Timing) -> Self {
        let mut knots = vec![Vec::new(); timing.times_s.len()];
        for run in timing.runs() {
            for (at, &view) in run.iter().enumerate() {
                // The window of (up to) KNOTS in the run that centres on it.
                let first = at
                    .saturating_sub(KNOTS / 2)
                    .min(run.len().saturating_sub(KNOTS));
                let window = &run[first..(first + KNOTS).min(run.len())];
                let t0 = timing.times_s[view];
                let mut mine = vec![(view, 0.0)];
                mine.extend(
                    window
                        .iter()
                        .filter(|&&k| k != view)
                        .map(|&k| (k, timing.times_s[k] - t0)),
                );
                knots[view] = mine;
            }
        }
        Self { knots }
    }

    /// The views `view`'s pose is interpolated from, itself first.
    pub(super) fn knots(&self, view: usize) -> impl Iterator<Item = usize> + '_ {
        self.knots.get(view).into_iter().flatten().map(|&(k, _)| k)
    }

    /// How many views have a neighbour to move towards.
    pub(super) fn moving_views(&self) -> usize {
        self.knots.iter().filter(|k| k.len() > 1).count()
    }

    /// The pose of `view` at `tau` s from its frame time, given each
    /// view's knot pose by `pose`.
    pub(super) fn pose_at(
        &self,
        view: usize,
        tau: f64,
        pose: impl Fn(usize) -> (Rotation3<f64>, Vector3<f64>),
    ) -> (Rotation3<f64>, Vector3<f64>) {
        let (r0, t0) = pose(view);
        let Some(knots) = self.knots.get(view).filter(|k| k.len() > 1) else {
            return (r0, t0);
        };
        let mut turn = Vector3::zeros();
        let mut shift = Vector3::zeros();
        for (j, &(k, tk)) in knots.iter().enumerate() {
            // The Lagrange basis polynomial of knot j at tau.
            let weight: f64 = knots
                .iter()
                .enumerate()
                .filter(|&(i, _)| i != j)
                .map(|(_, &(_, ti))| (tau - ti) / (tk - ti))
                .product();
            let (rk, tk_m) = if k == view { (r0, t0) } else { pose(k) };
            turn += weight * (r0.inverse() * rk).scaled_axis();
            shift += weight * tk_m;
        }
        (r0 * Rotation3::new(turn), shift)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timing(times: &[f64]) -> Timing {
        Timing {
            times_s: times.to_vec(),
            period_s: 1.0 / 30.0,
            order: ReadoutOrder {
                vertical: true,
                reversed: false,
            },
        }
    }

    #[test]
    fn runs_are_frames_a_period_apart() {
        let t = timing(&[0.0, 1.0 / 30.0, 2.0 / 30.0, 1.0, 1.0 + 1.0 / 30.0, 2.0]);
        assert_eq!(t.runs(), vec![vec![0, 1, 2], vec![3, 4], vec![5]]);
        // Out of order in, in time order out.
        let t = timing(&[2.0 / 30.0, 0.0, 1.0 / 30.0]);
        assert_eq!(t.runs(), vec![vec![1, 2, 0]]);
    }

    #[test]
    fn a_quadratic_path_is_followed_exactly_between_its_knots() {
        // A rotation about one axis and a translation, both quadratic in
        // time: the local quadratic through three knots is exact.
        let angle = |t: f64| 0.1 + 2.0 * t - 5.0 * t * t;
        let place = |t: f64| Vector3::new(0.1 + t, -0.2 * t * t, 0.5 + 3.0 * t);
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        let times = [0.0, 1.0 / 30.0, 2.0 / 30.0];
        let motion = Motion::new(&timing(&times));
        let pose = |k: usize| (Rotation3::new(axis * angle(times[k])), place(times[k]));
        for (view, time) in times.iter().enumerate() {
            for tau in [-0.01, 0.004, 0.012] {
                let (r, t) = motion.pose_at(view, tau, pose);
                let at = time + tau;
                let truth = Rotation3::new(axis * angle(at));
                assert!(
                    (r.inverse() * truth).angle() < 1e-12,
                    "view {view} tau {tau}"
                );
                assert!((t - place(at)).norm() < 1e-12, "view {view} tau {tau}");
            }
        }
        // A view alone does not move.
        let alone = Motion::new(&timing(&[0.0, 5.0]));
        assert_eq!(alone.moving_views(), 0);
        let (r, _) = alone.pose_at(0, 0.01, pose);
        assert!((r.inverse() * pose(0).0).angle() < 1e-15);
    }
}
