//! How far two lenses' projections differ over the image: each pixel of A is
//! unprojected through A and projected through B (B's coordinates scaled to A's
//! image size), as mrcal's projection diff does — without its fitted rotation
//! between the two cameras, so a pure rotation shows up as a difference.

use serde::Serialize;

use super::Lens;
use crate::image::{RgbaImage, colormap};

/// The projection difference over a grid of A's image.
#[derive(Debug, Clone, Serialize)]
pub struct ProjectionDiff {
    /// Grid columns.
    pub grid_width: usize,
    /// Grid rows.
    pub grid_height: usize,
    /// Difference at each grid point in A's pixels, row-major; NaN where either lens has no projection.
    pub values_px: Vec<f64>,
    /// Worst difference, px.
    pub worst_px: f64,
    /// RMS difference over the points both lenses cover, px.
    pub rms_px: f64,
    /// Grid points that one of the lenses cannot project.
    pub uncovered: usize,
}

/// Compares A and B over a `grid_width × grid_height` grid spanning A's image.
pub fn projection_diff(
    a: &Lens,
    b: &Lens,
    grid_width: usize,
    grid_height: usize,
) -> ProjectionDiff {
    let b = b.scaled_to(a.width, a.height);
    let (w, h) = (f64::from(a.width), f64::from(a.height));
    let mut values = Vec::with_capacity(grid_width * grid_height);
    let (mut worst, mut sum_sq, mut n, mut uncovered) = (0.0f64, 0.0, 0usize, 0);
    for j in 0..grid_height {
        for i in 0..grid_width {
            let px = [
                w * (i as f64 + 0.5) / grid_width as f64,
                h * (j as f64 + 0.5) / grid_height as f64,
            ];
            let d = a
                .unproject_px(px)
                .and_then(|ray| b.project_px(ray))
                .map(|q| (q[0] - px[0]).hypot(q[1] - px[1]));
            match d {
                Some(d) => {
                    worst = worst.max(d);
                    sum_sq += d * d;
                    n += 1;
                    values.push(d);
                }
                None => {
                    uncovered += 1;
                    values.push(f64::NAN);
                }
            }
        }
    }
    ProjectionDiff {
        grid_width,
        grid_height,
        values_px: values,
        worst_px: worst,
        rms_px: if n > 0 {
            (sum_sq / n as f64).sqrt()
        } else {
            f64::NAN
        },
        uncovered,
    }
}

impl ProjectionDiff {
    /// A heat map of the difference, `scale` pixels per grid cell, from 0 to the
    /// worst difference; uncovered cells are transparent.
    pub fn heat_map(&self, scale: u32) -> RgbaImage {
        let mut img = RgbaImage::new(
            self.grid_width as u32 * scale,
            self.grid_height as u32 * scale,
        );
        let top = self.worst_px.max(1e-9);
        for y in 0..img.height {
            for x in 0..img.width {
                let v =
                    self.values_px[(y / scale) as usize * self.grid_width + (x / scale) as usize];
                let i = (y as usize * img.width as usize + x as usize) * 4;
                let color = if v.is_nan() {
                    [0, 0, 0, 0]
                } else {
                    let [r, g, b] = colormap(v / top);
                    [r, g, b, 255]
                };
                img.data[i..i + 4].copy_from_slice(&color);
            }
        }
        img
    }
}
