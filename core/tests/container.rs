//! The container reader and writer against hand-built files.

use gyrolens_core::clip::{Clip, ClipError, SampleErrorKind};
use gyrolens_core::container::{DiscoveryRule, SampleTiming, inject, telemetry_only_mp4};
use gyrolens_core::schema::Main;
use gyrolens_core::synth::{SynthConfig, synthesize};
use gyrolens_testkit::mp4::{Layout, TrackSpec, boxed, fragmented, movie};
use prost::Message as _;

fn messages(frames: usize) -> Vec<Main> {
    synthesize(&SynthConfig {
        frames,
        fps: 30.0,
        ..SynthConfig::default()
    })
}

fn encoded(messages: &[Main]) -> Vec<Vec<u8>> {
    messages.iter().map(|m| m.encode_to_vec()).collect()
}

fn read(bytes: &[u8]) -> Result<Clip, ClipError> {
    Clip::read("test.mp4", &bytes.to_vec(), &mut |_| {})
}

fn decoded(clip: &Clip) -> Vec<Main> {
    clip.messages().cloned().collect()
}

#[test]
fn spec_layout_is_found_and_decodes_to_the_same_messages() {
    let msgs = messages(6);
    let file = movie(
        &[TrackSpec::telemetry(1, encoded(&msgs), 1001, 30000)],
        &Layout::default(),
    );
    let clip = read(&file).unwrap();
    assert_eq!(clip.telemetry.rule, DiscoveryRule::SpecGyrf);
    assert_eq!(clip.telemetry.sample_entry, "gyrf");
    assert_eq!(decoded(&clip), msgs);
    assert_eq!(clip.frames.len(), 6);
    assert!(clip.decode_errors.is_empty());
    assert!(clip.movie.problems.is_empty(), "{:?}", clip.movie.problems);
}

#[test]
fn upstream_gpmd_layout_is_found_by_its_handler_name() {
    let msgs = messages(3);
    let mut track = TrackSpec::telemetry(1, encoded(&msgs), 1001, 30000);
    track.entries = vec![*b"gpmd"];
    let clip = read(&movie(&[track], &Layout::default())).unwrap();
    assert_eq!(clip.telemetry.rule, DiscoveryRule::UpstreamGpmd);
    assert_eq!(decoded(&clip), msgs);
}

#[test]
fn magic_string_is_the_last_resort() {
    let msgs = messages(3);
    let mut track = TrackSpec::telemetry(1, encoded(&msgs), 1001, 30000);
    track.entries = vec![*b"mebx"];
    track.handler_name = "Core Media Metadata".into();
    let clip = read(&movie(&[track], &Layout::default())).unwrap();
    assert_eq!(clip.telemetry.rule, DiscoveryRule::MagicString);
    assert_eq!(decoded(&clip), msgs);
}

#[test]
fn a_data_track_without_the_magic_is_not_telemetry() {
    let mut track = TrackSpec::telemetry(1, vec![b"hello world".to_vec()], 1001, 30000);
    track.entries = vec![*b"mebx"];
    track.handler_name = "other".into();
    let err = read(&movie(&[track], &Layout::default())).unwrap_err();
    assert!(matches!(err, ClipError::NoTelemetryTrack { .. }), "{err}");
    assert!(err.to_string().contains("#1 meta/mebx"), "{err}");
}

#[test]
fn stco_co64_chunks_entries_and_layouts_all_read_the_same() {
    let msgs = messages(7);
    let base = TrackSpec::telemetry(1, encoded(&msgs), 1001, 30000);
    let mut chunked = base.clone();
    chunked.chunking = vec![2, 3, 2];
    let mut two_entries = chunked.clone();
    two_entries.entries = vec![*b"gyrf", *b"gyrf"];
    two_entries.chunk_entries = vec![1, 2, 1];
    let mut co64 = chunked.clone();
    co64.co64 = true;
    let layouts = [
        Layout::default(),
        Layout {
            moov_first: true,
            ..Layout::default()
        },
        Layout {
            large_mdat: true,
            ..Layout::default()
        },
        Layout {
            moov_first: true,
            large_mdat: true,
            ..Layout::default()
        },
    ];
    for track in [&base, &chunked, &two_entries, &co64] {
        for layout in &layouts {
            let clip = read(&movie(std::slice::from_ref(track), layout)).unwrap();
            assert_eq!(decoded(&clip), msgs, "{layout:?} co64={}", track.co64);
            let t = clip.telemetry_track();
            assert_eq!(t.chunk_count as usize, track.chunking.len());
            assert_eq!(t.uses_co64, track.co64);
        }
    }
    let clip = read(&movie(&[two_entries], &Layout::default())).unwrap();
    let entries: Vec<u32> = clip
        .telemetry_track()
        .samples
        .iter()
        .map(|s| s.entry_index)
        .collect();
    assert_eq!(entries, [0, 0, 1, 1, 1, 0, 0]);
}

