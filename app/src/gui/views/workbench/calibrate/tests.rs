//! The Calibrate section driven through its widgets: a folder of rendered
//! chessboard stills calibrated, its maps shown, its lens handed to the
//! workbench and its profile exported and read back; a bad board is named.

use eframe::egui;
use egui_kittest::kittest::{NodeT as _, Queryable as _};
use gyrolens_core::profile::LensProfile;

use crate::gui::state::document::Source;
use crate::gui::state::settings::{Mode, Settings};
use crate::gui::tests::app;

fn workbench() -> egui_kittest::Harness<'static, crate::gui::app::GyrolensApp> {
    app(
        Source::Demo,
        Settings {
            mode: Mode::Workbench,
            ..Settings::default()
        },
    )
}

/// A folder of the demo stills.
fn stills() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gyrolens-gui-calibrate-{}", std::process::id()));
    super::demo_stills(&dir).unwrap();
    dir
}

#[test]
fn stills_are_calibrated_shown_and_handed_to_the_workbench() {
    let dir = stills();
    let mut h = workbench();
    {
        let c = &mut h.state_mut().workbench.calibrator;
        c.input_entry = dir.display().to_string();
        c.square_entry = "30mm".into();
    }
    h.get_by_label("Calibrate").click();
    h.run_steps(2);
    h.state_mut().workbench.calibrator.finish();
    h.run_steps(3);
    let c = &h.state().workbench.calibrator;
    assert!(c.error.is_none(), "{:?}", c.error);
    assert!(c.showing, "the calibration is shown when it is done");
    h.get_by_label_contains("px over 6 views");
    h.get_by_label_contains("outliers (> 5σ) listed in the report");
    h.get_by_label_contains("6 chosen by coverage and tilt");
    h.get_by_label_contains("cross-validation (3 + 3 views fitted apart)");
    h.get_by_label_contains("view0.png: 54 corners");
    h.get_by_label_contains("view 1 of 6: 54 corners");
    for tab in ["Coverage", "Uncertainty", "Cross-validation"] {
        h.get_by_label(tab).click();
        h.run_steps(2);
    }
    h.get_by_label_contains("px between the halves");
    // The map has pixel axes and reads its value under the pointer (past
    // egui's tooltip delay).
    let below = h.get_by_label("Cross-validation").rect().left_bottom();
    h.hover_at(below + egui::vec2(120.0, 120.0));
    h.run_steps(45);
    let read = h
        .get_by_label_contains(") px: ")
        .accesskit_node()
        .value()
        .unwrap_or_default()
        .to_string();
    assert!(
        read.starts_with("at (")
            && (read.contains("px between the halves") || read.contains("no value")),
        "{read}"
    );
    h.get_by_label_contains("view3.png").click();
    h.run_steps(2);
    h.get_by_label_contains("view 4 of 6");

    let profile = dir.join("calibrated.json");
    h.state_mut().workbench.calibrator.export_entry = profile.display().to_string();
    h.get_by_label("Export profile").click();
    h.run_steps(2);
    h.get_by_label_contains("(6 views, asymmetrical: false)");
    let written = LensProfile::from_json(&std::fs::read_to_string(&profile).unwrap()).unwrap();
    assert_eq!(written.num_images, Some(6));
    assert_eq!(
        written
            .calibrator_version
            .as_deref()
            .map(|v| v.starts_with("gyrolens")),
        Some(true)
    );

    h.get_by_label("Work on this lens").click();
    h.run_steps(3);
    let wb = &h.state().workbench;
    let source = wb.source.as_ref().expect("the calibrated lens is loaded");
    assert_eq!(
        source.origin,
        format!(
            "calibration of {}",
            dir.file_name().unwrap().to_string_lossy()
        )
    );
    assert!(!wb.calibrator.showing, "the lens is shown");
    h.get_by_label_contains("Refit");
}

