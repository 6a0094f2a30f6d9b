//! Decoding benchmark: a synthetic 10-minute 60 fps clip with 1 kHz IMU and OIS
//! and IBIS every frame, generated here (never committed). Reports wall time to a
//! full `Clip`, MB/s of telemetry bytes, and peak heap during decoding against
//! the telemetry size, and the CSV export of every stream (IMU: 600,000 rows).
//! Run with `cargo bench -p gyrolens-core --bench decode`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicIsize, Ordering};

use gyrolens_core::clip::Clip;

// Shared bench helpers; not every bench uses all of them.
#[allow(dead_code)]
mod common;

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
    let path = common::ten_minute_clip();
    let file_size = std::fs::metadata(&path).expect("bench file").len();
    let runs = 7;
    let (median, min) = common::time(runs, || {
        Clip::open(&path, &mut |_| {}).expect("bench clip decodes")
    });
    // Heap counts what is allocated after this point and not freed, at its highest.
    COUNTING.store(true, Ordering::Relaxed);
    let clip = Clip::open(&path, &mut |_| {}).expect("bench clip decodes");
    COUNTING.store(false, Ordering::Relaxed);
    let peak = PEAK.load(Ordering::Relaxed).max(0) as usize;
    assert_eq!(clip.frames.len(), common::FRAMES);
    let telemetry_bytes = clip.telemetry.total_bytes;
    let mb = telemetry_bytes as f64 / 1e6;
    println!(
        "decode: synthetic 10 min, 60 fps, 1 kHz IMU, OIS+IBIS 8/frame ({})",
        path.display()
    );
    println!(
        "  file {file_size} bytes, telemetry {telemetry_bytes} bytes ({mb:.1} MB) in {} samples",
        common::FRAMES
    );
    println!(
        "  wall time to a full Clip: min {:.1} ms, median {:.1} ms over {runs} runs",
        min * 1e3,
        median * 1e3
    );
    println!(
        "  throughput: {:.0} MB/s of telemetry (median)",
        mb / median
    );
    println!(
        "  peak heap during decode: {:.1} MB = {:.2}x the telemetry bytes",
        peak as f64 / 1e6,
        peak as f64 / telemetry_bytes as f64
    );
    export(&clip);
    drop(clip);
    streamed(&path, median);
}

/// The IMU CSV and the JSONL written by streaming from the file (what
/// `gyrolens export` does with a sound index): wall time and peak heap, and
/// the time of the whole-clip way (decode, then write) to set it against.
fn streamed(path: &std::path::Path, decode_median: f64) {
    use gyrolens_core::export::csv::CsvStream;
    use gyrolens_core::export::streamed::{StreamedClip, StreamedFormat, StreamedSelection};
    use gyrolens_core::source::FileSource;
    let source = FileSource::open(path).expect("bench file");
    for (name, format) in [
        ("IMU CSV", StreamedFormat::Csv(CsvStream::Imu)),
        ("JSONL", StreamedFormat::Jsonl),
    ] {
        let write = || {
            let clip = StreamedClip::open(&source).expect("streamable");
            let mut out = std::io::BufWriter::with_capacity(1 << 20, std::io::sink());
            clip.export(format, &StreamedSelection::default(), &mut out)
                .expect("a sink takes everything")
        };
        let (median, min) = common::time(5, write);
        LIVE.store(0, Ordering::Relaxed);
        PEAK.store(0, Ordering::Relaxed);
        COUNTING.store(true, Ordering::Relaxed);
        write();
        COUNTING.store(false, Ordering::Relaxed);
        let peak = PEAK.load(Ordering::Relaxed).max(0) as f64;
        // The whole-clip way: a full decode, then the formatting.
        let whole = {
            let clip = Clip::open(path, &mut |_| {}).expect("bench clip decodes");
            let (format_median, _) = common::time(3, || {
                let mut out = std::io::BufWriter::with_capacity(1 << 20, std::io::sink());
                match format {
                    StreamedFormat::Csv(stream) => {
                        gyrolens_core::export::csv::write_csv(&clip, stream, &mut out)
                            .expect("a sink takes everything")
                    }
                    StreamedFormat::Jsonl => {
                        gyrolens_core::export::jsonl::write_jsonl(clip.messages(), &mut out)
                            .expect("a sink takes everything")
                    }
                }
            });
            decode_median + format_median
        };
        println!(
            "  streamed {name} from the file: min {:.0} ms, median {:.0} ms, peak heap {:.1} MB (whole clip: decode + write {:.0} ms)",
            min * 1e3,
            median * 1e3,
            peak / 1e6,
            whole * 1e3
        );
    }
}

/// Each CSV stream written to a sink, as `gyrolens export` writes it (through
/// a 1 MiB buffer), best and median of 5.
fn export(clip: &Clip) {
    use gyrolens_core::export::csv::{CsvStream, write_csv};
    for (name, stream, rows) in [
        ("imu", CsvStream::Imu, clip.streams.imu.len()),
        (
            "quaternions",
            CsvStream::Quaternions,
            clip.streams.quaternions.len(),
        ),
        ("ois", CsvStream::Ois, clip.streams.ois.len()),
        ("frames", CsvStream::Frames, clip.frames.len()),
    ] {
        let (median, min) = common::time(5, || {
            let mut out = std::io::BufWriter::with_capacity(1 << 20, std::io::sink());
            write_csv(clip, stream, &mut out).expect("a sink takes everything");
        });
        println!(
            "  export {name} to CSV: {rows} rows, min {:.0} ms, median {:.0} ms ({:.0} ns per row)",
            min * 1e3,
            median * 1e3,
            median * 1e9 / rows.max(1) as f64
        );
    }
}
