//! The optical check driven through the real app on the demo clip: it runs in
//! the background, shows core's verification of the clip, and a click on a
//! window selects its first frame.

use egui_kittest::kittest::Queryable as _;
use gyrolens_core::media::frames::DecoderPreference;

use crate::gui::screenshot::settle;
use crate::gui::state::document::Source;
use crate::gui::state::settings::{Mode, Settings};
use crate::gui::tests::{app, workspace_file};

#[test]
fn the_view_shows_the_demo_verified_and_a_window_selects_its_frame() {
    let settings = Settings {
        mode: Mode::Optical,
        decoder: DecoderPreference::BuiltIn,
        ..Settings::default()
    };
    let mut h = app(Source::Demo, settings);
    h.state_mut().selection.frame = 60;
    // Nothing starts by itself: the check is asked for.
    settle(&mut h);
    assert!(!h.state().optical.busy() && h.state().optical.verified().is_none());
    h.get_by_label_contains("all 89 frame pairs of 640×360");
    h.get_by_label("Check every frame pair").click();
    h.run_steps(2);
    settle(&mut h);
    let v = h.state().optical.verified().expect("a verification");
    let report = &v.report;
    assert_eq!(report.frames, (1, 90));
    assert_eq!(report.ranking.scores[0].mapping.to_string(), "XYZ");
    let offset = report.offset.as_ref().expect("an offset");
    assert!(
        offset.observable && offset.offset_ms.abs() < 0.3,
        "{offset:?}"
    );
    // One measured rate per frame pair, close to the gyro's.
    assert!(v.pixel_rates.len() > 80, "{}", v.pixel_rates.len());
    assert!(
        v.findings
            .iter()
            .all(|f| f.severity == gyrolens_core::check::Severity::Info),
        "{:?}",
        v.findings
    );
    h.get_by_label("OPTICAL_SUMMARY");
    // The cost curve reads its value under the pointer (past egui's tooltip delay).
    let heading = h
        .get_by_label_contains("Cost against the gyro's lateness")
        .rect();
    h.hover_at(heading.center() + eframe::egui::vec2(0.0, 120.0));
    h.run_steps(45);
    assert!(h.query_all_by_label_contains(" ms late: cost ").count() > 0);
    h.get_by_label("1–46").click();
    h.run_steps(2);
    assert_eq!(h.state().selection.frame, 0);

    // A second clip opened after the first is verified anew; the first's
    // report is never shown for it.
    let second = Source::File(workspace_file("assets/broken.mp4"));
    let ctx = h.ctx.clone();
    h.state_mut().load(&ctx, second.clone());
    h.state_mut().wait_for_load();
    h.run_steps(1);
    assert!(
        h.state()
            .optical
            .verified()
            .is_none_or(|v| v.key.source == second),
        "the demo's report is shown for the second clip"
    );
    settle(&mut h);
    assert!(h.state().optical.verified().is_none(), "checked unasked");
    h.get_by_label("Check every frame pair").click();
    h.run_steps(2);
    settle(&mut h);
    let v = h
        .state()
        .optical
        .verified()
        .expect("the second clip verified");
    assert_eq!(v.key.source, second);
}

