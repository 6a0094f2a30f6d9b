//! Where the fit starts: each view's pose from the board's homography, and
//! the focal length (tried over a wide range, the coefficients at zero)
//! whose poses reproject best.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

use super::kind::Kind;
use super::problem::{MIN_VIEWS, Problem, Seen};
use crate::lens::Lens;

/// The board-to-camera pose of one view from its homography onto the
/// normalized image plane (the rays of `lens`), or `None` when too few of its
/// corners unproject in front of the camera.
fn homography_pose(lens: &Lens, seen: &[&Seen]) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let pairs: Vec<([f64; 2], [f64; 2])> = seen
        .iter()
        .filter_map(|s| {
            let ray = lens.unproject_px(s.px)?;
            (ray[2] > 0.2 * (ray[0].hypot(ray[1])).max(1e-9))
                .then(|| ([s.board.x, s.board.y], [ray[0] / ray[2], ray[1] / ray[2]]))
        })
        .collect();
    if pairs.len() < 4 {
        return None;
    }
    // DLT on data scaled to unit spread.
    let scale = |pts: Vec<[f64; 2]>| {
        let n = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p[0]).sum::<f64>() / n,
            pts.iter().map(|p| p[1]).sum::<f64>() / n,
        );
        let spread = pts
            .iter()
            .map(|p| (p[0] - mx).hypot(p[1] - my))
            .sum::<f64>()
            / n;
        let s = if spread > 0.0 {
            2f64.sqrt() / spread
        } else {
            1.0
        };
        Matrix3::new(s, 0.0, -s * mx, 0.0, s, -s * my, 0.0, 0.0, 1.0)
    };
    let tb = scale(pairs.iter().map(|p| p.0).collect());
    let ti = scale(pairs.iter().map(|p| p.1).collect());
    let mut a = DMatrix::zeros(2 * pairs.len(), 9);
    for (k, (b, i)) in pairs.iter().enumerate() {
        let pb = tb * Vector3::new(b[0], b[1], 1.0);
        let pi = ti * Vector3::new(i[0], i[1], 1.0);
        let (x, y, u, v) = (pb.x, pb.y, pi.x, pi.y);
        let rows = [
            [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u],
            [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v],
        ];
        for (r, row) in rows.iter().enumerate() {
            for (c, value) in row.iter().enumerate() {
                a[(2 * k + r, c)] = *value;
            }
        }
    }
    let svd = (a.transpose() * &a).symmetric_eigen();
    let smallest = svd.eigenvalues.imin();
    let h = svd.eigenvectors.column(smallest);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let hm = ti.try_inverse()? * hn * tb;
    let (h1, h2, h3) = (hm.column(0), hm.column(1), hm.column(2));
    let mut lambda = 1.0 / h1.norm();
    if (h3 * lambda).z < 0.0 {
        lambda = -lambda;
    }
    let (r1, r2) = (h1 * lambda, h2 * lambda);
    let r = Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]);
    // The nearest rotation.
    let svd = r.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    let rotation = Rotation3::from_matrix_unchecked(rot);
    Some((rotation.scaled_axis(), Vector3::from(h3 * lambda)))
}

/// The start: the focal length (tried from 0.2 to 6 × the width) whose
/// homography poses, with the coefficients at zero, reproject best.
pub(super) fn start(
    kind: Kind,
    size: [u32; 2],
    seen: &[Seen],
    views: usize,
) -> Option<DVector<f64>> {
    let n = 4 + kind.free();
    let mut best: Option<(f64, DVector<f64>)> = None;
    let width = f64::from(size[0]);
    for k in 0..26 {
        let f = width * 0.2 * 1.15f64.powi(k);
        let mut x = DVector::zeros(n + 6 * views);
        x[0] = f;
        x[1] = f;
        x[2] = width / 2.0;
        x[3] = f64::from(size[1]) / 2.0;
        let problem = Problem {
            kind,
            size,
            seen,
            x: x.clone(),
            motion: None,
        };
        let lens = problem.lens(&x)?;
        // A view whose homography fails here starts a metre ahead, facing
        // the camera; its corners then weigh in the median as misses.
        let mut posed = 0;
        for v in 0..views {
            let mine: Vec<&Seen> = seen.iter().filter(|s| s.view == v).collect();
            let (r, t) = match homography_pose(&lens, &mine) {
                Some(pose) => {
                    posed += 1;
                    pose
                }
                None => (Vector3::zeros(), Vector3::new(0.0, 0.0, 1.0)),
            };
            for (i, value) in r.iter().chain(t.iter()).enumerate() {
                x[n + 6 * v + i] = *value;
            }
        }
        if posed < MIN_VIEWS.min(views) {
            continue;
        }
        let mut errors: Vec<f64> = seen
            .iter()
            .map(|s| {
                problem
                    .project(&x, &lens, s)
                    .map_or(f64::INFINITY, |q| (q[0] - s.px[0]).hypot(q[1] - s.px[1]))
            })
            .collect();
        errors.sort_by(f64::total_cmp);
        let median = errors[errors.len() / 2];
        if median.is_finite() && best.as_ref().is_none_or(|b| median < b.0) {
            best = Some((median, x));
        }
    }
    best.map(|b| b.1)
}
