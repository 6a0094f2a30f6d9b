//! One test per checker rule: a file (built byte by byte) or clip that violates
//! exactly that rule, asserting the code, the severity and the location. The
//! clean base — synthetic telemetry muxed 1:1 with a video track — has no findings.

use gyrolens_core::check::{Options, RULES, Report, Severity, check_clip, check_read};
use gyrolens_core::clip::Clip;
use gyrolens_core::schema::header::clip_metadata::ReadoutDirection;
use gyrolens_core::schema::lens_data::Distortion;
use gyrolens_core::schema::{
    EisData, GenericPolynomial, LensFunPoly3, Main, Matrix4x4, MeshWarpData, NoDistortion,
    OpenCvStandard, Quaternion, eis_data, gps_data,
};
use gyrolens_core::synth::{SynthConfig, synthesize};
use gyrolens_testkit::mp4::{Layout, TrackSpec, movie};
use prost::Message as _;

const FRAMES: usize = 8;

fn base() -> Vec<Main> {
    synthesize(&SynthConfig {
        frames: FRAMES,
        fps: 30.0,
        ..SynthConfig::default()
    })
}

fn tracks(messages: &[Main]) -> (TrackSpec, TrackSpec) {
    let samples = messages.iter().map(|m| m.encode_to_vec()).collect();
    (
        TrackSpec::video(1, messages.len(), 512, 15360),
        TrackSpec::telemetry(2, samples, 512, 15360),
    )
}

fn check_file(bytes: Vec<u8>) -> Report {
    let read = Clip::read("rule.mp4", &bytes, &mut |_| {});
    check_read("rule.mp4", bytes.len() as u64, &read, &Options::default())
}

fn check_messages(messages: &[Main]) -> Report {
    let (video, telemetry) = tracks(messages);
    check_file(movie(&[video, telemetry], &Layout::default()))
}

/// `code` is reported with `severity` and a location matching `frame` and
/// `field` (when given), and no other code is reported except those in `also`.
fn expect(
    report: &Report,
    code: &str,
    severity: Severity,
    frame: Option<usize>,
    field: Option<&str>,
    also: &[&str],
) {
    let found: Vec<_> = report.findings.iter().filter(|f| f.code == code).collect();
    assert!(
        !found.is_empty(),
        "{code} not reported; got {:#?}",
        report.findings
    );
    assert!(
        found.iter().all(|f| f.severity == severity),
        "{code}: {:?}",
        found[0]
    );
    assert!(
        found
            .iter()
            .any(|f| frame.is_none_or(|n| f.location.frame == Some(n))
                && field.is_none_or(|p| f.location.field.as_deref() == Some(p))),
        "{code}: no finding at frame {frame:?} field {field:?}: {found:#?}"
    );
    let others: Vec<&str> = report
        .findings
        .iter()
        .map(|f| f.code)
        .filter(|c| *c != code && !also.contains(c))
        .collect();
    assert!(
        others.is_empty(),
        "{code}: other codes reported too: {others:?}\n{:#?}",
        report.findings
    );
}

fn frame(m: &mut [Main], i: usize) -> &mut gyrolens_core::schema::FrameMetadata {
    m[i].frame.as_mut().unwrap()
}

fn camera(m: &mut [Main]) -> &mut gyrolens_core::schema::header::CameraMetadata {
    m[0].header.as_mut().unwrap().camera.as_mut().unwrap()
}

fn clip_meta(m: &mut [Main]) -> &mut gyrolens_core::schema::header::ClipMetadata {
    m[0].header.as_mut().unwrap().clip.as_mut().unwrap()
}

macro_rules! rule {
    ($name:ident, $code:literal, $sev:ident, $frame:expr, $field:expr, [$($also:literal),*], $mutate:expr) => {
        #[test]
        fn $name() {
            let mut m = base();
            let mutate: fn(&mut Vec<Main>) = $mutate;
            mutate(&mut m);
            expect(&check_messages(&m), $code, Severity::$sev, $frame, $field, &[$($also),*]);
        }
    };
}

#[test]
fn the_clean_base_has_no_findings() {
    let report = check_messages(&base());
    assert!(report.findings.is_empty(), "{:#?}", report.findings);
    assert_eq!(report.count(Severity::Error), 0);
}

#[test]
fn every_rule_has_a_unique_upper_snake_code() {
    let mut codes: Vec<&str> = RULES.iter().map(|r| r.code).collect();
    assert!(codes.iter().all(|c| {
        c.chars()
            .all(|ch| ch.is_ascii_uppercase() || ch == '_' || ch.is_ascii_digit())
    }));
    codes.sort_unstable();
    let before = codes.len();
    codes.dedup();
    assert_eq!(before, codes.len(), "duplicate codes");
}

// ---- container ----

#[test]
fn not_a_movie() {
    expect(
        &check_file(b"plain text, no boxes at all".to_vec()),
        "NOT_A_MOVIE",
        Severity::Error,
        None,
        None,
        &[],
    );
}

#[test]
fn container_malformed() {
    let (video, telemetry) = tracks(&base());
    let mut file = movie(&[video, telemetry], &Layout::default());
    file.extend_from_slice(&[1, 2, 3]);
    let r = check_file(file);
    expect(&r, "CONTAINER_MALFORMED", Severity::Error, None, None, &[]);
    assert!(r.findings[0].location.offset.is_some());
}

#[test]
fn no_telemetry_track() {
    let (video, _) = tracks(&base());
    expect(
        &check_file(movie(&[video], &Layout::default())),
        "NO_TELEMETRY_TRACK",
        Severity::Error,
        None,
        None,
        &[],
    );
}

