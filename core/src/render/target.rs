//! A flat target in front of the camera, as a lens images it: the preview's
//! synthetic picture (a checkerboard or a grid), straight once undistorted.

use crate::images::rgba::RgbaImage;
use crate::lens::Lens;

/// The pattern of a flat synthetic target (infinite, unlike a [`super::scene::Target`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum FlatTarget {
    /// Black and white squares.
    #[default]
    Checkerboard,
    /// Dark lines on white.
    Grid,
}

/// Rays per pixel edge of the synthetic target's supersampling, for images up
/// to this many pixels (larger images take one ray per pixel).
const SUPERSAMPLE_BELOW_PIXELS: u64 = 2_500_000;

/// A flat planar target in front of the camera (cells of `cell_px` at the
/// image centre) as the lens images it: every pixel unprojected through the
/// lens onto the plane z = 1. Pixels whose ray misses the plane (past 90°) or
/// the model's field of view are mid grey. Undistorting it gives straight lines.
pub fn synthetic_target(lens: &Lens, pattern: FlatTarget, cell_px: f64) -> RgbaImage {
    let (w, h) = (lens.width.max(1), lens.height.max(1));
    let mut out = RgbaImage::new(w, h);
    let n = if u64::from(w) * u64::from(h) < SUPERSAMPLE_BELOW_PIXELS {
        2
    } else {
        1
    };
    let cell = cell_px.max(2.0) / lens.k.fx.abs().max(1e-9);
    let value = |x: f64, y: f64| -> f64 {
        let Some(ray) = lens.unproject_px([x, y]) else {
            return 0.5;
        };
        if !(ray[2] > 1e-6) {
            return 0.5;
        }
        let (a, b) = (ray[0] / ray[2] / cell, ray[1] / ray[2] / cell);
        match pattern {
            FlatTarget::Checkerboard => {
                if (a.floor() + b.floor()).rem_euclid(2.0) < 1.0 {
                    0.92
                } else {
                    0.08
                }
            }
            FlatTarget::Grid => {
                let near = |t: f64| (t - t.round()).abs() < 0.04;
                if near(a) || near(b) { 0.1 } else { 0.95 }
            }
        }
    };
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    out.fill_rows(threads, |y, row| {
        for x in 0..w as usize {
            let mut sum = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let dx = (f64::from(i) + 0.5) / f64::from(n) - 0.5;
                    let dy = (f64::from(j) + 0.5) / f64::from(n) - 0.5;
                    sum += value(x as f64 + dx, f64::from(y) + dy);
                }
            }
            let v = (255.0 * sum / f64::from(n * n)).round() as u8;
            row[x * 4..x * 4 + 4].copy_from_slice(&[v, v, v, 255]);
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_target_through_a_pinhole_is_a_plain_checkerboard() {
        use crate::lens::{Intrinsics, Model, Pinhole};
        let lens = Lens {
            model: Model::Pinhole(Pinhole),
            k: Intrinsics {
                fx: 100.0,
                fy: 100.0,
                cx: 63.5,
                cy: 31.5,
            },
            width: 128,
            height: 64,
            focal_length_mm: None,
        };
        let img = synthetic_target(&lens, FlatTarget::Checkerboard, 16.0);
        // Pixel centres 4 px inside a cell are uniform; cells alternate.
        let at = |x, y| img.pixel(x, y)[0];
        let (a, b) = (at(63 + 8, 31 + 8), at(63 + 8 + 16, 31 + 8));
        assert!(a > 200 && b < 40 || a < 40 && b > 200, "{a} {b}");
        assert_eq!(at(63 + 8 + 32, 31 + 8), a);
    }
}
