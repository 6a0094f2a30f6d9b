//! A field of matches between two images: templates on a regular grid (or at
//! given points), matched in parallel.

use rayon::prelude::*;

use super::matcher::{Match, Prepared, Rejection, Settings, match_point};

/// One point of a field and what matching it gave.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldPoint {
    /// The template's centre in image A, px.
    pub point: [usize; 2],
    /// The match, or why there is none.
    pub result: Result<Match, Rejection>,
}

/// Grid points `spacing` px apart whose templates fit inside a `width × height` image.
pub fn grid_points(
    width: usize,
    height: usize,
    spacing: usize,
    settings: &Settings,
) -> Vec<[usize; 2]> {
    let reach = settings.template / 2 + settings.search + 1;
    let spacing = spacing.max(1);
    let along = |n: usize| -> Vec<usize> {
        if n <= 2 * reach {
            return Vec::new();
        }
        let span = n - 1 - 2 * reach;
        let count = span / spacing + 1;
        let start = reach + (span - (count - 1) * spacing) / 2;
        (0..count).map(|i| start + i * spacing).collect()
    };
    let (xs, ys) = (along(width), along(height));
    ys.iter()
        .flat_map(|&y| xs.iter().map(move |&x| [x, y]))
        .collect()
}

/// Matches every point of `points` from `a` into `b`, searching around
/// `predict(point)` (px), in parallel.
pub fn match_field(
    a: &Prepared,
    b: &Prepared,
    points: &[[usize; 2]],
    predict: impl Fn([usize; 2]) -> [i64; 2] + Sync,
    settings: &Settings,
) -> Vec<FieldPoint> {
    points
        .par_iter()
        .map(|&point| FieldPoint {
            point,
            result: match_point(a, b, point, predict(point), settings),
        })
        .collect()
}
