//! The `GenericPolynomial` projection: `r(θ) = Σ cᵢ θ^(i+1)`, a dimensionless
//! normalized radius that each axis scales by its own pixel focal length.

/// `r(θ)`.
pub fn radius(c: &[f64], theta: f64) -> f64 {
    // Horner on θ·(c₀ + c₁θ + c₂θ² + …).
    theta * c.iter().rev().fold(0.0, |acc, &ci| acc * theta + ci)
}

/// `dr/dθ`.
pub fn slope(c: &[f64], theta: f64) -> f64 {
    c.iter()
        .enumerate()
        .rev()
        .fold(0.0, |acc, (i, &ci)| acc * theta + (i as f64 + 1.0) * ci)
}

/// Largest angle considered anywhere (a ray at 180° is behind the camera).
pub const MAX_THETA: f64 = std::f64::consts::PI;

/// The radial limit: the first angle in `(0, MAX_THETA]` where `r(θ)` stops
/// increasing, found by scanning the slope and refining by bisection.
/// `MAX_THETA` when it increases all the way.
pub fn radial_limit(c: &[f64]) -> f64 {
    const STEPS: usize = 2048;
    if slope(c, 0.0) <= 0.0 {
        return 0.0;
    }
    let mut prev = 0.0;
    for i in 1..=STEPS {
        let t = MAX_THETA * i as f64 / STEPS as f64;
        if slope(c, t) <= 0.0 {
            let (mut lo, mut hi) = (prev, t);
            for _ in 0..60 {
                let mid = (lo + hi) / 2.0;
                if slope(c, mid) > 0.0 {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            return lo;
        }
        prev = t;
    }
    MAX_THETA
}

/// θ with `r(θ) = r` on the increasing branch `[0, limit]`, by Newton's method
/// safeguarded with bisection; `None` when `r` lies beyond what the branch reaches.
pub fn inverse(c: &[f64], r: f64, limit: f64) -> Option<f64> {
    if r < 0.0 || !r.is_finite() {
        return None;
    }
    if r == 0.0 {
        return Some(0.0);
    }
    if radius(c, limit) < r {
        return None;
    }
    let (mut lo, mut hi) = (0.0, limit);
    let mut theta = (r / c.first().copied().unwrap_or(1.0).max(1e-9)).clamp(lo, hi);
    for _ in 0..100 {
        let f = radius(c, theta) - r;
        if f.abs() < 1e-14 {
            return Some(theta);
        }
        if f > 0.0 {
            hi = theta
        } else {
            lo = theta
        }
        let d = slope(c, theta);
        let next = theta - f / d;
        theta = if d > 0.0 && next > lo && next < hi {
            next
        } else {
            (lo + hi) / 2.0
        };
        if hi - lo < 1e-15 {
            break;
        }
    }
    Some(theta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equidistant_is_the_identity() {
        let c = [1.0];
        assert_eq!(radius(&c, 0.7), 0.7);
        assert_eq!(inverse(&c, 0.7, radial_limit(&c)), Some(0.7));
    }

    #[test]
    fn tan_series_matches_tan_for_small_angles() {
        let c = [1.0, 0.0, 1.0 / 3.0, 0.0, 2.0 / 15.0, 0.0, 17.0 / 315.0];
        // The first omitted term is 62/2835·θ⁹; the rest of the tail is smaller.
        for t in [0.01f64, 0.1, 0.3] {
            let bound = 2.0 * 62.0 / 2835.0 * t.powi(9);
            assert!((radius(&c, t) - t.tan()).abs() < bound, "{t}");
        }
    }

    #[test]
    fn radial_limit_of_a_turning_polynomial_is_where_the_slope_vanishes() {
        // r = θ − θ³/3 has r' = 1 − θ² = 0 at θ = 1.
        let c = [1.0, 0.0, -1.0 / 3.0];
        assert!((radial_limit(&c) - 1.0).abs() < 1e-9);
        assert!(inverse(&c, 0.7, radial_limit(&c)).is_none());
        let t = inverse(&c, 0.5, radial_limit(&c)).unwrap();
        assert!((radius(&c, t) - 0.5).abs() < 1e-12);
    }
}
