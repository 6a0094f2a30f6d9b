//! Two fitted lenses compared over the frame: each pixel is unprojected
//! through the first and projected through the second, either as fitted or,
//! as mrcal compares models, after the small rotation between their camera
//! frames (which the views' poses absorb, so no corner can fix it) is taken
//! out. The cross-validation fits two halves of the views apart and compares
//! them both ways, against what their projection σ allow: a difference much
//! larger says the model or the corners' σ are wrong. The halves' camera
//! frames differ by a rotation no pose can fix (their principal points trade
//! against the boards' tilts), so the aligned difference is the one that
//! judges the lens; the difference as fitted is shown beside it.

use nalgebra::Rotation3;
use serde::Serialize;

use super::board::Board;
use super::detect::BoardView;
use super::fit::{Calibration, CalibrationError, FIT_BUDGET, calibrate_timed};
use super::kind::Kind;
use super::maps::{FrameGrid, FrameMap};
use super::motion::{Timing, units};
use super::problem::MIN_VIEWS;
use crate::lens::Lens;
use crate::lens::diff::{Frames, alignment, difference_at};

/// How far `b`'s projection is from `a`'s at each cell of `grid`, px, with the
/// frames as `frames` says (aligned over the cells `seen` marks, all cells
/// when it marks none).
pub fn projection_difference(
    a: &Lens,
    b: &Lens,
    grid: FrameGrid,
    seen: &FrameMap,
    frames: Frames,
) -> FrameMap {
    if frames == Frames::AsFitted {
        let none = Rotation3::identity();
        return FrameMap::at_centres(grid, |px| difference_at(a, b, &none, px));
    }
    let mut at: Vec<[f64; 2]> = (0..grid.cells())
        .filter(|&c| seen.values[c].is_some_and(|n| n > 0.0))
        .map(|c| grid.centre(c))
        .collect();
    if at.is_empty() {
        at = (0..grid.cells()).map(|c| grid.centre(c)).collect();
    }
    let turn = alignment(a, b, &at);
    FrameMap::at_centres(grid, |px| difference_at(a, b, &turn, px))
}

/// Two halves of the views fitted apart and compared.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CrossValidation {
    /// The views in each half (positions among the views fitted).
    pub halves: [Vec<usize>; 2],
    /// Each half's reprojection rms, px.
    pub rms_px: [f64; 2],
    /// The halves' projection difference at each cell as fitted, px.
    pub difference: FrameMap,
    /// The same with the halves' camera frames aligned, px.
    pub aligned: FrameMap,
    /// What the halves' uncertainties allow at each cell: √(σ₁² + σ₂²), px.
    pub expected: FrameMap,
    /// The median difference over the cells where corners were seen, px.
    pub median_seen_px: Option<f64>,
    /// The largest difference there, px.
    pub max_seen_px: Option<f64>,
    /// The median of difference / expected there.
    pub ratio_seen: Option<f64>,
    /// The median aligned difference where corners were seen, px.
    pub median_seen_aligned_px: Option<f64>,
    /// The largest aligned difference there, px.
    pub max_seen_aligned_px: Option<f64>,
    /// The median of the aligned difference / expected there: about 1 or less
    /// when the model fits and the corners' σ are honest; well above when
    /// they are not.
    pub ratio_seen_aligned: Option<f64>,
}

