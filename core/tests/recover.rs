//! Recordings cut short: every telemetry sample whose bytes survive is read
//! back identical, from files cut at many points and with the `moov` removed;
//! the rebuilt movie holds the surviving video samples byte for byte.

use gyrolens_core::clip::Clip;
use gyrolens_core::container::{BoxTree, Movie};
use gyrolens_core::rebuild::{Proof, RebuildReport, Reference, rebuild};

fn asset(name: &str) -> Vec<u8> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets")
        .join(name);
    std::fs::read(path).expect("a bundled clip")
}

fn demo() -> Vec<u8> {
    asset("demo.mp4")
}

/// The demo in H.264 and in HEVC (the same frames re-encoded by libx265
/// with B-frames and open GOPs, the same telemetry).
fn both_codecs() -> [(&'static str, Vec<u8>); 2] {
    [("H.264", demo()), ("HEVC", asset("demo_hevc.mp4"))]
}

fn reference_of(file: &[u8]) -> Reference {
    let movie = Movie::read(&file, &BoxTree::read(&file));
    Reference::from_movie(&movie).unwrap()
}

/// The (offset, size) of every sample of the track with handler `handler`, from the index.
fn indexed_samples(file: &[u8], handler: &[u8; 4]) -> Vec<(u64, u32)> {
    let movie = Movie::read(&file, &BoxTree::read(&file));
    let track = movie
        .tracks
        .iter()
        .find(|t| &t.handler_type.0 == handler)
        .expect("the track");
    track.samples.iter().map(|s| (s.offset, s.size)).collect()
}

fn bytes_of(file: &[u8], (offset, size): (u64, u32)) -> &[u8] {
    &file[offset as usize..offset as usize + size as usize]
}

fn moov_offset(file: &[u8]) -> usize {
    BoxTree::read(&file).top(b"moov").expect("a moov").offset as usize
}

/// Each video frame's bytes and presentation time (µs), in decode order.
fn timed_frames(bytes: &[u8]) -> Vec<(Vec<u8>, i64)> {
    let movie = Movie::read(&bytes, &BoxTree::read(&bytes));
    let track = movie
        .tracks
        .iter()
        .find(|t| &t.handler_type.0 == b"vide")
        .unwrap()
        .clone();
    track
        .samples
        .iter()
        .map(|s| {
            let data = bytes_of(bytes, (s.offset, s.size)).to_vec();
            let t = track.presentation_time_us(s, movie.movie_timescale).round() as i64;
            (data, t)
        })
        .collect()
}

#[test]
fn every_intact_sample_of_a_cut_recording_is_recovered_identical() {
    let file: &[u8] = &demo();
    let telemetry = indexed_samples(file, b"meta");
    let moov = moov_offset(file);
    // Cut points through the video, the telemetry, the moov, and the moov removed.
    let mut cuts: Vec<usize> = (1..=40).map(|k| moov * k / 41).collect();
    cuts.extend([moov, moov + 100]);
    let mut recovered_some = 0;
    for cut in cuts {
        let bytes = &file[..cut];
        let survivors: Vec<(u64, u32)> = telemetry
            .iter()
            .copied()
            .filter(|&(o, s)| o + u64::from(s) <= cut as u64)
            .collect();
        let clip = match Clip::read("cut.mp4", &bytes, &mut |_| {}) {
            Ok(clip) => clip,
            Err(e) => {
                assert!(survivors.is_empty(), "cut at {cut}: {e}");
                continue;
            }
        };
        let recovery = clip.recovery.as_ref().expect("read by recovery");
        assert!(recovery.describe().contains("recovered by scanning"));
        let found: Vec<(u64, u32)> = clip.samples.iter().map(|s| (s.offset, s.size)).collect();
        assert_eq!(found, survivors, "cut at {cut}");
        for (sample, &place) in clip.samples.iter().zip(&survivors) {
            let original: gyrolens_core::schema::Main =
                prost::Message::decode(bytes_of(file, place)).unwrap();
            assert_eq!(sample.message, original, "cut at {cut}");
        }
        // A message cut in its middle is reported, not guessed.
        let cut_in_a_message = telemetry
            .iter()
            .any(|&(o, s)| o + 18 <= cut as u64 && (cut as u64) < o + u64::from(s));
        assert_eq!(
            !recovery.scan.damaged.is_empty(),
            cut_in_a_message,
            "cut at {cut}: {:?}",
            recovery.scan.damaged
        );
        recovered_some += 1;
    }
    assert!(recovered_some > 5);
}

#[test]
fn frame_times_come_from_the_messages_and_gaps_are_named() {
    let file: &[u8] = &demo();
    let telemetry = indexed_samples(file, b"meta");
    let moov = moov_offset(file);
    // Remove the moov and blank out samples 10 and 11 (a damaged stretch).
    let mut bytes = file[..moov].to_vec();
    for &(offset, size) in &telemetry[10..12] {
        bytes[offset as usize..(offset + u64::from(size)) as usize].fill(0);
    }
    let clip = Clip::read("holed.mp4", &&bytes[..], &mut |_| {}).unwrap();
    let recovery = clip.recovery.as_ref().unwrap();
    assert_eq!(clip.samples.len(), telemetry.len() - 2);
    assert_eq!(recovery.missing_count(), 2, "{:?}", recovery.missing);
    assert_eq!(recovery.missing[0].after_sample, 9);
    assert!(recovery.describe().contains("2 frames missing"));
    let start = clip.frame(0).unwrap().start_timestamp_us;
    for (n, f) in clip.frames.iter().enumerate() {
        let stamp = clip.frame(n).unwrap().start_timestamp_us - start;
        assert!((clip.samples[f.sample].container_time_us - stamp).abs() < 1.0);
    }
}

#[test]
fn the_rebuilt_movie_holds_the_surviving_samples_byte_for_byte() {
    for (codec, file) in both_codecs() {
        surviving_samples_byte_for_byte(codec, &file);
    }
}

fn surviving_samples_byte_for_byte(codec: &str, file: &[u8]) {
    let video = indexed_samples(file, b"vide");
    let telemetry = indexed_samples(file, b"meta");
    let reference = reference_of(file);
    let moov = moov_offset(file);
    let end_of = |(o, s): (u64, u32)| (o + u64::from(s)) as usize;
    for cut in [moov, telemetry[60].0 as usize + 40, end_of(telemetry[5])] {
        let damaged = &file[..cut];
        let mut out = Vec::new();
        let report = rebuild(&damaged, Some(&reference), &mut out).unwrap();
        let survivors = |samples: &[(u64, u32)]| -> Vec<Vec<u8>> {
            samples
                .iter()
                .filter(|&&(o, s)| o + u64::from(s) <= cut as u64)
                .map(|&p| bytes_of(file, p).to_vec())
                .collect()
        };
        let rebuilt_video: Vec<Vec<u8>> = indexed_samples(&out, b"vide")
            .into_iter()
            .map(|p| bytes_of(&out, p).to_vec())
            .collect();
        assert_eq!(rebuilt_video, survivors(&video), "{codec}: cut at {cut}");
        let rebuilt_telemetry: Vec<Vec<u8>> = indexed_samples(&out, b"meta")
            .into_iter()
            .map(|p| bytes_of(&out, p).to_vec())
            .collect();
        assert_eq!(
            rebuilt_telemetry,
            survivors(&telemetry),
            "{codec}: cut at {cut}"
        );
        assert_eq!(report.video_frames, Some(rebuilt_video.len()), "{codec}");
        // The rebuilt file reads through its own index.
        let clip = Clip::read("rebuilt.mp4", &&out[..], &mut |_| {}).unwrap();
        assert!(clip.recovery.is_none());
        assert_eq!(
            clip.video.as_ref().unwrap().frame_count,
            rebuilt_video.len(),
            "{codec}"
        );
    }
    // Cut inside the video, before any telemetry: the video alone with a
    // reference, nothing without one, and it says so.
    let cut = &file[..end_of(video[50])];
    let mut out = Vec::new();
    let report = rebuild(&cut, Some(&reference), &mut out).unwrap();
    assert_eq!(report.telemetry_samples, 0, "{codec}");
    assert_eq!(report.video_frames, Some(51), "{codec}");
    let movie = Movie::read(&&out[..], &BoxTree::read(&&out[..]));
    assert!(movie.tracks.iter().all(|t| &t.handler_type.0 != b"meta"));
    let error = rebuild(&cut, None, &mut Vec::new())
        .unwrap_err()
        .to_string();
    assert!(
        error.starts_with("no intact telemetry message was found in the data"),
        "{error}"
    );
}

#[test]
fn the_rebuilt_video_plays_in_the_original_order() {
    for (codec, file) in &both_codecs() {
        let reference = reference_of(file);
        let mut out = Vec::new();
        rebuild(&&file[..moov_offset(file)], Some(&reference), &mut out).unwrap();
        // Each sample's presentation time, in decode order (the B-frames' reordering).
        let times =
            |bytes: &[u8]| -> Vec<i64> { timed_frames(bytes).into_iter().map(|f| f.1).collect() };
        assert_eq!(times(&out), times(file), "{codec}");
    }
}

#[test]
fn interleaved_video_and_telemetry_without_an_index_are_told_apart() {
    for (codec, file) in both_codecs() {
        interleaved_samples_told_apart(codec, &file);
    }
}

fn interleaved_samples_told_apart(codec: &str, file: &[u8]) {
    let video = indexed_samples(file, b"vide");
    let telemetry = indexed_samples(file, b"meta");
    // A camera's layout: each frame's video sample, then its telemetry sample,
    // in one mdat, with no moov (the power went before it was written).
    let mut body = Vec::new();
    for (&v, &t) in video.iter().zip(&telemetry).take(30) {
        body.extend_from_slice(bytes_of(file, v));
        body.extend_from_slice(bytes_of(file, t));
    }
    let mut bytes = b"\x00\x00\x00\x10ftypisom\x00\x00\x00\x00".to_vec();
    bytes.extend_from_slice(&((body.len() + 8) as u32).to_be_bytes());
    bytes.extend_from_slice(b"mdat");
    bytes.extend_from_slice(&body);
    let reference = reference_of(file);
    let mut out = Vec::new();
    let report = rebuild(&&bytes[..], Some(&reference), &mut out).unwrap();
    assert_eq!(report.telemetry_samples, 30, "{codec}");
    assert_eq!(report.video_frames, Some(30), "{codec}");
    let rebuilt: Vec<Vec<u8>> = indexed_samples(&out, b"vide")
        .into_iter()
        .map(|p| bytes_of(&out, p).to_vec())
        .collect();
    let original: Vec<Vec<u8>> = video[..30]
        .iter()
        .map(|&p| bytes_of(file, p).to_vec())
        .collect();
    assert_eq!(rebuilt, original, "{codec}");
}

#[test]
fn a_placeholder_mdat_size_does_not_hide_the_video() {
    for (codec, file) in both_codecs() {
        placeholder_mdat_size(codec, &file);
    }
}

fn placeholder_mdat_size(codec: &str, file: &[u8]) {
    let reference = reference_of(file);
    let frames = indexed_samples(file, b"vide").len();
    let mut damaged = file[..moov_offset(file)].to_vec();
    let tree = BoxTree::read(&&damaged[..]);
    let mdat = tree
        .boxes
        .iter()
        .find(|b| &b.fourcc.0 == b"mdat")
        .expect("an mdat")
        .clone();
    // The size a camera writes before any data: the header alone.
    let at = mdat.offset as usize;
    if mdat.large_size {
        damaged[at + 8..at + 16].copy_from_slice(&16u64.to_be_bytes());
    } else {
        damaged[at..at + 4].copy_from_slice(&8u32.to_be_bytes());
    }
    let mut out = Vec::new();
    let report = rebuild(&&damaged[..], Some(&reference), &mut out).expect("rebuilt");
    assert_eq!(report.video_frames, Some(frames), "{codec}");
    assert_eq!(
        report.telemetry_samples,
        indexed_samples(file, b"meta").len(),
        "{codec}"
    );
}

#[test]
fn a_reference_from_another_setup_is_refused_not_trusted() {
    let file: &[u8] = &demo();
    let other = std::fs::read(
        gyrolens_testkit::run::workspace_root().join("assets/examples/firmware-bug.mp4"),
    )
    .unwrap();
    let reference = {
        let movie = Movie::read(&&other[..], &BoxTree::read(&&other[..]));
        Reference::from_movie(&movie).unwrap()
    };
    let error = rebuild(
        &&file[..moov_offset(file)],
        Some(&reference),
        &mut Vec::new(),
    )
    .unwrap_err()
    .to_string();
    assert!(error.contains("does not fit this recording"), "{error}");
}

#[test]
fn a_lost_video_frame_leaves_its_place_so_later_frames_keep_their_time() {
    for (codec, file) in both_codecs() {
        lost_frame_keeps_times(codec, &file);
    }
}

fn lost_frame_keeps_times(codec: &str, file: &[u8]) {
    let reference = reference_of(file);
    let original = timed_frames(file);
    // Frame 70 in decode order is lost: its bytes are gone from the data.
    let (lost_offset, lost_size) = indexed_samples(file, b"vide")[70];
    let mut damaged = file[..moov_offset(file)].to_vec();
    damaged.drain(lost_offset as usize..(lost_offset + u64::from(lost_size)) as usize);
    let mut out = Vec::new();
    let report = rebuild(&&damaged[..], Some(&reference), &mut out).expect("rebuilt");
    assert_eq!(report.video_frames, Some(original.len() - 1), "{codec}");
    assert_eq!(report.missing_video_frames, 1, "{codec}");
    let rebuilt = timed_frames(&out);
    // Shift both to the first frame shown, then every surviving frame is
    // shown when it was.
    let first = |v: &[(Vec<u8>, i64)]| v.iter().map(|f| f.1).min().unwrap();
    let (a, b) = (first(&original), first(&rebuilt));
    for (data, t) in &rebuilt {
        let (_, was) = original
            .iter()
            .find(|(d, _)| d == data)
            .expect("a frame of the original");
        assert_eq!(t - b, was - a, "{codec}: a frame moved in time");
    }
}

/// The HEVC demo's NAL units of `nal_type` from its `hvcC`.
fn hevc_parameter_sets(reference: &Reference) -> Vec<Vec<u8>> {
    reference
        .video
        .parameter_sets
        .iter()
        .filter(|n| matches!(n[0] >> 1 & 0x3f, 32..=34))
        .cloned()
        .collect()
}

#[test]
fn hevc_parameter_sets_carried_in_the_stream_stay_with_their_keyframes() {
    let file: &[u8] = &asset("demo_hevc.mp4");
    let reference = reference_of(file);
    let sets = hevc_parameter_sets(&reference);
    assert_eq!(sets.len(), 3, "VPS, SPS and PPS");
    // As an `hev1` camera writes them: VPS, SPS, PPS before every keyframe.
    let movie = Movie::read(&file, &BoxTree::read(&file));
    let track = movie
        .tracks
        .iter()
        .find(|t| &t.handler_type.0 == b"vide")
        .unwrap();
    let in_band: Vec<u8> = sets
        .iter()
        .flat_map(|n| {
            (n.len() as u32)
                .to_be_bytes()
                .into_iter()
                .chain(n.iter().copied())
        })
        .collect();
    let mut bytes = file[..moov_offset(file)].to_vec();
    let mut expected = Vec::new();
    for s in track.samples.iter().rev() {
        let mut sample = bytes_of(file, (s.offset, s.size)).to_vec();
        if s.sync {
            let at = s.offset as usize;
            bytes.splice(at..at, in_band.iter().copied());
            sample.splice(0..0, in_band.iter().copied());
        }
        expected.push(sample);
    }
    expected.reverse();
    assert_eq!(track.samples.iter().filter(|s| s.sync).count(), 3);
    let mut out = Vec::new();
    let report = rebuild(&&bytes[..], Some(&reference), &mut out).expect("rebuilt");
    assert_eq!(report.keyframes, 3);
    let rebuilt: Vec<Vec<u8>> = indexed_samples(&out, b"vide")
        .into_iter()
        .map(|p| bytes_of(&out, p).to_vec())
        .collect();
    assert_eq!(rebuilt, expected);
}

/// The HEVC demo, and what `rebuild` makes of it cut before its `moov`.
fn hevc_demo_rebuilt() -> (Vec<u8>, Vec<u8>, RebuildReport) {
    let file = asset("demo_hevc.mp4");
    let mut out = Vec::new();
    let report = rebuild(
        &&file[..moov_offset(&file)],
        Some(&reference_of(&file)),
        &mut out,
    )
    .unwrap();
    (file, out, report)
}

/// `ffmpeg` with libx265, or a notice that the test is skipped (CI has both).
fn ffmpeg_with_x265() -> Option<std::path::PathBuf> {
    let ffmpeg = gyrolens_core::media::ffmpeg::find_ffmpeg();
    let x265 = ffmpeg.as_ref().is_some_and(|f| {
        std::process::Command::new(f)
            .args(["-hide_banner", "-encoders"])
            .output()
            .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("libx265"))
    });
    if !x265 {
        eprintln!("no ffmpeg with libx265 on PATH: skipping");
        assert!(std::env::var_os("CI").is_none(), "CI installs ffmpeg");
    }
    x265.then_some(ffmpeg).flatten()
}

