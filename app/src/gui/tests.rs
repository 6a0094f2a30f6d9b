//! The real app driven through egui_kittest by its widgets' labels, and image
//! snapshots of its main views rendered with wgpu on a software adapter.

use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable as _};

use super::app::GyrolensApp;
use super::screenshot::{SIZE, View, harness};
use super::state::command::Command;
use crate::gui::state::document::Source;
use crate::gui::state::settings::{LeftTab, Settings};

pub(crate) fn workspace_file(path: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

/// The app without a renderer (no GPU needed), loaded and settled.
pub(crate) fn app(source: Source, settings: Settings) -> Harness<'static, GyrolensApp> {
    let mut h = Harness::builder()
        .with_size(eframe::egui::Vec2::from(SIZE))
        .build_eframe(move |cc| GyrolensApp::new(&cc.egui_ctx, settings, source));
    h.state_mut().wait_for_load();
    h.run_steps(3);
    h
}

#[test]
fn it_opens_on_the_demo_clip() {
    let h = app(Source::Demo, Settings::default());
    let doc = h.state().doc.as_ref().expect("the demo clip loads");
    assert_eq!(doc.clip.frames.len(), 90);
    h.get_by_label("Gyroscope");
    h.get_by_label("Frame inspector");
    h.get_by_label_contains("Frame 1 of 90");
    assert!(h.state().error.is_none());
}

#[test]
fn the_frame_selector_moves_the_cursor() {
    let mut h = app(Source::Demo, Settings::default());
    h.get_by_label(">").click();
    h.run_steps(2);
    assert_eq!(h.state().selection.frame, 1);
    h.get_by_label_contains("t = 0.033 s");
    h.get_by_label_contains("Frame 2 of 90");
    h.key_press(eframe::egui::Key::ArrowRight);
    h.run_steps(2);
    assert_eq!(h.state().selection.frame, 2);
    h.get_by_label("<").click();
    h.run_steps(2);
    assert_eq!(h.state().selection.frame, 1);
}

#[test]
fn every_arrow_press_moves_one_frame() {
    let mut h = app(Source::Demo, Settings::default());
    for _ in 0..3 {
        h.key_press(eframe::egui::Key::ArrowRight);
    }
    h.run_steps(2);
    assert_eq!(h.state().selection.frame, 3);
    h.key_press(eframe::egui::Key::ArrowLeft);
    h.key_press(eframe::egui::Key::ArrowLeft);
    h.run_steps(2);
    assert_eq!(h.state().selection.frame, 1);
}

#[test]
fn the_position_box_takes_units_and_says_what_it_cannot_reach() {
    let mut h = app(Source::Demo, Settings::default());
    let go = |h: &mut Harness<'static, GyrolensApp>, text: &str| {
        let entry = || eframe::egui::accesskit::Role::TextInput;
        h.get_by_role(entry()).focus();
        h.run_steps(1);
        // Select what the box holds, so that the typing replaces it.
        h.key_press_modifiers(eframe::egui::Modifiers::COMMAND, eframe::egui::Key::A);
        h.run_steps(1);
        h.get_by_role(entry()).type_text(text);
        h.run_steps(1);
        h.key_press(eframe::egui::Key::Enter);
        h.run_steps(3);
    };
    go(&mut h, "1500ms");
    assert_eq!(h.state().selection.frame, 45);
    go(&mut h, "999");
    h.get_by_label_contains("frame 999 is past the last frame, 90");
    assert_eq!(h.state().selection.frame, 45);
}

#[test]
fn clicking_a_finding_selects_its_frame_and_field() {
    let settings = Settings {
        left_tab: LeftTab::Findings,
        ..Settings::default()
    };
    let mut h = app(Source::File(workspace_file("assets/broken.mp4")), settings);
    assert!(h.state().doc.as_ref().unwrap().report.findings.len() > 5);
    h.get_by_label_contains("FRAME_NUMBER_NOT_CONSECUTIVE (2)");
    h.get_by_label_contains("frame 21, sample 20, frame.frame_number")
        .click();
    h.run_steps(3);
    assert_eq!(h.state().selection.frame, 20);
    let marked = h
        .state()
        .selection
        .marked_us
        .expect("the finding's time is marked on the timelines");
    assert!((marked - 1_666_666.67).abs() < 1.0, "{marked}");
    assert_eq!(
        h.state().selection.target.as_deref(),
        Some(&["frameNumber".to_owned()][..])
    );
    h.get_by_label_contains("Frame 21 of 90");
    h.get_by_label("frameNumber: 40");
}

#[test]
fn a_frames_samples_show_as_a_table_with_their_offsets() {
    let mut h = app(Source::Demo, Settings::default());
    // A target inside the samples opens their list (as a finding's click does).
    h.state_mut().selection.target = Some(vec!["imu".into(), "3".into(), "gyroscopeX".into()]);
    h.run_steps(3);
    h.get_by_label_contains("imu [");
    h.get_by_label("Δt µs");
    h.get_by_label("gyroscopeX\ndeg/s");
    h.get_by_label("sampleTimestampUs\nµs");
}

