//! The synthetic clip the benchmarks share: 10 minutes at 60 fps with 1 kHz IMU,
//! quaternions, and OIS and IBIS (6 samples + 2 guards) every frame.

use std::path::PathBuf;

use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
use gyrolens_core::synth::{SynthConfig, synthesize};

/// Frames in the benchmark clip.
pub const FRAMES: usize = 36_000;

/// Writes the clip once (kept in `target/`, never committed) and returns its path.
pub fn ten_minute_clip() -> PathBuf {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/bench-10min-60fps.mp4");
    let cfg = SynthConfig {
        frames: FRAMES,
        fps: 60.0,
        width: 3840,
        height: 2160,
        imu_rate_hz: 1000.0,
        ois_per_frame: 6,
        ibis_per_frame: 6,
        ..SynthConfig::default()
    };
    let messages = synthesize(&cfg);
    let file = telemetry_only_mp4(
        &messages,
        &SampleTiming::constant_rate(cfg.fps, messages.len()),
    )
    .expect("synthetic clip encodes");
    std::fs::write(&path, file).expect("bench file written");
    path
}

/// Median and minimum of `runs` timings of `f`, in seconds.
pub fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, f64) {
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = std::time::Instant::now();
            std::hint::black_box(f());
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[runs / 2], times[0])
}
