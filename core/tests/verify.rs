//! The telemetry against the pixels on rendered clips whose truth is known:
//! a gyro planted late is found late by that much within its σ, a clean clip
//! has no offset, a still camera's offset is not observable, and a wrongly
//! declared IMU mounting is found among the 48 with a margin.

use gyrolens_core::axes::AxisMapping;
use gyrolens_core::clip::Clip;
use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
use gyrolens_core::dic::gray::GrayImage;
use gyrolens_core::dic::matcher::{Prepared, Settings};
use gyrolens_core::motion::MotionPreset;
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::synth::faults::{Fault, Faults};
use gyrolens_core::synth::{SynthConfig, synthesize};
use gyrolens_core::verify::fit::{estimate_offset, rank_mappings};
use gyrolens_core::verify::gyro::GyroPath;
use gyrolens_core::verify::observe::{
    FrameTimes, Observation, Stabilization, frame_lens, observe_pair,
};

const SIZE: (u32, u32) = (320, 240);

/// A short rendered clip: its decoded telemetry and the observations of its
/// consecutive frames.
fn measure(motion: MotionPreset, faults: &[&str]) -> (Clip, Vec<Observation>) {
    measure_with(motion, faults, 0)
}

/// [`measure`] with OIS and IBIS moving the picture (and recorded) `stabilizer_samples` times a frame.
fn measure_with(
    motion: MotionPreset,
    faults: &[&str],
    stabilizer_samples: usize,
) -> (Clip, Vec<Observation>) {
    let config = RenderConfig {
        synth: SynthConfig {
            frames: 12,
            width: SIZE.0,
            height: SIZE.1,
            motion,
            ois_per_frame: stabilizer_samples,
            ibis_per_frame: stabilizer_samples,
            faults: Faults::new(faults.iter().map(|f| Fault::parse(f).unwrap()).collect()).unwrap(),
            ..SynthConfig::default()
        },
        noise_sigma: 1.0,
        ..RenderConfig::default()
    };
    let messages = synthesize(&config.synth);
    let bytes = telemetry_only_mp4(
        &messages,
        &SampleTiming::constant_rate(30.0, messages.len()),
    )
    .unwrap();
    let clip = Clip::read("verify.mp4", &bytes, &mut |_| {}).unwrap();
    let mut renderer = Renderer::new(&config);
    let frames: Vec<Prepared> = (0..config.synth.frames)
        .map(|i| Prepared::new(GrayImage::from_rgba(&renderer.render_frame(i))))
        .collect();
    let times = FrameTimes::new(&clip, SIZE).unwrap();
    let lens = frame_lens(&clip, 0, SIZE).unwrap();
    let stabilization = Stabilization::from_clip(&clip, SIZE);
    let settings = Settings {
        search: 8,
        ..Settings::default()
    };
    let mut observations = Vec::new();
    for n in 0..frames.len() - 1 {
        let pair = observe_pair(
            &times,
            &stabilization,
            &lens,
            (n, &frames[n]),
            (n + 1, &frames[n + 1]),
            24,
            &settings,
        )
        .unwrap();
        observations.extend(pair);
    }
    (clip, observations)
}

/// The clip's raw gyro samples (time µs, deg/s).
fn raw_gyro(clip: &Clip) -> Vec<(f64, [f64; 3])> {
    let imu = &clip.streams.imu;
    imu.time_us
        .iter()
        .zip(&imu.values)
        .map(|(&t, v)| (t, v.gyro_dps.map(f64::from)))
        .collect()
}

fn declared(clip: &Clip) -> AxisMapping {
    let camera = clip.header().unwrap().camera.as_ref().unwrap();
    AxisMapping::parse(camera.imu_orientation.as_deref().unwrap_or("XYZ")).unwrap()
}

fn path(clip: &Clip, mapping: AxisMapping) -> GyroPath {
    GyroPath::integrate(
        raw_gyro(clip)
            .into_iter()
            .map(|(t, r)| (t, mapping.apply(r))),
    )
    .unwrap()
}

#[test]
fn a_late_gyro_is_found_late_by_what_was_planted() {
    let (clip, observations) = measure(MotionPreset::Handheld, &["gyro_offset_ms=4"]);
    assert!(
        observations.len() > 300,
        "{} observations",
        observations.len()
    );
    let lens = frame_lens(&clip, 0, SIZE).unwrap();
    let fit = estimate_offset(
        &observations,
        &path(&clip, declared(&clip)),
        &lens,
        20.0,
        0.5,
    )
    .expect("a fit");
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
    let (clip, observations) = measure(MotionPreset::Still, &[]);
    let lens = frame_lens(&clip, 0, SIZE).unwrap();
    let fit = estimate_offset(
        &observations,
        &path(&clip, declared(&clip)),
        &lens,
        20.0,
        0.5,
    );
    assert!(fit.as_ref().is_none_or(|f| !f.observable), "{fit:?}");
}

#[test]
fn a_wrongly_declared_mounting_is_found_with_a_margin() {
    let (clip, observations) = measure(MotionPreset::Handheld, &["imu_axes=yXz"]);
    let lens = frame_lens(&clip, 0, SIZE).unwrap();
    let ranking = rank_mappings(&observations, &raw_gyro(&clip), &lens, 10.0, 1.0);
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
    let (clip, observations) = measure_with(MotionPreset::Handheld, &["gyro_offset_ms=2.5"], 8);
    let lens = frame_lens(&clip, 0, SIZE).unwrap();
    let fit = estimate_offset(
        &observations,
        &path(&clip, declared(&clip)),
        &lens,
        20.0,
        0.5,
    )
    .expect("a fit");
    eprintln!(
        "stabilized, planted 2.5 ms: {:.3} ± {:.3} ms (s² {:.2})",
        fit.offset_ms, fit.sigma_ms, fit.residual_variance
    );
    assert!((fit.offset_ms - 2.5).abs() < 0.25, "{fit:?}");
    assert!(fit.residual_variance < 5.0, "{fit:?}");
}

#[test]
fn a_wrongly_declared_readout_time_is_measured() {
    use gyrolens_core::verify::fit::estimate_readout;
    // The sensor reads in 8 ms; the file says 12 ms.
    let (clip, observations) = measure(MotionPreset::Handheld, &["readout_us=12000"]);
    let lens = frame_lens(&clip, 0, SIZE).unwrap();
    let gyro = path(&clip, declared(&clip));
    let offset = estimate_offset(&observations, &gyro, &lens, 20.0, 0.5).unwrap();
    let readout = estimate_readout(&observations, &gyro, &lens, &offset, 20.0).expect("a fit");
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
    use gyrolens_core::verify::fit::rank_directions;
    // Read top to bottom; the file says bottom to top.
    let (clip, observations) = measure(MotionPreset::Handheld, &["readout_direction=BottomToTop"]);
    let lens = frame_lens(&clip, 0, SIZE).unwrap();
    let gyro = path(&clip, declared(&clip));
    let offset = estimate_offset(&observations, &gyro, &lens, 20.0, 0.5).unwrap();
    let ranking = rank_directions(&observations, &gyro, &lens, &offset, 20.0);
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
