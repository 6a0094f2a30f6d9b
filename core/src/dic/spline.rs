//! Cubic B-spline interpolation of a grey patch (Unser's recursive prefilter,
//! then the cubic B-spline basis): it passes through every sample and, unlike
//! bilinear or Keys' bicubic, adds almost no position bias on smooth textures,
//! which sub-pixel matching needs.

use rayon::prelude::*;

use crate::images::gray::GrayImage;

/// The pole of the cubic B-spline's inverse filter, √3 − 2.
const POLE: f64 = -0.267_949_192_431_122_7;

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
    let gain = (1.0 - POLE) * (1.0 - 1.0 / POLE);
    c.iter_mut().for_each(|v| *v *= gain);
    let horizon = n.min(30);
    let mut first = c[..width].to_vec();
    let mut zn = POLE;
    for k in 1..horizon {
        for (f, v) in first.iter_mut().zip(&c[k * width..(k + 1) * width]) {
            *f += zn * v;
        }
        zn *= POLE;
    }
    c[..width].copy_from_slice(&first);
    for k in 1..n {
        let (done, rest) = c.split_at_mut(k * width);
        let previous = &done[(k - 1) * width..];
        for (v, p) in rest[..width].iter_mut().zip(previous) {
            *v += POLE * p;
        }
    }
    let end = POLE / (POLE * POLE - 1.0);
    let (head, last) = c.split_at_mut((n - 1) * width);
    for (v, p) in last.iter_mut().zip(&head[(n - 2) * width..]) {
        *v = end * (POLE * p + *v);
    }
    for k in (0..n - 1).rev() {
        let (head, tail) = c.split_at_mut((k + 1) * width);
        for (v, next) in head[k * width..].iter_mut().zip(&tail[..width]) {
            *v = POLE * (next - *v);
        }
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
        c.par_chunks_mut(w.max(1)).for_each(prefilter);
        prefilter_columns(&mut c, w);
        Self {
            width: w,
            height: h,
            coefficients: c.into_iter().map(|v| v as f32).collect(),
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
    /// fraction, so this is three separable 4-tap filters: far cheaper than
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
        let single = |w: [f64; 4]| w.map(|v| v as f32);
        let ((wx, dx), (wy, dy)) = (weights(x - x0), weights(y - y0));
        let (wx, dx, wy, dy) = (single(wx), single(dx), single(wy), single(dy));
        let (xi, yi) = (x0 as usize - 1, y0 as usize - 1);
        // Two horizontal passes (value and slope weights) over the h + 3 rows
        // the 4 × 4 supports touch, then three vertical ones.
        let mut rows = vec![0f32; 2 * (h + 3) * w];
        let (level, slope) = rows.split_at_mut((h + 3) * w);
        for r in 0..h + 3 {
            let line = &self.coefficients[(yi + r) * self.width + xi..][..w + 3];
            let (lv, ls) = (&mut level[r * w..][..w], &mut slope[r * w..][..w]);
            for (i, (v, d)) in lv.iter_mut().zip(ls.iter_mut()).enumerate() {
                let c = &line[i..i + 4];
                *v = wx[0] * c[0] + wx[1] * c[1] + wx[2] * c[2] + wx[3] * c[3];
                *d = dx[0] * c[0] + dx[1] * c[1] + dx[2] * c[2] + dx[3] * c[3];
            }
        }
        let taps = |rows: &[f32], j: usize, k: [f32; 4], out: &mut [f32]| {
            let [r0, r1, r2, r3] = [0, 1, 2, 3].map(|m| &rows[(j + m) * w..][..w]);
            for (i, o) in out.iter_mut().enumerate() {
                *o = k[0] * r0[i] + k[1] * r1[i] + k[2] * r2[i] + k[3] * r3[i];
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
        assert!(!s.gradient_grid([0.5, 6.0], 7, 5, &mut values, &mut gradients));
        assert!(!s.gradient_grid([22.5, 6.0], 7, 5, &mut values, &mut gradients));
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
