//! Writing a spec-conforming telemetry track: `hdlr` = `meta`, sample entry
//! `gyrf`, one sample per video frame, header in the first sample only, sample
//! times equal to the video frames' presentation times.

use std::io::{self, Write};
use std::num::NonZeroU32;

use prost::Message as _;
use shiguredo_mp4::boxes::{
    Brand, Co64Box, CttsBox, CttsEntry, DinfBox, DrefBox, EdtsBox, ElstBox, ElstEntry, FtypBox,
    HdlrBox, MdhdBox, MdiaBox, MediaHeader, MinfBox, MoovBox, MvhdBox, NmhdBox, SampleEntry,
    SmhdBox, StblBox, StcoBox, StscBox, StscEntry, StsdBox, StssBox, StszBox, SttsBox, SttsEntry,
    TkhdBox, TrakBox, UnknownBox, UrlBox, VmhdBox,
};
use shiguredo_mp4::{BoxSize, BoxType, Either, Encode, FixedPointNumber, Mp4FileTime};

use super::movie::Movie;
use super::tree::{BoxNode, BoxTree};
use crate::schema::Main;
use crate::source::ByteSource;

/// Handler name written into the telemetry track's `hdlr` (the name upstream tools look for).
pub const TELEMETRY_HANDLER_NAME: &str = "GyroflowTelemetry";

/// Why telemetry could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// Reading the input or writing the output failed.
    #[error("I/O error: {0}")]
    Io(#[from] io::Error),
    /// The input video cannot take a telemetry track.
    #[error("{0}")]
    UnsuitableVideo(String),
    /// The number of messages differs from the number of video frames.
    #[error(
        "{messages} telemetry messages but the video has {frames} frames (the spec requires exactly one sample per frame; pass --force to write anyway)"
    )]
    CountMismatch {
        /// Messages given.
        messages: usize,
        /// Video frames.
        frames: usize,
    },
    /// A box could not be encoded.
    #[error("cannot encode {what}: {reason}")]
    Encode {
        /// Which box.
        what: &'static str,
        /// The encoder's message.
        reason: String,
    },
}

/// What `inject` wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InjectReport {
    /// Track id of the new telemetry track.
    pub track_id: u32,
    /// Number of telemetry samples written.
    pub samples: usize,
    /// Number of video frames in the input.
    pub video_frames: usize,
    /// Bytes of telemetry written.
    pub telemetry_bytes: u64,
    /// Total output size in bytes.
    pub output_bytes: u64,
    /// The track id of the telemetry track replaced, if one was.
    pub replaced: Option<u32>,
}

pub(crate) fn encode_err(what: &'static str) -> impl FnOnce(shiguredo_mp4::Error) -> WriteError {
    move |e| WriteError::Encode {
        what,
        reason: e.to_string(),
    }
}

/// Timing of the telemetry samples, in one media timescale.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SampleTiming {
    /// Ticks per second.
    pub timescale: u32,
    /// Presentation time of the first sample (becomes an edit list when not 0).
    pub start: i64,
    /// Duration of each sample.
    pub durations: Vec<u32>,
}

impl SampleTiming {
    /// Evenly spaced samples at `fps`, starting at 0, in a timescale that represents
    /// common NTSC rates exactly.
    pub fn constant_rate(fps: f64, count: usize) -> Self {
        // 23.976, 29.97, 59.94 … are n·1000/1001: represent them exactly.
        let ntsc = fps * 1.001;
        let (timescale, delta) =
            if (ntsc - ntsc.round()).abs() < 0.01 && (fps - fps.round()).abs() > 0.01 {
                (ntsc.round() as u32 * 1000, 1001)
            } else {
                let timescale = 90_000;
                (
                    timescale,
                    (f64::from(timescale) / fps.max(1e-3)).round().max(1.0) as u32,
                )
            };
        Self {
            timescale,
            start: 0,
            durations: vec![delta; count],
        }
    }
}