#[test]
fn a_check_under_way_is_cancelled_from_another_view_and_a_quick_one_samples() {
    use gyrolens_core::render::RenderConfig;
    use gyrolens_core::render::output::{VideoSettings, write_clip};
    use gyrolens_core::synth::SynthConfig;

    // A 240-frame clip: a quick check matches 6 windows of 15 frames.
    let dir = std::env::temp_dir().join(format!("gyrolens-quick-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("long.mp4");
    let config = RenderConfig {
        synth: SynthConfig {
            frames: 240,
            width: 320,
            height: 180,
            ..SynthConfig::default()
        },
        ..RenderConfig::default()
    };
    write_clip(
        &config,
        &input,
        None,
        VideoSettings::default(),
        &mut |_, _| {},
    )
    .unwrap();
    let settings = Settings {
        mode: Mode::Optical,
        ..Settings::default()
    };
    let mut h = app(Source::File(input.clone()), settings);
    h.run_steps(3);
    h.get_by_label_contains("90 of 239 frame pairs, in 6 windows");
    h.get_by_label("Check every frame pair").click();
    h.run_steps(3);
    assert!(h.state().optical.busy(), "the check started");
    h.get_by_label("Cancel");
    // Left for the Inspect view, the check is said in the status line, and cancelled there.
    h.state_mut().settings.mode = Mode::Inspect;
    h.run_steps(3);
    h.get_by_label_contains("the optical check: ");
    h.get_by_label("Cancel").click();
    h.run_steps(3);
    assert!(!h.state().optical.busy(), "still running after Cancel");
    h.state_mut().settings.mode = Mode::Optical;
    h.run_steps(3);
    h.get_by_label("The last check was cancelled.");
    assert!(h.state().optical.verified().is_none());
    // The quick check: only the sampled windows' pairs are matched.
    h.get_by_label("Quick check").click();
    h.run_steps(2);
    settle(&mut h);
    let v = h.state().optical.verified().expect("a quick check");
    assert_eq!(v.key.depth, super::Depth::Quick);
    assert_eq!(v.report.windows.len(), 6, "{:?}", v.report.windows);
    assert!(v.pixel_rates.len() <= 90, "{}", v.pixel_rates.len());
    h.get_by_label("Quick check again");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_corrections_found_are_ticked_and_written_into_a_corrected_clip() {
    use gyrolens_core::clip::Clip;
    use gyrolens_core::render::RenderConfig;
    use gyrolens_core::render::output::{VideoSettings, write_clip};
    use gyrolens_core::synth::SynthConfig;
    use gyrolens_core::synth::faults::{Fault, Faults};

    let dir = std::env::temp_dir().join(format!("gyrolens-fix-view-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("late.mp4");
    let config = RenderConfig {
        synth: SynthConfig {
            frames: 45,
            width: 320,
            height: 240,
            faults: Faults::new(vec![Fault::GyroOffsetMs(4.0), Fault::OisSign]).unwrap(),
            ..SynthConfig::default()
        },
        ..RenderConfig::default()
    };
    let video = VideoSettings {
        crf: 1,
        ..VideoSettings::default()
    };
    write_clip(&config, &input, None, video, &mut |_, _| {}).unwrap();
    let settings = Settings {
        mode: Mode::Optical,
        ..Settings::default()
    };
    let mut h = app(Source::File(input.clone()), settings);
    h.run_steps(2);
    h.get_by_label("Check every frame pair").click();
    h.run_steps(2);
    settle(&mut h);
    assert!(h.state().optical.verified().is_some(), "verified");
    // Both faults offered; the OIS's left out.
    let items = gyrolens_core::fix::corrections::Corrections::from_report(
        &h.state().optical.verified().unwrap().report,
    )
    .items();
    let label = |name: &str| {
        items
            .iter()
            .find(|i| i.0.name() == name)
            .map(|i| i.1.clone())
            .unwrap_or_else(|| panic!("no {name} correction in {items:?}"))
    };
    h.get_by_label(&label("clock"));
    let offset = h
        .state()
        .optical
        .verified()
        .and_then(|v| v.report.offset.clone())
        .unwrap();
    assert!(
        (offset.offset_ms - 4.0).abs() < 4.0 * offset.sigma_ms,
        "{offset:?}"
    );
    h.get_by_label(&label("ois")).click();
    h.run_steps(2);
    let output = dir.join("late.fixed.mp4");
    assert_eq!(h.state().optical.fix_output, output.display().to_string());
    h.get_by_label("Write corrected clip").click();
    // Written off the UI thread; the notice comes when it is done.
    settle(&mut h);
    let notice = h.state().notice.clone().unwrap_or_default();
    assert!(notice.starts_with("wrote "), "{notice}");
    let read = |p: &std::path::Path| Clip::open(p, &mut |_| {}).unwrap();
    let (before, after) = (read(&input), read(&output));
    let shift = before.streams.imu.time_us[10] - after.streams.imu.time_us[10];
    assert!(
        (shift - offset.offset_ms * 1e3).abs() < 0.01,
        "restamped by {shift} µs, measured {offset:?}"
    );
    assert_eq!(
        before.streams.ois.values, after.streams.ois.values,
        "the OIS was left out"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
