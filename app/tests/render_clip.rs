//! A rendered clip on disk: its video holds the frames the renderer made (both
//! encoders, decoded by the built-in decoder), its telemetry is the truth's, the
//! checker reads it cleanly, and `gyrolens render` writes what it says.

mod common;

use common::{demo_clip, run};
use gyrolens_core::check::{Options, Severity, check_clip};
use gyrolens_core::clip::Clip;
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::media::ffmpeg::find_ffmpeg;
use gyrolens_core::media::frames::{DecoderPreference, FrameReader};
use gyrolens_core::render::encode::EncoderChoice;
use gyrolens_core::render::output::{VideoSettings, write_clip};
use gyrolens_core::render::scene::{SceneConfig, Target};
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::synth::{SynthConfig, synthesize};

fn small() -> RenderConfig {
    RenderConfig {
        synth: SynthConfig {
            frames: 12,
            width: 320,
            height: 180,
            ..SynthConfig::default()
        },
        scene: SceneConfig {
            targets: vec![Target::parse("chessboard:7x5:30mm:0.4").unwrap()],
            ..SceneConfig::default()
        },
        ..RenderConfig::default()
    }
}

fn mean_difference(a: &RgbaImage, b: &RgbaImage) -> f64 {
    let sum: u64 = a
        .data
        .chunks_exact(4)
        .zip(b.data.chunks_exact(4))
        .map(|(p, q)| (0..3).map(|k| u64::from(p[k].abs_diff(q[k]))).sum::<u64>())
        .sum();
    sum as f64 / (a.data.len() / 4 * 3) as f64
}

/// A fresh folder for one test's files.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gyrolens-render-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn round_trip(encoder: EncoderChoice) {
    let dir = scratch(&format!("{encoder:?}"));
    let out = dir.join("clip.mp4");
    let config = small();
    let mut calls = 0;
    let report = write_clip(
        &config,
        &out,
        None,
        VideoSettings { encoder, crf: 16 },
        &mut |done, total| {
            calls += 1;
            assert_eq!((done, total), (calls, 12));
        },
    )
    .unwrap();
    assert_eq!(report.frames, 12);
    let clip = Clip::open(&out, &mut |_| {}).unwrap();
    // The telemetry is the truth's, message for message.
    let written: Vec<_> = clip.messages().cloned().collect();
    assert_eq!(written, synthesize(&config.synth));
    let findings = check_clip(&clip, &Options::default());
    assert_eq!(
        findings.count(Severity::Error),
        0,
        "{:#?}",
        findings.findings
    );
    assert_eq!(
        findings.count(Severity::Warning),
        0,
        "{:#?}",
        findings.findings
    );
    // The video holds the rendered frames, up to compression (libx264 at crf 16:
    // 1.6–2.1 levels; OpenH264's constrained baseline at qp 16: about 3).
    let mut frames = FrameReader::open_file(&out, "avc1", DecoderPreference::BuiltIn).unwrap();
    let mut renderer = Renderer::new(&config);
    let mut neighbours = Vec::new();
    for i in [0, 5, 11] {
        let decoded = frames.clip_frame(&clip, i).unwrap();
        let rendered = renderer.render_frame(i);
        let same = mean_difference(&decoded, &rendered);
        assert!(
            same < 4.0,
            "{encoder:?} frame {i}: mean difference {same:.2} levels"
        );
        neighbours.push((
            same,
            mean_difference(&decoded, &renderer.render_frame((i + 3) % 12)),
        ));
    }
    for (same, other) in neighbours {
        assert!(
            same < other,
            "a frame is closer to its own render ({same:.2}) than to another's ({other:.2})"
        );
    }
    assert!(
        !dir.read_dir()
            .unwrap()
            .any(|e| { e.unwrap().file_name().to_string_lossy().starts_with('.') }),
        "no temporary file is left behind"
    );
}

#[test]
fn the_built_in_encoder_writes_the_rendered_frames_and_the_truths_telemetry() {
    round_trip(EncoderChoice::OpenH264);
}

#[test]
fn ffmpeg_writes_the_rendered_frames_and_the_truths_telemetry() {
    if find_ffmpeg().is_none() {
        eprintln!("ffmpeg is not on PATH: skipping the ffmpeg encoder");
        assert!(std::env::var_os("CI").is_none(), "CI installs ffmpeg");
        return;
    }
    round_trip(EncoderChoice::Ffmpeg);
}

