//! The lens tools end to end: CPU undistortion against OpenCV's own output,
//! `lens show|fit|export|diff` and `undistort` through the real binary.

mod common;

use common::{demo_clip, run, workspace_root};
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::lens::undistort::undistort;
use gyrolens_core::lens::{Fisheye, Intrinsics, Lens, Model, Standard};
use gyrolens_core::profile::LensProfile;

fn fixture(name: &str) -> RgbaImage {
    RgbaImage::read_png(
        &workspace_root()
            .join("testkit/fixtures/undistort")
            .join(name),
    )
    .unwrap()
}

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gyrolens-lens-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Mean and worst per-channel difference over pixels both images cover, away
/// from the edge of the covered region (where OpenCV blends with black).
fn compare(ours: &RgbaImage, theirs: &RgbaImage) -> (f64, u8, usize) {
    let covered = |x: u32, y: u32| {
        (-2i32..=2).all(|dy| {
            (-2i32..=2).all(|dx| {
                let (xx, yy) = (x as i32 + dx, y as i32 + dy);
                xx >= 0
                    && yy >= 0
                    && (xx as u32) < ours.width
                    && (yy as u32) < ours.height
                    && ours.pixel(xx as u32, yy as u32)[3] == 255
            })
        })
    };
    let (mut sum, mut worst, mut n) = (0.0, 0u8, 0usize);
    for y in 0..ours.height {
        for x in 0..ours.width {
            if !covered(x, y) {
                continue;
            }
            let (a, b) = (ours.pixel(x, y), theirs.pixel(x, y));
            for k in 0..3 {
                let d = a[k].abs_diff(b[k]);
                sum += f64::from(d);
                worst = worst.max(d);
            }
            n += 1;
        }
    }
    (sum / (3 * n) as f64, worst, n)
}

fn k() -> Intrinsics {
    Intrinsics {
        fx: 170.0,
        fy: 170.0,
        cx: 159.5,
        cy: 89.5,
    }
}

#[test]
fn fisheye_undistortion_matches_opencv() {
    let src = fixture("source.png");
    let lens = Lens {
        model: Model::Fisheye(Fisheye::new([0.048, -0.012, 0.0031, -0.0006])),
        k: k(),
        width: 320,
        height: 180,
        focal_length_mm: None,
    };
    let ours = undistort(&src, &lens, 1.0, false, 2);
    let (mean, worst, n) = compare(&ours, &fixture("opencv_fisheye.png"));
    println!("fisheye vs OpenCV: mean {mean:.3}, worst {worst} over {n} px");
    assert!(n > 40_000, "{n} pixels compared");
    assert!(mean < 0.6 && worst <= 8, "mean {mean}, worst {worst}");
}

#[test]
fn standard_undistortion_matches_opencv() {
    let src = fixture("source.png");
    let lens = Lens {
        model: Model::Standard(Standard::new(&[-0.12, 0.02, 0.001, -0.0015, 0.003]).unwrap()),
        k: k(),
        width: 320,
        height: 180,
        focal_length_mm: None,
    };
    let ours = undistort(&src, &lens, 1.0, false, 2);
    let (mean, worst, n) = compare(&ours, &fixture("opencv_standard.png"));
    println!("standard vs OpenCV: mean {mean:.3}, worst {worst} over {n} px");
    assert!(n > 40_000);
    assert!(mean < 0.6 && worst <= 8, "mean {mean}, worst {worst}");
}

#[test]
fn rays_past_the_source_image_are_transparent() {
    let src = fixture("source.png");
    let lens = Lens {
        model: Model::Fisheye(Fisheye::new([0.0; 4])),
        k: k(),
        width: 320,
        height: 180,
        focal_length_mm: None,
    };
    // Zoomed out 3×: the corners of the output see rays the source never recorded.
    let out = undistort(&src, &lens, 3.0, false, 2);
    assert_eq!(out.pixel(0, 0)[3], 0);
    assert_eq!(out.pixel(160, 90)[3], 255);
}

