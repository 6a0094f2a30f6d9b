//! CPU undistortion: remaps an image to a pinhole camera, bilinear and
//! multithreaded. It is the reference the GPU preview is tested against.
//!
//! With `fov_scale` = 1 the output is a pinhole camera with the source's own
//! camera matrix (what OpenCV's `fisheye.undistortImage` gives with Knew = K);
//! `fov_scale` = s divides the output focal lengths by s (s > 1 shows more).
//! Output pixels whose ray falls outside the source image, or past the model's
//! radial limit, are transparent.

use crate::images::rgba::RgbaImage;
use crate::lens::{Intrinsics, Lens};

/// Output focal lengths and principal point for a `width × height` output.
pub fn output_intrinsics(lens: &Lens, fov_scale: f64) -> Intrinsics {
    Intrinsics {
        fx: lens.k.fx / fov_scale,
        fy: lens.k.fy / fov_scale,
        ..lens.k
    }
}

/// Where output pixel (u, v) samples the source, in source pixel coordinates
/// (OpenCV's convention: pixel centres at integer coordinates).
pub fn source_position(lens: &Lens, out: &Intrinsics, u: f64, v: f64) -> Option<[f64; 2]> {
    let ray = [(u - out.cx) / out.fx, (v - out.cy) / out.fy, 1.0];
    lens.project_px(ray)
}

/// Grid lines drawn by `grid`: every this many output pixels.
const GRID_SPACING: u32 = 64;

/// The grid's colour (the preview's shader draws the same).
const GRID_COLOUR: [u8; 4] = [255, 64, 160, 255];

/// What a pixel of the output is to the grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum GridPixel {
    /// On a line.
    Line,
    /// Next to a line (and on none): its dark outline.
    Outline,
    /// Neither.
    Off,
}

/// Where output pixel `(x, y)` is on the grid.
fn grid_pixel(x: u32, y: u32) -> GridPixel {
    let (ox, oy) = (x % GRID_SPACING, y % GRID_SPACING);
    let beside = |o: u32| o == 1 || o == GRID_SPACING - 1;
    if ox == 0 || oy == 0 {
        GridPixel::Line
    } else if beside(ox) || beside(oy) {
        GridPixel::Outline
    } else {
        GridPixel::Off
    }
}

/// A channel of an outline pixel: a quarter of the picture's.
fn outline(v: u8) -> u8 {
    (f32::from(v) * 0.25).round() as u8
}

/// Undistorts `src` through `lens` (whose intrinsics must be at the image's size;
/// see [`Lens::scaled_to`]). `grid` draws straight lines over the output, which
/// stay straight only where the undistortion is right.
pub fn undistort(
    src: &RgbaImage,
    lens: &Lens,
    fov_scale: f64,
    grid: bool,
    threads: usize,
) -> RgbaImage {
    let mut out = RgbaImage::new(src.width, src.height);
    let k = output_intrinsics(lens, fov_scale);
    out.fill_rows(threads, |y, row| {
        for x in 0..src.width {
            let (u, v) = (f64::from(x), f64::from(y));
            let px = source_position(lens, &k, u, v).and_then(|p| src.sample_bilinear(p[0], p[1]));
            let mut color = px.unwrap_or([0, 0, 0, 0]);
            if grid {
                match grid_pixel(x, y) {
                    GridPixel::Line => color = GRID_COLOUR,
                    // Darkened on both sides, so the line shows over magenta too.
                    GridPixel::Outline => {
                        color = [outline(color[0]), outline(color[1]), outline(color[2]), 255];
                    }
                    GridPixel::Off => {}
                }
            }
            row[x as usize * 4..x as usize * 4 + 4].copy_from_slice(&color);
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_lines_have_a_dark_outline_on_both_sides() {
        assert_eq!(grid_pixel(64, 10), GridPixel::Line);
        assert_eq!(grid_pixel(10, 128), GridPixel::Line);
        assert_eq!(grid_pixel(65, 10), GridPixel::Outline);
        assert_eq!(grid_pixel(63, 10), GridPixel::Outline);
        assert_eq!(grid_pixel(10, 127), GridPixel::Outline);
        assert_eq!(grid_pixel(10, 10), GridPixel::Off);
        // A magenta picture: the line is magenta still, but its outline is dark.
        let magenta = RgbaImage {
            width: 130,
            height: 10,
            data: [255, 64, 160, 255].repeat(1300),
        };
        let lens = Lens {
            model: crate::lens::Model::from_parts("pinhole", &[]).unwrap(),
            k: crate::lens::Intrinsics {
                fx: 100.0,
                fy: 100.0,
                cx: 64.5,
                cy: 4.5,
            },
            width: 130,
            height: 10,
            focal_length_mm: None,
        };
        let out = undistort(&magenta, &lens, 1.0, true, 1);
        assert_eq!(out.pixel(64, 5), GRID_COLOUR);
        assert_eq!(out.pixel(65, 5), [64, 16, 40, 255]);
        assert_eq!(out.pixel(20, 5), [255, 64, 160, 255]);
    }
}
