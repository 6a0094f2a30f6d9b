//! Every fault flag changes exactly the telemetry field it names, by the amount
//! the truth says, and the checker still reads the file. Each test synthesizes
//! the same noiseless truth twice, with and without the fault, blanks the named
//! field in both and requires everything else to be identical.

use gyrolens_core::camera::axes::AxisMapping;
use gyrolens_core::check::{Options, check_read};
use gyrolens_core::clip::Clip;
use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
use gyrolens_core::schema::header::clip_metadata::ReadoutDirection;
use gyrolens_core::schema::{FrameMetadata, ImuData, Main};
use gyrolens_core::synth::faults::{Fault, Faults};
use gyrolens_core::synth::truth::Truth;
use gyrolens_core::synth::{SynthConfig, synthesize};

fn config(faults: Vec<Fault>) -> SynthConfig {
    SynthConfig {
        frames: 12,
        imu_noise: false,
        zoom: Some((1.0, 1.3)),
        faults: Faults::new(faults).unwrap(),
        ..SynthConfig::default()
    }
}

fn frames(m: &mut [Main]) -> impl Iterator<Item = &mut FrameMetadata> {
    m.iter_mut().filter_map(|m| m.frame.as_mut())
}

fn imu(m: &[Main]) -> Vec<ImuData> {
    m.iter()
        .flat_map(|m| m.frame.as_ref().unwrap().imu.clone())
        .collect()
}

/// The clean and the faulted messages, after `blank` has cleared the fault's field in both.
fn compare(fault: Fault, blank: impl Fn(&mut [Main])) -> (Vec<Main>, Vec<Main>) {
    let clean = synthesize(&config(vec![]));
    let faulted = synthesize(&config(vec![fault]));
    assert_ne!(clean, faulted, "{fault} changes nothing");
    let (mut a, mut b) = (clean.clone(), faulted.clone());
    blank(&mut a);
    blank(&mut b);
    assert_eq!(a, b, "{fault} changes more than {}", fault.changes());
    // The checker still reads the file and reports on it.
    let bytes =
        telemetry_only_mp4(&faulted, &SampleTiming::constant_rate(30.0, faulted.len())).unwrap();
    let read = Clip::read("fault.mp4", &bytes, &mut |_| {});
    let report = check_read("fault.mp4", bytes.len() as u64, &read, &Options::default());
    assert!(
        read.as_ref().is_ok_and(|c| c.messages().count() == 12),
        "{fault}: unreadable"
    );
    assert!(
        report.measured_vs_declared.len() > 3
            && !report.code_counts.contains_key("NOT_A_MOVIE")
            && !report.code_counts.contains_key("NO_TELEMETRY_TRACK"),
        "{fault}: the checker did not read the file: {:?}",
        report.code_counts
    );
    (clean, faulted)
}

fn clear_imu(m: &mut [Main]) {
    for f in frames(m) {
        f.imu.clear();
        f.quaternions.clear();
    }
}

fn clear_gyro(m: &mut [Main]) {
    for f in frames(m) {
        for s in &mut f.imu {
            (s.gyroscope_x, s.gyroscope_y, s.gyroscope_z) = (0.0, 0.0, 0.0);
        }
    }
}

fn gyro(s: &ImuData) -> [f64; 3] {
    [s.gyroscope_x, s.gyroscope_y, s.gyroscope_z].map(f64::from)
}

fn assert_close(a: [f64; 3], b: [f64; 3], tol: f64, what: &str) {
    for k in 0..3 {
        assert!(
            (a[k] - b[k]).abs() <= tol * (1.0 + b[k].abs()),
            "{what}: {a:?} vs {b:?}"
        );
    }
}

