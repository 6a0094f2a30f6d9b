//! One robust Gauss–Newton solver for the fits that weigh matched points:
//! each observation gives a 2-D residual and its information matrix W (the
//! inverse of its covariance), the cost is Σ c²·ln(1 + d²/c²) with
//! d² = eᵀWe (a Cauchy loss, so wrong matches and moving objects do not
//! pull), and the steps are Gauss–Newton's on the re-weighted squares with
//! central-difference Jacobians, run over the observations in parallel. The
//! parameters' covariance is s²·(JᵀWJ)⁻¹, s² the weighted residual variance,
//! so a covariance that is too small, or a model that does not fit, widens
//! it instead of hiding. (The calibration's joint fit of a lens and every
//! view's pose, a large sparse problem, uses the `levenberg-marquardt` crate.)

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

/// How one parameter is stepped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// The central-difference step.
    pub step: f64,
    /// The largest step one iteration takes.
    pub limit: f64,
    /// A step below this has converged.
    pub tolerance: f64,
}

/// What a fit ends with.
#[derive(Debug, Clone)]
pub struct Solution<S> {
    /// The parameters at the end.
    pub state: S,
    /// Their covariance, s²·(JᵀWJ)⁻¹ at the last iterate.
    pub covariance: DMatrix<f64>,
    /// The weighted residual variance s² (1 when the covariances are honest and the model fits).
    pub residual_variance: f64,
    /// Observations the model could place.
    pub used: usize,
}

/// `aᵀ W b` for 2-vectors.
pub fn quadratic(w: &[[f64; 2]; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * (w[0][0] * b[0] + w[0][1] * b[1]) + a[1] * (w[1][0] * b[0] + w[1][1] * b[1])
}

/// An observation's residual under a state and its information matrix;
/// `None` when the state cannot place it.
pub type ResidualFn<'a, O, S> = dyn Fn(&O, &S) -> Option<([f64; 2], [[f64; 2]; 2])> + Sync + 'a;

/// The problem a robust fit solves: the observations, how the parameters of
/// a state `S` are read and written, and each observation's residual.
pub struct Robust<'a, O, S> {
    /// The observations.
    pub observations: &'a [O],
    /// One [`Axis`] per parameter.
    pub axes: &'a [Axis],
    /// The Cauchy loss's scale, in σ.
    pub cauchy_scale: f64,
    /// Parameter `k` of a state.
    pub get: &'a (dyn Fn(&S, usize) -> f64 + Sync),
    /// Sets parameter `k` of a state (it may clamp the value).
    pub set: &'a (dyn Fn(&mut S, usize, f64) + Sync),
    /// An observation's residual under a state, and its information matrix;
    /// `None` when the state cannot place it.
    pub residual: &'a ResidualFn<'a, O, S>,
}

impl<O: Sync, S: Copy + Send + Sync> Robust<'_, O, S> {
    /// Gauss–Newton with Cauchy weights w = 1 / (1 + d²/c²) from `start`, at
    /// most `iterations` steps (each clamped to its axis's limit) until every
    /// step is within its tolerance. `None` when fewer than `at_least`
    /// observations can be placed or the system is singular.
    pub fn solve(&self, start: S, iterations: usize, at_least: usize) -> Option<Solution<S>> {
        let c2 = self.cauchy_scale * self.cauchy_scale;
        let p = self.axes.len();
        let mut state = start;
        let mut last = None;
        for _ in 0..iterations.max(1) {
            let at = |k: usize, dv: f64| {
                let mut s = state;
                (self.set)(&mut s, k, (self.get)(&state, k) + dv);
                s
            };
            let shifted: Vec<(S, S, f64)> = (0..p)
                .map(|k| {
                    let h = self.axes[k].step;
                    (at(k, h), at(k, -h), h)
                })
                .collect();
            // JᵀWJ (p × p, row-major), JᵀWe, Σ w·d², n.
            let zero = || (vec![0.0; p * p], vec![0.0; p], 0.0, 0.0);
            let (h, g, wd2, n) = self
                .observations
                .par_iter()
                .filter_map(|o| {
                    let (e, w) = (self.residual)(o, &state)?;
                    let mut j = Vec::with_capacity(p);
                    for (plus, minus, h) in &shifted {
                        let (a, _) = (self.residual)(o, plus)?;
                        let (b, _) = (self.residual)(o, minus)?;
                        j.push([(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h)]);
                    }
                    let d2 = quadratic(&w, e, e);
                    let weight = 1.0 / (1.0 + d2 / c2);
                    let mut h = vec![0.0; p * p];
                    let mut g = vec![0.0; p];
                    for r in 0..p {
                        g[r] = weight * quadratic(&w, j[r], e);
                        for c in 0..p {
                            h[r * p + c] = weight * quadratic(&w, j[r], j[c]);
                        }
                    }
                    Some((h, g, weight * d2, 1.0))
                })
                .reduce(zero, |mut a, b| {
                    a.0.iter_mut().zip(&b.0).for_each(|(x, y)| *x += y);
                    a.1.iter_mut().zip(&b.1).for_each(|(x, y)| *x += y);
                    (a.0, a.1, a.2 + b.2, a.3 + b.3)
                });
            if n < at_least as f64 {
                return None;
            }
            let hessian = DMatrix::from_row_slice(p, p, &h);
            let inverse = hessian.try_inverse()?;
            let step = -(&inverse * DVector::from_vec(g));
            let s2 = wd2 / (n - p as f64).max(1.0);
            last = Some((inverse * s2, s2, n as usize));
            let mut converged = true;
            for (k, axis) in self.axes.iter().enumerate() {
                let v = (self.get)(&state, k) + step[k].clamp(-axis.limit, axis.limit);
                (self.set)(&mut state, k, v);
                converged &= step[k].abs() < axis.tolerance;
            }
            if converged {
                break;
            }
        }
        let (covariance, residual_variance, used) = last?;
        Some(Solution {
            state,
            covariance,
            residual_variance,
            used,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_through_points_with_one_gross_outlier_is_found() {
        // y = 2x + 1 sampled with unit σ, one point 50σ off: the Cauchy loss
        // leaves it out, and the covariance is the textbook one.
        let mut points: Vec<[f64; 2]> = (0..40)
            .map(|i| [f64::from(i), 2.0 * f64::from(i) + 1.0])
            .collect();
        points[7][1] += 50.0;
        let axes = [Axis {
            step: 1e-3,
            limit: 1e3,
            tolerance: 1e-10,
        }; 2];
        let problem = Robust {
            observations: &points,
            axes: &axes,
            cauchy_scale: 3.0,
            get: &|s: &[f64; 2], k| s[k],
            set: &|s: &mut [f64; 2], k, v| s[k] = v,
            residual: &|p: &[f64; 2], s: &[f64; 2]| {
                Some(([s[0] * p[0] + s[1] - p[1], 0.0], [[1.0, 0.0], [0.0, 1.0]]))
            },
        };
        let fit = problem.solve([0.0, 0.0], 30, 3).expect("a fit");
        assert!((fit.state[0] - 2.0).abs() < 1e-3, "{:?}", fit.state);
        assert!((fit.state[1] - 1.0).abs() < 2e-2, "{:?}", fit.state);
        assert_eq!(fit.used, 40);
        assert!(fit.covariance[(0, 0)] > 0.0);
        assert!(problem.solve([0.0, 0.0], 30, 41).is_none(), "too few");
    }
}