/// Every decoded picture's MD5, in display order, by ffmpeg.
fn decoded_pictures(ffmpeg: &std::path::Path, file: &[u8]) -> Vec<String> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("clip.mp4");
    std::fs::write(&path, file).unwrap();
    let out = std::process::Command::new(ffmpeg)
        .args(["-hide_banner", "-loglevel", "error", "-i"])
        .arg(&path)
        .args(["-map", "0:v", "-f", "framemd5", "-"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.rsplit(',').next().unwrap().trim().to_owned())
        .collect()
}

#[test]
fn a_rebuilt_hevc_movie_decodes_to_the_original_pictures() {
    let Some(ffmpeg) = ffmpeg_with_x265() else {
        return;
    };
    let (file, out, report) = hevc_demo_rebuilt();
    let file: &[u8] = &file;
    assert!(
        matches!(
            report.proof,
            Some(Proof::Decoded {
                pictures: 48,
                of: 48,
                by: "ffmpeg"
            })
        ),
        "{:?}",
        report.proof
    );
    let original = decoded_pictures(&ffmpeg, file);
    assert_eq!(original.len(), 90);
    assert_eq!(decoded_pictures(&ffmpeg, &out), original);
}

#[test]
fn an_hevc_reference_of_another_size_is_refused_not_trusted() {
    let Some(ffmpeg) = ffmpeg_with_x265() else {
        return;
    };
    let file: &[u8] = &asset("demo_hevc.mp4");
    let dir = tempfile::tempdir().unwrap();
    let small = dir.path().join("small.mp4");
    let made = std::process::Command::new(&ffmpeg)
        .args(["-hide_banner", "-loglevel", "error", "-i"])
        .arg(gyrolens_testkit::run::workspace_root().join("assets/demo_hevc.mp4"))
        .args(["-map", "0:v", "-vf", "scale=320:180", "-c:v", "libx265"])
        .args(["-x265-params", "log-level=error", "-tag:v", "hvc1"])
        .arg(&small)
        .status()
        .unwrap();
    assert!(made.success());
    let other = std::fs::read(&small).unwrap();
    let wrong = reference_of(&other);
    let cut = &file[..moov_offset(file)];
    let error = rebuild(&cut, Some(&wrong), &mut Vec::new())
        .unwrap_err()
        .to_string();
    assert!(error.contains("does not fit this recording"), "{error}");
    // A recording that carries its own SPS is refused before anything is decoded.
    let own = hevc_parameter_sets(&reference_of(file));
    let first = indexed_samples(file, b"vide")[0].0 as usize;
    let mut bytes = cut.to_vec();
    let sps = &own[1];
    let nal: Vec<u8> = (sps.len() as u32)
        .to_be_bytes()
        .into_iter()
        .chain(sps.iter().copied())
        .collect();
    bytes.splice(first..first, nal);
    let error = rebuild(&&bytes[..], Some(&wrong), &mut Vec::new())
        .unwrap_err()
        .to_string();
    assert!(
        error.contains(
            "the recording's own sequence parameter set says 640×360, the reference's 320×180"
        ),
        "{error}"
    );
}

