//! How far the lens moves when each view (or, past [`MAX_GROUPS`] views,
//! each group of views) is left out in turn: a jackknife over the views. The corners' noise alone is what the fit's covariance
//! carries; on real photographs the corners' detector, the board's
//! flatness and the lens model add errors that differ from view to view, so
//! fits of different views differ by far more than the noise allows (the
//! halves of OpenCV's sample set by 28× their noise σ as fitted). The
//! jackknife measures that spread from the views themselves, as a covariance
//! of the parameters (their correlations kept, so the projection's σ, a
//! combination of them, is not inflated by parameters that trade against
//! each other), which the fit adds to the noise's.

use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::Serialize;

use super::board::Board;
use super::detect::BoardView;
use super::fit::{Calibration, CalibrationError, calibrate};
use super::kind::Kind;
use super::problem::MIN_VIEWS;

/// The most fits a spread takes: past this many views, views are left out
/// in groups (every `MAX_GROUPS`-th view together, so each group spans the
/// recording), the delete-a-group jackknife.
pub const MAX_GROUPS: usize = 8;

/// The lens's spread over the views.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViewSpread {
    /// How many fits, one without each view or group of views.
    pub fits: usize,
    /// How many views each fit leaves out (the most; 1 below [`MAX_GROUPS`] views).
    pub left_out: usize,
    /// Each parameter's jackknife σ (fx, fy, cx, cy, the varied coefficients).
    pub sigma: Vec<f64>,
    /// Each parameter's σ from the corners' noise alone.
    pub noise_sigma: Vec<f64>,
    /// The median over the parameters of jackknife σ / noise σ: about 1
    /// when the corners carry only the noise their σ claim.
    pub ratio: f64,
    /// The parameters' jackknife covariance.
    #[serde(skip)]
    pub covariance: DMatrix<f64>,
}

/// Fits `kind` to `views` without each view (or group) in turn, on both
/// cores, and compares the parameters' jackknife spread with `full`'s noise σ.
pub fn view_spread(
    views: &[BoardView],
    board: &Board,
    kind: Kind,
    full: &Calibration,
) -> Result<ViewSpread, CalibrationError> {
    let n = views.len();
    let groups = n.min(MAX_GROUPS);
    let left_out = n.div_ceil(groups.max(1));
    if n <= MIN_VIEWS || n - left_out < MIN_VIEWS {
        return Err(CalibrationError::TooFewViews {
            views: n,
            needed: MIN_VIEWS + 1,
        });
    }
    let size = [full.lens.width, full.lens.height];
    let fits: Vec<Result<Vec<f64>, CalibrationError>> = (0..groups)
        .into_par_iter()
        .map(|out| {
            let rest: Vec<BoardView> = views
                .iter()
                .enumerate()
                .filter(|(k, _)| k % groups != out)
                .map(|(_, v)| v.clone())
                .collect();
            calibrate(&rest, board, size, kind).map(|c| c.parameters())
        })
        .collect();
    let fits: Vec<Vec<f64>> = fits.into_iter().collect::<Result<_, _>>()?;
    let noise_sigma: Vec<f64> = (0..full.parameters().len())
        .map(|k| full.noise_sigma(k))
        .collect();
    let covariance = jackknife_covariance(&fits);
    let sigma: Vec<f64> = (0..covariance.nrows())
        .map(|k| covariance[(k, k)].max(0.0).sqrt())
        .collect();
    let mut ratios: Vec<f64> = sigma
        .iter()
        .zip(&noise_sigma)
        .filter(|(_, e)| **e > 0.0 && e.is_finite())
        .map(|(s, e)| s / e)
        .filter(|r| r.is_finite())
        .collect();
    ratios.sort_by(f64::total_cmp);
    let ratio = match ratios.len() {
        0 => f64::NAN,
        m if m % 2 == 1 => ratios[m / 2],
        m => (ratios[m / 2 - 1] + ratios[m / 2]) / 2.0,
    };
    Ok(ViewSpread {
        fits: groups,
        left_out,
        sigma,
        noise_sigma,
        ratio,
        covariance,
    })
}

/// The jackknife covariance of the parameters over `fits` (each made
/// without one of n samples, or groups): (n − 1)/n · Σ (θᵢ − θ̄)(θᵢ − θ̄)ᵀ.
fn jackknife_covariance(fits: &[Vec<f64>]) -> DMatrix<f64> {
    let n = fits.len() as f64;
    let p = fits.first().map_or(0, Vec::len);
    let mean: Vec<f64> = (0..p)
        .map(|j| fits.iter().map(|f| f[j]).sum::<f64>() / n)
        .collect();
    let mut c = DMatrix::zeros(p, p);
    for f in fits {
        for a in 0..p {
            for b in 0..p {
                c[(a, b)] += (f[a] - mean[a]) * (f[b] - mean[b]);
            }
        }
    }
    c * ((n - 1.0) / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_jackknife_of_a_mean_is_its_standard_error() {
        // Leave-one-out means of 1..=5: the jackknife σ equals the sample
        // standard error of the mean, sd / √n.
        let data = [1.0, 2.0, 3.0, 4.0, 5.0];
        let n = data.len() as f64;
        let fits: Vec<Vec<f64>> = (0..data.len())
            .map(|out| {
                let rest: Vec<f64> = data
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| *k != out)
                    .map(|(_, v)| *v)
                    .collect();
                vec![rest.iter().sum::<f64>() / (n - 1.0)]
            })
            .collect();
        let sd = (data.iter().map(|v| (v - 3.0f64).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let c = jackknife_covariance(&fits);
        assert!((c[(0, 0)].sqrt() - sd / n.sqrt()).abs() < 1e-12, "{c}");
    }
}
