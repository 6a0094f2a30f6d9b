//! Rebuilding a readable movie from a recording whose index is missing or
//! cut: the telemetry samples the scan finds, and, when a good recording from
//! the same camera supplies the decoder setup (H.264 or HEVC), the video
//! samples found between them (length-prefixed NAL units grouped into access
//! units, as `untrunc` does), put back in display order from their picture
//! order counts. The samples are copied byte for byte.

pub mod h264;
pub mod hevc;
pub mod order;
pub mod reference;
pub mod scan;

use std::io::Write;
use std::num::NonZeroU32;

use shiguredo_mp4::Encode;
use shiguredo_mp4::boxes::{Brand, FtypBox, MoovBox, MvhdBox};

use crate::container::BoxTree;
use crate::container::recover::{RECOVERED_TIMESCALE, Scan, scan_telemetry, scanned_times_us};
use crate::container::writer::{
    SampleTiming, TrackSpec, WriteError, copy_range, encode_err, mdat_header, track_box,
};
use crate::source::ByteSource;
pub use reference::{ReferenceVideo, VideoCodec};
pub use scan::{VideoSample, scan_video};

/// Access units decoded (or read) to prove that the reference's setup fits the data.
pub const PROVING_FRAMES: usize = 48;

/// How the reference's setup was found to fit the recovered video.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Proof {
    /// Its first access units decoded to pictures.
    Decoded {
        /// Pictures decoded.
        pictures: usize,
        /// Of this many access units.
        of: usize,
        /// By which decoder.
        by: &'static str,
    },
    /// Only the slices' headers could be read with it: nothing here decodes the codec.
    HeadersOnly {
        /// Access units whose headers were read.
        of: usize,
        /// Why nothing decoded them.
        why: &'static str,
    },
}

impl Proof {
    /// What was proven, for people.
    pub fn describe(&self) -> String {
        match self {
            Proof::Decoded { pictures, of, by } => {
                format!("{by} decoded {pictures} pictures from its first {of} access units")
            }
            Proof::HeadersOnly { of, why } => format!(
                "only the slice headers of its first {of} access units were read with it ({why}): \
                 the pictures are unproven"
            ),
        }
    }
}

/// The message of a reference whose setup does not fit.
fn unfit(why: String) -> String {
    format!("the reference's video setup does not fit this recording: {why}")
}

/// What [`rebuild`] wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RebuildReport {
    /// Telemetry samples written.
    pub telemetry_samples: usize,
    /// Telemetry messages that were cut or undecodable.
    pub damaged_samples: usize,
    /// Video frames written, when a reference was given.
    pub video_frames: Option<usize>,
    /// The video's codec, when a reference was given.
    pub codec: Option<VideoCodec>,
    /// How the reference's setup was proven to fit.
    pub proof: Option<Proof>,
    /// Of those, the ones holding a random access picture.
    pub keyframes: usize,
    /// Video frames lost from the data (places left empty in time).
    pub missing_video_frames: usize,
    /// Bytes of the output.
    pub output_bytes: u64,
}