#[test]
fn telemetry_sample_entry_not_gyrf() {
    let (video, mut telemetry) = tracks(&base());
    telemetry.entries = vec![*b"gpmd"];
    let r = check_file(movie(&[video, telemetry], &Layout::default()));
    expect(
        &r,
        "TELEMETRY_SAMPLE_ENTRY_NOT_GYRF",
        Severity::Warning,
        None,
        Some("moov/trak[2]/mdia"),
        &[],
    );
    assert!(r.findings[0].message.contains("'gpmd'"));
}

#[test]
fn telemetry_handler_not_meta() {
    let (video, mut telemetry) = tracks(&base());
    telemetry.handler = *b"text";
    telemetry.entries = vec![*b"gpmd"];
    let r = check_file(movie(&[video, telemetry], &Layout::default()));
    expect(
        &r,
        "TELEMETRY_HANDLER_NOT_META",
        Severity::Warning,
        None,
        None,
        &["TELEMETRY_SAMPLE_ENTRY_NOT_GYRF"],
    );
}

#[test]
fn multiple_telemetry_tracks() {
    let (video, telemetry) = tracks(&base());
    let mut second = telemetry.clone();
    second.track_id = 3;
    expect(
        &check_file(movie(&[video, telemetry, second], &Layout::default())),
        "MULTIPLE_TELEMETRY_TRACKS",
        Severity::Warning,
        None,
        None,
        &[],
    );
}

#[test]
fn no_video_track() {
    let (_, telemetry) = tracks(&base());
    expect(
        &check_file(movie(&[telemetry], &Layout::default())),
        "NO_VIDEO_TRACK",
        Severity::Warning,
        None,
        None,
        &[],
    );
}

#[test]
fn sample_count_mismatch() {
    let m = base();
    let (_, telemetry) = tracks(&m);
    let video = TrackSpec::video(1, FRAMES + 1, 512, 15360);
    expect(
        &check_file(movie(&[video, telemetry], &Layout::default())),
        "SAMPLE_COUNT_MISMATCH",
        Severity::Error,
        None,
        None,
        &[],
    );
}

#[test]
fn sample_time_mismatch() {
    let (video, mut telemetry) = tracks(&base());
    telemetry.durations[4] = 512 * 2;
    let r = check_file(movie(&[video, telemetry], &Layout::default()));
    expect(
        &r,
        "SAMPLE_TIME_MISMATCH",
        Severity::Error,
        Some(6),
        None,
        &[],
    );
    assert_eq!(r.findings[0].location.sample, Some(5));
}

#[test]
fn sample_decode_failed() {
    let (video, mut telemetry) = tracks(&base());
    telemetry.samples[3] = vec![0xff, 0xff, 0xff, 0xff];
    let r = check_file(movie(&[video, telemetry], &Layout::default()));
    expect(
        &r,
        "SAMPLE_DECODE_FAILED",
        Severity::Error,
        None,
        None,
        &[
            "FRAME_NUMBER_NOT_CONSECUTIVE",
            "FRAME_PERIOD_JITTER",
            "IMU_GAP",
        ],
    );
    let f = r
        .findings
        .iter()
        .find(|f| f.code == "SAMPLE_DECODE_FAILED")
        .unwrap();
    assert_eq!(f.location.sample, Some(3));
    assert!(f.location.offset.is_some());
}

#[test]
fn empty_sample() {
    let (video, mut telemetry) = tracks(&base());
    telemetry.samples[2].clear();
    let r = check_file(movie(&[video, telemetry], &Layout::default()));
    expect(
        &r,
        "EMPTY_SAMPLE",
        Severity::Error,
        None,
        None,
        &[
            "FRAME_NUMBER_NOT_CONSECUTIVE",
            "FRAME_PERIOD_JITTER",
            "IMU_GAP",
        ],
    );
}

// ---- Main ----

rule!(
    magic_string_wrong,
    "MAGIC_STRING_WRONG",
    Error,
    None,
    Some("magic_string"),
    [],
    |m| m[3].magic_string = "GyroflowProtobug".into()
);
rule!(
    protocol_version_unsupported,
    "PROTOCOL_VERSION_UNSUPPORTED",
    Error,
    None,
    Some("protocol_version"),
    [],
    |m| m[2].protocol_version = 2
);
rule!(
    first_sample_no_header,
    "FIRST_SAMPLE_NO_HEADER",
    Error,
    None,
    Some("header"),
    [],
    |m| {
        let h = m[0].header.take();
        m[1].header = h;
    }
);
rule!(
    header_repeated,
    "HEADER_REPEATED",
    Warning,
    None,
    Some("header"),
    [],
    |m| m[5].header = m[0].header.clone()
);
rule!(
    sample_without_frame,
    "SAMPLE_WITHOUT_FRAME",
    Error,
    None,
    Some("frame"),
    [
        "FRAME_NUMBER_NOT_CONSECUTIVE",
        "FRAME_PERIOD_JITTER",
        "IMU_GAP"
    ],
    |m| m[4].frame = None
);

// ---- header ----

