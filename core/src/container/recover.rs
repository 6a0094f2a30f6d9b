//! Recovery of a recording whose index is missing or cut (a camera that lost
//! power before writing its `moov`): the telemetry samples are found in the
//! data by their magic string, and each one's end is found by walking its
//! protobuf fields and decoding, never by guessing a size.

use prost::Message as _;
use serde::Serialize;

use super::track::{SampleRef, Track};
use super::tree::FourCc;
use crate::schema::Main;
use crate::source::ByteSource;

/// How a `Main` message starts on the wire: field 1 (length-delimited, 16 bytes), then the magic.
const MAGIC_PREFIX: &[u8; 18] = b"\x0a\x10GyroflowProtobuf";
/// Bytes read per step of the scan.
const SCAN_BLOCK: usize = 8 << 20;
/// Largest message the scan accepts (as for samples read through an index).
const MAX_MESSAGE_BYTES: u64 = 256 << 20;
/// Damaged messages whose place and reason a scan keeps (the rest are counted).
pub const DAMAGED_DETAILS: usize = 64;
/// Bytes first read for one message; grown as its fields need.
const FIRST_WINDOW: u64 = 64 << 10;
/// The media timescale of a recovered track: microseconds, as the messages' timestamps.
pub const RECOVERED_TIMESCALE: u32 = 1_000_000;

/// A telemetry sample found in the data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FoundSample {
    /// Byte offset of the message.
    pub offset: u64,
    /// Its length in bytes.
    pub size: u32,
}

/// A place where a message starts but its bytes do not survive whole.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct DamagedSample {
    /// Byte offset of the magic string's field.
    pub offset: u64,
    /// What is wrong, in words.
    pub reason: String,
}

/// Telemetry frames the recovered timestamps say are missing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct MissingFrames {
    /// Index (0-based, in recovered order) of the sample after which frames are missing.
    pub after_sample: usize,
    /// How many frame periods the gap holds, beyond the one expected.
    pub count: usize,
}

/// What a scan of the data found.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Scan {
    /// Every intact message, in file order.
    pub samples: Vec<FoundSample>,
    /// The first [`DAMAGED_DETAILS`] messages that start but are cut or undecodable.
    pub damaged: Vec<DamagedSample>,
    /// How many messages start but are cut or undecodable, in all.
    pub damaged_count: usize,
    /// Bytes scanned.
    pub scanned_bytes: u64,
}

/// How a clip was read without its index, for the people reading it.
#[derive(Debug, Clone, Serialize)]
pub struct Recovery {
    /// Why the index could not be used.
    pub why: String,
    /// What the scan found.
    pub scan: Scan,
    /// Frames the timestamps say are missing.
    pub missing: Vec<MissingFrames>,
}

impl Recovery {
    /// Frames missing in all.
    pub fn missing_count(&self) -> usize {
        self.missing.iter().map(|m| m.count).sum()
    }

    /// What was done and what was lost, in sentences.
    pub fn describe(&self) -> String {
        let mut text = format!(
            "recovered by scanning the data for telemetry messages, because {}: {} intact sample{} found in {} bytes; frame times come from the messages' own timestamps",
            self.why,
            self.scan.samples.len(),
            if self.scan.samples.len() == 1 {
                ""
            } else {
                "s"
            },
            self.scan.scanned_bytes
        );
        if let Some(first) = self.scan.damaged.first() {
            text += &format!(
                "; {} damaged (the first at byte {}: {})",
                self.scan.damaged_count, first.offset, first.reason
            );
        }
        if !self.missing.is_empty() {
            let runs: Vec<String> = self
                .missing
                .iter()
                .take(5)
                .map(|m| format!("{} after sample {}", m.count, m.after_sample))
                .collect();
            let more = self.missing.len().saturating_sub(5);
            text += &format!(
                "; {} frame{} missing ({}{})",
                self.missing_count(),
                if self.missing_count() == 1 { "" } else { "s" },
                runs.join(", "),
                if more > 0 {
                    format!(", and {more} more gaps")
                } else {
                    String::new()
                }
            );
        }
        text
    }
}

