//! The matcher's speed and the thesis's experiments, printed.
//! Run with `cargo bench -p gyrolens-core --bench dic [-- speed|bias|figures|noise|repeatability]`.
//!
//! - matches per second for 21×21 templates over ±16 and ±8 px on two frames of
//!   a rendered 1280×720 clip (both cores);
//! - bias against the sub-pixel fraction of the shift for each sub-pixel method;
//! - figures 7.3–7.4: the spread of the 1-D correlation peak against the number of
//!   samples, at signal-to-noise ratios 1 and 3;
//! - eq. 7.7: the peak correlation against noise and against blur;
//! - chapter 9: the repeatability of 40 measurements of a still, noisy scene.

use gyrolens_core::dic::field::{grid_points, match_field};
use gyrolens_core::dic::matcher::{Prepared, Settings, SubPixel, match_point};
use gyrolens_core::dic::peak::Quadratic;
use gyrolens_core::dic::speckle::{NoiseSource, Speckle};
use gyrolens_core::dic::surface::{Normalization, correlate};
use gyrolens_core::images::gray::{GrayImage, SummedArea};
use gyrolens_core::render::scene::SceneConfig;
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::synth::SynthConfig;

fn pattern(rng: &mut NoiseSource) -> Speckle {
    Speckle::new(rng, 64.0, 1.6)
}

fn speed() {
    println!("matcher speed on two cores (rendered 1280×720 frames, grid every 12 px):");
    let config = RenderConfig {
        synth: SynthConfig {
            frames: 2,
            width: 1280,
            height: 720,
            ..SynthConfig::default()
        },
        scene: SceneConfig::default(),
        noise_sigma: 1.0,
        ..RenderConfig::default()
    };
    let mut renderer = Renderer::new(&config);
    let a = Prepared::new(GrayImage::from_rgba(&renderer.render_frame(0)));
    let b = Prepared::new(GrayImage::from_rgba(&renderer.render_frame(1)));
    let start = std::time::Instant::now();
    let _ = (a.spline(), b.spline());
    println!(
        "  the two frames' B-splines (made once per frame, on first refinement): {:.0} ms",
        start.elapsed().as_secs_f64() * 1e3
    );
    for search in [16, 8] {
        for sub_pixel in [SubPixel::Refined, SubPixel::Quadratic(Quadratic::SixTerm)] {
            let settings = Settings {
                search,
                sub_pixel,
                ..Settings::default()
            };
            let points = grid_points(1280, 720, 12, &settings);
            // Best and median of five runs: the machine's other load only slows a run.
            let mut rates = Vec::new();
            let mut matched = 0;
            for _ in 0..5 {
                let start = std::time::Instant::now();
                let field = match_field(&a, &b, &points, |_| [0, 0], &settings);
                rates.push(points.len() as f64 / start.elapsed().as_secs_f64());
                matched = field.iter().filter(|f| f.result.is_ok()).count();
            }
            rates.sort_by(f64::total_cmp);
            println!(
                "  21×21, ±{search} px, {sub_pixel:?}: {:.0} matches/s best, {:.0} median of 5 ({} points, {matched} matched)",
                rates[4],
                rates[2],
                points.len(),
            );
        }
    }
}

fn bias_curve() {
    println!("bias against the shift's fraction (x; speckle, 21×21, σ = 2, 40 trials each):");
    println!("  fraction   five-term   six-term    refined");
    let mut rng = NoiseSource::new(21);
    for tenth in 0..=10 {
        let f = tenth as f64 / 10.0;
        let mut sums = [0.0; 3];
        let trials = 40;
        for _ in 0..trials {
            let g = pattern(&mut rng);
            let a = Prepared::new(g.image(64, [0.0, 0.0], 2.0, 0.0, &mut rng));
            let b = Prepared::new(g.image(64, [f, 0.0], 2.0, 0.0, &mut rng));
            for (k, method) in [
                SubPixel::Quadratic(Quadratic::FiveTerm),
                SubPixel::Quadratic(Quadratic::SixTerm),
                SubPixel::Refined,
            ]
            .into_iter()
            .enumerate()
            {
                let s = Settings {
                    search: 4,
                    sub_pixel: method,
                    ..Settings::default()
                };
                if let Ok(m) = match_point(&a, &b, [32, 32], [0, 0], &s) {
                    sums[k] += (m.displacement[0] - f) / trials as f64;
                }
            }
        }
        println!(
            "  {f:>8.1}  {:>+10.4}  {:>+9.4}  {:>+9.4}",
            sums[0], sums[1], sums[2]
        );
    }
}

