//! Quintic B-spline interpolation of a grey patch (Unser's recursive
//! prefilter, then the quintic B-spline basis over 6 × 6 samples): it passes
//! through every sample and, unlike bilinear or Keys' bicubic, adds almost no
//! position bias, which sub-pixel matching needs. The cubic B-spline's bias
//! grows near the Nyquist frequency: on exactly shifted band-limited textures
//! (plane waves up to 0.35 cycles/px, noise σ 2) the matches' error/σ had a
//! standard deviation of 1.79 through it, against 1.05 at 0.25 cycles/px;
//! the quintic's passband is flatter (Schreier, Braasch & Sutton 2000 found
//! the same for DIC).

use rayon::prelude::*;

use crate::images::gray::GrayImage;

/// The poles of the quintic B-spline's inverse filter.
const POLES: [f64; 2] = [-0.430_575_347_099_973_8, -0.043_096_288_203_264_65];

/// Samples a weight set spans: the quintic's support.
const TAPS: usize = 6;

/// The first sample a point's support starts at, before its own.
const BEFORE: usize = 2;

/// The overall gain of the inverse filter, Π (1 − z)(1 − 1/z).
fn gain() -> f64 {
    POLES.iter().map(|z| (1.0 - z) * (1.0 - 1.0 / z)).product()
}

/// B-spline coefficients of a grey patch, with its value and gradient anywhere
/// inside. The coefficients are kept as `f32` (made in `f64`): their rounding,
/// ~10⁻⁵ levels, is far below any image's noise, and half the memory and twice
/// the vector width make matching faster.
#[derive(Debug, Clone)]
pub struct Spline {
    width: usize,
    height: usize,
    coefficients: Vec<f32>,
}

/// In-place conversion of samples to quintic B-spline coefficients along one
/// line (mirror boundaries): a causal and an anti-causal recursion per pole.
fn prefilter(line: &mut [f64]) {
    let n = line.len();
    if n < 2 {
        return;
    }
    let gain = gain();
    for v in line.iter_mut() {
        *v *= gain;
    }
    for pole in POLES {
        // Causal initialization: the mirrored sum, truncated where zⁿ is negligible.
        let horizon = n.min(40);
        let mut sum = line[0];
        let mut zn = pole;
        for v in line.iter().take(horizon).skip(1) {
            sum += zn * v;
            zn *= pole;
        }
        line[0] = sum;
        for k in 1..n {
            line[k] += pole * line[k - 1];
        }
        line[n - 1] = (pole / (pole * pole - 1.0)) * (pole * line[n - 2] + line[n - 1]);
        for k in (0..n - 1).rev() {
            line[k] = pole * (line[k + 1] - line[k]);
        }
    }
}

/// [`prefilter`] down every column of a row-major `width`-wide image at once:
/// the same recursions, run row by row over all columns (cache-friendly and
/// vectorizable, unlike walking each column).
fn prefilter_columns(c: &mut [f64], width: usize) {
    if width == 0 {
        return;
    }
    let n = c.len() / width;
    if n < 2 {
        return;
    }
    let gain = gain();
    c.iter_mut().for_each(|v| *v *= gain);
    for pole in POLES {
        let horizon = n.min(40);
        let mut first = c[..width].to_vec();
        let mut zn = pole;
        for k in 1..horizon {
            for (f, v) in first.iter_mut().zip(&c[k * width..(k + 1) * width]) {
                *f += zn * v;
            }
            zn *= pole;
        }
        c[..width].copy_from_slice(&first);
        for k in 1..n {
            let (done, rest) = c.split_at_mut(k * width);
            let previous = &done[(k - 1) * width..];
            for (v, p) in rest[..width].iter_mut().zip(previous) {
                *v += pole * p;
            }
        }
        let end = pole / (pole * pole - 1.0);
        let (head, last) = c.split_at_mut((n - 1) * width);
        for (v, p) in last.iter_mut().zip(&head[(n - 2) * width..]) {
            *v = end * (pole * p + *v);
        }
        for k in (0..n - 1).rev() {
            let (head, tail) = c.split_at_mut((k + 1) * width);
            for (v, next) in head[k * width..].iter_mut().zip(&tail[..width]) {
                *v = pole * (next - *v);
            }
        }
    }
}

/// The centred quintic B-spline β⁵(x).
fn quintic(x: f64) -> f64 {
    let a = x.abs();
    let (a2, a4) = (a * a, a * a * a * a);
    if a < 1.0 {
        11.0 / 20.0 - a2 / 2.0 + a4 / 4.0 - a4 * a / 12.0
    } else if a < 2.0 {
        17.0 / 40.0 + 5.0 * a / 8.0 - 7.0 * a2 / 4.0 + 5.0 * a2 * a / 4.0 - 3.0 * a4 / 8.0
            + a4 * a / 24.0
    } else if a < 3.0 {
        (3.0 - a).powi(5) / 120.0
    } else {
        0.0
    }
}