#[test]
fn a_gyro_offset_or_drift_restamps_the_imu_clock() {
    let truth = Truth::new(&config(vec![]));
    let t0 = truth.config().start_us;
    for (fault, offset_us, drift) in [
        (Fault::GyroOffsetMs(4.0), 4000.0, 0.0),
        (Fault::ClockDriftPpm(200.0), 0.0, 200e-6),
    ] {
        let (clean, faulted) = compare(fault, clear_imu);
        let (a, b) = (imu(&clean), imu(&faulted));
        assert_eq!(a.len(), b.len());
        for s in &b {
            // The sample stamped s holds the motion of true time t: s = t + offset + drift·(t − t₀).
            let stamp = s.sample_timestamp_us.unwrap();
            let t = (stamp - offset_us + drift * t0) / (1.0 + drift);
            assert_close(gyro(s), truth.gyro_dps(t), 1e-6, "gyro at its true time");
        }
        // Each frame holds the samples its own stamps fall in.
        for m in &faulted {
            let f = m.frame.as_ref().unwrap();
            let next = f.start_timestamp_us + 1e6 / 30.0;
            if f.frame_number > 1 {
                assert!(f.imu.iter().all(|s| {
                    let t = s.sample_timestamp_us.unwrap();
                    t >= f.start_timestamp_us && t < next
                }));
            }
        }
    }
}

#[test]
fn remapped_imu_axes_are_undone_by_the_orientation_string() {
    let m = AxisMapping::parse("yXz").unwrap();
    let (clean, faulted) = compare(Fault::ImuAxes(m), |msgs| {
        for f in frames(msgs) {
            for s in &mut f.imu {
                *s = ImuData {
                    sample_timestamp_us: s.sample_timestamp_us,
                    ..ImuData::default()
                };
            }
        }
    });
    for (c, f) in imu(&clean).iter().zip(&imu(&faulted)) {
        assert_eq!(m.apply(gyro(f)), gyro(c));
        let accel =
            |s: &ImuData| [s.accelerometer_x, s.accelerometer_y, s.accelerometer_z].map(f64::from);
        assert_eq!(m.apply(accel(f)), accel(c));
    }
    let (_, declared) = compare(Fault::ImuOrientation(m), |msgs| {
        if let Some(c) = msgs[0].header.as_mut().and_then(|h| h.camera.as_mut()) {
            c.imu_orientation = None;
        }
    });
    let camera = declared[0]
        .header
        .as_ref()
        .unwrap()
        .camera
        .as_ref()
        .unwrap();
    assert_eq!(camera.imu_orientation.as_deref(), Some("yXz"));
}

#[test]
fn gyro_scale_and_unit_faults_scale_the_gyro_alone() {
    for (fault, factor) in [
        (Fault::GyroScale(1.05), 1.05),
        (Fault::GyroRadPerS, std::f64::consts::PI / 180.0),
    ] {
        let (clean, faulted) = compare(fault, clear_gyro);
        for (c, f) in imu(&clean).iter().zip(&imu(&faulted)) {
            assert_close(
                gyro(f),
                gyro(c).map(|g| g * factor),
                1e-6,
                &fault.to_string(),
            );
        }
    }
}

#[test]
fn declared_readout_time_and_direction_change_only_what_is_declared() {
    let (clean, faulted) = compare(Fault::ReadoutUs(12_000.0), |msgs| {
        if let Some(c) = msgs[0].header.as_mut().and_then(|h| h.clip.as_mut()) {
            c.frame_readout_time_us = 0.0;
        }
        for f in frames(msgs) {
            f.end_timestamp_us = 0.0;
        }
    });
    let clip = faulted[0].header.as_ref().unwrap().clip.as_ref().unwrap();
    assert_eq!(clip.frame_readout_time_us, 12_000.0);
    for (c, f) in clean.iter().zip(&faulted) {
        let (c, f) = (c.frame.as_ref().unwrap(), f.frame.as_ref().unwrap());
        assert_eq!(f.end_timestamp_us - f.start_timestamp_us, 12_000.0);
        assert_eq!(c.end_timestamp_us - c.start_timestamp_us, 8_000.0);
    }
    let (_, faulted) = compare(
        Fault::ReadoutDirection(ReadoutDirection::BottomToTop),
        |msgs| {
            if let Some(c) = msgs[0].header.as_mut().and_then(|h| h.clip.as_mut()) {
                c.frame_readout_direction = 0;
            }
        },
    );
    let clip = faulted[0].header.as_ref().unwrap().clip.as_ref().unwrap();
    assert_eq!(
        clip.frame_readout_direction,
        ReadoutDirection::BottomToTop as i32
    );
}

