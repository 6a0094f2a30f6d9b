//! Verification on the two real GoPro recordings of `../shared/corpus/real/`
//! (GPMF telemetry, imported through telemetry-parser), against facts
//! measured outside gyrolens (the corpus README and an independent phase
//! correlation of the frames). Skipped, with a notice, when they are absent.

use std::path::{Path, PathBuf};

use gyrolens_core::clip::Clip;
use gyrolens_core::lens::apply::apply_profile;
use gyrolens_core::lens::gyroflow::Reading;
use gyrolens_core::lens::source::read_profile_file;
use gyrolens_core::media::frames::{DecoderPreference, FrameReader};
use gyrolens_core::verify::findings::findings;
use gyrolens_core::verify::pipeline::{VerifyReport, VerifySettings, verify_clip};
use gyrolens_testkit::run::{real_clip, workspace_root};

/// The recording `name` and the lens profile `profile` (a file of the shared
/// profile corpus), or a printed notice and `None`.
fn recording(name: &str, profile: &str) -> Option<(PathBuf, PathBuf)> {
    let clip = real_clip(name);
    let lens = workspace_root()
        .join("../shared/corpus/lens_profiles/GoPro")
        .join(profile);
    match clip {
        Some(clip) if lens.is_file() => Some((clip, lens)),
        _ => {
            println!("notice: {name} or {profile} is absent from ../shared/corpus; skipped");
            None
        }
    }
}

/// `path` opened, read through the profile at `lens`.
fn open(path: &Path, lens: &Path) -> Clip {
    let mut clip = Clip::open(path, &mut |_| ()).expect("the recording opens");
    let lens = read_profile_file(lens, "profile", Reading::Gyroflow).expect("the profile reads");
    apply_profile(&mut clip, &lens);
    clip
}

/// The frames from `from_s` on (s since the first frame).
fn from_second(clip: &Clip, from_s: f64) -> std::ops::Range<usize> {
    let start = |n: usize| clip.frame(n).map_or(f64::NAN, |f| f.start_timestamp_us);
    let origin = start(0);
    let first = (0..clip.frames.len())
        .find(|&n| (start(n) - origin) * 1e-6 >= from_s)
        .unwrap_or(0);
    first..clip.frames.len()
}

/// `clip` (read from `path`) verified over `frames`, searching ±`range_ms`.
fn verify(path: &Path, clip: &Clip, frames: std::ops::Range<usize>, range_ms: f64) -> VerifyReport {
    let codec = clip.video.as_ref().expect("a video track").codec.clone();
    let mut video =
        FrameReader::open_file(path, &codec, DecoderPreference::Auto).expect("the video opens");
    let settings = VerifySettings {
        frames,
        range_ms,
        ..VerifySettings::default()
    };
    verify_clip(
        clip,
        &mut |n| {
            video
                .clip_frame(clip, clip.video_frame(n).unwrap_or(n))
                .map(|rgba| gyrolens_core::images::gray::GrayImage::from_rgba(&rgba))
                .map_err(|e| e.to_string())
        },
        &settings,
        &mut |_, _| (),
    )
    .expect("the recording verifies")
}

#[test]
fn the_max_in_camera_stabilized_picture_claims_no_offset() {
    let Some((path, lens)) = recording(
        "gopro_max-heromode.mp4",
        "GoPro_Max_Wide_HS EIS_1080p_16by9_1920x1080-50.00fps.json",
    ) else {
        return;
    };
    let clip = open(&path, &lens);
    let report = verify(&path, &clip, 0..clip.frames.len(), 50.0);
    assert!(!report.picture_follows_gyro);
    let scale = report.gyro_scale.as_ref().expect("a scale fit");
    // The README: the image moves 0.01× what the gyro predicts.
    assert!(scale.scale.abs() < 0.1, "{scale:?}");
    assert!(report.offset.as_ref().is_some_and(|o| !o.observable));
    assert!(!report.ranking.confident);
    assert!(report.readout.as_ref().is_none_or(|r| !r.observable));
    assert!(report.windows.iter().all(|w| !w.observable));
    let codes: Vec<&str> = findings(&report).iter().map(|f| f.code).collect();
    assert!(
        codes.contains(&"OPTICAL_PICTURE_NOT_FOLLOWING_GYRO"),
        "{codes:?}"
    );
    for claim in [
        "OPTICAL_TIME_OFFSET",
        "OPTICAL_IMU_ORIENTATION",
        "OPTICAL_READOUT_TIME",
        "OPTICAL_READOUT_DIRECTION",
        "OPTICAL_CLOCK_DRIFT",
    ] {
        assert!(!codes.contains(&claim), "{claim} in {codes:?}");
    }
}

#[test]
fn the_karma_pan_fixes_the_offset_and_a_planted_shift_is_measured() {
    let Some((path, lens)) = recording(
        "gopro_karma.mp4",
        "GoPro_HERO5 Black__Medium_2.7k_16by9_2704x1520-23.98fps.json",
    ) else {
        return;
    };
    let clip = open(&path, &lens);
    let frames = from_second(&clip, 11.0);
    let report = verify(&path, &clip, frames.clone(), 100.0);
    assert!(report.picture_follows_gyro);
    let offset = report.offset.clone().expect("an offset fit");
    assert!(offset.observable, "{offset:?}");
    // The still part's bias, from the IMU alone: the gimbal holds pitch
    // and roll while the gyro reads about +0.8 and −0.9 °/s (README: ±0.9).
    let bias = report.sensor_bias.expect("the IMU's bias");
    assert!((bias.dps[1] - 0.8).abs() < 0.15, "{bias:?}");
    assert!((bias.dps[2] + 0.87).abs() < 0.15, "{bias:?}");
    // An independent phase correlation of the frames against the gyro, the
    // still part's bias removed, puts the minimum near −32 ms.
    assert!((offset.offset_ms + 32.0).abs() < 3.0, "{offset:?}");

    // The same clip with every IMU sample stamped 20 ms later.
    let mut shifted = clip.clone();
    for t in &mut shifted.streams.imu.time_us {
        *t += 20_000.0;
    }
    let again = verify(&path, &shifted, frames, 100.0);
    let moved = again.offset.expect("an offset fit");
    assert!(moved.observable, "{moved:?}");
    let change = moved.offset_ms - offset.offset_ms;
    let sigma = moved.sigma_ms.hypot(offset.sigma_ms);
    println!(
        "karma from 11 s: {:.3} ± {:.3} ms; 20 ms later: {:.3} ± {:.3} ms; moved {change:.3} ms",
        offset.offset_ms, offset.sigma_ms, moved.offset_ms, moved.sigma_ms
    );
    assert!(
        (change - 20.0).abs() <= 3.0 * sigma,
        "moved by {change:.3} ms, σ {sigma:.3}"
    );
}
