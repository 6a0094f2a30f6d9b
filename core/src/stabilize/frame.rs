//! The CPU reference of the stabilized preview: every output pixel sampled
//! from the recorded picture where its [`FramePlan`] sends it, bilinear and
//! multithreaded. The GPU preview does the same math in f32.
//!
//! Where a pixel samples is a smooth function of the pixel (a lens, a
//! rotation per line), so it is worked out exactly on a mesh every
//! [`MESH_STEP`] pixels (each node started from its neighbour's line) and
//! interpolated between (as a remap table is), and exactly at every pixel of
//! a cell whose corners do not all see the lens. Along a row a cell's
//! positions lie on a line: where both its ends are inside the picture, the
//! stretch is sampled in fixed point without the edge's checks
//! ([`RgbaImage::sample_line_inside`], within a level of
//! [`RgbaImage::sample_bilinear`]).

use rayon::prelude::*;

use crate::images::rgba::RgbaImage;

use super::plan::{FramePlan, StabilizeError};

/// Output pixels between the mesh's exact positions (the interpolation is
/// within 0.01 px of the exact position on the demo's fisheye lens with a
/// rolling shutter: `stabilize::frame::tests`).
pub const MESH_STEP: u32 = 4;

/// What turns a recorded picture into its stabilized one through a plan: the
/// CPU here ([`CpuRemap`]), a GPU in the app.
pub trait Remap {
    /// `picture` stabilized through `plan` (the same size); output pixels
    /// whose ray misses the lens or the picture are transparent.
    fn remap(&mut self, picture: &RgbaImage, plan: &FramePlan) -> Result<RgbaImage, String>;
}

/// [`stabilize_picture`] on `threads` threads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CpuRemap {
    /// Threads the rows are shared among.
    pub threads: usize,
}

impl Remap for CpuRemap {
    fn remap(&mut self, picture: &RgbaImage, plan: &FramePlan) -> Result<RgbaImage, String> {
        stabilize_picture(picture, plan, self.threads).map_err(|e| e.to_string())
    }
}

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
    let mesh = SourceMesh::new(plan, MESH_STEP);
    let mut out = RgbaImage::new(got.0, got.1);
    out.fill_rows(threads, |y, row| mesh.fill_row(plan, picture, y, row));
    Ok(out)
}

/// Where output pixels sample, exact at the mesh's nodes.
struct SourceMesh {
    /// The nodes' columns and rows, px (the last at the picture's edge).
    xs: Vec<u32>,
    ys: Vec<u32>,
    /// Each node's source position, row by row.
    nodes: Vec<Option<[f64; 2]>>,
    /// Pixels between nodes.
    step: u32,
}

impl SourceMesh {
    fn new(plan: &FramePlan, step: u32) -> Self {
        let step = step.max(1);
        let axis = |n: u32| -> Vec<u32> {
            let last = n.saturating_sub(1);
            let mut v: Vec<u32> = (0..last).step_by(step as usize).collect();
            v.push(last);
            v
        };
        let (xs, ys) = (axis(plan.size.0), axis(plan.size.1));
        let nodes = ys
            .par_iter()
            .flat_map_iter(|&y| {
                // Each node starts from the one before it in the row.
                let mut near = None;
                xs.iter().map(move |&x| {
                    near = plan.source_position_near(f64::from(x), f64::from(y), near);
                    near
                })
            })
            .collect();
        Self {
            xs,
            ys,
            nodes,
            step,
        }
    }

    /// Output row `y` cut into spans in order: the cells whose four corners
    /// see the lens (their positions interpolated), and the pixels between
    /// that do not (worked out exactly). The cell and its corners are looked
    /// up once per cell.
    fn row_spans(&self, width: u32, y: u32, mut each: impl FnMut(Span)) {
        // Nodes lie every `step` px but the last (at the edge): a division
        // finds the cell, the last cell taking the remainder.
        let j = ((y / self.step) as usize).min(self.ys.len().saturating_sub(2));
        let w = self.xs.len();
        let (Some(&y1), true) = (self.ys.get(j + 1), w >= 2) else {
            return each(Span::Exact(0..width));
        };
        let y0 = self.ys[j];
        let ty = f64::from(y - y0) / f64::from((y1 - y0).max(1));
        for i in 0..w - 1 {
            let (x0, x1) = (self.xs[i], self.xs[i + 1]);
            // The last cell holds its right edge too.
            let end = if i + 2 == w { width } else { x1 };
            let corners = [
                self.nodes[j * w + i],
                self.nodes[j * w + i + 1],
                self.nodes[(j + 1) * w + i],
                self.nodes[(j + 1) * w + i + 1],
            ];
            each(match corners {
                [Some(a), Some(b), Some(c), Some(d)] => Span::Cell(Cell::new(
                    x0..end,
                    f64::from((x1 - x0).max(1)),
                    [a, b, c, d],
                    ty,
                )),
                _ => Span::Exact(x0..end),
            });
        }
    }

