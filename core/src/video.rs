//! Video frames of a clip's H.264 track, decoded in pure Rust (`rust_h264`,
//! bit-exact with FFmpeg on Baseline/Main/High), so previews work on machines
//! without ffmpeg.

use rust_h264::decoder::{Frame, OrderedDecoder};
use rust_h264::nal::{parse_avcc, parse_avcc_config};

use crate::container::Movie;
use crate::image::RgbaImage;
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
    #[error("frame {wanted} was asked for but the stream has {decoded} frames")]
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

/// Decodes the first `count` frames (display order) of video track `track`,
/// from the start of the stream; fewer when the stream has fewer.
pub fn decode_frames(
    source: &dyn ByteSource,
    movie: &Movie,
    track: usize,
    count: usize,
) -> Result<Vec<YuvFrame>, VideoError> {
    let t = movie
        .tracks
        .get(track)
        .ok_or_else(|| VideoError::Unsupported("missing".into()))?;
    let fourcc = t
        .first_entry_fourcc()
        .map(|f| f.to_string())
        .unwrap_or_default();
    if fourcc != "avc1" {
        return Err(VideoError::Unsupported(fourcc));
    }
    let config_bytes = t
        .avc_config
        .as_deref()
        .ok_or_else(|| VideoError::Config("missing".into()))?;
    let config = parse_avcc_config(config_bytes).map_err(|e| VideoError::Config(e.to_string()))?;
    let mut decoder = OrderedDecoder::new();
    let mut frames = Vec::new();
    let decode_err =
        |index: usize, offset: u64, e: rust_h264::error::DecodeError| VideoError::Sample {
            index,
            offset,
            message: format!("{e:?}"),
        };
    for nal in config.sps_nals.iter().chain(&config.pps_nals) {
        frames.extend(decoder.decode_nal(nal).map_err(|e| decode_err(0, 0, e))?);
    }
    for (index, s) in t.samples.iter().enumerate() {
        if frames.len() >= count {
            break;
        }
        let data = source
            .read_range(s.offset, u64::from(s.size))
            .map_err(|e| VideoError::Sample {
                index,
                offset: s.offset,
                message: e.to_string(),
            })?;
        for nal in parse_avcc(&data, config.length_size) {
            frames.extend(
                decoder
                    .decode_nal(&nal)
                    .map_err(|e| decode_err(index, s.offset, e))?,
            );
        }
    }
    if frames.len() < count {
        frames.extend(decoder.flush());
    }
    frames.truncate(count);
    Ok(frames.into_iter().map(YuvFrame::from_frame).collect())
}

/// Frame `index` (0-based, display order) of video track `track`.
pub fn decode_frame(
    source: &dyn ByteSource,
    movie: &Movie,
    track: usize,
    index: usize,
) -> Result<YuvFrame, VideoError> {
    let mut frames = decode_frames(source, movie, track, index + 1)?;
    let decoded = frames.len();
    if decoded <= index {
        return Err(VideoError::NoFrame {
            wanted: index,
            decoded,
        });
    }
    Ok(frames.swap_remove(index))
}
