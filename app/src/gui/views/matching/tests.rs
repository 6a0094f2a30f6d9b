//! The matching view driven through the real app: it measures the demo's frame
//! and the next, the numbers it shows are `core::dic`'s for those frames, and a
//! hovered point shows its match.

use egui_kittest::kittest::Queryable as _;
use gyrolens_core::dic::field::{FieldSummary, grid_points, match_field};
use gyrolens_core::dic::matcher::{Prepared, Settings as MatchSettings};
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::media::frames::DecoderPreference;

use crate::gui::screenshot::settle;
use crate::gui::state::document::{DEMO_CLIP, Source};
use crate::gui::state::settings::{Mode, Settings};
use crate::gui::tests::app;

fn matching_app(frame: usize) -> egui_kittest::Harness<'static, crate::gui::app::GyrolensApp> {
    let settings = Settings {
        mode: Mode::Matching,
        decoder: DecoderPreference::BuiltIn,
        ..Settings::default()
    };
    let mut h = app(Source::Demo, settings);
    h.state_mut().selection.frame = frame;
    settle(&mut h);
    h
}

/// The demo's frames `frame` and `frame + 1` (0-based), grey, by the built-in decoder.
fn demo_pair(frame: usize) -> (Prepared, Prepared) {
    let clip = gyrolens_core::clip::Clip::read("demo.mp4", &DEMO_CLIP, &mut |_| {}).unwrap();
    let track = clip.video.as_ref().unwrap().track_index;
    let grey = |n| {
        let yuv =
            gyrolens_core::media::h264::decode_frame(&DEMO_CLIP, &clip.movie, track, n).unwrap();
        Prepared::new(GrayImage::from_rgba(&yuv.to_rgba()))
    };
    (grey(frame), grey(frame + 1))
}

#[test]
fn the_view_shows_core_s_field_between_the_frame_and_the_next() {
    let h = matching_app(9);
    let shown = h.state().matching.field().expect("a field is measured");
    let (a, b) = demo_pair(9);
    let settings = MatchSettings::default();
    let points = grid_points(a.image.width, a.image.height, 32, &settings);
    let expected = match_field(&a, &b, &points, |_| [0, 0], &settings);
    assert_eq!(shown, &expected[..], "the view's field is core's");
    let summary = FieldSummary::of(&expected);
    // The demo films a chessboard: its repeated squares and straight edges are
    // rejected (ambiguous, aperture); the rest matches.
    assert!(summary.matched * 10 >= summary.points * 6, "{summary:?}");
    h.get_by_label_contains("Frame 10 to frame 11");
    h.get_by_label_contains(&format!(
        "{} of {} points matched",
        summary.matched, summary.points
    ));
}

#[test]
fn hovering_a_point_shows_its_numbers_and_a_rejection_its_reason() {
    let mut h = matching_app(9);
    let field = h.state().matching.field().unwrap().to_vec();
    let (i, matched) = field
        .iter()
        .enumerate()
        .find(|(_, f)| f.result.is_ok())
        .expect("a matched point");
    let at = |f: &gyrolens_core::dic::field::FieldPoint| [f.point[0] as f64, f.point[1] as f64];
    let p = h.state().matching.screen_position(at(matched)).unwrap();
    h.hover_at(p);
    h.run_steps(2);
    assert_eq!(h.state().matching.hovered, Some(i));
    let m = matched.result.as_ref().unwrap();
    let line = format!(
        "d        ({:+.4}, {:+.4}) px",
        m.displacement[0], m.displacement[1]
    );
    assert!(
        h.query_all_by_label_contains(&line).count() >= 1,
        "the readout shows {line}"
    );
    if let Some(rejected) = field.iter().find(|f| f.result.is_err()) {
        let p = h.state().matching.screen_position(at(rejected)).unwrap();
        h.hover_at(p);
        h.run_steps(2);
        let reason = rejected.result.as_ref().unwrap_err().to_string();
        assert!(
            h.query_all_by_label_contains(&reason).count() >= 1,
            "{reason}"
        );
    }
}

#[test]
fn a_new_grid_is_measured_and_the_last_frame_says_why_it_has_no_field() {
    let mut h = matching_app(9);
    let before = h.state().matching.field().unwrap().len();
    h.state_mut().matching.grid = 64;
    settle(&mut h);
    let after = h.state().matching.field().unwrap().len();
    assert!(after * 3 < before, "{before} → {after} points");
    h.state_mut().selection.frame = 89;
    settle(&mut h);
    assert!(h.state().matching.field().is_none());
    assert!(
        h.query_all_by_label_contains("frame 90 is the last of 90")
            .count()
            >= 1,
        "the view says why there is no field"
    );
}