/// The centred quartic B-spline β⁴(x).
fn quartic(x: f64) -> f64 {
    let a = x.abs();
    let (a2, a4) = (a * a, a * a * a * a);
    if a < 0.5 {
        115.0 / 192.0 - 5.0 * a2 / 8.0 + a4 / 4.0
    } else if a < 1.5 {
        55.0 / 96.0 + 5.0 * a / 24.0 - 5.0 * a2 / 4.0 + 5.0 * a2 * a / 6.0 - a4 / 6.0
    } else if a < 2.5 {
        (2.5 - a).powi(4) / 24.0
    } else {
        0.0
    }
}

/// The quintic B-spline weights of the six samples from two before to three
/// after fraction `t` ∈ [0, 1), and their derivatives (β⁵′(x) =
/// β⁴(x + ½) − β⁴(x − ½)).
fn weights(t: f64) -> ([f64; TAPS], [f64; TAPS]) {
    let offset = |k: usize| t - (k as f64 - BEFORE as f64);
    let w = std::array::from_fn(|k| quintic(offset(k)));
    let d = std::array::from_fn(|k| quartic(offset(k) + 0.5) - quartic(offset(k) - 0.5));
    (w, d)
}

impl Spline {
    /// The spline through every pixel of `image`.
    pub fn new(image: &GrayImage) -> Self {
        let (w, h) = (image.width, image.height);
        let mut c: Vec<f64> = image.data.iter().map(|&v| f64::from(v)).collect();
        c.par_chunks_mut(w.max(1)).for_each(prefilter);
        prefilter_columns(&mut c, w);
        Self {
            width: w,
            height: h,
            coefficients: c.into_iter().map(|v| v as f32).collect(),
        }
    }

