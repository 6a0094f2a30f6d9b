//! Video frames of a clip's H.264 track, decoded in pure Rust (`rust_h264`,
//! bit-exact with FFmpeg on Baseline/Main/High), so previews work on machines
//! without ffmpeg.

use rust_h264::decoder::{Decoder, Frame, OrderedDecoder};
use rust_h264::error::DecodeError;
use rust_h264::nal::{AvccConfig, parse_avcc, parse_avcc_config, parse_sps_info};

use crate::container::{Movie, Track};
use crate::images::limits::PixelLimit;
use crate::images::rgba::RgbaImage;
use crate::source::ByteSource;

/// Why a frame could not be decoded.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// The track is not H.264 (`avc1`).
    #[error("the video track is {0}, not H.264 (avc1): decode it with ffmpeg")]
    Unsupported(String),
    /// The track has no usable `avcC`.
    #[error("the H.264 track has no usable decoder configuration (avcC): {0}")]
    Config(String),
    /// A sample could not be read.
    #[error("video sample {index} at offset {offset}: {message}")]
    Sample {
        /// 0-based sample index in decode order.
        index: usize,
        /// Byte offset.
        offset: u64,
        /// What went wrong.
        message: String,
    },
    /// The frame is not in the stream.
    #[error(
        "frame {} (counting from 1) was asked for but the stream has {decoded} frames",
        wanted + 1
    )]
    NoFrame {
        /// Requested (0-based, display order).
        wanted: usize,
        /// Frames the stream produced.
        decoded: usize,
    },
}

/// One decoded 8-bit 4:2:0 picture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct YuvFrame {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Luma, `width · height`.
    pub y: Vec<u8>,
    /// Cb, quarter size.
    pub u: Vec<u8>,
    /// Cr, quarter size.
    pub v: Vec<u8>,
}

impl YuvFrame {
    fn from_frame(f: Frame) -> Self {
        Self {
            width: f.width,
            height: f.height,
            y: f.y,
            u: f.u,
            v: f.v,
        }
    }

    /// RGBA by BT.601 limited range (what FFmpeg assumes for untagged SD and test streams).
    pub fn to_rgba(&self) -> RgbaImage {
        let (w, h) = (self.width as usize, self.height as usize);
        let cw = w.div_ceil(2);
        let mut img = RgbaImage::new(self.width, self.height);
        for row in 0..h {
            for col in 0..w {
                let y = f64::from(self.y[row * w + col]) - 16.0;
                let c = (row / 2) * cw + col / 2;
                let (u, v) = (f64::from(self.u[c]) - 128.0, f64::from(self.v[c]) - 128.0);
                let px = |x: f64| x.round().clamp(0.0, 255.0) as u8;
                let i = (row * w + col) * 4;
                img.data[i..i + 4].copy_from_slice(&[
                    px(1.164 * y + 1.596 * v),
                    px(1.164 * y - 0.392 * u - 0.813 * v),
                    px(1.164 * y + 2.017 * u),
                    255,
                ]);
            }
        }
        img
    }
}

/// The H.264 configuration of a track, or why it has none.
fn h264_config(t: &Track) -> Result<AvccConfig<'_>, VideoError> {
    let fourcc = t
        .first_entry_fourcc()
        .map(|f| f.to_string())
        .unwrap_or_default();
    if fourcc != "avc1" {
        return Err(VideoError::Unsupported(fourcc));
    }
    let bytes = t
        .avc_config
        .as_deref()
        .ok_or_else(|| VideoError::Config("missing".into()))?;
    let config = parse_avcc_config(bytes).map_err(|e| VideoError::Config(e.to_string()))?;
    // The sequence parameter sets size every picture the decoder allocates.
    for nal in &config.sps_nals {
        if let Ok(sps) = parse_sps_info(nal) {
            PixelLimit::default()
                .check(u64::from(sps.coded_width), u64::from(sps.coded_height))
                .map_err(|e| VideoError::Config(format!("its sequence parameter set: {e}")))?;
        }
    }
    Ok(config)
}

