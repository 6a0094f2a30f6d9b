//! A field of matches drawn for people: image B in grey, each match an arrow
//! from its point along its displacement (scaled), coloured by its σ, and each
//! rejected point a small red cross.

use super::field::FieldPoint;
use crate::images::colormap::colormap;
use crate::images::gray::GrayImage;
use crate::images::rgba::RgbaImage;

/// Draws a line from `a` to `b` in `colour` (DDA, clipped to the image).
fn line(img: &mut RgbaImage, a: [f64; 2], b: [f64; 2], colour: [u8; 3]) {
    let steps = (b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil().max(1.0) as usize;
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
        if x >= 0.0 && y >= 0.0 && (x as u32) < img.width && (y as u32) < img.height {
            let i = (y as usize * img.width as usize + x as usize) * 4;
            img.data[i..i + 3].copy_from_slice(&colour);
        }
    }
}

/// The picture of `field` over `b`: arrows `scale` times their displacement,
/// coloured from dark (σ = 0) to bright (σ ≥ `sigma_full` px).
pub fn field_image(b: &GrayImage, field: &[FieldPoint], scale: f64, sigma_full: f64) -> RgbaImage {
    let mut img = RgbaImage::new(b.width as u32, b.height as u32);
    for (px, v) in img.data.chunks_exact_mut(4).zip(&b.data) {
        let g = (v * 0.6).clamp(0.0, 255.0) as u8;
        px.copy_from_slice(&[g, g, g, 255]);
    }
    for f in field {
        let p = [f.point[0] as f64, f.point[1] as f64];
        match &f.result {
            Ok(m) => {
                let sigma = m.sigma[0].max(m.sigma[1]);
                let colour = colormap(sigma / sigma_full.max(1e-9));
                let tip = [
                    p[0] + scale * m.displacement[0],
                    p[1] + scale * m.displacement[1],
                ];
                line(&mut img, p, tip, colour);
                // An arrow head: two short strokes back from the tip.
                let (dx, dy) = (tip[0] - p[0], tip[1] - p[1]);
                let len = dx.hypot(dy);
                if len > 3.0 {
                    let (ux, uy) = (dx / len, dy / len);
                    for side in [-1.0, 1.0] {
                        let back = [
                            tip[0] - 4.0 * ux + side * 2.5 * uy,
                            tip[1] - 4.0 * uy - side * 2.5 * ux,
                        ];
                        line(&mut img, tip, back, colour);
                    }
                }
            }
            Err(_) => {
                line(
                    &mut img,
                    [p[0] - 2.0, p[1] - 2.0],
                    [p[0] + 2.0, p[1] + 2.0],
                    [220, 40, 40],
                );
                line(
                    &mut img,
                    [p[0] - 2.0, p[1] + 2.0],
                    [p[0] + 2.0, p[1] - 2.0],
                    [220, 40, 40],
                );
            }
        }
    }
    img
}
