//! Tracks of a movie: handler, timescale, sample entries, edit list and the
//! flat sample table (offset, size and times of every sample).

use serde::Serialize;

use super::tree::FourCc;

/// One sample entry of a track's `stsd`.
#[derive(Debug, Clone, Serialize)]
pub struct SampleEntryInfo {
    /// Sample entry code, e.g. `gyrf`, `avc1`, `gpmd`.
    pub fourcc: FourCc,
    /// Coded width for visual sample entries.
    pub width: Option<u16>,
    /// Coded height for visual sample entries.
    pub height: Option<u16>,
}

/// One entry of an edit list (`elst`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Edit {
    /// Duration of this edit in the movie timescale.
    pub segment_duration: u64,
    /// Start of the edit in the media timescale; -1 is an empty edit.
    pub media_time: i64,
    /// Playback rate of the edit (1.0 normally).
    pub media_rate: f64,
}

/// Where one sample's bytes are and when it plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SampleRef {
    /// Byte offset of the sample data in the file.
    pub offset: u64,
    /// Sample size in bytes.
    pub size: u32,
    /// Decode time in the media timescale.
    pub decode_time: u64,
    /// Duration in the media timescale.
    pub duration: u32,
    /// Composition offset (`ctts` or `trun`) in the media timescale.
    pub composition_offset: i64,
    /// Index into the track's sample entries (0-based).
    pub entry_index: u32,
    /// Index of the `moof` this sample came from, for fragmented files.
    pub fragment: Option<u32>,
    /// Whether decoding can start at this sample (`stss`, or the fragment's sample flags).
    pub sync: bool,
}

/// A track as read from `moov/trak` and any movie fragments.
#[derive(Debug, Clone, Serialize)]
pub struct Track {
    /// `tkhd` track id.
    pub track_id: u32,
    /// Box path of the `trak`, e.g. `moov/trak[2]` (1-based).
    pub box_path: String,
    /// Byte offset of the `trak` box.
    pub offset: u64,
    /// `hdlr` handler type, e.g. `vide`, `meta`.
    pub handler_type: FourCc,
    /// `hdlr` name with any trailing NUL removed.
    pub handler_name: String,
    /// Media timescale (`mdhd`), ticks per second.
    pub timescale: u32,
    /// Media duration in the media timescale (`mdhd`).
    pub media_duration: u64,
    /// `tkhd` width and height in pixels (16.16 fixed point, integer part).
    pub display_size: (u16, u16),
    /// Sample entries of `stsd`, in order.
    pub sample_entries: Vec<SampleEntryInfo>,
    /// The edit list, if the track has one.
    pub edits: Vec<Edit>,
    /// Every sample in decode order, from `stbl` and then from fragments.
    pub samples: Vec<SampleRef>,
    /// Number of chunks in `stco`/`co64`.
    pub chunk_count: u32,
    /// Whether chunk offsets are 64-bit (`co64`).
    pub uses_co64: bool,
    /// The H.264 decoder configuration (`avcC` payload) of an `avc1`/`avc3` track.
    #[serde(skip)]
    pub avc_config: Option<Vec<u8>>,
    /// The whole H.264 (`avc1`), HEVC (`hvc1`, `hev1`) or AAC (`mp4a`) sample
    /// entry, for rebuilding a track from this one's setup.
    #[serde(skip)]
    pub coded_entry: Option<shiguredo_mp4::boxes::SampleEntry>,
}

impl Track {
    /// The fourcc of the first sample entry, if any.
    pub fn first_entry_fourcc(&self) -> Option<FourCc> {
        self.sample_entries.first().map(|e| e.fourcc)
    }

    /// Shift from media time to presentation time in microseconds, from the edit
    /// list: leading empty edits delay the track, the first media edit's
    /// `media_time` skips media. Only that first media segment is applied.
    pub fn edit_shift_us(&self, movie_timescale: u32) -> f64 {
        let mut empty_us = 0.0;
        for edit in &self.edits {
            if edit.media_time < 0 {
                empty_us += edit.segment_duration as f64 * 1e6 / f64::from(movie_timescale.max(1));
            } else {
                return empty_us - edit.media_time as f64 * 1e6 / f64::from(self.timescale.max(1));
            }
        }
        empty_us
    }

    /// Presentation time in microseconds of a sample, with the edit shift applied.
    pub fn presentation_time_us(&self, sample: &SampleRef, movie_timescale: u32) -> f64 {
        let media = sample.decode_time as f64 + sample.composition_offset as f64;
        media * 1e6 / f64::from(self.timescale.max(1)) + self.edit_shift_us(movie_timescale)
    }

    /// Presentation times of all samples in microseconds, sorted ascending
    /// (display order, which differs from decode order with B-frames).
    pub fn sorted_presentation_times_us(&self, movie_timescale: u32) -> Vec<f64> {
        let mut times: Vec<f64> = self
            .samples
            .iter()
            .map(|s| self.presentation_time_us(s, movie_timescale))
            .collect();
        times.sort_by(f64::total_cmp);
        times
    }
}