#[test]
fn a_reference_of_the_other_codec_is_named_as_such() {
    let [(_, h264), (_, hevc)] = both_codecs();
    for (recording, reference, says) in [
        (&h264, &hevc, "looks like H.264"),
        (&hevc, &h264, "looks like HEVC"),
    ] {
        let error = rebuild(
            &&recording[..moov_offset(recording)],
            Some(&reference_of(reference)),
            &mut Vec::new(),
        )
        .unwrap_err()
        .to_string();
        assert!(error.contains(says), "{error}");
    }
}

#[test]
fn the_audio_between_the_frames_is_carried_across_frame_for_frame() {
    let (file, out, report) = hevc_demo_rebuilt();
    let file: &[u8] = &file;
    let frames = |bytes: &[u8]| -> Vec<Vec<u8>> {
        indexed_samples(bytes, b"soun")
            .into_iter()
            .map(|p| bytes_of(bytes, p).to_vec())
            .collect()
    };
    let (original, rebuilt) = (frames(file), frames(&out));
    assert_eq!(original.len(), 142);
    let sizes = |f: &[Vec<u8>]| f.iter().map(|s| s.len()).collect::<Vec<_>>();
    assert_eq!(sizes(&rebuilt), sizes(&original));
    assert_eq!(rebuilt, original);
    assert_eq!(report.audio_frames, Some(142));
    assert_eq!(report.left_out_bytes, 0);
}

#[test]
fn damaged_recordings_are_rebuilt_or_refused_never_a_panic() {
    let mut random = gyrolens_testkit::random::Xorshift::new(0x2545_f491_4f6c_dd1du64);
    let mut next = || random.next();
    for (codec, file) in both_codecs() {
        let reference = reference_of(&file);
        let cut = &file[..moov_offset(&file)];
        for round in 0..12 {
            let mut bytes = cut.to_vec();
            // Bursts of garbage, as a card's bad sectors leave them.
            for _ in 0..1 + round % 4 {
                let at = (next() % bytes.len() as u64) as usize;
                let len = (next() % 2048) as usize;
                for b in bytes.iter_mut().skip(at).take(len) {
                    *b = next() as u8;
                }
            }
            let mut out = Vec::new();
            match rebuild(&&bytes[..], Some(&reference), &mut out) {
                Ok(report) => {
                    let clip = Clip::read("rebuilt.mp4", &&out[..], &mut |_| {});
                    assert!(clip.is_ok(), "{codec} round {round}: {report:?}");
                }
                Err(e) => assert!(!e.to_string().is_empty()),
            }
        }
    }
}