rule!(
    camera_identity_empty,
    "CAMERA_IDENTITY_EMPTY",
    Warning,
    None,
    Some("header.camera.camera_brand"),
    [],
    |m| camera(m).camera_brand.clear()
);
rule!(
    pixel_pitch_y_missing,
    "PIXEL_PITCH_Y_MISSING",
    Error,
    None,
    Some("header.camera.pixel_pitch_y_nm"),
    ["OIS_PIXEL_PITCH_MISSING", "IBIS_PIXEL_PITCH_MISSING"],
    |m| camera(m).pixel_pitch_y_nm = 0
);
rule!(
    sensor_size_zero,
    "SENSOR_SIZE_ZERO",
    Warning,
    None,
    Some("header.camera.sensor_pixel_width"),
    ["OIS_SHIFT_EXCEEDS_SENSOR", "IBIS_SHIFT_EXCEEDS_SENSOR"],
    |m| camera(m).sensor_pixel_width = 0
);
rule!(
    imu_orientation_invalid,
    "IMU_ORIENTATION_INVALID",
    Error,
    None,
    Some("header.camera.imu_orientation"),
    [],
    |m| camera(m).imu_orientation = Some("XYx".into())
);
rule!(
    header_rotation_not_unit,
    "HEADER_ROTATION_NOT_UNIT",
    Error,
    None,
    Some("header.camera.quats_rotation"),
    [],
    |m| {
        camera(m).quats_rotation = Some(Quaternion {
            w: 1.0,
            x: 0.1,
            y: 0.0,
            z: 0.0,
        });
    }
);
rule!(
    additional_data_invalid_json,
    "ADDITIONAL_DATA_INVALID_JSON",
    Warning,
    None,
    Some("header.camera.additional_data"),
    [],
    |m| camera(m).additional_data = Some("{not json".into())
);
rule!(
    lens_profile_invalid_json,
    "LENS_PROFILE_INVALID_JSON",
    Warning,
    None,
    Some("header.camera.lens_profile"),
    [],
    |m| camera(m).lens_profile = Some("{\"calib_dimension\": ".into())
);
rule!(
    frame_size_zero,
    "FRAME_SIZE_ZERO",
    Error,
    None,
    Some("header.clip.frame_width"),
    ["FOCAL_LENGTH_INCONSISTENT"],
    |m| clip_meta(m).frame_width = 0
);
rule!(
    frame_rate_invalid,
    "FRAME_RATE_INVALID",
    Error,
    None,
    Some("header.clip.sensor_frame_rate"),
    [],
    |m| clip_meta(m).sensor_frame_rate = 0.0
);
rule!(
    frame_rate_inconsistent,
    "FRAME_RATE_INCONSISTENT",
    Info,
    None,
    Some("header.clip.record_frame_rate"),
    [],
    |m| clip_meta(m).sensor_frame_rate = 120.0
);
rule!(
    file_frame_rate_mismatch,
    "FILE_FRAME_RATE_MISMATCH",
    Warning,
    None,
    Some("header.clip.file_frame_rate"),
    ["FRAME_RATE_INCONSISTENT"],
    |m| clip_meta(m).file_frame_rate = 25.0
);
rule!(
    duration_mismatch,
    "DURATION_MISMATCH",
    Warning,
    None,
    Some("header.clip.duration_us"),
    [],
    |m| clip_meta(m).duration_us = 10_000_000.0
);
rule!(
    rotation_not_multiple_of_90,
    "ROTATION_NOT_MULTIPLE_OF_90",
    Error,
    None,
    Some("header.clip.rotation_degrees"),
    [],
    |m| clip_meta(m).rotation_degrees = 45
);
rule!(
    imu_rate_mismatch,
    "IMU_RATE_MISMATCH",
    Warning,
    None,
    Some("header.clip.imu_sample_rate"),
    [],
    |m| clip_meta(m).imu_sample_rate = 800
);
rule!(
    readout_time_mismatch,
    "READOUT_TIME_MISMATCH",
    Warning,
    None,
    Some("header.clip.frame_readout_time_us"),
    [],
    |m| clip_meta(m).frame_readout_time_us = 9000.0
);
rule!(
    readout_longer_than_frame,
    "READOUT_LONGER_THAN_FRAME",
    Error,
    None,
    Some("header.clip.frame_readout_time_us"),
    ["READOUT_TIME_MISMATCH"],
    |m| clip_meta(m).frame_readout_time_us = 40_000.0
);
rule!(
    readout_direction_invalid,
    "READOUT_DIRECTION_INVALID",
    Error,
    None,
    Some("header.clip.frame_readout_direction"),
    [],
    |m| clip_meta(m).frame_readout_direction = 7
);

#[test]
fn readout_horizontal_says_which_way() {
    let mut m = base();
    clip_meta(&mut m).frame_readout_direction = ReadoutDirection::RightToLeft as i32;
    let r = check_messages(&m);
    expect(
        &r,
        "READOUT_HORIZONTAL",
        Severity::Info,
        None,
        Some("header.clip.frame_readout_direction"),
        &[],
    );
    assert!(
        r.findings[0].message.contains("value 2 = RightToLeft"),
        "{}",
        r.findings[0].message
    );
    assert!(
        r.findings[0]
            .message
            .contains("some consumers swap 2 and 3")
    );
}

// ---- frames ----

