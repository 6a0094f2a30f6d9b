//! `gyrolens calibrate` on a rendered recording of a chessboard (the camera
//! swinging ±20° before a 9×6 board, lossless H.264, noise σ 2): the profile it
//! writes projects as the rendering's lens does wherever the corners were
//! seen, says what Gyroflow needs, and the usage errors name what is wrong.

mod common;

use common::{run, run_with_limit};
use std::path::{Path, PathBuf};

use gyrolens_core::lens::{Intrinsics, Lens, Model};
use gyrolens_core::profile::LensProfile;

fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("gyrolens-calibrate-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Renders a 2 s 640×360 clip of a 9×6 board of 30 mm squares 0.4 m away
/// (no texture, OIS, IBIS or rolling shutter, noise σ 2) moved by `preset`,
/// with `extra` arguments, to `clip`.
fn render_board(clip: &Path, preset: &str, extra: &[&str]) {
    let fixed = [
        "render",
        "--preset",
        preset,
        "--target",
        "chessboard:9x6:30mm:0.4",
        "--no-texture",
        "--no-ois",
        "--no-ibis",
        "--readout",
        "0",
        "--seconds",
        "2",
        "--noise",
        "2",
        "-o",
        clip.to_str().unwrap(),
    ];
    let r = run(&[&fixed[..], extra].concat());
    assert_eq!(r.code, Some(0), "{}", r.stderr);
}

/// Renders the recording into `dir` (lossless); returns the clip and its truth's JSON.
fn recording(dir: &Path) -> (PathBuf, serde_json::Value) {
    let (clip, truth) = (dir.join("board.mp4"), dir.join("board.truth.json"));
    render_board(
        &clip,
        "vibration:0.5:20",
        &["--crf", "0", "--truth", truth.to_str().unwrap()],
    );
    let truth = serde_json::from_str(&std::fs::read_to_string(truth).unwrap()).unwrap();
    (clip, truth)
}

/// The lens the truth file says the clip was rendered through.
fn truth_lens(truth: &serde_json::Value) -> Lens {
    let lens = &truth["lens"];
    let numbers = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let k = numbers(&lens["intrinsics"]);
    Lens {
        model: Model::from_parts(
            lens["model"].as_str().unwrap(),
            &numbers(&lens["coefficients"]),
        )
        .unwrap(),
        k: Intrinsics {
            fx: k[0],
            fy: k[1],
            cx: k[2],
            cy: k[3],
        },
        width: 640,
        height: 360,
        focal_length_mm: None,
    }
}

#[test]
fn a_recorded_board_gives_the_rendered_lens_where_its_corners_were_seen() {
    let dir = scratch("video");
    let (clip, truth) = recording(&dir);
    let (profile, report) = (dir.join("lens.json"), dir.join("report.json"));
    let r = run_with_limit(
        &[
            "calibrate",
            clip.to_str().unwrap(),
            "--board",
            "9x6",
            "--square",
            "30mm",
            "--model",
            "fisheye",
            "--model",
            "generic:5",
            "--camera-brand",
            "Test",
            "-o",
            profile.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ],
        std::time::Duration::from_secs(300),
    );
    assert_eq!(r.code, Some(0), "{}\n{}", r.stdout, r.stderr);
    let out = &r.stdout;
    assert!(
        out.starts_with("calibrate board.mp4: 60 pictures 640×360 at 30.000 fps"),
        "{out}"
    );
    assert!(out.contains("40 chosen by coverage and tilt"), "{out}");
    assert!(
        out.contains("GenericPolynomial (5 coefficients): rms"),
        "{out}"
    );
    assert!(
        out.contains("cross-validation (20 + 20 views fitted apart)"),
        "{out}"
    );

    let written = LensProfile::from_json(&std::fs::read_to_string(&profile).unwrap()).unwrap();
    assert_eq!(written.num_images, Some(40));
    assert_eq!(written.fps, Some(30.0));
    assert_eq!(written.asymmetrical, Some(false), "the truth is centred");
    assert_eq!(
        written.distortion_model,
        Some(Some("opencv_fisheye".into()))
    );
    // The brand given wins; the rest comes from the clip's telemetry header.
    assert_eq!(written.camera_brand.as_deref(), Some("Test"));
    assert_eq!(written.camera_model.as_deref(), Some("Synthetic camera"));
    assert_eq!(
        written.frame_readout_direction,
        Some(Some("TopToBottom".into()))
    );
    assert_eq!(
        written.name.as_deref(),
        Some("Test Synthetic camera Synthetic 2.8 mm fisheye 640x360")
    );
    let fitted = written.lens().unwrap();
    let truth = truth_lens(&truth);

    // Wherever the report's coverage saw corners, the written lens sends
    // the truth's directions to the truth's pixels.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let coverage = &report["coverage"];
    let (columns, rows) = (
        coverage["grid"]["columns"].as_u64().unwrap() as usize,
        coverage["grid"]["rows"].as_u64().unwrap() as usize,
    );
    let mut worst = 0.0f64;
    let mut seen = 0;
    for (cell, n) in coverage["values"].as_array().unwrap().iter().enumerate() {
        if n.as_f64().unwrap_or(0.0) < 3.0 {
            continue;
        }
        seen += 1;
        let px = [
            ((cell % columns) as f64 + 0.5) * 640.0 / columns as f64,
            ((cell / columns) as f64 + 0.5) * 360.0 / rows as f64,
        ];
        let q = fitted.project_px(truth.unproject_px(px).unwrap()).unwrap();
        worst = worst.max((q[0] - px[0]).hypot(q[1] - px[1]));
    }
    eprintln!("fitted vs truth: worst {worst:.4} px over {seen} cells");
    assert!(seen > 40, "{seen} cells saw corners");
    assert!(worst < 0.05, "the fit misses the truth by {worst} px");
    // Each view, its corners and their residuals are in the report.
    assert_eq!(report["views"].as_array().unwrap().len(), 40);
    assert!(report["fits"][0]["result"]["Ok"]["calibration"]["residuals"][0]["error"].is_array());
}

/// How many of the pictures a report searched had a usable board, and how many it searched.
fn usable(report: &Path) -> (usize, usize) {
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap();
    let searched = report["searched"].as_array().unwrap();
    let found = searched
        .iter()
        .filter(|s| s["outcome"].get("Found").is_some())
        .count();
    (found, searched.len())
}

#[test]
fn the_sharpest_frame_of_each_run_is_searched() {
    // A fast shake (7 Hz, ±1°) and a whole frame's exposure: the board is
    // smeared except near the shake's turning points, twice a period.
    let dir = scratch("blur");
    let clip = dir.join("shaken.mp4");
    render_board(
        &clip,
        "vibration:7:1",
        &["--exposure", "33000", "--exposure-samples", "8"],
    );
    let mut fractions = Vec::new();
    for searched in ["60", "15"] {
        let report = dir.join(format!("report{searched}.json"));
        let r = run(&[
            "calibrate",
            clip.to_str().unwrap(),
            "--board",
            "9x6",
            "--square",
            "30mm",
            "--searched",
            searched,
            "--report",
            report.to_str().unwrap(),
        ]);
        assert!(r.stdout.contains("blurred"), "{}\n{}", r.stdout, r.stderr);
        let (found, of) = usable(&report);
        assert_eq!(of.to_string(), searched);
        fractions.push(found as f64 / of as f64);
    }
    eprintln!(
        "usable: {:.2} of every frame, {:.2} of the sharpest of 4",
        fractions[0], fractions[1]
    );
    assert!(
        fractions[1] > 1.5 * fractions[0],
        "the sharpest of each run is usable as often as any frame: {fractions:?}"
    );
}

#[test]
fn a_rolling_shutter_is_fitted_and_written_unless_turned_off() {
    // 1 s of the board swung before a camera reading its rows over 20 ms.
    let dir = scratch("rolling");
    let clip = dir.join("rolling.mp4");
    let r = run(&[
        "render",
        "--preset",
        "vibration:0.5:20",
        "--target",
        "chessboard:9x6:30mm:0.4",
        "--no-texture",
        "--no-ois",
        "--no-ibis",
        "--readout",
        "20000",
        "--seconds",
        "1",
        "--noise",
        "2",
        "--crf",
        "0",
        "-o",
        clip.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let calibrate = |mode: &str, profile: &Path| {
        let r = run_with_limit(
            &[
                "calibrate",
                clip.to_str().unwrap(),
                "--board",
                "9x6",
                "--square",
                "30mm",
                "--rolling-shutter",
                mode,
                "-o",
                profile.to_str().unwrap(),
            ],
            std::time::Duration::from_secs(300),
        );
        assert_eq!(r.code, Some(0), "{}\n{}", r.stdout, r.stderr);
        let written = LensProfile::from_json(&std::fs::read_to_string(profile).unwrap()).unwrap();
        (r.stdout, written)
    };
    let (out, fitted) = calibrate("auto", &dir.join("auto.json"));
    assert!(out.contains("runs of consecutive frames"), "{out}");
    assert!(out.contains("  rolling shutter: readout "), "{out}");
    assert!(out.contains(" ms as measured)"), "{out}");
    let measured = fitted.frame_readout_time.flatten().unwrap();
    assert!((measured - 20.0).abs() < 0.2, "{measured} ms");

    // Off: every line read at once, the readout the header's.
    let (out, still) = calibrate("off", &dir.join("off.json"));
    assert!(!out.contains("rolling shutter"), "{out}");
    assert!(
        out.contains("readout 20.000 ms from the clip's header"),
        "{out}"
    );
    assert_eq!(still.frame_readout_time, Some(Some(20.0)));
    // Fitted as if still, the lens is far off the rendering's (fx 289.03).
    let (a, b) = (fitted.lens().unwrap(), still.lens().unwrap());
    eprintln!(
        "fx {:.3} fitted with the rolling shutter, {:.3} without",
        a.k.fx, b.k.fx
    );
    assert!((a.k.fx - 289.03).abs() < 0.2, "fx {}", a.k.fx);
    assert!((b.k.fx - 289.03).abs() > 10.0, "fx {}", b.k.fx);
}

#[test]
fn usage_errors_say_what_is_wrong() {
    let dir = scratch("usage");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let cases: [(&[&str], &str); 4] = [
        (&["--board", "9", "--square", "25mm"], "9"),
        (
            &["--board", "9x6", "--square", "25mm", "--model", "poly"],
            "unknown model \"poly\"",
        ),
        (&["--board", "9x6", "--square", "0mm"], "0mm"),
        (
            &["--board", "9x6", "--square", "25mm"],
            "holds no PNG or JPEG stills",
        ),
    ];
    for (args, says) in cases {
        let r = run(&[&["calibrate", empty.to_str().unwrap()][..], args].concat());
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(says), "{args:?}: {}", r.stderr);
    }
}

#[test]
fn no_output_replaces_a_still_or_the_other_output() {
    let dir = scratch("outputs");
    let stills = dir.join("stills");
    std::fs::create_dir_all(&stills).unwrap();
    let picture = gyrolens_core::images::rgba::RgbaImage::new(64, 48).encode_png();
    for name in ["f001.png", "f004.png"] {
        std::fs::write(stills.join(name), &picture).unwrap();
    }
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    let (f001, f004) = (s(&stills.join("f001.png")), s(&stills.join("f004.png")));
    let (profile, report) = (s(&dir.join("lens.json")), s(&dir.join("report.json")));
    let folder = s(&stills);
    let common = [
        "calibrate",
        folder.as_str(),
        "--board",
        "9x6",
        "--square",
        "25mm",
    ];
    let cases: [(&[&str], &str); 3] = [
        (&["-o", &f001, "--report", &report], "is an input"),
        (&["-o", &profile, "--report", &f004], "is an input"),
        (&["-o", &profile, "--report", &profile], "both name"),
    ];
    for (args, says) in cases {
        let r = run(&[&common[..], args].concat());
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(says), "{args:?}: {}", r.stderr);
    }
    let r = run(&["calibrate", &folder, "--board", "9x6", "--square", "30"]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(r.stderr.contains("with its unit"), "{}", r.stderr);
    for name in ["f001.png", "f004.png"] {
        assert_eq!(std::fs::read(stills.join(name)).unwrap(), picture, "{name}");
    }
    assert!(!dir.join("lens.json").exists());
}