/// A decoder error at a sample.
fn sample_error(index: usize, offset: u64, e: DecodeError) -> VideoError {
    VideoError::Sample {
        index,
        offset,
        message: format!("{e:?}"),
    }
}

/// Reads sample `index` of `t`.
fn sample_bytes(source: &dyn ByteSource, t: &Track, index: usize) -> Result<Vec<u8>, VideoError> {
    let s = &t.samples[index];
    source
        .read_range(s.offset, u64::from(s.size))
        .map_err(|e| VideoError::Sample {
            index,
            offset: s.offset,
            message: e.to_string(),
        })
}

fn track(movie: &Movie, track: usize) -> Result<&Track, VideoError> {
    movie
        .tracks
        .get(track)
        .ok_or_else(|| VideoError::Unsupported("no such track".into()))
}

/// Decodes the first `count` frames (display order) of video track `track`,
/// from the start of the stream; fewer when the stream has fewer.
pub fn decode_frames(
    source: &dyn ByteSource,
    movie: &Movie,
    track_index: usize,
    count: usize,
) -> Result<Vec<YuvFrame>, VideoError> {
    let t = track(movie, track_index)?;
    let config = h264_config(t)?;
    let mut decoder = OrderedDecoder::new();
    let mut frames = Vec::new();
    for nal in config.sps_nals.iter().chain(&config.pps_nals) {
        frames.extend(decoder.decode_nal(nal).map_err(|e| sample_error(0, 0, e))?);
    }
    for index in 0..t.samples.len() {
        if frames.len() >= count {
            break;
        }
        let data = sample_bytes(source, t, index)?;
        for nal in parse_avcc(&data, config.length_size) {
            frames.extend(
                decoder
                    .decode_nal(&nal)
                    .map_err(|e| sample_error(index, t.samples[index].offset, e))?,
            );
        }
    }
    if frames.len() < count {
        frames.extend(decoder.flush());
    }
    frames.truncate(count);
    Ok(frames.into_iter().map(YuvFrame::from_frame).collect())
}

/// Frame `index` (0-based, display order) of video track `track`, decoded from
/// the nearest sync sample before it (whose own presentation comes no later, so
/// open-GOP leading pictures are never the target) up to the target sample in
/// decode order: the decoder hands out each picture once the next one starts,
/// so no reorder buffer has to fill before the target comes out.
pub fn decode_frame(
    source: &dyn ByteSource,
    movie: &Movie,
    track_index: usize,
    index: usize,
) -> Result<YuvFrame, VideoError> {
    let t = track(movie, track_index)?;
    let config = h264_config(t)?;
    let pts = |i: usize| t.samples[i].decode_time as i64 + t.samples[i].composition_offset;
    let mut display: Vec<usize> = (0..t.samples.len()).collect();
    display.sort_by_key(|&i| pts(i));
    let Some(&target) = display.get(index) else {
        return Err(VideoError::NoFrame {
            wanted: index,
            decoded: t.samples.len(),
        });
    };
    let want = pts(target);
    let start = (0..=target)
        .rev()
        .find(|&i| t.samples[i].sync && pts(i) <= want)
        .unwrap_or(0);
    let mut decoder = Decoder::new();
    for nal in config.sps_nals.iter().chain(&config.pps_nals) {
        decoder.decode_nal(nal).map_err(|e| sample_error(0, 0, e))?;
    }
    for i in start..=target {
        let data = sample_bytes(source, t, i)?;
        for nal in parse_avcc(&data, config.length_size) {
            decoder
                .decode_nal(&nal)
                .map_err(|e| sample_error(i, t.samples[i].offset, e))?;
        }
    }
    decoder
        .flush()
        .map(YuvFrame::from_frame)
        .ok_or(VideoError::NoFrame {
            wanted: index,
            decoded: t.samples.len(),
        })
}