rule!(
    frame_number_not_one,
    "FRAME_NUMBER_NOT_ONE",
    Warning,
    Some(1),
    Some("frame.frame_number"),
    ["FRAME_NUMBER_NOT_CONSECUTIVE"],
    |m| frame(m, 0).frame_number = 0
);
rule!(
    frame_number_not_consecutive,
    "FRAME_NUMBER_NOT_CONSECUTIVE",
    Warning,
    Some(4),
    Some("frame.frame_number"),
    [],
    |m| frame(m, 3).frame_number = 9
);
rule!(
    frame_start_not_increasing,
    "FRAME_START_NOT_INCREASING",
    Error,
    Some(4),
    Some("frame.start_timestamp_us"),
    [
        "FRAME_END_BEFORE_START",
        "FRAME_PERIOD_JITTER",
        "OIS_COVERAGE",
        "IBIS_COVERAGE"
    ],
    |m| {
        let s = frame(m, 2).start_timestamp_us;
        frame(m, 3).start_timestamp_us = s;
    }
);
rule!(
    frame_end_not_increasing,
    "FRAME_END_NOT_INCREASING",
    Error,
    Some(4),
    Some("frame.end_timestamp_us"),
    [
        "FRAME_END_BEFORE_START",
        "OIS_COVERAGE",
        "IBIS_COVERAGE",
        "READOUT_TIME_MISMATCH"
    ],
    |m| {
        let e = frame(m, 2).end_timestamp_us;
        frame(m, 3).end_timestamp_us = e;
    }
);
rule!(
    frame_end_before_start,
    "FRAME_END_BEFORE_START",
    Error,
    Some(3),
    Some("frame.end_timestamp_us"),
    ["FRAME_END_NOT_INCREASING", "OIS_COVERAGE", "IBIS_COVERAGE"],
    |m| {
        let f = frame(m, 2);
        f.end_timestamp_us = f.start_timestamp_us - 1.0;
    }
);
rule!(
    frame_period_jitter,
    "FRAME_PERIOD_JITTER",
    Warning,
    Some(5),
    Some("frame.start_timestamp_us"),
    ["IMU_COVERAGE"],
    |m| {
        for i in 4..FRAMES {
            let f = frame(m, i);
            f.start_timestamp_us += 3000.0;
            f.end_timestamp_us += 3000.0;
            for s in &mut f.ois {
                s.sample_timestamp_us = s.sample_timestamp_us.map(|t| t + 3000.0);
            }
            for s in &mut f.ibis {
                s.sample_timestamp_us = s.sample_timestamp_us.map(|t| t + 3000.0);
            }
        }
    }
);
rule!(
    exposure_inconsistent,
    "EXPOSURE_INCONSISTENT",
    Warning,
    Some(2),
    Some("frame.shutter_speed_denominator"),
    [],
    |m| frame(m, 1).shutter_speed_denominator = Some(120)
);
rule!(
    shutter_denominator_zero,
    "SHUTTER_DENOMINATOR_ZERO",
    Error,
    Some(2),
    Some("frame.shutter_speed_denominator"),
    [],
    |m| frame(m, 1).shutter_speed_denominator = Some(0)
);
rule!(
    exposure_longer_than_frame,
    "EXPOSURE_LONGER_THAN_FRAME",
    Warning,
    Some(3),
    Some("frame.exposure_time_us"),
    [
        "EXPOSURE_INCONSISTENT",
        "OIS_COVERAGE",
        "IBIS_COVERAGE",
        "IMU_COVERAGE"
    ],
    |m| frame(m, 2).exposure_time_us = Some(50_000.0)
);
rule!(
    exposure_missing,
    "EXPOSURE_MISSING",
    Info,
    Some(3),
    Some("frame.exposure_time_us"),
    [],
    |m| {
        let f = frame(m, 2);
        f.exposure_time_us = None;
        f.shutter_speed_numerator = None;
        f.shutter_speed_denominator = None;
    }
);
rule!(
    crop_outside_sensor,
    "CROP_OUTSIDE_SENSOR",
    Error,
    Some(2),
    Some("frame.crop_x"),
    ["FOCAL_LENGTH_INCONSISTENT"],
    |m| frame(m, 1).crop_width = Some(5000.0)
);
rule!(
    crop_missing,
    "CROP_MISSING",
    Warning,
    Some(2),
    Some("frame.crop_width"),
    [],
    |m| frame(m, 1).crop_width = None
);
rule!(
    digital_zoom_not_positive,
    "DIGITAL_ZOOM_NOT_POSITIVE",
    Error,
    Some(2),
    Some("frame.digital_zoom_ratio"),
    [],
    |m| frame(m, 1).digital_zoom_ratio = Some(0.0)
);

// ---- lens ----

rule!(
    lens_intrinsics_wrong_length,
    "LENS_INTRINSICS_WRONG_LENGTH",
    Error,
    Some(2),
    Some("frame.lens[0].camera_intrinsic_matrix"),
    [],
    |m| frame(m, 1).lens[0].camera_intrinsic_matrix.truncate(6)
);
rule!(
    lens_focal_not_positive,
    "LENS_FOCAL_NOT_POSITIVE",
    Error,
    Some(2),
    Some("frame.lens[0].camera_intrinsic_matrix"),
    [],
    |m| frame(m, 1).lens[0].camera_intrinsic_matrix[4] = -1.0
);
rule!(
    lens_intrinsics_last_row,
    "LENS_INTRINSICS_LAST_ROW",
    Error,
    Some(2),
    Some("frame.lens[0].camera_intrinsic_matrix"),
    [],
    |m| frame(m, 1).lens[0].camera_intrinsic_matrix[8] = 0.0
);
rule!(
    lens_no_distortion_model,
    "LENS_NO_DISTORTION_MODEL",
    Error,
    Some(2),
    Some("frame.lens[0].distortion"),
    [],
    |m| frame(m, 1).lens[0].distortion = None
);
rule!(
    lens_coefficient_count,
    "LENS_COEFFICIENT_COUNT",
    Error,
    Some(2),
    Some("frame.lens[0].distortion.coefficients"),
    [],
    |m| {
        frame(m, 1).lens[0].distortion = Some(Distortion::OpencvStandard(OpenCvStandard {
            coefficients: vec![0.1; 6],
        }));
    }
);

#[test]
fn lens_coefficient_counts_per_model() {
    let cases: [(Distortion, bool); 6] = [
        (Distortion::NoDistortion(NoDistortion {}), true),
        (
            Distortion::LensfunPoly3(LensFunPoly3 {
                coefficients: vec![0.01],
            }),
            true,
        ),
        (
            Distortion::LensfunPoly3(LensFunPoly3 {
                coefficients: vec![0.01, 0.0],
            }),
            false,
        ),
        (
            Distortion::OpencvStandard(OpenCvStandard {
                coefficients: vec![0.01; 14],
            }),
            true,
        ),
        (
            Distortion::OpencvStandard(OpenCvStandard {
                coefficients: vec![0.01; 13],
            }),
            false,
        ),
        (
            Distortion::OpencvStandard(OpenCvStandard {
                coefficients: vec![0.0; 5],
            }),
            true,
        ),
    ];
    for (d, ok) in cases {
        let mut m = base();
        frame(&mut m, 1).lens[0].distortion = Some(d.clone());
        let r = check_messages(&m);
        let reported = r
            .findings
            .iter()
            .any(|f| f.code == "LENS_COEFFICIENT_COUNT");
        assert_eq!(reported, !ok, "{d:?}: {:#?}", r.findings);
    }
}