fn stts_from(durations: &[u32]) -> SttsBox {
    let mut entries: Vec<SttsEntry> = Vec::new();
    for &d in durations {
        match entries.last_mut() {
            Some(last) if last.sample_delta == d => last.sample_count += 1,
            _ => entries.push(SttsEntry {
                sample_count: 1,
                sample_delta: d,
            }),
        }
    }
    SttsBox { entries }
}

/// The telemetry `trak` for samples stored back to back at `data_offset`.
fn telemetry_trak(
    track_id: u32,
    timing: &SampleTiming,
    sizes: &[u32],
    data_offset: u64,
    movie_timescale: u32,
) -> TrakBox {
    let mut offsets = Vec::with_capacity(sizes.len());
    let mut at = data_offset;
    for &size in sizes {
        offsets.push(at);
        at += u64::from(size);
    }
    track_box(
        &TrackSpec::telemetry(track_id),
        timing,
        sizes,
        &offsets,
        movie_timescale,
    )
}

/// The `gyrf` sample entry: a plain SampleEntry, six reserved bytes and data_reference_index = 1.
fn gyrf_entry() -> SampleEntry {
    SampleEntry::Unknown(UnknownBox {
        box_type: BoxType::Normal(*b"gyrf"),
        box_size: BoxSize::with_payload_size(BoxType::Normal(*b"gyrf"), 8),
        payload: vec![0, 0, 0, 0, 0, 0, 0, 1],
    })
}

/// What a written track is, beside its samples.
pub(crate) struct TrackSpec<'a> {
    /// `tkhd` track id.
    pub track_id: u32,
    /// `hdlr` handler type: `meta` or `vide`.
    pub handler: [u8; 4],
    /// `hdlr` name.
    pub handler_name: &'a str,
    /// The one sample entry.
    pub entry: SampleEntry,
    /// Display width and height for `tkhd` (0 for telemetry).
    pub size: (u16, u16),
    /// 1-based numbers of the sync samples, or `None` when every sample is one.
    pub sync: Option<Vec<NonZeroU32>>,
    /// Each sample's composition offset (display minus decode time), when they are not all 0.
    pub composition_offsets: Option<Vec<u32>>,
}

impl TrackSpec<'static> {
    /// The spec's telemetry track: `meta`, `gyrf`, every sample a sync sample.
    pub(crate) fn telemetry(track_id: u32) -> Self {
        Self {
            track_id,
            handler: *b"meta",
            handler_name: TELEMETRY_HANDLER_NAME,
            entry: gyrf_entry(),
            size: (0, 0),
            sync: None,
            composition_offsets: None,
        }
    }
}

