//! The fix written back, on rendered clips whose faults are planted: the
//! corrections a verification measured, put on the telemetry, leave a clip in
//! which a second verification finds nothing above info, and the checker
//! raises nothing it did not raise before.

use gyrolens_core::check::{Options, Severity, check_clip};
use gyrolens_core::clip::Clip;
use gyrolens_core::fix::apply::apply;
use gyrolens_core::fix::corrections::{ClockFix, Corrections};
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::render::Renderer;
use gyrolens_core::verify::findings::findings;
use gyrolens_core::verify::pipeline::{VerifyReport, VerifySettings, verify_clip};
use gyrolens_testkit::rendered as render_kit;

/// A rendered 2 s 640×360 clip with `faults` planted: its telemetry and its frames.
fn rendered(faults: &[&str], seed: u64, frames: usize) -> (Clip, Vec<GrayImage>) {
    rendered_zooming(faults, seed, frames, None)
}

/// [`rendered`] with a zoom from one focal-length factor to another.
fn rendered_zooming(
    faults: &[&str],
    seed: u64,
    frames: usize,
    zoom: Option<(f64, f64)>,
) -> (Clip, Vec<GrayImage>) {
    let mut config = render_kit::config(faults, (640, 360), frames, seed);
    config.synth.zoom = zoom;
    let clip = render_kit::telemetry_clip(&config, "fix.mp4");
    let mut renderer = Renderer::new(&config);
    let pictures = (0..frames)
        .map(|n| GrayImage::from_rgba(&renderer.render_frame(n)))
        .collect();
    (clip, pictures)
}

fn verify(clip: &Clip, pictures: &[GrayImage]) -> VerifyReport {
    let settings = VerifySettings {
        window_frames: 30,
        ..VerifySettings::default()
    };
    verify_clip(
        clip,
        &mut |n| {
            pictures
                .get(n)
                .cloned()
                .ok_or_else(|| format!("no frame {n}"))
        },
        &settings,
        &mut |_, _| {},
    )
    .unwrap()
}

/// The codes of `findings` above info, each once.
fn above_info(findings: &[gyrolens_core::check::Finding]) -> Vec<&'static str> {
    let mut codes: Vec<_> = findings
        .iter()
        .filter(|f| f.severity > Severity::Info)
        .map(|f| f.code)
        .collect();
    codes.sort_unstable();
    codes.dedup();
    codes
}

/// The findings above info, by code.
fn raised(report: &VerifyReport) -> Vec<&'static str> {
    above_info(&findings(report))
}

/// The checker's codes on `clip`.
fn checked(clip: &Clip) -> Vec<&'static str> {
    above_info(&check_clip(clip, &Options::default()).findings)
}

/// Plants `faults`, verifies, fixes from the report, verifies again.
fn undone(faults: &[&str], expected: &[&str], seed: u64) -> Corrections {
    let (mut clip, pictures) = rendered(faults, seed, 60);
    let before = verify(&clip, &pictures);
    let mut found = raised(&before);
    found.retain(|c| *c != "OPTICAL_NOT_OBSERVABLE");
    let mut want = expected.to_vec();
    want.sort_unstable();
    assert_eq!(found, want, "{faults:?}");
    let corrections = Corrections::from_report(&before);
    assert!(!corrections.is_empty(), "{faults:?}");
    let checked_before = checked(&clip);
    let said = apply(&mut clip, &corrections).unwrap();
    assert!(!said.is_empty());
    let after = verify(&clip, &pictures);
    let left: Vec<_> = raised(&after)
        .into_iter()
        .filter(|c| *c != "OPTICAL_NOT_OBSERVABLE")
        .collect();
    assert!(left.is_empty(), "{faults:?}: after {said:?} still {left:?}");
    let new: Vec<_> = checked(&clip)
        .into_iter()
        .filter(|c| !checked_before.contains(c))
        .collect();
    assert!(new.is_empty(), "{faults:?}: the checker now raises {new:?}");
    corrections
}

#[test]
fn a_late_gyro_with_a_reversed_ois_is_undone() {
    let c = undone(
        &["gyro_offset_ms=4", "ois_sign"],
        &["OPTICAL_TIME_OFFSET", "OPTICAL_OIS_SIGN"],
        21,
    );
    let clock = c.clock.unwrap();
    assert!((clock.offset_ms_at(1.0) - 4.0).abs() < 0.1, "{clock:?}");
    assert_eq!(c.ois.map(|g| g.scale), Some(-1.0));
}

#[test]
fn a_wrong_mapping_and_a_wrong_readout_are_undone() {
    let c = undone(
        &["imu_axes=yXZ", "readout_us=12000"],
        &["OPTICAL_IMU_ORIENTATION", "OPTICAL_READOUT_TIME"],
        22,
    );
    assert_eq!(c.imu_orientation.as_deref(), Some("yXZ"));
    assert!((c.readout_us.unwrap() - 8000.0).abs() < 300.0, "{c:?}");
}

