//! Rebuilding a readable movie from a recording whose index is missing or
//! cut: the telemetry samples the scan finds, and, when a good recording from
//! the same camera supplies the H.264 decoder setup, the video samples found
//! between them (length-prefixed NAL units grouped into access units, as
//! `untrunc` does). The samples are copied byte for byte.

use std::io::Write;
use std::num::NonZeroU32;

use shiguredo_mp4::Encode;
use shiguredo_mp4::boxes::{Brand, FtypBox, MoovBox, MvhdBox, SampleEntry};

use super::movie::Movie;
use super::recover::{FoundSample, RECOVERED_TIMESCALE, Scan, scan_telemetry, scanned_times_us};
use super::tree::BoxTree;
use super::writer::{
    SampleTiming, TrackSpec, WriteError, copy_range, encode_err, mdat_header, track_box,
};
use crate::source::ByteSource;

/// The video setup a good recording from the same camera supplies.
#[derive(Debug, Clone)]
pub struct ReferenceVideo {
    /// Its `avc1` sample entry (SPS, PPS, size).
    pub entry: SampleEntry,
    /// Bytes of each NAL unit's length prefix (1, 2 or 4).
    pub length_size: usize,
    /// Its media timescale.
    pub timescale: u32,
    /// Its typical frame duration in that timescale.
    pub frame_duration: u32,
    /// Its coded size.
    pub size: (u16, u16),
    /// Its `avcC` payload, for reading the recovered slices' headers.
    pub config: Vec<u8>,
}

impl ReferenceVideo {
    /// The setup of the first H.264 video track of `movie`.
    pub fn from_movie(movie: &Movie) -> Result<Self, String> {
        let track = movie
            .tracks
            .iter()
            .find(|t| &t.handler_type.0 == b"vide")
            .ok_or("the reference has no video track")?;
        let entry = track.avc_entry.clone().ok_or_else(|| {
            format!(
                "the reference's video is {}, not H.264 (avc1): only H.264 can be rebuilt",
                track
                    .first_entry_fourcc()
                    .map_or_else(|| "without a sample entry".to_owned(), |f| f.to_string())
            )
        })?;
        let SampleEntry::Avc1(avc1) = &entry else {
            return Err("the reference's sample entry is not avc1".into());
        };
        let length_size = usize::from(avc1.avcc_box.length_size_minus_one.get()) + 1;
        let mut durations: Vec<u32> = track.samples.iter().map(|s| s.duration).collect();
        durations.sort_unstable();
        let frame_duration = durations
            .get(durations.len() / 2)
            .copied()
            .filter(|d| *d > 0)
            .ok_or("the reference's video has no timed samples")?;
        Ok(Self {
            config: track.avc_config.clone().unwrap_or_default(),
            size: (avc1.visual.width, avc1.visual.height),
            entry,
            length_size,
            timescale: track.timescale,
            frame_duration,
        })
    }
}

