//! Rebuilding a readable movie from a recording whose index is missing or
//! cut: the telemetry samples the scan finds, and, when a good recording from
//! the same camera supplies the decoder setup (H.264 or HEVC), the video
//! samples found between them (length-prefixed NAL units grouped into access
//! units, as `untrunc` does), put back in display order from their picture
//! order counts. The samples are copied byte for byte.

pub mod audio;
pub mod h264;
pub mod hevc;
pub mod order;
pub mod proof;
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
pub use audio::ReferenceAudio;
use proof::unfit;
pub use proof::{PROVING_FRAMES, Proof};
pub use reference::{ReferenceVideo, VideoCodec};
pub use scan::{OtherSamples, VideoSample, scan_video};

/// What a good recording from the same camera and mode supplies.
#[derive(Debug, Clone)]
pub struct Reference {
    /// Its video setup.
    pub video: ReferenceVideo,
    /// Its audio setup, when it has an audio track (an error when that
    /// cannot be carried across: not AAC, or not decodable here).
    pub audio: Option<Result<ReferenceAudio, String>>,
    /// The sample sizes of its other tracks whose samples (nine in ten at
    /// least) have one size (timecode, a camera's fixed-size metadata), which
    /// lie between the video's and audio's samples and are stepped over.
    pub fixed_sizes: Vec<u32>,
}

impl Reference {
    /// The setup of `movie`'s first video track and first audio track.
    pub fn from_movie(movie: &crate::container::Movie) -> Result<Self, String> {
        let mut fixed_sizes: Vec<u32> = movie
            .tracks
            .iter()
            .filter(|t| ![*b"vide", *b"soun"].contains(&t.handler_type.0))
            .filter_map(|t| {
                let mut sizes: Vec<u32> = t.samples.iter().map(|s| s.size).collect();
                sizes.sort_unstable();
                let (mut best, mut count, mut run) = (0, 0, 0);
                for (i, &size) in sizes.iter().enumerate() {
                    run = if i > 0 && sizes[i - 1] == size {
                        run + 1
                    } else {
                        1
                    };
                    if run > count {
                        (best, count) = (size, run);
                    }
                }
                (best > 0 && count * 10 >= sizes.len() * 9).then_some(best)
            })
            .collect();
        fixed_sizes.sort_unstable();
        fixed_sizes.dedup();
        let others: Vec<String> = movie
            .tracks
            .iter()
            .filter(|t| ![*b"vide", *b"soun"].contains(&t.handler_type.0))
            .filter(|t| t.first_entry_fourcc().is_none_or(|f| &f.0 != b"gyrf"))
            .map(|t| {
                t.first_entry_fourcc()
                    .map_or_else(|| t.handler_type.to_string(), |f| f.to_string())
            })
            .collect();
        let audio = ReferenceAudio::from_movie(movie).map(|audio| {
            // Another track's bytes decode as AAC frames now and then, and
            // one frame taken wrong shifts every later one in time.
            if others.is_empty() {
                audio
            } else {
                Err(format!(
                    "the reference has other tracks ({}) whose samples lie between the audio's, \
                     and their bytes cannot be told from AAC frames surely enough to keep the \
                     audio in time",
                    others.join(", ")
                ))
            }
        });
        Ok(Self {
            video: ReferenceVideo::from_movie(movie)?,
            audio,
            fixed_sizes,
        })
    }
}

/// What [`rebuild`] wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RebuildReport {
    /// Telemetry samples written.
    pub telemetry_samples: usize,
    /// Telemetry messages that were cut or undecodable.
    pub damaged_samples: usize,
    /// Video frames written, when a reference was given.
    pub video_frames: Option<usize>,
    /// Of those, the ones holding a random access picture.
    pub keyframes: usize,
    /// The video's codec, when a reference was given.
    pub codec: Option<VideoCodec>,
    /// How the reference's setup was proven to fit.
    pub proof: Option<Proof>,
    /// Audio frames written, when the reference has audio that can be carried.
    pub audio_frames: Option<usize>,
    /// Their duration in seconds.
    pub audio_seconds: f64,
    /// Why the reference's audio was not carried across.
    pub audio_refused: Option<String>,
    /// Bytes between the samples that are neither video, telemetry nor
    /// audio (another track's, or damaged), left out.
    pub left_out_bytes: u64,
    /// Video frames lost from the data (places left empty in time).
    pub missing_video_frames: usize,
    /// Bytes of the output.
    pub output_bytes: u64,
}

