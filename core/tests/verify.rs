//! The telemetry against the pixels on rendered clips whose truth is known:
//! a gyro planted late is found late by that much within its σ, a clean clip
//! has no offset, a still camera's offset is not observable, and a wrongly
//! declared IMU mounting is found among the 48 with a margin.

use gyrolens_core::camera::axes::declared_mapping;
use gyrolens_core::camera::gyro::GyroPath;
use gyrolens_core::camera::gyro::raw_gyro;
use gyrolens_core::camera::rows::{FrameTimes, frame_lens};
use gyrolens_core::camera::stabilizers::Stabilization;
use gyrolens_core::clip::Clip;
use gyrolens_core::dic::field::grid_points;
use gyrolens_core::dic::matcher::{Prepared, Settings};
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::synth::faults::{Fault, Faults};
use gyrolens_core::synth::motion::MotionPreset;
use gyrolens_core::synth::{SynthConfig, synthesize_clip};
use gyrolens_core::verify::mapping::rank_mappings;
use gyrolens_core::verify::model::{Context, FrameLenses, Model};
use gyrolens_core::verify::observe::{Observation, observe_pair};
use gyrolens_core::verify::offset::{OffsetEstimate, estimate_offset};

const SIZE: (u32, u32) = (320, 240);

/// A short rendered clip measured: its decoded telemetry, the observations of
/// its consecutive frames, and what the fits are evaluated against.
struct Measured {
    clip: Clip,
    observations: Vec<Observation>,
    lenses: FrameLenses,
    stabilization: Stabilization,
    path: GyroPath,
}

impl Measured {
    fn ctx(&self) -> Context<'_> {
        Context {
            path: &self.path,
            lenses: &self.lenses,
            stabilization: &self.stabilization,
            assumed: Model::recorded(0.0),
        }
    }

    fn offset(&self) -> OffsetEstimate {
        estimate_offset(&self.observations, &self.ctx(), 20.0, 0.5).expect("an offset fit")
    }
}

/// What a test clip varies from the default: its motion, planted faults, OIS
/// and IBIS samples a frame (0: none, the picture not stabilized), a zoom.
struct Scenario<'a> {
    motion: MotionPreset,
    faults: &'a [&'a str],
    stabilizer_samples: usize,
    zoom: Option<(f64, f64)>,
}

impl Default for Scenario<'_> {
    fn default() -> Self {
        Self {
            motion: MotionPreset::Handheld,
            faults: &[],
            stabilizer_samples: 0,
            zoom: None,
        }
    }
}

fn measure(motion: MotionPreset, faults: &[&str]) -> Measured {
    measure_with(Scenario {
        motion,
        faults,
        ..Scenario::default()
    })
}

fn measure_with(scenario: Scenario<'_>) -> Measured {
    let config = RenderConfig {
        synth: SynthConfig {
            frames: 12,
            width: SIZE.0,
            height: SIZE.1,
            motion: scenario.motion,
            ois_per_frame: scenario.stabilizer_samples,
            ibis_per_frame: scenario.stabilizer_samples,
            zoom: scenario.zoom,
            faults: Faults::new(
                scenario
                    .faults
                    .iter()
                    .map(|f| Fault::parse(f).unwrap())
                    .collect(),
            )
            .unwrap(),
            ..SynthConfig::default()
        },
        noise_sigma: 1.0,
        ..RenderConfig::default()
    };
    let clip = synthesize_clip(&config.synth).unwrap();
    let mut renderer = Renderer::new(&config);
    let frames: Vec<Prepared> = (0..config.synth.frames)
        .map(|i| Prepared::new(GrayImage::from_rgba(&renderer.render_frame(i))))
        .collect();
    let times = FrameTimes::new(&clip, SIZE).unwrap();
    let lenses = FrameLenses::new(
        0,
        (0..frames.len())
            .map(|n| frame_lens(&clip, n, SIZE).unwrap())
            .collect(),
    );
    let stabilization = Stabilization::from_clip(&clip, SIZE);
    let settings = Settings {
        search: 8,
        ..Settings::default()
    };
    let points = grid_points(SIZE.0 as usize, SIZE.1 as usize, 24, &settings);
    let mut observations = Vec::new();
    let mut hint = None;
    for n in 0..frames.len() - 1 {
        let (pair, next_hint) = observe_pair(
            &times,
            &stabilization,
            (n, &frames[n], lenses.at(n, 0)),
            (n + 1, &frames[n + 1], lenses.at(n + 1, 0)),
            &points,
            hint.as_ref(),
            &settings,
        )
        .unwrap();
        observations.extend(pair);
        hint = next_hint;
    }
    let path = GyroPath::integrate(
        raw_gyro(&clip)
            .into_iter()
            .map(|(t, r)| (t, declared_mapping(&clip).apply(r))),
    )
    .unwrap();
    Measured {
        clip,
        observations,
        lenses,
        stabilization,
        path,
    }
}

