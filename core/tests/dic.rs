//! The matcher against known sub-pixel shifts of a speckle pattern that is a
//! continuous function (`dic::speckle`), so a shifted image is exact, not
//! interpolated: bias, RMS, and whether the predicted σ is honest.

use gyrolens_core::dic::matcher::{Prepared, Settings, SubPixel, match_point};
use gyrolens_core::dic::peak::Quadratic;
use gyrolens_core::dic::speckle::{NoiseSource, Speckle};
use gyrolens_core::images::gray::GrayImage;

struct Stats {
    bias: [f64; 2],
    rms: f64,
    normalized_sd: f64,
}

fn measure(sub_pixel: SubPixel, trials: usize, seed: u64) -> Stats {
    let mut rng = NoiseSource::new(seed);
    let size = 64;
    let settings = Settings {
        sub_pixel,
        search: 6,
        ..Settings::default()
    };
    let (mut errors, mut normalized) = (Vec::new(), Vec::new());
    for _ in 0..trials {
        let speckle = Speckle::new(&mut rng, size as f64, 1.6);
        let d = [rng.uniform() * 4.0 - 2.0, rng.uniform() * 4.0 - 2.0];
        let a = Prepared::new(speckle.image(size, [0.0, 0.0], 2.0, 0.0, &mut rng));
        let b = Prepared::new(speckle.image(size, d, 2.0, 0.0, &mut rng));
        let m = match_point(&a, &b, [32, 32], [0, 0], &settings).expect("speckle matches");
        for (k, truth) in d.iter().enumerate() {
            let e = m.displacement[k] - truth;
            errors.push((k, e));
            normalized.push(e / m.sigma[k]);
        }
    }
    let mean = |k: usize| {
        let v: Vec<f64> = errors.iter().filter(|e| e.0 == k).map(|e| e.1).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let rms = (errors.iter().map(|e| e.1 * e.1).sum::<f64>() / errors.len() as f64).sqrt();
    let m = normalized.iter().sum::<f64>() / normalized.len() as f64;
    let sd =
        (normalized.iter().map(|v| (v - m).powi(2)).sum::<f64>() / normalized.len() as f64).sqrt();
    Stats {
        bias: [mean(0), mean(1)],
        rms,
        normalized_sd: sd,
    }
}

fn check(name: &str, s: &Stats) {
    eprintln!(
        "{name}: bias ({:+.4}, {:+.4}) px, RMS {:.4} px, sd(error/σ) {:.3}",
        s.bias[0], s.bias[1], s.rms, s.normalized_sd
    );
    assert!(
        s.bias[0].abs() <= 0.02 && s.bias[1].abs() <= 0.02,
        "{name}: bias {:?}",
        s.bias
    );
    assert!(s.rms <= 0.05, "{name}: RMS {:.4} px", s.rms);
    assert!(
        (0.8..=1.25).contains(&s.normalized_sd),
        "{name}: sd(error/σ) = {:.3}",
        s.normalized_sd
    );
}

#[test]
fn refined_matches_of_shifted_speckle_are_unbiased_with_an_honest_sigma() {
    // 21 × 21 templates, noise σ = 2 levels in both images, shifts spread over ±2 px.
    let s = measure(SubPixel::Refined, 150, 3);
    check("refined", &s);
    assert!(s.rms < 0.015, "refinement RMS {:.4} px", s.rms);
}

#[test]
fn the_thesis_five_term_fit_locks_to_whole_pixels_more_than_the_refinement() {
    let five = measure(SubPixel::Quadratic(Quadratic::FiveTerm), 100, 5);
    let refined = measure(SubPixel::Refined, 100, 5);
    assert!(
        five.rms > 2.0 * refined.rms,
        "five-term RMS {:.4}, refined {:.4}",
        five.rms,
        refined.rms
    );
}

/// Frames of a pinhole camera turning slowly over the procedural scene (no
/// rolling shutter, no blur, noise σ = 2): each pair is a natural-looking texture
/// moved by a known sub-pixel amount.
#[test]
fn refined_matches_of_a_rendered_scene_are_unbiased() {
    use gyrolens_core::lens::{Lens, Model, Pinhole};
    use gyrolens_core::render::scene::SceneConfig;
    use gyrolens_core::render::{RenderConfig, Renderer};
    use gyrolens_core::synth::SynthConfig;
    use gyrolens_core::synth::motion::MotionPreset;
    use nalgebra::Vector3;
    let size = 192;
    let lens = Lens::centred(Model::Pinhole(Pinhole), 300.0, size, size, None);
    let config = RenderConfig {
        synth: SynthConfig {
            frames: 16,
            width: size,
            height: size,
            motion: MotionPreset::ConstantRate {
                rate_dps: [0.41, 0.67, 0.0],
            },
            readout_us: 0.0,
            exposure_us: 0.0,
            lens: Some(lens.clone()),
            ois_per_frame: 0,
            ibis_per_frame: 0,
            ..SynthConfig::default()
        },
        scene: SceneConfig {
            marks: 0,
            ..SceneConfig::default()
        },
        noise_sigma: 2.0,
        ..RenderConfig::default()
    };
    let mut renderer = Renderer::new(&config);
    let frame = |r: &mut Renderer, i| Prepared::new(GrayImage::from_rgba(&r.render_frame(i)));
    let a = frame(&mut renderer, 0);
    let settings = Settings {
        search: 6,
        ..Settings::default()
    };
    let (mut errors, mut normalized) = (Vec::new(), Vec::new());
    for i in [3, 5, 8, 11, 15] {
        let b = frame(&mut renderer, i);
        let truth = renderer.truth();
        let (r0, r1) = (
            truth.camera_to_world(truth.frame_start_us(0)),
            truth.camera_to_world(truth.frame_start_us(i)),
        );
        for gy in 0..4 {
            for gx in 0..4 {
                let p = [48 + 32 * gx, 48 + 32 * gy];
                let ray = lens.unproject_px([p[0] as f64, p[1] as f64]).unwrap();
                let seen = r1.inverse() * (r0 * Vector3::from(ray));
                let q = lens.project_px([seen.x, seen.y, seen.z]).unwrap();
                let d = [q[0] - p[0] as f64, q[1] - p[1] as f64];
                let Ok(m) = match_point(
                    &a,
                    &b,
                    p,
                    [d[0].round() as i64, d[1].round() as i64],
                    &settings,
                ) else {
                    continue;
                };
                for (k, truth) in d.iter().enumerate() {
                    errors.push(m.displacement[k] - truth);
                    normalized.push((m.displacement[k] - truth) / m.sigma[k]);
                }
            }
        }
    }
    assert!(errors.len() >= 120, "{} coordinates matched", errors.len());
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    let m = mean(&normalized);
    let sd =
        (normalized.iter().map(|v| (v - m).powi(2)).sum::<f64>() / normalized.len() as f64).sqrt();
    let bias = mean(&errors);
    eprintln!("rendered scene: bias {bias:+.4} px, RMS {rms:.4} px, sd(error/σ) {sd:.3}");
    assert!(
        bias.abs() <= 0.02 && rms <= 0.05,
        "rendered scene: bias {bias:.4}, RMS {rms:.4} px"
    );
    // The renderer's texture is bilinear between texels: that sub-pixel structure is
    // an error the noise model does not cover, so σ comes out about 1.27× too small
    // here (it is honest on the continuous speckle above). Keep it from growing.
    assert!(sd < 1.45, "rendered scene: sd(error/σ) = {sd:.3}");
}

#[test]
fn flat_periodic_and_edge_of_window_matches_are_rejected_with_the_reason() {
    use gyrolens_core::dic::matcher::Rejection;
    let mut rng = NoiseSource::new(11);
    let settings = Settings {
        search: 6,
        ..Settings::default()
    };
    // A flat patch with sensor noise has no texture to correlate.
    let noise: Vec<f32> = (0..64 * 64)
        .map(|_| (120.0 + 2.0 * rng.normal()).round() as f32)
        .collect();
    let flat = Prepared::new(GrayImage::from_fn(64, 64, |x, y| noise[y * 64 + x]));
    let r = match_point(&flat, &flat, [32, 32], [0, 0], &settings);
    assert!(matches!(r, Err(Rejection::Flat { .. })), "{r:?}");
    // A pattern repeating every 5 px across and 4 px down: equally high peaks.
    let tau = 2.0 * std::f64::consts::PI;
    let stripes = Prepared::new(GrayImage::from_fn(64, 64, |x, y| {
        (128.0 + 60.0 * (tau * x as f64 / 5.0).sin() * (tau * y as f64 / 4.0 + 0.4).cos()) as f32
    }));
    let r = match_point(&stripes, &stripes, [32, 32], [0, 0], &settings);
    assert!(
        matches!(r, Err(Rejection::Ambiguous { ratio }) if ratio < 1.1),
        "{r:?}"
    );
    // Speckle moved 6 px, searched ±6 around 0: the best integer peak is on the edge.
    let speckle = Speckle::new(&mut rng, 64.0, 1.6);
    let a = Prepared::new(speckle.image(64, [0.0, 0.0], 2.0, 0.0, &mut rng));
    let b = Prepared::new(speckle.image(64, [6.0, 0.3], 2.0, 0.0, &mut rng));
    let r = match_point(&a, &b, [32, 32], [0, 0], &settings);
    assert!(
        matches!(r, Err(Rejection::EdgeOfWindow { dx: 6, .. })),
        "{r:?}"
    );
    // Searched around the right prediction, it matches.
    let m = match_point(&a, &b, [32, 32], [6, 0], &settings).unwrap();
    assert!((m.displacement[0] - 6.0).abs() < 0.05 && (m.displacement[1] - 0.3).abs() < 0.05);
    // A single straight edge fixes only the direction across it: never a number.
    let step: Vec<f32> = (0..64 * 64)
        .map(|i| {
            let x = (i % 64) as f64;
            (130.0 + 50.0 * ((x - 31.7) / 1.2).tanh() + 2.0 * rng.normal()).round() as f32
        })
        .collect();
    let edge = Prepared::new(GrayImage::from_fn(64, 64, |x, y| step[y * 64 + x]));
    let r = match_point(&edge, &edge, [32, 32], [0, 0], &settings);
    assert!(
        matches!(
            r,
            Err(Rejection::Aperture { .. }
                | Rejection::EdgeOfWindow { .. }
                | Rejection::Ambiguous { .. })
        ),
        "{r:?}"
    );
    // A template that does not fit in the image.
    let r = match_point(&a, &b, [3, 32], [0, 0], &settings);
    assert!(matches!(r, Err(Rejection::OffImage)), "{r:?}");
}

/// A band-limited texture: random plane waves up to `f_max` cycles/px, a
/// continuous function, so a shifted image is exact.
struct Waves(Vec<([f64; 2], f64, f64)>);

impl Waves {
    fn new(rng: &mut NoiseSource, f_max: f64, count: usize, contrast: f64) -> Self {
        let amplitude = contrast * (2.0 / count as f64).sqrt();
        Self(
            (0..count)
                .map(|_| {
                    let (f, angle) = (
                        f_max * rng.uniform().sqrt(),
                        rng.uniform() * std::f64::consts::TAU,
                    );
                    (
                        [f * angle.cos(), f * angle.sin()],
                        rng.uniform() * std::f64::consts::TAU,
                        amplitude,
                    )
                })
                .collect(),
        )
    }

    fn image(&self, size: usize, shift: [f64; 2], noise: f64, rng: &mut NoiseSource) -> GrayImage {
        let mut values = Vec::with_capacity(size * size);
        for y in 0..size {
            for x in 0..size {
                let (u, v) = (x as f64 - shift[0], y as f64 - shift[1]);
                let s: f64 = self
                    .0
                    .iter()
                    .map(|(k, phase, a)| {
                        a * (std::f64::consts::TAU * (k[0] * u + k[1] * v) + phase).cos()
                    })
                    .sum();
                values.push((128.0 + s + noise * rng.normal()) as f32);
            }
        }
        GrayImage::from_fn(size, size, |x, y| values[y * size + x])
    }
}

/// Exactly shifted band-limited textures (60 plane waves up to `f_max`
/// cycles/px, contrast 30 levels, noise σ 2 in both), 300 each: the error
/// against the σ claimed. Through the cubic B-spline sd(error/σ) is 1.13 and
/// 1.05 at 0.15 and 0.25 cycles/px, and 1.79 at 0.35, where the spline's
/// interpolation error, which no σ holds, shows: not yet mended (a quintic
/// B-spline gave 1.08 there, but moved the real karma clip's offset by 4σ of
/// its own; `docs/cli/dic.md`).
#[test]
fn band_limited_shifts_get_an_honest_sigma() {
    for f_max in [0.15, 0.25] {
        let mut rng = NoiseSource::new(11);
        let settings = Settings {
            search: 6,
            ..Settings::default()
        };
        let (mut errors, mut normalized) = (Vec::new(), Vec::new());
        for _ in 0..300 {
            let waves = Waves::new(&mut rng, f_max, 60, 30.0);
            let d = [rng.uniform() * 4.0 - 2.0, rng.uniform() * 4.0 - 2.0];
            let a = Prepared::new(waves.image(64, [0.0, 0.0], 2.0, &mut rng));
            let b = Prepared::new(waves.image(64, d, 2.0, &mut rng));
            let Ok(m) = match_point(&a, &b, [32, 32], [0, 0], &settings) else {
                continue;
            };
            for ((found, truth), sigma) in m.displacement.iter().zip(d).zip(m.sigma) {
                errors.push(found - truth);
                normalized.push((found - truth) / sigma);
            }
        }
        let n = normalized.len() as f64;
        let mean = normalized.iter().sum::<f64>() / n;
        let sd = (normalized.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
        let bias = errors.iter().sum::<f64>() / errors.len() as f64;
        eprintln!(
            "f_max {f_max}: {} coordinates, bias {bias:+.4} px, RMS {rms:.4} px, sd(error/σ) {sd:.3}",
            errors.len()
        );
        assert!(errors.len() >= 500, "{} coordinates matched", errors.len());
        assert!(
            bias.abs() < 0.002 && rms < 0.02,
            "f_max {f_max}: bias {bias}, RMS {rms}"
        );
        assert!(
            (0.8..=1.25).contains(&sd),
            "f_max {f_max}: sd(error/σ) {sd:.3}"
        );
    }
}