#[test]
fn small_windows_wrap_their_side_panels_rows_instead_of_cutting_them() {
    use crate::gui::state::settings::Mode;
    // 800×600: every button of the side panels' rows lies inside its panel.
    for mode in [
        Mode::Preview,
        Mode::Workbench,
        Mode::Optical,
        Mode::Matching,
    ] {
        let mut h = app_sized([800.0, 600.0]);
        h.state_mut().settings.mode = mode;
        if mode == Mode::Preview {
            h.state_mut().preview.stabilized.on = true;
            h.state_mut().preview.stabilized.smooth = true;
        }
        h.run_steps(4);
        let panel = h.ctx.content_rect().width() * 0.34 + 1.0;
        // Sliders (with their value boxes) too.
        for node in h.query_all_by_role(eframe::egui::accesskit::Role::Slider) {
            let r = node.rect();
            if r.left() < panel {
                assert!(
                    r.right() <= panel,
                    "{mode:?}: a slider ends at {}",
                    r.right()
                );
            }
        }
        for name in [
            "Browse…",
            "Show",
            "Load profile",
            "Scan",
            "Folder…",
            "Check every frame pair",
            "lock here",
        ] {
            for node in h.query_all_by_label(name) {
                let r = node.rect();
                assert!(
                    r.right() <= panel,
                    "{mode:?}: {name:?} ends at {} of a {panel} point panel",
                    r.right()
                );
            }
        }
    }
}

#[test]
fn shifts_in_pixels_say_why_they_are_missing() {
    let settings = Settings {
        shifts_in_px: true,
        ..Settings::default()
    };
    let h = app(Source::File(workspace_file("assets/broken.mp4")), settings);
    h.get_by_label("OIS shift (px)");
    h.get_by_label("IBIS shift (px)");
    let notes = h
        .query_all_by_label_contains("not shown in pixels: the header's pixel_pitch_y_nm is unset")
        .count();
    assert_eq!(notes, 2, "one note for OIS, one for IBIS");
}

#[test]
fn hiding_a_plot_hides_it() {
    let mut h = app(Source::Demo, Settings::default());
    let before = h.query_all_by_label("Accelerometer").count();
    assert_eq!(before, 1);
    h.get_by_label("Plots").click();
    h.run_steps(2);
    h.get_by_role_and_label(eframe::egui::accesskit::Role::CheckBox, "Accelerometer")
        .click();
    h.run_steps(2);
    assert!(h.state().settings.plot("accel").hidden);
    h.key_press(eframe::egui::Key::Escape);
    h.run_steps(2);
    assert_eq!(
        h.query_all_by_label("Accelerometer").count(),
        0,
        "the plot's title is gone"
    );
    assert!(
        h.query_all_by_label("Gyroscope").count() >= 1,
        "other plots stay"
    );
}

#[test]
fn zooming_a_plot_narrows_the_shared_time_window() {
    let mut h = app(Source::Demo, Settings::default());
    let full = h.state().timeline_window().expect("a visible window");
    zoom_in(&mut h);
    let zoomed = h.state().timeline_window().expect("a visible window");
    assert!(
        zoomed.1 - zoomed.0 < 0.5 * (full.1 - full.0),
        "{full:?} → {zoomed:?}"
    );
}

/// Scrolls the wheel `lines` over the gyroscope plot with `modifiers`, three times.
fn wheel(h: &mut Harness<'static, GyrolensApp>, lines: f32, modifiers: eframe::egui::Modifiers) {
    let over_gyro = h.get_by_label("Gyroscope").rect().center() + eframe::egui::vec2(200.0, 60.0);
    for _ in 0..3 {
        h.hover_at(over_gyro);
        h.event(eframe::egui::Event::MouseWheel {
            unit: eframe::egui::MouseWheelUnit::Line,
            delta: eframe::egui::vec2(0.0, lines),
            phase: eframe::egui::TouchPhase::Move,
            modifiers,
            source: eframe::egui::MouseWheelSource::Wheel,
        });
        h.run_steps(2);
    }
}

