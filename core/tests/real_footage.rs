//! Verification on the two real GoPro recordings of `../shared/corpus/real/`
//! (GPMF telemetry, imported through telemetry-parser), against facts
//! measured outside gyrolens (the corpus README and an independent phase
//! correlation of the frames). Skipped, with a notice, when they are absent.

use std::path::{Path, PathBuf};

use gyrolens_core::camera::orientation::OrientationSource;
use gyrolens_core::check::{Options, Severity, check_clip};
use gyrolens_core::clip::Clip;
use gyrolens_core::fix::apply::apply;
use gyrolens_core::fix::corrections::Corrections;
use gyrolens_core::fix::write_fixed;
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::imported::convert::convert;
use gyrolens_core::lens::apply::apply_profile;
use gyrolens_core::lens::gyroflow::Reading;
use gyrolens_core::lens::library::scan;
use gyrolens_core::lens::matching::{clip_facts, rank};
use gyrolens_core::lens::source::read_profile_file;
use gyrolens_core::media::frames::{DecoderPreference, FrameReader};
use gyrolens_core::source::FileSource;
use gyrolens_core::stabilize::frame::stabilize_picture;
use gyrolens_core::stabilize::plan::{StabilizeSettings, Stabilizer};
use gyrolens_core::stabilize::smooth::Smoothing;
use gyrolens_core::verify::findings::findings;
use gyrolens_core::verify::pipeline::{VerifyReport, VerifySettings, verify_clip};
use gyrolens_testkit::run::{real_clip, workspace_root};

/// The recording `name` and the lens profile `profile` (a file of the shared
/// profile corpus), or a printed notice and `None`.
fn recording(name: &str, profile: &str) -> Option<(PathBuf, PathBuf)> {
    let clip = real_clip(name);
    let lens = workspace_root()
        .join("../shared/corpus/lens_profiles/GoPro")
        .join(profile);
    match clip {
        Some(clip) if lens.is_file() => Some((clip, lens)),
        _ => {
            println!("notice: {name} or {profile} is absent from ../shared/corpus; skipped");
            None
        }
    }
}

/// `path` opened, read through the profile at `lens`.
fn open(path: &Path, lens: &Path) -> Clip {
    let mut clip = Clip::open(path, &mut |_| ()).expect("the recording opens");
    let lens = read_profile_file(lens, "profile", Reading::Gyroflow).expect("the profile reads");
    apply_profile(&mut clip, &lens);
    clip
}

/// The frames from `from_s` on (s since the first frame).
fn from_second(clip: &Clip, from_s: f64) -> std::ops::Range<usize> {
    let start = |n: usize| clip.frame(n).map_or(f64::NAN, |f| f.start_timestamp_us);
    let origin = start(0);
    let first = (0..clip.frames.len())
        .find(|&n| (start(n) - origin) * 1e-6 >= from_s)
        .unwrap_or(0);
    first..clip.frames.len()
}

/// `clip` (read from `path`) verified over `frames`, searching ±`range_ms`.
fn verify(path: &Path, clip: &Clip, frames: std::ops::Range<usize>, range_ms: f64) -> VerifyReport {
    let codec = clip.video.as_ref().expect("a video track").codec.clone();
    let mut video =
        FrameReader::open_file(path, &codec, DecoderPreference::Auto).expect("the video opens");
    let settings = VerifySettings {
        frames,
        range_ms,
        ..VerifySettings::default()
    };
    verify_clip(
        clip,
        &mut |n| {
            video
                .clip_frame(clip, clip.video_frame(n).unwrap_or(n))
                .map(|rgba| gyrolens_core::images::gray::GrayImage::from_rgba(&rgba))
                .map_err(|e| e.to_string())
        },
        &settings,
        &mut |_, _| (),
    )
    .expect("the recording verifies")
}