/// A `trak` for samples of `sizes` at `offsets` (adjacent samples share a chunk).
pub(crate) fn track_box(
    spec: &TrackSpec<'_>,
    timing: &SampleTiming,
    sizes: &[u32],
    offsets: &[u64],
    movie_timescale: u32,
) -> TrakBox {
    let media_duration: u64 = timing.durations.iter().map(|&d| u64::from(d)).sum();
    let to_movie = |ticks: u64| {
        (u128::from(ticks) * u128::from(movie_timescale) / u128::from(timing.timescale.max(1)))
            as u64
    };
    let mut edits = Vec::new();
    if timing.start > 0 {
        edits.push(ElstEntry {
            edit_duration: to_movie(timing.start as u64),
            media_time: -1,
            media_rate: FixedPointNumber::new(1, 0),
        });
    }
    if timing.start != 0 {
        edits.push(ElstEntry {
            edit_duration: to_movie(media_duration.saturating_sub((-timing.start).max(0) as u64)),
            media_time: (-timing.start).max(0),
            media_rate: FixedPointNumber::new(1, 0),
        });
    }
    let track_duration = edits
        .iter()
        .map(|e| e.edit_duration)
        .sum::<u64>()
        .max(to_movie(media_duration));
    let (chunk_starts, stsc) = chunks(sizes, offsets);
    let chunk_offsets = if chunk_starts
        .last()
        .is_some_and(|&o| o > u64::from(u32::MAX))
        || offsets
            .last()
            .zip(sizes.last())
            .is_some_and(|(&o, &s)| o + u64::from(s) > u64::from(u32::MAX))
    {
        Either::B(Co64Box {
            chunk_offsets: chunk_starts,
        })
    } else {
        Either::A(StcoBox {
            chunk_offsets: chunk_starts.iter().map(|&o| o as u32).collect(),
        })
    };
    let mut name = spec.handler_name.as_bytes().to_vec();
    name.push(0);
    let video = &spec.handler == b"vide";
    let sound = &spec.handler == b"soun";
    TrakBox {
        tkhd_box: TkhdBox {
            flag_track_enabled: true,
            flag_track_in_movie: true,
            flag_track_in_preview: false,
            flag_track_size_is_aspect_ratio: false,
            creation_time: Mp4FileTime::default(),
            modification_time: Mp4FileTime::default(),
            track_id: spec.track_id,
            duration: track_duration,
            layer: 0,
            alternate_group: 0,
            volume: FixedPointNumber::new(i8::from(sound), 0),
            matrix: TkhdBox::DEFAULT_MATRIX,
            width: FixedPointNumber::new(spec.size.0.min(i16::MAX as u16) as i16, 0),
            height: FixedPointNumber::new(spec.size.1.min(i16::MAX as u16) as i16, 0),
        },
        edts_box: (!edits.is_empty()).then(|| EdtsBox {
            elst_box: Some(ElstBox { entries: edits }),
            unknown_boxes: Vec::new(),
        }),
        mdia_box: MdiaBox {
            mdhd_box: MdhdBox {
                creation_time: Mp4FileTime::default(),
                modification_time: Mp4FileTime::default(),
                timescale: NonZeroU32::new(timing.timescale).unwrap_or(NonZeroU32::MIN),
                duration: media_duration,
                language: Default::default(),
            },
            hdlr_box: HdlrBox {
                handler_type: spec.handler,
                name,
            },
            minf_box: MinfBox {
                media_header: Some(if video {
                    MediaHeader::Vmhd(VmhdBox {
                        graphicsmode: 0,
                        opcolor: [0; 3],
                    })
                } else if sound {
                    MediaHeader::Smhd(SmhdBox {
                        balance: FixedPointNumber::new(0, 0),
                    })
                } else {
                    MediaHeader::Nmhd(NmhdBox)
                }),
                dinf_box: DinfBox {
                    dref_box: DrefBox {
                        url_box: Some(UrlBox { location: None }),
                        unknown_boxes: Vec::new(),
                    },
                    unknown_boxes: Vec::new(),
                },
                stbl_box: StblBox {
                    stsd_box: StsdBox {
                        entries: vec![spec.entry.clone()],
                    },
                    stts_box: stts_from(&timing.durations),
                    ctts_box: spec.composition_offsets.as_deref().map(ctts_from),
                    cslg_box: None,
                    stsc_box: stsc,
                    stsz_box: StszBox::Variable {
                        entry_sizes: sizes.to_vec(),
                    },
                    stco_or_co64_box: chunk_offsets,
                    stss_box: spec
                        .sync
                        .clone()
                        .map(|sample_numbers| StssBox { sample_numbers }),
                    sdtp_box: None,
                    unknown_boxes: Vec::new(),
                },
                unknown_boxes: Vec::new(),
            },
            unknown_boxes: Vec::new(),
        },
        unknown_boxes: Vec::new(),
    }
}

/// A version-0 `ctts` from per-sample offsets, run-length coded.
fn ctts_from(offsets: &[u32]) -> CttsBox {
    let mut entries: Vec<CttsEntry> = Vec::new();
    for &offset in offsets {
        match entries.last_mut() {
            Some(last) if last.sample_offset == i64::from(offset) => last.sample_count += 1,
            _ => entries.push(CttsEntry {
                sample_count: 1,
                sample_offset: i64::from(offset),
            }),
        }
    }
    CttsBox {
        version: 0,
        entries,
    }
}

