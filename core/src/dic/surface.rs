//! The correlation surface of a template over a search window: the correlation
//! (a sum of products, evaluated directly) kept apart from its normalization
//! (window sums from summed-area tables), as OpenCV's `matchTemplate` does.

use super::fft;
use crate::images::gray::{GrayImage, SummedArea};

/// How the correlation is normalized.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Normalization {
    /// Zero-mean normalized cross-correlation, −1…1, insensitive to gain and offset.
    #[default]
    ZeroMean,
    /// The thesis's normalized form (eq. 7.6): Σ T·I / √(Σ T² · Σ I²), insensitive
    /// to gain only (an offset pulls every value toward 1).
    Plain,
}

/// Correlation values at integer displacements (dx, dy) ∈ [−r, r]², row-major by dy.
/// A displacement whose window leaves the image, or whose window is flat, is NaN.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// The search radius r, px.
    pub radius: usize,
    /// (2r + 1)² values.
    pub values: Vec<f32>,
}

impl Surface {
    /// The side of the surface, 2r + 1.
    pub fn side(&self) -> usize {
        2 * self.radius + 1
    }

    /// The value at displacement (dx, dy), if inside the surface.
    pub fn at(&self, dx: i64, dy: i64) -> Option<f32> {
        let r = self.radius as i64;
        (dx.abs() <= r && dy.abs() <= r)
            .then(|| self.values[((dy + r) as usize) * self.side() + (dx + r) as usize])
    }

    /// The largest value and its displacement (NaNs ignored).
    pub fn maximum(&self) -> Option<(f32, i64, i64)> {
        let side = self.side();
        let r = self.radius as i64;
        self.values
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, &v)| (v, (i % side) as i64 - r, (i / side) as i64 - r))
    }
}

/// How the sums of products are evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Evaluation {
    /// Whichever costs less for the template and window sizes.
    #[default]
    Auto,
    /// Direct sums (vectorizable rows).
    Direct,
    /// FFT (used only when the whole search region lies inside the image; else direct).
    Fft,
}

/// The correlation surface of `template` (placed with its top-left pixel at
/// `(x, y)` in image B) over displacements up to `radius`, normalized by `sat`
/// (the summed-area tables of `image`), evaluated the cheaper way.
pub fn correlate(
    template: &GrayImage,
    image: &GrayImage,
    sat: &SummedArea,
    at: (usize, usize),
    radius: usize,
    normalization: Normalization,
) -> Surface {
    correlate_with(
        template,
        image,
        sat,
        at,
        radius,
        normalization,
        Evaluation::Auto,
    )
}