/// Scans all of `source` for telemetry messages.
///
/// Linear in the file's length on any data: the places where a message may
/// start (its magic string) are found first, and each message is read only up
/// to the next such place, so a field claiming more bytes than lie before the
/// next message cannot make the scan read the rest of the file again for
/// every start. A message whose fields run into the next one's magic string is
/// damaged (an intact message never holds the 18-byte magic inside it).
pub fn scan_telemetry(source: &dyn ByteSource) -> Scan {
    let len = source.len();
    let mut scan = Scan {
        scanned_bytes: len,
        ..Scan::default()
    };
    let starts = magic_offsets(source, &mut scan);
    for (k, &offset) in starts.iter().enumerate() {
        let limit = starts.get(k + 1).copied().unwrap_or(len);
        match message_at(source, offset, limit) {
            Ok(size) => scan.samples.push(FoundSample { offset, size }),
            Err(reason) => scan.note_damaged(offset, reason),
        }
    }
    scan
}

impl Scan {
    /// Records a damaged message, keeping the details of the first
    /// [`DAMAGED_DETAILS`] and counting the rest.
    fn note_damaged(&mut self, offset: u64, reason: String) {
        self.damaged_count += 1;
        if self.damaged.len() < DAMAGED_DETAILS {
            self.damaged.push(DamagedSample { offset, reason });
        }
    }
}

/// The offsets of every magic string's field in `source`, in order; blocks
/// that cannot be read are noted as damaged.
fn magic_offsets(source: &dyn ByteSource, scan: &mut Scan) -> Vec<u64> {
    let len = source.len();
    let finder = memchr::memmem::Finder::new(MAGIC_PREFIX);
    let overlap = MAGIC_PREFIX.len() as u64 - 1;
    let mut offsets = Vec::new();
    let mut block_start = 0u64;
    let mut block = Vec::new();
    while block_start < len {
        let block_len = (len - block_start).min(SCAN_BLOCK as u64);
        block.resize(block_len as usize, 0);
        if source.read_exact_at(block_start, &mut block).is_err() {
            scan.note_damaged(
                block_start,
                format!("cannot read {block_len} bytes at offset {block_start}"),
            );
            block_start += block_len;
            continue;
        }
        for hit in finder.find_iter(&block) {
            let offset = block_start + hit as u64;
            // The overlap between blocks may find a hit twice.
            if offsets.last().is_none_or(|last| *last < offset) {
                offsets.push(offset);
            }
        }
        if block_start + block_len >= len {
            break;
        }
        block_start += block_len - overlap.min(block_len - 1);
    }
    offsets
}

/// The length of the message starting at `offset`, or why it is not whole;
/// nothing at or after `limit` (the next message's start, or the file's end)
/// belongs to it.
fn message_at(source: &dyn ByteSource, offset: u64, limit: u64) -> Result<u32, String> {
    let available = limit.saturating_sub(offset).min(MAX_MESSAGE_BYTES);
    let mut window = FIRST_WINDOW.min(available);
    loop {
        let bytes = source
            .read_range(offset, window)
            .map_err(|e| format!("cannot read the message: {e}"))?;
        let at_end = window == available;
        match field_ends(&bytes, at_end) {
            Walk::NeedMore(needed) if needed <= available => {
                window = needed.max(window * 2).min(available)
            }
            Walk::NeedMore(needed) => {
                return Err(if available == MAX_MESSAGE_BYTES {
                    format!(
                        "a field claims {needed} bytes, more than the {MAX_MESSAGE_BYTES}-byte limit"
                    )
                } else if limit < source.len() {
                    format!(
                        "cut short: its fields need {needed} bytes but the next message starts {available} bytes after it"
                    )
                } else {
                    format!(
                        "cut short: its fields need {needed} bytes but only {available} remain in the file"
                    )
                });
            }
            Walk::Ends(ends) => return decoded_length(&bytes, &ends),
        }
    }
}

/// Where the walk of a message's top-level fields got to.
enum Walk {
    /// Each field's number and the byte offset after it, in order.
    Ends(Vec<(u64, usize)>),
    /// The fields go on past the bytes read: this many bytes are needed.
    NeedMore(u64),
}