fn clear_ois(m: &mut [Main]) {
    for f in frames(m) {
        for s in &mut f.ois {
            (s.shift_x_nm, s.shift_y_nm) = (0.0, 0.0);
        }
    }
}

#[test]
fn ois_faults_change_the_ois_shifts_by_sign_scale_and_lag() {
    let truth = Truth::new(&config(vec![]));
    let nm_per_px = truth.px_per_nm().map(|p| 1.0 / p);
    for (fault, factor, lag_us) in [
        (Fault::OisSign, -1.0, 0.0),
        (Fault::OisScale(0.5), 0.5, 0.0),
        (Fault::OisLagMs(3.0), 1.0, 3000.0),
    ] {
        let (_, faulted) = compare(fault, clear_ois);
        for s in faulted.iter().flat_map(|m| &m.frame.as_ref().unwrap().ois) {
            let t = s.sample_timestamp_us.unwrap();
            let px = truth.ois_px(t - lag_us);
            let expected = [factor * px[0] * nm_per_px[0], factor * px[1] * nm_per_px[1]];
            assert!(
                (f64::from(s.shift_x_nm) - expected[0]).abs() < 0.01 + 1e-6 * expected[0].abs()
                    && (f64::from(s.shift_y_nm) - expected[1]).abs()
                        < 0.01 + 1e-6 * expected[1].abs(),
                "{fault} at {t}: ({}, {}) vs {expected:?}",
                s.shift_x_nm,
                s.shift_y_nm
            );
        }
    }
}

#[test]
fn ibis_sign_flips_the_ibis_shift_and_roll() {
    let (clean, faulted) = compare(Fault::IbisSign, |msgs| {
        for f in frames(msgs) {
            for s in &mut f.ibis {
                (s.shift_x_nm, s.shift_y_nm, s.roll_angle_degrees) = (0.0, 0.0, 0.0);
            }
        }
    });
    let all = |m: &[Main]| -> Vec<[f32; 3]> {
        m.iter()
            .flat_map(|m| &m.frame.as_ref().unwrap().ibis)
            .map(|s| [s.shift_x_nm, s.shift_y_nm, s.roll_angle_degrees])
            .collect()
    };
    for (c, f) in all(&clean).iter().zip(&all(&faulted)) {
        assert_eq!(c.map(|v| -v), *f);
    }
}

#[test]
fn lens_lag_repeats_earlier_frames_lens_data() {
    let (clean, faulted) = compare(Fault::LensLagFrames(3), |msgs| {
        for f in frames(msgs) {
            f.lens.clear();
        }
    });
    for i in 0..12 {
        let got = &faulted[i].frame.as_ref().unwrap().lens;
        let want = &clean[i.saturating_sub(3)].frame.as_ref().unwrap().lens;
        assert_eq!(got, want, "frame {}", i + 1);
    }
    let fx = |m: &Main| m.frame.as_ref().unwrap().lens[0].camera_intrinsic_matrix[0];
    assert!(
        fx(&clean[11]) > fx(&clean[0]) * 1.05,
        "the zoom must change the lens"
    );
}

#[test]
fn dropped_imu_samples_are_missing_and_nothing_else() {
    let (clean, faulted) = compare(Fault::DropImu(7), |msgs| {
        for f in frames(msgs) {
            f.imu.clear();
        }
    });
    let (a, b) = (imu(&clean), imu(&faulted));
    assert_eq!(a.len(), b.len() + 7);
    let mut rest = a.iter();
    for s in &b {
        assert!(
            rest.any(|c| c == s),
            "the remaining samples keep their order and values"
        );
    }
}
