//! Decoding benchmark: a synthetic 10-minute 60 fps clip with 1 kHz IMU and OIS
//! and IBIS every frame, generated here (never committed). Reports wall time to a
//! full `Clip`, MB/s of telemetry bytes, and peak heap during decoding against
//! the telemetry size. Run with `cargo bench -p gyrolens-core --bench decode`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicIsize, Ordering};
use std::time::Instant;

use gyrolens_core::clip::Clip;
use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
use gyrolens_core::synth::{SynthConfig, synthesize};

/// Counts live heap bytes and their peak.
struct Counting;

static LIVE: AtomicIsize = AtomicIsize::new(0);
static PEAK: AtomicIsize = AtomicIsize::new(0);
/// Counting is switched on only for the memory run, so it does not slow the timed runs.
static COUNTING: AtomicBool = AtomicBool::new(false);

fn count_up(bytes: usize) {
    if COUNTING.load(Ordering::Relaxed) {
        let bytes = bytes as isize;
        let live = LIVE.fetch_add(bytes, Ordering::Relaxed) + bytes;
        PEAK.fetch_max(live, Ordering::Relaxed);
    }
}

fn count_down(bytes: usize) {
    if COUNTING.load(Ordering::Relaxed) {
        LIVE.fetch_sub(bytes as isize, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            count_up(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        count_down(layout.size());
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            if new_size > layout.size() {
                count_up(new_size - layout.size());
            } else {
                count_down(layout.size() - new_size);
            }
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn main() {
    let cfg = SynthConfig {
        frames: 36_000,
        fps: 60.0,
        width: 3840,
        height: 2160,
        imu_rate_hz: 1000.0,
        ois_per_frame: 6,
        ibis_per_frame: 6,
        ..SynthConfig::default()
    };
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench-10min-60fps.mp4");
    {
        let messages = synthesize(&cfg);
        let file = telemetry_only_mp4(
            &messages,
            &SampleTiming::constant_rate(cfg.fps, messages.len()),
        )
        .expect("synthetic clip encodes");
        std::fs::write(&path, file).expect("bench file written");
    }
    let file_size = std::fs::metadata(&path).expect("bench file").len();
    let runs = 7;
    let mut times = Vec::new();
    let mut telemetry_bytes = 0;
    for _ in 0..runs {
        let start = Instant::now();
        let clip = Clip::open(&path, &mut |_| {}).expect("bench clip decodes");
        times.push(start.elapsed().as_secs_f64());
        telemetry_bytes = clip.telemetry.total_bytes;
        assert_eq!(clip.frames.len(), cfg.frames);
        drop(clip);
    }
    // Heap counts what is allocated after this point and not freed, at its highest.
    COUNTING.store(true, Ordering::Relaxed);
    let clip = Clip::open(&path, &mut |_| {}).expect("bench clip decodes");
    COUNTING.store(false, Ordering::Relaxed);
    let peak_over_baseline = PEAK.load(Ordering::Relaxed).max(0) as usize;
    drop(clip);
    times.sort_by(f64::total_cmp);
    let median = times[runs / 2];
    let mb = telemetry_bytes as f64 / 1e6;
    println!(
        "decode: synthetic 10 min, 60 fps, 1 kHz IMU, OIS+IBIS 8/frame ({})",
        path.display()
    );
    println!(
        "  file {file_size} bytes, telemetry {telemetry_bytes} bytes ({mb:.1} MB) in {} samples",
        cfg.frames
    );
    println!(
        "  wall time to a full Clip: min {:.1} ms, median {:.1} ms over {runs} runs",
        times[0] * 1e3,
        median * 1e3
    );
    println!(
        "  throughput: {:.0} MB/s of telemetry (median)",
        mb / median
    );
    println!(
        "  peak heap during decode: {:.1} MB = {:.2}x the telemetry bytes",
        peak_over_baseline as f64 / 1e6,
        peak_over_baseline as f64 / telemetry_bytes as f64
    );
}
