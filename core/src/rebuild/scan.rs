//! Finding the video's access units in the data without an index: runs of
//! length-prefixed NAL units whose headers are plausible for the codec,
//! grouped as a decoder would (a new access unit at its delimiter, parameter
//! sets, prefix SEI or the next picture's first slice), around the telemetry
//! samples the scan found.

use super::reference::VideoCodec;
use crate::container::BoxTree;
use crate::container::recover::FoundSample;
use crate::source::ByteSource;

/// A video sample (one access unit) found in the data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VideoSample {
    /// Byte offset.
    pub offset: u64,
    /// Length in bytes.
    pub size: u32,
    /// Whether it holds a random access picture (H.264 IDR, HEVC IRAP).
    pub keyframe: bool,
}

impl VideoSample {
    /// The offset just past it.
    pub fn end(&self) -> u64 {
        self.offset + u64::from(self.size)
    }
}

/// The byte ranges that hold samples: the `mdat` payloads, or the whole
/// file when there is no `mdat` header. A camera that lost power leaves the
/// `mdat` size it wrote first (a placeholder: 8, or a size that ends before
/// its data does), so a payload runs on to the next sound top-level box, or
/// the file's end.
pub fn payload_regions(source: &dyn ByteSource, tree: &BoxTree) -> Vec<(u64, u64)> {
    let len = source.len();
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
    regions
}

/// Bytes of a picture's first slice handed to the header check.
pub const SLICE_HEAD: usize = 256;

/// The access units in the `mdat` payloads (or the whole file when there is
/// no `mdat` header), around the telemetry samples.
///
/// An access unit is taken when it begins a unit (a delimiter, parameter
/// set, SEI or a picture's first slice), its first slice's header reads with
/// the reference's parameter sets (`slice_reads`, given up to [`SLICE_HEAD`]
/// bytes of that NAL unit), and it is no larger than `largest`. Between the
/// video's samples lie other tracks' (audio, timecode, a camera's own
/// metadata), whose bytes can frame a plausible NAL unit by chance; its
/// slice header then does not read, and its length, with nothing in the
/// data to stop it, runs far past any real frame's. So an access unit must
/// also end where something known starts: the next telemetry sample or the
/// payload's end, a NAL unit, or what `others` knows (an audio frame, or a
/// sample of a track whose samples all have one size, then one of those).
/// Where no access unit starts, an audio frame is stepped over whole.
pub fn scan_video(
    source: &dyn ByteSource,
    tree: &BoxTree,
    telemetry: &[FoundSample],
    (length_size, codec, largest): (usize, VideoCodec, u64),
    slice_reads: &dyn Fn(&[u8]) -> bool,
    others: &OtherSamples<'_>,
) -> Vec<VideoSample> {
    let regions = payload_regions(source, tree);
    let framing = Framing { length_size, codec };
    let mut reader = Peek::new(source);
    let mut found = Vec::new();
    let mut next_telemetry = 0;
    for (start, end) in regions {
        let mut pos = start;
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
                continue;
            }
            let bounded = limit.min(pos.saturating_add(largest));
            match access_unit(&mut reader, pos, bounded, framing) {
                Some((au, Some((at, len))))
                    if reader.bytes(at, len).is_some_and(slice_reads)
                        && known_start(&mut reader, au.end(), limit, framing, others) =>
                {
                    pos = au.end();
                    found.push(au);
                }
                // Over an audio frame whole: stepping a byte at a time through
                // it would try each of its bytes as a video sample's start.
                _ => {
                    pos += (others.audio_at)(pos)
                        .filter(|&n| pos + n <= limit)
                        .unwrap_or(1)
                }
            }
        }
    }
    found
}

/// What else the data holds between the video's samples, as the reference
/// tells: for the scan to see where a video sample may end.
pub struct OtherSamples<'a> {
    /// Where the file's top-level boxes start (an `mdat` header after a
    /// placeholder size lies inside the payload before it).
    pub box_starts: &'a [u64],
    /// The sizes of the samples of tracks whose samples all have one size
    /// (timecode, a camera's fixed-size metadata).
    pub fixed_sizes: &'a [u32],
    /// The length of the audio frame that starts at this offset, if one does.
    pub audio_at: &'a dyn Fn(u64) -> Option<u64>,
}

/// Fixed-size samples stepped over in a row, at most (a camera's layout:
/// metadata, timecode, metadata, then the audio).
pub const FIXED_IN_A_ROW: usize = 3;

