//! The optical verification's speed and accuracy on rendered clips.
//! Run with `cargo bench -p gyrolens-core --bench verify [-- speed|accuracy|suite|long|inspect NAME…]`.
//!
//! - speed: a 10 s 1280×720 30 fps clip verified (its frames rendered first,
//!   and the rendering left out of the time);
//! - accuracy: planted gyro offsets on 1.5 s 640×360 clips (OIS and IBIS on),
//!   the error of each estimate against its σ, and the IMU axes found;
//! - suite: every scenario of `gyrolens render --suite` (2 s 640×360 clips),
//!   the findings above info against the planted fault, the offsets' and
//!   readouts' errors against their σ, the mappings found;
//!   and each faulted clip fixed from its report and verified again;
//! - long: a 10-minute 1920×1080 60 fps drifting clip verified over sampled
//!   windows (only their frames rendered, the rendering left out);
//! - inspect: every estimate of the named suite scenarios.

use gyrolens_core::clip::Clip;
use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
use gyrolens_core::fix::apply::apply;
use gyrolens_core::fix::corrections::Corrections;
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::synth::synthesize;
use gyrolens_core::verify::pipeline::{VerifyReport, VerifySettings, verify_clip};

/// Verifies a rendered clip; returns the report and the seconds spent verifying (rendering excluded).
fn verify_rendered(config: &RenderConfig) -> (VerifyReport, f64) {
    verify_rendered_with(config, &VerifySettings::default())
}

/// [`verify_rendered`] with `settings`.
fn verify_rendered_with(config: &RenderConfig, settings: &VerifySettings) -> (VerifyReport, f64) {
    let (clip, frames) = rendered(config);
    verify_frames(&clip, &frames, settings)
}

/// A rendered clip's telemetry and every frame, rendered first so that the
/// renderer's threads do not compete with the verification's for the two cores.
fn rendered(config: &RenderConfig) -> (Clip, Vec<GrayImage>) {
    let messages = synthesize(&config.synth);
    let bytes = telemetry_only_mp4(
        &messages,
        &SampleTiming::constant_rate(config.synth.fps, messages.len()),
    )
    .expect("telemetry");
    let clip = Clip::read("bench.mp4", &bytes, &mut |_| {}).expect("clip");
    let mut renderer = Renderer::new(config);
    let frames: Vec<GrayImage> = (0..clip.frames.len())
        .map(|n| GrayImage::from_rgba(&renderer.render_frame(n)))
        .collect();
    (clip, frames)
}

/// Verifies `clip` against `frames`; the report and the seconds it took.
fn verify_frames(
    clip: &Clip,
    frames: &[GrayImage],
    settings: &VerifySettings,
) -> (VerifyReport, f64) {
    let start = std::time::Instant::now();
    let report = verify_clip(
        clip,
        &mut |n| {
            frames
                .get(n)
                .cloned()
                .ok_or_else(|| format!("no frame {n}"))
        },
        settings,
        &mut |_, _| {},
    )
    .expect("verified");
    (report, start.elapsed().as_secs_f64())
}

fn config(frames: usize, size: (u32, u32), seed: u64, faults: &[String]) -> RenderConfig {
    let faults: Vec<&str> = faults.iter().map(String::as_str).collect();
    gyrolens_testkit::rendered::config(&faults, size, frames, seed)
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
    if let Some(o) = &report.offset {
        println!(
            "  offset {:.4} ± {:.4} ms (none planted)",
            o.offset_ms, o.sigma_ms
        );
    }
    let mut window_sigmas: Vec<f64> = report.windows.iter().map(|w| w.sigma_ms).collect();
    window_sigmas.sort_by(f64::total_cmp);
    if let Some(median) = window_sigmas.get(window_sigmas.len() / 2) {
        println!("  {} windows, median σ {median:.4} ms", window_sigmas.len());
    }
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

/// The findings above info a scenario of the suite must raise (no more, no fewer).
fn expected_codes(name: &str) -> Vec<&'static str> {
    if let Some(mapping) = name.strip_prefix("axes-") {
        return match mapping {
            "XYZ" => vec![],
            _ => vec!["OPTICAL_IMU_ORIENTATION"],
        };
    }
    let code = match name {
        "remapped-ois-reversed" | "remapped-ZXY-ois-reversed" => {
            return vec!["OPTICAL_IMU_ORIENTATION", "OPTICAL_OIS_SIGN"];
        }
        "offset-readout" => return vec!["OPTICAL_TIME_OFFSET", "OPTICAL_READOUT_TIME"],
        "drift-offset" => return vec!["OPTICAL_CLOCK_DRIFT", "OPTICAL_TIME_OFFSET"],
        "offset-4ms" => "OPTICAL_TIME_OFFSET",
        "drift-500ppm" => "OPTICAL_CLOCK_DRIFT",
        "gyro-scale" | "gyro-rad-s" => "OPTICAL_GYRO_SCALE",
        "readout-declared-long" => "OPTICAL_READOUT_TIME",
        "readout-direction" => "OPTICAL_READOUT_DIRECTION",
        "ois-sign" => "OPTICAL_OIS_SIGN",
        "ois-scale" => "OPTICAL_OIS_SCALE",
        "ois-lag" => "OPTICAL_OIS_LAG",
        "ibis-sign" => "OPTICAL_IBIS_SIGN",
        "lens-lag" => "OPTICAL_LENS_LAG",
        _ => return vec![],
    };
    vec![code]
}

