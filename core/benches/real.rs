//! The real recordings of `../shared/corpus/real/`: the time to read each
//! (its camera telemetry imported through telemetry-parser, laid out as
//! Gyroflow messages), to convert it, and to verify it (MAX over the whole
//! clip, karma over its pan from 11 s with the Medium profile). Skipped with
//! a notice when the recordings are absent.
//! Run with `cargo bench -p gyrolens-core --bench real`.

use std::path::Path;
use std::time::Instant;

// Shared bench helpers; not every bench uses all of them.
#[allow(dead_code)]
mod common;

use gyrolens_core::clip::Clip;
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::imported::convert::convert;
use gyrolens_core::lens::apply::apply_profile;
use gyrolens_core::lens::gyroflow::Reading;
use gyrolens_core::lens::source::read_profile_file;
use gyrolens_core::media::frames::{DecoderPreference, FrameReader};
use gyrolens_core::source::FileSource;
use gyrolens_core::verify::pipeline::{VerifySettings, verify_clip};
use gyrolens_testkit::run::{real_clip, workspace_root};

fn verify_seconds(path: &Path, profile: &str, from_frame: usize) -> (f64, usize) {
    let mut clip = Clip::open(path, &mut |_| ()).expect("the recording opens");
    let lens = workspace_root()
        .join("../shared/corpus/lens_profiles/GoPro")
        .join(profile);
    let lens = read_profile_file(&lens, "profile", Reading::Gyroflow).expect("the profile reads");
    apply_profile(&mut clip, &lens);
    let codec = clip.video.as_ref().expect("video").codec.clone();
    let settings = VerifySettings {
        frames: from_frame..clip.frames.len(),
        range_ms: 100.0,
        ..VerifySettings::default()
    };
    let start = Instant::now();
    let mut video = FrameReader::open_file(path, &codec, DecoderPreference::Auto).expect("video");
    let report = verify_clip(
        &clip,
        &mut |n| {
            video
                .clip_frame(&clip, clip.video_frame(n).unwrap_or(n))
                .map(|rgba| GrayImage::from_rgba(&rgba))
                .map_err(|e| e.to_string())
        },
        &settings,
        &mut |_, _| (),
    )
    .expect("it verifies");
    (start.elapsed().as_secs_f64(), report.pairs)
}

fn main() {
    let recordings = [
        (
            "gopro_karma.mp4",
            "GoPro_HERO5 Black__Medium_2.7k_16by9_2704x1520-23.98fps.json",
            330,
        ),
        (
            "gopro_max-heromode.mp4",
            "GoPro_Max_Wide_HS EIS_1080p_16by9_1920x1080-50.00fps.json",
            0,
        ),
    ];
    for (name, profile, from_frame) in recordings {
        let Some(path) = real_clip(name) else {
            println!("notice: {name} is absent from ../shared/corpus/real; skipped");
            continue;
        };
        let (read, _) = common::time(5, || Clip::open(&path, &mut |_| ()).expect("it opens"));
        let clip = Clip::open(&path, &mut |_| ()).expect("the recording opens");
        let source = FileSource::open(&path).expect("the file reads");
        let (converted, _) = common::time(5, || {
            let mut out = Vec::new();
            convert(&source, &clip, &mut out).expect("it converts");
            out
        });
        let (verify, pairs) = verify_seconds(&path, profile, from_frame);
        println!(
            "{name}: read (GPMF through telemetry-parser) {:.1} ms; convert {:.1} ms; verify {pairs} frame pairs {:.2} s ({:.1} ms a pair)",
            read * 1e3,
            converted * 1e3,
            verify,
            verify / pairs.max(1) as f64 * 1e3
        );
    }
}
