//! The gyro's clock on long rendered clips: windows sampled where the motion
//! fixes the offset (only their frames decoded), the drift measured with an
//! honest σ, a steady clock left a constant.

use std::cell::Cell;

use gyrolens_core::clip::Clip;
use gyrolens_core::fix::apply::apply;
use gyrolens_core::fix::corrections::Corrections;
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::render::Renderer;
use gyrolens_core::verify::clock::ClockKind;
use gyrolens_core::verify::findings::findings;
use gyrolens_core::verify::pipeline::{VerifyReport, VerifySettings, verify_clip};
use gyrolens_testkit::rendered as render_kit;

/// A `seconds` long 320×180 clip with `faults`, verified over `windows`
/// sampled windows; the report and how many frames were decoded.
fn sampled(faults: &[&str], seconds: usize, windows: usize, seed: u64) -> (VerifyReport, usize) {
    sampled_within(
        faults,
        seconds,
        windows,
        seed,
        VerifySettings::default().range_ms,
    )
}

/// [`sampled`], the offset searched within ±`range_ms`.
fn sampled_within(
    faults: &[&str],
    seconds: usize,
    windows: usize,
    seed: u64,
    range_ms: f64,
) -> (VerifyReport, usize) {
    let config = render_kit::config(faults, (320, 180), seconds * 30, seed);
    let clip = render_kit::telemetry_clip(&config, "long.mp4");
    let mut renderer = Renderer::new(&config);
    verify_rendered(&clip, &mut renderer, windows, range_ms)
}

/// `clip` verified over `windows` sampled windows of the renderer's frames;
/// the report and how many frames were decoded.
fn verify_rendered(
    clip: &Clip,
    renderer: &mut Renderer,
    windows: usize,
    range_ms: f64,
) -> (VerifyReport, usize) {
    let decoded = Cell::new(0);
    let report = verify_clip(
        clip,
        &mut |n| {
            decoded.set(decoded.get() + 1);
            Ok(GrayImage::from_rgba(&renderer.render_frame(n)))
        },
        &VerifySettings {
            window_frames: 30,
            sampled_windows: Some(windows),
            range_ms,
            ..VerifySettings::default()
        },
        &mut |_, _| {},
    )
    .unwrap();
    (report, decoded.get())
}

#[test]
fn a_long_drifting_clip_is_measured_from_sampled_windows_alone() {
    // 300 ppm (18 ms/min) over 40 s, 1 ms late at the first frame: 1,200
    // frames, of which 10 windows of 31 are decoded.
    let (r, decoded) = sampled(&["clock_drift_ppm=300", "gyro_offset_ms=1"], 40, 10, 31);
    assert!(decoded <= 10 * 31, "{decoded} frames decoded");
    assert_eq!(r.windows.len(), 10);
    let c = r.clock.as_ref().expect("a clock model");
    assert_eq!(c.kind, ClockKind::Linear, "{c:?}");
    let p = c.first();
    assert!(
        (p.ms_per_min - 18.0).abs() < 4.0 * p.sigma_ms_per_min,
        "{c:?}"
    );
    assert!((p.offset_ms - 1.0).abs() < 4.0 * p.sigma_offset_ms, "{c:?}");
    assert!(p.sigma_ms_per_min < 0.2, "{c:?}");
    // Spread over the clip: a window in each fifth of it.
    for k in 0..5 {
        let (a, b) = (k as f64 * 8.0, (k + 1) as f64 * 8.0);
        assert!(
            r.windows.iter().any(|w| (a..b).contains(&w.middle_s)),
            "no window in {a}–{b} s: {:?}",
            r.windows
        );
    }
    let codes: Vec<_> = findings(&r).iter().map(|f| f.code).collect();
    assert!(codes.contains(&"OPTICAL_CLOCK_DRIFT"), "{codes:?}");
    assert!(r.restamped_by.is_some());
}

