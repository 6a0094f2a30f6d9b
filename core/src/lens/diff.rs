//! How far two lenses' projections differ over the image: each pixel of A is
//! unprojected through A and projected through B (B's coordinates scaled to A's
//! image size), either as the two cameras stand or, as mrcal's projection diff
//! does, after the small rotation between their camera frames is taken out (a
//! rotation any pose absorbs: two fits of one lens differ by one, two lenses
//! whose mounts differ by one are the same lens). The one projection
//! difference of the workbench, `lens diff` and the calibration's
//! comparisons.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DVector, Dyn, OMatrix, Owned, Rotation3, U3, Vector3};
use serde::Serialize;

use super::Lens;
use crate::images::colormap::colormap;
use crate::images::rgba::RgbaImage;

/// Whether two lenses' camera frames are turned onto each other before
/// their projections are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Frames {
    /// As they stand: the difference includes what a rotation of the camera
    /// (any view's pose) could absorb.
    AsFitted,
    /// Aligned by the rotation that best maps one onto the other: only what
    /// no pose absorbs is left (as mrcal shows it).
    Aligned,
}

/// Where `b` sees the direction `a` sees at `px`, after turning by `turn`.
fn moved(a: &Lens, b: &Lens, turn: &Rotation3<f64>, px: [f64; 2]) -> Option<[f64; 2]> {
    let ray = Vector3::from(a.unproject_px(px)?);
    b.project_px((turn * ray).into())
}

/// How far (px) `b`, turned by `turn`, projects the direction `a` sees at
/// `px` from `px`; `None` where either lens sees nothing.
pub fn difference_at(a: &Lens, b: &Lens, turn: &Rotation3<f64>, px: [f64; 2]) -> Option<f64> {
    moved(a, b, turn, px).map(|q| (q[0] - px[0]).hypot(q[1] - px[1]))
}

/// The rotation that best maps `a`'s camera frame onto `b`'s over the
/// pixels `at`: a least-squares fit of its rotation vector to the pixel
/// differences, by the `levenberg-marquardt` crate.
pub fn alignment(a: &Lens, b: &Lens, at: &[[f64; 2]]) -> Rotation3<f64> {
    // The pixels both lenses see, the rays `a` sees there.
    let rays: Vec<([f64; 2], Vector3<f64>)> = at
        .iter()
        .filter_map(|&px| {
            let ray = Vector3::from(a.unproject_px(px)?);
            b.project_px(ray.into())?;
            Some((px, ray))
        })
        .collect();
    if rays.is_empty() {
        return Rotation3::identity();
    }
    let problem = Alignment {
        b,
        rays: &rays,
        x: Vector3::zeros(),
    };
    let (solved, report) = LevenbergMarquardt::new().minimize(problem);
    if report.termination.was_successful() && solved.x.iter().all(|v| v.is_finite()) {
        Rotation3::new(solved.x)
    } else {
        Rotation3::identity()
    }
}

/// The alignment's least-squares problem: x the rotation vector, two
/// residuals (px) a ray; a ray that leaves `b`'s view keeps a large, finite residual.
struct Alignment<'a> {
    b: &'a Lens,
    rays: &'a [([f64; 2], Vector3<f64>)],
    x: Vector3<f64>,
}

impl Alignment<'_> {
    fn residuals_at(&self, x: &Vector3<f64>) -> DVector<f64> {
        let turn = Rotation3::new(*x);
        let mut r = DVector::zeros(2 * self.rays.len());
        for (k, (px, ray)) in self.rays.iter().enumerate() {
            let (dx, dy) = match self.b.project_px((turn * ray).into()) {
                Some(q) => (q[0] - px[0], q[1] - px[1]),
                None => (1e4, 1e4),
            };
            r[2 * k] = dx;
            r[2 * k + 1] = dy;
        }
        r
    }
}

impl LeastSquaresProblem<f64, Dyn, U3> for Alignment<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U3>;
    type ParameterStorage = Owned<f64, U3>;

    fn set_params(&mut self, x: &Vector3<f64>) {
        self.x = *x;
    }

    fn params(&self) -> Vector3<f64> {
        self.x
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        Some(self.residuals_at(&self.x))
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U3>> {
        let h = 1e-7;
        let mut j = OMatrix::<f64, Dyn, U3>::zeros(2 * self.rays.len());
        for k in 0..3 {
            let mut step = Vector3::zeros();
            step[k] = h;
            let d = (self.residuals_at(&(self.x + step)) - self.residuals_at(&(self.x - step)))
                / (2.0 * h);
            j.set_column(k, &d);
        }
        Some(j)
    }
}

