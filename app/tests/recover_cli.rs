//! A recording cut short, as the command line meets it: `info`, `check` and
//! `export` read it by recovery and say so, and `gyrolens recover` writes a
//! movie that checks clean and plays the video as the original did.

mod common;

use common::{demo_clip, run};
use std::path::PathBuf;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("gyrolens-recover-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The demo with its `moov` (written last) gone, as when a camera loses power.
fn cut_demo() -> PathBuf {
    let file = std::fs::read(demo_clip()).unwrap();
    let moov = gyrolens_core::container::BoxTree::read(&&file[..])
        .top(b"moov")
        .unwrap()
        .offset as usize;
    let path = dir().join("cut.mp4");
    std::fs::write(&path, &file[..moov]).unwrap();
    path
}

#[test]
fn a_cut_recording_is_read_by_recovery_and_says_so() {
    let cut = cut_demo();
    let cut = cut.to_str().unwrap();
    let info = run(&["info", cut]);
    assert_eq!(info.code, Some(0), "{}", info.stderr);
    assert!(
        info.stdout
            .contains("Recovered   recovered by scanning the data for telemetry messages, because there is no moov box"),
        "{}",
        info.stdout
    );
    assert!(info.stdout.contains("90 intact samples"), "{}", info.stdout);
    let check = run(&["check", cut]);
    assert_eq!(check.code, Some(1), "{}", check.stderr);
    assert!(check.stdout.contains("error RECOVERED_WITHOUT_INDEX"));
    let export = run(&["export", cut, "--format", "csv"]);
    assert_eq!(export.code, Some(0), "{}", export.stderr);
    let original = run(&["export", demo_clip().to_str().unwrap(), "--format", "csv"]);
    assert_eq!(export.stdout, original.stdout);
}

#[test]
fn recover_writes_a_movie_that_checks_clean() {
    let cut = cut_demo();
    let out = dir().join("recovered.mp4");
    let _ = std::fs::remove_file(&out);
    let demo = demo_clip();
    let args = [
        "recover",
        cut.to_str().unwrap(),
        "--reference",
        demo.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    let recover = run(&args);
    assert_eq!(recover.code, Some(0), "{}", recover.stderr);
    assert!(
        recover
            .stderr
            .contains("90 telemetry samples and 90 video frames (3 keyframes)"),
        "{}",
        recover.stderr
    );
    let check = run(&["check", out.to_str().unwrap()]);
    assert_eq!(check.code, Some(0), "{}", check.stdout);
    // Without a reference, the telemetry alone, and a word on the video.
    let telemetry_only = dir().join("telemetry.mp4");
    let alone = run(&[
        "recover",
        cut.to_str().unwrap(),
        "-o",
        telemetry_only.to_str().unwrap(),
    ]);
    assert_eq!(alone.code, Some(0), "{}", alone.stderr);
    assert!(alone.stderr.contains("no video (give --reference GOOD.mp4"));
    // Nothing to recover from a file without telemetry.
    let empty = dir().join("zeros.mp4");
    std::fs::write(&empty, vec![0u8; 4096]).unwrap();
    let refused = run(&[
        "recover",
        empty.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(refused.code, Some(1), "{}", refused.stderr);
    assert!(refused.stderr.contains("no intact telemetry message"));
}