/// Fits `kind` to two halves of `views` (alternate views, or with `timing`
/// alternate runs of consecutive frames, so that each half spans the
/// recording) and compares them over `grid`; `seen` marks the
/// cells where corners were seen; each half's σ hold its noise's and, when
/// measured, the whole set's spread over the views (`view_covariance`,
/// [`super::spread`]) twice over (half the views).
pub fn cross_validate(
    views: &[BoardView],
    timing: Option<&Timing>,
    board: &Board,
    kind: Kind,
    grid: FrameGrid,
    seen: &FrameMap,
    view_covariance: Option<&nalgebra::DMatrix<f64>>,
) -> Result<CrossValidation, CalibrationError> {
    if views.len() < 2 * MIN_VIEWS {
        return Err(CalibrationError::TooFewViews {
            views: views.len(),
            needed: 2 * MIN_VIEWS,
        });
    }
    let units = units(views.len(), timing);
    let halves: [Vec<usize>; 2] = [0, 1].map(|h| {
        let mut half: Vec<usize> = units.iter().skip(h).step_by(2).flatten().copied().collect();
        half.sort_unstable();
        half
    });
    if halves.iter().any(|h| h.len() < MIN_VIEWS) {
        return Err(CalibrationError::TooFewViews {
            views: halves[0].len().min(halves[1].len()),
            needed: MIN_VIEWS,
        });
    }
    let fit = |half: &[usize]| -> Result<Calibration, CalibrationError> {
        let mine: Vec<BoardView> = half.iter().map(|&k| views[k].clone()).collect();
        let timing = timing.map(|t| t.subset(half));
        calibrate_timed(&mine, timing.as_ref(), board, grid.size, kind, FIT_BUDGET)
    };
    let (a, b) = rayon::join(|| fit(&halves[0]), || fit(&halves[1]));
    let (mut a, mut b) = (a?, b?);
    a.view_covariance = view_covariance.map(|c| c * 2.0);
    b.view_covariance = a.view_covariance.clone();
    // As fitted, as the σ that says what the halves may differ by (the σ
    // are as fitted too, so they also hold the rotation's share: the aligned
    // ratio is the gentler of the two).
    let difference = projection_difference(&a.lens, &b.lens, grid, seen, Frames::AsFitted);
    let aligned = projection_difference(&a.lens, &b.lens, grid, seen, Frames::Aligned);
    let expected = FrameMap::at_centres(grid, |px| {
        Some(a.projection_sigma_px(px)?.hypot(b.projection_sigma_px(px)?))
    });
    let ratio = |d: &FrameMap| FrameMap {
        grid,
        values: d
            .values
            .iter()
            .zip(&expected.values)
            .map(|(d, e)| Some(d.as_ref()? / e.filter(|e| *e > 0.0)?))
            .collect(),
    };
    Ok(CrossValidation {
        rms_px: [a.rms_px, b.rms_px],
        median_seen_px: difference.median_where(seen),
        max_seen_px: difference.max_where(seen),
        ratio_seen: ratio(&difference).median_where(seen),
        median_seen_aligned_px: aligned.median_where(seen),
        max_seen_aligned_px: aligned.max_where(seen),
        ratio_seen_aligned: ratio(&aligned).median_where(seen),
        halves,
        difference,
        aligned,
        expected,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lens::{Intrinsics, Model};

    fn lens(fx: f64, cx: f64) -> Lens {
        Lens {
            model: Model::from_parts("opencv_fisheye", &[0.05, -0.01, 0.0, 0.0]).unwrap(),
            k: Intrinsics {
                fx,
                fy: fx,
                cx,
                cy: 180.0,
            },
            width: 640,
            height: 360,
            focal_length_mm: None,
        }
    }

    #[test]
    fn a_lens_against_itself_differs_nowhere() {
        let grid = FrameGrid::new([640, 360], 8);
        let none = FrameMap::counts(grid, []);
        let d = projection_difference(
            &lens(400.0, 320.0),
            &lens(400.0, 320.0),
            grid,
            &none,
            Frames::Aligned,
        );
        assert!(d.values.iter().all(|v| v.is_some_and(|v| v < 1e-9)));
    }

    #[test]
    fn a_shifted_principal_point_is_a_turn_and_is_aligned_away() {
        // Near the centre a principal point 2 px over is a small rotation of
        // the camera frame: aligned, only the distortion's share is left.
        let grid = FrameGrid::new([640, 360], 8);
        let all = FrameMap::counts(grid, (0..grid.cells()).map(|c| grid.centre(c)));
        let d = projection_difference(
            &lens(400.0, 320.0),
            &lens(400.0, 322.0),
            grid,
            &all,
            Frames::Aligned,
        );
        let unaligned = projection_difference(
            &lens(400.0, 320.0),
            &lens(400.0, 322.0),
            grid,
            &all,
            Frames::AsFitted,
        );
        assert!((unaligned.at([320.0, 180.0]).unwrap() - 2.0).abs() < 0.05);
        let worst = d.values.iter().flatten().fold(0.0f64, |a, &b| a.max(b));
        assert!(worst < 0.25, "worst {worst} of the 2 px shift");
        // A focal length 1 % longer is no rotation: it shows, growing outwards.
        let d = projection_difference(
            &lens(400.0, 320.0),
            &lens(404.0, 320.0),
            grid,
            &all,
            Frames::Aligned,
        );
        let corner = d.values[0].unwrap();
        let centre = d.at([320.0, 180.0]).unwrap();
        assert!(corner > 2.0 && corner > 5.0 * centre, "{corner} {centre}");
    }
}