fn generic(c: Vec<f32>) -> Option<Distortion> {
    Some(Distortion::GenericPolynomial(GenericPolynomial {
        coefficients: c,
    }))
}

#[test]
fn a_normalized_generic_polynomial_is_clean() {
    let mut m = base();
    frame(&mut m, 1).lens[0].distortion = generic(vec![
        1.0, 0.0, 0.048, 0.0, -0.012, 0.0, 0.0031, 0.0, -0.0006,
    ]);
    let r = check_messages(&m);
    assert!(r.findings.is_empty(), "{:#?}", r.findings);
}

rule!(
    generic_poly_no_focal_length,
    "GENERIC_POLY_NO_FOCAL_LENGTH",
    Error,
    Some(2),
    Some("frame.lens[0].focal_length_mm"),
    [],
    |m| {
        let l = &mut frame(m, 1).lens[0];
        l.distortion = generic(vec![1.0, 0.0, 0.05]);
        l.focal_length_mm = None;
    }
);
rule!(
    generic_poly_c0_out_of_range,
    "GENERIC_POLY_C0_OUT_OF_RANGE",
    Error,
    Some(2),
    Some("frame.lens[0].distortion.coefficients[0]"),
    [],
    |m| {
        frame(m, 1).lens[0].distortion = generic(vec![2.8e-3, 0.0, 1.4e-4]);
    }
);
rule!(
    generic_poly_trailing_zeros,
    "GENERIC_POLY_TRAILING_ZEROS",
    Warning,
    Some(2),
    Some("frame.lens[0].distortion.coefficients"),
    [],
    |m| {
        frame(m, 1).lens[0].distortion = generic(vec![1.0, 0.0, 0.05, 0.0, 0.0]);
    }
);
rule!(
    lens_not_monotonic,
    "LENS_NOT_MONOTONIC",
    Error,
    Some(2),
    Some("frame.lens[0].distortion.coefficients"),
    [],
    |m| {
        // r = θ − 0.5θ³ turns at θ = 0.816 rad (r = 0.544); the corner of this wide lens is at r ≈ 1.27.
        frame(m, 1).lens[0].distortion = generic(vec![1.0, 0.0, -0.5]);
    }
);
rule!(
    focal_length_inconsistent,
    "FOCAL_LENGTH_INCONSISTENT",
    Error,
    Some(2),
    Some("frame.lens[0].focal_length_mm"),
    [],
    |m| frame(m, 1).lens[0].focal_length_mm = Some(3.2)
);
rule!(
    lens_multiple_without_timestamps,
    "LENS_MULTIPLE_WITHOUT_TIMESTAMPS",
    Error,
    Some(2),
    Some("frame.lens[0].sample_timestamp_us"),
    [],
    |m| {
        let l = frame(m, 1).lens[0].clone();
        frame(m, 1).lens.push(l);
    }
);

// ---- IMU ----

rule!(
    imu_timestamp_missing,
    "IMU_TIMESTAMP_MISSING",
    Error,
    Some(3),
    Some("frame.imu[4].sample_timestamp_us"),
    [],
    |m| frame(m, 2).imu[4].sample_timestamp_us = None
);
rule!(
    imu_timestamp_not_monotonic,
    "IMU_TIMESTAMP_NOT_MONOTONIC",
    Error,
    Some(3),
    Some("frame.imu[5].sample_timestamp_us"),
    [],
    |m| {
        let f = frame(m, 2);
        f.imu[5].sample_timestamp_us = f.imu[3].sample_timestamp_us;
    }
);
rule!(
    imu_duplicate_sample,
    "IMU_DUPLICATE_SAMPLE",
    Warning,
    Some(4),
    Some("frame.imu[0]"),
    [],
    |m| {
        let last = *frame(m, 2).imu.last().unwrap();
        frame(m, 3).imu.insert(0, last);
    }
);
rule!(
    imu_gap,
    "IMU_GAP",
    Warning,
    Some(3),
    Some("frame.imu[5]"),
    [],
    |m| {
        frame(m, 2).imu.drain(5..10);
    }
);
rule!(
    imu_coverage,
    "IMU_COVERAGE",
    Warning,
    Some(8),
    Some("frame.imu"),
    [],
    |m| {
        let f = frame(m, FRAMES - 1);
        let end = f.end_timestamp_us;
        f.imu
            .retain(|s| s.sample_timestamp_us.unwrap() < end - 2000.0);
    }
);
rule!(
    gyro_unit_suspect,
    "GYRO_UNIT_SUSPECT",
    Warning,
    None,
    Some("frame.imu.gyroscope_x"),
    [],
    |m| {
        for i in 0..FRAMES {
            for s in &mut frame(m, i).imu {
                s.gyroscope_x = s.gyroscope_x.to_radians();
                s.gyroscope_y = s.gyroscope_y.to_radians();
                s.gyroscope_z = s.gyroscope_z.to_radians();
            }
        }
    }
);
rule!(
    accel_unit_suspect,
    "ACCEL_UNIT_SUSPECT",
    Warning,
    None,
    Some("frame.imu.accelerometer_x"),
    [],
    |m| {
        for i in 0..FRAMES {
            for s in &mut frame(m, i).imu {
                s.accelerometer_x /= 9.80665;
                s.accelerometer_y /= 9.80665;
                s.accelerometer_z /= 9.80665;
            }
        }
    }
);
rule!(
    imu_axis_stuck,
    "IMU_AXIS_STUCK",
    Warning,
    Some(2),
    Some("frame.imu[0].accelerometer_z"),
    [],
    |m| {
        for i in 1..6 {
            for s in &mut frame(m, i).imu {
                s.accelerometer_z = 0.01;
            }
        }
    }
);
rule!(
    imu_saturation,
    "IMU_SATURATION",
    Warning,
    Some(3),
    Some("frame.imu[2].gyroscope_y"),
    [],
    |m| {
        for s in &mut frame(m, 2).imu[2..6] {
            s.gyroscope_y = 250.0;
        }
    }
);