#[test]
fn sample_times_follow_stts_and_the_edit_list() {
    let msgs = messages(4);
    let mut track = TrackSpec::telemetry(1, encoded(&msgs), 1001, 30000);
    // An empty edit of 500 ms (movie timescale 1000), then media from 2002 ticks (2 frames).
    track.edits = vec![(500, -1), (10_000, 2002)];
    let clip = read(&movie(&[track], &Layout::default())).unwrap();
    let times: Vec<f64> = clip.samples.iter().map(|s| s.container_time_us).collect();
    let period = 1001.0 / 30000.0 * 1e6;
    for (i, t) in times.iter().enumerate() {
        let expected = 500_000.0 + (i as f64 - 2.0) * period;
        assert!((t - expected).abs() < 1e-6, "sample {i}: {t} vs {expected}");
    }
    assert_eq!(clip.telemetry_track().edits.len(), 2);
}

#[test]
fn video_track_facts_use_display_order_and_the_edit_list() {
    let msgs = messages(5);
    let mut video = TrackSpec::video(1, 5, 512, 15360);
    // Decode order I P B B P with composition offsets, and the usual edit skipping the delay.
    video.composition_offsets = Some(vec![1024, 2560, 512, 1024, 1024]);
    video.edits = vec![(166, 1024)];
    let file = movie(
        &[video, TrackSpec::telemetry(2, encoded(&msgs), 512, 15360)],
        &Layout::default(),
    );
    let clip = read(&file).unwrap();
    let v = clip.video.as_ref().unwrap();
    assert_eq!(
        (v.codec.as_str(), v.width, v.height, v.frame_count),
        ("avc1", 320, 240, 5)
    );
    let expected: Vec<f64> = (0..5)
        .map(|i| f64::from(i) * 512.0 / 15360.0 * 1e6)
        .collect();
    // Display-order times: dts+ctts = 1024, 3072, 1536, 2560, 3072+... sorted, minus 1024.
    let pts: Vec<f64> = [1024, 512 + 2560, 1024 + 512, 1536 + 1024, 2048 + 1024]
        .iter()
        .map(|&t| f64::from(t - 1024) / 15360.0 * 1e6)
        .collect();
    let mut sorted = pts.clone();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(v.frame_times_us.len(), 5);
    for (got, want) in v.frame_times_us.iter().zip(&sorted) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
    assert!((v.frame_rate.unwrap() - 30.0).abs() < 1e-9);
    assert_eq!(clip.frames[0].video_time_us, Some(expected[0]));
}

#[test]
fn fragmented_files_read_across_fragments() {
    let msgs = messages(6);
    let samples = encoded(&msgs);
    let track = TrackSpec::telemetry(1, Vec::new(), 1001, 30000);
    let file = fragmented(
        &track,
        &[
            samples[..2].to_vec(),
            samples[2..5].to_vec(),
            samples[5..].to_vec(),
        ],
        1001,
    );
    let clip = read(&file).unwrap();
    assert!(clip.movie.fragmented);
    assert_eq!(clip.movie.fragment_count, 3);
    assert_eq!(decoded(&clip), msgs);
    let times: Vec<u64> = clip
        .telemetry_track()
        .samples
        .iter()
        .map(|s| s.decode_time)
        .collect();
    assert_eq!(times, [0, 1001, 2002, 3003, 4004, 5005]);
    let fragments: Vec<Option<u32>> = clip
        .telemetry_track()
        .samples
        .iter()
        .map(|s| s.fragment)
        .collect();
    assert_eq!(
        fragments,
        [Some(0), Some(0), Some(1), Some(1), Some(1), Some(2)]
    );
}

#[test]
fn a_bad_sample_is_recorded_and_decoding_goes_on() {
    let msgs = messages(5);
    let mut samples = encoded(&msgs);
    samples[2] = vec![0xFF, 0xFF, 0xFF];
    samples[3] = Vec::new();
    let clip = read(&movie(
        &[TrackSpec::telemetry(1, samples, 1001, 30000)],
        &Layout::default(),
    ))
    .unwrap();
    assert_eq!(clip.samples.len(), 3);
    assert_eq!(clip.decode_errors.len(), 2);
    let bad = &clip.decode_errors[0];
    assert_eq!(
        (bad.index, bad.size, bad.kind),
        (2, 3, SampleErrorKind::Protobuf)
    );
    assert_eq!(bad.offset, clip.telemetry_track().samples[2].offset);
    assert_eq!(clip.decode_errors[1].kind, SampleErrorKind::Empty);
    assert_eq!(
        decoded(&clip),
        [msgs[0].clone(), msgs[1].clone(), msgs[4].clone()]
    );
}