/// The projection difference over a grid of A's image.
#[derive(Debug, Clone, Serialize)]
pub struct ProjectionDiff {
    /// Whether the cameras were aligned first.
    pub frames: Frames,
    /// The rotation taken out (0 as fitted), degrees.
    pub rotation_deg: f64,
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

/// A grid of `columns` across `lens`'s image with as many rows as its aspect
/// gives (square cells: a 4:3 lens is not stretched to 16:9).
pub fn grid_for(lens: &Lens, columns: usize) -> (usize, usize) {
    let columns = columns.max(1);
    let rows = (columns as f64 * f64::from(lens.height) / f64::from(lens.width.max(1))).round();
    (columns, (rows as usize).max(1))
}

/// How B's calibration was brought to A's image, in words (`None` when both
/// are calibrated at the same size).
pub fn size_matching(a: &Lens, b: &Lens) -> Option<String> {
    if (a.width, a.height) == (b.width, b.height) {
        return None;
    }
    let aspect = |l: &Lens| f64::from(l.width) / f64::from(l.height.max(1));
    let same_aspect = (aspect(a) - aspect(b)).abs() < 1e-3 * aspect(a);
    Some(if same_aspect {
        format!(
            "B was calibrated at {}×{} and is scaled to A's {}×{} (same aspect)",
            b.width, b.height, a.width, a.height
        )
    } else {
        format!(
            "B was calibrated at {}×{} and A at {}×{}: their aspects differ, and B is stretched to A's size (x by {:.4}, y by {:.4}); if one is a crop of the other's sensor, the difference is not the lenses'",
            b.width,
            b.height,
            a.width,
            a.height,
            f64::from(a.width) / f64::from(b.width.max(1)),
            f64::from(a.height) / f64::from(b.height.max(1))
        )
    })
}

/// Compares A and B over a `grid_width × grid_height` grid spanning A's
/// image, their camera frames as `frames` says (aligned over the whole grid).
pub fn projection_diff(
    a: &Lens,
    b: &Lens,
    grid_width: usize,
    grid_height: usize,
    frames: Frames,
) -> ProjectionDiff {
    let b = b.scaled_to(a.width, a.height);
    let (w, h) = (f64::from(a.width), f64::from(a.height));
    let points: Vec<[f64; 2]> = (0..grid_height)
        .flat_map(|j| {
            (0..grid_width).map(move |i| {
                [
                    w * (i as f64 + 0.5) / grid_width as f64,
                    h * (j as f64 + 0.5) / grid_height as f64,
                ]
            })
        })
        .collect();
    let turn = match frames {
        Frames::AsFitted => Rotation3::identity(),
        Frames::Aligned => alignment(a, &b, &points),
    };
    let mut values = Vec::with_capacity(points.len());
    let (mut worst, mut sum_sq, mut n, mut uncovered) = (0.0f64, 0.0, 0usize, 0);
    for &px in &points {
        {
            let d = difference_at(a, &b, &turn, px);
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
        frames,
        rotation_deg: turn.angle().to_degrees(),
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
    /// worst difference (uncovered cells transparent), with its colour scale
    /// labelled under it.
    pub fn heat_map(&self, scale: u32) -> RgbaImage {
        let map = self.map_image(scale);
        let mut img = RgbaImage::new(map.width, map.height + COLOUR_BAR_HEIGHT);
        img.data[..map.data.len()].copy_from_slice(&map.data);
        self.colour_bar(&mut img, map.height);
        img
    }

    /// The map alone, `scale` px per grid cell, coloured from 0 (dark) to
    /// the worst difference (bright), transparent where uncovered (for views
    /// that draw their own scale).
    pub fn map_image(&self, scale: u32) -> RgbaImage {
        let scale = scale.max(1);
        let (w, h) = (
            self.grid_width as u32 * scale,
            self.grid_height as u32 * scale,
        );
        let mut img = RgbaImage::new(w, h);
        let top = self.worst_px.max(1e-9);
        for y in 0..h {
            for x in 0..w {
                let v =
                    self.values_px[(y / scale) as usize * self.grid_width + (x / scale) as usize];
                let color = if v.is_nan() {
                    [0, 0, 0, 0]
                } else {
                    let [r, g, b] = colormap(v / top);
                    [r, g, b, 255]
                };
                img.put(x, y, color);
            }
        }
        img
    }

    /// The scale under the map: the colours from 0 to the worst difference,
    /// labelled at both ends in px.
    fn colour_bar(&self, img: &mut RgbaImage, top: u32) {
        let w = img.width;
        for y in top..img.height {
            for x in 0..w {
                img.put(x, y, [255, 255, 255, 255]);
            }
        }
        let (bar_top, bar_h) = (top + 3, 8);
        for x in 0..w {
            let [r, g, b] = colormap(f64::from(x) / f64::from(w.saturating_sub(1).max(1)));
            for y in bar_top..bar_top + bar_h {
                img.put(x, y, [r, g, b, 255]);
            }
        }
        let label_y = bar_top + bar_h + 2;
        draw_text(img, 2, label_y, "0 PX");
        let worst = format!("{:.3} PX", self.worst_px);
        let width = text_width(&worst);
        draw_text(img, w.saturating_sub(width + 2), label_y, &worst);
    }
}

/// Height of the colour bar under a heat map, px.
const COLOUR_BAR_HEIGHT: u32 = 26;

/// Image pixels per font pixel of the labels.
const FONT_SCALE: u32 = 2;

/// A 3×5 pixel font for the scale's labels: digits, the point and "PX".
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b010, 0b010, 0b010],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        'P' => [0b111, 0b101, 0b111, 0b100, 0b100],
        'X' => [0b101, 0b101, 0b010, 0b101, 0b101],
        ' ' => [0; 5],
        _ => return None,
    })
}

