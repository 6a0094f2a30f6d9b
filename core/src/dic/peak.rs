//! The sub-pixel peak of a correlation surface (thesis chapter 8): crop the
//! surface around its global maximum, keep the points above a threshold, fit a
//! quadratic surface by least squares and take its stationary point.
//!
//! **The fit.** With the points (xᵢ, yᵢ, Rᵢ) relative to the integer maximum and
//! the basis φ = (x², x, y², y, 1) (the thesis's eq. 8.1) or φ = (x², x, y², y, xy, 1)
//! (the full quadratic, needed when the peak's axes are not the image axes), the
//! coefficients are a = M⁻¹c with M = Σ φᵢφᵢᵀ and c = Σ Rᵢφᵢ. (The thesis's eq. 8.2
//! prints M with Σxᵢ² in the top-left corner and n² in the bottom-right; from
//! M = Σ φφᵀ they are Σxᵢ⁴ and n.)
//!
//! **The stationary point** solves H·p = −g with the Hessian
//! H = [[2a₀, a₄], [a₄, 2a₂]] and g = (a₁, a₃) (a₄ = 0 for the five-term fit, which
//! gives the thesis's x = −a₁/2a₀, y = −a₃/2a₂). It is a maximum when H is negative
//! definite; otherwise the fit is refused.
//!
//! **The covariance.** The least-squares coefficients have covariance s²·M⁻¹,
//! where s² = Σ(Rᵢ − φᵢ·a)²/(n − k) is the residual variance of the k-term fit
//! (the thesis's V = A·M⁻¹·Aᵀ, eq. 8.10, omits s² and so is not a covariance: it
//! has the units of 1/R²). Propagating through p(a) with the Jacobian A = ∂p/∂a,
//! from differentiating H·p = −g: ∂p/∂aⱼ = −H⁻¹·(∂H/∂aⱼ·p + ∂g/∂aⱼ), gives
//! Cov(p) = s²·A·M⁻¹·Aᵀ.
//!
//! This covariance describes how well the surface's samples pin the quadratic's
//! summit. It is only as honest as the quadratic model of the surface: a real
//! correlation peak is not a paraboloid, so its residuals are mostly model error,
//! correlated between neighbouring points, and the position is biased toward
//! whole pixels (peak-locking).

use nalgebra::{DMatrix, DVector, Matrix2, Vector2};

use super::surface::Surface;

/// The quadratic fitted to the peak.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Quadratic {
    /// R = a₀x² + a₁x + a₂y² + a₃y + a₄ (the thesis's eq. 8.1).
    FiveTerm,
    /// R = a₀x² + a₁x + a₂y² + a₃y + a₄xy + a₅.
    #[default]
    SixTerm,
}

impl Quadratic {
    fn terms(self) -> usize {
        match self {
            Quadratic::FiveTerm => 5,
            Quadratic::SixTerm => 6,
        }
    }

    /// The basis φ(x, y).
    fn basis(self, x: f64, y: f64) -> Vec<f64> {
        match self {
            Quadratic::FiveTerm => vec![x * x, x, y * y, y, 1.0],
            Quadratic::SixTerm => vec![x * x, x, y * y, y, x * y, 1.0],
        }
    }
}

/// A fitted peak.
#[derive(Debug, Clone, PartialEq)]
pub struct PeakFit {
    /// Stationary point relative to the points' origin, px.
    pub position: [f64; 2],
    /// Its covariance, px².
    pub covariance: [[f64; 2]; 2],
    /// The quadratic's coefficients, in the order of [`Quadratic`]'s formula.
    pub coefficients: Vec<f64>,
    /// The fit's residual variance s².
    pub residual_variance: f64,
    /// Points fitted.
    pub points: usize,
}

/// Why no peak could be fitted.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PeakError {
    /// Fewer points than the fit needs (and one more, for a residual variance).
    #[error("{got} points above the threshold, the fit needs at least {needed}")]
    TooFewPoints {
        /// Points available.
        got: usize,
        /// Points needed.
        needed: usize,
    },
    /// The points do not determine the quadratic.
    #[error("the points do not determine the quadratic (singular normal matrix)")]
    Singular,
    /// The fitted quadratic has no maximum.
    #[error("the fitted surface has no maximum (its Hessian is not negative definite)")]
    NotAMaximum,
}

