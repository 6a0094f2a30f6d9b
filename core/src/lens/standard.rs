//! `OpenCVStandard`: OpenCV's radial (rational), tangential, thin-prism and
//! tilted-sensor model, with OpenCV's coefficient order
//! `(k₁, k₂, p₁, p₂[, k₃[, k₄, k₅, k₆[, s₁, s₂, s₃, s₄[, τx, τy]]]])` for 4, 5, 8,
//! 12 and 14 coefficients. (The proto writes the 12- and 14-element layouts as
//! "k₁..k₆, p₁, p₂, s₁..s₄"; both describe OpenCV's `distCoeffs`, whose actual
//! order keeps p₁, p₂ third and fourth, so that every shorter layout is a prefix.)
//!
//! On a = x/z, b = y/z, r² = a² + b²:
//! a' = a·R + 2p₁ab + p₂(r² + 2a²) + s₁r² + s₂r⁴,
//! b' = b·R + p₁(r² + 2b²) + 2p₂ab + s₃r² + s₄r⁴,
//! R = (1 + k₁r² + k₂r⁴ + k₃r⁶)/(1 + k₄r² + k₅r⁴ + k₆r⁶), then the tilt
//! projection of `cv::computeTiltProjectionMatrix(τx, τy)`.

use super::projection::Projection;
use super::radial::{self, RadialProfile};

/// The OpenCV standard model with every coefficient (missing ones are zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Standard {
    /// k₁..k₆.
    pub k: [f64; 6],
    /// p₁, p₂.
    pub p: [f64; 2],
    /// s₁..s₄.
    pub s: [f64; 4],
    /// τx, τy in radians.
    pub tau: [f64; 2],
    /// How many coefficients the model was given (4, 5, 8, 12 or 14).
    pub count: usize,
    tilt: [[f64; 3]; 3],
    limit: f64,
}

/// The radial part alone, as a profile in θ.
struct RadialPart<'a>(&'a Standard);

impl RadialProfile for RadialPart<'_> {
    fn rho(&self, theta: f64) -> f64 {
        let r = theta.tan();
        r * self.0.radial_factor(r * r)
    }
    fn drho(&self, theta: f64) -> f64 {
        // dρ/dθ by a central difference of ρ(r) times sec²θ: ρ is a ratio of
        // polynomials whose closed-form derivative buys nothing here.
        let r = theta.tan();
        let h = 1e-6 * r.max(1e-3);
        let f = |r: f64| r * self.0.radial_factor(r * r);
        (f(r + h) - f((r - h).max(0.0))) / (r + h - (r - h).max(0.0)) / theta.cos().powi(2)
    }
    fn max_theta(&self) -> f64 {
        std::f64::consts::FRAC_PI_2
    }
}

fn mat_mul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, cell) in row.iter_mut().enumerate() {
            *cell = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    out
}

/// `cv::computeTiltProjectionMatrix`.
fn tilt_matrix(tau_x: f64, tau_y: f64) -> [[f64; 3]; 3] {
    let (sx, cx) = tau_x.sin_cos();
    let (sy, cy) = tau_y.sin_cos();
    let rot_x = [[1.0, 0.0, 0.0], [0.0, cx, sx], [0.0, -sx, cx]];
    let rot_y = [[cy, 0.0, -sy], [0.0, 1.0, 0.0], [sy, 0.0, cy]];
    let rot = mat_mul(rot_y, rot_x);
    let proj_z = [
        [rot[2][2], 0.0, -rot[0][2]],
        [0.0, rot[2][2], -rot[1][2]],
        [0.0, 0.0, 1.0],
    ];
    mat_mul(proj_z, rot)
}