#[test]
fn telemetry_only_writer_round_trips_losslessly() {
    let msgs = messages(12);
    let timing = SampleTiming::constant_rate(29.97, msgs.len());
    assert_eq!((timing.timescale, timing.durations[0]), (30000, 1001));
    let file = telemetry_only_mp4(&msgs, &timing).unwrap();
    let clip = read(&file).unwrap();
    assert_eq!(clip.telemetry.rule, DiscoveryRule::SpecGyrf);
    assert_eq!(decoded(&clip), msgs);
    assert!(clip.movie.problems.is_empty(), "{:?}", clip.movie.problems);
}

/// Inject into hand-built videos: every video sample stays byte-identical, the
/// telemetry decodes to the same messages, and sample times equal frame times.
#[test]
fn inject_keeps_the_video_and_aligns_samples_to_frames() {
    let msgs = messages(5);
    let mut delayed = TrackSpec::video(1, 5, 512, 15360);
    delayed.composition_offsets = Some(vec![1024; 5]);
    delayed.edits = vec![(166, 1024)];
    let mut late_start = TrackSpec::video(1, 5, 512, 15360);
    late_start.edits = vec![(100, -1), (166, 0)];
    for (video, layout) in [
        (TrackSpec::video(1, 5, 512, 15360), Layout::default()),
        (
            TrackSpec::video(1, 5, 512, 15360),
            Layout {
                moov_first: true,
                ..Layout::default()
            },
        ),
        (
            delayed,
            Layout {
                moov_first: true,
                ..Layout::default()
            },
        ),
        (late_start, Layout::default()),
    ] {
        let input = movie(std::slice::from_ref(&video), &layout);
        let mut output = Vec::new();
        let report = inject(&input, &msgs, false, &mut output).unwrap();
        assert_eq!(
            (report.track_id, report.samples, report.video_frames),
            (2, 5, 5)
        );
        assert_eq!(report.output_bytes, output.len() as u64);
        let clip = read(&output).unwrap();
        assert_eq!(decoded(&clip), msgs);
        let v = clip.video.as_ref().unwrap();
        let track = &clip.movie.tracks[v.track_index];
        for (i, s) in track.samples.iter().enumerate() {
            let bytes = &output[s.offset as usize..s.offset as usize + s.size as usize];
            assert_eq!(
                bytes,
                video.samples[i].as_slice(),
                "video sample {i} changed"
            );
        }
        for (sample, frame_time) in clip.samples.iter().zip(&v.frame_times_us) {
            assert!(
                (sample.container_time_us - frame_time).abs() < 1e-6,
                "{} vs {frame_time}",
                sample.container_time_us
            );
        }
    }
}

#[test]
fn inject_refuses_a_count_mismatch_unless_forced() {
    let input = movie(&[TrackSpec::video(1, 5, 512, 15360)], &Layout::default());
    let msgs = messages(4);
    let err = inject(&input, &msgs, false, &mut Vec::new()).unwrap_err();
    assert!(
        err.to_string()
            .contains("4 telemetry messages but the video has 5 frames"),
        "{err}"
    );
    let mut out = Vec::new();
    inject(&input, &msgs, true, &mut out).unwrap();
    assert_eq!(decoded(&read(&out).unwrap()), msgs);
}

#[test]
fn inject_refuses_a_video_that_already_has_telemetry() {
    let msgs = messages(3);
    let input = movie(
        &[
            TrackSpec::video(1, 3, 512, 15360),
            TrackSpec::telemetry(2, encoded(&msgs), 512, 15360),
        ],
        &Layout::default(),
    );
    let err = inject(&input, &msgs, false, &mut Vec::new()).unwrap_err();
    assert!(
        err.to_string()
            .contains("already has a telemetry track (track 2)"),
        "{err}"
    );
}

#[test]
fn hostile_mutations_never_panic() {
    // Flip bytes all over a real clip's moov and sample tables; every result must be
    // an Ok clip or a clean error.
    let base = movie(
        &[
            TrackSpec::video(1, 4, 512, 15360),
            TrackSpec::telemetry(2, encoded(&messages(4)), 512, 15360),
        ],
        &Layout::default(),
    );
    let moov_start = base.windows(4).position(|w| w == b"moov").unwrap() - 4;
    let mut random = gyrolens_testkit::random::Xorshift::new(0x1234_5678_9abc_def0u64);
    let mut next = || random.next();
    for _ in 0..3000 {
        let mut file = base.clone();
        for _ in 0..1 + next() % 4 {
            let at = moov_start + (next() as usize) % (file.len() - moov_start);
            file[at] = match next() % 4 {
                0 => 0,
                1 => 0xFF,
                2 => file[at] ^ (1 << (next() % 8)),
                _ => next() as u8,
            };
        }
        let _ = read(&file);
        let _ = gyrolens_core::container::dump::dump(
            &file,
            &gyrolens_core::container::BoxTree::read(&file),
        );
    }
    // Truncations at every length also come back cleanly.
    for len in (0..base.len()).step_by(7) {
        let _ = read(&base[..len]);
    }
    let _ = read(&boxed(b"moov", &[]));
}
