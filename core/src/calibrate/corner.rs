//! A chessboard corner located to a small fraction of a pixel, with its 2×2
//! covariance: the pixels around it fitted by a model of the corner, as the
//! sub-pixel matcher fits its peak ([`crate::dic`]).
//!
//! The model is the blurred X-junction: two straight edges through (x₀, y₀)
//! at angles θ₁, θ₂, the level m + c·E₁(a₁)·E₂(a₂) with aₖ the signed distance
//! from edge k and Eₖ(a) = erf(a / (√2·sₖ)) a step blurred by sₖ, averaged over
//! the pixel's square (exactly, per edge). It is fitted by Levenberg–Marquardt
//! over a square window; the position's covariance is σ²·(JᵀJ)⁻¹ with σ² the
//! noise the window's flat parts show, so it says how far the noise moves the
//! corner. A corner and its model are both symmetric about the centre, so
//! what the model leaves out (the product of the averages is not the average
//! of the product where both edges cross a pixel, a codec's ringing) barely
//! moves the estimate: on rendered boards about 0.005 px rms.

use nalgebra::{SMatrix, SVector};
use serde::Serialize;

use crate::images::gray::GrayImage;

/// A corner's refined position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RefinedCorner {
    /// The corner, px (pixel centres at integers).
    pub position: [f64; 2],
    /// Its covariance, px².
    pub covariance: [[f64; 2]; 2],
    /// The blurrier edge's blur beyond the pixel's own square, px (0.05 for a sharp edge).
    pub blur_px: f64,
    /// Half the level difference between the squares, levels.
    pub contrast: f64,
    /// The image noise's standard deviation, levels, as the window's flat parts show it.
    pub residual_sigma: f64,
    /// The two edges' directions, rad.
    pub angles: [f64; 2],
}

/// Why a corner could not be refined.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, thiserror::Error)]
pub enum CornerRejection {
    /// The window leaves the image.
    #[error("the corner's window leaves the image")]
    OffImage,
    /// The fit did not settle.
    #[error("the corner model did not converge")]
    NoConvergence,
    /// The fit wandered from where the detector put the corner.
    #[error("the corner moved {moved_px:.2} px from its detection")]
    Wandered {
        /// How far, px.
        moved_px: f64,
    },
    /// The edges are too blurred to locate the corner well.
    #[error("edges blurred over {blur_px:.2} px (limit {limit_px:.2})")]
    Blurred {
        /// The fitted blur, px.
        blur_px: f64,
        /// The limit, px.
        limit_px: f64,
    },
    /// Too little contrast between the squares.
    #[error("contrast {contrast:.1} levels (at least {limit:.1})")]
    Faint {
        /// Half the level difference, levels.
        contrast: f64,
        /// The limit, levels.
        limit: f64,
    },
    /// The edges are nearly parallel (the board seen almost edge-on).
    #[error("the corner's edges are {degrees:.1}° apart")]
    Degenerate {
        /// The angle between the edges, degrees.
        degrees: f64,
    },
}

/// How a corner is refined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CornerSettings {
    /// Half the window's side, px.
    pub half_window: usize,
    /// The largest edge blur accepted, px.
    pub max_blur_px: f64,
    /// The least contrast accepted, levels.
    pub min_contrast: f64,
}

impl Default for CornerSettings {
    fn default() -> Self {
        Self {
            half_window: 7,
            max_blur_px: 2.5,
            min_contrast: 8.0,
        }
    }
}

/// The model's parameters: x₀, y₀, θ₁, θ₂, m, c and each edge's blur
/// parameter b₁, b₂ (motion smears the edges across it and leaves those along
/// it sharp).
type Params = SVector<f64, 8>;

/// The edges' blur s, px, for the parameter `b`: s² = b² + a floor that keeps
/// the step's slope finite.
fn blur(b: f64) -> f64 {
    (b * b + 0.0025).sqrt()
}

/// The blurred step E(z) = erf(z / (√2 s)) integrated once (F) and twice (G)
/// over z, and ∂F/∂s, ∂G/∂s: with k = 1/(√2 s),
/// F = z·erf(kz) + e^(−k²z²)/(k√π), G = (z²/2 + 1/(4k²))·erf(kz) + z·e^(−k²z²)/(2k√π),
/// ∂F/∂s = e^(−k²z²)/(k·s·√π) and ∂G/∂s = erf(kz)/(2k²·s).
fn integrals(z: f64, s: f64) -> [f64; 4] {
    let k = std::f64::consts::FRAC_1_SQRT_2 / s;
    let erf = libm::erf(k * z);
    let gauss = (-(k * z) * (k * z)).exp() / std::f64::consts::PI.sqrt();
    [
        z * erf + gauss / k,
        (z * z / 2.0 + 1.0 / (4.0 * k * k)) * erf + z * gauss / (2.0 * k),
        gauss / (k * s),
        erf / (2.0 * k * k * s),
    ]
}

