//! `gyrolens fix` end to end: a rendered clip with a late gyro and a reversed
//! OIS verified, fixed from its JSON report, verified again clean, its video
//! bytes identical; the sync points; and the usage errors.

mod common;

use common::run;
use gyrolens_core::clip::Clip;
use gyrolens_core::source::{ByteSource, FileSource};

/// The bytes of every video sample of the clip at `path`, in order.
fn video_bytes(path: &std::path::Path) -> Vec<u8> {
    let clip = Clip::open(path, &mut |_| {}).unwrap();
    let source = FileSource::open(path).unwrap();
    let track = clip
        .movie
        .tracks
        .iter()
        .find(|t| &t.handler_type.0 == b"vide")
        .unwrap();
    track
        .samples
        .iter()
        .flat_map(|s| source.read_range(s.offset, u64::from(s.size)).unwrap())
        .collect()
}

#[test]
fn a_report_fixes_its_clip_and_the_fixed_clip_verifies_clean() {
    let dir = std::env::temp_dir().join(format!("gyrolens-fix-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let clip = dir.join("late.mp4");
    let (report, fixed) = (dir.join("late.json"), dir.join("late.fixed.mp4"));
    let rendered = run(&[
        "render",
        "--size",
        "320x240",
        "--seconds",
        "1.5",
        "--crf",
        "1",
        "--fault",
        "gyro_offset_ms=4",
        "--fault",
        "ois_sign",
        "-o",
        clip.to_str().unwrap(),
    ]);
    assert_eq!(rendered.code, Some(0), "{}", rendered.stderr);
    let points = dir.join("late.csv");
    let verified = run(&[
        "verify",
        clip.to_str().unwrap(),
        "--format",
        "json",
        "--sync-points",
        points.to_str().unwrap(),
    ]);
    assert_eq!(verified.code, Some(0), "{}", verified.stderr);
    std::fs::write(&report, &verified.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(&verified.stdout).unwrap();
    let c = &v["corrections"];
    let offset = c["clock"]["pieces"][0]["offset_ms"].as_f64().unwrap();
    let sigma = v["offset"]["sigma_ms"].as_f64().unwrap();
    assert_eq!(offset, v["offset"]["offset_ms"].as_f64().unwrap(), "{c}");
    assert!((offset - 4.0).abs() < 4.0 * sigma, "{c}: σ {sigma}");
    assert_eq!(c["ois"]["scale"], -1.0, "{c}");
    // The sync points: a header and a row per window, Gyroflow's sign the opposite.
    let csv = std::fs::read_to_string(&points).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert!(
        rows[0].starts_with("time_s,offset_ms,sigma_ms,gyroflow_offset_ms"),
        "{csv}"
    );
    assert_eq!(
        rows.len(),
        1 + v["windows"].as_array().unwrap().len(),
        "{csv}"
    );
    let first: Vec<f64> = rows[1]
        .split(',')
        .take(4)
        .map(|x| x.parse().unwrap())
        .collect();
    assert!(
        (first[1] + first[3]).abs() < 1e-9 && (first[1] - 4.0).abs() < 1.0,
        "{csv}"
    );

    let fix = run(&[
        "fix",
        clip.to_str().unwrap(),
        "--from-verify",
        report.to_str().unwrap(),
        "-o",
        fixed.to_str().unwrap(),
    ]);
    assert_eq!(fix.code, Some(0), "{}", fix.stderr);
    assert!(fix.stdout.contains("samples restamped"), "{}", fix.stdout);
    assert!(fix.stdout.contains("frame.ois[]"), "{}", fix.stdout);
    assert_eq!(video_bytes(&clip), video_bytes(&fixed));
    let again = run(&[
        "check",
        "--optical",
        "--format",
        "json",
        fixed.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_str(&again.stdout).unwrap();
    let raised: Vec<&str> = v["findings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["severity"] != "info")
        .map(|f| f["code"].as_str().unwrap())
        .collect();
    assert!(raised.is_empty(), "{raised:?}");

    // Never over an input; nothing to do is said.
    let over = run(&[
        "fix",
        clip.to_str().unwrap(),
        "--offset-ms",
        "1",
        "-o",
        clip.to_str().unwrap(),
    ]);
    assert_eq!(over.code, Some(2), "{}", over.stderr);
    let nothing = run(&["fix", clip.to_str().unwrap(), "-o", fixed.to_str().unwrap()]);
    assert_eq!(nothing.code, Some(2), "{}", nothing.stderr);
    assert!(
        nothing.stderr.contains("nothing to correct"),
        "{}",
        nothing.stderr
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_correction_is_a_usage_error_naming_it() {
    let clip = common::demo_clip();
    let out = std::env::temp_dir().join(format!("gyrolens-fix-bad-{}.mp4", std::process::id()));
    let clip = clip.to_str().unwrap();
    let out_s = out.to_str().unwrap();
    for (args, says) in [
        (vec!["--gyro-bias", "1,2"], "three numbers"),
        (vec!["--imu-orientation", "XXZ"], "imu_orientation"),
        (vec!["--readout-direction", "Up"], "readout_direction"),
        (vec!["--readout-us=-5"], "readout_us"),
        (
            vec!["--from-verify", clip],
            "is not a `gyrolens verify --format json` report",
        ),
    ] {
        let r = run(&[&["fix", clip, "-o", out_s][..], &args[..]].concat());
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(says), "{args:?}: {}", r.stderr);
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // The flags alone work on the demo: the gyro 1 ms earlier, the header's axes set.
    let r = run(&[
        "fix",
        clip,
        "-o",
        out_s,
        "--offset-ms",
        "1",
        "--imu-orientation",
        "yXZ",
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stdout.contains("imu_orientation: XYZ → yXZ"),
        "{}",
        r.stdout
    );
    let fixed = Clip::open(&out, &mut |_| {}).unwrap();
    let orientation = fixed
        .header()
        .and_then(|h| h.camera.as_ref())
        .and_then(|c| c.imu_orientation.clone());
    assert_eq!(orientation.as_deref(), Some("yXZ"));
    std::fs::remove_file(&out).unwrap();
}