/// M = Σ φφᵀ and c = Σ Rφ of the points.
pub fn normal_equations(
    points: &[(f64, f64, f64)],
    model: Quadratic,
) -> (DMatrix<f64>, DVector<f64>) {
    let k = model.terms();
    let mut m = DMatrix::zeros(k, k);
    let mut c = DVector::zeros(k);
    for &(x, y, r) in points {
        let phi = DVector::from_vec(model.basis(x, y));
        m += &phi * phi.transpose();
        c += &phi * r;
    }
    (m, c)
}

/// Fits `model` to the points (x, y, R) and returns its maximum with covariance.
pub fn fit(points: &[(f64, f64, f64)], model: Quadratic) -> Result<PeakFit, PeakError> {
    let k = model.terms();
    if points.len() <= k {
        return Err(PeakError::TooFewPoints {
            got: points.len(),
            needed: k + 1,
        });
    }
    let (m, c) = normal_equations(points, model);
    let m_inv = m.clone().try_inverse().ok_or(PeakError::Singular)?;
    let a = &m_inv * c;
    let (a0, a1, a2, a3) = (a[0], a[1], a[2], a[3]);
    let a4 = if model == Quadratic::SixTerm {
        a[4]
    } else {
        0.0
    };
    let h = Matrix2::new(2.0 * a0, a4, a4, 2.0 * a2);
    if !(a0 < 0.0 && h.determinant() > 0.0) {
        return Err(PeakError::NotAMaximum);
    }
    let h_inv = h.try_inverse().ok_or(PeakError::NotAMaximum)?;
    let p = -h_inv * Vector2::new(a1, a3);
    let rss: f64 = points
        .iter()
        .map(|&(x, y, r)| {
            let phi = model.basis(x, y);
            let fitted: f64 = phi.iter().zip(a.iter()).map(|(u, v)| u * v).sum();
            (r - fitted).powi(2)
        })
        .sum();
    let s2 = rss / (points.len() - k) as f64;
    // ∂p/∂aⱼ = −H⁻¹(∂H/∂aⱼ·p + ∂g/∂aⱼ).
    let mut jac = DMatrix::zeros(2, k);
    let columns = [
        Vector2::new(2.0 * p.x, 0.0),
        Vector2::new(1.0, 0.0),
        Vector2::new(0.0, 2.0 * p.y),
        Vector2::new(0.0, 1.0),
        Vector2::new(p.y, p.x),
    ];
    for (j, v) in columns.iter().enumerate().take(4) {
        jac.set_column(j, &(-h_inv * v));
    }
    if model == Quadratic::SixTerm {
        jac.set_column(4, &(-h_inv * columns[4]));
    }
    let cov = &jac * &m_inv * jac.transpose() * s2;
    Ok(PeakFit {
        position: [p.x, p.y],
        covariance: [[cov[(0, 0)], cov[(0, 1)]], [cov[(1, 0)], cov[(1, 1)]]],
        coefficients: a.iter().copied().collect(),
        residual_variance: s2,
        points: points.len(),
    })
}

