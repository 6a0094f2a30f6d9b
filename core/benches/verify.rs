//! The optical verification's speed and accuracy on rendered clips.
//! Run with `cargo bench -p gyrolens-core --bench verify [-- speed|accuracy]`.
//!
//! - speed: a 10 s 1280×720 30 fps clip verified (frames rendered on demand; the
//!   rendering time is measured apart and left out);
//! - accuracy: planted gyro offsets on 1.5 s 640×360 clips (OIS and IBIS on),
//!   the error of each estimate against its σ, and the IMU axes found.

use gyrolens_core::clip::Clip;
use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
use gyrolens_core::dic::gray::GrayImage;
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::synth::faults::{Fault, Faults};
use gyrolens_core::synth::{SynthConfig, synthesize};
use gyrolens_core::verify::clip::{VerifyReport, VerifySettings, verify_clip};

/// Verifies a rendered clip; returns the report and the seconds spent verifying (rendering excluded).
fn verify_rendered(config: &RenderConfig) -> (VerifyReport, f64) {
    let messages = synthesize(&config.synth);
    let bytes = telemetry_only_mp4(
        &messages,
        &SampleTiming::constant_rate(config.synth.fps, messages.len()),
    )
    .expect("telemetry");
    let clip = Clip::read("bench.mp4", &bytes, &mut |_| {}).expect("clip");
    let mut renderer = Renderer::new(config);
    let mut rendering = 0.0;
    let start = std::time::Instant::now();
    let report = verify_clip(
        &clip,
        &mut |n| {
            let t = std::time::Instant::now();
            let image = GrayImage::from_rgba(&renderer.render_frame(n));
            rendering += t.elapsed().as_secs_f64();
            Ok(image)
        },
        &VerifySettings::default(),
        &mut |_, _| {},
    )
    .expect("verified");
    (report, start.elapsed().as_secs_f64() - rendering)
}

fn config(frames: usize, size: (u32, u32), seed: u64, faults: &[String]) -> RenderConfig {
    RenderConfig {
        synth: SynthConfig {
            frames,
            width: size.0,
            height: size.1,
            seed,
            faults: Faults::new(
                faults
                    .iter()
                    .map(|f| Fault::parse(f).expect("fault"))
                    .collect(),
            )
            .expect("faults"),
            ..SynthConfig::default()
        },
        noise_sigma: 1.0,
        ..RenderConfig::default()
    }
}

fn speed() {
    println!("speed: a 10 s 1280×720 30 fps clip (rendering excluded):");
    let (report, seconds) = verify_rendered(&config(300, (1280, 720), 1, &[]));
    println!(
        "  {:.1} s for {} frame pairs, {} matches ({:.0} pairs/s)",
        seconds,
        report.pairs,
        report.observations,
        report.pairs as f64 / seconds
    );
}

fn accuracy() {
    println!("accuracy: planted gyro offsets, 1.5 s 640×360 clips, OIS and IBIS on:");
    println!("  planted ms   found ms      σ ms   error/σ   axes (margin)");
    let mut normalized = Vec::new();
    let mut errors = Vec::new();
    for seed in [3, 7] {
        for planted in [-6.0, -2.0, 0.0, 1.5, 4.0] {
            let faults = if planted == 0.0 {
                vec![]
            } else {
                vec![format!("gyro_offset_ms={planted}")]
            };
            let (report, _) = verify_rendered(&config(45, (640, 360), seed, &faults));
            let Some(o) = &report.offset else {
                println!("  {planted:>10.2}   no fit");
                continue;
            };
            let error = o.offset_ms - planted;
            errors.push(error.abs());
            normalized.push(error / o.sigma_ms);
            let best = report.ranking.scores.first().map(|s| s.mapping.to_string());
            println!(
                "  {planted:>10.2} {:>10.3} {:>9.3} {:>9.2}   {} ({:.0}{})",
                o.offset_ms,
                o.sigma_ms,
                error / o.sigma_ms,
                best.unwrap_or_default(),
                report.ranking.margin,
                if report.ranking.confident {
                    ""
                } else {
                    ", not confident"
                }
            );
        }
    }
    errors.sort_by(f64::total_cmp);
    let n = errors.len().max(1) as f64;
    let mean = normalized.iter().sum::<f64>() / n;
    let sd = (normalized.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    println!(
        "  median |error| {:.3} ms, largest {:.3} ms, sd(error/σ) {:.2}",
        errors.get(errors.len() / 2).copied().unwrap_or(f64::NAN),
        errors.last().copied().unwrap_or(f64::NAN),
        sd
    );
}

/// Runs the parts named on the command line (`speed`, `accuracy`), or both.
fn main() {
    let wanted: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let parts: [(&str, fn()); 2] = [("accuracy", accuracy), ("speed", speed)];
    for (name, run) in parts {
        if wanted.is_empty() || wanted.iter().any(|w| w == name) {
            run();
        }
    }
}