/// Writes a movie with what survives of `source`: the telemetry track
/// when any message survives, the video track when `reference` supplies its
/// setup (a camera's own recording without Gyroflow telemetry too), and the
/// audio when the reference has AAC audio.
pub fn rebuild(
    source: &dyn ByteSource,
    full_reference: Option<&Reference>,
    out: &mut dyn Write,
) -> Result<RebuildReport, WriteError> {
    let reference = full_reference.map(|r| &r.video);
    let scan = scan_telemetry(source);
    if scan.samples.is_empty() && reference.is_none() {
        return Err(WriteError::UnsuitableVideo(
            "no intact telemetry message was found in the data (a camera's own video and \
             audio can still be rebuilt: give --reference GOOD.mp4)"
                .into(),
        ));
    }
    let tree = BoxTree::read(source);
    let (audio_reference, audio_refused) = match full_reference.and_then(|r| r.audio.as_ref()) {
        Some(Ok(a)) => (Some(a), None),
        Some(Err(why)) => (None, Some(why.clone())),
        None => (None, None),
    };
    let finder = audio_reference.and_then(audio::FrameFinder::new);
    let fixed_sizes = full_reference.map_or(&[][..], |r| &r.fixed_sizes[..]);
    let audio_at = |offset: u64| finder.as_ref().and_then(|f| f.length_at(source, offset));
    let box_starts: Vec<u64> = tree.boxes.iter().map(|b| b.offset).collect();
    let others = scan::OtherSamples {
        box_starts: &box_starts,
        fixed_sizes,
        audio_at: &audio_at,
    };
    let video = match reference {
        Some(r) => scan_with(source, &tree, &scan, r, &others),
        None => Vec::new(),
    };
    let proof = match reference {
        Some(r) => Some(
            if video.is_empty() {
                Err(unfit(format!(
                    "no {} access unit in the data reads with its parameter sets and length \
                     prefixes",
                    r.codec.name()
                )))
            } else {
                match r.codec {
                    VideoCodec::H264 => h264::prove(source, &video, r),
                    VideoCodec::Hevc => hevc::prove(source, &video, r),
                }
            }
            .map_err(|why| other_codec(source, &tree, &scan, &video, r, &others).unwrap_or(why))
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
    let regions = scan::payload_regions(source, &tree);
    let taken: Vec<(u64, u64)> = scan
        .samples
        .iter()
        .map(|s| (s.offset, s.offset + u64::from(s.size)))
        .chain(video.iter().map(|v| (v.offset, v.end())))
        .collect();
    let gaps = gaps_between(&regions, taken);
    let audio = match &finder {
        Some(f) if reference.is_some() => f.find_frames(source, &gaps, fixed_sizes),
        _ => Vec::new(),
    };
    let gap_bytes: u64 = gaps.iter().map(|(a, b)| b - a).sum();
    let audio_bytes: u64 = audio.iter().map(|a| u64::from(a.size)).sum();
    let left_out = gap_bytes.saturating_sub(audio_bytes);
    let video_bytes: u64 = video.iter().map(|v| u64::from(v.size)).sum();
    if let Some(r) = reference
        && left_out > video_bytes
    {
        // Most of what lies between the telemetry is unexplained: the few
        // access units that read are too few to trust the rest to be lost.
        return Err(WriteError::UnsuitableVideo(unfit(format!(
            "only {} {} access units ({video_bytes} bytes) read with its parameter sets, and \
             {left_out} bytes between the samples are neither those, audio nor telemetry \
             (another mode's video, or tracks the scan cannot tell apart)",
            video.len(),
            r.codec.name()
        ))));
    }
    // Every sample in file order, as (offset, size, kind).
    let mut all: Vec<(u64, u32, Kind)> = scan
        .samples
        .iter()
        .map(|s| (s.offset, s.size, Kind::Telemetry))
        .chain(video.iter().map(|v| (v.offset, v.size, Kind::Video)))
        .chain(audio.iter().map(|a| (a.offset, a.size, Kind::Audio)))
        .collect();
    all.sort_unstable();
    let payload: u64 = all.iter().map(|s| u64::from(s.1)).sum();
    let header = mdat_header(payload);
    let mut at = (ftyp.len() + header.len()) as u64;
    let (mut video_offsets, mut audio_offsets, mut telemetry_offsets) =
        (Vec::new(), Vec::new(), Vec::new());
    for &(_, size, kind) in &all {
        match kind {
            Kind::Video => video_offsets.push(at),
            Kind::Audio => audio_offsets.push(at),
            Kind::Telemetry => telemetry_offsets.push(at),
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
    if let Some(a) = audio_reference.filter(|_| !audio.is_empty()) {
        let spec = TrackSpec {
            track_id: traks.len() as u32 + 1,
            handler: *b"soun",
            handler_name: "SoundHandler",
            entry: a.entry.clone(),
            size: (0, 0),
            sync: None,
            composition_offsets: None,
        };
        let timing = SampleTiming {
            timescale: a.timescale,
            start: -a.skip,
            durations: vec![a.frame_duration; audio.len()],
        };
        let sizes: Vec<u32> = audio.iter().map(|a| a.size).collect();
        traks.push(track_box(
            &spec,
            &timing,
            &sizes,
            &audio_offsets,
            movie_timescale,
        ));
    }
    if !scan.samples.is_empty() {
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
    }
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
        audio_frames: audio_reference
            .filter(|_| reference.is_some())
            .map(|_| audio.len()),
        audio_seconds: audio_reference
            .map_or(0.0, |a| {
                (audio.len() as f64 * f64::from(a.frame_duration) - a.skip as f64)
                    / f64::from(a.timescale.max(1))
            })
            .max(0.0),
        audio_refused,
        left_out_bytes: left_out,
        keyframes: video.iter().filter(|v| v.keyframe).count(),
        missing_video_frames,
        output_bytes: at + moov.len() as u64,
    })
}

/// The kinds of samples a rebuilt movie holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Video,
    Audio,
    Telemetry,
}

/// The parts of `regions` no `taken` range covers, in order.
fn gaps_between(regions: &[(u64, u64)], mut taken: Vec<(u64, u64)>) -> Vec<(u64, u64)> {
    taken.sort_unstable();
    let mut gaps = Vec::new();
    for &(start, end) in regions {
        let mut at = start;
        for &(a, b) in taken.iter().filter(|(a, b)| *b > start && *a < end) {
            if a > at {
                gaps.push((at, a.min(end)));
            }
            at = at.max(b);
        }
        if at < end {
            gaps.push((at, end));
        }
    }
    gaps
}

/// Copies the samples, reading each run of adjacent ones at once.
fn copy_runs(
    source: &dyn ByteSource,
    samples: &[(u64, u32, Kind)],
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

/// Why a reference whose setup does not fit may be of the other codec: the
/// other codec's NAL units frame more than twice as many access units in
/// the data. Asked only once the proof has failed, so a chance framing can
/// never refuse a good reference.
fn other_codec(
    source: &dyn ByteSource,
    tree: &BoxTree,
    scan: &Scan,
    video: &[VideoSample],
    reference: &ReferenceVideo,
    others: &scan::OtherSamples<'_>,
) -> Option<String> {
    let name = reference.codec.name();
    let other = match reference.codec {
        VideoCodec::H264 => VideoCodec::Hevc,
        VideoCodec::Hevc => VideoCodec::H264,
    };
    // Framing alone: the reference's parameter sets are of the other codec.
    let framing = (reference.length_size, other, reference.longest_unit());
    let theirs = scan_video(source, tree, &scan.samples, framing, &|_| true, others).len();
    (theirs > video.len().saturating_mul(2)).then(|| {
        format!(
            "the recording's video looks like {}: {theirs} access units frame as its NAL units, \
             {} as {name}'s, and the reference's is {name}: give a reference of the same camera \
             and mode",
            other.name(),
            video.len()
        )
    })
}

/// The access units framed as the reference's, slice headers read with its
/// parameter sets.
fn scan_with(
    source: &dyn ByteSource,
    tree: &BoxTree,
    scan: &Scan,
    reference: &ReferenceVideo,
    others: &scan::OtherSamples<'_>,
) -> Vec<VideoSample> {
    let framing = (
        reference.length_size,
        reference.codec,
        reference.longest_unit(),
    );
    match reference.codec {
        VideoCodec::H264 => {
            let reads = h264::slice_reader(reference);
            scan_video(source, tree, &scan.samples, framing, &reads, others)
        }
        VideoCodec::Hevc => {
            let reads = hevc::slice_reader(reference);
            scan_video(source, tree, &scan.samples, framing, &reads, others)
        }
    }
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
