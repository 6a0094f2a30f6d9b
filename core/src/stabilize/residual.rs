//! Residual motion: how far a stabilized frame's content moved from the frame
//! before beyond what the virtual camera's own turn explains, measured by
//! image matches on a grid. With right telemetry it is the matcher's noise;
//! a late gyro, a wrong axis or readout leaves the camera's motion in.

use nalgebra::{UnitQuaternion, Vector3};

use crate::dic::field::{grid_points, match_field};
use crate::dic::matcher::{Prepared, Settings};
use crate::dic::outliers::median_outliers;
use crate::images::gray::GrayImage;
use crate::images::rgba::RgbaImage;
use crate::lens::Intrinsics;

/// The finest grid spacing of the matches, px.
pub const GRID_SPACING: usize = 40;

/// About how many grid points a frame pair is matched on: pictures larger
/// than `GRID_SPACING` px apart would give are matched on a coarser grid
/// (a 1280×720 frame on 78 px). The mean's σ grows as 1/√points, so 150
/// leave it at a twelfth of the matches' spread, and the matching's cost
/// stays the same at any resolution.
pub const GRID_POINTS: usize = 150;

/// The grid spacing for a `width × height` picture, px.
pub fn grid_spacing(width: usize, height: usize) -> usize {
    let even = ((width as f64 * height as f64) / GRID_POINTS as f64).sqrt();
    GRID_SPACING.max(even as usize)
}

/// A stabilized frame made ready for matching: its levels, their
/// tables and spline (made once, shared by the pair before and the pair
/// after), and where it is opaque.
#[derive(Debug)]
pub struct ResidualFrame {
    prepared: Prepared,
    alpha: Vec<u8>,
}

impl ResidualFrame {
    /// `picture` made ready for matching.
    pub fn new(picture: &RgbaImage) -> Self {
        Self {
            prepared: Prepared::new(GrayImage::from_rgba(picture)),
            alpha: picture.data.chunks_exact(4).map(|p| p[3]).collect(),
        }
    }

    fn size(&self) -> (usize, usize) {
        (self.prepared.image.width, self.prepared.image.height)
    }

    /// Whether the `side × side` square around `(x, y)` is all opaque.
    fn opaque(&self, [x, y]: [usize; 2], side: usize) -> bool {
        let half = side / 2;
        let (w, h) = self.size();
        if x < half || y < half || x + half >= w || y + half >= h {
            return false;
        }
        (y - half..=y + half).all(|row| {
            let start = row * w + x - half;
            self.alpha[start..start + side].iter().all(|&a| a == 255)
        })
    }
}

/// What the matches between two stabilized frames came to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualMotion {
    /// The mean length of the residual displacements, px.
    pub mean_px: f64,
    /// The standard error of that mean, px.
    pub sigma_px: f64,
    /// The mean residual displacement vector, px (a shift or a lag shows here;
    /// a roll averages out of it, not out of `mean_px`).
    pub mean_vector_px: [f64; 2],
    /// The residual's turn about the picture's centre, degrees (clockwise on
    /// screen positive): the least-squares rotation of the matched points
    /// about the centre, after the mean shift. A horizon that tilts shows here.
    pub roll_deg: f64,
    /// The largest residual, px.
    pub largest_px: f64,
    /// Matches used (outliers left out).
    pub matched: usize,
    /// Matches left out as wrong by the normalized median test
    /// ([`crate::dic::outliers`]): each far from its grid neighbours.
    pub outliers: usize,
    /// Grid points tried (inside both pictures).
    pub points: usize,
}

/// Where the virtual camera's `turn` (a ray of the first frame to the
/// second's) moves output pixel `p`, as a displacement, px.
fn expected_displacement(
    output: &Intrinsics,
    turn: &UnitQuaternion<f64>,
    [u, v]: [f64; 2],
) -> Option<[f64; 2]> {
    let ray = Vector3::new(
        (u - output.cx) / output.fx,
        (v - output.cy) / output.fy,
        1.0,
    );
    let r = turn * ray;
    (r.z > 1e-6).then(|| {
        [
            output.fx * r.x / r.z + output.cx - u,
            output.fy * r.y / r.z + output.cy - v,
        ]
    })
}

