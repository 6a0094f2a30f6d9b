//! Wrong matches in a displacement field found by the normalized median test
//! (Westerweel & Scarano 2005, "Universal outlier detection for PIV data",
//! the test PIV and DIC packages apply): each vector is compared with the
//! median of its grid neighbours, scaled by how much the neighbours
//! themselves scatter about that median. A field that varies smoothly (a
//! shift, a roll, a lens's radial error) passes whole; a match that jumped
//! to another correlation peak stands out from every neighbour.

use std::collections::HashMap;

/// Normalized residual above which a vector is an outlier (the paper's 2).
pub const THRESHOLD: f64 = 2.0;

/// The matches' noise floor added to the neighbours' scatter, px (the
/// paper's ε, 0.1 px: below it, a neighbourhood that agrees too well would
/// make its noise an outlier).
pub const NOISE_PX: f64 = 0.1;

/// Least distance from the neighbours' median an outlier lies at, px. At a
/// grid's edge and corners the neighbours lie on one side, so a field that
/// changes by a good part of a pixel from point to point (a roll, a lens's
/// error at the corners) leaves its own edge points off their median by
/// that change: below this, a vector is the field, not a wrong match (which
/// jumps to another peak, pixels away).
pub const FLOOR_PX: f64 = 1.0;

/// Fewest neighbours a vector is judged by: with fewer within two grid
/// steps it is kept.
pub const MIN_NEIGHBOURS: usize = 3;

/// Whether each vector of `vectors`, at grid point `points[i]` of a grid
/// `spacing` px apart, is an outlier: for either component, its distance
/// from the median of its neighbours' (the up to eight one grid step away;
/// the up to 24 within two steps where fewer than [`MIN_NEIGHBOURS`] are:
/// matches fail on flat patches, so a wrong one can stand alone), over the
/// median of the neighbours' own distances from that median plus
/// [`NOISE_PX`], exceeds [`THRESHOLD`], and the distance exceeds
/// [`FLOOR_PX`]. A vector with fewer than [`MIN_NEIGHBOURS`] neighbours
/// within two steps is kept. `points` and `vectors` pair up; extra entries of
/// either are ignored (and reported kept).
pub fn median_outliers(points: &[[usize; 2]], vectors: &[[f64; 2]], spacing: usize) -> Vec<bool> {
    let n = points.len().min(vectors.len());
    let at: HashMap<[usize; 2], usize> = points[..n]
        .iter()
        .enumerate()
        .map(|(i, &p)| (p, i))
        .collect();
    let step = spacing.max(1);
    let mut outlier = vec![false; points.len().max(vectors.len())];
    for i in 0..n {
        let [x, y] = points[i];
        let around = |reach: i64| -> Vec<[f64; 2]> {
            (-reach..=reach)
                .flat_map(|dy| (-reach..=reach).map(move |dx| (dx, dy)))
                .filter(|&d| d != (0, 0))
                .filter_map(|(dx, dy)| {
                    let nx = x.checked_add_signed(dx as isize * step as isize)?;
                    let ny = y.checked_add_signed(dy as isize * step as isize)?;
                    at.get(&[nx, ny]).map(|&j| vectors[j])
                })
                .filter(|v| v.iter().all(|c| c.is_finite()))
                .collect()
        };
        let mut neighbours = around(1);
        if neighbours.len() < MIN_NEIGHBOURS {
            neighbours = around(2);
        }
        if neighbours.len() < MIN_NEIGHBOURS {
            continue;
        }
        outlier[i] = (0..2).any(|k| {
            let mut values: Vec<f64> = neighbours.iter().map(|v| v[k]).collect();
            let centre = median(&mut values);
            let mut scatter: Vec<f64> = values.iter().map(|v| (v - centre).abs()).collect();
            let spread = median(&mut scatter);
            let off = (vectors[i][k] - centre).abs();
            // NaN is an outlier too.
            !(off / (spread + NOISE_PX) <= THRESHOLD || off <= FLOOR_PX)
        });
    }
    outlier
}