#[test]
fn the_max_in_camera_stabilized_picture_claims_no_offset() {
    let Some((path, lens)) = recording(
        "gopro_max-heromode.mp4",
        "GoPro_Max_Wide_HS EIS_1080p_16by9_1920x1080-50.00fps.json",
    ) else {
        return;
    };
    let clip = open(&path, &lens);
    let report = verify(&path, &clip, 0..clip.frames.len(), 50.0);
    assert!(!report.picture_follows_gyro);
    let scale = report.gyro_scale.as_ref().expect("a scale fit");
    // The README: the image moves 0.01× what the gyro predicts.
    assert!(scale.scale.abs() < 0.1, "{scale:?}");
    assert!(report.offset.as_ref().is_some_and(|o| !o.observable));
    assert!(!report.ranking.confident);
    assert!(report.readout.as_ref().is_none_or(|r| !r.observable));
    assert!(report.windows.iter().all(|w| !w.observable));
    let codes: Vec<&str> = findings(&report).iter().map(|f| f.code).collect();
    assert!(
        codes.contains(&"OPTICAL_PICTURE_NOT_FOLLOWING_GYRO"),
        "{codes:?}"
    );
    for claim in [
        "OPTICAL_TIME_OFFSET",
        "OPTICAL_IMU_ORIENTATION",
        "OPTICAL_READOUT_TIME",
        "OPTICAL_READOUT_DIRECTION",
        "OPTICAL_CLOCK_DRIFT",
    ] {
        assert!(!codes.contains(&claim), "{claim} in {codes:?}");
    }
}

#[test]
fn the_wide_profile_does_not_fit_the_karma_footage_and_the_library_names_the_max_lens() {
    let Some((path, wide)) = recording(
        "gopro_karma.mp4",
        "GoPro_HERO5 Black___2.7k_16by9_2704x1520-59.94fps.json",
    ) else {
        return;
    };
    let clip = open(&path, &wide);
    let report = verify(&path, &clip, from_second(&clip, 11.0), 100.0);
    let focal = report.focal_scale.clone().expect("a focal-scale fit");
    // The README: the picture moves about 1.44× what a HERO5 Wide profile
    // predicts (a Medium field of view fits).
    assert!(focal.differs() && focal.scale > 1.25, "{focal:?}");
    let codes: Vec<&str> = findings(&report).iter().map(|f| f.code).collect();
    assert!(codes.contains(&"OPTICAL_LENS_FOCAL_SCALE"), "{codes:?}");

    let library_dir = workspace_root().join("../shared/corpus/lens_profiles");
    let Some(max) = real_clip("gopro_max-heromode.mp4").filter(|_| library_dir.is_dir()) else {
        println!("notice: the MAX recording or the profile corpus is absent; skipped");
        return;
    };
    let clip = Clip::open(&max, &mut |_| ()).expect("the recording opens");
    let library = scan(&library_dir, &mut |_| true);
    let ranked = rank(&library, &clip_facts(&clip));
    let best = &library.entries[ranked[0].entry];
    assert!(
        best.path
            .ends_with("GoPro/GoPro_Max_Wide_HS EIS_1080p_16by9_1920x1080-50.00fps.json"),
        "{best:?}: {:?}",
        ranked[0].reasons
    );
}

#[test]
fn the_karma_pan_fixes_the_offset_and_a_planted_shift_is_measured() {
    let Some((path, lens)) = recording(
        "gopro_karma.mp4",
        "GoPro_HERO5 Black__Medium_2.7k_16by9_2704x1520-23.98fps.json",
    ) else {
        return;
    };
    let clip = open(&path, &lens);
    let frames = from_second(&clip, 11.0);
    let report = verify(&path, &clip, frames.clone(), 100.0);
    assert!(report.picture_follows_gyro);
    let offset = report.offset.clone().expect("an offset fit");
    assert!(offset.observable, "{offset:?}");
    // The still part's bias, from the IMU alone: the gimbal holds pitch
    // and roll while the gyro reads about +0.8 and −0.9 °/s (README: ±0.9).
    let bias = report.sensor_bias.expect("the IMU's bias");
    assert!((bias.dps[1] - 0.8).abs() < 0.15, "{bias:?}");
    assert!((bias.dps[2] + 0.87).abs() < 0.15, "{bias:?}");
    // The Medium profile fits the footage: the picture turns as far as it
    // and the gyro predict.
    let focal = report.focal_scale.clone().expect("a focal-scale fit");
    assert!(focal.observable && !focal.differs(), "{focal:?}");
    assert!((focal.scale - 1.0).abs() < 0.03, "{focal:?}");
    // An independent phase correlation of the frames against the gyro, the
    // still part's bias removed, puts the minimum near −32 ms.
    assert!((offset.offset_ms + 32.0).abs() < 3.0, "{offset:?}");

    // The same clip with every IMU sample stamped 20 ms later.
    let mut shifted = clip.clone();
    for t in &mut shifted.streams.imu.time_us {
        *t += 20_000.0;
    }
    let again = verify(&path, &shifted, frames, 100.0);
    let moved = again.offset.expect("an offset fit");
    assert!(moved.observable, "{moved:?}");
    let change = moved.offset_ms - offset.offset_ms;
    let sigma = moved.sigma_ms.hypot(offset.sigma_ms);
    println!(
        "karma from 11 s: {:.3} ± {:.3} ms; 20 ms later: {:.3} ± {:.3} ms; moved {change:.3} ms",
        offset.offset_ms, offset.sigma_ms, moved.offset_ms, moved.sigma_ms
    );
    assert!(
        (change - 20.0).abs() <= 3.0 * sigma,
        "moved by {change:.3} ms, σ {sigma:.3}"
    );
}

