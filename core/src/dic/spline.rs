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

    /// The values on the `w × h` grid (x + i, y + j), row by row into `out`, or
    /// `false` when part of it leaves the area. Every point shares one fraction, so
    /// this is one separable 4-tap filter: far cheaper than `w × h` calls of
    /// [`Self::sample`].
    pub fn sample_grid(&self, corner: [f64; 2], w: usize, h: usize, out: &mut [f64]) -> bool {
        let [x, y] = corner;
        if !self.grid_fits(corner, w, h, out.len()) {
            return false;
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (wx, _) = weights(x - x0);
        let (wy, _) = weights(y - y0);
        self.filter_grid([x0 as usize - 1, y0 as usize - 1], [w, h], wx, wy, out);
        true
    }

    /// The values and gradients on the whole-pixel `w × h` grid whose top-left
    /// point is `corner`, row by row, or `false` when part of it leaves the area.
    pub fn gradient_grid(
        &self,
        corner: [usize; 2],
        w: usize,
        h: usize,
        values: &mut [f64],
        gradients: &mut [[f64; 2]],
    ) -> bool {
        let origin = [corner[0] as f64, corner[1] as f64];
        if !self.grid_fits(origin, w, h, values.len().min(gradients.len())) {
            return false;
        }
        let (weight, slope) = weights(0.0);
        let start = [corner[0] - 1, corner[1] - 1];
        self.filter_grid(start, [w, h], weight, weight, values);
        let mut along = vec![0.0; w * h];
        self.filter_grid(start, [w, h], slope, weight, &mut along);
        for (g, v) in gradients.iter_mut().zip(&along) {
            g[0] = *v;
        }
        self.filter_grid(start, [w, h], weight, slope, &mut along);
        for (g, v) in gradients.iter_mut().zip(&along) {
            g[1] = *v;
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

    /// Σ wy[j] Σ wx[i] c(start + (i, j) + (column, row)) for every point of a
    /// `size` grid: a horizontal then a vertical 4-tap pass.
    fn filter_grid(
        &self,
        start: [usize; 2],
        size: [usize; 2],
        wx: [f64; 4],
        wy: [f64; 4],
        out: &mut [f64],
    ) {
        let ([xi, yi], [w, h]) = (start, size);
        let mut rows = vec![0.0; (h + 3) * w];
        for (r, row) in rows.chunks_exact_mut(w).enumerate() {
            let line = &self.coefficients[(yi + r) * self.width + xi..][..w + 3];
            for (i, v) in row.iter_mut().enumerate() {
                *v = wx[0] * line[i]
                    + wx[1] * line[i + 1]
                    + wx[2] * line[i + 2]
                    + wx[3] * line[i + 3];
            }
        }
        for (j, line) in out.chunks_exact_mut(w).take(h).enumerate() {
            let taps = [0, 1, 2, 3].map(|k| &rows[(j + k) * w..][..w]);
            for (i, v) in line.iter_mut().enumerate() {
                *v = wy[0] * taps[0][i]
                    + wy[1] * taps[1][i]
                    + wy[2] * taps[2][i]
                    + wy[3] * taps[3][i];
            }
        }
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
    fn a_grid_equals_its_points_sampled_one_by_one() {
        let img = GrayImage::from_fn(30, 26, |x, y| ((x * 37 + y * 91) % 53) as f32 * 3.0);
        let s = Spline::new(&img);
        let mut grid = vec![0.0; 7 * 5];
        assert!(s.sample_grid([4.37, 6.81], 7, 5, &mut grid));
        for j in 0..5 {
            for i in 0..7 {
                let (v, _) = s.sample(4.37 + i as f64, 6.81 + j as f64);
                assert!((grid[j * 7 + i] - v).abs() < 1e-9, "({i}, {j})");
            }
        }
        let (mut values, mut gradients) = (vec![0.0; 35], vec![[0.0; 2]; 35]);
        assert!(s.gradient_grid([4, 6], 7, 5, &mut values, &mut gradients));
        for j in 0..5 {
            for i in 0..7 {
                let (v, g) = s.sample((4 + i) as f64, (6 + j) as f64);
                let k = j * 7 + i;
                assert!((values[k] - v).abs() < 1e-9, "({i}, {j})");
                assert!((gradients[k][0] - g[0]).abs() < 1e-9, "({i}, {j})");
                assert!((gradients[k][1] - g[1]).abs() < 1e-9, "({i}, {j})");
            }
        }
        assert!(!s.sample_grid([0.5, 6.0], 7, 5, &mut grid));
        assert!(!s.sample_grid([22.5, 6.0], 7, 5, &mut grid));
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
