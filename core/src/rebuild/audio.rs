//! Carrying a recording's AAC audio across: its frames are the bytes left
//! between the video's access units and the telemetry samples, and each is
//! told from the next by decoding it.
//!
//! Raw AAC in MP4 has no sync word or length: a frame (a `raw_data_block`)
//! ends at its `ID_END` element. A frame's length is the fewest bytes that
//! decode (symphonia's AAC-LC decoder) when followed by zeros: an element cut
//! short goes on reading zeros, then the zeros read as a channel element
//! beyond the configuration's channels, which the decoder refuses. So a
//! buffer cut before the frame's `ID_END` never decodes, and one holding it
//! always does. (The zeros must outlast any element: the decoder takes a
//! buffer that runs out at an element's end as a whole frame.) Where nothing decodes, the rest of that gap is
//! another track's data (timecode, the camera's own metadata) and is left out.

use std::cell::RefCell;
use std::collections::HashMap;

use shiguredo_mp4::boxes::SampleEntry;
use symphonia_codec_aac::AacDecoder;
use symphonia_core::codecs::audio::well_known::CODEC_ID_AAC;
use symphonia_core::codecs::audio::{AudioCodecParameters, AudioDecoder, AudioDecoderOptions};
use symphonia_core::packet::PacketRef;

use super::scan::FIXED_IN_A_ROW;
use crate::container::Movie;
use crate::source::ByteSource;

/// Zeros after a candidate frame: more than the longest element reads
/// (6144 bits a channel, two channels in a pair) and two of silence.
const SENTINEL: usize = 2048;

/// The audio setup a good recording from the same camera supplies.
#[derive(Debug, Clone)]
pub struct ReferenceAudio {
    /// Its `mp4a` sample entry.
    pub entry: SampleEntry,
    /// Its media timescale (the sample rate).
    pub timescale: u32,
    /// Each frame's duration in that timescale (1024 for AAC-LC).
    pub frame_duration: u32,
    /// Media time skipped at the start (the encoder's priming), from its edit list.
    pub skip: i64,
    /// The largest frame it holds, in bytes.
    pub largest: u32,
    /// Its AudioSpecificConfig.
    config: Vec<u8>,
}

impl ReferenceAudio {
    /// The setup of the first audio track of `movie`: `None` when it has
    /// none, an error naming the codec when it is not AAC.
    pub fn from_movie(movie: &Movie) -> Option<Result<Self, String>> {
        let track = movie.tracks.iter().find(|t| &t.handler_type.0 == b"soun")?;
        let entry = match &track.coded_entry {
            Some(entry @ SampleEntry::Mp4a(_)) => entry.clone(),
            _ => {
                return Some(Err(format!(
                    "the reference's audio is {}: only AAC (mp4a) is carried across",
                    track
                        .first_entry_fourcc()
                        .map_or_else(|| "without a sample entry".to_owned(), |f| f.to_string())
                )));
            }
        };
        let SampleEntry::Mp4a(mp4a) = &entry else {
            return None;
        };
        let config = mp4a
            .esds_box
            .es
            .dec_config_descr
            .dec_specific_info
            .as_ref()
            .map(|i| i.payload.clone())
            .unwrap_or_default();
        let mut durations: Vec<u32> = track.samples.iter().map(|s| s.duration).collect();
        durations.sort_unstable();
        let frame_duration = durations.get(durations.len() / 2).copied().unwrap_or(1024);
        let skip = track
            .edits
            .iter()
            .find(|e| e.media_time >= 0)
            .map_or(0, |e| e.media_time);
        let reference = Self {
            entry,
            timescale: track.timescale,
            frame_duration: frame_duration.max(1),
            skip,
            largest: track.samples.iter().map(|s| s.size).max().unwrap_or(0),
            config,
        };
        Some(reference.decoder().map(|_| reference))
    }

    fn decoder(&self) -> Result<AacDecoder, String> {
        let mut params = AudioCodecParameters::new();
        params
            .for_codec(CODEC_ID_AAC)
            .with_extra_data(self.config.clone().into_boxed_slice());
        AacDecoder::try_new(&params, &AudioDecoderOptions::default())
            .map_err(|e| format!("the reference's AAC setup cannot be decoded here: {e}"))
    }
}

/// The most of a gap read for its audio: a run of AAC frames between two
/// video samples is seconds long (16 MiB is minutes at 320 kb/s), and a gap
/// of the data no scan explains may be gigabytes.
const LONGEST_RUN: u64 = 16 << 20;

/// An audio frame found in the data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AudioSample {
    /// Byte offset.
    pub offset: u64,
    /// Length in bytes.
    pub size: u32,
}

/// Tells AAC frames in the data by decoding them.
pub struct FrameFinder {
    decoder: RefCell<AacDecoder>,
    buffer: RefCell<Vec<u8>>,
    bound: usize,
    /// Frame lengths found by offset (the video's scan steps over the audio
    /// frames first; each costs about ten decodes). Only frames are kept, so
    /// the map grows with the audio, not with every byte tried.
    known: RefCell<HashMap<u64, usize>>,
}

