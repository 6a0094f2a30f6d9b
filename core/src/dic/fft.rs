//! The correlation part of a surface by FFT (`rustfft`): for large templates and
//! windows it costs far less than the direct sums. The normalization is the
//! same as the direct one's (summed-area tables), so the two surfaces agree to
//! rounding.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

use crate::images::gray::GrayImage;

/// Operations of the direct sums for a `tw × th` template over ±`radius`.
pub fn direct_cost(tw: usize, th: usize, radius: usize) -> f64 {
    let side = (2 * radius + 1) as f64;
    (tw * th) as f64 * side * side
}

/// The FFT size for a `tw × th` template over ±`radius`: a power of two holding the region.
pub fn fft_size(tw: usize, th: usize, radius: usize) -> usize {
    (tw.max(th) + 2 * radius).next_power_of_two()
}

/// Operations of the FFT route (three 2-D transforms of size n², about 5·n²·log₂n each).
pub fn fft_cost(tw: usize, th: usize, radius: usize) -> f64 {
    let n = fft_size(tw, th, radius) as f64;
    3.0 * 5.0 * n * n * n.log2()
}

/// A 2-D transform in place (rows, then columns) of an `n × n` array.
fn transform(data: &mut [Complex<f32>], n: usize, forward: bool, planner: &mut FftPlanner<f32>) {
    let fft = if forward {
        planner.plan_fft_forward(n)
    } else {
        planner.plan_fft_inverse(n)
    };
    for row in data.chunks_mut(n) {
        fft.process(row);
    }
    let mut column = vec![Complex::new(0.0, 0.0); n];
    for x in 0..n {
        for y in 0..n {
            column[y] = data[y * n + x];
        }
        fft.process(&mut column);
        for y in 0..n {
            data[y * n + x] = column[y];
        }
    }
}

/// Σᵢⱼ t(i, j)·image(x₀ + dx + i, y₀ + dy + j) for dx, dy ∈ [0, 2·radius], row-major,
/// where (x₀, y₀) is the region's top-left corner; the region
/// (tw + 2r) × (th + 2r) must lie inside the image.
pub fn sums_of_products(
    t: &[f32],
    (tw, th): (usize, usize),
    image: &GrayImage,
    (x0, y0): (usize, usize),
    radius: usize,
) -> Vec<f32> {
    let n = fft_size(tw, th, radius);
    let (rw, rh) = (tw + 2 * radius, th + 2 * radius);
    let mut planner = FftPlanner::new();
    let mut region = vec![Complex::new(0.0f32, 0.0); n * n];
    for y in 0..rh {
        for x in 0..rw {
            region[y * n + x].re = image.at(x0 + x, y0 + y);
        }
    }
    let mut kernel = vec![Complex::new(0.0f32, 0.0); n * n];
    for y in 0..th {
        for x in 0..tw {
            kernel[y * n + x].re = t[y * tw + x];
        }
    }
    transform(&mut region, n, true, &mut planner);
    transform(&mut kernel, n, true, &mut planner);
    for (r, k) in region.iter_mut().zip(&kernel) {
        *r *= k.conj();
    }
    transform(&mut region, n, false, &mut planner);
    let scale = 1.0 / (n * n) as f32;
    let side = 2 * radius + 1;
    let mut out = Vec::with_capacity(side * side);
    for dy in 0..side {
        for dx in 0..side {
            out.push(region[dy * n + dx].re * scale);
        }
    }
    out
}