/// Walks the top-level fields of `Main` from the start of `bytes`. Each field
/// must be one of `Main`'s with its wire type and come after the one before
/// (encoders write fields in number order), so the first byte that breaks
/// this (a video sample's length prefix, the next message's magic) ends the
/// message.
fn field_ends(bytes: &[u8], at_end: bool) -> Walk {
    let mut ends = Vec::new();
    let mut pos = 0usize;
    let mut last_field = 0u64;
    while pos < bytes.len() {
        let Some((tag, after_tag)) = varint(bytes, pos) else {
            if at_end {
                break;
            }
            return Walk::NeedMore(bytes.len() as u64 + 16);
        };
        let (field, wire_type) = (tag >> 3, tag & 7);
        let expected = match field {
            2 => 0,
            1 | 3 | 4 => 2,
            _ => break,
        };
        if wire_type != expected || field <= last_field {
            break;
        }
        let Some((value, after_value)) = varint(bytes, after_tag) else {
            if at_end {
                break;
            }
            return Walk::NeedMore(bytes.len() as u64 + 16);
        };
        let end = if wire_type == 2 {
            let end = (after_value as u64).saturating_add(value);
            if end > bytes.len() as u64 {
                if at_end && ends.is_empty() {
                    break;
                }
                return Walk::NeedMore(end);
            }
            end as usize
        } else {
            after_value
        };
        ends.push((field, end));
        pos = end;
        last_field = field;
    }
    Walk::Ends(ends)
}

/// The longest run of whole fields that decodes as `Main`: all of them, or
/// all but the last when the last one was foreign bytes that only looked
/// like a field. A run without a header or a frame (only the magic string
/// and the version) is no sample: it carries nothing to read.
fn decoded_length(bytes: &[u8], ends: &[(u64, usize)]) -> Result<u32, String> {
    if ends.is_empty() {
        return Err("the magic string's field is cut short".into());
    }
    let mut error = String::new();
    for fields in [ends.len(), ends.len() - 1] {
        let Some(&(_, end)) = fields.checked_sub(1).and_then(|i| ends.get(i)) else {
            continue;
        };
        if !ends[..fields].iter().any(|(field, _)| *field >= 3) {
            if error.is_empty() {
                error = "it holds no header and no frame, only the magic string and version".into();
            }
            continue;
        }
        match Main::decode(&bytes[..end]) {
            Ok(_) => return u32::try_from(end).map_err(|_| "message too large".to_owned()),
            Err(e) if error.is_empty() => error = format!("it does not decode: {e}"),
            Err(_) => {}
        }
    }
    Err(format!("the message is not a sample: {error}"))
}

/// A protobuf varint at `pos`: its value and the offset after it.
fn varint(bytes: &[u8], pos: usize) -> Option<(u64, usize)> {
    let mut value = 0u64;
    for (k, &b) in bytes.get(pos..)?.iter().take(10).enumerate() {
        value |= u64::from(b & 0x7f) << (7 * k);
        if b & 0x80 == 0 {
            return Some((value, pos + k + 1));
        }
    }
    None
}

/// Each sample's time in µs since the first frame, from the messages' own
/// `start_timestamp_us` (a sample without a frame takes the next one's time).
pub fn sample_times_us(messages: &[Option<Main>]) -> Vec<f64> {
    times_from_stamps(
        messages
            .iter()
            .map(|m| m.as_ref().and_then(frame_stamp))
            .collect(),
    )
}

/// [`sample_times_us`] of the messages a scan found, read from `source` one
/// at a time (only their timestamps are kept).
pub fn scanned_times_us(source: &dyn ByteSource, scan: &Scan) -> Vec<f64> {
    let stamps = scan
        .samples
        .iter()
        .map(|s| {
            source
                .read_range(s.offset, u64::from(s.size))
                .ok()
                .and_then(|b| Main::decode(&b[..]).ok())
                .as_ref()
                .and_then(frame_stamp)
        })
        .collect();
    times_from_stamps(stamps)
}

/// A message's frame start time, when it has a finite one.
fn frame_stamp(message: &Main) -> Option<f64> {
    message
        .frame
        .as_ref()
        .map(|f| f.start_timestamp_us)
        .filter(|t| t.is_finite())
}