impl Standard {
    /// The model from OpenCV's `distCoeffs` (4, 5, 8, 12 or 14 values); `None` for another count.
    pub fn new(c: &[f64]) -> Option<Self> {
        if ![4, 5, 8, 12, 14].contains(&c.len()) {
            return None;
        }
        let at = |i: usize| c.get(i).copied().unwrap_or(0.0);
        let mut m = Self {
            k: [at(0), at(1), at(4), at(5), at(6), at(7)],
            p: [at(2), at(3)],
            s: [at(8), at(9), at(10), at(11)],
            tau: [at(12), at(13)],
            count: c.len(),
            tilt: tilt_matrix(at(12), at(13)),
            limit: 0.0,
        };
        m.limit = m.injective_limit(radial::radial_limit(&RadialPart(&m)));
        Some(m)
    }

    /// The largest angle below `radial_limit` up to which the full map (with
    /// tangential, prism and tilt terms) stays locally invertible along every
    /// azimuth: the Jacobian determinant of (a, b) → (a', b') stays positive.
    /// Past it the model folds over and a pixel has more than one ray.
    fn injective_limit(&self, radial_limit: f64) -> f64 {
        const ANGLES: usize = 256;
        const AZIMUTHS: usize = 16;
        if self.p == [0.0; 2] && self.s == [0.0; 4] && self.tau == [0.0; 2] {
            return radial_limit;
        }
        let det = |a: f64, b: f64| {
            let h = 1e-6 * a.hypot(b).max(1e-3);
            let fx1 = self.distort(a + h, b, false);
            let fx0 = self.distort(a - h, b, false);
            let fy1 = self.distort(a, b + h, false);
            let fy0 = self.distort(a, b - h, false);
            let (dxa, dya) = ((fx1[0] - fx0[0]) / (2.0 * h), (fx1[1] - fx0[1]) / (2.0 * h));
            let (dxb, dyb) = ((fy1[0] - fy0[0]) / (2.0 * h), (fy1[1] - fy0[1]) / (2.0 * h));
            dxa * dyb - dxb * dya
        };
        let mut previous = 0.0;
        for i in 1..=ANGLES {
            let theta = radial_limit * i as f64 / ANGLES as f64;
            let r = theta.tan();
            let folds = (0..AZIMUTHS).any(|j| {
                let phi = std::f64::consts::TAU * j as f64 / AZIMUTHS as f64;
                !(det(r * phi.cos(), r * phi.sin()) > 0.0)
            });
            if folds {
                return previous;
            }
            previous = theta;
        }
        radial_limit
    }

    /// The tilt projection matrix of τx, τy (row-major; identity without tilt).
    pub fn tilt(&self) -> [[f64; 3]; 3] {
        self.tilt
    }

