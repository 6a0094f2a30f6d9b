//! Which pictures become views. A video's neighbouring frames are alike, so
//! the frames are cut into runs and only the sharpest frame of each run is
//! searched for the board ([`sharpness`], [`runs`]); of the views
//! found, those are kept that add most to where corners were seen in the
//! frame and to the board's tilts ([`choose_views`]), not every Nth.

use super::detect::BoardView;
use super::maps::FrameGrid;
use crate::images::gray::GrayImage;

/// A cheap sharpness score: the mean squared difference between
/// neighbouring 2×2-binned pixels, levels². Motion and focus blur lower it;
/// it compares frames of one video, not different scenes.
pub fn sharpness(image: &GrayImage) -> f64 {
    let (w, h) = (image.width / 2, image.height / 2);
    if w < 2 || h < 2 {
        return 0.0;
    }
    let at = |x: usize, y: usize| {
        let i = 2 * y * image.width + 2 * x;
        let d = &image.data;
        f64::from(d[i] + d[i + 1] + d[i + image.width] + d[i + image.width + 1]) * 0.25
    };
    let mut sum = 0.0;
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let c = at(x, y);
            sum += (at(x + 1, y) - c).powi(2) + (at(x, y + 1) - c).powi(2);
        }
    }
    sum / ((w - 1) * (h - 1)) as f64
}

/// The runs `frames` is cut into so that at most `at_most` are searched:
/// each run's frame range, consecutive and covering every frame.
pub fn runs(frames: usize, at_most: usize) -> Vec<std::ops::Range<usize>> {
    let n = at_most.clamp(1, frames.max(1));
    (0..n)
        .map(|k| (k * frames / n)..((k + 1) * frames / n))
        .filter(|r| !r.is_empty())
        .collect()
}

/// How the board leans in a view, free of the lens: the log ratio of the
/// square size at its far edges to that at its near edges, along its columns
/// and along its rows (0 when the board faces the camera).
pub fn lean(view: &BoardView) -> [f64; 2] {
    let spacing = |along: usize, at: u32| {
        let line: Vec<[f64; 2]> = view
            .corners
            .iter()
            .filter(|c| c.grid[1 - along] == at)
            .map(|c| c.corner.position)
            .collect();
        let steps: Vec<f64> = line
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .collect();
        (!steps.is_empty()).then(|| steps.iter().sum::<f64>() / steps.len() as f64)
    };
    [0, 1].map(|along| {
        // Spacing along `along` on the first and last lines across it.
        let across: Vec<u32> = view.corners.iter().map(|c| c.grid[1 - along]).collect();
        let (lo, hi) = (
            across.iter().copied().min().unwrap_or(0),
            across.iter().copied().max().unwrap_or(0),
        );
        match (spacing(along, lo), spacing(along, hi)) {
            (Some(a), Some(b)) if hi > lo && a > 0.0 && b > 0.0 => (b / a).ln(),
            _ => 0.0,
        }
    })
}

/// How much a view adds to the chosen: a corner in a cell already holding
/// n chosen corners counts 1/(1 + n), and a lean unlike every chosen one
/// adds up to [`LEAN_WORTH`] corners' worth.
const LEAN_WORTH: f64 = 20.0;

/// The lean difference that counts as wholly new.
const NEW_LEAN: f64 = 0.15;

/// Picks at most `at_most` of `views` (frames of `size`): first the view
/// with the most corners, then each time the one adding most to the
/// coverage of the frame (`grid`'s cells) and to the leans, the sharper of
/// equals. With `apart`, each view's frame index and a gap, no two chosen
/// are fewer than the gap frames apart. Returns the chosen positions in
/// `views`, in their order.
pub fn choose_views(
    views: &[&BoardView],
    grid: &FrameGrid,
    at_most: usize,
    apart: Option<(&[usize], usize)>,
) -> Vec<usize> {
    let near_chosen = |k: usize, chosen: &[usize]| {
        apart.is_some_and(|(frames, gap)| {
            chosen.iter().any(|&c| frames[c].abs_diff(frames[k]) < gap)
        })
    };
    let cells: Vec<Vec<usize>> = views
        .iter()
        .map(|v| {
            v.corners
                .iter()
                .filter_map(|c| grid.cell_of(c.corner.position))
                .collect()
        })
        .collect();
    let leans: Vec<[f64; 2]> = views.iter().map(|v| lean(v)).collect();
    let mut counts = vec![0usize; grid.cells()];
    let mut chosen: Vec<usize> = Vec::new();
    while chosen.len() < at_most.min(views.len()) {
        let worth = |k: usize| {
            let coverage: f64 = cells[k]
                .iter()
                .map(|&c| 1.0 / (1.0 + counts[c] as f64))
                .sum();
            let novelty = chosen
                .iter()
                .map(|&c| (leans[k][0] - leans[c][0]).hypot(leans[k][1] - leans[c][1]))
                .fold(f64::INFINITY, f64::min);
            let lean = if novelty.is_finite() {
                LEAN_WORTH * (novelty / NEW_LEAN).min(1.0)
            } else {
                0.0
            };
            // Sharper views win among equals: 1 % less per 0.1 px of blur.
            (coverage + lean) * (1.0 - 0.1 * views[k].blur_px.clamp(0.0, 5.0))
        };
        let best = (0..views.len())
            .filter(|&k| !chosen.contains(&k) && !near_chosen(k, &chosen))
            .map(|k| (k, worth(k)))
            .fold(None, |best: Option<(usize, f64)>, (k, w)| match best {
                Some((_, b)) if b >= w => best,
                _ => Some((k, w)),
            });
        let Some((k, _)) = best else { break };
        for &c in &cells[k] {
            counts[c] += 1;
        }
        chosen.push(k);
    }
    chosen.sort_unstable();
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_cover_every_frame_once_and_are_at_most_asked() {
        let r = runs(10, 3);
        assert_eq!(r, vec![0..3, 3..6, 6..10]);
        assert_eq!(runs(2, 5), vec![0..1, 1..2]);
        assert!(runs(0, 5).is_empty());
    }

    #[test]
    fn a_blurred_copy_is_less_sharp() {
        let sharp = GrayImage::from_fn(
            64,
            48,
            |x, y| if (x / 4 + y / 4) % 2 == 0 { 0.0 } else { 200.0 },
        );
        let blurred = GrayImage::from_fn(64, 48, |x, y| {
            let mut s = 0.0;
            for d in 0..4 {
                s += sharp.data[y * 64 + (x + d).min(63)];
            }
            s / 4.0
        });
        assert!(sharpness(&sharp) > 1.5 * sharpness(&blurred));
        assert_eq!(sharpness(&GrayImage::from_fn(3, 3, |_, _| 1.0)), 0.0);
    }
}