#[test]
fn the_wheel_scrolls_the_column_and_shift_wheel_pans_time() {
    let mut h = app(Source::Demo, Settings::default());
    zoom_in(&mut h);
    h.run_steps(30);
    let zoomed = h.state().timeline_window().expect("a visible window");
    wheel(&mut h, -3.0, eframe::egui::Modifiers::SHIFT);
    h.run_steps(30);
    let panned = h.state().timeline_window().expect("a visible window");
    let width = |w: (f64, f64)| w.1 - w.0;
    assert!(
        (width(panned) - width(zoomed)).abs() < 1e-6 * width(zoomed),
        "{zoomed:?} → {panned:?}"
    );
    assert!(
        (panned.0 - zoomed.0).abs() > 0.05 * width(zoomed),
        "Shift+wheel did not pan time: {zoomed:?} → {panned:?}"
    );
    let top = h.get_by_label("Magnetometer").rect().top();
    wheel(&mut h, -3.0, eframe::egui::Modifiers::NONE);
    let scrolled = h.state().timeline_window().expect("a visible window");
    assert_eq!(scrolled, panned, "the plain wheel moved the time window");
    let moved = h.get_by_label("Magnetometer").rect().top();
    assert!(
        moved < top - 20.0,
        "the column did not scroll: {top} → {moved}"
    );
}

#[test]
fn another_file_opens_unzoomed_and_unmarked() {
    let broken = workspace_file("assets/broken.mp4");
    let fresh = app(Source::File(broken.clone()), Settings::default());
    let full = fresh.state().timeline_window().expect("a visible window");
    let mut h = app(Source::Demo, Settings::default());
    zoom_in(&mut h);
    h.state_mut().selection.marked_us = Some(1.0e6);
    h.state_mut().apply_command(Command::Open(broken));
    h.state_mut().wait_for_load();
    h.run_steps(3);
    let window = h.state().timeline_window().expect("a visible window");
    // The whole clip, as a fresh window shows it (the layouts differ by a few px).
    assert!(
        window.0 <= full.0 + 0.01 * (full.1 - full.0)
            && window.1 >= full.1 - 0.01 * (full.1 - full.0),
        "{window:?} is not the whole clip {full:?}"
    );
    assert_eq!(h.state().selection.marked_us, None);
}

/// Ctrl+scrolls over the gyroscope plot until a handful of frames fill the timelines.
fn zoom_in(h: &mut Harness<'static, GyrolensApp>) {
    let over_gyro = h.get_by_label("Gyroscope").rect().center() + eframe::egui::vec2(200.0, 60.0);
    for _ in 0..5 {
        h.hover_at(over_gyro);
        h.event(eframe::egui::Event::MouseWheel {
            unit: eframe::egui::MouseWheelUnit::Line,
            delta: eframe::egui::vec2(0.0, 3.0),
            phase: eframe::egui::TouchPhase::Move,
            modifiers: eframe::egui::Modifiers::COMMAND,
            source: eframe::egui::MouseWheelSource::Wheel,
        });
        h.run_steps(2);
    }
}