/// The surface's sub-pixel peak: the points within `half` of its maximum whose
/// values reach `threshold`, fitted by `model`; the position is a displacement
/// in px (the surface's own coordinates).
pub fn surface_peak(
    surface: &Surface,
    half: i64,
    threshold: f32,
    model: Quadratic,
) -> Result<PeakFit, PeakError> {
    let Some((_, mx, my)) = surface.maximum() else {
        return Err(PeakError::TooFewPoints {
            got: 0,
            needed: model.terms() + 1,
        });
    };
    let mut points = Vec::new();
    for dy in -half..=half {
        for dx in -half..=half {
            if let Some(v) = surface
                .at(mx + dx, my + dy)
                .filter(|v| v.is_finite() && *v >= threshold)
            {
                points.push((dx as f64, dy as f64, f64::from(v)));
            }
        }
    }
    let mut peak = fit(&points, model)?;
    peak.position = [peak.position[0] + mx as f64, peak.position[1] + my as f64];
    Ok(peak)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::Noise;

    fn grid(half: i64, f: impl Fn(f64, f64) -> f64) -> Vec<(f64, f64, f64)> {
        let mut v = Vec::new();
        for y in -half..=half {
            for x in -half..=half {
                let (x, y) = (x as f64, y as f64);
                v.push((x, y, f(x, y)));
            }
        }
        v
    }

    #[test]
    fn the_normal_matrix_has_the_fourth_moment_and_n_in_its_corners() {
        // On a 5 × 5 grid Σx⁴ = 170 and Σx² = 50 differ, and n = 25 is not n² = 625.
        let (m, _) = normal_equations(&grid(2, |_, _| 0.0), Quadratic::FiveTerm);
        assert_eq!(m[(0, 0)], 5.0 * (16.0 + 1.0 + 0.0 + 1.0 + 16.0), "Σx⁴");
        assert_eq!(m[(0, 4)], 50.0, "Σx²");
        assert_eq!(m[(4, 4)], 25.0, "n");
    }

    #[test]
    fn an_exact_quadratic_gives_its_summit_and_no_uncertainty() {
        let (px, py) = (0.31, -0.42);
        let pts = grid(2, |x, y| {
            0.95 - 0.08 * (x - px).powi(2) - 0.05 * (y - py).powi(2)
        });
        for model in [Quadratic::FiveTerm, Quadratic::SixTerm] {
            let f = fit(&pts, model).unwrap();
            assert!((f.position[0] - px).abs() < 1e-12 && (f.position[1] - py).abs() < 1e-12);
            assert!(f.covariance[0][0].abs() < 1e-20);
        }
    }

    #[test]
    fn a_tilted_peak_needs_the_cross_term() {
        let (px, py) = (0.2, 0.35);
        // A peak whose axes are turned 30° from the image axes.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let pts = grid(2, |x, y| {
            let (u, v) = ((x - px) * c + (y - py) * s, -(x - px) * s + (y - py) * c);
            1.0 - 0.12 * u * u - 0.03 * v * v
        });
        let six = fit(&pts, Quadratic::SixTerm).unwrap();
        assert!((six.position[0] - px).abs() < 1e-12 && (six.position[1] - py).abs() < 1e-12);
        let five = fit(&pts, Quadratic::FiveTerm).unwrap();
        let miss = (five.position[0] - px).hypot(five.position[1] - py);
        assert!(
            miss > 0.05,
            "the five-term fit cannot follow a tilted peak: {miss}"
        );
    }

    #[test]
    fn the_predicted_covariance_matches_the_scatter_of_noisy_fits() {
        let (px, py, sigma) = (0.15, -0.25, 0.004);
        let mut noise = Noise(9);
        let mut gauss = || {
            let u1 = (noise.next_unit() * 0.5 + 0.5).max(1e-300);
            let u2 = noise.next_unit() * 0.5 + 0.5;
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        };
        for model in [Quadratic::FiveTerm, Quadratic::SixTerm] {
            let trials = 3000;
            let (mut xs, mut ys, mut predicted) = (Vec::new(), Vec::new(), [0.0; 2]);
            for _ in 0..trials {
                let pts: Vec<_> = grid(2, |x, y| {
                    1.0 - 0.1 * (x - px).powi(2) - 0.07 * (y - py).powi(2)
                })
                .into_iter()
                .map(|(x, y, r)| (x, y, r + sigma * gauss()))
                .collect();
                let f = fit(&pts, model).unwrap();
                xs.push(f.position[0]);
                ys.push(f.position[1]);
                predicted[0] += f.covariance[0][0] / trials as f64;
                predicted[1] += f.covariance[1][1] / trials as f64;
            }
            let var = |v: &[f64]| {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64
            };
            for (k, v) in [var(&xs), var(&ys)].into_iter().enumerate() {
                let ratio = v / predicted[k];
                assert!(
                    (0.85..1.15).contains(&ratio),
                    "{model:?} axis {k}: scatter/predicted = {ratio:.3}"
                );
            }
        }
    }

    #[test]
    fn flat_and_saddle_points_are_refused() {
        assert!(matches!(
            fit(&grid(1, |_, _| 0.5), Quadratic::SixTerm),
            Err(PeakError::NotAMaximum | PeakError::Singular)
        ));
        assert_eq!(
            fit(&grid(2, |x, y| x * x - y * y), Quadratic::SixTerm),
            Err(PeakError::NotAMaximum)
        );
        assert!(matches!(
            fit(&grid(1, |x, _| -x * x)[..5], Quadratic::SixTerm),
            Err(PeakError::TooFewPoints { .. })
        ));
    }
}