/// A video sample (one access unit) found in the data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VideoSample {
    /// Byte offset.
    pub offset: u64,
    /// Length in bytes.
    pub size: u32,
    /// Whether it holds an IDR picture.
    pub keyframe: bool,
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
    /// Of those, the ones holding an IDR picture.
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
        Some(r) => scan_video(source, &tree, &scan.samples, r.length_size),
        None => Vec::new(),
    };
    if reference.is_some() && video.is_empty() {
        return Err(WriteError::UnsuitableVideo(
            "no H.264 sample with the reference's length prefixes was found in the data".into(),
        ));
    }
    if let Some(r) = reference {
        reference_decodes(source, &video, r).map_err(WriteError::UnsuitableVideo)?;
    }
    let ftyp = FtypBox {
        major_brand: Brand::ISOM,
        minor_version: 0,
        compatible_brands: vec![Brand::ISOM, Brand::AVC1],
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
        let display =
            display_slots(source, &video, r).unwrap_or_else(|| (0..video.len()).collect());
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

/// Access units decoded to prove that the reference's setup fits the data.
const PROVING_FRAMES: usize = 48;

/// Whether the reference's parameter sets decode the recovered video: of the
/// first [`PROVING_FRAMES`] access units from the first keyframe, nine in
/// ten must decode and give a picture (a frame lost from the data may spoil
/// the few that refer to it). A reference from another mode of the camera
/// (another size, profile or parameter-set id) parses a few slices and then
/// fails or gives nothing, and a movie rebuilt with it would not play.
fn reference_decodes(
    source: &dyn ByteSource,
    video: &[VideoSample],
    reference: &ReferenceVideo,
) -> Result<(), String> {
    use rust_h264::decoder::OrderedDecoder;
    use rust_h264::nal::{parse_avcc, parse_avcc_config};
    let unfit =
        |why: String| format!("the reference's H.264 setup does not fit this recording: {why}");
    let config = parse_avcc_config(&reference.config).map_err(|e| unfit(e.to_string()))?;
    let mut decoder = OrderedDecoder::new();
    for nal in config.sps_nals.iter().chain(&config.pps_nals) {
        decoder
            .decode_nal(nal)
            .map_err(|e| unfit(format!("its parameter sets: {e:?}")))?;
    }
    let first = video.iter().position(|v| v.keyframe).unwrap_or(0);
    let proving = &video[first..video.len().min(first + PROVING_FRAMES)];
    let (mut pictures, mut failures) = (0usize, Vec::new());
    for (k, sample) in proving.iter().enumerate() {
        let bytes = source
            .read_range(sample.offset, u64::from(sample.size))
            .map_err(|e| unfit(e.to_string()))?;
        for nal in parse_avcc(&bytes, config.length_size) {
            match decoder.decode_nal(&nal) {
                Ok(out) => pictures += out.len(),
                Err(e) => failures.push(format!(
                    "video frame {} (at byte {}): {e:?}",
                    first + k + 1,
                    sample.offset
                )),
            }
        }
    }
    pictures += decoder.flush().len();
    if pictures * 10 < proving.len() * 9 {
        return Err(unfit(format!(
            "{} access units decoded to {pictures} pictures{}",
            proving.len(),
            failures.first().map_or(String::new(), |f| format!(
                " ({} failed; the first, {f})",
                failures.len()
            ))
        )));
    }
    Ok(())
}

/// Each recovered access unit's place in display order, counted in frame
/// periods from the first frame shown, from its first slice's picture order
/// count (`pic_order_cnt_type` 0, the one B-frames use; types 1 and 2 are
/// taken as shown in decode order). A frame lost from the data leaves its
/// place empty (a picture order count skipped inside a run between
/// keyframes), so every later frame keeps its time against the telemetry.
/// `None` when the reference's parameter sets cannot be read.
fn display_slots(
    source: &dyn ByteSource,
    video: &[VideoSample],
    reference: &ReferenceVideo,
) -> Option<Vec<usize>> {
    use rust_h264::nal::{NalUnitType, parse_avcc, parse_avcc_config};
    let config = parse_avcc_config(&reference.config).ok()?;
    let sps = rust_h264::sps::parse_sps(&config.sps_nals.first()?.rbsp).ok()?;
    let pps = rust_h264::pps::parse_pps(&config.pps_nals.first()?.rbsp, Some(&sps)).ok()?;
    if sps.pic_order_cnt_type != 0 {
        return None;
    }
    let max_lsb = 1i64 << (sps.log2_max_pic_order_cnt_lsb_minus4 + 4);
    let (mut prev_msb, mut prev_lsb, mut gop) = (0i64, 0i64, 0usize);
    let mut keys = Vec::with_capacity(video.len());
    for (i, sample) in video.iter().enumerate() {
        let bytes = source
            .read_range(sample.offset, u64::from(sample.size))
            .ok()?;
        let nals = parse_avcc(&bytes, config.length_size);
        let slice = nals
            .iter()
            .find(|n| matches!(n.nal_unit_type, NalUnitType::Slice | NalUnitType::SliceIdr))?;
        let idr = slice.nal_unit_type == NalUnitType::SliceIdr;
        let (header, _) = rust_h264::slice::parse_slice_header(
            &slice.rbsp,
            &sps,
            &pps,
            slice.nal_unit_type,
            slice.nal_ref_idc,
        )
        .ok()?;
        if idr {
            (prev_msb, prev_lsb) = (0, 0);
            gop += 1;
        }
        let lsb = i64::from(header.pic_order_cnt_lsb);
        let msb = if lsb < prev_lsb && prev_lsb - lsb >= max_lsb / 2 {
            prev_msb + max_lsb
        } else if lsb > prev_lsb && lsb - prev_lsb > max_lsb / 2 {
            prev_msb - max_lsb
        } else {
            prev_msb
        };
        if slice.nal_ref_idc != 0 {
            (prev_msb, prev_lsb) = (msb, lsb);
        }
        keys.push((gop, msb + lsb, i));
    }
    keys.sort_unstable();
    // The picture order count's step between frames shown one after another:
    // the smallest seen, when every step is a whole number of it.
    let steps: Vec<i64> = keys
        .windows(2)
        .filter(|w| w[0].0 == w[1].0)
        .map(|w| w[1].1 - w[0].1)
        .collect();
    let step = steps.iter().copied().filter(|d| *d > 0).min().unwrap_or(1);
    let regular = steps.iter().all(|d| *d > 0 && d % step == 0);
    let mut slots = vec![0; video.len()];
    let mut slot = 0usize;
    for (k, &(gop, poc, decode)) in keys.iter().enumerate() {
        if k > 0 {
            let (before_gop, before_poc, _) = keys[k - 1];
            let gap = if regular && before_gop == gop {
                ((poc - before_poc) / step).max(1) as usize
            } else {
                1
            };
            slot += gap;
        }
        slots[decode] = slot;
    }
    Some(slots)
}

/// The H.264 access units in the `mdat` payloads (or the whole file when
/// there is no `mdat` header), around the telemetry samples.
pub fn scan_video(
    source: &dyn ByteSource,
    tree: &BoxTree,
    telemetry: &[FoundSample],
    length_size: usize,
) -> Vec<VideoSample> {
    let len = source.len();
    // A camera that lost power leaves the `mdat` size it wrote first (a
    // placeholder: 8, or a size that ends before its data does), so a
    // payload runs on to the next sound top-level box, or the file's end.
    let mut regions: Vec<(u64, u64)> = tree
        .boxes
        .iter()
        .enumerate()
        .filter(|(_, b)| &b.fourcc.0 == b"mdat")
        .map(|(k, b)| {
            let declared = b.offset.saturating_add(b.size).min(len);
            let next_sound = tree.boxes[k + 1..]
                .iter()
                .find(|n| {
                    n.error.is_none()
                        && n.offset >= declared
                        && [b"moov", b"moof", b"mdat", b"free", b"skip"].contains(&&n.fourcc.0)
                })
                .map_or(len, |n| n.offset);
            (b.payload_offset(), declared.max(next_sound).min(len))
        })
        .collect();
    if regions.is_empty() {
        regions.push((0, len));
    }
    let mut reader = Peek::new(source);
    let mut found = Vec::new();
    let mut next_telemetry = 0;
    for (start, end) in regions {
        let mut pos = start;
        let mut synced = true;
        while pos < end {
            while telemetry
                .get(next_telemetry)
                .is_some_and(|t| t.offset + u64::from(t.size) <= pos)
            {
                next_telemetry += 1;
            }
            let limit = telemetry
                .get(next_telemetry)
                .map_or(end, |t| t.offset.clamp(pos, end));
            if limit == pos {
                let t = telemetry[next_telemetry];
                pos = t.offset + u64::from(t.size);
                synced = true;
                continue;
            }
            match access_unit(&mut reader, pos, limit, length_size) {
                Some(au)
                    if synced
                        || au_end(&au) == limit
                        || nal_at(&mut reader, au_end(&au), limit, length_size).is_some() =>
                {
                    pos = au_end(&au);
                    found.push(au);
                    synced = true;
                }
                _ => {
                    pos += 1;
                    synced = false;
                }
            }
        }
    }
    found
}

fn au_end(au: &VideoSample) -> u64 {
    au.offset + u64::from(au.size)
}

/// A NAL unit found at a position.
struct Nal {
    kind: u8,
    first_slice_of_picture: bool,
    end: u64,
}

/// The NAL unit whose length prefix is at `pos`, when it is plausible: it
/// fits before `limit`, its forbidden bit is 0, its type is a known one and
/// its `nal_ref_idc` is what that type requires.
fn nal_at(reader: &mut Peek<'_>, pos: u64, limit: u64, length_size: usize) -> Option<Nal> {
    let head = reader.bytes(pos, length_size + 2)?;
    let length = head[..length_size]
        .iter()
        .fold(0u64, |n, &b| (n << 8) | u64::from(b));
    let end = pos + length_size as u64 + length;
    if length < 2 || end > limit {
        return None;
    }
    let header = head[length_size];
    let (kind, ref_idc) = (header & 0x1f, header >> 5 & 3);
    let plausible = header & 0x80 == 0
        && match kind {
            1 | 2 => true,
            5 | 7 | 8 => ref_idc != 0,
            6 | 9..=12 => ref_idc == 0,
            _ => false,
        };
    plausible.then(|| Nal {
        kind,
        // first_mb_in_slice = 0 is the ue(v) "1" as the slice header's first bit.
        first_slice_of_picture: head[length_size + 1] & 0x80 != 0,
        end,
    })
}

/// The access unit starting at `pos`: NAL units up to the next picture's
/// first slice or its leading non-picture units; it must hold a picture.
fn access_unit(
    reader: &mut Peek<'_>,
    pos: u64,
    limit: u64,
    length_size: usize,
) -> Option<VideoSample> {
    let (mut at, mut has_picture, mut keyframe) = (pos, false, false);
    while let Some(nal) = nal_at(reader, at, limit, length_size) {
        let picture = matches!(nal.kind, 1 | 2 | 5);
        let next_unit = matches!(nal.kind, 6..=9) || (picture && nal.first_slice_of_picture);
        if has_picture && next_unit {
            break;
        }
        has_picture |= picture;
        keyframe |= nal.kind == 5;
        at = nal.end;
    }
    let size = u32::try_from(at - pos).ok()?;
    has_picture.then_some(VideoSample {
        offset: pos,
        size,
        keyframe,
    })
}

/// A read-ahead window over a source, so the scan's many small reads are cheap.
struct Peek<'a> {
    source: &'a dyn ByteSource,
    start: u64,
    window: Vec<u8>,
}

impl<'a> Peek<'a> {
    const WINDOW: u64 = 1 << 20;

    fn new(source: &'a dyn ByteSource) -> Self {
        Self {
            source,
            start: 0,
            window: Vec::new(),
        }
    }

    /// `n` bytes at `pos`, or `None` past the end of the source.
    fn bytes(&mut self, pos: u64, n: usize) -> Option<&[u8]> {
        let inside = pos >= self.start && pos + n as u64 <= self.start + self.window.len() as u64;
        if !inside {
            let len = Self::WINDOW.min(self.source.len().saturating_sub(pos));
            if len < n as u64 {
                return None;
            }
            self.window = self.source.read_range(pos, len).ok()?;
            self.start = pos;
        }
        let at = (pos - self.start) as usize;
        self.window.get(at..at + n)
    }
}
