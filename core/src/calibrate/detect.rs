//! The board found in one view: its inner corners detected and labelled by
//! the `calib-targets-chessboard` crate (ChESS corners, then a grid proven
//! corner by corner, which leaves out what it cannot prove rather than guess),
//! then each corner refined with its covariance ([`super::corner`]).

use calib_targets_chessboard::{
    ChessboardDetector, ChessboardParams, GrayImageView, default_chess_config, detect_corners,
};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use rayon::prelude::*;
use serde::Serialize;

use super::board::Board;
use super::corner::{CornerRejection, CornerSettings, RefinedCorner, refine_corner};
use crate::dic::field::median;
use crate::images::gray::GrayImage;
use crate::imported::contain::{ContainError, contained};

/// The longest the chessboard detector may take on one view.
const DETECTOR_BUDGET: Duration = Duration::from_secs(120);

/// One inner corner of the board, found and refined.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoardCorner {
    /// Its (column, row) on the board. A partly seen board is labelled from
    /// the first corner seen, which each view's own pose absorbs.
    pub grid: [u32; 2],
    /// The refined corner.
    pub corner: RefinedCorner,
}

/// A corner the detector labelled that refinement turned down.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TurnedDown {
    /// Its (column, row).
    pub grid: [u32; 2],
    /// Where the detector put it, px.
    pub detected: [f64; 2],
    /// Why.
    pub why: CornerRejection,
}

/// The board in one view.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoardView {
    /// The refined corners, row by row.
    pub corners: Vec<BoardCorner>,
    /// The labelled corners refinement turned down.
    pub turned_down: Vec<TurnedDown>,
    /// The median edge blur of the refined corners, px: the view's sharpness.
    pub blur_px: f64,
    /// The median side of a square, px.
    pub square_px: f64,
}

/// Two views closer than this (rms over their corners) show one board pose.
pub const REPEATED_VIEW_PX: f64 = 0.1;

impl BoardView {
    /// The rms distance, px, between this view's corners and `other`'s
    /// when both saw nearly the same corners (nine in ten of each view's
    /// labels shared); `None` when they saw different parts of the board.
    pub fn rms_distance_to(&self, other: &BoardView) -> Option<f64> {
        let theirs: std::collections::HashMap<[u32; 2], [f64; 2]> = other
            .corners
            .iter()
            .map(|c| (c.grid, c.corner.position))
            .collect();
        let shared: Vec<f64> = self
            .corners
            .iter()
            .filter_map(|c| {
                let p = theirs.get(&c.grid)?;
                let (dx, dy) = (c.corner.position[0] - p[0], c.corner.position[1] - p[1]);
                Some(dx * dx + dy * dy)
            })
            .collect();
        let most = self.corners.len().max(other.corners.len());
        if shared.is_empty() || shared.len() * 10 < most * 9 {
            return None;
        }
        Some((shared.iter().sum::<f64>() / shared.len() as f64).sqrt())
    }
}

/// Why a view gives no usable board.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
pub enum ViewRejection {
    /// No chessboard was found.
    #[error("no chessboard found")]
    NoBoard,
    /// The grid found has more corners along a side than the board.
    #[error("the grid found is {found:?} corners, larger than the board's {board:?}")]
    LargerThanBoard {
        /// Columns × rows found.
        found: [u32; 2],
        /// The board's inner corners.
        board: [u32; 2],
    },
    /// Too few corners survived refinement, or they lie along one line.
    #[error(
        "{refined} corners refined of {labelled} labelled (at least {needed}, over two rows and columns)"
    )]
    TooFewCorners {
        /// Corners refined.
        refined: usize,
        /// Corners the detector labelled.
        labelled: usize,
        /// The least a view needs.
        needed: usize,
    },
    /// The chessboard detector (a dependency) failed inside or ran past its
    /// budget: the view is skipped, the failure named.
    #[error("the chessboard detector {0}")]
    DetectorFailed(String),
    /// The board is where an earlier view saw it: the same picture again, or
    /// a board that did not move. A repeat adds no information on the lens
    /// and would make the cross-validation's halves agree by construction.
    #[error(
        "the same board pose as {of} (corners {rms_px:.3} px apart): a repeated view adds nothing"
    )]
    Repeated {
        /// The earlier view.
        of: String,
        /// The rms distance between their corners, px.
        rms_px: f64,
    },
    /// The view is too blurred (motion or focus).
    #[error("blurred: edges spread over {blur_px:.2} px (limit {limit_px:.2})")]
    Blurred {
        /// The median corner blur, px.
        blur_px: f64,
        /// The limit, px.
        limit_px: f64,
    },
}