/// The blurred step averaged over a pixel's square whose centre is `a` from
/// the edge, the edge's normal (nx, ny): across the edge the square spreads as
/// the sum of two uniform widths |nx| and |ny| (a trapezoid), so the average
/// is a second difference of G (a first difference of F when the edge runs
/// along a pixel axis). With its derivatives by a and by s.
fn pixel_step(a: f64, normal: [f64; 2], s: f64) -> [f64; 3] {
    let (wide, narrow) = (
        normal[0].abs().max(normal[1].abs()),
        normal[0].abs().min(normal[1].abs()),
    );
    if narrow < 0.01 {
        let [f_hi, _, fs_hi, _] = integrals(a + wide / 2.0, s);
        let [f_lo, _, fs_lo, _] = integrals(a - wide / 2.0, s);
        let k = std::f64::consts::FRAC_1_SQRT_2 / s;
        let slope = (libm::erf(k * (a + wide / 2.0)) - libm::erf(k * (a - wide / 2.0))) / wide;
        return [(f_hi - f_lo) / wide, slope, (fs_hi - fs_lo) / wide];
    }
    let (sum, difference) = ((wide + narrow) / 2.0, (wide - narrow) / 2.0);
    let corners = [
        (a + sum, 1.0),
        (a + difference, -1.0),
        (a - difference, -1.0),
        (a - sum, 1.0),
    ];
    let mut out = [0.0; 3];
    for (z, sign) in corners {
        let [f, g, _, gs] = integrals(z, s);
        out[0] += sign * g;
        out[1] += sign * f;
        out[2] += sign * gs;
    }
    out.map(|v| v / (wide * narrow))
}

/// The level of the model at pixel (x, y) and its derivatives by the
/// parameters: each edge's step averaged over the pixel, their product
/// scaled by the contrast (the product is only approximately the average
/// within the few pixels both edges cross, an error symmetric about the corner).
fn model(p: &Params, x: f64, y: f64) -> (f64, Params) {
    let (dx, dy) = (x - p[0], y - p[1]);
    let edge = |theta: f64, s: f64| {
        let (sin, cos) = theta.sin_cos();
        // Signed distance from the edge (normal (−sin, cos)) and along it.
        let across = -sin * dx + cos * dy;
        let along = cos * dx + sin * dy;
        let [step, slope, by_blur] = pixel_step(across, [-sin, cos], s);
        (step, slope, by_blur, along, [sin, -cos])
    };
    let (b1, b2) = (blur(p[6]), blur(p[7]));
    let (e1, g1, s1, l1, n1) = edge(p[2], b1);
    let (e2, g2, s2, l2, n2) = edge(p[3], b2);
    let c = p[5];
    let level = p[4] + c * e1 * e2;
    // ∂aₖ/∂x₀ = sin θₖ, ∂aₖ/∂y₀ = −cos θₖ, ∂aₖ/∂θₖ = −(along); the square's
    // spread turning with the edge is left out of ∂/∂θ (it moves no position).
    let d = Params::from([
        c * (g1 * n1[0] * e2 + e1 * g2 * n2[0]),
        c * (g1 * n1[1] * e2 + e1 * g2 * n2[1]),
        c * g1 * (-l1) * e2,
        c * e1 * g2 * (-l2),
        1.0,
        e1 * e2,
        c * s1 * e2 * p[6] / b1,
        c * e1 * s2 * p[7] / b2,
    ]);
    (level, d)
}

/// The window's pixels around `centre`: (x, y, level).
fn window(image: &GrayImage, centre: [f64; 2], half: usize) -> Option<Vec<(f64, f64, f64)>> {
    let (cx, cy) = (centre[0].round(), centre[1].round());
    let h = half as f64;
    if !(cx - h >= 0.0 && cy - h >= 0.0) {
        return None;
    }
    let (x0, y0) = ((cx - h) as usize, (cy - h) as usize);
    let side = 2 * half + 1;
    let patch = image.patch(x0, y0, side, side)?;
    Some(
        patch
            .data
            .iter()
            .enumerate()
            .map(|(k, &v)| ((x0 + k % side) as f64, (y0 + k / side) as f64, f64::from(v)))
            .collect(),
    )
}

