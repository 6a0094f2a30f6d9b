//! The checker's reports as users see them: the rule table document is current,
//! the CLI's exit codes and options work, and the text and JSON reports of two
//! broken files are pinned as snapshots.

mod common;

use common::{demo_clip, run, workspace_root};
use gyrolens_core::check::rules::markdown;
use gyrolens_core::synth::{SynthConfig, synthesize};
use gyrolens_testkit::mp4::{Layout, TrackSpec, movie};
use prost::Message as _;

#[test]
fn docs_rules_md_is_generated_from_the_rule_table() {
    let path = workspace_root().join("docs/rules.md");
    let expected = markdown();
    if std::env::var_os("UPDATE_RULES_DOC").is_some() {
        std::fs::write(&path, &expected).unwrap();
    }
    let actual = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        actual == expected,
        "docs/rules.md is stale: run `gyrolens check --rules --format markdown > docs/rules.md` (or this test with UPDATE_RULES_DOC=1)"
    );
}

fn write(name: &str, bytes: &[u8]) -> String {
    let dir = std::env::temp_dir().join(format!("gyrolens-reports-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path.display().to_string()
}

/// A container that loses its telemetry track: a size-0 box inside moov before the traks.
fn broken_container_file() -> Vec<u8> {
    let m = synthesize(&SynthConfig {
        frames: 3,
        ..SynthConfig::default()
    });
    let samples = m.iter().map(|x| x.encode_to_vec()).collect();
    let mut bad = vec![0, 0, 0, 0];
    bad.extend_from_slice(b"udta");
    movie(
        &[TrackSpec::telemetry(1, samples, 512, 15360)],
        &Layout {
            moov_extra_before_traks: bad,
            ..Layout::default()
        },
    )
}

fn stable(text: &str, path: &str) -> String {
    text.replace(path, "FILE")
        .replace(env!("CARGO_PKG_VERSION"), "VERSION")
}

#[test]
fn snapshot_of_a_firmware_bug_report() {
    let path = write(
        "firmware-bug.mp4",
        &gyrolens_testkit::examples::firmware_bug(),
    );
    let text = run(&["check", &path]);
    assert_eq!(text.code, Some(1), "{}", text.stderr);
    insta::assert_snapshot!("firmware_bug_text", stable(&text.stdout, &path));
    let json = run(&["check", &path, "--format", "json"]);
    assert_eq!(json.code, Some(1));
    let v: serde_json::Value = serde_json::from_str(&json.stdout).unwrap();
    assert_eq!(v["counts"]["error"], 4);
    insta::assert_snapshot!("firmware_bug_json", stable(&json.stdout, &path));
}

#[test]
fn snapshot_of_a_broken_container_report() {
    let path = write("broken-container.mp4", &broken_container_file());
    let text = run(&["check", &path]);
    assert_eq!(text.code, Some(1), "{}", text.stderr);
    insta::assert_snapshot!("broken_container_text", stable(&text.stdout, &path));
    let json = run(&["check", &path, "--format", "json"]);
    insta::assert_snapshot!("broken_container_json", stable(&json.stdout, &path));
}

#[test]
fn exit_codes_follow_errors_and_strict() {
    let demo = demo_clip().display().to_string();
    assert_eq!(run(&["check", &demo]).code, Some(0));
    assert_eq!(run(&["check", &demo, "--strict"]).code, Some(0));
    let path = write("warn-only.mp4", &{
        let mut m = synthesize(&SynthConfig {
            frames: 4,
            ..SynthConfig::default()
        });
        m[0].header
            .as_mut()
            .unwrap()
            .camera
            .as_mut()
            .unwrap()
            .camera_brand
            .clear();
        let samples = m.iter().map(|x| x.encode_to_vec()).collect();
        movie(
            &[
                TrackSpec::video(1, 4, 512, 15360),
                TrackSpec::telemetry(2, samples, 512, 15360),
            ],
            &Layout::default(),
        )
    });
    let plain = run(&["check", &path]);
    assert_eq!(plain.code, Some(0), "{}", plain.stdout);
    assert!(
        plain.stdout.contains("warning CAMERA_IDENTITY_EMPTY (1×)"),
        "{}",
        plain.stdout
    );
    assert_eq!(run(&["check", &path, "--strict"]).code, Some(1));
    assert_eq!(
        run(&[
            "check",
            &path,
            "--strict",
            "--ignore",
            "CAMERA_IDENTITY_EMPTY"
        ])
        .code,
        Some(0)
    );
    assert_eq!(
        run(&["check", &path, "--severity", "CAMERA_IDENTITY_EMPTY=error"]).code,
        Some(1)
    );
    let bad = run(&["check", &path, "--ignore", "NO_SUCH_RULE"]);
    assert_eq!(bad.code, Some(2));
    assert!(
        bad.stderr.contains("unknown rule code \"NO_SUCH_RULE\""),
        "{}",
        bad.stderr
    );
    assert_eq!(
        run(&["check", &path, "--severity", "CAMERA_IDENTITY_EMPTY=fatal"]).code,
        Some(2)
    );
    assert_eq!(run(&["check", "/nonexistent.mp4"]).code, Some(2));
}

#[test]
fn the_text_report_is_not_coloured_when_piped() {
    let path = write(
        "firmware-bug-2.mp4",
        &gyrolens_testkit::examples::firmware_bug(),
    );
    let r = run(&["check", &path]);
    assert!(!r.stdout.contains('\x1b'));
}

#[test]
fn rules_table_lists_every_code() {
    let text = run(&["check", "--rules"]);
    assert_eq!(text.code, Some(0));
    for r in gyrolens_core::check::RULES {
        assert!(text.stdout.contains(r.code), "{}", r.code);
    }
    let json = run(&["check", "--rules", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_str(&json.stdout).unwrap();
    assert_eq!(
        v.as_array().unwrap().len(),
        gyrolens_core::check::RULES.len()
    );
}