#[test]
fn a_broken_file_shows_an_error_in_the_window() {
    let dir = std::env::temp_dir().join(format!("gyrolens-gui-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("not-a-movie.mp4");
    std::fs::write(&path, b"this is not an mp4 file at all").unwrap();
    let h = app(Source::File(path), Settings::default());
    assert!(h.state().doc.is_none());
    h.get_by_label_contains("Could not open the file");
    h.get_by_label_contains("this looks like a text file, not an MP4/MOV movie");
}

#[test]
fn recent_files_remember_what_was_opened() {
    let path = workspace_file("assets/broken.mp4");
    let h = app(Source::File(path.clone()), Settings::default());
    assert_eq!(h.state().settings.recent.first(), Some(&path));
    let json = serde_json::to_string(&h.state().settings).unwrap();
    let back: Settings = serde_json::from_str(&json).unwrap();
    assert_eq!(back, h.state().settings);
}

/// A wgpu device when an adapter can be had here; image tests skip without
/// one, but never on CI, where `.ci/run` installs Mesa's software rasterizer.
pub(crate) fn render_state() -> Option<eframe::egui_wgpu::RenderState> {
    match crate::gpu::device::open(crate::gpu::device::Preference::Software) {
        Ok(state) => Some(state),
        Err(e) => {
            assert!(
                std::env::var_os("CI").is_none(),
                "no wgpu adapter on CI ({e}): install mesa-vulkan-drivers and libvulkan1"
            );
            println!("notice: {e} on this machine; the image tests are skipped");
            None
        }
    }
}

/// How closely a snapshot must match on the adapter in use. The references
/// are drawn by Mesa's lavapipe (Vulkan, what `.ci/run` installs); llvmpipe
/// through OpenGL rasterizes a few pixels of thin dashed lines differently
/// (21 of the workbench's 1.3 million), so it may miss on a few dozen.
fn snapshot_options(state: &eframe::egui_wgpu::RenderState) -> egui_kittest::SnapshotOptions {
    let options = egui_kittest::SnapshotOptions::new();
    match state.adapter.get_info().backend {
        eframe::wgpu::Backend::Gl => options.max_failed_pixels(64),
        _ => options,
    }
}

/// Compares the harness's picture with the reference `app/tests/snapshots/NAME.png`
/// in a copy under `target/snapshots/`, so that the failure images (`.diff.png`,
/// `.new.png`) land there and not in the source tree; with `UPDATE_SNAPSHOTS`
/// set, the new picture becomes the reference.
fn check_snapshot(
    h: &mut egui_kittest::Harness<'_, GyrolensApp>,
    name: &str,
    options: &egui_kittest::SnapshotOptions,
    results: &mut egui_kittest::SnapshotResults,
) {
    let reference = workspace_file(&format!("app/tests/snapshots/{name}.png"));
    let work = std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(|| workspace_file("target"), std::path::PathBuf::from)
        .join("snapshots");
    std::fs::create_dir_all(&work).expect("target/snapshots");
    let copy = work.join(format!("{name}.png"));
    if reference.exists() {
        std::fs::copy(&reference, &copy).expect("the reference copied");
    }
    let options = options.clone().output_path(&work);
    results.add(h.try_snapshot_options(name, &options));
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() && copy.exists() {
        std::fs::copy(&copy, &reference).expect("the reference updated");
    }
}

#[test]
fn snapshots_of_the_main_views() {
    let Some(state) = render_state() else {
        return;
    };
    let options = snapshot_options(&state);
    let mut results = egui_kittest::SnapshotResults::new();
    for (name, source, view) in [
        ("overview", Source::Demo, View::Overview),
        ("timelines", Source::Demo, View::Timelines),
        ("rolling_shutter", Source::Demo, View::RollingShutter),
        ("preview", Source::Demo, View::Preview),
        ("stabilized", Source::Demo, View::Stabilized),
        ("workbench", Source::Demo, View::Workbench),
        ("matching", Source::Demo, View::Matching),
        ("optical", Source::Demo, View::Optical),
        ("calibration", Source::Demo, View::Calibration),
        (
            "findings",
            Source::File(workspace_file("assets/broken.mp4")),
            View::Findings,
        ),
    ] {
        let mut h = harness(source, view, 9);
        check_snapshot(&mut h, name, &options, &mut results);
    }
    // Zoomed in: frame boundaries, readout and exposure windows appear.
    let mut h = harness(Source::Demo, View::Timelines, 9);
    zoom_in(&mut h);
    check_snapshot(&mut h, "timelines_zoomed", &options, &mut results);
}

/// The hover text of the plot titled `title` with the pointer held over it.
fn hover_text(h: &mut Harness<'static, GyrolensApp>, title: &str) -> String {
    let over = h.get_by_label(title).rect().center() + eframe::egui::vec2(200.0, 60.0);
    for _ in 0..4 {
        h.hover_at(over);
        h.run_steps(2);
    }
    h.get_by_label_contains("Gyroscope at ")
        .accesskit_node()
        .label()
        .unwrap_or_default()
}

#[test]
fn hovering_a_plot_reads_every_series_at_the_pointer_with_its_unit() {
    let mut h = app(Source::Demo, Settings::default());
    let text = hover_text(&mut h, "Gyroscope");
    for part in ["x ", ", y ", ", z ", " deg/s"] {
        assert!(text.contains(part), "{text:?} lacks {part:?}");
    }
}

#[test]
fn an_integrated_gyro_is_titled_and_measured_as_an_angle() {
    let mut h = app(Source::Demo, Settings::default());
    h.state_mut().apply_command(Command::SetTransform(
        "gyro",
        crate::gui::state::settings::Transform::Integral,
    ));
    h.run_steps(3);
    let text = hover_text(&mut h, "Gyroscope, integral");
    assert!(text.ends_with(" deg"), "{text:?}");
}

#[test]
fn the_plots_menu_stays_open_while_boxes_are_ticked() {
    use eframe::egui::accesskit::Role;
    let mut h = app(Source::Demo, Settings::default());
    h.get_by_label("Plots").click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::CheckBox, "Accelerometer")
        .click();
    h.run_steps(2);
    h.get_by_role_and_label(Role::CheckBox, "Magnetometer")
        .click();
    h.run_steps(2);
    assert!(h.state().settings.plot("accel").hidden);
    assert!(h.state().settings.plot("mag").hidden);
}

/// Opens the context menu of the plot titled `title`.
fn open_plot_menu(h: &mut Harness<'static, GyrolensApp>, title: &str) {
    use eframe::egui::{Event, Modifiers, PointerButton};
    let over = h.get_by_label(title).rect().center() + eframe::egui::vec2(200.0, 60.0);
    h.hover_at(over);
    for pressed in [true, false] {
        h.event(Event::PointerButton {
            pos: over,
            button: PointerButton::Secondary,
            pressed,
            modifiers: Modifiers::NONE,
        });
    }
    h.run_steps(3);
}

#[test]
fn a_plot_menu_stays_open_while_its_offset_is_typed() {
    use eframe::egui::{Event, Key, Modifiers};
    let mut h = app(Source::Demo, Settings::default());
    open_plot_menu(&mut h, "Gyroscope");
    h.get_by_label("Derivative (per s)").click();
    h.run_steps(3);
    h.get_by_role_and_label(
        eframe::egui::accesskit::Role::SpinButton,
        "Time offset vs frames (ms)",
    )
    .click();
    h.run_steps(2);
    h.key_press_modifiers(Modifiers::COMMAND, Key::A);
    h.event(Event::Text("12.5".into()));
    h.key_press(Key::Enter);
    h.run_steps(3);
    let options = h.state().settings.plot("gyro");
    assert_eq!(
        options.transform,
        crate::gui::state::settings::Transform::Derivative
    );
    assert_eq!(options.offset_ms, 12.5);
}

#[test]
fn csv_exports_go_to_a_typed_folder_without_a_dialog() {
    let dir = std::env::temp_dir().join(format!("gyrolens-export-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut h = app(Source::Demo, Settings::default());
    h.get_by_label("Export").click();
    h.run_steps(2);
    h.state_mut().export_entry = dir.display().to_string();
    h.run_steps(1);
    h.get_by_label("Data as CSV").click();
    h.run_steps(3);
    let notice = h.state().notice.clone().unwrap_or_default();
    assert!(notice.starts_with("wrote 8 CSV files"), "{notice}");
    let imu = std::fs::read_to_string(dir.join("imu.csv")).expect("imu.csv");
    assert!(imu.lines().count() > 100, "{} lines", imu.lines().count());
}

#[test]
fn the_timelines_png_goes_to_a_typed_file_with_the_file_name_on_it() {
    if render_state().is_none() {
        return;
    }
    let path = std::env::temp_dir().join(format!("gyrolens-export-{}.png", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let mut h = harness(Source::Demo, View::Timelines, 0);
    // In the toolbar and over the timelines (inside the exported picture).
    assert_eq!(h.query_all_by_label("demo.mp4 (bundled)").count(), 2);
    h.state_mut().export_entry = path.display().to_string();
    h.state_mut().png_width = 1200;
    // The pointer over a plot: its crosshair must not be drawn into the picture.
    let over = h.get_by_label("Gyroscope").rect().center() + eframe::egui::vec2(200.0, 60.0);
    h.hover_at(over);
    h.run_steps(2);
    h.get_by_label("Export").click();
    h.run_steps(2);
    h.get_by_label("Timelines as PNG").click();
    for _ in 0..600 {
        h.run_steps(1);
        if h.state()
            .notice
            .as_deref()
            .is_some_and(|n| !n.starts_with("drawing"))
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let png = gyrolens_core::images::rgba::RgbaImage::read_png(&path)
        .unwrap_or_else(|e| panic!("{e}; the app says {:?}", h.state().notice));
    // The chosen width, and the whole stack: taller than the 900-point window
    // that scrolls it.
    assert_eq!(png.width, 1200, "{}×{}", png.width, png.height);
    assert!(png.height > 900, "{}×{}", png.width, png.height);
    let notice = h.state().notice.clone().unwrap_or_default();
    assert!(notice.contains("(1200×"), "{notice}");
    let _ = std::fs::copy(
        &path,
        std::env::temp_dir().join("gyrolens-last-timelines.png"),
    );
    let _ = std::fs::remove_file(&path);
}

#[test]
fn the_findings_panel_reads_as_the_report_and_filters_by_severity() {
    use eframe::egui::accesskit::Role;
    let settings = Settings {
        left_tab: LeftTab::Findings,
        ..Settings::default()
    };
    let mut h = app(Source::File(workspace_file("assets/broken.mp4")), settings);
    h.get_by_label("Measured vs declared");
    h.get_by_label("readout time");
    h.get_by_label_contains(
        "Spec: CameraMetadata.pixel_pitch_y_nm: Required — for square-pixel sensors",
    );
    h.get_by_label_contains("HEADER_REPEATED (1)");
    h.get_by_role_and_label(Role::CheckBox, "7 warnings")
        .click();
    h.run_steps(3);
    assert!(!h.state().inspect.findings_filter.warnings);
    assert_eq!(h.query_all_by_label_contains("HEADER_REPEATED").count(), 0);
    h.get_by_label_contains("PIXEL_PITCH_Y_MISSING (1)");
}

#[test]
fn the_findings_strip_marks_every_placed_finding_and_a_click_shows_it() {
    let mut h = app(
        Source::File(workspace_file("assets/broken.mp4")),
        Settings::default(),
    );
    let label = h.get_by_label_contains("on the time axis)").rect();
    // The strip lies under its title; sweep it from the right (away from
    // frame 1, where the cursor already is) until a tick answers.
    let y = label.bottom() + 20.0;
    let mut found = None;
    for step in 0..400 {
        let x = super::screenshot::SIZE[0] - 20.0 - step as f32 * 6.0;
        h.hover_at(eframe::egui::pos2(x, y));
        h.run_steps(2);
        if let Some(node) = h.query_by_label_contains("(click to show)") {
            found = Some((x, node.accesskit_node().label().unwrap_or_default()));
            break;
        }
    }
    let (x, text) = found.expect("a tick answers the pointer");
    assert!(text.contains(" s since the first frame)"), "{text}");
    h.drag_at(eframe::egui::pos2(x, y));
    h.run_steps(1);
    h.drop_at(eframe::egui::pos2(x, y));
    h.run_steps(3);
    let doc = h.state().doc.as_ref().unwrap();
    let shown = doc
        .report
        .findings
        .iter()
        .find(|f| text.contains(f.code) && text.contains(&f.message))
        .expect("the hover names a finding");
    let frame = shown
        .location
        .frame
        .or_else(|| shown.location.time_us.map(|t| doc.frame_at(t) + 1))
        .unwrap();
    assert!(frame > 1, "{text}");
    assert_eq!(h.state().selection.frame + 1, frame, "{text}");
}

#[test]
fn times_show_since_the_first_frame_and_on_the_camera_clock() {
    let settings = Settings {
        left_tab: LeftTab::Findings,
        ..Settings::default()
    };
    let h = app(Source::File(workspace_file("assets/broken.mp4")), settings);
    // The finding speaks the camera clock; the panel adds the timelines' time.
    h.get_by_label_contains("t=1666667 µs (0.667 s since the first frame)");
    h.get_by_label("camera 1000000 µs");
}

#[test]
fn another_plots_series_and_a_typed_expression_are_overlaid_on_a_plot() {
    use eframe::egui::Key;
    let mut h = app(Source::Demo, Settings::default());
    // The integrated gyro over the quaternions, picked from the menus.
    open_plot_menu(&mut h, "Quaternions");
    h.get_by_label("Add a series from…").click();
    h.run_steps(2);
    h.get_by_role_and_label(eframe::egui::accesskit::Role::Button, "Gyroscope")
        .click();
    h.run_steps(2);
    h.get_by_label("gyro_x, integral").click();
    h.run_steps(3);
    assert_eq!(
        h.state()
            .settings
            .overlays
            .get("quaternions")
            .map(Vec::as_slice),
        Some(&["gyro_x_integral".to_owned()][..])
    );
    // An angle over components: the unit is said, and named in the legend.
    h.get_by_label("gyro_x_integral is in deg, the axis in component");
    // A typed expression in the gyroscope's menu; a wrong one says why.
    h.key_press(Key::Escape);
    h.run_steps(2);
    open_plot_menu(&mut h, "Gyroscope");
    let typed = |h: &mut Harness<'static, GyrolensApp>, text: &str| {
        let entry =
            h.get_by_role_and_label(eframe::egui::accesskit::Role::TextInput, "Derived series");
        entry.focus();
        h.run_steps(1);
        // What the box holds is replaced.
        h.key_press_modifiers(eframe::egui::Modifiers::COMMAND, Key::A);
        h.run_steps(1);
        h.get_by_role_and_label(eframe::egui::accesskit::Role::TextInput, "Derived series")
            .type_text(text);
        h.run_steps(1);
        h.get_by_label("Add").click();
        h.run_steps(3);
    };
    typed(&mut h, "gyro_q * 2");
    h.get_by_label_contains("no series is called \"gyro_q\"");
    typed(&mut h, "norm(gyro)");
    assert_eq!(
        h.state().settings.overlays.get("gyro").map(Vec::as_slice),
        Some(&["norm(gyro)".to_owned()][..])
    );
    h.key_press(Key::Escape);
    h.run_steps(2);
    // The gyro's norm is in the gyro's unit: nothing to say.
    assert_eq!(h.query_all_by_label_contains("norm(gyro) is in").count(), 0);
    // The hover reads the overlay: the norm is at least every component.
    let text = hover_text(&mut h, "Gyroscope");
    let value = |name: &str| -> f64 {
        let after = text
            .split(name)
            .nth(1)
            .unwrap_or_else(|| panic!("{name} not in {text:?}"));
        after
            .trim_start()
            .split([',', ' ', ';'])
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let norm = value("norm(gyro) ");
    for axis in ["x ", ", y ", ", z "] {
        assert!(norm + 1e-3 >= value(axis).abs(), "{text}");
    }
}

/// The app in a window `size` points wide and high, loaded and settled.
fn app_sized(size: [f32; 2]) -> Harness<'static, GyrolensApp> {
    let mut h = Harness::builder()
        .with_size(eframe::egui::Vec2::from(size))
        .build_eframe(|cc| GyrolensApp::new(&cc.egui_ctx, Settings::default(), Source::Demo));
    h.state_mut().wait_for_load();
    h.run_steps(4);
    h
}

#[test]
fn side_panels_give_the_plots_room_in_a_small_window() {
    // 1100×700: both panels shrink, the plots keep most of the width.
    let h = app_sized([1100.0, 700.0]);
    let plots_left = h.get_by_label("Gyroscope").rect().left();
    let panel_edge = h.get_by_label("Frame inspector").rect().left();
    assert!(
        panel_edge - plots_left >= 480.0,
        "the plots get {} of 1100 points",
        panel_edge - plots_left
    );
    // 800 wide: one side panel, until the window widens again.
    let mut h = app_sized([800.0, 600.0]);
    assert!(h.state().settings.show_left && !h.state().settings.show_right);
    assert_eq!(h.query_all_by_label("Frame inspector").count(), 0);
    h.set_size(eframe::egui::vec2(1300.0, 800.0));
    h.run_steps(6);
    assert!(h.state().settings.show_right);
    h.get_by_label("Frame inspector");
}

#[test]
fn an_inconsistent_shutter_speed_points_the_inspector_at_its_field() {
    let mut h = app(
        Source::File(workspace_file("assets/broken.mp4")),
        Settings::default(),
    );
    let i = h
        .state()
        .doc
        .as_ref()
        .unwrap()
        .report
        .findings
        .iter()
        .position(|f| f.code == "EXPOSURE_INCONSISTENT")
        .expect("broken.mp4 has one");
    h.state_mut().apply_command(Command::ShowFinding(i));
    h.run_steps(3);
    assert_eq!(
        h.state().selection.target.as_deref(),
        Some(&["shutterSpeedDenominator".to_owned()][..])
    );
    h.get_by_label("shutterSpeedDenominator: 240");
}

#[test]
fn an_export_never_writes_over_the_file_it_was_read_from() {
    // A clip that happens to be called imu.csv, exported as CSV to its own folder.
    let dir = std::env::temp_dir().join(format!("gyrolens-own-input-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let clip = dir.join("imu.csv");
    std::fs::copy(workspace_file("assets/demo.mp4"), &clip).unwrap();
    let before = std::fs::read(&clip).unwrap();
    let mut h = app(Source::File(clip.clone()), Settings::default());
    h.get_by_label("Export").click();
    h.run_steps(2);
    h.state_mut().export_entry = dir.display().to_string();
    h.run_steps(1);
    h.get_by_label("Data as CSV").click();
    h.run_steps(3);
    let notice = h.state().notice.clone().unwrap_or_default();
    assert!(notice.contains("is an input"), "{notice}");
    assert_eq!(
        std::fs::read(&clip).unwrap(),
        before,
        "the clip is untouched"
    );
}

/// The hover text of the plot headed `heading` (its hover starts with
/// `title`), the pointer `dx` points right of its heading's centre, in a
/// window tall enough to show every plot.
fn hover_text_at(
    h: &mut Harness<'static, GyrolensApp>,
    heading: &str,
    title: &str,
    dx: f32,
) -> String {
    let over = h.get_by_label(heading).rect().center() + eframe::egui::vec2(dx, 60.0);
    for _ in 0..4 {
        h.hover_at(over);
        h.run_steps(2);
    }
    h.get_by_label_contains(&format!("{title} at "))
        .accesskit_node()
        .label()
        .unwrap_or_default()
}

#[test]
fn a_setting_of_one_series_reads_its_value_once_with_its_unit() {
    let mut h = app_sized([1440.0, 3200.0]);
    let text = hover_text_at(&mut h, "ISO", "ISO", 300.0);
    // "ISO at 1.2 s (camera … µs): 100 ISO", never "ISO 100 ISO".
    let value = text.split("): ").nth(1).unwrap_or_default();
    assert!(
        value.ends_with(" ISO") && !value.starts_with("ISO"),
        "{text:?}"
    );
    assert_eq!(value.matches("ISO").count(), 1, "{text:?}");
}

#[test]
fn a_derived_series_carries_the_unit_its_expression_has() {
    use eframe::egui::Key;
    use eframe::egui::accesskit::Role;
    let mut h = app(Source::Demo, Settings::default());
    open_plot_menu(&mut h, "Gyroscope");
    let typed = |h: &mut Harness<'static, GyrolensApp>, text: &str| {
        h.get_by_role_and_label(Role::TextInput, "Derived series")
            .focus();
        h.run_steps(1);
        h.key_press_modifiers(eframe::egui::Modifiers::COMMAND, Key::A);
        h.run_steps(1);
        h.get_by_role_and_label(Role::TextInput, "Derived series")
            .type_text(text);
        h.run_steps(1);
        h.get_by_label("Add").click();
        h.run_steps(3);
    };
    // A wrong name lists every series, the Euler angles and ISO among them.
    typed(&mut h, "gyro_q");
    let error = text_of(&h.get_by_label_contains("no series is called \"gyro_q\""));
    for name in ["euler_roll", "iso", "ois_x", "gyro_z"] {
        assert!(error.contains(name), "{error}");
    }
    typed(&mut h, "gyro_x_integral - euler_roll");
    h.key_press(Key::Escape);
    h.run_steps(2);
    open_plot_menu(&mut h, "Gyroscope");
    typed(&mut h, "gyro_x + accel_x");
    h.key_press(Key::Escape);
    h.run_steps(2);
    h.get_by_label("gyro_x_integral - euler_roll is in deg, the axis in deg/s");
    h.get_by_label("gyro_x + accel_x has no unit (unlike units combined), the axis in deg/s");
    // The legend, above the plot and outside its data, names each with its unit.
    h.get_by_label("- - gyro_x_integral - euler_roll (deg)");
    h.get_by_label("- - gyro_x + accel_x (no unit)");
    assert!(
        h.query_all_by_label("— x").count() >= 3,
        "a legend per plot of axes"
    );
    let text = hover_text(&mut h, "Gyroscope");
    let after = text
        .split("gyro_x_integral - euler_roll ")
        .nth(1)
        .unwrap_or_else(|| panic!("{text:?}"));
    let mut words = after.split([' ', ';']);
    assert!(
        words.next().is_some_and(|v| v.parse::<f64>().is_ok()),
        "{text:?}"
    );
    assert_eq!(words.next(), Some("deg"), "{text:?}");
}

#[test]
fn the_severity_filters_reach_the_findings_strip() {
    use eframe::egui::accesskit::Role;
    let settings = Settings {
        left_tab: LeftTab::Findings,
        ..Settings::default()
    };
    let mut h = app(Source::File(workspace_file("assets/broken.mp4")), settings);
    let placed = |h: &Harness<'static, GyrolensApp>| -> usize {
        let label = text_of(&h.get_by_label_contains("on the time axis)"));
        label
            .trim_start_matches("Findings (")
            .split(' ')
            .next()
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("{label}"))
    };
    let all = placed(&h);
    let report = &h.state().doc.as_ref().unwrap().report;
    let counts = [
        gyrolens_core::check::Severity::Error,
        gyrolens_core::check::Severity::Warning,
        gyrolens_core::check::Severity::Info,
    ]
    .map(|s| report.count(s));
    // Counted in the number they need: never "1 infos".
    assert_eq!(h.query_all_by_label_contains("1 infos").count(), 0);
    let warnings = crate::gui::widgets::words::counted(counts[1], "warning");
    h.get_by_role_and_label(Role::CheckBox, &warnings).click();
    h.run_steps(3);
    let fewer = placed(&h);
    assert!(
        fewer < all,
        "{fewer} of {all} placed with the warnings hidden"
    );
}

/// The text a node shows: its label, or its value when the label is empty.
fn text_of(node: &egui_kittest::Node<'_>) -> String {
    let n = node.accesskit_node();
    n.label()
        .filter(|l| !l.is_empty())
        .or_else(|| n.value())
        .unwrap_or_default()
        .to_string()
}

#[test]
fn a_file_is_opened_by_typing_its_path() {
    use eframe::egui::accesskit::Role;
    let mut h = app(Source::Demo, Settings::default());
    h.get_by_label("Open").click();
    h.run_steps(2);
    let path = workspace_file("assets/broken.mp4");
    h.get_by_role_and_label(Role::TextInput, "file").focus();
    h.run_steps(1);
    h.get_by_role_and_label(Role::TextInput, "file")
        .type_text(&path.display().to_string());
    h.run_steps(1);
    h.get_by_label("Open this file").click();
    h.run_steps(2);
    h.state_mut().wait_for_load();
    h.run_steps(2);
    assert_eq!(
        h.state().doc.as_ref().map(|d| d.source.clone()),
        Some(Source::File(path))
    );
}

#[test]
fn work_left_running_in_another_view_is_said_and_cancelled_from_any_view() {
    use crate::gui::state::settings::Mode;
    // A library scan of 3,000 profiles, started in the workbench.
    let dir = std::env::temp_dir().join(format!("gyrolens-scan-cancel-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let profile = std::fs::read(workspace_file("assets/demo_lens.json")).unwrap();
    for i in 0..3000 {
        std::fs::write(dir.join(format!("p{i:04}.json")), &profile).unwrap();
    }
    let mut h = app(
        Source::Demo,
        Settings {
            mode: Mode::Workbench,
            ..Settings::default()
        },
    );
    let ctx = h.ctx.clone();
    h.state_mut().workbench.library.scan(&ctx, dir.clone());
    assert!(h.state().workbench.busy());
    h.state_mut().settings.mode = Mode::Inspect;
    h.run_steps(3);
    h.get_by_label("the Lens workbench view is still working");
    h.get_by_label("Cancel (Lens workbench)").click();
    h.run_steps(3);
    assert!(!h.state().workbench.busy(), "the scan still runs");
    assert_eq!(
        h.query_all_by_label("the Lens workbench view is still working")
            .count(),
        0
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
