//! Cubic B-spline interpolation of a grey patch (Unser's recursive prefilter,
//! then the cubic B-spline basis): it passes through every sample and, unlike
//! bilinear or Keys' bicubic, adds almost no position bias on smooth textures,
//! which sub-pixel matching needs.

use super::gray::GrayImage;

/// The pole of the cubic B-spline's inverse filter, √3 − 2.
const POLE: f64 = -0.267_949_192_431_122_7;

/// B-spline coefficients of a grey patch, with its value and gradient anywhere inside.
#[derive(Debug, Clone)]
pub struct Spline {
    width: usize,
    height: usize,
    coefficients: Vec<f64>,
}

/// In-place conversion of samples to cubic B-spline coefficients along one line
/// (mirror boundaries).
fn prefilter(line: &mut [f64]) {
    let n = line.len();
    if n < 2 {
        return;
    }
    let gain = (1.0 - POLE) * (1.0 - 1.0 / POLE);
    for v in line.iter_mut() {
        *v *= gain;
    }
    // Causal initialization: the mirrored sum, truncated where zⁿ is negligible.
    let horizon = n.min(30);
    let mut sum = line[0];
    let mut zn = POLE;
    for v in line.iter().take(horizon).skip(1) {
        sum += zn * v;
        zn *= POLE;
    }
    line[0] = sum;
    for k in 1..n {
        line[k] += POLE * line[k - 1];
    }
    line[n - 1] = (POLE / (POLE * POLE - 1.0)) * (POLE * line[n - 2] + line[n - 1]);
    for k in (0..n - 1).rev() {
        line[k] = POLE * (line[k + 1] - line[k]);
    }
}

/// The cubic B-spline weights of the four samples around fraction `t` ∈ [0, 1),
/// and their derivatives.
fn weights(t: f64) -> ([f64; 4], [f64; 4]) {
    let (t2, t3) = (t * t, t * t * t);
    let w = [
        (1.0 - t).powi(3) / 6.0,
        (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
        (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
        t3 / 6.0,
    ];
    let d = [
        -(1.0 - t).powi(2) / 2.0,
        (3.0 * t2 - 4.0 * t) / 2.0,
        (-3.0 * t2 + 2.0 * t + 1.0) / 2.0,
        t2 / 2.0,
    ];
    (w, d)
}

impl Spline {
    /// The spline through every pixel of `image`.
    pub fn new(image: &GrayImage) -> Self {
        let (w, h) = (image.width, image.height);
        let mut c: Vec<f64> = image.data.iter().map(|&v| f64::from(v)).collect();
        for row in c.chunks_mut(w.max(1)) {
            prefilter(row);
        }
        let mut column = vec![0.0; h];
        for x in 0..w {
            for y in 0..h {
                column[y] = c[y * w + x];
            }
            prefilter(&mut column);
            for y in 0..h {
                c[y * w + x] = column[y];
            }
        }
        Self {
            width: w,
            height: h,
            coefficients: c,
        }
    }

    /// Whether (x, y) is far enough inside for the 4 × 4 support.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= 1.0 && y >= 1.0 && x < self.width as f64 - 2.0 && y < self.height as f64 - 2.0
    }

    /// Value and gradient (∂/∂x, ∂/∂y) at (x, y); callers check [`Self::contains`].
    pub fn sample(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let (x0, y0) = (x.floor(), y.floor());
        let (wx, dx) = weights(x - x0);
        let (wy, dy) = weights(y - y0);
        let (xi, yi) = (x0 as usize - 1, y0 as usize - 1);
        let (mut v, mut gx, mut gy) = (0.0, 0.0, 0.0);
        for j in 0..4 {
            let row = &self.coefficients[(yi + j) * self.width + xi..][..4];
            let (mut rv, mut rd) = (0.0, 0.0);
            for i in 0..4 {
                rv += wx[i] * row[i];
                rd += dx[i] * row[i];
            }
            v += wy[j] * rv;
            gx += wy[j] * rd;
            gy += dy[j] * rv;
        }
        (v, [gx, gy])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spline_passes_through_every_sample() {
        let img = GrayImage::from_fn(24, 20, |x, y| ((x * 37 + y * 91) % 53) as f32 * 3.0);
        let s = Spline::new(&img);
        for y in 2..17 {
            for x in 2..21 {
                let (v, _) = s.sample(x as f64, y as f64);
                assert!(
                    (v - f64::from(img.at(x, y))).abs() < 1e-6,
                    "({x}, {y}): {v}"
                );
            }
        }
    }

    #[test]
    fn a_smooth_signal_is_interpolated_and_differentiated_accurately() {
        let f = |x: f64, y: f64| 100.0 + 40.0 * (0.6 * x).sin() * (0.45 * y).cos();
        let img = GrayImage::from_fn(40, 40, |x, y| f(x as f64, y as f64) as f32);
        let s = Spline::new(&img);
        for &(x, y) in &[(15.3, 17.8), (20.5, 20.5), (12.91, 25.02)] {
            let (v, g) = s.sample(x, y);
            assert!((v - f(x, y)).abs() < 0.05, "{v} vs {}", f(x, y));
            let gx = 40.0 * 0.6 * (0.6 * x).cos() * (0.45 * y).cos();
            let gy = -40.0 * 0.45 * (0.6 * x).sin() * (0.45 * y).sin();
            assert!(
                (g[0] - gx).abs() < 0.2 && (g[1] - gy).abs() < 0.2,
                "{g:?} vs ({gx}, {gy})"
            );
        }
    }
}
