//! The CPU reference of the stabilized preview: every output pixel sampled
//! from the recorded picture where its [`FramePlan`] sends it, bilinear and
//! multithreaded. The GPU preview does the same math in f32.

use crate::images::rgba::RgbaImage;

use super::plan::{FramePlan, StabilizeError};

/// `picture` stabilized through `plan`; output pixels whose ray misses the
/// lens or the picture are transparent.
pub fn stabilize_picture(
    picture: &RgbaImage,
    plan: &FramePlan,
    threads: usize,
) -> Result<RgbaImage, StabilizeError> {
    let got = (picture.width, picture.height);
    if got != plan.size {
        return Err(StabilizeError::Size {
            got,
            planned: plan.size,
        });
    }
    let mut out = RgbaImage::new(got.0, got.1);
    out.fill_rows(threads, |y, row| {
        for x in 0..got.0 {
            let color = plan
                .source_position(f64::from(x), f64::from(y))
                .and_then(|p| picture.sample_bilinear(p[0], p[1]))
                .unwrap_or([0, 0, 0, 0]);
            row[x as usize * 4..x as usize * 4 + 4].copy_from_slice(&color);
        }
    });
    Ok(out)
}
