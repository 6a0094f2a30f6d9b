//! Values over the frame on a grid of cells: where corners were seen (the
//! coverage), how uncertain the fitted projection is, and how far two fits
//! disagree.

use serde::Serialize;

/// Cells across the frame's width (rows follow the aspect ratio).
pub const GRID_COLUMNS: usize = 16;

/// A grid of square-ish cells over a frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameGrid {
    /// Frame width and height, px.
    pub size: [u32; 2],
    /// Cells across.
    pub columns: usize,
    /// Cells down.
    pub rows: usize,
}

impl FrameGrid {
    /// `columns` cells across a frame of `size`, rows in proportion (at least one).
    pub fn new(size: [u32; 2], columns: usize) -> Self {
        let columns = columns.max(1);
        let rows = ((columns as f64 * f64::from(size[1]) / f64::from(size[0].max(1))).round()
            as usize)
            .max(1);
        Self {
            size,
            columns,
            rows,
        }
    }

    /// How many cells.
    pub fn cells(&self) -> usize {
        self.columns * self.rows
    }

    /// The cell (row-major) holding pixel `px`, `None` outside the frame.
    pub fn cell_of(&self, px: [f64; 2]) -> Option<usize> {
        let (w, h) = (f64::from(self.size[0]), f64::from(self.size[1]));
        if !(px[0] >= 0.0 && px[0] < w && px[1] >= 0.0 && px[1] < h) {
            return None;
        }
        let c = ((px[0] / w * self.columns as f64) as usize).min(self.columns - 1);
        let r = ((px[1] / h * self.rows as f64) as usize).min(self.rows - 1);
        Some(r * self.columns + c)
    }

    /// The centre of cell `cell`, px.
    pub fn centre(&self, cell: usize) -> [f64; 2] {
        let (c, r) = (cell % self.columns, cell / self.columns);
        [
            (c as f64 + 0.5) * f64::from(self.size[0]) / self.columns as f64,
            (r as f64 + 0.5) * f64::from(self.size[1]) / self.rows as f64,
        ]
    }
}

/// A value per cell (row-major), `None` where there is none.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameMap {
    /// The grid.
    pub grid: FrameGrid,
    /// Each cell's value.
    pub values: Vec<Option<f64>>,
}

impl FrameMap {
    /// `value` at each cell's centre.
    pub fn at_centres(grid: FrameGrid, value: impl Fn([f64; 2]) -> Option<f64>) -> Self {
        Self {
            values: (0..grid.cells()).map(|c| value(grid.centre(c))).collect(),
            grid,
        }
    }

    /// How many of `points` fall in each cell.
    pub fn counts(grid: FrameGrid, points: impl IntoIterator<Item = [f64; 2]>) -> Self {
        let mut counts = vec![0usize; grid.cells()];
        for p in points {
            if let Some(c) = grid.cell_of(p) {
                counts[c] += 1;
            }
        }
        Self {
            grid,
            values: counts.into_iter().map(|n| Some(n as f64)).collect(),
        }
    }

    /// The value at pixel `px`'s cell.
    pub fn at(&self, px: [f64; 2]) -> Option<f64> {
        self.values[self.grid.cell_of(px)?]
    }

    /// The largest value over the cells where `mask` holds a positive value.
    pub fn max_where(&self, mask: &FrameMap) -> Option<f64> {
        self.masked(mask).into_iter().reduce(f64::max)
    }

    /// The median value over the cells where `mask` holds a positive value.
    pub fn median_where(&self, mask: &FrameMap) -> Option<f64> {
        crate::dic::field::median(&mut self.masked(mask))
    }

    /// The values of the cells where `mask` holds a positive value.
    fn masked(&self, mask: &FrameMap) -> Vec<f64> {
        self.values
            .iter()
            .zip(&mask.values)
            .filter(|(_, m)| m.is_some_and(|m| m > 0.0))
            .filter_map(|(v, _)| v.filter(|v| v.is_finite()))
            .collect()
    }

    /// The fraction of cells with a positive value.
    pub fn fraction_positive(&self) -> f64 {
        let n = self
            .values
            .iter()
            .filter(|v| v.is_some_and(|v| v > 0.0))
            .count();
        n as f64 / self.values.len().max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_follow_the_aspect_ratio_and_hold_their_centres() {
        let g = FrameGrid::new([1920, 1080], 16);
        assert_eq!((g.columns, g.rows), (16, 9));
        for cell in 0..g.cells() {
            assert_eq!(g.cell_of(g.centre(cell)), Some(cell));
        }
        assert_eq!(g.cell_of([0.0, 0.0]), Some(0));
        assert_eq!(g.cell_of([1919.9, 1079.9]), Some(g.cells() - 1));
        assert_eq!(g.cell_of([1920.0, 10.0]), None);
        assert_eq!(g.cell_of([f64::NAN, 10.0]), None);
    }

    #[test]
    fn counts_and_masks_read_only_the_seen_cells() {
        let g = FrameGrid::new([100, 100], 2);
        let seen = FrameMap::counts(g, [[10.0, 10.0], [20.0, 20.0], [90.0, 90.0]]);
        assert_eq!(
            seen.values,
            vec![Some(2.0), Some(0.0), Some(0.0), Some(1.0)]
        );
        assert_eq!(seen.fraction_positive(), 0.5);
        let v = FrameMap::at_centres(g, |p| Some(p[0] + p[1]));
        assert_eq!(v.max_where(&seen), Some(150.0));
        assert_eq!(v.median_where(&seen), Some(100.0));
    }
}