/// Refines the corner the detector put at `guess` with edges along `angles`
/// (rad, either order).
pub fn refine_corner(
    image: &GrayImage,
    guess: [f64; 2],
    angles: [f64; 2],
    settings: &CornerSettings,
) -> Result<RefinedCorner, CornerRejection> {
    let pixels = window(image, guess, settings.half_window).ok_or(CornerRejection::OffImage)?;
    let mut p = Params::from([guess[0], guess[1], angles[0], angles[1], 0.0, 0.0, 0.6, 0.6]);
    // The levels enter linearly: m and c by least squares first, for the sign of c.
    let (mut sum, mut sum_e, mut sum_ee, mut sum_v, mut sum_ev) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(x, y, v) in &pixels {
        let e = model(&p, x, y).1[5];
        sum += 1.0;
        sum_e += e;
        sum_ee += e * e;
        sum_v += v;
        sum_ev += e * v;
    }
    let det = sum * sum_ee - sum_e * sum_e;
    if !(det.abs() > 1e-9) {
        return Err(CornerRejection::NoConvergence);
    }
    p[4] = (sum_ee * sum_v - sum_e * sum_ev) / det;
    p[5] = (sum * sum_ev - sum_e * sum_v) / det;
    let cost = |p: &Params| -> f64 {
        pixels
            .iter()
            .map(|&(x, y, v)| (model(p, x, y).0 - v).powi(2))
            .sum()
    };
    let mut current = cost(&p);
    let mut lambda = 1e-3;
    let mut converged = false;
    for _ in 0..60 {
        let mut jtj = SMatrix::<f64, 8, 8>::zeros();
        let mut jtr = Params::zeros();
        for &(x, y, v) in &pixels {
            let (level, d) = model(&p, x, y);
            jtj += d * d.transpose();
            jtr += d * (level - v);
        }
        let mut damped = jtj;
        for k in 0..8 {
            damped[(k, k)] += lambda * jtj[(k, k)].max(1e-12);
        }
        let Some(step) = damped.cholesky().map(|c| c.solve(&-jtr)) else {
            lambda *= 10.0;
            continue;
        };
        let mut trial = p + step;
        trial[6] = trial[6].clamp(-10.0, 10.0);
        trial[7] = trial[7].clamp(-10.0, 10.0);
        let tried = cost(&trial);
        if tried <= current {
            p = trial;
            current = tried;
            lambda = (lambda * 0.3).max(1e-9);
            if step[0].abs() < 1e-6 && step[1].abs() < 1e-6 {
                converged = true;
                break;
            }
        } else {
            lambda *= 10.0;
            // No step of any length lowers the cost: this is its minimum.
            if lambda > 1e8 {
                converged = true;
                break;
            }
        }
    }
    if !converged {
        return Err(CornerRejection::NoConvergence);
    }
    finish(&pixels, &p, current, guess, settings)
}

/// The image noise's variance, from the window's pixels away from both edges
/// (beyond 1.5 px plus twice the blur), where the model is flat: near the
/// edges a model that misses their exact shape (a codec's ringing, a
/// renderer's footprint) would count as noise and widen σ beyond what the
/// noise moves the corner. `None` with fewer than 20 such pixels.
fn noise_variance(pixels: &[(f64, f64, f64)], p: &Params) -> Option<f64> {
    let clear = 1.5 + 2.0 * blur(p[6]).max(blur(p[7]));
    let away = |theta: f64, x: f64, y: f64| {
        let (sin, cos) = theta.sin_cos();
        (-sin * (x - p[0]) + cos * (y - p[1])).abs() > clear
    };
    let flat: Vec<f64> = pixels
        .iter()
        .filter(|&&(x, y, _)| away(p[2], x, y) && away(p[3], x, y))
        .map(|&(x, y, v)| model(p, x, y).0 - v)
        .collect();
    // Two of the eight parameters (m and c) are fitted to these pixels above all.
    (flat.len() >= 20).then(|| flat.iter().map(|r| r * r).sum::<f64>() / (flat.len() as f64 - 2.0))
}