/// The residual motion from stabilized frame `a` to `b` (same size), whose
/// virtual cameras differ by `turn`; `None` when nothing matched.
pub fn residual_motion(
    a: &ResidualFrame,
    b: &ResidualFrame,
    output: &Intrinsics,
    turn: &UnitQuaternion<f64>,
    settings: &Settings,
) -> Option<ResidualMotion> {
    if a.size() != b.size() {
        return None;
    }
    let (w, h) = a.size();
    let spacing = grid_spacing(w, h);
    let points: Vec<[usize; 2]> = grid_points(w, h, spacing, settings)
        .into_iter()
        .filter(|&p| a.opaque(p, settings.template) && b.opaque(p, settings.template))
        .collect();
    let predicted = |p: [usize; 2]| expected_displacement(output, turn, [p[0] as f64, p[1] as f64]);
    let field = match_field(
        &a.prepared,
        &b.prepared,
        &points,
        |p| predicted(p).map_or([0, 0], |d| d.map(|v| v.round() as i64)),
        settings,
    );
    let found: Vec<([usize; 2], [f64; 2])> = field
        .iter()
        .filter_map(|f| {
            let m = f.result.as_ref().ok()?;
            let e = predicted(f.point)?;
            Some((
                f.point,
                [m.displacement[0] - e[0], m.displacement[1] - e[1]],
            ))
        })
        .collect();
    // A match that jumped to another peak would carry the mean by itself
    // (one 15 px match among 70 adds 0.2 px): the field's outliers are left out.
    let (at, vectors): (Vec<[usize; 2]>, Vec<[f64; 2]>) = found.iter().copied().unzip();
    let outlier = median_outliers(&at, &vectors, spacing);
    let matched: Vec<([f64; 2], [f64; 2])> = found
        .iter()
        .zip(&outlier)
        .filter(|(_, o)| !**o)
        .map(|((p, r), _)| ([p[0] as f64, p[1] as f64], *r))
        .collect();
    let outliers = found.len() - matched.len();
    let residuals: Vec<[f64; 2]> = matched.iter().map(|m| m.1).collect();
    let n = residuals.len();
    if n == 0 {
        return None;
    }
    let lengths: Vec<f64> = residuals.iter().map(|r| r[0].hypot(r[1])).collect();
    let mean = lengths.iter().sum::<f64>() / n as f64;
    let variance = lengths.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / (n.max(2) - 1) as f64;
    let mean_vector = [0, 1].map(|k| residuals.iter().map(|r| r[k]).sum::<f64>() / n as f64);
    let centre = [0.5 * (w as f64 - 1.0), 0.5 * (h as f64 - 1.0)];
    let (mut turn, mut spread) = (0.0, 0.0);
    for (p, r) in &matched {
        let d = [p[0] - centre[0], p[1] - centre[1]];
        let e = [r[0] - mean_vector[0], r[1] - mean_vector[1]];
        turn += d[0] * e[1] - d[1] * e[0];
        spread += d[0] * d[0] + d[1] * d[1];
    }
    Some(ResidualMotion {
        mean_px: mean,
        sigma_px: (variance / n as f64).sqrt(),
        mean_vector_px: mean_vector,
        roll_deg: if spread > 0.0 {
            (turn / spread).atan().to_degrees()
        } else {
            0.0
        },
        largest_px: lengths.iter().copied().fold(0.0, f64::max),
        matched: n,
        outliers,
        points: points.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth random pattern (forty plane waves of random frequency,
    /// direction and phase) shifted right by `dx`.
    fn speckle(width: u32, height: u32, dx: f64) -> RgbaImage {
        speckle_turned(width, height, dx, 0.0)
    }

    /// [`speckle`] turned clockwise on screen by `turn_deg` about the centre.
    fn speckle_turned(width: u32, height: u32, dx: f64, turn_deg: f64) -> RgbaImage {
        let (sin, cos) = turn_deg.to_radians().sin_cos();
        let centre = (
            0.5 * (f64::from(width) - 1.0),
            0.5 * (f64::from(height) - 1.0),
        );
        let mut seed = 0x2545_f491_u64;
        let mut next = || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let waves: Vec<[f64; 4]> = (0..40)
            .map(|_| {
                let (k, a) = (0.08 + 0.5 * next(), std::f64::consts::TAU * next());
                [
                    k * a.cos(),
                    k * a.sin(),
                    std::f64::consts::TAU * next(),
                    0.0,
                ]
            })
            .collect();
        let mut img = RgbaImage::new(width, height);
        for y in 0..height {
            for x in 0..width {
                // The content at (x, y) came from the point turned back by the angle.
                let (px, py) = (f64::from(x) - centre.0, f64::from(y) - centre.1);
                let (u, v) = (
                    cos * px + sin * py + centre.0 - dx,
                    -sin * px + cos * py + centre.1,
                );
                let sum: f64 = waves
                    .iter()
                    .map(|w| (w[0] * u + w[1] * v + w[2]).sin())
                    .sum();
                let l = (128.0 + 16.0 * sum).clamp(0.0, 255.0) as u8;
                let i = (y as usize * width as usize + x as usize) * 4;
                img.data[i..i + 4].copy_from_slice(&[l, l, l, 255]);
            }
        }
        img
    }

    fn output() -> Intrinsics {
        Intrinsics {
            fx: 3000.0,
            fy: 3000.0,
            cx: 159.5,
            cy: 119.5,
        }
    }

    #[test]
    fn a_shift_is_residual_unless_the_virtual_camera_turned_by_it() {
        let (a, b) = (
            ResidualFrame::new(&speckle(320, 240, 0.0)),
            ResidualFrame::new(&speckle(320, 240, 1.5)),
        );
        let settings = Settings::default();
        let still = UnitQuaternion::identity();
        let r = residual_motion(&a, &b, &output(), &still, &settings).unwrap();
        assert!((r.mean_px - 1.5).abs() < 0.05, "{r:?}");
        assert!((r.mean_vector_px[0] - 1.5).abs() < 0.05 && r.mean_vector_px[1].abs() < 0.05);
        // A turn about +y by atan(1.5 / f) moves the picture 1.5 px right (a long
        // focal length, so that it is the same shift everywhere).
        let turn =
            UnitQuaternion::from_scaled_axis(Vector3::new(0.0, (1.5f64 / 3000.0).atan(), 0.0));
        let r = residual_motion(&a, &b, &output(), &turn, &settings).unwrap();
        assert!(r.mean_px < 0.1, "{r:?}");
        assert!(r.matched > 20 && r.matched <= r.points);
    }

    #[test]
    fn a_turn_about_the_centre_is_measured_as_roll() {
        let settings = Settings::default();
        let still = UnitQuaternion::identity();
        let a = ResidualFrame::new(&speckle(320, 240, 0.0));
        for turn in [-1.0, 0.6] {
            let b = ResidualFrame::new(&speckle_turned(320, 240, 0.0, turn));
            let r = residual_motion(&a, &b, &output(), &still, &settings).unwrap();
            assert!((r.roll_deg - turn).abs() < 0.03, "{turn}: {r:?}");
            assert!(r.mean_vector_px[0].abs() < 0.05 && r.mean_vector_px[1].abs() < 0.05);
        }
        let shifted = residual_motion(
            &a,
            &ResidualFrame::new(&speckle(320, 240, 1.5)),
            &output(),
            &still,
            &settings,
        );
        assert!(shifted.unwrap().roll_deg.abs() < 0.01);
    }

    #[test]
    fn large_pictures_are_matched_on_a_grid_of_about_the_same_count() {
        assert_eq!(grid_spacing(320, 240), GRID_SPACING);
        for (w, h) in [(1280, 720), (1920, 1080), (3840, 2160)] {
            let spacing = grid_spacing(w, h);
            let points = grid_points(w, h, spacing, &Settings::default()).len();
            assert!(
                (GRID_POINTS * 2 / 3..=GRID_POINTS * 4 / 3).contains(&points),
                "{w}×{h}: {points} points {spacing} px apart"
            );
        }
    }

    #[test]
    fn transparent_borders_are_not_matched() {
        let picture = speckle(320, 240, 0.0);
        let mut half_clear = picture.clone();
        for p in half_clear.data.chunks_exact_mut(4).take(320 * 120) {
            p[3] = 0;
        }
        let (a, b) = (
            ResidualFrame::new(&picture),
            ResidualFrame::new(&half_clear),
        );
        let all = residual_motion(
            &a,
            &a,
            &output(),
            &UnitQuaternion::identity(),
            &Settings::default(),
        )
        .unwrap();
        let half = residual_motion(
            &a,
            &b,
            &output(),
            &UnitQuaternion::identity(),
            &Settings::default(),
        )
        .unwrap();
        assert!(
            half.points < all.points * 2 / 3,
            "{} of {}",
            half.points,
            all.points
        );
        assert!(
            residual_motion(
                &a,
                &ResidualFrame::new(&RgbaImage::new(10, 10)),
                &output(),
                &UnitQuaternion::identity(),
                &Settings::default()
            )
            .is_none()
        );
    }
}