impl ViewRejection {
    /// The reason in a few words, the same for every view turned down for it
    /// ("no chessboard", "blurred", …), for counts.
    pub fn kind(&self) -> &'static str {
        match self {
            ViewRejection::NoBoard => "no chessboard",
            ViewRejection::LargerThanBoard { .. } => "a grid larger than the board",
            ViewRejection::TooFewCorners { .. } => "too few corners",
            ViewRejection::Blurred { .. } => "blurred",
            ViewRejection::DetectorFailed(_) => "the detector failed",
            ViewRejection::Repeated { .. } => "a repeated view",
        }
    }
}

/// What makes a view usable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewSettings {
    /// The corner refinement's settings (its window is narrowed where squares are small).
    pub corner: CornerSettings,
    /// The largest median corner blur of a usable view, px.
    pub max_blur_px: f64,
    /// The fewest refined corners of a usable view.
    pub min_corners: usize,
}

impl Default for ViewSettings {
    fn default() -> Self {
        Self {
            corner: CornerSettings::default(),
            max_blur_px: 1.5,
            min_corners: 12,
        }
    }
}

/// The image's levels as bytes, as the detector reads them.
fn bytes(image: &GrayImage) -> Vec<u8> {
    image
        .data
        .iter()
        .map(|&v| v.round().clamp(0.0, 255.0) as u8)
        .collect()
}

/// A labelled corner: its place in the detector's grid (from the grid's
/// first column and row), where the detector put it, and its refinement.
type LabelledCorner = ([u32; 2], [f64; 2], Result<RefinedCorner, CornerRejection>);

/// Where the board's own corners lie in the grid the detector labelled: an
/// offset and whether the detector's first axis runs along the board's rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct BoardWindow {
    offset: [u32; 2],
    size: [u32; 2],
    transposed: bool,
}

impl BoardWindow {
    /// A labelled corner's (column, row) on the board, or `None` outside it.
    fn grid_of(&self, g: [u32; 2]) -> Option<[u32; 2]> {
        let (u, v) = (
            g[0].checked_sub(self.offset[0])?,
            g[1].checked_sub(self.offset[1])?,
        );
        if u >= self.size[0] || v >= self.size[1] {
            return None;
        }
        Some(if self.transposed { [v, u] } else { [u, v] })
    }
}

/// The board's corners in a labelled grid of `found` columns × rows: the
/// whole grid when it fits the board either way round (a partly seen board),
/// else the window of the board's size whose corners are the board's own.
/// A board whose outer squares run to its edge shows the detector more
/// corners than it has (where those squares meet what lies beyond): of
/// every placement the window that holds the most refined corners wins, and
/// of those the one of the strongest contrast, since a junction with the
/// background is never as bright against dark as the board's own squares.
/// `None` when no window of the board's size fits the grid.
fn board_window(
    found: [u32; 2],
    inner: [u32; 2],
    refined: &[LabelledCorner],
) -> Option<BoardWindow> {
    let [columns, rows] = found;
    let [cols, rws] = inner;
    for (size, transposed) in [([cols, rws], false), ([rws, cols], true)] {
        if columns <= size[0] && rows <= size[1] {
            return Some(BoardWindow {
                offset: [0, 0],
                size,
                transposed,
            });
        }
    }
    let mut best: Option<((usize, f64), BoardWindow)> = None;
    for (size, transposed) in [([cols, rws], false), ([rws, cols], true)] {
        for du in 0..=columns.saturating_sub(size[0]) {
            for dv in 0..=rows.saturating_sub(size[1]) {
                let window = BoardWindow {
                    offset: [du, dv],
                    size,
                    transposed,
                };
                let inside = refined
                    .iter()
                    .filter(|(g, _, _)| window.grid_of(*g).is_some())
                    .filter_map(|(_, _, r)| r.as_ref().ok());
                let score = inside.fold((0usize, 0.0f64), |(n, c), corner| {
                    (n + 1, c + corner.contrast)
                });
                if best
                    .as_ref()
                    .is_none_or(|(b, _)| score.0 > b.0 || (score.0 == b.0 && score.1 > b.1))
                {
                    best = Some((score, window));
                }
            }
        }
    }
    best.filter(|(score, _)| score.0 > 0).map(|(_, w)| w)
}