    /// R(r²) = (1 + k₁r² + k₂r⁴ + k₃r⁶)/(1 + k₄r² + k₅r⁴ + k₆r⁶).
    pub fn radial_factor(&self, r2: f64) -> f64 {
        let k = self.k;
        (1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[2])))
            / (1.0 + r2 * (k[3] + r2 * (k[4] + r2 * k[5])))
    }

    /// Distorts a point of the z = 1 plane; `radial_only` drops tangential, prism and tilt.
    pub fn distort(&self, a: f64, b: f64, radial_only: bool) -> [f64; 2] {
        let r2 = a * a + b * b;
        let radial = self.radial_factor(r2);
        if radial_only {
            return [a * radial, b * radial];
        }
        let [p1, p2] = self.p;
        let [s1, s2, s3, s4] = self.s;
        let xd = a * radial + 2.0 * p1 * a * b + p2 * (r2 + 2.0 * a * a) + s1 * r2 + s2 * r2 * r2;
        let yd = b * radial + p1 * (r2 + 2.0 * b * b) + 2.0 * p2 * a * b + s3 * r2 + s4 * r2 * r2;
        let t = self.tilt;
        let w = t[2][0] * xd + t[2][1] * yd + t[2][2];
        let inv = if w != 0.0 { 1.0 / w } else { 1.0 };
        [
            (t[0][0] * xd + t[0][1] * yd + t[0][2]) * inv,
            (t[1][0] * xd + t[1][1] * yd + t[1][2]) * inv,
        ]
    }

    /// Newton's method on `distort(p) = target` from `start`, with a numeric
    /// Jacobian and a backtracking step that must reduce the residual; `None`
    /// when it stalls or has not converged after 30 iterations.
    fn newton(&self, target: [f64; 2], start: [f64; 2]) -> Option<([f64; 2], u32)> {
        let residual = |p: [f64; 2]| {
            let d = self.distort(p[0], p[1], false);
            [d[0] - target[0], d[1] - target[1]]
        };
        let norm = |v: [f64; 2]| v[0].hypot(v[1]);
        let tolerance = 1e-14 * norm(target).max(1.0);
        let mut p = start;
        let mut f = residual(p);
        for i in 0..=30 {
            if norm(f) <= tolerance {
                return Some((p, i));
            }
            let h = 1e-7 * norm(p).max(1e-3);
            let fx = residual([p[0] + h, p[1]]);
            let fy = residual([p[0], p[1] + h]);
            let j = [
                [(fx[0] - f[0]) / h, (fy[0] - f[0]) / h],
                [(fx[1] - f[1]) / h, (fy[1] - f[1]) / h],
            ];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det.abs() < 1e-300 || !det.is_finite() {
                return None;
            }
            let step = [
                (j[1][1] * f[0] - j[0][1] * f[1]) / det,
                (j[0][0] * f[1] - j[1][0] * f[0]) / det,
            ];
            let mut scale = 1.0;
            loop {
                let q = [p[0] - scale * step[0], p[1] - scale * step[1]];
                let fq = residual(q);
                if norm(fq) < norm(f) {
                    p = q;
                    f = fq;
                    break;
                }
                scale *= 0.5;
                if scale < 1e-8 {
                    return (norm(f) <= tolerance * 1e3).then_some((p, i));
                }
            }
        }
        None
    }

    /// Inverts `distort`: Newton from the exact inverse of the radial part, and
    /// if that fails (strong tangential, prism or tilt terms far out), by
    /// continuation from the image center in eight steps. `None` if neither
    /// converges inside the radial limit.
    fn undistort(&self, target: [f64; 2]) -> Option<([f64; 2], u32)> {
        let max_r = self.limit.tan();
        let r = target[0].hypot(target[1]);
        let start = match RadialPart(self).invert(r, self.limit) {
            Some((theta, _)) if r > 0.0 => {
                [target[0] / r * theta.tan(), target[1] / r * theta.tan()]
            }
            _ => target,
        };
        let solved = self.newton(target, start).or_else(|| {
            let mut p = [0.0, 0.0];
            let mut total = 0;
            for step in 1..=8 {
                let s = f64::from(step) / 8.0;
                let (q, n) = self.newton([target[0] * s, target[1] * s], p)?;
                p = q;
                total += n;
            }
            Some((p, total))
        })?;
        (solved.0[0].hypot(solved.0[1]) <= max_r).then_some(solved)
    }
}

impl Projection for Standard {
    fn name(&self) -> &'static str {
        "OpenCVStandard"
    }
    fn profile_id(&self) -> &'static str {
        "opencv_standard"
    }
    fn coefficients(&self) -> Vec<f64> {
        let all = [
            self.k[0],
            self.k[1],
            self.p[0],
            self.p[1],
            self.k[2],
            self.k[3],
            self.k[4],
            self.k[5],
            self.s[0],
            self.s[1],
            self.s[2],
            self.s[3],
            self.tau[0],
            self.tau[1],
        ];
        all[..self.count].to_vec()
    }
    fn project(&self, ray: [f64; 3]) -> Option<[f64; 2]> {
        if ray[2] <= 0.0 || super::projection::angle_of(ray) > self.limit {
            return None;
        }
        Some(self.distort(ray[0] / ray[2], ray[1] / ray[2], false))
    }
    fn unproject(&self, point: [f64; 2]) -> Option<([f64; 3], u32)> {
        let ([a, b], iterations) = self.undistort(point)?;
        let n = (a * a + b * b + 1.0).sqrt();
        Some(([a / n, b / n, 1.0 / n], iterations))
    }
    fn radial_limit(&self) -> f64 {
        self.limit
    }
    fn radius(&self, theta: f64) -> f64 {
        RadialPart(self).rho(theta)
    }
}
