//! CPU undistortion: remaps an image to a pinhole camera, bilinear and
//! multithreaded. It is the reference the GPU preview is tested against.
//!
//! With `fov_scale` = 1 the output is a pinhole camera with the source's own
//! camera matrix (what OpenCV's `fisheye.undistortImage` gives with Knew = K);
//! `fov_scale` = s divides the output focal lengths by s (s > 1 shows more).
//! Output pixels whose ray falls outside the source image, or past the model's
//! radial limit, are transparent.

use crate::image::RgbaImage;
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
            if grid && (x.is_multiple_of(GRID_SPACING) || y.is_multiple_of(GRID_SPACING)) {
                color = [255, 64, 160, 255];
            }
            row[x as usize * 4..x as usize * 4 + 4].copy_from_slice(&color);
        }
    });
    out
}

/// A synthetic target: a checkerboard of `cell` px squares, for previews and tests.
pub fn checkerboard(width: u32, height: u32, cell: u32) -> RgbaImage {
    let mut img = RgbaImage::new(width, height);
    for y in 0..height {
        for x in 0..width {
            let on = ((x / cell.max(1)) + (y / cell.max(1))).is_multiple_of(2);
            let v = if on { 235 } else { 30 };
            let i = (y as usize * width as usize + x as usize) * 4;
            img.data[i..i + 4].copy_from_slice(&[v, v, v, 255]);
        }
    }
    img
}