/// The chunk offsets (a chunk is a run of adjacent samples) and the `stsc`
/// describing how many samples each holds.
fn chunks(sizes: &[u32], offsets: &[u64]) -> (Vec<u64>, StscBox) {
    let mut starts: Vec<u64> = Vec::new();
    let mut counts: Vec<u32> = Vec::new();
    let mut end = None;
    for (&offset, &size) in offsets.iter().zip(sizes) {
        if end == Some(offset) {
            if let Some(last) = counts.last_mut() {
                *last += 1;
            }
        } else {
            starts.push(offset);
            counts.push(1);
        }
        end = Some(offset + u64::from(size));
    }
    let mut entries: Vec<StscEntry> = Vec::new();
    for (i, &count) in counts.iter().enumerate() {
        if entries.last().is_some_and(|e| e.sample_per_chunk == count) {
            continue;
        }
        entries.push(StscEntry {
            first_chunk: NonZeroU32::new(i as u32 + 1).unwrap_or(NonZeroU32::MIN),
            sample_per_chunk: count,
            sample_description_index: NonZeroU32::MIN,
        });
    }
    (starts, StscBox { entries })
}

/// An `mdat` header for `payload_len` bytes (64-bit when needed).
pub(crate) fn mdat_header(payload_len: u64) -> Vec<u8> {
    match u32::try_from(payload_len + 8) {
        Ok(size) => [&size.to_be_bytes()[..], b"mdat"].concat(),
        Err(_) => [
            &1u32.to_be_bytes()[..],
            b"mdat",
            &(payload_len + 16).to_be_bytes()[..],
        ]
        .concat(),
    }
}

/// Encodes every message, returning the sample bytes and their sizes.
fn encode_messages(messages: &[Main]) -> (Vec<u8>, Vec<u32>) {
    let mut data = Vec::new();
    let mut sizes = Vec::with_capacity(messages.len());
    for m in messages {
        let before = data.len();
        m.encode(&mut data).expect("a Vec grows as needed");
        sizes.push((data.len() - before) as u32);
    }
    (data, sizes)
}

/// A telemetry-only MP4 (`ftyp`, `mdat`, `moov` with one `meta`/`gyrf` track), for
/// tests, benchmarks and synthetic clips.
pub fn telemetry_only_mp4(messages: &[Main], timing: &SampleTiming) -> Result<Vec<u8>, WriteError> {
    let ftyp = FtypBox {
        major_brand: Brand::ISOM,
        minor_version: 0,
        compatible_brands: vec![Brand::ISOM],
    }
    .encode_to_vec()
    .map_err(encode_err("ftyp"))?;
    let (data, sizes) = encode_messages(messages);
    let header = mdat_header(data.len() as u64);
    let data_offset = (ftyp.len() + header.len()) as u64;
    let movie_timescale = 1000;
    let trak = telemetry_trak(1, timing, &sizes, data_offset, movie_timescale);
    let moov = MoovBox {
        mvhd_box: MvhdBox {
            creation_time: Mp4FileTime::default(),
            modification_time: Mp4FileTime::default(),
            timescale: NonZeroU32::new(movie_timescale).unwrap_or(NonZeroU32::MIN),
            duration: trak.tkhd_box.duration,
            rate: MvhdBox::DEFAULT_RATE,
            volume: MvhdBox::DEFAULT_VOLUME,
            matrix: MvhdBox::DEFAULT_MATRIX,
            next_track_id: 2,
        },
        trak_boxes: vec![trak],
        mvex_box: None,
        unknown_boxes: Vec::new(),
    }
    .encode_to_vec()
    .map_err(encode_err("moov"))?;
    Ok([ftyp, header, data, moov].concat())
}

/// Presentation times of the video frames in the video's media timescale, in
/// display order, with the video's edit list applied (first media segment).
fn video_presentation_ticks(movie: &Movie, video: usize) -> Vec<i64> {
    let track = &movie.tracks[video];
    let ts = i128::from(track.timescale.max(1));
    let movie_ts = i128::from(movie.movie_timescale.max(1));
    let mut shift: i128 = 0;
    for edit in &track.edits {
        if edit.media_time < 0 {
            shift += i128::from(edit.segment_duration) * ts / movie_ts;
        } else {
            shift -= i128::from(edit.media_time);
            break;
        }
    }
    let mut ticks: Vec<i64> = track
        .samples
        .iter()
        .map(|s| (i128::from(s.decode_time) + i128::from(s.composition_offset) + shift) as i64)
        .collect();
    ticks.sort_unstable();
    ticks
}