// ---- cross-stream timestamps ----

rule!(
    stream_outside_frames,
    "STREAM_OUTSIDE_FRAMES",
    Warning,
    None,
    Some("frame.gps.sample_timestamp_us"),
    [],
    |m| {
        frame(m, 0).gps[0].sample_timestamp_us = Some(500_000_000.0);
    }
);
rule!(
    timestamp_scale_suspect,
    "TIMESTAMP_SCALE_SUSPECT",
    Error,
    None,
    Some("frame.ois.sample_timestamp_us"),
    ["OIS_COVERAGE"],
    |m| {
        for i in 0..FRAMES {
            for s in &mut frame(m, i).ois {
                s.sample_timestamp_us = s.sample_timestamp_us.map(|t| t / 1000.0);
            }
        }
    }
);

// ---- quaternions ----

rule!(
    quaternion_not_unit,
    "QUATERNION_NOT_UNIT",
    Warning,
    Some(2),
    Some("frame.quaternions[3].quat"),
    [],
    |m| {
        let q = frame(m, 1).quaternions[3].quat.as_mut().unwrap();
        q.w *= 1.004;
    }
);
rule!(
    quaternion_far_from_unit,
    "QUATERNION_FAR_FROM_UNIT",
    Error,
    Some(2),
    Some("frame.quaternions[3].quat"),
    [],
    |m| {
        let q = frame(m, 1).quaternions[3].quat.as_mut().unwrap();
        q.w *= 1.1;
    }
);
rule!(
    quaternion_timestamp_missing,
    "QUATERNION_TIMESTAMP_MISSING",
    Error,
    Some(2),
    Some("frame.quaternions[3].sample_timestamp_us"),
    [],
    |m| frame(m, 1).quaternions[3].sample_timestamp_us = None
);
rule!(
    quaternion_timestamp_not_monotonic,
    "QUATERNION_TIMESTAMP_NOT_MONOTONIC",
    Error,
    Some(2),
    Some("frame.quaternions[4].sample_timestamp_us"),
    [],
    |m| {
        let f = frame(m, 1);
        f.quaternions[4].sample_timestamp_us = f.quaternions[2].sample_timestamp_us;
    }
);
rule!(
    quaternion_sign_flip,
    "QUATERNION_SIGN_FLIP",
    Info,
    Some(2),
    Some("frame.quaternions[3].quat"),
    [],
    |m| {
        let f = frame(m, 1);
        for q in &mut f.quaternions[3..] {
            let v = q.quat.as_mut().unwrap();
            *v = Quaternion {
                w: -v.w,
                x: -v.x,
                y: -v.y,
                z: -v.z,
            };
        }
        let g = frame(m, 2);
        for q in &mut g.quaternions {
            let v = q.quat.as_mut().unwrap();
            *v = Quaternion {
                w: -v.w,
                x: -v.x,
                y: -v.y,
                z: -v.z,
            };
        }
        for i in 3..FRAMES {
            for q in &mut frame(m, i).quaternions {
                let v = q.quat.as_mut().unwrap();
                *v = Quaternion {
                    w: -v.w,
                    x: -v.x,
                    y: -v.y,
                    z: -v.z,
                };
            }
        }
    }
);
rule!(
    quaternion_missing_value,
    "QUATERNION_MISSING_VALUE",
    Error,
    Some(2),
    Some("frame.quaternions[3].quat"),
    [],
    |m| frame(m, 1).quaternions[3].quat = None
);

// ---- OIS / IBIS ----