#[test]
fn lens_show_describes_the_demo_lens() {
    let r = run(&["lens", "show", demo_clip().to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stdout.contains("Model        OpenCVFisheye"),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout
            .contains("Intrinsics   fx 289.032 fy 289.032 cx 320.000 cy 180.000 px at 640×360")
    );
    assert!(r.stdout.contains("Closest to   equidistant"));
    let json: serde_json::Value = serde_json::from_str(
        &run(&["lens", "show", demo_clip().to_str().unwrap(), "--json"]).stdout,
    )
    .unwrap();
    assert_eq!(json["model"], "OpenCVFisheye");
    assert!(json["field_of_view"]["horizontal_deg"].as_f64().unwrap() > 100.0);
    let bad = run(&[
        "lens",
        "show",
        demo_clip().to_str().unwrap(),
        "--frame",
        "500",
    ]);
    // Asking for a frame the clip lacks is a usage error.
    assert_eq!(bad.code, Some(2));
    assert!(
        bad.stderr
            .contains("frame 500 does not exist: the clip has 90 frames"),
        "{}",
        bad.stderr
    );
}

#[test]
fn lens_fit_of_the_demo_into_nine_terms_is_exact() {
    let r = run(&[
        "lens",
        "fit",
        demo_clip().to_str().unwrap(),
        "--to",
        "generic",
        "--terms",
        "9",
        "--json",
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert!(v["worst_px"].as_f64().unwrap() < 1e-9);
    assert_eq!(v["coefficients"].as_array().unwrap().len(), 9);
    let auto = run(&[
        "lens",
        "fit",
        demo_clip().to_str().unwrap(),
        "--to",
        "generic",
    ]);
    assert!(auto.stdout.contains("Terms tried  1:"), "{}", auto.stdout);
    let bad = run(&[
        "lens",
        "fit",
        demo_clip().to_str().unwrap(),
        "--to",
        "zeiss",
    ]);
    assert_eq!(bad.code, Some(2));
    let poly3 = run(&[
        "lens",
        "fit",
        demo_clip().to_str().unwrap(),
        "--to",
        "poly3",
    ]);
    assert_eq!(poly3.code, Some(0), "{}", poly3.stderr);
    assert!(
        poly3.stdout.contains("→ LensFunPoly3 over 0–69.22°"),
        "{}",
        poly3.stdout
    );
    let narrow = run(&[
        "lens",
        "fit",
        demo_clip().to_str().unwrap(),
        "--to",
        "poly3",
        "--max-angle",
        "95",
    ]);
    // A range the target cannot take is a usage error.
    assert_eq!(narrow.code, Some(2), "{}", narrow.stdout);
    assert!(
        narrow.stderr.contains("pass a smaller --max-angle"),
        "{}",
        narrow.stderr
    );
}

#[test]
fn exported_profiles_load_back_and_keep_their_fields() {
    let out = temp("demo_generic.json");
    let r = run(&[
        "lens",
        "export",
        demo_clip().to_str().unwrap(),
        "--to",
        "generic",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let profile = LensProfile::from_json(&std::fs::read_to_string(&out).unwrap()).unwrap();
    profile.validate().unwrap();
    assert_eq!(
        profile.distortion_model,
        Some(Some("generic_polynomial".into()))
    );
    assert_eq!(
        profile.calibrator_version.as_deref(),
        Some(concat!("gyrolens ", env!("CARGO_PKG_VERSION")))
    );
    assert_eq!(profile.frame_readout_time, Some(Some(8.0)));
    assert_eq!(profile.fps, Some(30.0));
    assert!(
        profile
            .note
            .as_deref()
            .unwrap()
            .contains("demo.mp4 (frame 1)")
    );
    let lens = profile.lens().unwrap();
    assert_eq!((lens.width, lens.height), (640, 360));
    // The written profile and the clip's lens project the same.
    let diff = run(&[
        "lens",
        "diff",
        demo_clip().to_str().unwrap(),
        out.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&diff.stdout).unwrap();
    assert!(v["worst_px"].as_f64().unwrap() < 0.05, "{v}");

    let corpus = workspace_root().join(
        "../shared/corpus/lens_profiles/GoPro/GoPro_HERO 2018___1080p_4by3_1920x1440-59.94fps.json",
    );
    if corpus.exists() {
        let refit = temp("gopro_generic.json");
        let r = run(&[
            "lens",
            "export",
            corpus.to_str().unwrap(),
            "--to",
            "generic",
            "-o",
            refit.to_str().unwrap(),
        ]);
        assert_eq!(r.code, Some(0), "{}", r.stderr);
        let original = LensProfile::from_json(&std::fs::read_to_string(&corpus).unwrap()).unwrap();
        let written = LensProfile::from_json(&std::fs::read_to_string(&refit).unwrap()).unwrap();
        assert_eq!(written.name, original.name);
        // A refit is another profile: its own identifier, and no path in its note.
        // Named by its terms, and dated today.
        let terms = written
            .lens()
            .unwrap()
            .model
            .projection()
            .coefficients()
            .len();
        assert_eq!(
            written.identifier.as_deref(),
            Some(format!("gopro-hero-2018-1920x1440@59940-generic-polynomial-{terms}").as_str())
        );
        assert_eq!(
            written.date.as_deref(),
            Some(gyrolens_core::profile::today().as_str())
        );
        assert_eq!(
            written.note.as_deref(),
            Some("refit by gyrolens from GoPro_HERO 2018___1080p_4by3_1920x1440-59.94fps.json")
        );
        assert_eq!(written.compatible_settings, original.compatible_settings);
        assert_eq!(written.model_id(), "generic_polynomial");
        let d = run(&[
            "lens",
            "diff",
            corpus.to_str().unwrap(),
            refit.to_str().unwrap(),
            "--json",
        ]);
        let v: serde_json::Value = serde_json::from_str(&d.stdout).unwrap();
        assert!(v["worst_px"].as_f64().unwrap() < 0.06, "{v}");
    } else {
        println!("notice: the shared corpus is absent; the profile-export part is skipped");
    }
}

#[test]
fn refit_options_without_a_target_are_refused_not_ignored() {
    let out = temp("ignored.json");
    let demo = demo_clip();
    for args in [
        vec![
            "lens",
            "export",
            demo.to_str().unwrap(),
            "--terms",
            "5",
            "-o",
            out.to_str().unwrap(),
        ],
        vec!["lens", "fit", demo.to_str().unwrap(), "--terms", "3"],
    ] {
        let r = run(&args);
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains("--to"), "{}", r.stderr);
    }
}

#[test]
fn lens_diff_writes_a_heat_map() {
    let png = temp("diff.png");
    let r = run(&[
        "lens",
        "diff",
        demo_clip().to_str().unwrap(),
        demo_clip().to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stdout.contains("worst 0.0000 px, RMS 0.0000 px"),
        "{}",
        r.stdout
    );
    let img = RgbaImage::read_png(&png).unwrap();
    // The 16:9 grid, then the colour scale under it: viridis from its dark end.
    assert_eq!((img.width, img.height), (64 * 12, 36 * 12 + 26));
    assert_eq!(img.pixel(0, 36 * 12 + 1), [255, 255, 255, 255]);
    assert_eq!(img.pixel(0, 36 * 12 + 5), [68, 1, 84, 255]);
    assert!(r.stdout.contains("colour scale under it"), "{}", r.stdout);

    // A 4:3 lens: a 64×48 grid, and the different calibration sizes said.
    let text = std::fs::read_to_string(workspace_root().join("assets/demo_lens.json")).unwrap();
    let mut profile: serde_json::Value = serde_json::from_str(&text).unwrap();
    profile["calib_dimension"] = serde_json::json!({"w": 640, "h": 480});
    let four_three = temp("four_three.json");
    std::fs::write(&four_three, profile.to_string()).unwrap();
    let r = run(&[
        "lens",
        "diff",
        four_three.to_str().unwrap(),
        demo_clip().to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stdout.contains("over a 64×48 grid"), "{}", r.stdout);
    assert!(
        r.stdout
            .contains("B was calibrated at 640×360 and A at 640×480: their aspects differ"),
        "{}",
        r.stdout
    );
    let img = RgbaImage::read_png(&png).unwrap();
    assert_eq!((img.width, img.height), (64 * 12, 48 * 12 + 26));
}

#[test]
fn undistort_through_the_binary() {
    let out = temp("undistorted.png");
    let src = workspace_root().join("testkit/fixtures/undistort/source.png");
    let r = run(&[
        "undistort",
        "--clip",
        demo_clip().to_str().unwrap(),
        src.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--grid",
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let img = RgbaImage::read_png(&out).unwrap();
    assert_eq!((img.width, img.height), (320, 180));
    assert_eq!(
        img.pixel(0, 0),
        [255, 64, 160, 255],
        "grid line at the origin"
    );
    let missing = run(&[
        "undistort",
        "--clip",
        demo_clip().to_str().unwrap(),
        "/nonexistent.png",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(missing.code, Some(2));
    let neither = run(&[
        "undistort",
        src.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(neither.code, Some(2));
}

#[test]
fn undistort_takes_jpeg_stills_and_a_clip_s_whole_video() {
    let clip = demo_clip();
    let c = clip.to_str().unwrap();
    // A JPEG still: the same picture as the PNG ffmpeg decoded from it, so
    // the same undistortion within JPEG decoders' rounding.
    let still = workspace_root().join("testkit/fixtures/still");
    let (jpeg_out, png_out) = (temp("still_jpeg.png"), temp("still_png.png"));
    for (input, out) in [("frame1.jpg", &jpeg_out), ("frame1_ffmpeg.png", &png_out)] {
        let r = run(&[
            "undistort",
            "--clip",
            c,
            still.join(input).to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.code, Some(0), "{input}: {}", r.stderr);
    }
    let (a, b) = (
        RgbaImage::read_png(&jpeg_out).unwrap(),
        RgbaImage::read_png(&png_out).unwrap(),
    );
    let (mean, _, _) = compare(&a, &b);
    assert!(
        mean < 2.0,
        "JPEG and PNG undistortions differ by {mean}/255 on average"
    );
    // The clip's video, frame by frame through its own lens data.
    let dir = temp("undistorted/");
    let _ = std::fs::remove_dir_all(&dir);
    let r = run(&[
        "undistort",
        "--clip",
        c,
        "--frames",
        "2-4",
        "-o",
        &format!("{}/", dir.display()),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stderr.contains("wrote 3 PNGs"), "{}", r.stderr);
    let second = RgbaImage::read_png(&dir.join("frame_00002.png")).unwrap();
    assert_eq!((second.width, second.height), (640, 360));
    let video = temp("undistorted.mp4");
    let r = run(&[
        "undistort",
        "--clip",
        c,
        "--frames",
        "1-3",
        "-o",
        video.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(std::fs::metadata(&video).unwrap().len() > 1000);
    let r = run(&["undistort", "--clip", c, "-o", c]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(r.stderr.contains("refusing to overwrite"), "{}", r.stderr);
}

#[test]
fn export_refuses_a_poor_refit_unless_forced_and_says_what_gyroflow_would_do() {
    let demo = demo_clip();
    let demo = demo.to_str().unwrap();
    let out = temp("poor.json");
    let _ = std::fs::remove_file(&out);
    let o = out.to_str().unwrap();
    let poor = run(&[
        "lens", "export", demo, "--to", "generic", "--terms", "1", "-o", o,
    ]);
    assert_eq!(poor.code, Some(1), "{}", poor.stderr);
    assert!(
        poor.stderr.contains("not good enough to export: the refit into GenericPolynomial has its worst residual at 17.953 px, over the 0.05 px tolerance"),
        "{}",
        poor.stderr
    );
    assert!(!out.exists(), "a refused export writes nothing");
    let folded = run(&["lens", "export", demo, "--to", "poly3", "-o", o]);
    assert!(
        folded
            .stderr
            .contains("is not monotonic over the fit range"),
        "{}",
        folded.stderr
    );
    let forced = run(&[
        "lens",
        "export",
        demo,
        "--to",
        "poly3",
        "--force",
        "--focal-length",
        "3.1",
        "-o",
        o,
    ]);
    assert_eq!(forced.code, Some(0), "{}", forced.stderr);
    assert!(
        forced
            .stderr
            .contains("warning: this poly3 profile has k1 < 0")
    );
    let written = LensProfile::from_json(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(written.focal_length, Some(Some(3.1)));
    let show = run(&["lens", "show", o]);
    assert!(
        show.stdout
            .contains("Warning      Gyroflow 1.6 computes this poly3's radial limit wrongly"),
        "{}",
        show.stdout
    );
    let bad = run(&["lens", "export", demo, "--focal-length", "-1", "-o", o]);
    assert_eq!(bad.code, Some(2), "{}", bad.stderr);
}

#[test]
fn profiles_are_read_as_gyroflow_applies_them_or_as_written() {
    let mut profile: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(workspace_root().join("assets/demo_lens.json")).unwrap(),
    )
    .unwrap();
    profile["fisheye_params"]["camera_matrix"][0][2] = serde_json::json!(330.0);
    profile["crop"] = serde_json::json!(1.25);
    let path = temp("off_centre.json");
    std::fs::write(&path, profile.to_string()).unwrap();
    let p = path.to_str().unwrap();
    let gyroflow = run(&["lens", "show", p, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&gyroflow.stdout).unwrap();
    assert_eq!(v["cx"], 320.0);
    let fx = profile["fisheye_params"]["camera_matrix"][0][0]
        .as_f64()
        .unwrap();
    assert!((v["fx"].as_f64().unwrap() - fx / 1.25).abs() < 1e-9, "{v}");
    assert_eq!(v["reading"].as_array().unwrap().len(), 2, "{v}");
    let written = run(&["lens", "show", p, "--as-written", "--json"]);
    let w: serde_json::Value = serde_json::from_str(&written.stdout).unwrap();
    assert_eq!(w["cx"], 330.0);
    assert_eq!(w["reading"][0], "as written in the file");
    // A clip whose principal point is off centre exports as asymmetrical, so Gyroflow keeps it.
    let out = temp("asymmetrical.json");
    let r = run(&["lens", "export", p, "-o", out.to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let exported = LensProfile::from_json(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(exported.crop, None, "the crop is applied to fx, fy already");
    assert_eq!(
        exported.asymmetrical, None,
        "the Gyroflow reading is centred"
    );
}