#[test]
fn a_reversed_readout_direction_and_a_high_gyro_are_undone() {
    let c = undone(
        &["readout_direction=BottomToTop", "gyro_scale=1.05"],
        &["OPTICAL_READOUT_DIRECTION", "OPTICAL_GYRO_SCALE"],
        23,
    );
    assert_eq!(c.readout_direction.as_deref(), Some("TopToBottom"));
    assert!((c.gyro_scale.unwrap() - 1.0 / 1.05).abs() < 0.005, "{c:?}");
}

#[test]
fn lens_data_late_during_a_zoom_is_moved_back() {
    let (mut clip, pictures) = rendered_zooming(&["lens_lag_frames=3"], 24, 60, Some((1.0, 1.4)));
    let before = verify(&clip, &pictures);
    assert!(raised(&before).contains(&"OPTICAL_LENS_LAG"));
    let c = Corrections::from_report(&before);
    assert_eq!(c.lens_lag_frames, Some(3), "{c:?}");
    apply(&mut clip, &c).unwrap();
    let after = verify(&clip, &pictures);
    assert!(
        !raised(&after).contains(&"OPTICAL_LENS_LAG"),
        "{:?}",
        raised(&after)
    );
}

#[test]
fn a_drifting_clock_is_reported_as_a_model_and_restamped_away() {
    // 3,000 ppm (180 ms/min) over 4 s: 12 ms of drift, on top of 2 ms late.
    let (mut clip, pictures) = rendered(&["clock_drift_ppm=3000", "gyro_offset_ms=2"], 25, 120);
    let before = verify(&clip, &pictures);
    let model = before.clock.clone().expect("a clock model");
    assert!(model.drifts(), "{model:?}");
    let p = model.first();
    // Measured: 179.94 ± 0.25 ms/min, 2.009 ± 0.010 ms.
    assert!(
        (p.ms_per_min - 180.0).abs() < 4.0 * p.sigma_ms_per_min,
        "{model:?}"
    );
    assert!(
        (p.offset_ms - 2.0).abs() < 4.0 * p.sigma_offset_ms,
        "{model:?}"
    );
    assert!(p.sigma_ms_per_min < 1.0, "{model:?}");
    let words = gyrolens_core::verify::words::describe("drift.mp4", &before);
    let headline = words
        .iter()
        .find(|l| l.starts_with("time offset:"))
        .unwrap();
    assert!(
        headline.contains("at the first frame, drifting"),
        "{headline}"
    );
    let c = Corrections::from_report(&before);
    apply(&mut clip, &c).unwrap();
    let after = verify(&clip, &pictures);
    let left = raised(&after);
    assert!(
        !left.contains(&"OPTICAL_CLOCK_DRIFT") && !left.contains(&"OPTICAL_TIME_OFFSET"),
        "{left:?} after {c:?}"
    );
}

#[test]
fn a_bad_correction_names_its_field_and_changes_nothing() {
    let (mut clip, _) = rendered(&[], 26, 4);
    let before: Vec<_> = clip.messages().cloned().collect();
    for (c, field) in [
        (
            Corrections {
                imu_orientation: Some("XXZ".into()),
                ..Corrections::default()
            },
            "imu_orientation",
        ),
        (
            Corrections {
                readout_us: Some(f64::NAN),
                ..Corrections::default()
            },
            "readout_us",
        ),
        (
            Corrections {
                clock: Some(ClockFix::linear(f64::INFINITY, 0.0)),
                ..Corrections::default()
            },
            "clock",
        ),
        (
            Corrections {
                lens_lag_frames: Some(400),
                ..Corrections::default()
            },
            "lens_lag_frames",
        ),
        (
            Corrections {
                readout_direction: Some("Sideways".into()),
                ..Corrections::default()
            },
            "readout_direction",
        ),
    ] {
        let e = apply(&mut clip, &c).unwrap_err().to_string();
        assert!(e.starts_with(field), "{e}");
    }
    assert_eq!(clip.messages().cloned().collect::<Vec<_>>(), before);
}

#[test]
fn restamping_keeps_every_sample_and_lays_it_into_its_new_frame() {
    let (mut clip, _) = rendered(&[], 27, 10);
    let count = clip.streams.imu.len();
    let times = clip.streams.imu.time_us.clone();
    let c = Corrections {
        clock: Some(ClockFix::linear(10.0, 0.0)),
        ..Corrections::default()
    };
    apply(&mut clip, &c).unwrap();
    assert_eq!(clip.streams.imu.len(), count);
    for (a, b) in times.iter().zip(&clip.streams.imu.time_us) {
        assert!((a - 10_000.0 - b).abs() < 1e-6, "{a} {b}");
    }
    // Each frame holds what was sampled from its start to the next frame's.
    for n in 1..clip.frames.len() - 1 {
        let (f, next) = (clip.frame(n).unwrap(), clip.frame(n + 1).unwrap());
        for s in &f.imu {
            let t = s.sample_timestamp_us.unwrap();
            assert!(
                t >= f.start_timestamp_us && t < next.start_timestamp_us,
                "frame {n}: {t}"
            );
        }
    }
}