/// The median of `values` (not empty), reordering them.
fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 9×6 grid 40 px apart and a field on it.
    fn field(f: impl Fn(f64, f64) -> [f64; 2]) -> (Vec<[usize; 2]>, Vec<[f64; 2]>) {
        let points: Vec<[usize; 2]> = (0..6)
            .flat_map(|j| (0..9).map(move |i| [30 + 40 * i, 25 + 40 * j]))
            .collect();
        let vectors = points.iter().map(|p| f(p[0] as f64, p[1] as f64)).collect();
        (points, vectors)
    }

    #[test]
    fn smooth_fields_pass_whole_and_a_jumped_match_is_caught() {
        // A shift, a 0.5° roll about (200, 120) and a radial error of 2 px at
        // the corners, with ±0.03 px of noise.
        let noise = |x: f64, y: f64| 0.03 * ((x * 12.9898 + y * 78.233).sin() * 43_758.545).fract();
        let (theta, (cx, cy)) = (0.5f64.to_radians(), (200.0, 120.0));
        let smooth = |x: f64, y: f64| {
            let (dx, dy) = (x - cx, y - cy);
            let radial = 2.0 * (dx * dx + dy * dy) / (cx * cx + cy * cy);
            let r = dx.hypot(dy).max(1e-9);
            [
                1.3 - theta * dy + radial * dx / r + noise(x, y),
                -0.4 + theta * dx + radial * dy / r + noise(y, x),
            ]
        };
        let (points, mut vectors) = field(smooth);
        assert!(median_outliers(&points, &vectors, 40).iter().all(|&o| !o));
        // One match 6 px off in x, another 1.5 px off in y (a jump to a
        // near peak), one NaN; one 0.6 px off is the field's business.
        vectors[20][0] += 6.0;
        vectors[31][1] += 1.5;
        vectors[40] = [f64::NAN, 0.0];
        vectors[12][0] += 0.6;
        let flagged: Vec<usize> = median_outliers(&points, &vectors, 40)
            .iter()
            .enumerate()
            .filter_map(|(i, &o)| o.then_some(i))
            .collect();
        assert_eq!(flagged, [20, 31, 40]);
        // A wrong match with one neighbour next to it (the rest failed on a
        // flat patch) is judged by those two steps away.
        let (points, mut vectors) = field(smooth);
        let alone = 9 * 3 + 4;
        let [x, y] = points[alone];
        let next = |p: &[usize; 2]| p[0].abs_diff(x) <= 40 && p[1].abs_diff(y) <= 40;
        let keep: Vec<bool> = points
            .iter()
            .map(|p| !next(p) || *p == [x, y] || *p == [x + 40, y])
            .collect();
        vectors[alone] = [8.0, 14.0];
        let (points, vectors): (Vec<[usize; 2]>, Vec<[f64; 2]>) = points
            .into_iter()
            .zip(vectors)
            .zip(&keep)
            .filter_map(|(pv, &k)| k.then_some(pv))
            .unzip();
        let flagged: Vec<[usize; 2]> = median_outliers(&points, &vectors, 40)
            .iter()
            .zip(&points)
            .filter_map(|(&o, &p)| o.then_some(p))
            .collect();
        assert_eq!(flagged, [[x, y]]);
    }

    #[test]
    fn a_vector_with_too_few_neighbours_is_kept_and_odd_input_does_not_panic() {
        // Two points: neither has three neighbours.
        let points = [[10, 10], [50, 10]];
        assert_eq!(
            median_outliers(&points, &[[0.0, 0.0], [90.0, 0.0]], 40),
            [false, false]
        );
        // Mismatched lengths, no points, a zero spacing, points at the edge.
        assert_eq!(median_outliers(&points, &[[0.0, 0.0]], 40), [false, false]);
        assert!(median_outliers(&[], &[], 40).is_empty());
        assert_eq!(median_outliers(&points, &[[0.0; 2]; 2], 0), [false, false]);
        let edge = [[0, 0], [usize::MAX, usize::MAX]];
        assert_eq!(median_outliers(&edge, &[[0.0; 2]; 2], 40), [false, false]);
    }
}