/// The sea's horizon in a karma picture: the angle (degrees, clockwise on
/// screen positive) and height (px, at x = 150) of the line fitted robustly
/// to the strongest bright-above-dark edge of each column of the picture's
/// left third (the sea) between rows 180 and 300. Measured this way outside
/// gyrolens (numpy) the recorded frame 1 reads 2.55° and frame 271 −1.15°:
/// the camera rolls a little while it "barely turns".
fn horizon(picture: &gyrolens_core::images::rgba::RgbaImage) -> (f64, f64) {
    let gray = GrayImage::from_rgba(picture);
    let level = |x: usize, y: usize| -> f64 {
        // A little smoothing: ±4 px along the row, 1-2-1 down the column.
        let row = |y: usize| {
            (x - 4..=x + 4)
                .map(|x| f64::from(gray.at(x, y)))
                .sum::<f64>()
                / 9.0
        };
        0.25 * row(y - 1) + 0.5 * row(y) + 0.25 * row(y + 1)
    };
    let edge = |x: usize, y: usize| level(x, y - 2) - level(x, y + 2);
    let mut points: Vec<(f64, f64)> = Vec::new();
    for x in (8..300).step_by(4) {
        let strengths: Vec<f64> = (180..300).map(|y| edge(x, y)).collect();
        let Some((j, _)) = strengths
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
        else {
            continue;
        };
        let sub = if j > 0 && j + 1 < strengths.len() {
            let (l, c, r) = (strengths[j - 1], strengths[j], strengths[j + 1]);
            let d = l - 2.0 * c + r;
            if d < 0.0 { 0.5 * (l - r) / d } else { 0.0 }
        } else {
            0.0
        };
        points.push((x as f64, 180.0 + j as f64 + sub));
    }
    let mut keep = vec![true; points.len()];
    let mut line = (0.0, 0.0);
    for _ in 0..6 {
        let used: Vec<&(f64, f64)> = points
            .iter()
            .zip(&keep)
            .filter(|p| *p.1)
            .map(|p| p.0)
            .collect();
        let n = used.len() as f64;
        let (mx, my) = (
            used.iter().map(|p| p.0).sum::<f64>() / n,
            used.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let sxy: f64 = used.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = used.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let slope = sxy / sxx;
        line = (slope, my + slope * (150.0 - mx));
        let residual = |p: &(f64, f64)| (p.1 - line.1 - slope * (p.0 - 150.0)).abs();
        let mut r: Vec<f64> = used.iter().map(|p| residual(p)).collect();
        r.sort_by(f64::total_cmp);
        let bound = 3.0 * (1.48 * r[r.len() / 2] + 0.2);
        keep = points.iter().map(|p| residual(p) < bound).collect();
    }
    (line.0.atan().to_degrees(), line.1)
}

/// Frames `a` and `b` of `clip` (read from `path`) stabilized locked to `a`
/// from the gyro, `bias_dps` taken off (the horizon held level when
/// `horizon`): the horizon in each.
fn locked_horizons(
    path: &Path,
    clip: &Clip,
    (a, b): (usize, usize),
    (offset_ms, bias_dps): (f64, [f64; 3]),
    horizon_lock: bool,
) -> [(f64, f64); 2] {
    let codec = clip.video.as_ref().expect("a video track").codec.clone();
    let mut video =
        FrameReader::open_file(path, &codec, DecoderPreference::Auto).expect("the video opens");
    let first = video.clip_frame(clip, a).expect("frame a decodes");
    let settings = StabilizeSettings {
        source: OrientationSource::Gyro,
        smoothing: Smoothing::Locked,
        reference_frame: a,
        offset_ms,
        gyro_bias_dps: bias_dps,
        horizon: horizon_lock,
        ..StabilizeSettings::default()
    };
    let stabilizer =
        Stabilizer::new(clip, (first.width, first.height), settings).expect("a stabilizer");
    let stabilized = |n: usize, picture| {
        let plan = stabilizer.plan(clip, n).expect("a plan");
        horizon(&stabilize_picture(&picture, &plan, 2).expect("stabilized"))
    };
    let later = video.clip_frame(clip, b).expect("frame b decodes");
    [stabilized(a, first), stabilized(b, later)]
}

#[test]
fn karma_locked_keeps_its_horizon_once_the_bias_is_taken_off() {
    let Some((path, lens)) = recording(
        "gopro_karma.mp4",
        "GoPro_HERO5 Black__Medium_2.7k_16by9_2704x1520-23.98fps.json",
    ) else {
        return;
    };
    let clip = open(&path, &lens);
    // The bias as `stabilize --verified` takes it: the IMU's, and what the
    // pan's pictures still show.
    let report = verify(&path, &clip, from_second(&clip, 11.0), 100.0);
    let offset_ms = report.offset.as_ref().expect("an offset").offset_ms;
    let bias = report.bias_removed_dps;
    let nine_s = from_second(&clip, 9.0).start;
    let frames = (0, nine_s);
    let tilt = |h: [(f64, f64); 2]| (h[1].0 - h[0].0, h[1].1 - h[0].1);
    let left_in = tilt(locked_horizons(
        &path,
        &clip,
        frames,
        (offset_ms, [0.0; 3]),
        false,
    ));
    let taken_off = tilt(locked_horizons(
        &path,
        &clip,
        frames,
        (offset_ms, bias),
        false,
    ));
    let held = locked_horizons(&path, &clip, frames, (offset_ms, bias), true);
    println!(
        "karma locked, bias {bias:.3?} °/s: frame {} against frame 1, bias left in: tilt {:+.2}°, height {:+.1} px; taken off: tilt {:+.2}°, height {:+.1} px; the horizon held: {:+.2}° and {:+.2}°",
        nine_s + 1,
        left_in.0,
        left_in.1,
        taken_off.0,
        taken_off.1,
        held[0].0,
        held[1].0
    );
    assert!(left_in.0.abs() > 3.0, "{left_in:?}");
    assert!(taken_off.0.abs() < 1.0, "{taken_off:?}");
    // Held by gravity, the horizon stays within a degree of level (the
    // accelerometer sees the drone's own accelerations too) and of itself.
    assert!((held[1].0 - held[0].0).abs() < 1.0, "{held:?}");
    assert!(held[1].0.abs() < 2.0, "{held:?}");
}

#[test]
fn a_converted_recording_keeps_its_video_and_its_telemetry_message_for_message() {
    for name in ["gopro_karma.mp4", "gopro_max-heromode.mp4"] {
        let Some(path) = real_clip(name) else {
            println!("notice: {name} is absent from ../shared/corpus/real; skipped");
            continue;
        };
        let original = Clip::open(&path, &mut |_| ()).expect("the recording opens");
        let source = FileSource::open(&path).expect("the file reads");
        let mut bytes = Vec::new();
        let (report, format) = convert(&source, &original, &mut bytes).expect("it converts");
        assert_eq!(format, "GoPro");
        assert_eq!(report.samples, original.frames.len());
        let out = std::env::temp_dir().join(format!("gyrolens-converted-{name}"));
        std::fs::write(&out, &bytes).unwrap();
        let converted = Clip::open(&out, &mut |_| ()).expect("the conversion opens");
        std::fs::remove_file(&out).ok();
        // Read from its own Gyroflow track now, not imported again.
        assert!(converted.imported.is_none(), "{name}");
        assert!(
            converted.messages().eq(original.messages()),
            "{name}: the messages differ"
        );
        // The video's samples, byte for byte.
        let samples = |clip: &Clip, file: &[u8]| -> Vec<Vec<u8>> {
            let video = clip.video.as_ref().expect("a video track");
            clip.movie.tracks[video.track_index]
                .samples
                .iter()
                .map(|s| file[s.offset as usize..s.offset as usize + s.size as usize].to_vec())
                .collect()
        };
        let input = std::fs::read(&path).unwrap();
        assert_eq!(
            samples(&original, &input),
            samples(&converted, &bytes),
            "{name}"
        );
        // Nothing `check` says of the converted file comes from the conversion:
        // every finding above info is one the original raised too.
        let options = Options::default();
        let before: std::collections::BTreeSet<&str> = check_clip(&original, &options)
            .findings
            .iter()
            .map(|f| f.code)
            .collect();
        for f in check_clip(&converted, &options).findings {
            assert!(
                f.severity == Severity::Info || before.contains(f.code),
                "{name}: {} {}",
                f.code,
                f.message
            );
        }
    }
}

#[test]
fn a_damaged_camera_file_never_panics_the_import() {
    let Some(path) = real_clip("gopro_karma.mp4") else {
        println!("notice: gopro_karma.mp4 is absent from ../shared/corpus/real; skipped");
        return;
    };
    let original = std::fs::read(&path).unwrap();
    let clip = Clip::read("gopro_karma.mp4", &original, &mut |_| ()).expect("it opens");
    // The camera's own telemetry track: its samples are where GPMF lies.
    let gpmf: Vec<(u64, u32)> = clip
        .movie
        .tracks
        .iter()
        .filter(|t| t.samples.iter().all(|s| s.size < 64 << 10) && !t.samples.is_empty())
        .flat_map(|t| t.samples.iter().map(|s| (s.offset, s.size)))
        .collect();
    assert!(!gpmf.is_empty());
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = |n: u64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed % n.max(1)
    };
    let (mut opened, mut refused) = (0, 0);
    for round in 0..120 {
        let mut bytes = original.clone();
        if round < 100 {
            // Bytes of the telemetry overwritten: a run of random values, or
            // a length field made huge.
            let (offset, size) = gpmf[next(gpmf.len() as u64) as usize];
            let at = (offset + next(u64::from(size))) as usize;
            let run = 1 + next(16) as usize;
            for b in bytes.iter_mut().skip(at).take(run) {
                *b = if round % 3 == 0 {
                    0xff
                } else {
                    next(256) as u8
                };
            }
        } else {
            // Cut short anywhere.
            bytes.truncate(next(original.len() as u64) as usize);
        }
        match Clip::read("gopro_karma.mp4", &bytes, &mut |_| ()) {
            Ok(_) => opened += 1,
            Err(e) => {
                assert!(!e.to_string().is_empty());
                refused += 1;
            }
        }
    }
    println!("120 damaged copies: {opened} opened, {refused} refused, none panicked");
}