/// A 1 s 640×360 rendered video of a 9×6 board of 30 mm squares swung
/// before a camera that reads its rows over 20 ms, lossless.
fn rolling_video(dir: &std::path::Path) -> std::path::PathBuf {
    use gyrolens_core::render::RenderConfig;
    use gyrolens_core::render::output::{VideoSettings, write_clip};
    use gyrolens_core::render::scene::Target;
    use gyrolens_core::synth::motion::MotionPreset;
    use gyrolens_core::synth::truth::Stabilizer;
    std::fs::create_dir_all(dir).unwrap();
    let none = Stabilizer::Fixed {
        x_px: 0.0,
        y_px: 0.0,
        roll_deg: 0.0,
    };
    let mut config = RenderConfig {
        noise_sigma: 2.0,
        ..RenderConfig::default()
    };
    config.synth.frames = 30;
    config.synth.fps = 30.0;
    config.synth.width = 640;
    config.synth.height = 360;
    config.synth.readout_us = 20_000.0;
    config.synth.motion = MotionPreset::Vibration {
        hz: 0.5,
        amplitude_deg: 20.0,
    };
    config.synth.ois = none;
    config.synth.ibis = none;
    config.scene.texture = false;
    config.scene.targets = vec![Target::parse("chessboard:9x6:30mm:0.4").unwrap()];
    let clip = dir.join("rolling.mp4");
    let video = VideoSettings {
        crf: 0,
        ..VideoSettings::default()
    };
    write_clip(&config, &clip, None, video, &mut |_, _| {}).unwrap();
    clip
}

#[test]
fn a_rolling_shutter_video_gives_its_readout_shown_and_exported() {
    let dir = std::env::temp_dir().join(format!("gyrolens-gui-rolling-{}", std::process::id()));
    let clip = rolling_video(&dir);
    let mut h = workbench();
    {
        let c = &mut h.state_mut().workbench.calibrator;
        c.input_entry = clip.display().to_string();
        c.square_entry = "30mm".into();
    }
    // Auto: the clip's header states a readout, so it is fitted.
    h.get_by_label("auto");
    h.get_by_label("Calibrate").click();
    h.run_steps(2);
    h.state_mut().workbench.calibrator.finish();
    h.run_steps(3);
    let c = &h.state().workbench.calibrator;
    assert!(c.error.is_none(), "{:?}", c.error);
    // In the section and in the report's lines.
    let lines: Vec<String> = h
        .get_all_by_label_contains("rolling shutter: readout ")
        .map(|n| {
            n.accesskit_node()
                .value()
                .unwrap_or_default()
                .trim()
                .to_string()
        })
        .collect();
    assert_eq!(lines.len(), 2, "{lines:?}");
    let line = &lines[0];
    let ms: f64 = line
        .trim_start_matches("rolling shutter: readout ")
        .split(' ')
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN);
    assert!((ms - 20.0).abs() < 0.2, "{line}");
    h.get_by_label_contains("runs of consecutive frames");

    let profile = dir.join("rolling.json");
    h.state_mut().workbench.calibrator.export_entry = profile.display().to_string();
    h.get_by_label("Export profile").click();
    h.run_steps(2);
    h.get_by_label_contains(" ms as measured)");
    let written = LensProfile::from_json(&std::fs::read_to_string(&profile).unwrap()).unwrap();
    let readout = written.frame_readout_time.flatten().unwrap_or(f64::NAN);
    assert!((readout - 20.0).abs() < 0.2, "{readout} ms");
    assert_eq!(
        written.frame_readout_direction,
        Some(Some("TopToBottom".into()))
    );

    // Off: nothing is measured, and the export says the readout written is
    // the clip header's.
    h.get_by_label("off").click();
    h.get_by_label("Calibrate").click();
    h.run_steps(2);
    h.state_mut().workbench.calibrator.finish();
    h.run_steps(3);
    assert!(
        h.query_all_by_label_contains("rolling shutter: readout ")
            .next()
            .is_none()
    );
    h.get_by_label("Export profile").click();
    h.run_steps(2);
    h.get_by_label_contains("readout 20.000 ms from the clip's header)");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_board_that_does_not_parse_is_named() {
    let mut h = workbench();
    {
        let c = &mut h.state_mut().workbench.calibrator;
        c.input_entry = "/".into();
        c.board_entry = "9".into();
    }
    h.get_by_label("Calibrate").click();
    h.run_steps(2);
    let error = h
        .state()
        .workbench
        .calibrator
        .error
        .clone()
        .unwrap_or_default();
    assert!(error.contains('9'), "{error}");
    assert!(h.state().workbench.calibrator.job.is_none());
}

#[test]
fn an_empty_input_asks_for_a_folder_or_a_video() {
    let mut h = workbench();
    h.get_by_label("Calibrate").click();
    h.run_steps(2);
    h.get_by_label("type a folder of stills or a video of the board");
    assert!(h.state().workbench.calibrator.job.is_none());
}