#[test]
fn a_drift_past_the_search_range_is_followed_window_by_window() {
    // 600 ppm (36 ms/min) over 40 s from 1 ms late, searched within ±3 ms:
    // only the first window lies within the range, and the offset reaches
    // 25 ms, eight times the range, by the last.
    let (r, _) = sampled_within(
        &["clock_drift_ppm=600", "gyro_offset_ms=1"],
        40,
        20,
        33,
        3.0,
    );
    let c = r.clock.as_ref().expect("a clock model");
    assert_eq!(c.kind, ClockKind::Linear, "{c:?}");
    let p = c.first();
    assert!(
        (p.ms_per_min - 36.0).abs() < 4.0 * p.sigma_ms_per_min,
        "{c:?}"
    );
    assert!((p.offset_ms - 1.0).abs() < 4.0 * p.sigma_offset_ms, "{c:?}");
    let observable: Vec<_> = r.windows.iter().filter(|w| w.observable).collect();
    assert!(observable.len() >= 16, "{:?}", r.windows);
    for w in observable {
        let truth = 1.0 + 0.6 * w.middle_s;
        assert!(
            (w.offset_ms - truth).abs() < 4.0 * w.sigma_ms.max(0.01),
            "window at {:.1} s: {:.3} ± {:.3} ms, truth {truth:.3}",
            w.middle_s,
            w.offset_ms,
            w.sigma_ms
        );
    }
}

#[test]
fn a_steady_clock_on_a_long_clip_is_a_constant() {
    let (r, _) = sampled(&["gyro_offset_ms=3"], 30, 8, 32);
    let c = r.clock.as_ref().expect("a clock model");
    assert_eq!(c.kind, ClockKind::Constant, "{c:?}");
    assert!(
        (c.first().offset_ms - 3.0).abs() < 4.0 * c.first().sigma_offset_ms,
        "{c:?}"
    );
    assert!(r.restamped_by.is_none());
    let codes: Vec<_> = findings(&r).iter().map(|f| f.code).collect();
    assert!(!codes.contains(&"OPTICAL_CLOCK_DRIFT"), "{codes:?}");
    assert!(codes.contains(&"OPTICAL_TIME_OFFSET"), "{codes:?}");
}

#[test]
fn a_clock_that_steps_is_two_pieces_and_is_restamped_away() {
    // 2 ms late, then the clock is reset 6 ms later at 20 s of a 40 s clip:
    // two flat pieces, the step found between the windows either side of it.
    let config = render_kit::config(
        &["gyro_offset_ms=2", "clock_step_ms=6@20"],
        (320, 180),
        40 * 30,
        34,
    );
    let mut clip = render_kit::telemetry_clip(&config, "step.mp4");
    let mut renderer = Renderer::new(&config);
    let range = VerifySettings::default().range_ms;
    let (r, _) = verify_rendered(&clip, &mut renderer, 16, range);
    let c = r.clock.as_ref().expect("a clock model");
    assert_eq!(c.kind, ClockKind::Piecewise, "{c:?}");
    assert_eq!(c.pieces.len(), 2, "{c:?}");
    let (a, b) = (&c.pieces[0], &c.pieces[1]);
    let before_step = r.windows.iter().filter(|w| w.middle_s < 20.0);
    let last_before = before_step.map(|w| w.middle_s).fold(f64::MIN, f64::max);
    let first_after = r
        .windows
        .iter()
        .map(|w| w.middle_s)
        .filter(|t| *t >= 20.0)
        .fold(f64::MAX, f64::min);
    assert!(
        a.to_s >= last_before - 1e-6 && b.from_s <= first_after + 1e-6,
        "the break is not between {last_before:.1} s and {first_after:.1} s: {c:?}"
    );
    for (piece, truth) in [(a, 2.0), (b, 8.0)] {
        let mid = (piece.from_s + piece.to_s) / 2.0;
        let at_mid = c.offset_ms_at(mid);
        assert!((at_mid - truth).abs() < 0.3, "{truth} ms piece: {piece:?}");
        assert!(
            piece.ms_per_min.abs() < 4.0 * piece.sigma_ms_per_min.max(0.05),
            "a flat piece drifts: {piece:?}"
        );
    }
    let codes: Vec<_> = findings(&r).iter().map(|f| f.code).collect();
    assert!(codes.contains(&"OPTICAL_CLOCK_DRIFT"), "{codes:?}");

    // The fix restamps both pieces: verified again, the clock is one
    // constant near zero.
    let corrections = Corrections::from_report(&r);
    apply(&mut clip, &corrections).unwrap();
    let (after, _) = verify_rendered(&clip, &mut renderer, 16, range);
    let c = after.clock.as_ref().expect("a clock model");
    assert_eq!(c.kind, ClockKind::Constant, "after {corrections:?}: {c:?}");
    assert!(c.first().offset_ms.abs() < 0.3, "{c:?}");
    let codes: Vec<_> = findings(&after).iter().map(|f| f.code).collect();
    assert!(
        !codes.contains(&"OPTICAL_CLOCK_DRIFT") && !codes.contains(&"OPTICAL_TIME_OFFSET"),
        "{codes:?}"
    );
}