#[test]
fn gyrolens_render_writes_a_clip_and_its_truth_with_the_planted_faults() {
    let dir = scratch("cli");
    let (out, truth) = (dir.join("r.mp4"), dir.join("r.json"));
    let (out_s, truth_s) = (out.to_str().unwrap(), truth.to_str().unwrap());
    let r = run(&[
        "render",
        "--size",
        "160x96",
        "--seconds",
        "0.4",
        "--encoder",
        "openh264",
        "--fault",
        "gyro_offset_ms=4",
        "--fault",
        "ois_sign",
        "--preset",
        "vibration:20",
        "-o",
        out_s,
        "--truth",
        truth_s,
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stderr.contains("12 frames of 160×96") && r.stderr.contains("gyro_offset_ms=4, ois_sign"),
        "{}",
        r.stderr
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&truth).unwrap()).unwrap();
    let flags: Vec<&str> = json["faults"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["flag"].as_str().unwrap())
        .collect();
    assert_eq!(flags, ["gyro_offset_ms=4", "ois_sign"]);
    assert_eq!(json["per_frame"].as_array().unwrap().len(), 12);
    assert_eq!(json["motion"]["preset"], "vibration");
    let check = run(&["check", out_s]);
    assert!(
        check.code.is_some_and(|c| c <= 1),
        "check reads the file: {}",
        check.stderr
    );
    // Bad flags are usage errors that say what is wrong.
    let bad = run(&[
        "render",
        "--fault",
        "gyro_late=3",
        "-o",
        dir.join("x.mp4").to_str().unwrap(),
    ]);
    assert_eq!(bad.code, Some(2));
    assert!(bad.stderr.contains("unknown fault"), "{}", bad.stderr);
}

#[test]
fn the_suite_holds_every_scenario_with_its_truth() {
    let dir = scratch("suite");
    let r = run(&[
        "render",
        "--suite",
        dir.to_str().unwrap(),
        "--size",
        "64x36",
        "--seconds",
        "0.2",
        "--encoder",
        "openh264",
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let entries = manifest.as_array().unwrap();
    // clean, still, pan, 48 mappings, 5 ratios × OIS on/off, 15 faults and pairs.
    assert_eq!(entries.len(), 3 + 48 + 10 + 15);
    for e in entries {
        let clip = dir.join(e["clip"].as_str().unwrap());
        let truth: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(e["truth"].as_str().unwrap())).unwrap(),
        )
        .unwrap();
        assert!(
            std::fs::metadata(&clip).unwrap().len() > 1000,
            "{}",
            clip.display()
        );
        let name = e["name"].as_str().unwrap();
        if let Some(axes) = name.strip_prefix("axes-") {
            assert_eq!(truth["imu_orientation"], axes, "{name}");
        }
        if name == "offset-4ms" {
            assert_eq!(truth["faults"][0]["flag"], "gyro_offset_ms=4");
        }
        if name == "readout-0.6-no-ois" {
            assert!((truth["readout_us"].as_f64().unwrap() - 20_000.0).abs() < 1e-6);
            assert_eq!(truth["ois"]["samples_per_frame"], 0);
        }
    }
    let clip = Clip::open(&dir.join("axes-yXz.mp4"), &mut |_| {}).unwrap();
    assert_eq!(clip.messages().count(), 6);
}