/// Pixels `text` takes across (glyphs 3 font pixels wide, 1 apart).
fn text_width(text: &str) -> u32 {
    (text.chars().count() as u32 * 4).saturating_sub(1) * FONT_SCALE
}

/// Draws `text` in black with its top-left corner at (x, y).
fn draw_text(img: &mut RgbaImage, x: u32, y: u32, text: &str) {
    for (k, c) in text.chars().enumerate() {
        let Some(rows) = glyph(c) else { continue };
        for (dy, row) in rows.iter().enumerate() {
            for dx in 0..3u32 {
                if row >> (2 - dx) & 1 == 0 {
                    continue;
                }
                let (px, py) = (
                    x + (k as u32 * 4 + dx) * FONT_SCALE,
                    y + dy as u32 * FONT_SCALE,
                );
                for (sx, sy) in (0..FONT_SCALE).flat_map(|a| (0..FONT_SCALE).map(move |b| (a, b))) {
                    img.put(px + sx, py + sy, [0, 0, 0, 255]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lens::{Intrinsics, Model};

    fn pinhole(cx: f64) -> Lens {
        Lens {
            model: Model::from_parts("pinhole", &[]).expect("the pinhole"),
            k: Intrinsics {
                fx: 1000.0,
                fy: 1000.0,
                cx,
                cy: 179.5,
            },
            width: 640,
            height: 360,
            focal_length_mm: None,
        }
    }

    #[test]
    fn aligning_takes_out_what_a_turn_of_the_camera_explains() {
        // A principal point 2 px off is, to first order, a turn of 0.11°:
        // a turn moves a ray at angle θ by f·α·(1 + tan²θ), so what is left
        // grows with tan²θ (0.1 at this lens's edge: 0.2 px at most).
        let (a, b) = (pinhole(319.5), pinhole(321.5));
        let fitted = projection_diff(&a, &b, 32, 18, Frames::AsFitted);
        let aligned = projection_diff(&a, &b, 32, 18, Frames::Aligned);
        assert!((fitted.rms_px - 2.0).abs() < 1e-6, "{}", fitted.rms_px);
        assert!(aligned.worst_px < 0.2, "{}", aligned.worst_px);
        assert!(aligned.rms_px < 0.1, "{}", aligned.rms_px);
        let turn = (2.0f64 / 1000.0).atan().to_degrees();
        assert!(
            (aligned.rotation_deg / turn - 1.0).abs() < 0.1,
            "{} vs {turn}",
            aligned.rotation_deg
        );
        // A lens against itself differs by nothing either way.
        let same = projection_diff(&a, &a, 8, 5, Frames::Aligned);
        assert!(same.worst_px < 1e-9 && same.rotation_deg < 1e-9);
    }
}
