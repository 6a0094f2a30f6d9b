//! Entry points that feed arbitrary bytes to each reader, the way a camera
//! under development or an attacker would: the fuzz targets (`fuzz/`) and the
//! corpus replay test call these, so CI guards every crash ever found without
//! a nightly toolchain. None may panic; what they return does not matter.

use prost::Message as _;

use crate::check::{Options, check_clip};
use crate::clip::Clip;
use crate::container::{BoxTree, Movie, SampleTiming, telemetry_only_mp4};
use crate::export::csv::{CsvStream, write_csv};
use crate::export::jsonl::{read_jsonl_numbered, utf8_text, validate_for_inject};
use crate::lens::gyroflow::as_gyroflow_applies;
use crate::lens::summary::summarize;
use crate::profile::LensProfile;
use crate::rebuild::rebuild;
use crate::summary::ClipSummary;

/// A whole file: the box tree, its dump, the movie, the clip (with recovery),
/// its summary, check and CSV export, and a rebuild of what survives.
pub fn container(bytes: &[u8]) {
    let tree = BoxTree::read(&bytes);
    let _ = crate::container::dump::dump(&bytes, &tree);
    let _ = Movie::read(&bytes, &tree);
    if let Ok(clip) = Clip::read("fuzz.mp4", &bytes, &mut |_| {}) {
        whole_clip(&clip);
    }
    let _ = rebuild(&bytes, None, &mut std::io::sink());
}

/// One telemetry sample: decoded, and when it decodes, checked as a clip of one frame.
pub fn sample(bytes: &[u8]) {
    let Ok(message) = crate::schema::Main::decode(bytes) else {
        return;
    };
    if let Ok(file) = telemetry_only_mp4(&[message], &SampleTiming::constant_rate(30.0, 1))
        && let Ok(clip) = Clip::read("fuzz.mp4", &&file[..], &mut |_| {})
    {
        whole_clip(&clip);
    }
}

/// A camera's own telemetry (GoPro GPMF, gcsv, flight-controller and phone
/// logs, …): read through the contained telemetry-parser under the names its
/// readers recognise, laid out as Gyroflow messages, and checked as a clip.
pub fn camera(bytes: &[u8]) {
    use crate::imported::messages::{Frames, messages};
    use crate::imported::read::read_camera;
    for name in ["fuzz.mp4", "fuzz.gcsv", "fuzz.csv", "fuzz.bbl"] {
        let Ok(Some(telemetry)) = read_camera(name, &bytes) else {
            continue;
        };
        let frames = Frames::for_log(&telemetry);
        // A log may span days; a fuzz input is checked over its first minutes.
        if frames.starts_us.len() > 20_000 {
            continue;
        }
        let laid_out = messages(&telemetry, &frames, None);
        if let Ok(file) = telemetry_only_mp4(
            &laid_out,
            &SampleTiming::constant_rate(30.0, laid_out.len()),
        ) && let Ok(clip) = Clip::read("fuzz.mp4", &&file[..], &mut |_| {})
        {
            whole_clip(&clip);
        }
    }
}

/// A lens profile: parsed, read as written and as Gyroflow applies it, summarized, written.
pub fn profile(bytes: &[u8]) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    let Ok(profile) = LensProfile::from_json(text) else {
        return;
    };
    if let Ok(lens) = profile.lens() {
        let (applied, _) = as_gyroflow_applies(&profile, &lens);
        let _ = summarize(&applied, None);
    }
    let _ = profile.to_json();
}

/// A still (PNG or JPEG): decoded within a small pixel limit (a fuzz input
/// claiming a huge picture is refused, as every reader refuses it), and
/// turned to grey as the matcher and the calibration take it.
pub fn picture(bytes: &[u8]) {
    let limit = crate::images::limits::PixelLimit::megapixels(4.0);
    if let Ok(image) = crate::media::still::decode_still(bytes, "fuzz", limit) {
        let _ = crate::images::gray::GrayImage::from_rgba(&image);
    }
}

/// A calibration view: a still decoded as [`picture`] does and searched for
/// a 9×6 chessboard, as `calibrate` searches every picture it is given.
pub fn calibration_view(bytes: &[u8]) {
    use crate::calibrate::board::Board;
    use crate::calibrate::detect::{ViewSettings, find_board};
    let limit = crate::images::limits::PixelLimit::megapixels(1.0);
    let Ok(image) = crate::media::still::decode_still(bytes, "fuzz", limit) else {
        return;
    };
    let gray = crate::images::gray::GrayImage::from_rgba(&image);
    if let Ok(board) = Board::parse("9x6", "25mm") {
        let _ = find_board(&gray, &board, &ViewSettings::default());
    }
}

/// JSONL telemetry: read as `inject` reads it and validated.
pub fn jsonl(bytes: &[u8]) {
    if let Ok(numbered) = utf8_text(bytes).and_then(read_jsonl_numbered) {
        let _ = validate_for_inject(&numbered);
    }
}

fn whole_clip(clip: &Clip) {
    let _ = ClipSummary::of(clip);
    let _ = check_clip(clip, &Options::default());
    for stream in [CsvStream::Imu, CsvStream::Lens, CsvStream::Frames] {
        let _ = write_csv(clip, stream, &mut std::io::sink());
    }
}
