//! `gyrolens verify` on the bundled demo clip (rendered with OIS and IBIS, no
//! planted fault): no time offset beyond its σ, the declared IMU axes confirmed,
//! its JSON, and the usage errors.

use gyrolens_tests::bin::{demo_clip, run};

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