/// Figures 7.3–7.4: a noisy sine against a clean one, the spread of the integer
/// correlation peak over 30 trials, for a growing number of samples.
fn thesis_figures_7_3_and_7_4() {
    println!(
        "figs. 7.3–7.4: σ of the 1-D peak location (samples) over 30 trials, sine period 32 samples:"
    );
    println!("  samples   SNR 1    SNR 3");
    let mut rng = NoiseSource::new(73);
    for n in [16usize, 32, 64, 128, 256, 512] {
        let mut spreads = Vec::new();
        for snr in [1.0, 3.0] {
            let shift = 8usize;
            let signal = |i: usize| (2.0 * std::f64::consts::PI * i as f64 / 32.0).sin();
            let locations: Vec<f64> = (0..30)
                .map(|_| {
                    let t = GrayImage::from_fn(n, 1, |i, _| signal(i + shift) as f32);
                    let noise_sd = std::f64::consts::FRAC_1_SQRT_2 / snr;
                    let noisy: Vec<f32> = (0..n + 2 * shift)
                        .map(|i| (signal(i) + noise_sd * rng.normal()) as f32)
                        .collect();
                    let img = GrayImage::from_fn(n + 2 * shift, 1, |i, _| noisy[i]);
                    let sat = SummedArea::new(&img);
                    let s = correlate(
                        &t,
                        &img,
                        &sat,
                        (shift, 0),
                        shift.min(8),
                        Normalization::ZeroMean,
                    );
                    let row: Vec<f32> = s.values[s.side() * s.radius..][..s.side()].to_vec();
                    row.iter()
                        .enumerate()
                        .filter(|(_, v)| v.is_finite())
                        .max_by(|a, b| a.1.total_cmp(b.1))
                        .map_or(0.0, |(i, _)| i as f64 - s.radius as f64)
                })
                .collect();
            let m = locations.iter().sum::<f64>() / 30.0;
            spreads.push((locations.iter().map(|l| (l - m).powi(2)).sum::<f64>() / 29.0).sqrt());
        }
        println!("  {n:>7}  {:>6.3}  {:>6.3}", spreads[0], spreads[1]);
    }
}

/// Eq. 7.7: the peak ZNCC of a template against its own image, blurred and noisy.
fn thesis_equation_7_7() {
    println!("eq. 7.7: peak ZNCC of speckle (contrast σ ≈ 45 levels), 21×21:");
    let mut rng = NoiseSource::new(77);
    let g = pattern(&mut rng);
    let clean = g.image(64, [0.0, 0.0], 0.0, 0.0, &mut rng);
    let t = clean.patch(22, 22, 21, 21).expect("inside");
    let peak = |img: &GrayImage| {
        let sat = SummedArea::new(img);
        correlate(&t, img, &sat, (22, 22), 0, Normalization::ZeroMean).values[0]
    };
    print!("  noise σ (levels):");
    for n in [0.0, 5.0, 10.0, 20.0, 40.0] {
        print!(
            "  {n:>4}: {:.3}",
            peak(&g.image(64, [0.0, 0.0], n, 0.0, &mut rng))
        );
    }
    println!();
    print!("  blur σ (px):     ");
    for b in [0.0, 0.5, 1.0, 1.5, 2.0] {
        print!(
            "  {b:>4}: {:.3}",
            peak(&g.image(64, [0.0, 0.0], 0.0, b, &mut rng))
        );
    }
    println!();
}

/// Chapter 9: 40 measurements of the same still scene, each frame with new noise.
fn repeatability() {
    let mut rng = NoiseSource::new(9);
    let g = pattern(&mut rng);
    let reference = Prepared::new(g.image(64, [0.0, 0.0], 2.0, 0.0, &mut rng));
    let s = Settings {
        search: 4,
        ..Settings::default()
    };
    let xs: Vec<f64> = (0..40)
        .filter_map(|_| {
            let b = Prepared::new(g.image(64, [0.0, 0.0], 2.0, 0.0, &mut rng));
            match_point(&reference, &b, [32, 32], [0, 0], &s)
                .ok()
                .map(|m| m.displacement[0])
        })
        .collect();
    let m = xs.iter().sum::<f64>() / xs.len() as f64;
    let sd = (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (xs.len() - 1) as f64).sqrt();
    println!(
        "chapter 9: 40 measurements of a still scene (speckle, σ = 2): σ = {sd:.4} px, mean {m:+.4} px"
    );
}

/// Runs the parts named on the command line (`speed`, `bias`, `figures`,
/// `noise`, `repeatability`), or all of them.
fn main() {
    let wanted: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let parts: [(&str, fn()); 5] = [
        ("speed", speed),
        ("bias", bias_curve),
        ("figures", thesis_figures_7_3_and_7_4),
        ("noise", thesis_equation_7_7),
        ("repeatability", repeatability),
    ];
    for (name, run) in parts {
        if wanted.is_empty() || wanted.iter().any(|w| w == name) {
            run();
        }
    }
}