/// Writes a movie with what survives of `source`: the telemetry track
/// always, the video track too when `reference` supplies its setup.
pub fn rebuild(
    source: &dyn ByteSource,
    reference: Option<&ReferenceVideo>,
    out: &mut dyn Write,
) -> Result<RebuildReport, WriteError> {
    let scan = scan_telemetry(source);
    if scan.samples.is_empty() {
        return Err(WriteError::UnsuitableVideo(
            "no intact telemetry message was found in the data".into(),
        ));
    }
    let tree = BoxTree::read(source);
    let video = match reference {
        Some(r) => scan_video(source, &tree, &scan.samples, r.length_size, r.codec),
        None => Vec::new(),
    };
    if let Some(r) = reference {
        codec_fits(source, &tree, &scan, &video, r).map_err(WriteError::UnsuitableVideo)?;
    }
    let proof = match reference {
        Some(r) => Some(
            match r.codec {
                VideoCodec::H264 => h264::prove(source, &video, r),
                VideoCodec::Hevc => hevc::prove(source, &video, r),
            }
            .map_err(WriteError::UnsuitableVideo)?,
        ),
        None => None,
    };
    let ftyp = FtypBox {
        major_brand: Brand::ISOM,
        minor_version: 0,
        compatible_brands: match reference.map(|r| r.codec) {
            Some(VideoCodec::Hevc) => vec![Brand::ISOM, Brand::HVC1],
            _ => vec![Brand::ISOM, Brand::AVC1],
        },
    }
    .encode_to_vec()
    .map_err(encode_err("ftyp"))?;
    // Every sample in file order, as (offset, size, is video).
    let mut all: Vec<(u64, u32, bool)> = scan
        .samples
        .iter()
        .map(|s| (s.offset, s.size, false))
        .chain(video.iter().map(|v| (v.offset, v.size, true)))
        .collect();
    all.sort_unstable();
    let payload: u64 = all.iter().map(|s| u64::from(s.1)).sum();
    let header = mdat_header(payload);
    let mut at = (ftyp.len() + header.len()) as u64;
    let (mut video_offsets, mut telemetry_offsets) = (Vec::new(), Vec::new());
    for &(_, size, is_video) in &all {
        if is_video {
            video_offsets.push(at);
        } else {
            telemetry_offsets.push(at);
        }
        at += u64::from(size);
    }
    let movie_timescale = 1000;
    let mut traks = Vec::new();
    let mut missing_video_frames = 0;
    if let Some(r) = reference {
        let sizes: Vec<u32> = video.iter().map(|v| v.size).collect();
        let display = display_slots(source, &video, r);
        // Frames shown before they are decoded shift the presentation by this many frames.
        let delay = display
            .iter()
            .enumerate()
            .map(|(i, &d)| i.saturating_sub(d))
            .max()
            .unwrap_or(0);
        let composition_offsets: Vec<u32> = display
            .iter()
            .enumerate()
            .map(|(i, &d)| ((d + delay - i) as u32).saturating_mul(r.frame_duration))
            .collect();
        let places = display.iter().max().map_or(0, |m| m + 1);
        missing_video_frames = places.saturating_sub(video.len());
        let timing = SampleTiming {
            timescale: r.timescale,
            start: -((delay as i64) * i64::from(r.frame_duration)),
            durations: vec![r.frame_duration; video.len()],
        };
        let sync = video
            .iter()
            .enumerate()
            .filter(|(_, v)| v.keyframe)
            .filter_map(|(i, _)| NonZeroU32::new(i as u32 + 1))
            .collect();
        let spec = TrackSpec {
            track_id: 1,
            handler: *b"vide",
            handler_name: "VideoHandler",
            entry: r.entry.clone(),
            size: r.size,
            sync: Some(sync),
            composition_offsets: composition_offsets
                .iter()
                .any(|&o| o != 0)
                .then_some(composition_offsets),
        };
        let mut trak = track_box(&spec, &timing, &sizes, &video_offsets, movie_timescale);
        // The composition offsets push the last frame `delay` frames past the
        // media's end: the edit shows all of it, from the first frame shown.
        let shown = (places as u64 * u64::from(r.frame_duration) * u64::from(movie_timescale))
            / u64::from(r.timescale.max(1));
        if let Some(edit) = trak
            .edts_box
            .as_mut()
            .and_then(|e| e.elst_box.as_mut())
            .and_then(|l| l.entries.first_mut())
        {
            edit.edit_duration = shown;
            trak.tkhd_box.duration = shown;
        }
        traks.push(trak);
    }
    let sizes: Vec<u32> = scan.samples.iter().map(|s| s.size).collect();
    let timing = telemetry_timing(source, &scan);
    let spec = TrackSpec::telemetry(traks.len() as u32 + 1);
    traks.push(track_box(
        &spec,
        &timing,
        &sizes,
        &telemetry_offsets,
        movie_timescale,
    ));
    let duration = traks.iter().map(|t| t.tkhd_box.duration).max().unwrap_or(0);
    let moov = MoovBox {
        mvhd_box: MvhdBox {
            creation_time: Default::default(),
            modification_time: Default::default(),
            timescale: NonZeroU32::new(movie_timescale).unwrap_or(NonZeroU32::MIN),
            duration,
            rate: MvhdBox::DEFAULT_RATE,
            volume: MvhdBox::DEFAULT_VOLUME,
            matrix: MvhdBox::DEFAULT_MATRIX,
            next_track_id: traks.len() as u32 + 1,
        },
        trak_boxes: traks,
        mvex_box: None,
        unknown_boxes: Vec::new(),
    }
    .encode_to_vec()
    .map_err(encode_err("moov"))?;
    out.write_all(&ftyp)?;
    out.write_all(&header)?;
    copy_runs(source, &all, out)?;
    out.write_all(&moov)?;
    Ok(RebuildReport {
        telemetry_samples: scan.samples.len(),
        damaged_samples: scan.damaged_count,
        video_frames: reference.map(|_| video.len()),
        codec: reference.map(|r| r.codec),
        proof,
        keyframes: video.iter().filter(|v| v.keyframe).count(),
        missing_video_frames,
        output_bytes: at + moov.len() as u64,
    })
}