/// [`correlate`] with the evaluation chosen by the caller.
pub fn correlate_with(
    template: &GrayImage,
    image: &GrayImage,
    sat: &SummedArea,
    (x, y): (usize, usize),
    radius: usize,
    normalization: Normalization,
    evaluation: Evaluation,
) -> Surface {
    let (tw, th) = (template.width, template.height);
    let n = (tw * th) as f64;
    let side = 2 * radius + 1;
    let mean = template.data.iter().map(|&v| f64::from(v)).sum::<f64>() / n.max(1.0);
    // The zero-mean template makes Σ T′·I already zero-mean in I (Σ T′ = 0).
    let t: Vec<f32> = match normalization {
        Normalization::ZeroMean => template.data.iter().map(|&v| v - mean as f32).collect(),
        Normalization::Plain => template.data.clone(),
    };
    let t_energy: f64 = t.iter().map(|&v| f64::from(v) * f64::from(v)).sum();
    let normalized = |u: usize, top: usize, sum_of_products: f32| -> f32 {
        let (sum, sum_sq) = sat.window(u, top, tw, th);
        let energy = match normalization {
            Normalization::ZeroMean => sum_sq - sum * sum / n,
            Normalization::Plain => sum_sq,
        };
        let denominator = (t_energy * energy).sqrt();
        if denominator > 1e-9 * n {
            (f64::from(sum_of_products) / denominator) as f32
        } else {
            f32::NAN
        }
    };
    let mut values = vec![f32::NAN; side * side];
    let inside = x >= radius
        && y >= radius
        && x + radius + tw <= image.width
        && y + radius + th <= image.height;
    let fft = match evaluation {
        Evaluation::Direct => false,
        Evaluation::Fft => inside,
        Evaluation::Auto => {
            inside && fft::fft_cost(tw, th, radius) < fft::direct_cost(tw, th, radius)
        }
    };
    if fft {
        let products = fft::sums_of_products(&t, (tw, th), image, (x - radius, y - radius), radius);
        for dy in 0..side {
            for dx in 0..side {
                values[dy * side + dx] =
                    normalized(x - radius + dx, y - radius + dy, products[dy * side + dx]);
            }
        }
        return Surface { radius, values };
    }
    let r = radius as i64;
    let (x, y) = (x as i64, y as i64);
    let mut acc = vec![0f32; side];
    for (row, dy) in (-r..=r).enumerate() {
        let top = y + dy;
        if top < 0 || top as usize + th > image.height {
            continue;
        }
        // The columns this row of displacements may use.
        let first = (x - r).max(0);
        let last = (x + r).min(image.width as i64 - tw as i64);
        if last < first {
            continue;
        }
        let count = (last - first + 1) as usize;
        sums_of_products_row(
            &t,
            tw,
            image,
            top as usize,
            first as usize,
            &mut acc[..count],
        );
        for (k, &sum_of_products) in acc[..count].iter().enumerate() {
            let u = first + k as i64;
            values[row * side + (u - x + r) as usize] =
                normalized(u as usize, top as usize, sum_of_products);
        }
    }
    Surface { radius, values }
}

