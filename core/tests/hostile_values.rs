//! Telemetry full of hostile values (NaN, infinities, huge and negative numbers,
//! empty and oversized arrays) must never make the checker, the summary, the
//! exports or the lens tools panic.

use gyrolens_core::check::{Options, check_clip};
use gyrolens_core::clip::Clip;
use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
use gyrolens_core::export::csv::{CsvStream, write_csv};
use gyrolens_core::lens::refit::{Target, Terms, refit};
use gyrolens_core::lens::source::lens_from_clip;
use gyrolens_core::schema::Main;
use gyrolens_core::summary::ClipSummary;
use gyrolens_core::synth::{SynthConfig, synthesize};

const NASTY_F32: [f32; 7] = [
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    0.0,
    -1.0,
    3.0e38,
    -3.0e38,
];
const NASTY_F64: [f64; 7] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -1.0,
    1e300,
    -1e300,
];

fn poke(messages: &mut [Main], seed: u64) {
    let mut random = gyrolens_testkit::random::Xorshift::new(seed | 1);
    let mut next = || random.next();
    for _ in 0..40 {
        let i = (next() as usize) % messages.len();
        let f32v = NASTY_F32[(next() as usize) % NASTY_F32.len()];
        let f64v = NASTY_F64[(next() as usize) % NASTY_F64.len()];
        let m = &mut messages[i];
        if let Some(h) = m.header.as_mut() {
            let c = h.clip.as_mut().unwrap();
            match next() % 6 {
                0 => c.duration_us = f64v,
                1 => c.record_frame_rate = f32v,
                2 => c.frame_readout_time_us = f64v,
                3 => c.frame_width = (next() % 3) as u32,
                4 => c.sensor_frame_rate = f32v,
                _ => c.frame_readout_direction = (next() % 9) as i32 - 2,
            }
        }
        let Some(f) = m.frame.as_mut() else { continue };
        match next() % 14 {
            0 => f.start_timestamp_us = f64v,
            1 => f.end_timestamp_us = f64v,
            2 => f.exposure_time_us = Some(f64v),
            3 => f.shutter_angle_degrees = Some(f32v),
            4 => f.crop_width = Some(f32v),
            5 => f.imu.iter_mut().for_each(|s| s.gyroscope_x = f32v),
            6 => f
                .imu
                .iter_mut()
                .for_each(|s| s.sample_timestamp_us = Some(f64v)),
            7 => f
                .ois
                .iter_mut()
                .for_each(|s| s.sample_timestamp_us = Some(f64v)),
            8 => f
                .quaternions
                .iter_mut()
                .for_each(|q| q.quat.as_mut().unwrap().w = f32v),
            9 => f
                .lens
                .iter_mut()
                .for_each(|l| l.camera_intrinsic_matrix.iter_mut().for_each(|v| *v = f32v)),
            10 => f.lens.iter_mut().for_each(|l| {
                l.distortion = Some(
                    gyrolens_core::schema::lens_data::Distortion::GenericPolynomial(
                        gyrolens_core::schema::GenericPolynomial {
                            coefficients: vec![f32v; (next() % 20) as usize],
                        },
                    ),
                )
            }),
            11 => f.gps.iter_mut().for_each(|g| g.latitude_degrees = f64v),
            12 => f.imu.clear(),
            _ => f.shutter_speed_denominator = Some(0),
        }
    }
}

#[test]
fn hostile_values_never_panic() {
    let base = synthesize(&SynthConfig {
        frames: 12,
        ..SynthConfig::default()
    });
    let mut poked_files_with_errors = 0;
    for seed in 1..=60u64 {
        let mut messages = base.clone();
        poke(&mut messages, seed * 7919);
        let file = telemetry_only_mp4(
            &messages,
            &SampleTiming::constant_rate(30.0, messages.len()),
        )
        .unwrap();
        let clip = Clip::read("hostile.mp4", &file, &mut |_| {}).unwrap();
        let report = check_clip(&clip, &Options::default());
        let _ = ClipSummary::of(&clip);
        for stream in [CsvStream::Imu, CsvStream::Ois, CsvStream::Frames] {
            write_csv(&clip, stream, &mut Vec::new()).unwrap();
        }
        if let Ok(loaded) = lens_from_clip(&clip, 1) {
            let _ = refit(
                &loaded.lens,
                Target::Generic(Terms::Auto { tolerance_px: 0.05 }),
                None,
            );
        }
        // The per-severity and per-code counts describe the same findings.
        let by_code: usize = report.code_counts.values().sum();
        let by_severity: usize = report.counts.values().sum();
        assert_eq!(by_code, by_severity, "seed {seed}");
        if report.count(gyrolens_core::check::Severity::Error) > 0 {
            poked_files_with_errors += 1;
        }
    }
    // The values are hostile enough that the checker objects to (almost) every file.
    assert!(
        poked_files_with_errors >= 50,
        "{poked_files_with_errors} of 60 poked files had errors"
    );
}

#[test]
fn every_model_refuses_more_coefficients_than_it_takes() {
    use gyrolens_core::lens::Model;
    let many = vec![0.01; 300_000];
    for (id, allowed) in [
        ("opencv_fisheye", 4),
        ("opencv_standard", 14),
        ("poly3", 1),
        ("poly5", 2),
        ("ptlens", 3),
        ("generic_polynomial", 12),
    ] {
        assert!(Model::from_parts(id, &many[..allowed]).is_ok(), "{id}");
        let error = Model::from_parts(id, &many).unwrap_err().to_string();
        assert!(error.ends_with("coefficients, got 300000"), "{id}: {error}");
    }
    let error = Model::from_parts("generic_polynomial", &many[..13]).unwrap_err();
    assert_eq!(
        error.to_string(),
        "GenericPolynomial takes 1 to 12 (as many as Gyroflow reads) coefficients, got 13"
    );
    let coefficients: Vec<String> = many.iter().map(|c| c.to_string()).collect();
    let profile = format!(
        r#"{{"calibrator_version":"1","calib_dimension":{{"w":100,"h":80}},"distortion_model":"generic_polynomial","fisheye_params":{{"camera_matrix":[[50,0,50],[0,50,40],[0,0,1]],"distortion_coeffs":[{}]}}}}"#,
        coefficients.join(",")
    );
    let error = gyrolens_core::profile::LensProfile::from_json(&profile)
        .unwrap()
        .lens()
        .unwrap_err();
    assert!(error.to_string().contains("got 300000"), "{error}");
}

#[test]
fn hostile_values_survive_export_and_read_back_exactly() {
    use gyrolens_core::export::jsonl::{read_jsonl, write_jsonl};
    use prost::Message as _;
    let base = synthesize(&SynthConfig {
        frames: 12,
        ..SynthConfig::default()
    });
    for seed in 1..=30u64 {
        let mut messages = base.clone();
        poke(&mut messages, seed * 7919);
        let mut text = Vec::new();
        write_jsonl(&messages, &mut text).unwrap();
        let text = String::from_utf8(text).unwrap();
        assert!(
            !text.contains("null"),
            "seed {seed}: a value written as null"
        );
        let read = read_jsonl(&text).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert_eq!(read.len(), messages.len());
        for (k, (a, b)) in messages.iter().zip(&read).enumerate() {
            // Bit for bit, NaN included (its bits are the one NaN both write).
            assert_eq!(
                a.encode_to_vec(),
                b.encode_to_vec(),
                "seed {seed}, message {k}"
            );
        }
    }
}
