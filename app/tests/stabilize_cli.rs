//! `gyrolens stabilize` over the real binary: a rendered clip of a turning
//! camera stabilized through right telemetry leaves a fraction of a pixel of
//! motion; the same clip with its gyro planted 5 ms late leaves several times
//! more, until `--offset-ms 5` or `--verified` puts it right; the outputs
//! (video, PNG folder) and the usage errors.

mod common;

use common::{demo_clip, run};
use std::path::{Path, PathBuf};

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("gyrolens-stabilize-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn render(out: &Path, faults: &[&str]) {
    let mut args = vec![
        "render",
        "--preset",
        "vibration:4:2",
        "--translation",
        "0",
        "--size",
        "320x240",
        "--seconds",
        "0.5",
    ];
    for f in faults {
        args.extend(["--fault", f]);
    }
    args.extend(["-o", out.to_str().unwrap()]);
    let r = run(&args);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
}

/// The mean residual motion `stabilize` reports.
fn residual(stdout: &str) -> f64 {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("residual motion"))
        .unwrap_or_else(|| panic!("no residual line in {stdout}"));
    let after = line.split("mean ").nth(1).unwrap();
    after.split(' ').next().unwrap().parse().unwrap()
}

#[test]
fn a_late_gyro_leaves_motion_that_the_measured_offset_takes_out() {
    let d = dir();
    let (clean, late) = (d.join("clean.mp4"), d.join("late.mp4"));
    render(&clean, &[]);
    render(&late, &["gyro_offset_ms=5"]);
    let stabilize = |clip: &Path, more: &[&str]| {
        let out = d.join("out.mp4");
        let mut args = vec!["stabilize", clip.to_str().unwrap(), "--source", "gyro"];
        args.extend(more);
        args.extend(["-o", out.to_str().unwrap()]);
        let r = run(&args);
        assert_eq!(r.code, Some(0), "{}", r.stderr);
        assert!(std::fs::metadata(&out).unwrap().len() > 1000);
        r.stdout
    };
    let right = residual(&stabilize(&clean, &[]));
    let wrong = residual(&stabilize(&late, &[]));
    let told = residual(&stabilize(&late, &["--offset-ms", "5"]));
    let verified = stabilize(&late, &["--verified"]);
    assert!(right < 0.35, "right telemetry leaves {right} px");
    assert!(
        wrong > 2.0 * right + 0.3,
        "a 5 ms late gyro leaves {wrong} px (right: {right})"
    );
    assert!(told < right + 0.1, "told the offset: {told} px");
    assert!(
        verified.contains("verified: stabilizing with offset +"),
        "{verified}"
    );
    assert!(residual(&verified) < right + 0.1, "{verified}");
}

#[test]
fn frames_go_to_a_folder_of_pngs_and_the_arguments_are_checked() {
    let clip = demo_clip();
    let c = clip.to_str().unwrap();
    let d = dir().join("pngs/");
    let r = run(&[
        "stabilize",
        c,
        "--frames",
        "3-5",
        "--mode",
        "smooth",
        "--per-frame",
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stdout
            .starts_with("stabilize demo.mp4: frames 3–5, smoothed over 0.5 s"),
        "{}",
        r.stdout
    );
    let mut names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["frame_00003.png", "frame_00004.png", "frame_00005.png"]
    );
    assert_eq!(
        r.stdout
            .lines()
            .filter(|l| l.trim_start().starts_with(['4', '5']))
            .count(),
        2,
        "{}",
        r.stdout
    );

    let before = std::fs::read(&clip).unwrap();
    for (args, says) in [
        (vec!["--frames", "5-2"], "use A-B"),
        (vec!["--frames", "1-999"], "the clip has 90 frames"),
        (
            vec!["--lock-frame", "1000"],
            "--lock-frame 1000: the clip has 90 frames",
        ),
        (vec!["--imu-orientation", "XXZ"], "not an IMU orientation"),
        (vec!["--readout-direction", "Up"], "TopToBottom"),
        (vec!["--fov", "0"], "--fov"),
        (vec!["-o", "x.avi"], "write an .mp4"),
        (vec!["-o", c], "refusing to overwrite"),
    ] {
        let mut all = vec!["stabilize", c];
        all.extend(&args);
        if !args.contains(&"-o") {
            all.extend(["-o", "/tmp/never.mp4"]);
        }
        let r = run(&all);
        assert_eq!(r.code, Some(2), "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(says), "{args:?}: {}", r.stderr);
    }
    assert_eq!(
        std::fs::read(&clip).unwrap(),
        before,
        "the clip is untouched"
    );
}

#[test]
fn the_gpu_stabilizes_a_clip_as_the_cpu_does() {
    use gyrolens::gpu::device::{Preference, open};
    use gyrolens_core::images::rgba::RgbaImage;

    if let Err(e) = open(Preference::Hardware) {
        // `.ci/run` installs Mesa's lavapipe: there the GPU path is always tried.
        assert!(
            std::env::var_os("CI").is_none(),
            "no wgpu adapter on CI: {e}"
        );
        println!("notice: {e}; the GPU remap is not tried here");
        return;
    }
    let d = dir().join("devices");
    std::fs::create_dir_all(&d).unwrap();
    let clip = d.join("vibrating.mp4");
    render(&clip, &[]);
    let mut residuals = Vec::new();
    for device in ["gpu", "cpu"] {
        let out = d.join(format!("{device}/"));
        let r = run(&[
            "stabilize",
            clip.to_str().unwrap(),
            "--device",
            device,
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.code, Some(0), "{device}: {}", r.stderr);
        let says = format!("remapping on the {}", device.to_uppercase());
        assert!(r.stdout.contains(&says), "{device}: {}", r.stdout);
        residuals.push(residual(&r.stdout));
    }
    // Every frame: the colours where both cover within half a level on
    // average, and the coverage edge (rays that leave the lens or picture)
    // at most a line of pixels apart.
    let (mut frames, mut worst) = (0, (0.0f64, 0usize));
    for entry in std::fs::read_dir(d.join("cpu")).unwrap() {
        let path = entry.unwrap().path();
        let cpu = RgbaImage::read_png(&path).unwrap();
        let gpu = RgbaImage::read_png(&d.join("gpu").join(path.file_name().unwrap())).unwrap();
        let gyrolens_testkit::compare::Agreement { mean, both, one } =
            gyrolens_testkit::compare::agreement(&cpu, &gpu);
        let name = path.display();
        assert!(both > 320 * 240 / 2, "{name}: {both} px covered by both");
        assert!(mean < 0.5, "{name}: mean difference {mean:.3}/255");
        assert!(one < 320 + 240, "{name}: {one} px covered by one only");
        frames += 1;
        worst = (worst.0.max(mean), worst.1.max(one));
    }
    println!(
        "GPU against CPU: worst frame's mean difference {:.4}/255, at most {} px covered by one",
        worst.0, worst.1
    );
    assert_eq!(frames, 15);
    // The residual motion measured on either's frames agrees.
    assert!(
        (residuals[0] - residuals[1]).abs() < 0.02,
        "residual {residuals:?} px"
    );
}
