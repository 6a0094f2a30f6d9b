//! `gyrolens dic` on two frames of the demo clip and on stills: the field, its
//! JSON and picture, and the usage errors.

mod common;

use common::{demo_clip, run};
#[test]
fn dic_measures_the_demo_frames_with_a_sigma_for_every_match() {
    let clip = demo_clip();
    let dir = std::env::temp_dir().join(format!("gyrolens-dic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("field.png");
    let r = run(&[
        "dic",
        clip.to_str().unwrap(),
        "--frames",
        "10,11",
        "--grid",
        "64",
        "--json",
        "--png",
        png.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let field: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let points = field.as_array().unwrap();
    let matched: Vec<_> = points.iter().filter(|p| p.get("dx").is_some()).collect();
    // The demo films a chessboard: patches on its straight edges (aperture) and
    // repeated squares (ambiguous) are rejected, the rest matches.
    assert!(
        matched.len() * 100 >= points.len() * 65,
        "{} of {} matched",
        matched.len(),
        points.len()
    );
    for m in &matched {
        let sigma = m["sigma"].as_array().unwrap();
        assert!(sigma.iter().all(|s| s.as_f64().unwrap() > 0.0), "{m}");
        // Hand-held at 30 fps: well under 2 px between consecutive frames.
        assert!(
            m["dx"].as_f64().unwrap().abs() < 2.0 && m["dy"].as_f64().unwrap().abs() < 2.0,
            "{m}"
        );
    }
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    // The same frame against itself: zero displacement.
    let same = run(&[
        "dic",
        clip.to_str().unwrap(),
        "--frames",
        "10,10",
        "--grid",
        "96",
    ]);
    assert_eq!(same.code, Some(0), "{}", same.stderr);
    for line in same
        .stdout
        .lines()
        .skip(2)
        .filter(|l| !l.contains("rejected"))
    {
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect();
        assert!(v[2].abs() < 1e-3 && v[3].abs() < 1e-3, "{line}");
    }
}

#[test]
fn dic_usage_errors_say_what_is_missing() {
    let clip = demo_clip();
    let r = run(&["dic", clip.to_str().unwrap()]);
    assert_eq!(r.code, Some(2));
    assert!(r.stderr.contains("--frames"), "{}", r.stderr);
    let r = run(&["dic", clip.to_str().unwrap(), "--frames", "10"]);
    assert_eq!(r.code, Some(2));
    assert!(r.stderr.contains("two frame numbers"), "{}", r.stderr);
    let r = run(&[
        "dic",
        clip.to_str().unwrap(),
        "--frames",
        "1,2",
        "--template",
        "20",
    ]);
    assert_eq!(r.code, Some(2));
    assert!(r.stderr.contains("odd"), "{}", r.stderr);
    // Sizes whose arithmetic overflows, and a grid of no spacing.
    for (flag, value, said) in [
        ("--template", "18446744073709551615", "from 5 to 1001"),
        ("--template", "1003", "from 5 to 1001"),
        ("--grid", "0", "--grid must be at least 1"),
    ] {
        let r = run(&[
            "dic",
            clip.to_str().unwrap(),
            "--frames",
            "1,2",
            flag,
            value,
        ]);
        assert_eq!(r.code, Some(2), "{flag} {value}: {}", r.stderr);
        assert!(r.stderr.contains(said), "{flag} {value}: {}", r.stderr);
    }
}

#[test]
fn points_past_the_picture_are_turned_down_one_by_one() {
    let clip = demo_clip();
    let dir = std::env::temp_dir().join(format!("gyrolens-dic-far-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let points = dir.join("points.txt");
    std::fs::write(&points, "1e20 1e20\n100 100\n18446744073709551615 5\n").unwrap();
    let r = run(&[
        "dic",
        clip.to_str().unwrap(),
        "--frames",
        "1,2",
        "--points",
        points.to_str().unwrap(),
    ]);
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    assert!(r.stdout.contains("of 3 points matched"), "{}", r.stdout);
}

#[test]
fn a_picture_claiming_400_megapixels_is_refused_before_it_is_decoded() {
    let dir = std::env::temp_dir().join(format!("gyrolens-huge-{}", std::process::id()));
    let stills = dir.join("stills");
    std::fs::create_dir_all(&stills).unwrap();
    let huge = stills.join("huge.png");
    std::fs::write(
        &huge,
        gyrolens_testkit::pictures::huge_png_header(20_000, 20_000),
    )
    .unwrap();
    let path = huge.to_str().unwrap();
    let lens = gyrolens_testkit::run::workspace_root().join("assets/demo_lens.json");
    let out = dir.join("out.png");
    for args in [
        vec!["dic", path, path],
        vec![
            "undistort",
            "--lens",
            lens.to_str().unwrap(),
            path,
            "-o",
            out.to_str().unwrap(),
        ],
        vec![
            "calibrate",
            stills.to_str().unwrap(),
            "--board",
            "9x6",
            "--square",
            "30mm",
        ],
    ] {
        let r = run(&args);
        assert_ne!(r.code, Some(0), "{args:?}");
        assert!(
            r.stderr.contains("20000×20000 px (400.0 megapixels)")
                || r.stdout.contains("20000×20000 px (400.0 megapixels)"),
            "{args:?}: {}{}",
            r.stdout,
            r.stderr
        );
    }
    let r = run(&["dic", path, path, "--max-pixels", "0"]);
    assert_eq!(r.code, Some(2));
    assert!(
        r.stderr.contains("positive number of megapixels"),
        "{}",
        r.stderr
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
