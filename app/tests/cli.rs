//! The real `gyrolens` binary on the bundled demo clip and on files built here.

mod common;

use common::{demo_clip, run};
use gyrolens_core::export::jsonl::read_jsonl;
use gyrolens_testkit::mp4::{Layout, TrackSpec, movie};

fn demo() -> String {
    demo_clip().display().to_string()
}

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gyrolens-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn info_summarizes_the_demo_clip() {
    let r = run(&["info", &demo()]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    for expected in [
        "Camera      gyrolens Synthetic camera (serial SYNTH-0001",
        "Clip        640×360 px, 30 fps recorded / 30 sensor / 30 file, 3.000 s",
        "Readout     8000 µs, TopToBottom, measured end − start 8000.0 µs",
        "Lens model  OpenCVFisheye [0.048, -0.012, 0.0031, -0.0006]",
        "found by handler 'meta' with sample entry 'gyrf' (the spec's layout)",
        "Video       track 1, avc1 640×360, 90 frames, 30.000 fps, 3.000 s",
        "imu               3025       90       1000.0          0",
        "gps                  3        3          1.0          0",
        "Decode      all 90 samples decoded",
    ] {
        assert!(
            r.stdout.contains(expected),
            "missing {expected:?} in:\n{}",
            r.stdout
        );
    }
}

#[test]
fn info_json_has_the_same_facts() {
    let r = run(&["info", &demo(), "--json"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(v["telemetry"]["samples"], 90);
    assert_eq!(v["telemetry"]["sample_entry"], "gyrf");
    assert_eq!(v["video"]["frames"], 90);
    assert_eq!(v["video"]["codec"], "avc1");
    assert_eq!(v["streams"][0]["name"], "imu");
    assert_eq!(v["streams"][0]["count"], 3025);
    assert_eq!(v["header"]["clip"]["frameWidth"], 640);
    assert_eq!(v["header"]["camera"]["cameraModel"], "Synthetic camera");
}

#[test]
fn jsonl_export_is_canonical_json_one_main_per_line() {
    let r = run(&["export", &demo(), "--format", "jsonl"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let lines: Vec<&str> = r.stdout.lines().collect();
    assert_eq!(lines.len(), 90);
    let first: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(first["magicString"], "GyroflowProtobuf");
    assert_eq!(first["protocolVersion"], 1);
    assert!(first["header"]["camera"]["pixelPitchXNm"].is_number());
    // The oneof variant is flattened into LensData under its lowerCamelCase name.
    assert!(first["frame"]["lens"][0]["opencvFisheye"]["coefficients"].is_array());
    // Defaults are omitted: TopToBottom (0) and rotation 0 are absent.
    assert!(
        first["header"]["clip"]
            .get("frameReadoutDirection")
            .is_none()
    );
    assert!(first["header"]["clip"].get("rotationDegrees").is_none());
    let second: serde_json::Value = serde_json::from_str(lines[1]).unwrap();
    assert!(second.get("header").is_none());
    assert_eq!(second["frame"]["frameNumber"], 2);
    assert_eq!(read_jsonl(&r.stdout).unwrap().len(), 90);
}

#[test]
fn csv_exports_have_units_in_the_header_and_one_row_per_sample() {
    let imu = run(&["export", &demo(), "--format", "csv", "--stream", "imu"]);
    assert_eq!(imu.code, Some(0), "{}", imu.stderr);
    let mut lines = imu.stdout.lines();
    assert_eq!(
        lines.next().unwrap(),
        "frame,time_us,timestamp_given,gyro_x_dps,gyro_y_dps,gyro_z_dps,accel_x_mps2,accel_y_mps2,accel_z_mps2,mag_x_ut,mag_y_ut,mag_z_ut"
    );
    assert_eq!(lines.count(), 3025);
    let frames = run(&["export", &demo(), "--format", "csv", "--stream", "frames"]);
    let rows: Vec<&str> = frames.stdout.lines().collect();
    assert_eq!(rows.len(), 91);
    assert!(rows[0].starts_with(
        "frame,frame_number,start_timestamp_us,end_timestamp_us,video_time_us,iso,exposure_us"
    ));
    assert!(
        rows[1].starts_with("1,1,1000000,1008000,0,100,4166.66"),
        "{}",
        rows[1]
    );
    let ois = run(&[
        "export",
        &demo(),
        "--format",
        "csv",
        "--stream",
        "ois",
        "-o",
        temp("ois.csv").to_str().unwrap(),
    ]);
    assert_eq!(ois.code, Some(0));
    assert_eq!(
        std::fs::read_to_string(temp("ois.csv"))
            .unwrap()
            .lines()
            .count(),
        721
    );
}

/// export → inject into another video → export gives the same JSONL, byte for byte.
#[test]
fn export_inject_export_round_trips_through_the_binary() {
    let jsonl = run(&["export", &demo(), "--format", "jsonl"]).stdout;
    let telemetry = temp("roundtrip.jsonl");
    std::fs::write(&telemetry, &jsonl).unwrap();
    let video = temp("video.mp4");
    std::fs::write(
        &video,
        movie(
            &[TrackSpec::video(1, 90, 1001, 30000)],
            &Layout {
                moov_first: true,
                ..Layout::default()
            },
        ),
    )
    .unwrap();
    let out = temp("injected.mp4");
    let r = run(&[
        "inject",
        "--video",
        video.to_str().unwrap(),
        "--telemetry",
        telemetry.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stderr.contains("telemetry track 2 with 90 samples"),
        "{}",
        r.stderr
    );
    let again = run(&["export", out.to_str().unwrap(), "--format", "jsonl"]);
    assert_eq!(again.code, Some(0), "{}", again.stderr);
    assert!(again.stdout == jsonl, "JSONL changed through inject");
}

#[test]
fn inject_refuses_a_frame_count_mismatch_unless_forced() {
    let jsonl = run(&["export", &demo(), "--format", "jsonl"]).stdout;
    let short: String = jsonl.lines().take(89).map(|l| format!("{l}\n")).collect();
    let telemetry = temp("short.jsonl");
    std::fs::write(&telemetry, short).unwrap();
    let video = temp("video90.mp4");
    std::fs::write(
        &video,
        movie(&[TrackSpec::video(1, 90, 1001, 30000)], &Layout::default()),
    )
    .unwrap();
    let out = temp("short.mp4");
    let args = [
        "inject",
        "--video",
        video.to_str().unwrap(),
        "--telemetry",
        telemetry.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    let r = run(&args);
    assert_eq!(r.code, Some(1));
    assert!(
        r.stderr
            .contains("89 telemetry messages but the video has 90 frames"),
        "{}",
        r.stderr
    );
    assert!(!out.exists(), "a refused inject leaves no output behind");
    let forced = run(&[&args[..], &["--force"]].concat());
    assert_eq!(forced.code, Some(0), "{}", forced.stderr);
}

#[test]
fn inject_reports_the_line_of_bad_jsonl() {
    let telemetry = temp("bad.jsonl");
    std::fs::write(
        &telemetry,
        "{\"magicString\":\"GyroflowProtobuf\"}\n{\"frame\": 3}\n",
    )
    .unwrap();
    let r = run(&[
        "inject",
        "--video",
        &demo(),
        "--telemetry",
        telemetry.to_str().unwrap(),
        "-o",
        temp("x.mp4").to_str().unwrap(),
    ]);
    assert_eq!(r.code, Some(1));
    assert!(
        r.stderr
            .contains("line 2, column 11 (at frame): invalid type: integer `3`"),
        "{}",
        r.stderr
    );
}

#[test]
fn inject_refuses_messages_its_checker_would_fail_unless_forced() {
    let good = run(&["export", &demo(), "--format", "jsonl"]).stdout;
    let lines: Vec<&str> = good.lines().collect();
    let out = temp("validated.mp4");
    let inject = |name: &str, text: &str, force: bool| {
        let path = temp(name);
        std::fs::write(&path, text).unwrap();
        let mut args = vec![
            "inject".to_owned(),
            "--video".into(),
            demo(),
            "--telemetry".into(),
            path.to_str().unwrap().into(),
            "-o".into(),
            out.to_str().unwrap().into(),
            "--replace".into(),
        ];
        if force {
            args.push("--force".into());
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        run(&args)
    };
    let no_magic = good.replacen("\"magicString\":\"GyroflowProtobuf\",", "", 3);
    let r = inject("no-magic.jsonl", &no_magic, false);
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    assert!(
        r.stderr.contains("would make a file its own checker fails (--force writes it anyway): line 1 (at magic_string): the magic string is \"\""),
        "{}",
        r.stderr
    );
    let mut empty = lines.clone();
    empty[4] = "{}";
    let r = inject("empty.jsonl", &(empty.join("\n") + "\n"), false);
    assert!(
        r.stderr.contains("line 5 (at magic_string)"),
        "{}",
        r.stderr
    );
    assert_eq!(
        inject("empty.jsonl", &(empty.join("\n") + "\n"), true).code,
        Some(0)
    );
    let mut headless = lines.clone();
    headless.remove(0);
    let r = inject("headless.jsonl", &(headless.join("\n") + "\n"), true);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    // A byte-order mark is fine; a byte that is not UTF-8 is named by line and column.
    let r = inject("bom.jsonl", &format!("\u{feff}{good}"), false);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let mut broken = good.clone().into_bytes();
    let third = lines[0].len() + lines[1].len() + 2;
    broken[third + 5] = 0xff;
    let path = temp("latin.jsonl");
    std::fs::write(&path, &broken).unwrap();
    let r = run(&[
        "inject",
        "--video",
        &demo(),
        "--telemetry",
        path.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--replace",
    ]);
    assert!(
        r.stderr.contains(&format!(
            "line 3, column 6: not UTF-8 text (byte {} of the file)",
            third + 5
        )),
        "{}",
        r.stderr
    );
}

#[test]
fn boxes_prints_the_tree_with_key_fields() {
    let r = run(&["boxes", &demo()]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stdout.contains("[hdlr] @"), "{}", r.stdout);
    assert!(
        r.stdout
            .contains("handler_type=meta name=GyroflowTelemetry")
    );
    assert!(r.stdout.contains("[gyrf] @"));
    assert!(r.stdout.contains("[avc1] @") && r.stdout.contains("width=640 height=360"));
    let json = run(&["boxes", &demo(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json.stdout).unwrap();
    let top: Vec<&str> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["type"].as_str().unwrap())
        .collect();
    assert_eq!(top, ["ftyp", "free", "mdat", "mdat", "moov"]);
}

#[test]
fn usage_and_io_errors_exit_2() {
    let missing = run(&["info", "/nonexistent/clip.mp4"]);
    assert_eq!(missing.code, Some(2));
    assert!(
        missing.stderr.contains("cannot read /nonexistent/clip.mp4"),
        "{}",
        missing.stderr
    );
    assert_eq!(run(&["info"]).code, Some(2));
    assert_eq!(
        run(&["export", &demo(), "--format", "jsonl", "--stream", "imu"]).code,
        Some(2)
    );
    assert_eq!(run(&["frobnicate"]).code, Some(2));
}

#[test]
fn a_file_that_is_not_a_movie_exits_1() {
    let path = temp("notes.txt");
    std::fs::write(&path, "these are not the boxes you are looking for").unwrap();
    let r = run(&["info", path.to_str().unwrap()]);
    assert_eq!(r.code, Some(1));
    assert!(
        r.stderr
            .contains("this looks like a text file, not an MP4/MOV movie"),
        "{}",
        r.stderr
    );
}

/// The README's exit-code table, one row per case: what is run, the code,
/// and what it says.
#[test]
fn every_exit_code_is_the_documented_one() {
    let garbage = temp("garbage.mp4");
    std::fs::write(
        &garbage,
        (0..4000u32)
            .map(|i| (i * 7919 % 251) as u8)
            .collect::<Vec<u8>>(),
    )
    .unwrap();
    let empty = temp("empty.mp4");
    std::fs::write(&empty, b"").unwrap();
    let jpeg = temp("photo.mp4");
    std::fs::write(
        &jpeg,
        [&b"\xff\xd8\xff\xe0\x00\x10JFIF\x00"[..], &[7u8; 300]].concat(),
    )
    .unwrap();
    let demo_bytes = std::fs::read(demo_clip()).unwrap();
    let cut = temp("cut.mp4");
    // The demo's moov sits after its mdat: cutting the mdat loses the index.
    std::fs::write(&cut, &demo_bytes[..demo_bytes.len() / 2]).unwrap();
    let text_json = temp("text.json");
    std::fs::write(&text_json, "this is no profile").unwrap();
    let binary_json = temp("binary.json");
    std::fs::write(&binary_json, [0xffu8, 0xfe, 0x00, 0x81, 0x13]).unwrap();
    let dir = std::env::temp_dir();
    let (g, e, j, c, t, b, d) = (
        garbage.to_str().unwrap(),
        empty.to_str().unwrap(),
        jpeg.to_str().unwrap(),
        cut.to_str().unwrap(),
        text_json.to_str().unwrap(),
        binary_json.to_str().unwrap(),
        dir.to_str().unwrap(),
    );
    let demo = demo();
    let rows: Vec<(Vec<&str>, i32, &str)> = vec![
        (vec!["info", &demo], 0, ""),
        (vec!["boxes", &demo], 0, ""),
        (
            vec!["info", "/nonexistent/clip.mp4"],
            2,
            "cannot read /nonexistent/clip.mp4: No such file",
        ),
        (vec!["info", d], 2, "is a directory, not a clip"),
        (vec!["boxes", d], 2, "is a directory, not a file"),
        (vec!["info", g], 1, "no moov box"),
        (vec!["boxes", g], 1, "no moov box"),
        (vec!["info", e], 1, "the file is empty (0 bytes)"),
        (vec!["boxes", e], 1, "the file is empty (0 bytes)"),
        (
            vec!["info", j],
            1,
            "this looks like a JPEG image, not an MP4/MOV movie",
        ),
        (vec!["info", c], 0, ""),
        (vec!["boxes", c], 1, "the file looks cut short"),
        (vec!["check", c], 1, "error RECOVERED_WITHOUT_INDEX"),
        (vec!["lens", "show", t], 1, "text.json"),
        (
            vec!["lens", "show", b],
            1,
            "not a lens profile: line 1, column 1: not UTF-8 text (byte 0 of the file)",
        ),
        (
            vec!["lens", "show", &demo, "--frame", "0"],
            2,
            "frame 0 does not exist",
        ),
        (
            vec!["lens", "fit", &demo, "--to", "generic", "--terms", "13"],
            2,
            "takes 1 to 12 terms",
        ),
        (
            vec!["lens", "fit", &demo, "--to", "generic", "--terms", "many"],
            2,
            "--terms takes a number",
        ),
        (vec!["check", &demo, "--rules"], 2, "cannot be used with"),
        (vec!["inof"], 2, "did you mean `gyrolens info`?"),
        (vec!["chekc", &demo], 2, "did you mean `gyrolens check`?"),
        (vec!["frobnicate"], 2, "no such command or file"),
        (
            vec!["export", &demo, "--format", "jsonl", "--stream", "imu"],
            2,
            "--stream selects a CSV stream",
        ),
    ];
    for (args, code, says) in rows {
        let r = run(&args);
        assert_eq!(r.code, Some(code), "{args:?}: {}", r.stderr);
        // Errors go to standard error; `check` reports its findings on standard output.
        let said = if args[0] == "check" && code == 1 {
            &r.stdout
        } else {
            &r.stderr
        };
        assert!(said.contains(says), "{args:?}: {said}");
        // Each message is said once.
        if !says.is_empty() {
            assert_eq!(said.matches(says).count(), 1, "{args:?}: {said}");
        }
    }
}

#[test]
fn exports_select_frames_or_times_and_cover_eis_lens_and_gps_detail() {
    let frames = run(&[
        "export",
        &demo(),
        "--format",
        "csv",
        "--stream",
        "lens",
        "--frames",
        "3-4",
    ]);
    assert_eq!(frames.code, Some(0), "{}", frames.stderr);
    let rows: Vec<&str> = frames.stdout.lines().collect();
    assert_eq!(
        rows[0],
        "frame,time_us,timestamp_given,focal_length_mm,f_number,focus_distance_mm,fx_px,fy_px,model"
    );
    assert_eq!(rows.len(), 3, "{}", frames.stdout);
    assert!(
        rows[1].starts_with("3,") && rows[2].starts_with("4,"),
        "{}",
        frames.stdout
    );
    assert!(rows[1].ends_with(",OpenCVFisheye"), "{}", rows[1]);
    // Times are seconds since the first frame: the demo runs at 30 fps.
    let times = run(&[
        "export",
        &demo(),
        "--format",
        "csv",
        "--stream",
        "frames",
        "--from",
        "1",
        "--to",
        "1.1",
    ]);
    let first: Vec<&str> = times
        .stdout
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(first, ["31", "32", "33", "34"]);
    let gps = run(&["export", &demo(), "--format", "csv", "--stream", "gps"]);
    let header = gps.stdout.lines().next().unwrap();
    assert!(header.ends_with(",fix_type,horizontal_accuracy_m,vertical_accuracy_m,speed_accuracy_mps,velocity_east_mps,velocity_north_mps,velocity_up_mps"), "{header}");
    assert!(
        gps.stdout.lines().nth(1).unwrap().contains(",Fix3D,"),
        "{}",
        gps.stdout
    );
    let eis = run(&["export", &demo(), "--format", "csv", "--stream", "eis"]);
    assert_eq!(eis.code, Some(0));
    assert!(
        eis.stdout
            .starts_with("frame,time_us,timestamp_given,kind,w,x,y,z,"),
        "{}",
        eis.stdout
    );
    // A JSONL excerpt carries the header, so it stands on its own.
    let jsonl = run(&["export", &demo(), "--format", "jsonl", "--frames", "10-12"]);
    let messages = read_jsonl(&jsonl.stdout).unwrap();
    assert_eq!(messages.len(), 3);
    assert!(messages[0].header.is_some());
    assert_eq!(messages[0].frame.as_ref().unwrap().frame_number, 10);
    for bad in [
        &["--frames", "0-3"][..],
        &["--frames", "5-999"],
        &["--from", "2", "--to", "1"],
        &["--from", "-1"],
    ] {
        let r = run(&[&["export", &demo(), "--format", "csv"][..], bad].concat());
        assert_eq!(r.code, Some(2), "{bad:?}: {}", r.stderr);
    }
}

#[test]
fn inject_replace_swaps_the_telemetry_track() {
    let jsonl = run(&["export", &demo(), "--format", "jsonl"]).stdout;
    // Change every frame's number by nothing but the ISO: a visibly new telemetry.
    let changed: String = jsonl.replace("\"iso\":100", "\"iso\":200");
    assert_ne!(changed, jsonl);
    let telemetry = temp("changed.jsonl");
    std::fs::write(&telemetry, &changed).unwrap();
    let out = temp("replaced.mp4");
    let args = [
        "inject",
        "--video",
        &demo(),
        "--telemetry",
        telemetry.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    let refused = run(&args);
    assert_eq!(refused.code, Some(1));
    assert!(
        refused.stderr.contains("--replace swaps it"),
        "{}",
        refused.stderr
    );
    let r = run(&[&args[..], &["--replace"]].concat());
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stderr.contains("(track 2, the telemetry it had, is gone"),
        "{}",
        r.stderr
    );
    let back = run(&["export", out.to_str().unwrap(), "--format", "jsonl"]).stdout;
    assert_eq!(read_jsonl(&back).unwrap(), read_jsonl(&changed).unwrap());
    let check = run(&["check", out.to_str().unwrap()]);
    assert_eq!(check.code, Some(0), "{}", check.stdout);
    let boxes = run(&["boxes", out.to_str().unwrap()]).stdout;
    assert_eq!(boxes.matches("[trak]").count(), 2, "{boxes}");
}