rule!(
    ois_timestamp_missing,
    "OIS_TIMESTAMP_MISSING",
    Error,
    Some(2),
    Some("frame.ois[1].sample_timestamp_us"),
    [],
    |m| frame(m, 1).ois[1].sample_timestamp_us = None
);
rule!(
    ois_coverage,
    "OIS_COVERAGE",
    Error,
    Some(2),
    Some("frame.ois"),
    [],
    |m| {
        frame(m, 1).ois.truncate(4);
    }
);
rule!(
    ois_no_guard,
    "OIS_NO_GUARD",
    Warning,
    Some(2),
    Some("frame.ois"),
    [],
    |m| {
        frame(m, 1).ois.remove(0);
    }
);
rule!(
    ois_single_sample,
    "OIS_SINGLE_SAMPLE",
    Warning,
    Some(2),
    Some("frame.ois"),
    [],
    |m| {
        frame(m, 1).ois.truncate(1);
    }
);
rule!(
    ois_pixel_pitch_missing,
    "OIS_PIXEL_PITCH_MISSING",
    Error,
    None,
    Some("header.camera.pixel_pitch_x_nm"),
    ["IBIS_PIXEL_PITCH_MISSING"],
    |m| {
        let c = camera(m);
        c.pixel_pitch_x_nm = 0;
        c.pixel_pitch_y_nm = 0;
        for i in 0..FRAMES {
            frame(m, i).lens[0].focal_length_mm = None;
        }
    }
);
rule!(
    ois_shift_exceeds_sensor,
    "OIS_SHIFT_EXCEEDS_SENSOR",
    Error,
    Some(2),
    Some("frame.ois[2].shift_x_nm"),
    [],
    |m| frame(m, 1).ois[2].shift_x_nm = 1e8
);
rule!(
    ibis_timestamp_missing,
    "IBIS_TIMESTAMP_MISSING",
    Error,
    Some(2),
    Some("frame.ibis[1].sample_timestamp_us"),
    [],
    |m| frame(m, 1).ibis[1].sample_timestamp_us = None
);
rule!(
    ibis_coverage,
    "IBIS_COVERAGE",
    Error,
    Some(2),
    Some("frame.ibis"),
    [],
    |m| {
        frame(m, 1).ibis.drain(0..4);
    }
);
rule!(
    ibis_no_guard,
    "IBIS_NO_GUARD",
    Warning,
    Some(2),
    Some("frame.ibis"),
    [],
    |m| {
        frame(m, 1).ibis.pop();
    }
);
rule!(
    ibis_single_sample,
    "IBIS_SINGLE_SAMPLE",
    Warning,
    Some(2),
    Some("frame.ibis"),
    [],
    |m| {
        frame(m, 1).ibis.truncate(1);
    }
);
rule!(
    ibis_pixel_pitch_missing,
    "IBIS_PIXEL_PITCH_MISSING",
    Error,
    None,
    Some("header.camera.pixel_pitch_x_nm"),
    [],
    |m| {
        let c = camera(m);
        c.pixel_pitch_x_nm = 0;
        c.pixel_pitch_y_nm = 0;
        for i in 0..FRAMES {
            let f = frame(m, i);
            f.lens[0].focal_length_mm = None;
            f.ois.clear();
        }
    }
);
rule!(
    ibis_shift_exceeds_sensor,
    "IBIS_SHIFT_EXCEEDS_SENSOR",
    Error,
    Some(2),
    Some("frame.ibis[2].shift_x_nm"),
    [],
    |m| frame(m, 1).ibis[2].shift_x_nm = -1e8
);
rule!(
    ibis_roll_implausible,
    "IBIS_ROLL_IMPLAUSIBLE",
    Warning,
    Some(2),
    Some("frame.ibis[3].roll_angle_degrees"),
    [],
    |m| frame(m, 1).ibis[3].roll_angle_degrees = 57.0
);

// ---- EIS ----

fn eis(data: Option<eis_data::Data>) -> EisData {
    EisData {
        sample_timestamp_us: None,
        data,
    }
}

fn mesh(gw: u32, gh: u32, len: usize, region: f32) -> Option<eis_data::Data> {
    Some(eis_data::Data::MeshWarp(MeshWarpData {
        grid_width: gw,
        grid_height: gh,
        region_width: region,
        region_height: region,
        warped_xy: vec![0.0; len],
    }))
}

#[test]
fn valid_eis_entries_are_clean() {
    let mut m = base();
    frame(&mut m, 1).eis = vec![eis(Some(eis_data::Data::Quaternion(Quaternion {
        w: 1.0,
        x: 0.0,
        y: 0.0,
        z: 0.0,
    })))];
    frame(&mut m, 2).eis = vec![eis(mesh(3, 3, 18, 100.0))];
    frame(&mut m, 3).eis = vec![eis(Some(eis_data::Data::Matrix4x4(Matrix4x4 {
        values: vec![0.0; 16],
    })))];
    let r = check_messages(&m);
    assert!(r.findings.is_empty(), "{:#?}", r.findings);
}

rule!(
    eis_no_variant,
    "EIS_NO_VARIANT",
    Error,
    Some(2),
    Some("frame.eis[0].data"),
    [],
    |m| frame(m, 1).eis = vec![eis(None)]
);
rule!(
    eis_matrix_length,
    "EIS_MATRIX_LENGTH",
    Error,
    Some(2),
    Some("frame.eis[0].matrix_4x4.values"),
    [],
    |m| {
        frame(m, 1).eis = vec![eis(Some(eis_data::Data::Matrix4x4(Matrix4x4 {
            values: vec![0.0; 9],
        })))];
    }
);
rule!(
    eis_mesh_length,
    "EIS_MESH_LENGTH",
    Error,
    Some(2),
    Some("frame.eis[0].mesh_warp.warped_xy"),
    [],
    |m| frame(m, 1).eis = vec![eis(mesh(3, 3, 9, 100.0))]
);
rule!(
    eis_mesh_grid_too_small,
    "EIS_MESH_GRID_TOO_SMALL",
    Error,
    Some(2),
    Some("frame.eis[0].mesh_warp.grid_width"),
    [],
    |m| frame(m, 1).eis = vec![eis(mesh(1, 3, 6, 100.0))]
);
rule!(
    eis_mesh_region_not_positive,
    "EIS_MESH_REGION_NOT_POSITIVE",
    Error,
    Some(2),
    Some("frame.eis[0].mesh_warp.region_width"),
    [],
    |m| frame(m, 1).eis = vec![eis(mesh(2, 2, 8, 0.0))]
);
rule!(
    eis_quaternion_not_unit,
    "EIS_QUATERNION_NOT_UNIT",
    Error,
    Some(2),
    Some("frame.eis[0].quaternion"),
    [],
    |m| {
        frame(m, 1).eis = vec![eis(Some(eis_data::Data::Quaternion(Quaternion {
            w: 2.0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
        })))];
    }
);
rule!(
    eis_timestamp_missing,
    "EIS_TIMESTAMP_MISSING",
    Warning,
    Some(2),
    Some("frame.eis[0].sample_timestamp_us"),
    [],
    |m| {
        let q = Some(eis_data::Data::Quaternion(Quaternion {
            w: 1.0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }));
        frame(m, 1).eis = vec![eis(q.clone()), eis(q)];
    }
);

// ---- GPS ----