/// Σ t(i, j)·image(left + k + i, top + j) for every k < `out.len()`: one row of
/// the surface. Outputs go eight at a time, so that their running sums stay in
/// registers while the template is swept (the summation order per output is
/// the plain one, row by row).
fn sums_of_products_row(
    t: &[f32],
    tw: usize,
    image: &GrayImage,
    top: usize,
    left: usize,
    out: &mut [f32],
) {
    const LANES: usize = 8;
    let th = t.len() / tw.max(1);
    let mut k0 = 0;
    while k0 < out.len() {
        let width = (out.len() - k0).min(LANES);
        let mut sums = [0f32; LANES];
        for j in 0..th {
            let line = &image.data[(top + j) * image.width + left + k0..][..tw - 1 + width];
            let row = &t[j * tw..(j + 1) * tw];
            if width == LANES {
                for (i, &tv) in row.iter().enumerate() {
                    let src: &[f32; LANES] = line[i..i + LANES].try_into().expect("eight lanes");
                    for (s, &v) in sums.iter_mut().zip(src) {
                        *s += tv * v;
                    }
                }
            } else {
                for (i, &tv) in row.iter().enumerate() {
                    for (s, &v) in sums[..width].iter_mut().zip(&line[i..i + width]) {
                        *s += tv * v;
                    }
                }
            }
        }
        out[k0..k0 + width].copy_from_slice(&sums[..width]);
        k0 += width;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texture(w: usize, h: usize) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            let (x, y) = (x as f32, y as f32);
            128.0
                + 40.0 * (0.7 * x + 0.3 * y).sin()
                + 30.0 * (0.45 * y - 0.2 * x).cos()
                + 20.0 * (1.3 * x * 0.37 + 0.9 * y).sin()
        })
    }

    /// ZNCC by its definition, in f64.
    fn naive(t: &GrayImage, img: &GrayImage, u: usize, v: usize) -> f64 {
        let n = (t.width * t.height) as f64;
        let (mut st, mut si) = (0.0, 0.0);
        for j in 0..t.height {
            for i in 0..t.width {
                st += f64::from(t.at(i, j));
                si += f64::from(img.at(u + i, v + j));
            }
        }
        let (mt, mi) = (st / n, si / n);
        let (mut num, mut dt, mut di) = (0.0, 0.0, 0.0);
        for j in 0..t.height {
            for i in 0..t.width {
                let a = f64::from(t.at(i, j)) - mt;
                let b = f64::from(img.at(u + i, v + j)) - mi;
                num += a * b;
                dt += a * a;
                di += b * b;
            }
        }
        num / (dt * di).sqrt()
    }

    #[test]
    fn the_surface_equals_the_definition_and_peaks_at_the_true_shift() {
        let img = texture(80, 60);
        let sat = SummedArea::new(&img);
        let t = img.patch(33, 22, 11, 11).unwrap();
        let s = correlate(&t, &img, &sat, (30, 20), 6, Normalization::ZeroMean);
        for (dx, dy) in [(-6, -6), (0, 0), (3, 2), (6, -1)] {
            let got = f64::from(s.at(dx, dy).unwrap());
            let want = naive(&t, &img, (30 + dx) as usize, (20 + dy) as usize);
            assert!((got - want).abs() < 1e-4, "({dx}, {dy}): {got} vs {want}");
        }
        let (peak, dx, dy) = s.maximum().unwrap();
        assert_eq!((dx, dy), (3, 2));
        assert!((peak - 1.0).abs() < 1e-4);
        assert!(
            s.values
                .iter()
                .filter(|v| v.is_finite())
                .all(|v| v.abs() <= 1.0 + 1e-4)
        );
    }

    #[test]
    fn zero_mean_ignores_gain_and_offset_and_the_plain_form_does_not() {
        let img = texture(60, 50);
        let brighter = GrayImage::from_fn(60, 50, |x, y| 0.6 * img.at(x, y) + 70.0);
        let sat = SummedArea::new(&brighter);
        let t = img.patch(20, 20, 9, 9).unwrap();
        let zncc = correlate(&t, &brighter, &sat, (20, 20), 4, Normalization::ZeroMean);
        let plain = correlate(&t, &brighter, &sat, (20, 20), 4, Normalization::Plain);
        assert!((zncc.at(0, 0).unwrap() - 1.0).abs() < 1e-4);
        // The offset flattens the plain surface: its peak stands out far less.
        let contrast = |s: &Surface| s.at(0, 0).unwrap() - s.at(3, 3).unwrap();
        assert!(
            contrast(&plain) < 0.5 * contrast(&zncc),
            "{} vs {}",
            contrast(&plain),
            contrast(&zncc)
        );
    }

    #[test]
    fn the_fft_and_the_direct_sums_give_the_same_surface() {
        let img = texture(140, 120);
        let sat = SummedArea::new(&img);
        let t = img.patch(60, 50, 41, 35).unwrap();
        for normalization in [Normalization::ZeroMean, Normalization::Plain] {
            let direct = correlate_with(
                &t,
                &img,
                &sat,
                (57, 52),
                24,
                normalization,
                Evaluation::Direct,
            );
            let fft = correlate_with(&t, &img, &sat, (57, 52), 24, normalization, Evaluation::Fft);
            let worst = direct
                .values
                .iter()
                .zip(&fft.values)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            assert!(worst < 2e-4, "{normalization:?}: worst difference {worst}");
            assert_eq!(fft.maximum().map(|m| (m.1, m.2)), Some((3, -2)));
        }
        // A 41 × 35 template over ±24 is cheaper by FFT; 21 × 21 over ±8 directly.
        assert!(fft::fft_cost(41, 35, 24) < fft::direct_cost(41, 35, 24));
        assert!(fft::fft_cost(21, 21, 8) > fft::direct_cost(21, 21, 8));
    }

    #[test]
    fn windows_off_the_image_and_flat_windows_are_nan() {
        let img = GrayImage::from_fn(
            30,
            30,
            |x, _| if x < 15 { 50.0 } else { (x * x % 17) as f32 },
        );
        let sat = SummedArea::new(&img);
        let t = img.patch(18, 2, 5, 5).unwrap();
        let s = correlate(&t, &img, &sat, (2, 2), 4, Normalization::ZeroMean);
        assert!(s.at(-4, 0).unwrap().is_nan(), "left of the image");
        assert!(s.at(0, -4).unwrap().is_nan(), "above the image");
        assert!(
            s.at(0, 0).unwrap().is_nan(),
            "a flat window has no correlation"
        );
    }
}
