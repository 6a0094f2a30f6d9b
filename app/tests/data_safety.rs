//! No command that writes replaces one of its inputs (compared by file
//! identity, so a hard link is caught), a refused or failed write leaves
//! what was at the output before, and an export of a clip with a sample that
//! does not decode keeps every other row on its own video frame and says
//! what it skipped.

mod common;

use common::{demo_clip, run, workspace_root};
use std::path::{Path, PathBuf};

use gyrolens_core::clip::Clip;
use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
use gyrolens_core::synth::{SynthConfig, synthesize};

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("gyrolens-safety-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A copy of `from` in the test folder, and a hard link to it.
fn copy_and_link(from: &Path, name: &str) -> (PathBuf, PathBuf) {
    let (copy, link) = (dir().join(name), dir().join(format!("link-{name}")));
    let _ = std::fs::remove_file(&link);
    std::fs::copy(from, &copy).unwrap();
    std::fs::hard_link(&copy, &link).unwrap();
    (copy, link)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn no_command_overwrites_its_input_even_through_a_hard_link() {
    let (clip, clip_link) = copy_and_link(&demo_clip(), "clip.mp4");
    let (lens, lens_link) =
        copy_and_link(&workspace_root().join("assets/demo_lens.json"), "lens.json");
    let jsonl = dir().join("t.jsonl");
    std::fs::write(
        &jsonl,
        run(&["export", s(&clip), "--format", "jsonl"]).stdout,
    )
    .unwrap();
    let (jsonl2, jsonl_link) = copy_and_link(&jsonl, "t2.jsonl");
    let png = workspace_root().join("testkit/fixtures/undistort");
    let still = std::fs::read_dir(&png)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "png"))
        .expect("a PNG fixture");
    let (picture, picture_link) = copy_and_link(&still, "picture.png");
    let before: Vec<Vec<u8>> = [&clip, &lens, &jsonl2, &picture]
        .iter()
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    let cases: Vec<Vec<&str>> = vec![
        vec!["export", s(&clip), "--format", "jsonl", "-o", s(&clip)],
        vec!["export", s(&clip), "--format", "csv", "-o", s(&clip_link)],
        vec![
            "inject",
            "--video",
            s(&clip),
            "--telemetry",
            s(&jsonl),
            "-o",
            s(&clip_link),
        ],
        vec![
            "inject",
            "--video",
            s(&clip),
            "--telemetry",
            s(&jsonl2),
            "-o",
            s(&jsonl_link),
        ],
        vec!["lens", "export", s(&lens), "-o", s(&lens_link)],
        vec!["lens", "diff", s(&lens), s(&clip), "--png", s(&lens_link)],
        vec![
            "undistort",
            "--lens",
            s(&lens),
            s(&picture),
            "-o",
            s(&picture_link),
        ],
        vec![
            "undistort",
            "--lens",
            s(&lens),
            s(&picture),
            "-o",
            s(&lens_link),
        ],
        vec!["stabilize", s(&clip), "-o", s(&clip_link)],
        vec!["undistort", "--clip", s(&clip), "-o", s(&clip_link)],
        vec!["screenshot", s(&clip), "-o", s(&clip_link)],
    ];
    for args in &cases {
        let r = run(args);
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.stderr);
        assert!(
            r.stderr.contains("refusing to overwrite"),
            "{args:?}: {}",
            r.stderr
        );
    }
    let after: Vec<Vec<u8>> = [&clip, &lens, &jsonl2, &picture]
        .iter()
        .map(|p| std::fs::read(p).unwrap())
        .collect();
    assert!(before == after, "an input changed");
}

#[test]
fn a_failed_write_leaves_the_previous_output_and_no_partial_file() {
    let out = dir().join("previous.mp4");
    std::fs::write(&out, b"what was here before").unwrap();
    let bad = dir().join("bad.jsonl");
    std::fs::write(&bad, "{\"magicString\": 5}\n").unwrap();
    let clip = demo_clip();
    let r = run(&[
        "inject",
        "--video",
        s(&clip),
        "--telemetry",
        s(&bad),
        "-o",
        s(&out),
    ]);
    assert_ne!(r.code, Some(0), "{}", r.stderr);
    // A frame-count mismatch is refused after the telemetry is read.
    let short = dir().join("short.jsonl");
    let jsonl = run(&["export", s(&clip), "--format", "jsonl"]).stdout;
    std::fs::write(&short, jsonl.lines().take(3).collect::<Vec<_>>().join("\n")).unwrap();
    let r = run(&[
        "inject",
        "--video",
        s(&clip),
        "--telemetry",
        s(&short),
        "-o",
        s(&out),
    ]);
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    assert_eq!(std::fs::read(&out).unwrap(), b"what was here before");
    let leftovers: Vec<String> = std::fs::read_dir(dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".part"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // A written export replaces it whole.
    let r = run(&[
        "export",
        s(&clip),
        "--format",
        "csv",
        "--stream",
        "frames",
        "-o",
        s(&out),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .starts_with("frame,frame_number,")
    );
}

#[test]
fn an_undecodable_sample_is_skipped_and_said_and_shifts_no_frame() {
    let messages = synthesize(&SynthConfig {
        frames: 8,
        ..SynthConfig::default()
    });
    let mut file = telemetry_only_mp4(&messages, &SampleTiming::constant_rate(30.0, 8)).unwrap();
    let good = Clip::read("good.mp4", &file, &mut |_| {}).unwrap();
    let bad = &good.samples[4];
    file[bad.offset as usize..(bad.offset + u64::from(bad.size)) as usize].fill(0xff);
    let path = dir().join("one_bad_sample.mp4");
    std::fs::write(&path, &file).unwrap();
    let csv = run(&["export", s(&path), "--format", "csv", "--stream", "frames"]);
    assert_eq!(csv.code, Some(0), "{}", csv.stderr);
    assert!(
        csv.stderr.contains(&format!(
            "skipped 1 telemetry sample that does not decode (the other rows keep their video frame numbers): sample 5 (video frame 5) at byte {}",
            bad.offset
        )),
        "{}",
        csv.stderr
    );
    let frames: Vec<&str> = csv
        .stdout
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(frames, ["1", "2", "3", "4", "6", "7", "8"]);
    let jsonl = run(&["export", s(&path), "--format", "jsonl"]);
    assert!(
        jsonl.stderr.contains("JSONL has no line for them"),
        "{}",
        jsonl.stderr
    );
    assert_eq!(jsonl.stdout.lines().count(), 7);
}