#[test]
fn render_and_dic_refuse_to_overwrite_their_inputs() {
    let dir = scratch("inputs");
    let lens = dir.join("lens.json");
    std::fs::copy(
        common::workspace_root().join("assets/demo_lens.json"),
        &lens,
    )
    .unwrap();
    let before = std::fs::read(&lens).unwrap();
    let link = dir.join("link.json");
    std::fs::hard_link(&lens, &link).unwrap();
    let (l, k) = (lens.to_str().unwrap(), link.to_str().unwrap());
    for out in [l, k] {
        let r = run(&[
            "render",
            "--lens",
            l,
            "--size",
            "64x36",
            "--seconds",
            "0.1",
            "-o",
            out,
        ]);
        assert_eq!(r.code, Some(2), "{}", r.stderr);
        assert!(r.stderr.contains("refusing to overwrite"), "{}", r.stderr);
        let r = run(&[
            "render",
            "--lens",
            l,
            "--size",
            "64x36",
            "--seconds",
            "0.1",
            "-o",
            dir.join("x.mp4").to_str().unwrap(),
            "--truth",
            out,
        ]);
        assert_eq!(r.code, Some(2), "{}", r.stderr);
    }
    assert_eq!(
        std::fs::read(&lens).unwrap(),
        before,
        "the input is untouched"
    );
    let png = dir.join("a.png");
    gyrolens_core::images::rgba::RgbaImage::new(64, 64)
        .write_png(&png)
        .unwrap();
    let p = png.to_str().unwrap();
    let r = run(&["dic", p, p, "--png", p]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(r.stderr.contains("refusing to overwrite"), "{}", r.stderr);
}

/// The ffmpeg the bundled demo was encoded with (assets/README.md's recipe).
const DEMO_FFMPEG: &str = "ffmpeg version 5.1.9-0+deb12u1";

#[test]
fn the_assets_recipe_remakes_the_demo_clip() {
    let Some(ffmpeg) = find_ffmpeg() else {
        eprintln!("notice: ffmpeg is not on PATH: the demo's recipe cannot be checked");
        assert!(std::env::var_os("CI").is_none(), "CI installs ffmpeg");
        return;
    };
    let out = scratch("demo").join("demo-remade.mp4");
    let r = run(&[
        "render",
        "--preset",
        "handheld",
        "--size",
        "640x360",
        "--fps",
        "30",
        "--seconds",
        "3",
        "--target",
        "chessboard:9x6:30mm:0.3",
        "--crf",
        "23",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let demo = demo_clip();
    let version = std::process::Command::new(&ffmpeg)
        .arg("-version")
        .output()
        .map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .next()
                .unwrap_or("")
                .to_owned()
        })
        .unwrap_or_default();
    if version.starts_with(DEMO_FFMPEG) {
        assert!(
            std::fs::read(&out).unwrap() == std::fs::read(&demo).unwrap(),
            "the recipe no longer makes assets/demo.mp4 byte for byte"
        );
    } else {
        // Another libx264 encodes other bytes; the telemetry is ours alone.
        eprintln!("notice: {version:?} is not the demo's ffmpeg: comparing the telemetry only");
    }
    let jsonl =
        |p: &std::path::Path| run(&["export", p.to_str().unwrap(), "--format", "jsonl"]).stdout;
    assert_eq!(jsonl(&out), jsonl(&demo));
}

#[test]
fn ffmpeg_dying_under_the_pipe_is_an_error_that_names_it() {
    if find_ffmpeg().is_none() {
        println!("notice: no ffmpeg here; the pipe to it is not tried");
        return;
    }
    // A frame rate ffmpeg refuses: it exits before reading a frame.
    let dir = scratch("dying");
    let out = dir.join("out.mp4");
    let r = run(&[
        "render",
        "--encoder",
        "ffmpeg",
        "--size",
        "64x36",
        "--fps",
        "1e-9",
        "--seconds",
        "0.1",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_ne!(r.code, Some(141), "killed by SIGPIPE: {}", r.stderr);
    assert_ne!(r.code, None, "killed by a signal: {}", r.stderr);
    assert!(matches!(r.code, Some(1 | 2)), "{:?}: {}", r.code, r.stderr);
    assert!(r.stderr.contains("ffmpeg"), "{}", r.stderr);
}

#[test]
fn a_closed_standard_output_ends_the_program_quietly() {
    use std::process::{Command, Stdio};
    let mut child = Command::new(common::gyrolens())
        .args([
            "dic",
            demo_clip().to_str().unwrap(),
            "--frames",
            "1,2",
            "--grid",
            "8",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes away at once, as `| head -0` does.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(141), "{stderr}");
}

#[test]
fn an_interrupted_render_leaves_no_half_written_file() {
    use std::process::{Command, Stdio};
    let dir = scratch("interrupted");
    let out = dir.join("long.mp4");
    for signal in ["INT", "TERM"] {
        let child = Command::new(common::gyrolens())
            .args([
                "render",
                "--size",
                "320x192",
                "--seconds",
                "120",
                "--encoder",
            ])
            .arg("openh264")
            .arg("-o")
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Wait until the render has begun writing its hidden partial file.
        let started = std::time::Instant::now();
        let hidden = || {
            std::fs::read_dir(&dir)
                .unwrap()
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with('.'))
                .collect::<Vec<_>>()
        };
        while hidden().is_empty() && started.elapsed().as_secs() < 60 {
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        assert!(!hidden().is_empty(), "the render never started writing");
        let sent = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(sent.success());
        let ended = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&ended.stderr);
        assert_eq!(ended.status.code(), Some(130), "SIG{signal}: {stderr}");
        assert!(stderr.contains("interrupted"), "{stderr}");
        assert!(hidden().is_empty(), "SIG{signal} left {:?}", hidden());
        assert!(!out.exists());
    }
}