/// Sample timing that puts telemetry sample `i` at video frame `i`'s presentation time.
fn timing_matching_video(movie: &Movie, video: usize, count: usize) -> SampleTiming {
    let track = &movie.tracks[video];
    let ticks = video_presentation_ticks(movie, video);
    let typical = track.samples.last().map_or(1, |s| s.duration.max(1));
    let durations = (0..count)
        .map(|i| match (ticks.get(i), ticks.get(i + 1)) {
            (Some(a), Some(b)) if b > a => (b - a).min(i64::from(u32::MAX)) as u32,
            _ => typical,
        })
        .collect();
    SampleTiming {
        timescale: track.timescale,
        start: ticks.first().copied().unwrap_or(0),
        durations,
    }
}

/// Copies `len` bytes at `offset` from `source` to `out`.
pub(crate) fn copy_range(
    source: &dyn ByteSource,
    offset: u64,
    len: u64,
    out: &mut dyn Write,
) -> io::Result<()> {
    const CHUNK: u64 = 1 << 20;
    let mut buf = vec![0; CHUNK.min(len) as usize];
    let mut done = 0;
    while done < len {
        let n = CHUNK.min(len - done) as usize;
        source.read_exact_at(offset + done, &mut buf[..n])?;
        out.write_all(&buf[..n])?;
        done += n as u64;
    }
    Ok(())
}

/// A `free` box of exactly `size` bytes, to take the place of the old `moov`.
fn free_box(size: u64) -> Vec<u8> {
    let mut out = Vec::with_capacity(size as usize);
    match u32::try_from(size) {
        Ok(small) => {
            out.extend_from_slice(&small.to_be_bytes());
            out.extend_from_slice(b"free");
        }
        Err(_) => {
            out.extend_from_slice(&1u32.to_be_bytes());
            out.extend_from_slice(b"free");
            out.extend_from_slice(&size.to_be_bytes());
        }
    }
    out.resize(size as usize, 0);
    out
}

/// The old `moov` with `trak` appended and `mvhd.next_track_id` set, edited at
/// the byte level so every existing box inside stays byte-identical.
fn extended_moov(
    old: &[u8],
    moov: &BoxNode,
    trak: &[u8],
    next_track_id: u32,
    dropped: Option<&BoxNode>,
) -> Vec<u8> {
    let header = moov.header_size as usize;
    let mut body = old[header..].to_vec();
    if let Some(mvhd) = moov.child(b"mvhd") {
        // next_track_id is the last field of mvhd in both versions.
        let end = (mvhd.offset + mvhd.size - moov.offset) as usize - header;
        body[end - 4..end].copy_from_slice(&next_track_id.to_be_bytes());
    }
    if let Some(d) = dropped {
        let start = (d.offset - moov.offset) as usize - header;
        body.drain(start..start + d.size as usize);
    }
    body.extend_from_slice(trak);
    let size = (body.len() + 8) as u64;
    let mut out = match u32::try_from(size) {
        Ok(small) => [&small.to_be_bytes()[..], b"moov"].concat(),
        Err(_) => [
            &1u32.to_be_bytes()[..],
            b"moov",
            &(size + 8).to_be_bytes()[..],
        ]
        .concat(),
    };
    out.extend_from_slice(&body);
    out
}

/// Writes a copy of `video` with a telemetry track holding `messages`.
///
/// Every byte of the input keeps its offset: the old `moov` stays where it was
/// (when it is not last, it becomes a `free` box of the same size), then come a
/// new `mdat` with the telemetry and the new `moov`, which is the old one
/// byte for byte plus the telemetry `trak`. So no chunk offset of an existing
/// track changes and every existing box and sample is byte-identical.
pub fn inject(
    video: &dyn ByteSource,
    messages: &[Main],
    force: bool,
    out: &mut dyn Write,
) -> Result<InjectReport, WriteError> {
    inject_with(
        video,
        messages,
        InjectOptions {
            force,
            replace: false,
        },
        out,
    )
}