#[test]
fn a_late_gyro_is_found_late_by_what_was_planted() {
    let m = measure(MotionPreset::Handheld, &["gyro_offset_ms=4"]);
    let n = m.observations.len();
    assert!(n > 300, "{n} observations");
    let fit = m.offset();
    eprintln!(
        "planted 4 ms: {:.3} ± {:.3} ms (s² {:.2}, {} used)",
        fit.offset_ms, fit.sigma_ms, fit.residual_variance, fit.used
    );
    assert!(fit.observable);
    assert!((fit.offset_ms - 4.0).abs() < 0.25, "{fit:?}");
    assert!(
        (fit.offset_ms - 4.0).abs() < 4.0 * fit.sigma_ms + 0.02,
        "{fit:?}"
    );
}

#[test]
fn a_still_camera_cannot_tell_the_offset() {
    let m = measure(MotionPreset::Still, &[]);
    let fit = estimate_offset(&m.observations, &m.ctx(), 20.0, 0.5);
    assert!(fit.as_ref().is_none_or(|f| !f.observable), "{fit:?}");
}

#[test]
fn a_constant_pan_cannot_tell_the_offset_but_tells_the_gyro_scale() {
    use gyrolens_core::verify::gains::estimate_gyro_scale;
    // A constant rate turns the camera as much between any two instants of
    // the same spacing: moving the gyro in time changes nothing but its noise.
    let m = measure(
        MotionPreset::ConstantRate {
            rate_dps: [0.0, 40.0, 0.0],
        },
        &[],
    );
    let fit = estimate_offset(&m.observations, &m.ctx(), 20.0, 0.5).expect("a fit");
    eprintln!("pan: {fit:?}");
    assert!(!fit.observable, "{fit:?}");
    assert!(fit.excitation.change < 10.0, "{fit:?}");
    let scale = estimate_gyro_scale(&m.observations, &m.ctx(), &fit, 20.0).expect("a fit");
    assert!(
        scale.observable && (scale.scale - 1.0).abs() < 0.01,
        "{scale:?}"
    );
}

#[test]
fn a_wrongly_declared_mounting_is_found_with_a_margin() {
    let m = measure(MotionPreset::Handheld, &["imu_axes=yXz"]);
    let ranking = rank_mappings(&m.observations, &raw_gyro(&m.clip), &m.ctx(), 10.0, 1.0);
    let best = &ranking.scores[0];
    eprintln!(
        "best {} ({:.3} ms), then {}; margin {:.0}",
        best.mapping, best.offset.offset_ms, ranking.scores[1].mapping, ranking.margin
    );
    assert_eq!(best.mapping.to_string(), "yXz");
    assert!(ranking.confident, "margin {}", ranking.margin);
    assert!(best.offset.offset_ms.abs() < 0.25, "{:?}", best.offset);
}

#[test]
fn the_stabilizers_are_taken_out_before_the_gyro_is_compared() {
    // OIS cancels 60 % of the shake and IBIS 30 % (shift and roll): left in, the
    // picture moves less than the gyro says and the fit goes wrong.
    let m = measure_with(Scenario {
        motion: MotionPreset::Handheld,
        faults: &["gyro_offset_ms=2.5"],
        stabilizer_samples: 8,
        ..Scenario::default()
    });
    let fit = m.offset();
    eprintln!(
        "stabilized, planted 2.5 ms: {:.3} ± {:.3} ms (s² {:.2})",
        fit.offset_ms, fit.sigma_ms, fit.residual_variance
    );
    assert!((fit.offset_ms - 2.5).abs() < 0.25, "{fit:?}");
    assert!(fit.residual_variance < 5.0, "{fit:?}");
}

