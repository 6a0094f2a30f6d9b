//! A field of matches between two images: templates on a regular grid (or at
//! given points), matched in parallel.

use rayon::prelude::*;

use super::matcher::{Match, Prepared, Rejection, Settings, SubPixel, match_point};

/// One point of a field and what matching it gave.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldPoint {
    /// The template's centre in image A, px.
    pub point: [usize; 2],
    /// The match, or why there is none.
    pub result: Result<Match, Rejection>,
}

/// What a field comes to: how many points matched, why the others did not, and
/// the typical displacement and σ of the matches.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldSummary {
    /// Points tried.
    pub points: usize,
    /// Points matched.
    pub matched: usize,
    /// Rejections by reason ([`Rejection::kind`]), most frequent first.
    pub rejected: Vec<(&'static str, usize)>,
    /// The component-wise median displacement of the matches, px.
    pub median_displacement: Option<[f64; 2]>,
    /// The median of each match's larger σ (x or y), px.
    pub median_sigma: Option<f64>,
    /// The largest σ of any match, px.
    pub largest_sigma: Option<f64>,
}

/// The median of `values` (sorted in place); `None` when empty.
pub(crate) fn median(values: &mut [f64]) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(values[n / 2]),
        _ => Some((values[n / 2 - 1] + values[n / 2]) / 2.0),
    }
}

impl FieldSummary {
    /// The summary of `field`.
    pub fn of(field: &[FieldPoint]) -> Self {
        let matches: Vec<&Match> = field
            .iter()
            .filter_map(|f| f.result.as_ref().ok())
            .collect();
        let mut rejected: Vec<(&'static str, usize)> = Vec::new();
        for kind in field
            .iter()
            .filter_map(|f| f.result.as_ref().err().map(Rejection::kind))
        {
            match rejected.iter_mut().find(|(k, _)| *k == kind) {
                Some((_, n)) => *n += 1,
                None => rejected.push((kind, 1)),
            }
        }
        rejected.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        let component = |k: usize| {
            median(
                &mut matches
                    .iter()
                    .map(|m| m.displacement[k])
                    .collect::<Vec<_>>(),
            )
        };
        let mut sigmas: Vec<f64> = matches.iter().map(|m| m.sigma[0].max(m.sigma[1])).collect();
        let largest_sigma = sigmas.iter().copied().reduce(f64::max);
        Self {
            points: field.len(),
            matched: matches.len(),
            rejected,
            median_displacement: component(0).zip(component(1)).map(|(x, y)| [x, y]),
            median_sigma: median(&mut sigmas),
            largest_sigma,
        }
    }
}

/// Grid points `spacing` px apart whose templates fit inside a `width × height` image.
pub fn grid_points(
    width: usize,
    height: usize,
    spacing: usize,
    settings: &Settings,
) -> Vec<[usize; 2]> {
    let reach = (settings.template / 2)
        .saturating_add(settings.search)
        .saturating_add(1);
    let spacing = spacing.max(1);
    let along = |n: usize| -> Vec<usize> {
        if n <= reach.saturating_mul(2) {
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
    if settings.sub_pixel == SubPixel::Refined && !points.is_empty() {
        // Both splines at once, before the matches queue up for them.
        rayon::join(|| a.spline(), || b.spline());
    }
    points
        .par_iter()
        .map(|&point| FieldPoint {
            point,
            result: match_point(a, b, point, predict(point), settings),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matched(d: [f64; 2], sigma: [f64; 2]) -> Result<Match, Rejection> {
        Ok(Match {
            point: [0.0, 0.0],
            displacement: d,
            covariance: [[sigma[0] * sigma[0], 0.0], [0.0, sigma[1] * sigma[1]]],
            sigma,
            correlation: 0.99,
            peak_ratio: 2.0,
            texture: 100.0,
        })
    }

    #[test]
    fn a_summary_counts_rejections_by_reason_and_takes_medians() {
        let field: Vec<FieldPoint> = [
            matched([1.0, -2.0], [0.01, 0.02]),
            matched([3.0, 0.0], [0.03, 0.01]),
            matched([2.0, 5.0], [0.05, 0.06]),
            Err(Rejection::OffImage),
            Err(Rejection::Ambiguous { ratio: 1.01 }),
            Err(Rejection::Ambiguous { ratio: 1.02 }),
        ]
        .into_iter()
        .map(|result| FieldPoint {
            point: [0, 0],
            result,
        })
        .collect();
        let s = FieldSummary::of(&field);
        assert_eq!((s.points, s.matched), (6, 3));
        assert_eq!(s.rejected, vec![("ambiguous", 2), ("off the image", 1)]);
        assert_eq!(s.median_displacement, Some([2.0, 0.0]));
        assert_eq!(s.median_sigma, Some(0.03));
        assert_eq!(s.largest_sigma, Some(0.06));
        let none = FieldSummary::of(&field[3..]);
        assert_eq!(
            (none.matched, none.median_sigma, none.median_displacement),
            (0, None, None)
        );
        let mut even = [4.0, 1.0, 3.0, 2.0];
        assert_eq!(median(&mut even), Some(2.5));
    }
}
