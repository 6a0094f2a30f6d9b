//! Grey images for matching, and the summed-area tables that normalize a
//! correlation in constant time per position.

use crate::images::rgba::RgbaImage;

/// A single-channel image of `f32` levels (0–255), row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct GrayImage {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// `width × height` levels.
    pub data: Vec<f32>,
}

impl GrayImage {
    /// An image of `width × height` filled by `f(x, y)`.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> f32) -> Self {
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// The luma (BT.601 weights) of an RGBA image.
    pub fn from_rgba(image: &RgbaImage) -> Self {
        let (w, h) = (image.width as usize, image.height as usize);
        Self::from_fn(w, h, |x, y| {
            let i = (y * w + x) * 4;
            let d = &image.data;
            0.299 * f32::from(d[i]) + 0.587 * f32::from(d[i + 1]) + 0.114 * f32::from(d[i + 2])
        })
    }

    /// The level at (x, y); callers keep inside the image.
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// The `w × h` patch whose top-left pixel is (x, y), or `None` when it leaves the image.
    pub fn patch(&self, x: usize, y: usize, w: usize, h: usize) -> Option<GrayImage> {
        let fits =
            |at: usize, side: usize, limit: usize| at.checked_add(side).is_some_and(|e| e <= limit);
        (fits(x, w, self.width) && fits(y, h, self.height))
            .then(|| Self::from_fn(w, h, |i, j| self.at(x + i, y + j)))
    }
}

/// Summed-area tables of an image's levels and squared levels (f64, so that
/// the differences of large sums keep their precision).
#[derive(Debug, Clone)]
pub struct SummedArea {
    stride: usize,
    sum: Vec<f64>,
    sum_sq: Vec<f64>,
}

impl SummedArea {
    /// The tables of `image` (the two built at once, one a core).
    pub fn new(image: &GrayImage) -> Self {
        let stride = image.width + 1;
        let (sum, sum_sq) = rayon::join(
            || Self::table(image, |v| v),
            || Self::table(image, |v| v * v),
        );
        Self {
            stride,
            sum,
            sum_sq,
        }
    }

    /// The summed-area table of `f(level)`, one zero row and column before the image's.
    fn table(image: &GrayImage, f: impl Fn(f64) -> f64) -> Vec<f64> {
        let stride = image.width + 1;
        let mut table = vec![0.0; stride * (image.height + 1)];
        let rows = image
            .data
            .chunks_exact(image.width.max(1))
            .take(image.height);
        for (y, levels) in rows.enumerate() {
            let (done, rest) = table.split_at_mut((y + 1) * stride);
            let above = &done[y * stride + 1..];
            let mut row = 0.0;
            for ((out, up), &v) in rest[1..stride].iter_mut().zip(above).zip(levels) {
                row += f(f64::from(v));
                *out = up + row;
            }
        }
        table
    }

    /// Σ v and Σ v² over the `w × h` window at (x, y) (inside the image).
    pub fn window(&self, x: usize, y: usize, w: usize, h: usize) -> (f64, f64) {
        let s = self.stride;
        let (a, b, c, d) = (
            y * s + x,
            y * s + x + w,
            (y + h) * s + x,
            (y + h) * s + x + w,
        );
        (
            self.sum[d] - self.sum[b] - self.sum[c] + self.sum[a],
            self.sum_sq[d] - self.sum_sq[b] - self.sum_sq[c] + self.sum_sq[a],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_sums_equal_direct_sums() {
        let img = GrayImage::from_fn(13, 9, |x, y| ((x * 7 + y * 13) % 23) as f32 + 0.25);
        let sat = SummedArea::new(&img);
        for (x, y, w, h) in [(0, 0, 13, 9), (2, 3, 5, 4), (12, 8, 1, 1), (4, 0, 3, 9)] {
            let (mut s, mut s2) = (0.0, 0.0);
            for j in y..y + h {
                for i in x..x + w {
                    let v = f64::from(img.at(i, j));
                    s += v;
                    s2 += v * v;
                }
            }
            let (a, b) = sat.window(x, y, w, h);
            assert!((a - s).abs() < 1e-9 && (b - s2).abs() < 1e-9);
        }
    }

    #[test]
    fn patches_stay_inside_the_image() {
        let img = GrayImage::from_fn(8, 6, |x, y| (x + 10 * y) as f32);
        assert_eq!(
            img.patch(2, 1, 3, 2).unwrap().data,
            [12.0, 13.0, 14.0, 22.0, 23.0, 24.0]
        );
        assert!(img.patch(6, 0, 3, 1).is_none());
    }
}