    /// Where each pixel of output row `y` samples, in order, handed to
    /// `each` with its column (`None` where the ray misses the lens).
    #[cfg(test)]
    fn row_positions(&self, plan: &FramePlan, y: u32, mut each: impl FnMut(u32, Option<[f64; 2]>)) {
        self.row_spans(plan.size.0, y, |span| match span {
            Span::Cell(cell) => cell.columns.clone().for_each(|x| each(x, Some(cell.at(x)))),
            Span::Exact(columns) => columns.for_each(|x| {
                each(x, plan.source_position(f64::from(x), f64::from(y)));
            }),
        });
    }

    /// Output row `y` (RGBA, `row`): each pixel sampled from `picture`
    /// where it lands, transparent where that is off the lens or picture.
    fn fill_row(&self, plan: &FramePlan, picture: &RgbaImage, y: u32, row: &mut [u8]) {
        let put = |row: &mut [u8], x: u32, color: Option<[u8; 4]>| {
            let at = x as usize * 4;
            row[at..at + 4].copy_from_slice(&color.unwrap_or([0, 0, 0, 0]));
        };
        self.row_spans(plan.size.0, y, |span| match span {
            // The stretch's positions lie on a line: when both its ends are
            // inside the picture, no pixel needs the edge's care.
            Span::Cell(cell)
                if picture.sample_line_inside(
                    cell.start,
                    cell.per_column,
                    &mut row[cell.columns.start as usize * 4..cell.columns.end as usize * 4],
                ) => {}
            Span::Cell(cell) => {
                for x in cell.columns.clone() {
                    let p = cell.at(x);
                    put(row, x, picture.sample_bilinear(p[0], p[1]));
                }
            }
            Span::Exact(columns) => {
                for x in columns {
                    let p = plan.source_position(f64::from(x), f64::from(y));
                    put(row, x, p.and_then(|p| picture.sample_bilinear(p[0], p[1])));
                }
            }
        });
    }
}

/// A stretch of an output row: see [`SourceMesh::row_spans`].
enum Span {
    /// Inside a mesh cell whose corners all see the lens.
    Cell(Cell),
    /// Columns whose positions are worked out one by one.
    Exact(std::ops::Range<u32>),
}

/// One row's stretch through a mesh cell.
struct Cell {
    /// The output columns.
    columns: std::ops::Range<u32>,
    /// The source position of the stretch's first column.
    start: [f64; 2],
    /// How far the source position moves per column.
    per_column: [f64; 2],
}

impl Cell {
    /// The stretch of row `ty` (0..1 down the cell) through a cell `span`
    /// px wide whose corners' source positions are `[top left, top right,
    /// bottom left, bottom right]`.
    fn new(columns: std::ops::Range<u32>, span: f64, corners: [[f64; 2]; 4], ty: f64) -> Self {
        let [a, b, c, d] = corners;
        let left = [a[0] + (c[0] - a[0]) * ty, a[1] + (c[1] - a[1]) * ty];
        let right = [b[0] + (d[0] - b[0]) * ty, b[1] + (d[1] - b[1]) * ty];
        Self {
            columns,
            start: left,
            per_column: [(right[0] - left[0]) / span, (right[1] - left[1]) / span],
        }
    }

    /// The source position of column `x`, bilinear between the corners.
    #[inline]
    fn at(&self, x: u32) -> [f64; 2] {
        let dx = f64::from(x - self.columns.start);
        [
            self.start[0] + self.per_column[0] * dx,
            self.start[1] + self.per_column[1] * dx,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stabilize::plan::{StabilizeSettings, Stabilizer};
    use crate::synth::{SynthConfig, synthesize_clip};

    #[test]
    fn the_mesh_samples_within_a_hundredth_of_a_pixel_of_the_exact_position() {
        // A turning camera, the demo's fisheye lens and a rolling shutter.
        let config = SynthConfig {
            frames: 6,
            ..SynthConfig::default()
        };
        assert!(config.readout_us > 0.0);
        let clip = synthesize_clip(&config).unwrap();
        let size = (config.width, config.height);
        let s = Stabilizer::new(&clip, size, StabilizeSettings::default()).unwrap();
        let plan = s.plan(&clip, 3).unwrap();
        let mesh = SourceMesh::new(&plan, MESH_STEP);
        let mut worst = 0.0f64;
        let mut seen = 0;
        for y in (0..size.1).step_by(3) {
            let mut next = 0;
            mesh.row_positions(&plan, y, |x, p| {
                // Every pixel of the row, once, in order.
                assert_eq!(x, next);
                next += 1;
                seen += 1;
                match (p, plan.source_position(f64::from(x), f64::from(y))) {
                    (Some(a), Some(b)) => worst = worst.max((a[0] - b[0]).hypot(a[1] - b[1])),
                    (None, None) => {}
                    other => panic!("({x}, {y}): {other:?}"),
                }
            });
            assert_eq!(next, size.0);
        }
        assert!(seen > 0);
        assert!(
            worst < 0.01,
            "the mesh is {worst} px from the exact position"
        );
    }
}
