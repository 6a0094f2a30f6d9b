//! Checker benchmark: `check` on the synthetic 10-minute clip, on top of decoding.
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
}