/// Whether something known starts at `pos`: the limit, a top-level box (one
/// the tree lists, or a header a placeholder size hid), a NAL unit, an audio
/// frame, or up to [`FIXED_IN_A_ROW`] fixed-size samples followed by
/// one of those.
fn known_start(
    reader: &mut Peek<'_>,
    pos: u64,
    limit: u64,
    framing: Framing,
    others: &OtherSamples<'_>,
) -> bool {
    let mut starts = vec![pos];
    for _ in 0..=FIXED_IN_A_ROW {
        let mut next = Vec::new();
        for &at in &starts {
            if at == limit
                || others.box_starts.contains(&at)
                || reader.bytes(at + 4, 4).is_some_and(|f| {
                    [b"mdat", b"moov", b"free", b"skip", b"moof"]
                        .iter()
                        .any(|b| &b[..] == f)
                })
                || nal_at(reader, at, limit, framing).is_some()
                || (others.audio_at)(at).is_some()
            {
                return true;
            }
            next.extend(
                others
                    .fixed_sizes
                    .iter()
                    .map(|&k| at + u64::from(k))
                    .filter(|&q| q <= limit),
            );
        }
        starts = next;
    }
    false
}

/// How NAL units are framed in the samples.
#[derive(Debug, Clone, Copy)]
struct Framing {
    length_size: usize,
    codec: VideoCodec,
}

/// A NAL unit found at a position.
struct Nal {
    /// Where the unit (its header) starts, past the length prefix.
    start: u64,
    /// It holds (a slice of) a picture.
    picture: bool,
    /// It is a random access picture's slice.
    random_access: bool,
    /// It starts an access unit: a delimiter, parameter set or prefix SEI,
    /// or a picture's first slice.
    starts_unit: bool,
    end: u64,
}

/// The NAL unit whose length prefix is at `pos`, when it is plausible: it
/// fits before `limit`, its forbidden bit is 0 and its type is a known one
/// with the fields that type requires (H.264's `nal_ref_idc`, HEVC's layer
/// 0 and temporal id).
fn nal_at(reader: &mut Peek<'_>, pos: u64, limit: u64, framing: Framing) -> Option<Nal> {
    let n = framing.length_size;
    let head = reader.bytes(pos, n + 2)?;
    let length = head[..n].iter().fold(0u64, |v, &b| (v << 8) | u64::from(b));
    let end = pos + n as u64 + length;
    if length < 2 || end > limit {
        return None;
    }
    let (b0, b1) = (head[n], head[n + 1]);
    if b0 & 0x80 != 0 {
        return None;
    }
    match framing.codec {
        VideoCodec::H264 => {
            let (kind, ref_idc) = (b0 & 0x1f, b0 >> 5 & 3);
            let plausible = match kind {
                1 | 2 => true,
                5 | 7 | 8 => ref_idc != 0,
                6 | 9..=12 => ref_idc == 0,
                _ => false,
            };
            let picture = matches!(kind, 1 | 2 | 5);
            // first_mb_in_slice = 0 is the ue(v) "1" as the slice header's first bit.
            let first_slice = b1 & 0x80 != 0;
            plausible.then_some(Nal {
                start: pos + n as u64,
                picture,
                random_access: kind == 5,
                starts_unit: matches!(kind, 6..=9) || (picture && first_slice),
                end,
            })
        }
        VideoCodec::Hevc => {
            let kind = b0 >> 1 & 0x3f;
            let layer = (b0 & 1) << 5 | b1 >> 3;
            let temporal_plus1 = b1 & 7;
            let picture = matches!(kind, 0..=9 | 16..=21);
            let plausible =
                layer == 0 && temporal_plus1 != 0 && (picture || matches!(kind, 32..=40));
            if !plausible || (picture && length < 3) {
                return None;
            }
            // first_slice_segment_in_pic_flag: the slice header's first bit.
            let first_slice = picture && reader.bytes(pos + n as u64 + 2, 1)?[0] & 0x80 != 0;
            Some(Nal {
                start: pos + n as u64,
                picture,
                random_access: matches!(kind, 16..=21),
                starts_unit: matches!(kind, 32..=35 | 39) || first_slice,
                end,
            })
        }
    }
}

/// The access unit starting at `pos`: NAL units up to the next one that
/// starts a unit after a picture; it must hold a picture. With it, where its
/// first slice's head is (offset, length up to [`SLICE_HEAD`]) when its
/// first NAL unit starts a unit.
fn access_unit(
    reader: &mut Peek<'_>,
    pos: u64,
    limit: u64,
    framing: Framing,
) -> Option<(VideoSample, Option<(u64, usize)>)> {
    let (mut at, mut has_picture, mut keyframe) = (pos, false, false);
    let (mut begins_unit, mut slice) = (None, None);
    while let Some(nal) = nal_at(reader, at, limit, framing) {
        if has_picture && nal.starts_unit {
            break;
        }
        begins_unit.get_or_insert(nal.starts_unit);
        if nal.picture && slice.is_none() {
            let len = (nal.end - nal.start).min(SLICE_HEAD as u64) as usize;
            slice = Some((nal.start, len));
        }
        has_picture |= nal.picture;
        keyframe |= nal.random_access;
        at = nal.end;
    }
    let size = u32::try_from(at - pos).ok()?;
    let sample = VideoSample {
        offset: pos,
        size,
        keyframe,
    };
    has_picture.then_some((sample, slice.filter(|_| begins_unit == Some(true))))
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