#[test]
fn a_wrongly_declared_readout_time_is_measured() {
    use gyrolens_core::verify::readout::estimate_readout;
    // The sensor reads in 8 ms; the file says 12 ms.
    let m = measure(MotionPreset::Handheld, &["readout_us=12000"]);
    let readout = estimate_readout(&m.observations, &m.ctx(), &m.offset(), 20.0).expect("a fit");
    eprintln!(
        "readout: {:.0} ± {:.0} µs (declared {:.0}), offset {:.3} ms",
        readout.readout_us, readout.sigma_us, readout.declared_us, readout.offset_ms
    );
    assert_eq!(readout.declared_us, 12000.0);
    assert!(readout.observable, "{readout:?}");
    assert!((readout.readout_us - 8000.0).abs() < 400.0, "{readout:?}");
    assert!(
        (readout.readout_us - 8000.0).abs() < 4.0 * readout.sigma_us + 50.0,
        "{readout:?}"
    );
    assert!(readout.offset_ms.abs() < 0.3, "{readout:?}");
}

#[test]
fn a_reversed_readout_direction_is_found() {
    use gyrolens_core::schema::header::clip_metadata::ReadoutDirection;
    use gyrolens_core::verify::readout::rank_directions;
    // Read top to bottom; the file says bottom to top.
    let m = measure(MotionPreset::Handheld, &["readout_direction=BottomToTop"]);
    let ranking = rank_directions(&m.observations, &m.ctx(), &m.offset(), 20.0);
    eprintln!(
        "directions: {:?}, margin {:.0}",
        ranking
            .scores
            .iter()
            .map(|s| s.direction)
            .collect::<Vec<_>>(),
        ranking.margin
    );
    assert_eq!(ranking.scores[0].direction, ReadoutDirection::TopToBottom);
    assert!(ranking.confident, "margin {}", ranking.margin);
    assert!(
        (ranking.scores[0].readout_us - 8000.0).abs() < 500.0,
        "{ranking:?}"
    );
}

#[test]
fn a_gyro_reading_five_percent_high_is_measured() {
    use gyrolens_core::verify::gains::estimate_gyro_scale;
    let m = measure(MotionPreset::Handheld, &["gyro_scale=1.05"]);
    let scale = estimate_gyro_scale(&m.observations, &m.ctx(), &m.offset(), 20.0).expect("a fit");
    eprintln!("gyro scale {:.4} ± {:.4}", scale.scale, scale.sigma);
    let truth = 1.0 / 1.05;
    assert!(scale.observable, "{scale:?}");
    assert!((scale.scale - truth).abs() < 0.01, "{scale:?}");
    assert!(
        (scale.scale - truth).abs() < 4.0 * scale.sigma + 0.002,
        "{scale:?}"
    );
}

#[test]
fn a_gyro_written_in_radians_is_found_from_afar() {
    use gyrolens_core::verify::gains::estimate_gyro_scale;
    let m = measure(MotionPreset::Handheld, &["gyro_rad_s", "gyro_offset_ms=3"]);
    let offset = estimate_offset(&m.observations, &m.ctx(), 20.0, 0.5).expect("a fit");
    let scale = estimate_gyro_scale(&m.observations, &m.ctx(), &offset, 20.0).expect("a fit");
    eprintln!(
        "rad/s: scale {:.3} ± {:.3}, offset {:.3} ms",
        scale.scale, scale.sigma, scale.offset_ms
    );
    let degrees = 180.0 / std::f64::consts::PI;
    assert!((scale.scale / degrees - 1.0).abs() < 0.01, "{scale:?}");
    assert!((scale.offset_ms - 3.0).abs() < 0.3, "{scale:?}");
}