/// What [`inject_with`] may do beyond a plain inject.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct InjectOptions {
    /// Write even when the message count differs from the video's frame count.
    pub force: bool,
    /// Replace the input's telemetry track instead of refusing: its `trak`
    /// leaves the `moov` (its samples stay in their `mdat`, unreferenced).
    pub replace: bool,
}

/// [`inject`] with `options`.
pub fn inject_with(
    video: &dyn ByteSource,
    messages: &[Main],
    options: InjectOptions,
    out: &mut dyn Write,
) -> Result<InjectReport, WriteError> {
    let force = options.force;
    let tree = BoxTree::read(video);
    let movie = Movie::read(video, &tree);
    if let Some(problem) = movie.problems.first() {
        return Err(WriteError::UnsuitableVideo(format!(
            "the input video is malformed at {} (offset {}): {}",
            problem.path, problem.offset, problem.message
        )));
    }
    if movie.fragmented {
        return Err(WriteError::UnsuitableVideo(
            "fragmented MP4 input is not supported: remux it to a regular MP4 first".into(),
        ));
    }
    let video_index = movie
        .tracks
        .iter()
        .position(|t| &t.handler_type.0 == b"vide")
        .ok_or_else(|| WriteError::UnsuitableVideo("the input has no video track".into()))?;
    let existing = super::find_telemetry_tracks(video, &movie)
        .first()
        .map(|c| &movie.tracks[c.track_index]);
    if let (Some(t), false) = (existing, options.replace) {
        return Err(WriteError::UnsuitableVideo(format!(
            "the input already has a telemetry track (track {}); --replace swaps it",
            t.track_id
        )));
    }
    let frames = movie.tracks[video_index].samples.len();
    if messages.len() != frames && !force {
        return Err(WriteError::CountMismatch {
            messages: messages.len(),
            frames,
        });
    }
    let moov = tree
        .top(b"moov")
        .ok_or_else(|| WriteError::UnsuitableVideo("the input has no moov box".into()))?;
    let dropped = existing.and_then(|t| moov.children.iter().find(|c| c.offset == t.offset));
    if existing.is_some() && dropped.is_none() {
        return Err(WriteError::UnsuitableVideo(
            "the telemetry track to replace is not a trak of the top-level moov".into(),
        ));
    }
    let moov_bytes = video.read_range(moov.offset, moov.size)?;
    let last_box_end = tree.boxes.last().map_or(0, |b| b.offset + b.size);
    let moov_is_last = moov.offset + moov.size == last_box_end;
    // Everything before the old moov, then (unless it was last) a free box in its
    // place and everything after it.
    let kept_len = if moov_is_last {
        moov.offset
    } else {
        video.len()
    };
    let (data, sizes) = encode_messages(messages);
    let header = mdat_header(data.len() as u64);
    let data_offset = kept_len + header.len() as u64;
    let track_id = movie
        .tracks
        .iter()
        .map(|t| t.track_id)
        .max()
        .unwrap_or(0)
        .max(movie.next_track_id.saturating_sub(1))
        + 1;
    let timing = timing_matching_video(&movie, video_index, messages.len());
    let trak = telemetry_trak(
        track_id,
        &timing,
        &sizes,
        data_offset,
        movie.movie_timescale,
    )
    .encode_to_vec()
    .map_err(encode_err("trak"))?;
    let new_moov = extended_moov(&moov_bytes, moov, &trak, track_id + 1, dropped);

    copy_range(video, 0, moov.offset, out)?;
    if !moov_is_last {
        out.write_all(&free_box(moov.size))?;
        let after = moov.offset + moov.size;
        copy_range(video, after, video.len() - after, out)?;
    }
    out.write_all(&header)?;
    out.write_all(&data)?;
    out.write_all(&new_moov)?;
    Ok(InjectReport {
        track_id,
        samples: messages.len(),
        video_frames: frames,
        telemetry_bytes: data.len() as u64,
        output_bytes: data_offset + data.len() as u64 + new_moov.len() as u64,
        replaced: dropped.and(existing.map(|t| t.track_id)),
    })
}