/// The refined corner from the fitted `p`, or why it is not one.
fn finish(
    pixels: &[(f64, f64, f64)],
    p: &Params,
    cost: f64,
    guess: [f64; 2],
    settings: &CornerSettings,
) -> Result<RefinedCorner, CornerRejection> {
    let moved_px = (p[0] - guess[0]).hypot(p[1] - guess[1]);
    if !(moved_px <= settings.half_window as f64 / 2.0) {
        return Err(CornerRejection::Wandered { moved_px });
    }
    let blur_px = blur(p[6]).max(blur(p[7]));
    if !(blur_px <= settings.max_blur_px) {
        return Err(CornerRejection::Blurred {
            blur_px,
            limit_px: settings.max_blur_px,
        });
    }
    let contrast = p[5].abs();
    if !(contrast >= settings.min_contrast) {
        return Err(CornerRejection::Faint {
            contrast,
            limit: settings.min_contrast,
        });
    }
    let between = (p[2] - p[3]).sin().abs().asin().to_degrees();
    if !(between >= 15.0) {
        return Err(CornerRejection::Degenerate { degrees: between });
    }
    let mut jtj = SMatrix::<f64, 8, 8>::zeros();
    for &(x, y, _) in pixels {
        let d = model(p, x, y).1;
        jtj += d * d.transpose();
    }
    // The blur's own derivative vanishes where it adds nothing to the
    // pixel's (b = 0): a faint prior keeps the system invertible there
    // without touching the position's covariance.
    jtj[(6, 6)] += 1e-9 * jtj[(0, 0)].max(1e-12);
    jtj[(7, 7)] += 1e-9 * jtj[(0, 0)].max(1e-12);
    let variance = noise_variance(pixels, p).unwrap_or(cost / (pixels.len() as f64 - 8.0).max(1.0));
    let inverse = jtj.try_inverse().ok_or(CornerRejection::NoConvergence)?;
    let covariance = [
        [inverse[(0, 0)] * variance, inverse[(0, 1)] * variance],
        [inverse[(1, 0)] * variance, inverse[(1, 1)] * variance],
    ];
    if !(covariance[0][0] > 0.0 && covariance[1][1] > 0.0) {
        return Err(CornerRejection::NoConvergence);
    }
    Ok(RefinedCorner {
        position: [p[0], p[1]],
        covariance,
        blur_px,
        contrast,
        residual_sigma: variance.sqrt(),
        angles: [p[2], p[3]],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A corner drawn by supersampling each pixel 64 × 64: edges at `angles`
    /// through `centre`, black where the signs of the two sides differ.
    fn drawn(centre: [f64; 2], angles: [f64; 2], size: usize) -> GrayImage {
        GrayImage::from_fn(size, size, |x, y| {
            let mut sum = 0.0;
            for j in 0..64 {
                for i in 0..64 {
                    let (px, py) = (
                        x as f64 - 0.5 + (i as f64 + 0.5) / 64.0 - centre[0],
                        y as f64 - 0.5 + (j as f64 + 0.5) / 64.0 - centre[1],
                    );
                    let side = |t: f64| -t.sin() * px + t.cos() * py;
                    sum += if side(angles[0]) * side(angles[1]) > 0.0 {
                        200.0
                    } else {
                        40.0
                    };
                }
            }
            (sum / 4096.0) as f32
        })
    }

    #[test]
    fn a_drawn_corner_is_found_where_it_was_drawn() {
        for (centre, angles) in [
            ([20.3, 19.8], [0.0, std::f64::consts::FRAC_PI_2]),
            ([20.71, 20.45], [0.3, 1.6]),
            ([19.5, 20.5], [-0.4, 0.9]),
        ] {
            let image = drawn(centre, angles, 41);
            let guess = [centre[0].round() + 0.4, centre[1].round() - 0.3];
            let c = refine_corner(
                &image,
                guess,
                [angles[0] + 0.1, angles[1] - 0.1],
                &CornerSettings::default(),
            )
            .unwrap();
            let error = (c.position[0] - centre[0]).hypot(c.position[1] - centre[1]);
            // The drawing itself is exact to 1/128 px across an edge.
            assert!(error < 0.01, "{centre:?} {angles:?}: {:?}", c.position);
            assert!((c.contrast - 80.0).abs() < 2.0, "{}", c.contrast);
            assert!(c.blur_px < 0.6, "{}", c.blur_px);
        }
    }

    #[test]
    fn a_flat_or_edge_on_window_is_rejected() {
        let flat = GrayImage::from_fn(41, 41, |_, _| 100.0);
        assert!(
            refine_corner(&flat, [20.0, 20.0], [0.0, 1.5], &CornerSettings::default()).is_err()
        );
        let image = drawn([20.0, 20.0], [0.0, 0.05], 41);
        assert!(
            refine_corner(
                &image,
                [20.0, 20.0],
                [0.0, 0.05],
                &CornerSettings::default()
            )
            .is_err()
        );
        let edge = GrayImage::from_fn(41, 41, |x, _| if x < 20 { 40.0 } else { 200.0 });
        assert!(refine_corner(&edge, [3.0, 20.0], [0.0, 1.5], &CornerSettings::default()).is_err());
        assert_eq!(
            refine_corner(&edge, [2.0, 20.0], [0.0, 1.5], &CornerSettings::default()),
            Err(CornerRejection::OffImage)
        );
    }
}