#[test]
fn the_karma_fix_written_back_leaves_nothing_to_fix() {
    let Some((path, lens)) = recording(
        "gopro_karma.mp4",
        "GoPro_HERO5 Black__Medium_2.7k_16by9_2704x1520-23.98fps.json",
    ) else {
        return;
    };
    let mut clip = open(&path, &lens);
    let frames = from_second(&clip, 11.0);
    let before = verify(&path, &clip, frames.clone(), 100.0);
    let corrections = Corrections::from_report(&before);
    // What the pictures and the IMU found: the gyro 32 ms early, its bias.
    let clock = corrections.clock.clone().expect("an offset to take off");
    assert!((clock.offset_ms_at(12.0) + 32.0).abs() < 3.0, "{clock:?}");
    assert!(corrections.gyro_bias_dps.is_some(), "{corrections:?}");
    apply(&mut clip, &corrections).expect("the corrections apply");
    // Written back: a Gyroflow track beside the GoPro's, the video as it was.
    let out = std::env::temp_dir().join(format!("gyrolens-karma-fixed-{}.mp4", std::process::id()));
    let source = gyrolens_core::source::FileSource::open(&path).unwrap();
    let mut file = std::io::BufWriter::new(std::fs::File::create(&out).unwrap());
    write_fixed(&source, &clip, &mut file).expect("written");
    drop(file);
    let fixed = Clip::open(&out, &mut |_| ()).expect("the fixed clip opens");
    assert!(fixed.imported.is_none(), "its own Gyroflow track is read");
    let after = verify(&out, &fixed, frames, 100.0);
    let offset = after.offset.clone().expect("an offset fit");
    println!(
        "karma fixed: offset {:+.3} ± {:.3} ms (before {:+.3}); bias the IMU sees {:?}, the pictures {:?} ± {:?}, taken off in all {:?}",
        offset.offset_ms,
        offset.sigma_ms,
        before.offset.as_ref().map_or(f64::NAN, |o| o.offset_ms),
        after.sensor_bias.as_ref().map(|b| b.dps),
        after.gyro_bias.as_ref().map(|b| b.raw_dps),
        after.gyro_bias.as_ref().map(|b| b.sigma_dps),
        after.bias_removed_dps
    );
    assert!(
        offset.observable && offset.offset_ms.abs() < 4.0 * offset.sigma_ms + 0.5,
        "{offset:?}"
    );
    let codes: Vec<&str> = findings(&after).iter().map(|f| f.code).collect();
    assert!(!codes.contains(&"OPTICAL_TIME_OFFSET"), "{codes:?}");
    // The bias is not asserted gone: the pan's pictures and the IMU's still
    // part (before 11 s) disagree about it (printed above; see the README),
    // so verify's IMU-first reading still finds some on the fixed clip.
    let checked = |c: &Clip| {
        let mut codes: Vec<&str> = gyrolens_core::check::check_clip(c, &Default::default())
            .findings
            .iter()
            .filter(|f| f.severity > gyrolens_core::check::Severity::Info)
            .map(|f| f.code)
            .collect();
        codes.sort_unstable();
        codes.dedup();
        codes
    };
    let original = Clip::open(&path, &mut |_| ()).unwrap();
    let new: Vec<&str> = checked(&fixed)
        .into_iter()
        .filter(|c| !checked(&original).contains(c))
        .collect();
    assert!(new.is_empty(), "the checker now raises {new:?}");
    std::fs::remove_file(&out).unwrap();
}