/// Finds `board` in `image` and refines its corners.
pub fn find_board(
    image: &GrayImage,
    board: &Board,
    settings: &ViewSettings,
) -> Result<BoardView, ViewRejection> {
    let data = bytes(image);
    let (width, height) = (image.width, image.height);
    // The detector is a dependency: its panic or hang must not end the
    // calibration, only skip this view.
    let found = contained(
        "chessboard detection",
        DETECTOR_BUDGET,
        Arc::new(AtomicBool::new(false)),
        move || {
            let view = GrayImageView {
                width,
                height,
                data: &data,
            };
            let cloud = detect_corners(&view, &default_chess_config());
            let detection = ChessboardDetector::new(ChessboardParams::default())
                .ok()
                .and_then(|d| d.detect(&cloud));
            (cloud, detection)
        },
    );
    let (cloud, detection) = found.map_err(|e| match e {
        ContainError::Panicked { message, .. } => {
            ViewRejection::DetectorFailed(format!("failed inside (a panic: {message})"))
        }
        ContainError::TimedOut { seconds, .. } => {
            ViewRejection::DetectorFailed(format!("took longer than {seconds:.0} s"))
        }
    })?;
    let detection = detection.ok_or(ViewRejection::NoBoard)?;
    let labelled: Vec<([i64; 2], [f64; 2], [f64; 2])> = detection
        .corners
        .iter()
        .filter_map(|c| {
            let axes = cloud.get(c.input_index)?.axes;
            Some((
                [i64::from(c.grid.u), i64::from(c.grid.v)],
                [f64::from(c.position.x), f64::from(c.position.y)],
                [f64::from(axes[0].angle), f64::from(axes[1].angle)],
            ))
        })
        .collect();
    let span = |k: usize| {
        let (lo, hi) = labelled.iter().fold((i64::MAX, i64::MIN), |(lo, hi), c| {
            (lo.min(c.0[k]), hi.max(c.0[k]))
        });
        (lo, (hi - lo + 1).max(0) as u32)
    };
    let ((u0, columns), (v0, rows)) = (span(0), span(1));
    // Each corner's window stays inside its squares: under 0.4 of the
    // distance to its nearest labelled neighbour.
    let nearest = |i: usize| {
        labelled
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, o)| (o.1[0] - labelled[i].1[0]).hypot(o.1[1] - labelled[i].1[1]))
            .fold(f64::INFINITY, f64::min)
    };
    let mut squares: Vec<f64> = (0..labelled.len()).map(nearest).collect();
    let refined: Vec<_> = labelled
        .par_iter()
        .zip(&squares)
        .map(|(&(g, detected, angles), square)| {
            let half = ((0.4 * square).floor() as usize).clamp(3, settings.corner.half_window);
            let corner_settings = CornerSettings {
                half_window: half,
                ..settings.corner
            };
            (
                [(g[0] - u0) as u32, (g[1] - v0) as u32],
                detected,
                refine_corner(image, detected, angles, &corner_settings),
            )
        })
        .collect();
    let window = board_window([columns, rows], board.inner, &refined).ok_or(
        ViewRejection::LargerThanBoard {
            found: [columns, rows],
            board: board.inner,
        },
    )?;
    let mut corners = Vec::new();
    let mut turned_down = Vec::new();
    for (g, detected, result) in refined {
        let Some(grid) = window.grid_of(g) else {
            continue;
        };
        match result {
            Ok(corner) => corners.push(BoardCorner { grid, corner }),
            Err(why) => turned_down.push(TurnedDown {
                grid,
                detected,
                why,
            }),
        }
    }
    corners.sort_by_key(|c| (c.grid[1], c.grid[0]));
    let distinct = |k: usize| {
        let mut v: Vec<u32> = corners.iter().map(|c| c.grid[k]).collect();
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    if corners.len() < settings.min_corners || distinct(0) < 2 || distinct(1) < 2 {
        return Err(ViewRejection::TooFewCorners {
            refined: corners.len(),
            labelled: labelled.len(),
            needed: settings.min_corners,
        });
    }
    // Both medians are of at least `min_corners` values.
    let blur_px = median(&mut corners.iter().map(|c| c.corner.blur_px).collect::<Vec<_>>())
        .unwrap_or(f64::NAN);
    if !(blur_px <= settings.max_blur_px) {
        return Err(ViewRejection::Blurred {
            blur_px,
            limit_px: settings.max_blur_px,
        });
    }
    Ok(BoardView {
        corners,
        turned_down,
        blur_px,
        square_px: median(&mut squares).unwrap_or(f64::NAN),
    })
}
