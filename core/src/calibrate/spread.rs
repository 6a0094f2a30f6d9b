//! How far the lens moves when each view (or, past [`MAX_GROUPS`] views,
//! each group of views) is left out in turn: a jackknife over the views. The corners' noise alone is what the fit's covariance
//! carries; on real photographs the corners' detector, the board's
//! flatness and the lens model add errors that differ from view to view, so
//! fits of different views differ by far more than the noise allows (the
//! halves of OpenCV's sample set by 28× their noise σ as fitted). The
//! jackknife measures that spread from the views themselves, as a covariance
//! of the parameters (their correlations kept, so the projection's σ, a
//! combination of them, is not inflated by parameters that trade against
//! each other), which the fit adds to the noise's. A rolling-shutter fit's
//! views are left out a run of consecutive frames at a time (a run's frames
//! share its motion), and its line delay gets the σ their spread supports.

use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::Serialize;

use super::board::Board;
use super::detect::BoardView;
use super::fit::{Calibration, CalibrationError, FIT_BUDGET, calibrate_timed};
use super::kind::Kind;
use super::motion::{Timing, units};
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
    /// How many views (or runs) each fit leaves out (the most; 1 below
    /// [`MAX_GROUPS`]).
    pub left_out: usize,
    /// Whether runs of consecutive frames were left out, not views.
    pub runs: bool,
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
    /// The line delay's jackknife σ, µs, for a rolling-shutter fit.
    pub line_delay_sigma_us: Option<f64>,
}

/// Fits `kind` to `views` (timed by `timing` for a rolling shutter) without
/// each view or run (or group of them) in turn, on both cores, and compares
/// the parameters' jackknife spread with `full`'s noise σ.
pub fn view_spread(
    views: &[BoardView],
    timing: Option<&Timing>,
    board: &Board,
    kind: Kind,
    full: &Calibration,
) -> Result<ViewSpread, CalibrationError> {
    let units = units(views.len(), timing);
    let n = units.len();
    let groups = n.min(MAX_GROUPS);
    let left_out = n.div_ceil(groups.max(1));
    let fewest_left = (0..groups)
        .map(|g| {
            units
                .iter()
                .enumerate()
                .filter(|(u, _)| u % groups != g)
                .map(|(_, unit)| unit.len())
                .sum::<usize>()
        })
        .min()
        .unwrap_or(0);
    if n <= MIN_VIEWS || fewest_left < MIN_VIEWS {
        return Err(CalibrationError::TooFewViews {
            views: views.len(),
            needed: MIN_VIEWS + 1,
        });
    }
    let size = [full.lens.width, full.lens.height];
    let fits: Vec<Result<Vec<f64>, CalibrationError>> = (0..groups)
        .into_par_iter()
        .map(|out| {
            let mut rest: Vec<usize> = units
                .iter()
                .enumerate()
                .filter(|(u, _)| u % groups != out)
                .flat_map(|(_, unit)| unit.iter().copied())
                .collect();
            rest.sort_unstable();
            let mine: Vec<BoardView> = rest.iter().map(|&k| views[k].clone()).collect();
            let timing = timing.map(|t| t.subset(&rest));
            calibrate_timed(&mine, timing.as_ref(), board, size, kind, FIT_BUDGET).map(|c| {
                let mut p = c.parameters();
                p.extend(c.line_delay.map(|d| d.us));
                p
            })
        })
        .collect();
    let fits: Vec<Vec<f64>> = fits.into_iter().collect::<Result<_, _>>()?;
    let parameters = full.parameters().len();
    let noise_sigma: Vec<f64> = (0..parameters).map(|k| full.noise_sigma(k)).collect();
    let all = jackknife_covariance(&fits);
    let line_delay_sigma_us =
        (all.nrows() > parameters).then(|| all[(parameters, parameters)].max(0.0).sqrt());
    let covariance = all.view((0, 0), (parameters, parameters)).into_owned();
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
        runs: timing.is_some(),
        sigma,
        noise_sigma,
        ratio,
        covariance,
        line_delay_sigma_us,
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