/// Times since the first stamp, each missing one taking the next one's time.
fn times_from_stamps(stamps: Vec<Option<f64>>) -> Vec<f64> {
    let first = stamps.iter().flatten().copied().next().unwrap_or(0.0);
    let mut next = None;
    let mut times: Vec<f64> = stamps
        .iter()
        .rev()
        .map(|t| {
            next = t.or(next);
            next.map_or(0.0, |t| t - first)
        })
        .collect();
    times.reverse();
    times
}

/// Runs of frames missing between recovered samples: a gap between two
/// consecutive timestamps of more than 1.5 typical frame periods.
pub fn missing_frames(times_us: &[f64]) -> Vec<MissingFrames> {
    let steps: Vec<f64> = times_us.windows(2).map(|w| w[1] - w[0]).collect();
    let Some(period) = crate::camera::timing::median_step(times_us).filter(|p| *p > 0.0) else {
        return Vec::new();
    };
    steps
        .iter()
        .enumerate()
        .filter(|(_, s)| **s > 1.5 * period)
        .map(|(i, s)| MissingFrames {
            after_sample: i,
            count: ((s / period).round() as usize).saturating_sub(1).max(1),
        })
        .collect()
}

/// A telemetry track standing for the missing index: one sample per message
/// found, timed by the messages' own timestamps.
pub fn recovered_track(samples: &[FoundSample], times_us: &[f64]) -> Track {
    let ticks: Vec<u64> = times_us.iter().map(|t| t.max(0.0).round() as u64).collect();
    let period = crate::camera::timing::median_step(times_us)
        .unwrap_or(0.0)
        .round() as u32;
    let refs: Vec<SampleRef> = samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let decode_time = ticks.get(i).copied().unwrap_or(0);
            let next = ticks.get(i + 1).copied();
            SampleRef {
                offset: s.offset,
                size: s.size,
                decode_time,
                duration: next.map_or(period, |n| {
                    u32::try_from(n.saturating_sub(decode_time)).unwrap_or(u32::MAX)
                }),
                composition_offset: 0,
                entry_index: 0,
                fragment: None,
                sync: true,
            }
        })
        .collect();
    let media_duration = refs
        .last()
        .map_or(0, |s| s.decode_time + u64::from(s.duration));
    Track {
        track_id: 0,
        box_path: "(recovered from the data)".into(),
        offset: samples.first().map_or(0, |s| s.offset),
        handler_type: FourCc(*b"meta"),
        handler_name: String::new(),
        timescale: RECOVERED_TIMESCALE,
        media_duration,
        display_size: (0, 0),
        sample_entries: Vec::new(),
        edits: Vec::new(),
        samples: refs,
        chunk_count: 0,
        uses_co64: false,
        avc_config: None,
        coded_entry: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{SynthConfig, synthesize};

    fn encoded(frames: usize) -> Vec<Vec<u8>> {
        synthesize(&SynthConfig {
            frames,
            ..SynthConfig::default()
        })
        .iter()
        .map(|m| m.encode_to_vec())
        .collect()
    }

    #[test]
    fn messages_between_foreign_bytes_are_found_whole() {
        let messages = encoded(5);
        // Video-like samples (a 4-byte length prefix starting with 0) between them.
        let mut file = b"\x00\x00\x00\x10ftypisom\x00\x00\x00\x00".to_vec();
        let mut expected = Vec::new();
        for m in &messages {
            file.extend_from_slice(&[0, 0, 0, 5, 0x65, 1, 2, 3, 4]);
            expected.push(FoundSample {
                offset: file.len() as u64,
                size: m.len() as u32,
            });
            file.extend_from_slice(m);
        }
        let scan = scan_telemetry(&&file[..]);
        assert_eq!(scan.samples, expected);
        assert!(scan.damaged.is_empty(), "{:?}", scan.damaged);
    }

    #[test]
    fn back_to_back_messages_split_at_each_magic() {
        let messages = encoded(4);
        let file = messages.concat();
        let scan = scan_telemetry(&&file[..]);
        let sizes: Vec<u32> = scan.samples.iter().map(|s| s.size).collect();
        let expected: Vec<u32> = messages.iter().map(|m| m.len() as u32).collect();
        assert_eq!(sizes, expected);
    }

    #[test]
    fn a_message_cut_by_the_end_of_the_file_is_damaged_not_guessed() {
        let messages = encoded(3);
        let mut file = messages[..2].concat();
        let cut_at = file.len() as u64;
        file.extend_from_slice(&messages[2][..messages[2].len() / 2]);
        let scan = scan_telemetry(&&file[..]);
        assert_eq!(scan.samples.len(), 2);
        assert_eq!(scan.damaged.len(), 1);
        assert_eq!(scan.damaged[0].offset, cut_at);
        assert!(
            scan.damaged[0].reason.starts_with("cut short"),
            "{}",
            scan.damaged[0].reason
        );
    }

    /// Bytes in memory that count what is read from them.
    struct Counted {
        bytes: Vec<u8>,
        read: std::cell::Cell<u64>,
    }

    impl ByteSource for Counted {
        fn len(&self) -> u64 {
            self.bytes.len() as u64
        }

        fn read_exact_at(&self, offset: u64, buf: &mut [u8]) -> std::io::Result<()> {
            self.read.set(self.read.get() + buf.len() as u64);
            self.bytes.read_exact_at(offset, buf)
        }
    }

    #[test]
    fn starts_whose_fields_claim_the_rest_of_the_file_are_read_once() {
        // 4,096 magic strings 64 bytes apart, each with a header field that
        // claims all but the last few bytes of the file after it: reading every
        // claim through would read the file's rest again for each start.
        const UNIT: usize = 64;
        const UNITS: usize = 4096;
        let len = UNIT * UNITS;
        let mut bytes = Vec::with_capacity(len);
        for k in 0..UNITS {
            let start = k * UNIT;
            let mut unit = MAGIC_PREFIX.to_vec();
            unit.extend_from_slice(b"\x10\x01\x1a");
            // The claim as a three-byte varint (a longer form than needed is
            // still a varint), so every unit has the same layout.
            let claim = (len - (start + unit.len() + 3) - 8) as u64;
            unit.extend_from_slice(&[
                (claim & 0x7f) as u8 | 0x80,
                ((claim >> 7) & 0x7f) as u8 | 0x80,
                (claim >> 14) as u8,
            ]);
            unit.resize(UNIT, 0);
            bytes.extend_from_slice(&unit);
        }
        let source = Counted {
            bytes,
            read: std::cell::Cell::new(0),
        };
        let scan = scan_telemetry(&source);
        assert!(scan.samples.is_empty());
        assert_eq!(scan.damaged_count, UNITS);
        assert_eq!(scan.damaged.len(), DAMAGED_DETAILS);
        assert!(
            scan.damaged[0]
                .reason
                .contains("the next message starts 64 bytes after it"),
            "{}",
            scan.damaged[0].reason
        );
        assert!(
            source.read.get() <= 3 * len as u64,
            "read {} bytes of a {len}-byte file",
            source.read.get()
        );
    }

    #[test]
    fn a_stub_of_magic_and_version_is_no_sample() {
        let mut file = Vec::new();
        for _ in 0..3 {
            file.extend_from_slice(MAGIC_PREFIX);
            file.extend_from_slice(b"\x10\x02");
        }
        let message = encoded(1).remove(0);
        file.extend_from_slice(&message);
        let scan = scan_telemetry(&&file[..]);
        assert_eq!(scan.samples.len(), 1, "{:?}", scan.damaged);
        assert_eq!(scan.samples[0].size as usize, message.len());
        assert_eq!(scan.damaged_count, 3);
        assert!(
            scan.damaged[0].reason.contains("no header and no frame"),
            "{}",
            scan.damaged[0].reason
        );
    }

    #[test]
    fn a_gap_in_the_timestamps_is_counted_in_frames() {
        let times = [0.0, 33.0, 66.0, 165.0, 198.0];
        assert_eq!(
            missing_frames(&times),
            vec![MissingFrames {
                after_sample: 2,
                count: 2
            }]
        );
    }
}
