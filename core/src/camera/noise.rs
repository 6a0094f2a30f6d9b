//! A gyro's own noise, told apart from real motion: the white-noise floor of
//! its spectrum. A hand's or a vehicle's motion is real, and so is the
//! vibration of a drone's propellers, which the pictures see too (as blur, as
//! jello); both raise the spectrum in bands (low frequencies, the propeller's
//! lines and their harmonics), while the sensor's own noise is flat under
//! them. So the floor is the quietest band of a Welch spectrum: each band's
//! median over its bins (a line does not move it), corrected for the median of
//! an averaged χ² being below its mean.
//!
//! The lowest eighth of the band (most motion) and the highest (where an
//! anti-aliasing filter rolls the noise off) are left out.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// Samples per Welch segment.
const SEGMENT: usize = 128;
/// Bands the spectrum between 1/8 and 7/8 of the Nyquist frequency is cut into.
const BANDS: usize = 6;

/// The white noise per sample (the standard deviation a sample's value
/// scatters by) of evenly spaced `values`, per axis, in their unit. `None`
/// with fewer than one segment of samples.
pub fn white_noise(values: &[[f64; 3]]) -> Option<[f64; 3]> {
    let segments = segment_starts(values.len());
    if segments.is_empty() {
        return None;
    }
    let mut planner = FftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(SEGMENT);
    // The Hann window and its power, for the normalization.
    let window: Vec<f64> = (0..SEGMENT)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / SEGMENT as f64).cos())
        .collect();
    let power: f64 = window.iter().map(|w| w * w).sum();
    let bins = SEGMENT / 2 + 1;
    let mut out = [0.0; 3];
    for (axis, noise) in out.iter_mut().enumerate() {
        let mut spectrum = vec![0.0; bins];
        let mut buffer = vec![Complex::new(0.0, 0.0); SEGMENT];
        for &start in &segments {
            let slice = &values[start..start + SEGMENT];
            let mean = slice.iter().map(|v| v[axis]).sum::<f64>() / SEGMENT as f64;
            for (b, (v, w)) in buffer.iter_mut().zip(slice.iter().zip(&window)) {
                *b = Complex::new((v[axis] - mean) * w, 0.0);
            }
            fft.process(&mut buffer);
            for (s, b) in spectrum.iter_mut().zip(&buffer) {
                *s += b.norm_sqr();
            }
        }
        // Mean |X_k|² / Σw² is the per-sample variance of white noise at any bin.
        let scale = 1.0 / (segments.len() as f64 * power);
        let floor = quietest_band(&spectrum, scale, segments.len());
        *noise = floor.sqrt();
    }
    Some(out)
}

/// Where the Welch segments start: half-overlapping, as many as fit.
fn segment_starts(len: usize) -> Vec<usize> {
    if len < SEGMENT {
        return Vec::new();
    }
    (0..=(len - SEGMENT) / (SEGMENT / 2))
        .map(|k| k * SEGMENT / 2)
        .collect()
}

/// The lowest band median of `spectrum` (×`scale`), between 1/8 and 7/8 of
/// the band, corrected to a mean: a bin averaged over `segments` segments is
/// a χ² of about 2·segments degrees of freedom over its count, whose median is
/// (1 − 2/(9ν))³ of its mean (Wilson–Hilferty).
fn quietest_band(spectrum: &[f64], scale: f64, segments: usize) -> f64 {
    let nyquist = spectrum.len() - 1;
    let (lo, hi) = (nyquist / 8, nyquist - nyquist / 8);
    let width = ((hi - lo) / BANDS).max(1);
    let dof = 2.0 * segments as f64;
    let median_over_mean = (1.0 - 2.0 / (9.0 * dof)).powi(3);
    (0..BANDS)
        .filter_map(|b| {
            let start = lo + b * width;
            let end = (start + width).min(hi);
            let mut band: Vec<f64> = spectrum.get(start..end)?.to_vec();
            if band.is_empty() {
                return None;
            }
            band.sort_by(f64::total_cmp);
            Some(band[band.len() / 2] * scale / median_over_mean)
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible standard normal sequence (Box–Muller on an LCG).
    fn gaussian(n: usize, seed: u64) -> Vec<f64> {
        let mut state = seed;
        let mut uniform = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| {
                let (a, b) = (uniform(), uniform());
                (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
            })
            .collect()
    }

    #[test]
    fn white_noise_is_measured_at_its_level() {
        for (n, sigma) in [(400, 0.3), (4000, 1.7)] {
            let axes: Vec<Vec<f64>> = (0..3).map(|k| gaussian(n, 7 + k)).collect();
            let noise: Vec<[f64; 3]> = (0..n)
                .map(|i| std::array::from_fn(|k| axes[k][i] * sigma))
                .collect();
            let got = white_noise(&noise).expect("enough samples");
            for g in got {
                // The quietest of six bands reads a little low; within 20 %.
                assert!((g / sigma - 1.0).abs() < 0.2, "{g} for {sigma} over {n}");
            }
        }
    }

    #[test]
    fn motion_and_vibration_lines_do_not_raise_the_floor() {
        let (n, rate, sigma) = (4000, 400.0, 0.5);
        let white = gaussian(n, 3);
        let values: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let t = i as f64 / rate;
                // A slow 40 °/s turn, a propeller line at 82 Hz and its harmonic.
                let motion = 40.0 * (2.0 * std::f64::consts::PI * 0.7 * t).sin();
                let vibration = 6.0 * (2.0 * std::f64::consts::PI * 82.0 * t).sin()
                    + 4.0 * (2.0 * std::f64::consts::PI * 164.0 * t).sin();
                let v = motion + vibration + sigma * white[i];
                [v, v, v]
            })
            .collect();
        let got = white_noise(&values).expect("enough samples");
        assert!((got[0] / sigma - 1.0).abs() < 0.2, "{got:?}");
        // The second differences would read the vibration as noise.
        let d: f64 = values
            .windows(3)
            .map(|w| (w[1][0] - 0.5 * (w[0][0] + w[2][0])).powi(2))
            .sum::<f64>()
            / (n - 2) as f64;
        assert!((d / 1.5).sqrt() > 5.0 * sigma);
    }

    #[test]
    fn too_few_samples_measure_nothing() {
        assert!(white_noise(&[[0.0; 3]; SEGMENT - 1]).is_none());
        assert_eq!(white_noise(&[[0.0; 3]; SEGMENT]), Some([0.0; 3]));
    }
}
