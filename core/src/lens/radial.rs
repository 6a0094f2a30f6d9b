//! Machinery shared by the radially symmetric models: a ray at angle θ from the
//! optical axis lands at normalized radius ρ(θ) along its azimuth. Projection is
//! closed form; the inverse is Newton's method on ρ(θ) = r, safeguarded by
//! bisection on the increasing branch `[0, radial limit]`.

use std::f64::consts::FRAC_PI_2;

use super::projection::Projection;

/// A radial profile ρ(θ) and its derivative.
pub trait RadialProfile {
    /// ρ(θ), the normalized image radius of a ray at angle θ (radians).
    fn rho(&self, theta: f64) -> f64;
    /// dρ/dθ.
    fn drho(&self, theta: f64) -> f64;
    /// The largest θ the model is defined for (π/2 for models in x/z, y/z; π otherwise).
    fn max_theta(&self) -> f64;

    /// θ with ρ(θ) = r on `[0, limit]` and the iterations it took (see [`invert`]).
    fn invert(&self, r: f64, limit: f64) -> Option<(f64, u32)> {
        invert(self, r, limit)
    }
}

/// Steps of the slope scan that looks for the radial limit.
const SCAN_STEPS: usize = 4096;

/// The radial limit: the first θ where ρ stops increasing, or the model's
/// maximum angle when it increases all the way (just short of π/2 for tan-based models).
pub fn radial_limit(p: &dyn RadialProfile) -> f64 {
    let max = p.max_theta();
    // tan-based models blow up at π/2; stay a hair inside.
    let end = if max <= FRAC_PI_2 {
        max * (1.0 - 1e-9)
    } else {
        max
    };
    if !(p.drho(0.0) > 0.0) {
        return 0.0;
    }
    let mut prev = 0.0;
    for i in 1..=SCAN_STEPS {
        let t = end * i as f64 / SCAN_STEPS as f64;
        let slope = p.drho(t);
        if !(slope > 0.0) || !p.rho(t).is_finite() {
            let (mut lo, mut hi) = (prev, t);
            for _ in 0..64 {
                let mid = 0.5 * (lo + hi);
                if p.drho(mid) > 0.0 && p.rho(mid).is_finite() {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            return lo;
        }
        prev = t;
    }
    end
}

/// θ with ρ(θ) = r on `[0, limit]`, and the iterations it took; `None` when r
/// is negative, not finite, or beyond ρ(limit). See [`solve_increasing`].
pub fn invert<P: RadialProfile + ?Sized>(p: &P, r: f64, limit: f64) -> Option<(f64, u32)> {
    if !(r >= 0.0) || !r.is_finite() {
        return None;
    }
    if r == 0.0 {
        return Some((0.0, 0));
    }
    let slope0 = p.drho(0.0);
    let guess = if slope0 > 0.0 {
        r / slope0
    } else {
        0.5 * limit
    };
    solve_increasing(&|t| p.rho(t), &|t| p.drho(t), r, limit, guess)
}

/// x in `[0, hi]` with f(x) = y for an increasing f with f(0) = 0: Newton's
/// method kept inside a shrinking bracket, falling back to bisection whenever a
/// Newton step would leave the bracket or not halve the error (the "rtsafe"
/// safeguard), so it always terminates. `None` when y is beyond f(hi) or
/// (never in practice) not converged in 100 iterations.
pub fn solve_increasing(
    f: &dyn Fn(f64) -> f64,
    df: &dyn Fn(f64) -> f64,
    y: f64,
    hi: f64,
    guess: f64,
) -> Option<(f64, u32)> {
    if !(f(hi) >= y) {
        return None;
    }
    let (mut lo, mut hi) = (0.0, hi);
    let mut x = guess.clamp(lo, hi);
    let mut step_before = hi - lo;
    let mut step = step_before;
    let tolerance = 1e-15 * hi.max(1.0);
    for i in 1..=100 {
        let e = f(x) - y;
        let d = df(x);
        if e == 0.0 {
            return Some((x, i));
        }
        if e < 0.0 {
            lo = x
        } else {
            hi = x
        }
        let leaves = ((x - hi) * d - e) * ((x - lo) * d - e) > 0.0;
        let slow = (2.0 * e).abs() > (step_before * d).abs();
        step_before = step;
        if leaves || slow || !(d > 0.0) {
            step = 0.5 * (hi - lo);
            x = lo + step;
        } else {
            step = e / d;
            x -= step;
        }
        if step.abs() <= tolerance || hi - lo <= tolerance {
            return Some((x, i));
        }
    }
    None
}

/// Projects a ray to a normalized image point: ρ(θ) along the ray's azimuth.
pub fn project<P: RadialProfile + ?Sized>(p: &P, ray: [f64; 3], limit: f64) -> Option<[f64; 2]> {
    let [x, y, z] = ray;
    let planar = x.hypot(y);
    let theta = planar.atan2(z);
    if theta > limit || !theta.is_finite() {
        return None;
    }
    if planar == 0.0 {
        return Some([0.0, 0.0]);
    }
    let rho = p.rho(theta);
    Some([rho * x / planar, rho * y / planar])
}

/// The unit ray of a normalized image point, and the iterations the inverse took.
pub fn unproject<P: RadialProfile + ?Sized>(
    p: &P,
    point: [f64; 2],
    limit: f64,
) -> Option<([f64; 3], u32)> {
    let r = point[0].hypot(point[1]);
    let (theta, iterations) = p.invert(r, limit)?;
    if r == 0.0 {
        return Some(([0.0, 0.0, 1.0], iterations));
    }
    let s = theta.sin() / r;
    Some(([point[0] * s, point[1] * s, theta.cos()], iterations))
}

/// A radially symmetric model: its profile, names, coefficients and cached radial
/// limit. Every such model is a [`Projection`] through the functions above.
pub trait RadialModel: RadialProfile + Send + Sync {
    /// The proto variant name.
    const NAME: &'static str;
    /// The Gyroflow lens-profile model id.
    const PROFILE_ID: &'static str;
    /// The coefficients in the proto's layout.
    fn coefficient_list(&self) -> Vec<f64>;
    /// The radial limit, computed once at construction.
    fn limit(&self) -> f64;
}

impl<T: RadialModel> Projection for T {
    fn name(&self) -> &'static str {
        T::NAME
    }
    fn profile_id(&self) -> &'static str {
        T::PROFILE_ID
    }
    fn coefficients(&self) -> Vec<f64> {
        self.coefficient_list()
    }
    fn project(&self, ray: [f64; 3]) -> Option<[f64; 2]> {
        project(self, ray, self.limit())
    }
    fn unproject(&self, point: [f64; 2]) -> Option<([f64; 3], u32)> {
        unproject(self, point, self.limit())
    }
    fn radial_limit(&self) -> f64 {
        self.limit()
    }
    fn radius(&self, theta: f64) -> f64 {
        self.rho(theta)
    }
}
