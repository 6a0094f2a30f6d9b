//! Checker benchmark: `check` on the synthetic 10-minute clip, on top of
//! decoding, and a nightly run's batch: 1,000 small clips on two workers.
//! Run with `cargo bench -p gyrolens-core --bench check`.

use gyrolens_core::check::{Options, check_clip};
use gyrolens_core::clip::Clip;

// Shared bench helpers; not every bench uses all of them.
#[allow(dead_code)]
mod common;

fn main() {
    let path = common::ten_minute_clip();
    let clip = Clip::open(&path, &mut |_| {}).expect("bench clip decodes");
    let runs = 7;
    let (decode, _) = common::time(runs, || Clip::open(&path, &mut |_| {}).expect("decodes"));
    let (check, check_min) = common::time(runs, || check_clip(&clip, &Options::default()));
    let report = check_clip(&clip, &Options::default());
    println!(
        "check: synthetic 10 min, 60 fps ({} frames, {} IMU samples)",
        clip.frames.len(),
        clip.streams.imu.len()
    );
    println!(
        "  decode median {:.1} ms; check median {:.1} ms (min {:.1} ms) on top = {:.2}x the decode time",
        decode * 1e3,
        check * 1e3,
        check_min * 1e3,
        check / decode
    );
    println!(
        "  findings: {} (errors {})",
        report.findings.len(),
        report.count(gyrolens_core::check::Severity::Error)
    );
    batch();
}

/// 1,000 one-second telemetry clips, checked by `check_many` on two workers.
fn batch() {
    use gyrolens_core::check::batch::{check_many, collect_files};
    use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
    use gyrolens_core::synth::{SynthConfig, synthesize};
    let dir = std::env::temp_dir().join(format!("gyrolens-bench-batch-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let messages = synthesize(&SynthConfig {
        frames: 30,
        ..SynthConfig::default()
    });
    let bytes =
        telemetry_only_mp4(&messages, &SampleTiming::constant_rate(30.0, 30)).expect("a clip");
    for i in 0..1000 {
        std::fs::write(dir.join(format!("clip-{i:04}.mp4")), &bytes).expect("written");
    }
    let files = collect_files(std::slice::from_ref(&dir));
    let (median, min) = common::time(3, || check_many(&files, &Options::default(), 2, &|_| {}));
    println!(
        "batch: {} clips of 30 frames ({} bytes each), 2 workers: median {:.2} s (min {:.2} s), {:.2} ms per clip",
        files.len(),
        bytes.len(),
        median,
        min,
        median * 1e3 / files.len() as f64
    );
    let _ = std::fs::remove_dir_all(&dir);
}
