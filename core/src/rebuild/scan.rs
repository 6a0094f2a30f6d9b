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

/// The access units in the `mdat` payloads (or the whole file when there is
/// no `mdat` header), around the telemetry samples.
pub fn scan_video(
    source: &dyn ByteSource,
    tree: &BoxTree,
    telemetry: &[FoundSample],
    length_size: usize,
    codec: VideoCodec,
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
    let framing = Framing { length_size, codec };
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
            match access_unit(&mut reader, pos, limit, framing) {
                Some(au)
                    if synced
                        || au.end() == limit
                        || nal_at(&mut reader, au.end(), limit, framing).is_some() =>
                {
                    pos = au.end();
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

/// How NAL units are framed in the samples.
#[derive(Debug, Clone, Copy)]
struct Framing {
    length_size: usize,
    codec: VideoCodec,
}

/// A NAL unit found at a position.
struct Nal {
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
                picture,
                random_access: matches!(kind, 16..=21),
                starts_unit: matches!(kind, 32..=35 | 39) || first_slice,
                end,
            })
        }
    }
}

/// The access unit starting at `pos`: NAL units up to the next one that
/// starts a unit after a picture; it must hold a picture.
fn access_unit(
    reader: &mut Peek<'_>,
    pos: u64,
    limit: u64,
    framing: Framing,
) -> Option<VideoSample> {
    let (mut at, mut has_picture, mut keyframe) = (pos, false, false);
    while let Some(nal) = nal_at(reader, at, limit, framing) {
        if has_picture && nal.starts_unit {
            break;
        }
        has_picture |= nal.picture;
        keyframe |= nal.random_access;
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
