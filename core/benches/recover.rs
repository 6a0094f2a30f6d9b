//! Recovery benchmark: `rebuild` of the cut demo clips with their own
//! reference, H.264 (video and telemetry) and HEVC (video, AAC audio and
//! telemetry), and what each part costs per frame. A longer recording of
//! one's own is timed too when `GYROLENS_RECOVER_CLIP` names it.
//! Run with `cargo bench -p gyrolens-core --bench recover`.

use gyrolens_core::container::{BoxTree, Movie};
use gyrolens_core::rebuild::{Reference, rebuild};

// Shared bench helpers; not every bench uses all of them.
#[allow(dead_code)]
mod common;

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets");
    let mut clips = vec![root.join("demo.mp4"), root.join("demo_hevc.mp4")];
    clips.extend(std::env::var_os("GYROLENS_RECOVER_CLIP").map(std::path::PathBuf::from));
    for path in clips {
        let name = path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let file = std::fs::read(&path).expect("a clip");
        let tree = BoxTree::read(&&file[..]);
        let reference =
            Reference::from_movie(&Movie::read(&&file[..], &tree)).expect("a reference");
        let cut = &file[..tree.top(b"moov").expect("a moov").offset as usize];
        let mut out = Vec::with_capacity(file.len());
        let report = rebuild(&cut, Some(&reference), &mut out).expect("rebuilt");
        let (median, min) = common::time(7, || {
            out.clear();
            rebuild(&cut, Some(&reference), &mut out).expect("rebuilt")
        });
        let frames = report.video_frames.unwrap_or(0);
        println!(
            "rebuild {name} ({} bytes cut before its moov): {frames} video frames, {} audio frames: \
             median {:.1} ms (min {:.1} ms), {:.2} ms per video frame, {:.1} MB/s",
            cut.len(),
            report.audio_frames.unwrap_or(0),
            median * 1e3,
            min * 1e3,
            median * 1e3 / frames.max(1) as f64,
            cut.len() as f64 / median / 1e6
        );
        if let Some(proof) = &report.proof {
            println!("  proof: {}", proof.describe());
        }
    }
}