/// Each track's samples (bytes, in decode order) with handler `handler`.
fn track_bytes(file: &[u8], handler: &[u8; 4]) -> Vec<Vec<u8>> {
    use gyrolens_core::container::{BoxTree, Movie};
    let movie = Movie::read(&file, &BoxTree::read(&file));
    movie
        .tracks
        .iter()
        .find(|t| &t.handler_type.0 == handler)
        .map(|t| {
            t.samples
                .iter()
                .map(|s| file[s.offset as usize..(s.offset + u64::from(s.size)) as usize].to_vec())
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn a_cut_gopro_recording_is_rebuilt_true_or_refused_never_wrong() {
    use gyrolens_core::container::{BoxTree, Movie};
    use gyrolens_core::rebuild::{Reference, rebuild};
    for name in ["gopro_karma.mp4", "gopro_max-heromode.mp4"] {
        let Some(path) = real_clip(name) else {
            println!("notice: {name} is absent from ../shared/corpus/real; skipped");
            continue;
        };
        let file = std::fs::read(&path).unwrap();
        let reference = Reference::from_movie(&Movie::read(&&file[..], &BoxTree::read(&&file[..])))
            .expect("a reference");
        // GoPro interleaves tmcd, gpmd and fdsc samples with the audio's.
        assert!(
            matches!(&reference.audio, Some(Err(why)) if why.contains("other tracks")),
            "{name}: {:?}",
            reference.audio.as_ref().map(|a| a.as_ref().err())
        );
        let cut = &file[..file.len() * 6 / 10];
        let mut out = Vec::new();
        match rebuild(&cut, Some(&reference), &mut out) {
            Ok(report) => {
                // Whatever is written is the original's, frame for frame.
                let (original, rebuilt) = (track_bytes(&file, b"vide"), track_bytes(&out, b"vide"));
                assert!(
                    rebuilt.iter().all(|f| original.contains(f)),
                    "{name}: {report:?}"
                );
                println!(
                    "{name}: rebuilt {} of {} video frames",
                    rebuilt.len(),
                    original.len()
                );
            }
            Err(e) => {
                let e = e.to_string();
                assert!(
                    e.contains("neither those, audio nor telemetry"),
                    "{name}: {e}"
                );
                println!("{name}: refused: {e}");
            }
        }
    }
}