/// Copies the samples, reading each run of adjacent ones at once.
fn copy_runs(
    source: &dyn ByteSource,
    samples: &[(u64, u32, bool)],
    out: &mut dyn Write,
) -> std::io::Result<()> {
    let mut i = 0;
    while i < samples.len() {
        let start = samples[i].0;
        let mut end = start + u64::from(samples[i].1);
        let mut j = i + 1;
        while j < samples.len() && samples[j].0 == end {
            end += u64::from(samples[j].1);
            j += 1;
        }
        copy_range(source, start, end - start, out)?;
        i = j;
    }
    Ok(())
}

/// The telemetry samples' durations from their own timestamps, in µs.
fn telemetry_timing(source: &dyn ByteSource, scan: &Scan) -> SampleTiming {
    let times = scanned_times_us(source, scan);
    let period = crate::camera::timing::median_step(&times).unwrap_or(33_333.0);
    let durations = (0..times.len())
        .map(|i| {
            let step = times.get(i + 1).map_or(period, |next| next - times[i]);
            step.round().clamp(1.0, f64::from(u32::MAX)) as u32
        })
        .collect();
    SampleTiming {
        timescale: RECOVERED_TIMESCALE,
        start: 0,
        durations,
    }
}

/// Whether the video found with the reference's codec is most of what the
/// data holds besides the telemetry; when it is not, and the other codec's
/// NAL units frame far more of it, the reference is of the wrong codec and
/// says so (rather than failing later to decode a handful of chance matches).
fn codec_fits(
    source: &dyn ByteSource,
    tree: &BoxTree,
    scan: &Scan,
    video: &[VideoSample],
    reference: &ReferenceVideo,
) -> Result<(), String> {
    let name = reference.codec.name();
    let bytes = |v: &[VideoSample]| v.iter().map(|s| u64::from(s.size)).sum::<u64>();
    let found = bytes(video);
    let telemetry: u64 = scan.samples.iter().map(|s| u64::from(s.size)).sum();
    let rest = source.len().saturating_sub(telemetry);
    if found * 2 >= rest && !video.is_empty() {
        return Ok(());
    }
    let other = match reference.codec {
        VideoCodec::H264 => VideoCodec::Hevc,
        VideoCodec::Hevc => VideoCodec::H264,
    };
    let theirs = bytes(&scan_video(
        source,
        tree,
        &scan.samples,
        reference.length_size,
        other,
    ));
    if theirs > found.saturating_mul(4) {
        return Err(format!(
            "the recording's video looks like {} ({theirs} of its {rest} bytes besides the \
             telemetry frame as {} NAL units, {found} as {name}), and the reference's is {name}: \
             give a reference of the same camera and mode",
            other.name(),
            other.name()
        ));
    }
    if video.is_empty() {
        return Err(format!(
            "no {name} sample with the reference's length prefixes was found in the data"
        ));
    }
    Ok(())
}

/// Each access unit's place in display order, in frame periods from the
/// first frame shown; decode order when the picture order counts cannot be
/// read (H.264's `pic_order_cnt_type` 1 and 2 among them).
fn display_slots(
    source: &dyn ByteSource,
    video: &[VideoSample],
    reference: &ReferenceVideo,
) -> Vec<usize> {
    let keys = match reference.codec {
        VideoCodec::H264 => h264::order_keys(source, video, reference),
        VideoCodec::Hevc => hevc::order_keys(source, video, reference),
    };
    keys.map_or_else(|| (0..video.len()).collect(), |k| order::display_slots(&k))
}