#[test]
fn a_still_camera_cannot_tell_the_gyro_scale() {
    use gyrolens_core::verify::gains::estimate_gyro_scale;
    let m = measure(MotionPreset::Still, &[]);
    let Some(offset) = estimate_offset(&m.observations, &m.ctx(), 20.0, 0.5) else {
        return;
    };
    let scale = estimate_gyro_scale(&m.observations, &m.ctx(), &offset, 20.0);
    assert!(scale.as_ref().is_none_or(|s| !s.observable), "{scale:?}");
}

/// The stabilizer gains of a stabilized hand-held clip with `faults` planted.
fn stabilizer_gains(faults: &[&str]) -> gyrolens_core::verify::gains::StabilizerEstimates {
    use gyrolens_core::verify::gains::estimate_stabilizers;
    let m = measure_with(Scenario {
        motion: MotionPreset::Handheld,
        faults,
        stabilizer_samples: 8,
        ..Scenario::default()
    });
    let gains = estimate_stabilizers(&m.observations, &m.ctx(), &m.offset(), 20.0);
    eprintln!("{faults:?}: {gains:#?}");
    gains
}

#[test]
fn stabilizers_recorded_right_fit_as_recorded() {
    let gains = stabilizer_gains(&[]);
    for gain in [gains.ois.expect("OIS"), gains.ibis.expect("IBIS")] {
        assert!(gain.largest_shift_px > 0.5, "{gain:?}");
        assert!(gain.sign_known, "{gain:?}");
        assert!(
            (gain.scale - 1.0).abs() < 0.05 + 3.0 * gain.scale_sigma,
            "{gain:?}"
        );
        assert!(
            gain.lag_ms.abs() < 0.5 + 3.0 * gain.lag_sigma_ms,
            "{gain:?}"
        );
    }
}

#[test]
fn an_ois_recorded_with_the_wrong_sign_is_found() {
    let ois = stabilizer_gains(&["ois_sign"]).ois.expect("OIS");
    assert!(ois.sign_known, "{ois:?}");
    assert!(
        (ois.scale + 1.0).abs() < 0.05 + 3.0 * ois.scale_sigma,
        "{ois:?}"
    );
}

#[test]
fn an_ois_recorded_at_half_scale_and_late_is_measured() {
    let ois = stabilizer_gains(&["ois_scale=0.5", "ois_lag_ms=3"])
        .ois
        .expect("OIS");
    // The record is half the truth: the factor it needs is 2.
    assert!(ois.scale_observable, "{ois:?}");
    assert!((ois.scale - 2.0).abs() < 0.1, "{ois:?}");
    assert!(ois.lag_observable, "{ois:?}");
    assert!((ois.lag_ms - 3.0).abs() < 1.0, "{ois:?}");
}

#[test]
fn an_ibis_recorded_with_the_wrong_sign_is_found() {
    let ibis = stabilizer_gains(&["ibis_sign"]).ibis.expect("IBIS");
    assert!(ibis.sign_known, "{ibis:?}");
    assert!(
        (ibis.scale + 1.0).abs() < 0.05 + 3.0 * ibis.scale_sigma,
        "{ibis:?}"
    );
}

#[test]
fn lens_data_late_during_a_zoom_is_found_and_without_a_zoom_is_not_observable() {
    use gyrolens_core::verify::lens_lag::rank_lens_lags;
    let m = measure_with(Scenario {
        motion: MotionPreset::Handheld,
        faults: &["lens_lag_frames=2"],
        zoom: Some((1.0, 1.4)),
        ..Scenario::default()
    });
    let ranking = rank_lens_lags(&m.observations, &m.ctx(), &m.offset(), 20.0);
    eprintln!("lens lag: {ranking:?}");
    assert!(ranking.observable, "{ranking:?}");
    assert_eq!(ranking.scores[0].frames, 2, "{ranking:?}");
    assert!(ranking.confident, "{ranking:?}");

    let plain = measure(MotionPreset::Handheld, &[]);
    let ranking = rank_lens_lags(&plain.observations, &plain.ctx(), &plain.offset(), 20.0);
    assert!(
        !ranking.observable && ranking.scores.is_empty(),
        "{ranking:?}"
    );
}
