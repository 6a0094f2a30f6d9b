//! The video setup a good recording from the same camera and mode supplies:
//! its sample entry, parameter sets, NAL length prefixes and frame rate.

use shiguredo_mp4::boxes::SampleEntry;

use crate::container::Movie;

/// The video codecs whose access units can be found and rebuilt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VideoCodec {
    /// H.264 / AVC (`avc1`).
    H264,
    /// H.265 / HEVC (`hvc1`, `hev1`).
    Hevc,
}

impl VideoCodec {
    /// Its name, for people.
    pub fn name(self) -> &'static str {
        match self {
            VideoCodec::H264 => "H.264",
            VideoCodec::Hevc => "HEVC",
        }
    }
}

/// The video setup a good recording from the same camera supplies.
#[derive(Debug, Clone)]
pub struct ReferenceVideo {
    /// Its codec.
    pub codec: VideoCodec,
    /// Its sample entry (`avc1`, `hvc1` or `hev1`, with the parameter sets).
    pub entry: SampleEntry,
    /// Bytes of each NAL unit's length prefix (1, 2 or 4).
    pub length_size: usize,
    /// Its media timescale.
    pub timescale: u32,
    /// Its typical frame duration in that timescale.
    pub frame_duration: u32,
    /// Its coded size.
    pub size: (u16, u16),
    /// Its largest sample, in bytes.
    pub largest: u32,
    /// The parameter sets of its decoder configuration as NAL units, header
    /// included: SPS then PPS for H.264; VPS, SPS, PPS (and SEI) for HEVC.
    pub parameter_sets: Vec<Vec<u8>>,
    /// Its `avcC` payload (H.264 only), for the in-process decoder.
    pub config: Vec<u8>,
}

impl ReferenceVideo {
    /// The longest access unit the scan takes: four times the reference's
    /// largest (a busier scene, a keyframe of a higher quality), at least 64 KiB.
    pub fn longest_unit(&self) -> u64 {
        (u64::from(self.largest) * 4).max(64 << 10)
    }

    /// The setup of the first video track of `movie`, which must be H.264 or HEVC.
    pub fn from_movie(movie: &Movie) -> Result<Self, String> {
        let track = movie
            .tracks
            .iter()
            .find(|t| &t.handler_type.0 == b"vide")
            .ok_or("the reference has no video track")?;
        let entry = track.coded_entry.clone().ok_or_else(|| {
            format!(
                "the reference's video is {}, not H.264 (avc1) or HEVC (hvc1, hev1): only those can be rebuilt",
                track
                    .first_entry_fourcc()
                    .map_or_else(|| "without a sample entry".to_owned(), |f| f.to_string())
            )
        })?;
        let (codec, length_size, size, parameter_sets) = match &entry {
            SampleEntry::Avc1(avc1) => {
                let c = &avc1.avcc_box;
                (
                    VideoCodec::H264,
                    c.length_size_minus_one.get(),
                    (avc1.visual.width, avc1.visual.height),
                    c.sps_list.iter().chain(&c.pps_list).cloned().collect(),
                )
            }
            SampleEntry::Hvc1(b) => hevc_setup(&b.hvcc_box, (b.visual.width, b.visual.height)),
            SampleEntry::Hev1(b) => hevc_setup(&b.hvcc_box, (b.visual.width, b.visual.height)),
            _ => return Err("the reference's sample entry is neither H.264 nor HEVC".into()),
        };
        let mut durations: Vec<u32> = track.samples.iter().map(|s| s.duration).collect();
        durations.sort_unstable();
        let frame_duration = durations
            .get(durations.len() / 2)
            .copied()
            .filter(|d| *d > 0)
            .ok_or("the reference's video has no timed samples")?;
        Ok(Self {
            codec,
            config: track.avc_config.clone().unwrap_or_default(),
            size,
            largest: track.samples.iter().map(|s| s.size).max().unwrap_or(0),
            entry,
            length_size: usize::from(length_size) + 1,
            timescale: track.timescale,
            frame_duration,
            parameter_sets,
        })
    }
}

fn hevc_setup(
    config: &shiguredo_mp4::boxes::HvccBox,
    size: (u16, u16),
) -> (VideoCodec, u8, (u16, u16), Vec<Vec<u8>>) {
    let sets = config
        .nalu_arrays
        .iter()
        .flat_map(|a| a.nalus.iter().cloned())
        .collect();
    (
        VideoCodec::Hevc,
        config.length_size_minus_one.get(),
        size,
        sets,
    )
}