    /// Whether (x, y) is far enough inside for the 6 × 6 support.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let (before, after) = (BEFORE as f64, (TAPS - BEFORE) as f64);
        x >= before
            && y >= before
            && x < self.width as f64 - after
            && y < self.height as f64 - after
    }

    /// Value and gradient (∂/∂x, ∂/∂y) at (x, y); callers check [`Self::contains`].
    pub fn sample(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let (x0, y0) = (x.floor(), y.floor());
        let (wx, dx) = weights(x - x0);
        let (wy, dy) = weights(y - y0);
        let (xi, yi) = (x0 as usize - BEFORE, y0 as usize - BEFORE);
        let (mut v, mut gx, mut gy) = (0.0, 0.0, 0.0);
        for j in 0..TAPS {
            let row = &self.coefficients[(yi + j) * self.width + xi..][..TAPS];
            let (mut rv, mut rd) = (0.0, 0.0);
            for i in 0..TAPS {
                rv += wx[i] * f64::from(row[i]);
                rd += dx[i] * f64::from(row[i]);
            }
            v += wy[j] * rv;
            gx += wy[j] * rd;
            gy += dy[j] * rv;
        }
        (v, [gx, gy])
    }

    /// The values and gradients on the `w × h` grid (x + i, y + j), row by row,
    /// or `false` when part of it leaves the area. Every point shares one
    /// fraction, so this is three separable 6-tap filters: far cheaper than
    /// `w × h` calls of [`Self::sample`].
    pub fn gradient_grid(
        &self,
        corner: [f64; 2],
        w: usize,
        h: usize,
        values: &mut [f32],
        gradients: &mut [[f32; 2]],
    ) -> bool {
        let [x, y] = corner;
        if !self.grid_fits(corner, w, h, values.len().min(gradients.len())) {
            return false;
        }
        let (x0, y0) = (x.floor(), y.floor());
        let single = |w: [f64; TAPS]| w.map(|v| v as f32);
        let ((wx, dx), (wy, dy)) = (weights(x - x0), weights(y - y0));
        let (wx, dx, wy, dy) = (single(wx), single(dx), single(wy), single(dy));
        let (xi, yi) = (x0 as usize - BEFORE, y0 as usize - BEFORE);
        let more = TAPS - 1;
        // Two horizontal passes (value and slope weights) over the h + 5 rows
        // the 6 × 6 supports touch, then three vertical ones.
        let mut rows = vec![0f32; 2 * (h + more) * w];
        let (level, slope) = rows.split_at_mut((h + more) * w);
        for r in 0..h + more {
            let line = &self.coefficients[(yi + r) * self.width + xi..][..w + more];
            let (lv, ls) = (&mut level[r * w..][..w], &mut slope[r * w..][..w]);
            for (i, (v, d)) in lv.iter_mut().zip(ls.iter_mut()).enumerate() {
                let c = &line[i..i + TAPS];
                *v = wx.iter().zip(c).map(|(k, c)| k * c).sum();
                *d = dx.iter().zip(c).map(|(k, c)| k * c).sum();
            }
        }
        let taps = |rows: &[f32], j: usize, k: [f32; TAPS], out: &mut [f32]| {
            let r: [&[f32]; TAPS] = std::array::from_fn(|m| &rows[(j + m) * w..][..w]);
            for (i, o) in out.iter_mut().enumerate() {
                *o = k[0] * r[0][i]
                    + k[1] * r[1][i]
                    + k[2] * r[2][i]
                    + k[3] * r[3][i]
                    + k[4] * r[4][i]
                    + k[5] * r[5][i];
            }
        };
        let (mut gx, mut gy) = (vec![0f32; w], vec![0f32; w]);
        for (j, out) in values.chunks_exact_mut(w).take(h).enumerate() {
            taps(level, j, wy, out);
            taps(slope, j, wy, &mut gx);
            taps(level, j, dy, &mut gy);
            for ((g, x), y) in gradients[j * w..][..w].iter_mut().zip(&gx).zip(&gy) {
                *g = [*x, *y];
            }
        }
        true
    }

    /// Whether a `w × h` grid from `corner` lies inside and fits `room` outputs.
    fn grid_fits(&self, corner: [f64; 2], w: usize, h: usize, room: usize) -> bool {
        let [x, y] = corner;
        w > 0
            && h > 0
            && room >= w * h
            && self.contains(x, y)
            && self.contains(x + (w - 1) as f64, y + (h - 1) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_weights_sum_to_one_and_their_slopes_are_the_values_derivative() {
        for t in [0.0, 0.13, 0.5, 0.77, 0.999] {
            let (w, d) = weights(t);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{t}");
            assert!(d.iter().sum::<f64>().abs() < 1e-12, "{t}");
            let h = 1e-6;
            let (above, _) = weights(t + h);
            let (below, _) = weights(t - h);
            for k in 0..TAPS {
                let slope = (above[k] - below[k]) / (2.0 * h);
                assert!(
                    (slope - d[k]).abs() < 1e-6,
                    "t {t} tap {k}: {slope} vs {}",
                    d[k]
                );
            }
        }
    }

    #[test]
    fn the_spline_passes_through_every_sample() {
        let img = GrayImage::from_fn(24, 20, |x, y| ((x * 37 + y * 91) % 53) as f32 * 3.0);
        let s = Spline::new(&img);
        for y in 2..17 {
            for x in 2..21 {
                let (v, _) = s.sample(x as f64, y as f64);
                assert!(
                    (v - f64::from(img.at(x, y))).abs() < 1e-3,
                    "({x}, {y}): {v}"
                );
            }
        }
    }

    #[test]
    fn columns_are_prefiltered_as_each_column_alone() {
        let (w, h) = (7, 40);
        let data: Vec<f64> = (0..w * h).map(|i| ((i * 37) % 53) as f64).collect();
        let mut together = data.clone();
        prefilter_columns(&mut together, w);
        for x in 0..w {
            let mut column: Vec<f64> = (0..h).map(|y| data[y * w + x]).collect();
            prefilter(&mut column);
            for y in 0..h {
                assert!((together[y * w + x] - column[y]).abs() < 1e-9, "({x}, {y})");
            }
        }
    }

    #[test]
    fn a_grid_equals_its_points_sampled_one_by_one() {
        let img = GrayImage::from_fn(30, 26, |x, y| ((x * 37 + y * 91) % 53) as f32 * 3.0);
        let s = Spline::new(&img);
        let (mut values, mut gradients) = (vec![0f32; 35], vec![[0f32; 2]; 35]);
        assert!(s.gradient_grid([4.37, 6.81], 7, 5, &mut values, &mut gradients));
        for j in 0..5 {
            for i in 0..7 {
                let (v, g) = s.sample(4.37 + i as f64, 6.81 + j as f64);
                let k = j * 7 + i;
                assert!((f64::from(values[k]) - v).abs() < 1e-4, "({i}, {j})");
                assert!(
                    (f64::from(gradients[k][0]) - g[0]).abs() < 1e-4,
                    "({i}, {j})"
                );
                assert!(
                    (f64::from(gradients[k][1]) - g[1]).abs() < 1e-4,
                    "({i}, {j})"
                );
            }
        }
        assert!(!s.gradient_grid([1.5, 6.0], 7, 5, &mut values, &mut gradients));
        assert!(!s.gradient_grid([21.5, 6.0], 7, 5, &mut values, &mut gradients));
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
