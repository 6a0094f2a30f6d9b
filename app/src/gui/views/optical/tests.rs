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
    let v = h
        .state()
        .optical
        .verified()
        .expect("the second clip verified");
    assert_eq!(v.key.source, second);
}