/// Median and 95th percentile of `v` (sorted in place).
fn median_p95(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| {
        v.get(((v.len() as f64 - 1.0) * q).round() as usize)
            .copied()
    };
    (at(0.5).unwrap_or(f64::NAN), at(0.95).unwrap_or(f64::NAN))
}

/// The standard deviation of `v`.
fn sd(v: &[f64]) -> f64 {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// The suite's base clip (2 s, 640×360) and the settings it is verified with.
fn suite_base() -> (RenderConfig, VerifySettings) {
    let settings = VerifySettings {
        window_frames: 30,
        ..VerifySettings::default()
    };
    (config(60, (640, 360), 11, &[]), settings)
}

fn suite() {
    use gyrolens_core::check::Severity;
    use gyrolens_core::render::suite::scenarios;
    use gyrolens_core::verify::findings::findings;
    let (base, settings) = suite_base();
    println!("suite: the scenarios of `render --suite`, 2 s 640×360 clips:");
    println!(
        "  {:<24} {:<26} {:<10} {:>16} {:>16}",
        "scenario", "expected", "verdict", "offset ms", "readout ms"
    );
    let (mut offset_errors, mut offset_z, mut readout_z) = (Vec::new(), Vec::new(), Vec::new());
    let (mut right, mut total, mut readout_within) = (0, 0, (0, 0));
    // Mappings: (confidently right, confidently wrong, not confident).
    let mut mappings = (0, 0, 0);
    let above_info = |report: &VerifyReport| {
        let mut raised: Vec<&str> = findings(report)
            .iter()
            .filter(|f| f.severity > Severity::Info)
            .map(|f| f.code)
            .collect();
        raised.sort_unstable();
        raised.dedup();
        raised
    };
    // Faulted clips: (undone by `fix --from-verify`, tried).
    let mut fixed = (0, 0);
    let mut fix_failures = Vec::new();
    for scenario in scenarios(&base) {
        let (mut clip, frames) = rendered(&scenario.config);
        let (report, _) = verify_frames(&clip, &frames, &settings);
        let raised = above_info(&report);
        if !expected_codes(&scenario.name).is_empty() {
            // The fix written back: what the report found, put on the
            // telemetry, and the clip verified again against the same pictures.
            let corrections = Corrections::from_report(&report);
            fixed.1 += 1;
            match apply(&mut clip, &corrections) {
                Ok(_) => {
                    let left = above_info(&verify_frames(&clip, &frames, &settings).0);
                    if left.is_empty() {
                        fixed.0 += 1;
                    } else {
                        fix_failures.push(format!("{}: {left:?} left", scenario.name));
                    }
                }
                Err(e) => fix_failures.push(format!("{}: {e}", scenario.name)),
            }
        }
        let mut expected = expected_codes(&scenario.name);
        expected.sort_unstable();
        let ok = raised == expected;
        total += 1;
        right += usize::from(ok);
        let true_mapping = match scenario.name.strip_prefix("axes-") {
            Some(m) => m,
            None if scenario.name == "remapped-ois-reversed" => "yXZ",
            None if scenario.name == "remapped-ZXY-ois-reversed" => "ZXY",
            None => "XYZ",
        };
        if let Some(best) = report.ranking.scores.first() {
            let found = best.mapping.to_string() == true_mapping;
            if report.ranking.confident {
                mappings.0 += usize::from(found);
                mappings.1 += usize::from(!found);
            } else {
                mappings.2 += 1;
            }
        }
        let truth_offset = if matches!(scenario.name.as_str(), "offset-4ms" | "offset-readout") {
            4.0
        } else {
            0.0
        };
        let offset = report.offset.as_ref().filter(|o| o.observable);
        let timed = !matches!(
            scenario.name.as_str(),
            "drift-500ppm" | "drift-offset" | "gyro-rad-s"
        );
        if let (Some(o), true) = (offset, timed) {
            offset_errors.push((o.offset_ms - truth_offset).abs());
            offset_z.push((o.offset_ms - truth_offset) / o.sigma_ms);
        }
        let truth_readout = scenario.config.synth.readout_us;
        let readout = report.readout.as_ref().filter(|r| r.observable);
        if let Some(r) = readout {
            readout_z.push((r.readout_us - truth_readout) / r.sigma_us);
            if scenario.name.starts_with("readout-") {
                readout_within.1 += 1;
                let tolerance = (0.02 * truth_readout).max(100.0);
                readout_within.0 += usize::from((r.readout_us - truth_readout).abs() <= tolerance);
            }
        }
        println!(
            "  {:<24} {:<26} {:<10} {:>16} {:>16}{}",
            scenario.name,
            if expected.is_empty() {
                "nothing above info".to_string()
            } else {
                expected.join(" ")
            },
            if ok { "ok" } else { "WRONG" },
            offset.map_or("not observable".into(), |o| format!(
                "{:+.3}±{:.3}",
                o.offset_ms, o.sigma_ms
            )),
            readout.map_or("not observable".into(), |r| format!(
                "{:.3}±{:.3}",
                r.readout_us * 1e-3,
                r.sigma_us * 1e-3
            )),
            if ok {
                String::new()
            } else {
                format!("  raised {raised:?}")
            }
        );
    }
    let (median, p95) = median_p95(&mut offset_errors);
    println!("  findings right on {right} of {total} scenarios");
    println!(
        "  fix --from-verify: every planted fault undone on {} of {} faulted clips{}",
        fixed.0,
        fixed.1,
        if fix_failures.is_empty() {
            String::new()
        } else {
            format!(" (not: {})", fix_failures.join("; "))
        }
    );
    println!(
        "  IMU mapping: confidently right on {}, confidently wrong on {}, not confident on {}",
        mappings.0, mappings.1, mappings.2
    );
    println!(
        "  offset: median |error| {median:.3} ms, 95th percentile {p95:.3} ms over {} clips; sd(error/σ) {:.2}",
        offset_errors.len(),
        sd(&offset_z)
    );
    println!(
        "  readout: within max(2 %, 0.1 ms) on {} of {} readout clips; sd(error/σ) {:.2} over {} clips",
        readout_within.0,
        readout_within.1,
        sd(&readout_z),
        readout_z.len()
    );
}

/// Every estimate of the suite's scenarios named in `names`, for a closer look.
fn inspect(names: &[String]) {
    use gyrolens_core::render::suite::scenarios;
    let (base, settings) = suite_base();
    for scenario in scenarios(&base) {
        if !names.contains(&scenario.name) {
            continue;
        }
        let (r, seconds) = verify_rendered_with(&scenario.config, &settings);
        println!("{} ({seconds:.1} s): {}", scenario.name, scenario.about);
        if let Some(o) = &r.offset {
            println!(
                "  offset {:+.4} ± {:.4} ms (observable {}, s² {:.2})",
                o.offset_ms, o.sigma_ms, o.observable, o.residual_variance
            );
        }
        println!("  readout {:?}", r.readout);
        println!(
            "  directions {:?}",
            r.directions
                .as_ref()
                .map(|d| (d.scores[0].direction, d.margin))
        );
        println!("  gyro scale {:?}", r.gyro_scale);
        println!("  OIS {:?}", r.stabilizer_gains.ois);
        println!("  IBIS {:?}", r.stabilizer_gains.ibis);
        let top: Vec<String> = r
            .ranking
            .scores
            .iter()
            .take(3)
            .map(|s| format!("{} {:.1}", s.mapping, s.offset.cost))
            .collect();
        println!(
            "  mappings {top:?}, margin {:.1}, fitted {} corrected {}",
            r.ranking.margin, r.fitted_mapping, r.corrected_stabilizers
        );
        for w in &r.windows {
            println!(
                "  window {}–{}: {:+.4} ± {:.4}",
                w.first_frame, w.last_frame, w.offset_ms, w.sigma_ms
            );
        }
        println!("  clock {:?}", r.clock);
    }
}

/// A 10-minute 60 fps clip whose IMU clock runs 300 ppm fast and 2 ms late,
/// verified over the default sampled windows at 1280×720, the size `verify`
/// decodes a long 4K clip's frames at by default: the frames of the windows
/// rendered on demand and their rendering left out of the time (the
/// decoding of a 4K clip's windows is `video`'s `four_k_windows`).
fn long() {
    use gyrolens_core::verify::pipeline::default_sampled_windows;
    let (width, height, fps, seconds) = (1280, 720, 60.0, 600.0);
    let frames = (fps * seconds) as usize;
    let mut cfg = config(
        frames,
        (width, height),
        5,
        &["clock_drift_ppm=300".into(), "gyro_offset_ms=2".into()],
    );
    cfg.synth.fps = fps;
    println!(
        "long: a 10-minute {width}×{height} {fps} fps clip, IMU clock 300 ppm fast (18 ms/min), 2 ms late (rendering excluded):"
    );
    let clip = gyrolens_testkit::rendered::telemetry_clip(&cfg, "long.mp4");
    let mut renderer = Renderer::new(&cfg);
    let settings = VerifySettings {
        sampled_windows: default_sampled_windows(frames - 1),
        ..VerifySettings::default()
    };
    let rendering = std::cell::Cell::new(0.0);
    let mut decoded = 0;
    // When the last pair was matched, and the rendering up to then.
    let mut matched_at = (0.0, 0.0);
    let start = std::time::Instant::now();
    let report = verify_clip(
        &clip,
        &mut |n| {
            let t = std::time::Instant::now();
            let frame = GrayImage::from_rgba(&renderer.render_frame(n));
            rendering.set(rendering.get() + t.elapsed().as_secs_f64());
            decoded += 1;
            Ok(frame)
        },
        &settings,
        &mut |done, total| {
            if done == total {
                matched_at = (start.elapsed().as_secs_f64(), rendering.get());
            }
        },
    )
    .expect("verified");
    let total = start.elapsed().as_secs_f64();
    let rendering = rendering.get();
    println!(
        "  {} windows, {decoded} of {frames} frames rendered ({rendering:.1} s, left out), {} matches; verified in {:.1} s: matching {:.1} s, fits {:.1} s",
        report.windows.len(),
        report.observations,
        total - rendering,
        matched_at.0 - matched_at.1,
        total - matched_at.0
    );
    match &report.clock {
        Some(c) => {
            let p = c.first();
            println!(
                "  clock: {:?}, {:+.3} ± {:.3} ms at the first frame (truth +2), {:+.3} ± {:.3} ms/min (truth +18.000), scatter {:.2}",
                c.kind, p.offset_ms, p.sigma_offset_ms, p.ms_per_min, p.sigma_ms_per_min, c.scatter
            );
            for q in &c.pieces[1..] {
                println!(
                    "    from {:.1} s: {:+.3} ± {:.3} ms, {:+.3} ± {:.3} ms/min over {} windows (the line there: {:+.3} ms)",
                    q.from_s,
                    q.offset_ms,
                    q.sigma_offset_ms,
                    q.ms_per_min,
                    q.sigma_ms_per_min,
                    q.windows,
                    2.0 + 0.3 * q.from_s
                );
            }
            for w in &report.windows {
                println!(
                    "    window {}–{} at {:.1} s: {:+.3} ± {:.3} ms (the line {:+.3}){}",
                    w.first_frame,
                    w.last_frame,
                    w.middle_s,
                    w.offset_ms,
                    w.sigma_ms,
                    2.0 + 0.3 * w.middle_s,
                    if w.observable { "" } else { ", not observable" }
                );
            }
        }
        None => println!("  clock: none"),
    }
}

/// Runs the parts named on the command line (`speed`, `accuracy`, `suite`), or all;
/// `inspect NAME…` prints every estimate of the named suite scenarios.
fn main() {
    let wanted: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    if wanted.first().is_some_and(|w| w == "inspect") {
        inspect(&wanted[1..]);
        return;
    }
    let parts: [(&str, fn()); 4] = [
        ("accuracy", accuracy),
        ("speed", speed),
        ("suite", suite),
        ("long", long),
    ];
    for (name, run) in parts {
        if wanted.is_empty() || wanted.iter().any(|w| w == name) {
            run();
        }
    }
}
