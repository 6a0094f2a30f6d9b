//! `gyrolens verify` on the bundled demo clip (rendered with OIS and IBIS, no
//! planted fault): no time offset beyond its σ, the declared IMU axes confirmed,
//! its JSON, and the usage errors.

mod common;

use common::{demo_clip, run};
#[test]
fn the_demo_clip_verifies_clean() {
    let clip = demo_clip();
    let r = run(&["verify", clip.to_str().unwrap(), "--format", "json"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(v["frames"], serde_json::json!([1, 90]));
    let offset = &v["offset"];
    let (ms, sigma) = (
        offset["offset_ms"].as_f64().unwrap(),
        offset["sigma_ms"].as_f64().unwrap(),
    );
    assert!(offset["observable"].as_bool().unwrap(), "{offset}");
    assert!(ms.abs() < 0.3 && ms.abs() < 4.0 * sigma + 0.05, "{offset}");
    let axes = &v["imu_orientation"];
    assert_eq!(axes["best"], "XYZ", "{axes}");
    assert_eq!(axes["confident"], true, "{axes}");
    assert_eq!(axes["ranked"].as_array().unwrap().len(), 48);

    let text = run(&["verify", clip.to_str().unwrap(), "--from", "1", "--to", "2"]);
    assert_eq!(text.code, Some(0), "{}", text.stderr);
    assert!(
        text.stdout.starts_with("verify demo.mp4: frames 31–61"),
        "{}",
        text.stdout
    );
    assert!(
        text.stdout.contains("IMU axes: XYZ fits best, as declared"),
        "{}",
        text.stdout
    );
}

#[test]
fn a_range_without_two_frames_is_a_usage_error() {
    let clip = demo_clip();
    for args in [
        ["--from", "2.5", "--to", "1"],
        ["--from", "-1", "--to", "2"],
    ] {
        let r = run(&[&["verify", clip.to_str().unwrap()][..], &args[..]].concat());
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.stderr);
    }
    let r = run(&["verify", clip.to_str().unwrap(), "--from", "9"]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(r.stderr.contains("fewer than two frames"), "{}", r.stderr);
}

#[test]
fn a_readout_longer_than_the_frame_period_is_flagged() {
    let dir = std::env::temp_dir().join(format!("gyrolens-verify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let clip = dir.join("long_readout.mp4");
    let rendered = run(&[
        "render",
        "--preset",
        "handheld",
        "--size",
        "320x240",
        "--seconds",
        "0.4",
        "--fault",
        "readout_us=40000",
        "-o",
        clip.to_str().unwrap(),
    ]);
    assert_eq!(rendered.code, Some(0), "{}", rendered.stderr);
    let r = run(&["verify", clip.to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stdout.contains(
            "the declared 40.000 ms is longer than the frame period (33.333 ms): impossible"
        ),
        "{}",
        r.stdout
    );
}

/// The codes of the findings of a `check --format json` report, with their severities.
fn optical_findings(report: &str) -> Vec<(String, String)> {
    let v: serde_json::Value = serde_json::from_str(report).unwrap();
    v["findings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f["code"].as_str().unwrap().to_owned(),
                f["severity"].as_str().unwrap().to_owned(),
            )
        })
        .filter(|(code, _)| code.starts_with("OPTICAL_"))
        .collect()
}

#[test]
fn check_optical_finds_nothing_above_info_on_the_demo() {
    let clip = demo_clip();
    let r = run(&[
        "check",
        "--optical",
        clip.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let findings = optical_findings(&r.stdout);
    assert!(
        findings.iter().any(|(c, _)| c == "OPTICAL_SUMMARY"),
        "{findings:?}"
    );
    assert!(
        findings.iter().all(|(_, s)| s == "info"),
        "{findings:?}\n{}",
        r.stdout
    );
}

/// Renders a short hand-held clip (OIS and IBIS on) with `faults` planted
/// into `dir` and runs `check --optical --format json` on it.
fn check_optical_with(dir: &std::path::Path, name: &str, faults: &[&str]) -> (Option<i32>, String) {
    let clip = dir.join(name);
    let mut args = vec![
        "render",
        "--preset",
        "handheld",
        "--size",
        "320x240",
        "--seconds",
        "0.5",
        "-o",
        clip.to_str().unwrap(),
    ];
    for fault in faults {
        args.extend(["--fault", fault]);
    }
    let rendered = run(&args);
    assert_eq!(rendered.code, Some(0), "{}", rendered.stderr);
    let r = run(&[
        "check",
        "--optical",
        clip.to_str().unwrap(),
        "--format",
        "json",
    ]);
    (r.code, r.stdout)
}

#[test]
fn check_optical_reports_planted_faults_as_findings() {
    let dir = std::env::temp_dir().join(format!("gyrolens-optical-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (name, faults, expected) in [
        (
            "late_and_remapped.mp4",
            &["gyro_offset_ms=4", "imu_axes=yXz"][..],
            &[
                ("OPTICAL_TIME_OFFSET", "warning"),
                ("OPTICAL_IMU_ORIENTATION", "error"),
            ][..],
        ),
        (
            "ois_reversed.mp4",
            &["ois_sign"][..],
            &[("OPTICAL_OIS_SIGN", "error")][..],
        ),
        // Faults that mislead each other: under the swapped gyro the OIS
        // gains fit to nothing, and the reversed record makes a wrong mapping
        // look confident unless the sign-reversed readings are tried.
        (
            "remapped_ois_reversed.mp4",
            &["imu_axes=yXZ", "ois_sign"][..],
            &[
                ("OPTICAL_IMU_ORIENTATION", "error"),
                ("OPTICAL_OIS_SIGN", "error"),
            ][..],
        ),
    ] {
        let (code, report) = check_optical_with(&dir, name, faults);
        // Errors found: exit 1.
        assert_eq!(code, Some(1), "{name}: {report}");
        let findings = optical_findings(&report);
        for (code, severity) in expected {
            assert!(
                findings.iter().any(|(c, s)| c == code && s == severity),
                "{name}: {code} missing: {findings:?}\n{report}"
            );
        }
        let unexpected: Vec<_> = findings
            .iter()
            .filter(|(c, s)| s != "info" && !expected.iter().any(|(e, _)| e == c))
            .collect();
        assert!(unexpected.is_empty(), "{name}: {unexpected:?}\n{report}");
        if name == "late_and_remapped.mp4" {
            assert!(
                report.contains("the IMU axes look like yXz, not XYZ as declared"),
                "{report}"
            );
        }
        if name == "remapped_ois_reversed.mp4" {
            assert!(
                report.contains("the IMU axes look like yXZ, not XYZ as declared"),
                "{report}"
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn frames_decoded_at_half_width_verify_as_the_full_ones() {
    let dir = std::env::temp_dir().join(format!("gyrolens-verify-half-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let clip = dir.join("late.mp4");
    let rendered = run(&[
        "render",
        "--size",
        "640x360",
        "--seconds",
        "1",
        "--crf",
        "1",
        "--fault",
        "gyro_offset_ms=3",
        "-o",
        clip.to_str().unwrap(),
    ]);
    assert_eq!(rendered.code, Some(0), "{}", rendered.stderr);
    let offset = |args: &[&str]| {
        let r = run(&[
            &["verify", clip.to_str().unwrap(), "--format", "json"][..],
            args,
        ]
        .concat());
        assert_eq!(r.code, Some(0), "{}", r.stderr);
        let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
        (
            v["offset"]["offset_ms"].as_f64().unwrap(),
            v["offset"]["sigma_ms"].as_f64().unwrap(),
        )
    };
    let (full, half) = (offset(&[]), offset(&["--decode-width", "320"]));
    for (ms, sigma) in [full, half] {
        assert!((ms - 3.0).abs() < 4.0 * sigma + 0.3, "{ms} ± {sigma}");
    }
    // Half the pixels, about twice the σ.
    assert!(half.1 > full.1, "{full:?} {half:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