rule!(
    gps_latitude_out_of_range,
    "GPS_LATITUDE_OUT_OF_RANGE",
    Error,
    Some(1),
    Some("frame.gps[0].latitude_degrees"),
    [],
    |m| frame(m, 0).gps[0].latitude_degrees = 91.0
);
rule!(
    gps_longitude_out_of_range,
    "GPS_LONGITUDE_OUT_OF_RANGE",
    Error,
    Some(1),
    Some("frame.gps[0].longitude_degrees"),
    [],
    |m| frame(m, 0).gps[0].longitude_degrees = 200.0
);
rule!(
    gps_track_out_of_range,
    "GPS_TRACK_OUT_OF_RANGE",
    Error,
    Some(1),
    Some("frame.gps[0].track_degrees"),
    ["GPS_VELOCITY_INCONSISTENT"],
    |m| frame(m, 0).gps[0].track_degrees = Some(405.0)
);
rule!(
    gps_velocity_inconsistent,
    "GPS_VELOCITY_INCONSISTENT",
    Error,
    Some(1),
    Some("frame.gps[0].speed_mps"),
    [],
    |m| frame(m, 0).gps[0].speed_mps = Some(15.0)
);
rule!(
    gps_accuracy_zero,
    "GPS_ACCURACY_ZERO",
    Warning,
    Some(1),
    Some("frame.gps[0].horizontal_accuracy_m"),
    [],
    |m| frame(m, 0).gps[0].horizontal_accuracy_m = Some(0.0)
);
rule!(
    gps_fix_inconsistent,
    "GPS_FIX_INCONSISTENT",
    Warning,
    Some(1),
    Some("frame.gps[0].is_acquired"),
    [],
    |m| {
        let g = &mut frame(m, 0).gps[0];
        g.fix_type = Some(gps_data::FixType::Fix3D as i32);
        g.is_acquired = false;
    }
);
rule!(
    gps_timestamp_missing,
    "GPS_TIMESTAMP_MISSING",
    Error,
    Some(1),
    Some("frame.gps[1].sample_timestamp_us"),
    [],
    |m| {
        let mut second = frame(m, 0).gps[0];
        second.sample_timestamp_us = None;
        frame(m, 0).gps.push(second);
    }
);

// ---- options ----

#[test]
fn options_ignore_override_and_cap() {
    let mut m = base();
    for i in 0..FRAMES {
        frame(&mut m, i).digital_zoom_ratio = Some(-1.0);
    }
    let (video, telemetry) = tracks(&m);
    let bytes = movie(&[video, telemetry], &Layout::default());
    let clip = Clip::read("x.mp4", &bytes, &mut |_| {}).unwrap();
    let capped = check_clip(
        &clip,
        &Options {
            max_per_code: 3,
            ..Options::default()
        },
    );
    assert_eq!(capped.findings.len(), 3);
    assert!(capped.truncated);
    assert_eq!(capped.code_counts["DIGITAL_ZOOM_NOT_POSITIVE"], FRAMES);
    assert_eq!(capped.count(Severity::Error), FRAMES);
    let mut severity = std::collections::BTreeMap::new();
    severity.insert("DIGITAL_ZOOM_NOT_POSITIVE".to_owned(), Severity::Info);
    let lowered = check_clip(
        &clip,
        &Options {
            severity,
            ..Options::default()
        },
    );
    assert_eq!(lowered.count(Severity::Error), 0);
    assert_eq!(lowered.count(Severity::Info), FRAMES);
    assert!(
        lowered
            .findings
            .iter()
            .all(|f| f.severity == Severity::Info)
    );
    let ignored = check_clip(
        &clip,
        &Options {
            ignore: vec!["DIGITAL_ZOOM_NOT_POSITIVE".into()],
            ..Options::default()
        },
    );
    assert!(ignored.findings.is_empty());
}

/// A still camera whose raw IMU axes are mapped by `axes`, declaring `declared`.
fn still_camera(axes: &str, declared: &str) -> Vec<Main> {
    use gyrolens_core::camera::axes::AxisMapping;
    use gyrolens_core::synth::faults::{Fault, Faults};
    use gyrolens_core::synth::motion::MotionPreset;
    let mut faults = vec![Fault::ImuAxes(AxisMapping::parse(axes).unwrap())];
    if declared != "XYZ" {
        faults.push(Fault::ImuOrientation(AxisMapping::parse(declared).unwrap()));
    }
    synthesize(&SynthConfig {
        frames: FRAMES,
        fps: 30.0,
        motion: MotionPreset::Still,
        faults: Faults::new(faults).unwrap(),
        ..SynthConfig::default()
    })
}

#[test]
fn accel_up_axis_reports_gravity_off_body_x_on_a_still_camera() {
    // Mounted so that "yXZ" would be right (body X = −raw Y): up lands on raw −Y,
    // and with the header's XYZ the checker reads it on body −Y.
    let report = check_messages(&still_camera("yXZ", "XYZ"));
    expect(
        &report,
        "ACCEL_UP_AXIS",
        Severity::Info,
        Some(1),
        Some("frame.imu.accelerometer_x"),
        &[],
    );
    let f = report
        .findings
        .iter()
        .find(|f| f.code == "ACCEL_UP_AXIS")
        .unwrap();
    assert!(
        f.message.contains("body −Y") && f.message.contains("90°"),
        "{}",
        f.message
    );
}

#[test]
fn accel_up_axis_is_quiet_when_the_declared_orientation_undoes_the_mapping() {
    for (axes, declared) in [("XYZ", "XYZ"), ("yXZ", "yXZ"), ("zyx", "zyx")] {
        let report = check_messages(&still_camera(axes, declared));
        assert!(
            !report.findings.iter().any(|f| f.code == "ACCEL_UP_AXIS"),
            "{axes}/{declared}: {:#?}",
            report.findings
        );
    }
}