impl FrameFinder {
    /// A finder for the frames of `reference`'s setup, when it decodes here.
    pub fn new(reference: &ReferenceAudio) -> Option<Self> {
        // No frame is longer than AAC's 6144 bits a channel; a reference's own
        // largest bounds it too (with room for a louder moment).
        let bound = (reference.largest.saturating_mul(2)).clamp(64, 6144 / 8 * 8) as usize;
        Some(Self {
            decoder: RefCell::new(reference.decoder().ok()?),
            buffer: RefCell::new(Vec::with_capacity(bound + SENTINEL)),
            bound,
            known: RefCell::new(HashMap::new()),
        })
    }

    /// The length of the frame that starts at `offset` of `source`, if one does.
    pub fn length_at(&self, source: &dyn ByteSource, offset: u64) -> Option<u64> {
        if let Some(&known) = self.known.borrow().get(&offset) {
            return Some(known as u64);
        }
        let len = (self.bound as u64).min(source.len().saturating_sub(offset));
        let bytes = source.read_range(offset, len).ok()?;
        let length = self.frame_length(&bytes)?;
        self.known.borrow_mut().insert(offset, length);
        Some(length as u64)
    }

    /// The frames in each gap (`(start, end)` byte ranges holding neither
    /// video nor telemetry), in order: from the gap's start, over samples of
    /// `fixed_sizes` (other tracks'), up to bytes that are neither.
    pub fn find_frames(
        &self,
        source: &dyn ByteSource,
        gaps: &[(u64, u64)],
        fixed_sizes: &[u32],
    ) -> Vec<AudioSample> {
        let mut found = Vec::new();
        for &(start, end) in gaps {
            let len = end.saturating_sub(start).min(LONGEST_RUN);
            let Ok(bytes) = source.read_range(start, len) else {
                continue;
            };
            let mut at = 0usize;
            while let Some((skip, length)) =
                self.next_frame(&bytes[at..], start + at as u64, fixed_sizes)
            {
                at += skip;
                if length == 0 {
                    break;
                }
                found.push(AudioSample {
                    offset: start + at as u64,
                    size: length as u32,
                });
                at += length;
            }
        }
        found
    }

    /// The next frame in `bytes`, as (bytes stepped over first, its length):
    /// at their start, or after up to [`FIXED_IN_A_ROW`] samples of
    /// `fixed_sizes`; a length of 0 when those samples end the bytes. A frame
    /// is taken only when what follows it is known too (the end, a frame, or
    /// fixed-size samples then one of those): another track's bytes decode
    /// as a frame now and then, and a wrong length would lose every frame
    /// after it.
    fn next_frame(&self, bytes: &[u8], offset: u64, fixed_sizes: &[u32]) -> Option<(usize, usize)> {
        self.step(bytes, offset, fixed_sizes, &|at, length| {
            let after = at + length;
            length == 0
                || self
                    .step(
                        &bytes[after..],
                        offset + after as u64,
                        fixed_sizes,
                        &|_, _| true,
                    )
                    .is_some()
        })
    }

    /// The first (skip, length) from the start of `bytes`, over fixed-size
    /// samples, that `accept` takes.
    fn step(
        &self,
        bytes: &[u8],
        offset: u64,
        fixed_sizes: &[u32],
        accept: &dyn Fn(usize, usize) -> bool,
    ) -> Option<(usize, usize)> {
        let mut starts = vec![0usize];
        for _ in 0..=FIXED_IN_A_ROW {
            let mut next = Vec::new();
            for &at in &starts {
                if at == bytes.len() {
                    if accept(at, 0) {
                        return Some((at, 0));
                    }
                    continue;
                }
                if let Some(length) = self.cached_length(&bytes[at..], offset + at as u64)
                    && accept(at, length)
                {
                    return Some((at, length));
                }
                next.extend(
                    fixed_sizes
                        .iter()
                        .map(|&k| at + k as usize)
                        .filter(|&q| q <= bytes.len()),
                );
            }
            starts = next;
        }
        None
    }

    fn decodes(&self, bytes: &[u8]) -> bool {
        let (mut decoder, mut buffer) = (self.decoder.borrow_mut(), self.buffer.borrow_mut());
        buffer.clear();
        buffer.extend_from_slice(bytes);
        buffer.resize(bytes.len() + SENTINEL, 0);
        decoder.reset();
        let packet = PacketRef::new(0, 0.into(), 0u32.into(), &buffer);
        // Another track's bytes are anything: a panic in the decoder is a
        // frame that does not decode.
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            decoder.decode_ref(&packet).is_ok()
        }))
        .unwrap_or(false)
    }

    /// [`Self::frame_length`] of `bytes`, found at `offset`: from what the
    /// video's scan found there when that frame fits in `bytes`.
    fn cached_length(&self, bytes: &[u8], offset: u64) -> Option<usize> {
        match self.known.borrow().get(&offset) {
            Some(&n) if n <= bytes.len() => Some(n),
            _ => self.frame_length(bytes),
        }
    }

    /// The fewest bytes of `bytes` that decode as a frame, when any up to the bound do.
    fn frame_length(&self, bytes: &[u8]) -> Option<usize> {
        let high = bytes.len().min(self.bound);
        if high == 0 || !self.decodes(&bytes[..high]) {
            return None;
        }
        // Fewest that decode: below it nothing does, from it on everything does.
        let (mut low, mut high) = (0usize, high);
        while high - low > 1 {
            let mid = (low + high) / 2;
            if self.decodes(&bytes[..mid]) {
                high = mid;
            } else {
                low = mid;
            }
        }
        Some(high)
    }
}
