//! Pictures the undistortion preview can show: video frames of a clip (through
//! the system `ffmpeg` when it is on PATH, or the built-in H.264 decoder), still
//! images (PNG, JPEG), and a synthetic target rendered through a lens.

pub mod ffmpeg;

use std::path::{Path, PathBuf};

use crate::clip::{Clip, VideoInfo};
use crate::container::Movie;
use crate::image::{ImageError, RgbaImage};
use crate::lens::Lens;
use crate::source::ByteSource;
use crate::video::{VideoError, decode_frame};

pub use self::ffmpeg::{FfmpegFrames, find_ffmpeg};

/// A video decoder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Decoder {
    /// The system `ffmpeg` at this path: any codec it knows (H.264, HEVC, ProRes…).
    Ffmpeg(PathBuf),
    /// The built-in pure-Rust H.264 decoder (`rust_h264`).
    BuiltIn,
}

impl Decoder {
    /// A short name for the UI, e.g. "ffmpeg (/usr/bin/ffmpeg)" or "the built-in H.264 decoder (rust_h264)".
    pub fn describe(&self) -> String {
        match self {
            Decoder::Ffmpeg(path) => format!("ffmpeg ({})", path.display()),
            Decoder::BuiltIn => "the built-in H.264 decoder (rust_h264)".into(),
        }
    }
}

/// Which decoder the user prefers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum DecoderPreference {
    /// ffmpeg when it is on PATH and the clip is a file, else the built-in decoder.
    #[default]
    Auto,
    /// Only ffmpeg.
    Ffmpeg,
    /// Only the built-in H.264 decoder.
    BuiltIn,
}

/// The decoder chosen for a clip, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecoderChoice {
    /// The decoder.
    pub decoder: Decoder,
    /// Why this one, for the UI.
    pub reason: String,
}

/// Why a picture could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PictureError {
    /// No decoder can decode this clip here.
    #[error("{0}")]
    NoDecoder(String),
    /// The clip has no video track.
    #[error("the clip has no video track")]
    NoVideo,
    /// The frame index is past the video's end.
    #[error("frame {wanted} was asked for but the video has {count} frames")]
    NoFrame {
        /// Requested, 0-based.
        wanted: usize,
        /// Frames in the video.
        count: usize,
    },
    /// The built-in decoder failed.
    #[error("built-in H.264 decoder: {0}")]
    BuiltIn(#[from] VideoError),
    /// ffmpeg failed or gave unusable output.
    #[error("ffmpeg: {0}")]
    Ffmpeg(String),
    /// A still image could not be read.
    #[error(transparent)]
    Image(#[from] ImageError),
}

/// Chooses a decoder for a clip whose video codec is `codec` (sample entry,
/// e.g. `avc1`, `hvc1`, `apch`). `file` says whether the clip is a file on disk
/// (ffmpeg reads files; the embedded demo clip is not one).
pub fn choose_decoder(
    preference: DecoderPreference,
    codec: &str,
    file: bool,
    ffmpeg: Option<&Path>,
) -> Result<DecoderChoice, PictureError> {
    let h264 = codec == "avc1";
    let ffmpeg_choice = |reason: &str| {
        ffmpeg.map(|p| DecoderChoice {
            decoder: Decoder::Ffmpeg(p.to_path_buf()),
            reason: reason.to_owned(),
        })
    };
    let built_in = |reason: String| DecoderChoice {
        decoder: Decoder::BuiltIn,
        reason,
    };
    let no_ffmpeg = if file {
        "ffmpeg is not on PATH"
    } else {
        "this clip is not a file ffmpeg can open"
    };
    match preference {
        DecoderPreference::BuiltIn if h264 => Ok(built_in("chosen in the settings".into())),
        DecoderPreference::BuiltIn => Err(PictureError::NoDecoder(format!(
            "the built-in decoder reads H.264 (avc1) only; this video is {codec}: choose ffmpeg"
        ))),
        DecoderPreference::Ffmpeg => ffmpeg_choice("chosen in the settings")
            .filter(|_| file)
            .ok_or_else(|| PictureError::NoDecoder(format!("ffmpeg was chosen but {no_ffmpeg}"))),
        DecoderPreference::Auto => match ffmpeg_choice("ffmpeg is on PATH").filter(|_| file) {
            Some(choice) => Ok(choice),
            None if h264 => Ok(built_in(format!("{no_ffmpeg}; the video is H.264"))),
            None => Err(PictureError::NoDecoder(format!(
                "the video is {codec}, which only ffmpeg decodes here, and {no_ffmpeg}"
            ))),
        },
    }
}

/// Video frames of a clip through one decoder, keeping ffmpeg's stream
/// between frames so that stepping forward is cheap.
pub struct VideoFrames {
    decoder: Decoder,
    ffmpeg: FfmpegFrames,
}

impl VideoFrames {
    /// Frames through `decoder`.
    pub fn new(decoder: Decoder) -> Self {
        Self {
            decoder,
            ffmpeg: FfmpegFrames::default(),
        }
    }

    /// The decoder.
    pub fn decoder(&self) -> &Decoder {
        &self.decoder
    }

    /// Frame `index` (0-based, display order) of the clip's video as RGBA.
    /// `source` holds the clip's bytes; `file` is its path, which ffmpeg needs.
    pub fn frame(
        &mut self,
        clip: &Clip,
        source: &dyn ByteSource,
        file: Option<&Path>,
        index: usize,
    ) -> Result<RgbaImage, PictureError> {
        let video = clip.video.as_ref().ok_or(PictureError::NoVideo)?;
        self.movie_frame(&clip.movie, video, source, file, index)
    }

    /// Frame `index` (0-based, display order) of `video`, a video track of
    /// `movie` (a clip's, or any movie's without telemetry), as RGBA.
    pub fn movie_frame(
        &mut self,
        movie: &Movie,
        video: &VideoInfo,
        source: &dyn ByteSource,
        file: Option<&Path>,
        index: usize,
    ) -> Result<RgbaImage, PictureError> {
        let times = &video.frame_times_us;
        if index >= times.len() {
            return Err(PictureError::NoFrame {
                wanted: index,
                count: times.len(),
            });
        }
        match &self.decoder {
            Decoder::BuiltIn => {
                Ok(decode_frame(source, movie, video.track_index, index)?.to_rgba())
            }
            Decoder::Ffmpeg(ffmpeg) => {
                let file = file.ok_or_else(|| {
                    PictureError::NoDecoder("ffmpeg needs the clip as a file on disk".into())
                })?;
                self.ffmpeg.frame(ffmpeg, file, times, index)
            }
        }
    }
}

/// Reads a still image, PNG or JPEG (by its signature).
pub fn read_still(path: &Path) -> Result<RgbaImage, PictureError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|error| ImageError::Io {
        path: name.clone(),
        error,
    })?;
    decode_still(&bytes, &name)
}

/// Decodes PNG or JPEG bytes.
pub fn decode_still(bytes: &[u8], name: &str) -> Result<RgbaImage, PictureError> {
    if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        return Ok(decode_jpeg(bytes, name)?);
    }
    Ok(RgbaImage::decode_png(bytes, name)?)
}

/// Decodes JPEG bytes into RGBA.
fn decode_jpeg(bytes: &[u8], name: &str) -> Result<RgbaImage, ImageError> {
    use zune_jpeg::zune_core::bytestream::ZCursor;
    use zune_jpeg::zune_core::colorspace::ColorSpace;
    use zune_jpeg::zune_core::options::DecoderOptions;
    let options = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::RGBA);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    let err = |message: String| ImageError::Png {
        path: name.to_owned(),
        message,
    };
    let data = decoder.decode().map_err(|e| err(format!("JPEG: {e:?}")))?;
    let (w, h) = decoder
        .dimensions()
        .ok_or_else(|| err("JPEG without dimensions".into()))?;
    if data.len() != w * h * 4 {
        return Err(err(format!(
            "JPEG decoded to {} bytes, not {w}×{h}×4",
            data.len()
        )));
    }
    Ok(RgbaImage {
        width: w as u32,
        height: h as u32,
        data,
    })
}

/// The pattern of a synthetic target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum TargetPattern {
    /// Black and white squares.
    #[default]
    Checkerboard,
    /// Dark lines on white.
    Grid,
}

/// Rays per pixel edge of the synthetic target's supersampling, for images up
/// to this many pixels (larger images take one ray per pixel).
const SUPERSAMPLE_BELOW_PIXELS: u64 = 2_500_000;

/// A flat planar target in front of the camera (cells of `cell_px` at the
/// image centre) as the lens images it: every pixel unprojected through the
/// lens onto the plane z = 1. Pixels whose ray misses the plane (past 90°) or
/// the model's field of view are mid grey. Undistorting it gives straight lines.
pub fn synthetic_target(lens: &Lens, pattern: TargetPattern, cell_px: f64) -> RgbaImage {
    let (w, h) = (lens.width.max(1), lens.height.max(1));
    let mut out = RgbaImage::new(w, h);
    let n = if u64::from(w) * u64::from(h) < SUPERSAMPLE_BELOW_PIXELS {
        2
    } else {
        1
    };
    let cell = cell_px.max(2.0) / lens.k.fx.abs().max(1e-9);
    let value = |x: f64, y: f64| -> f64 {
        let Some(ray) = lens.unproject_px([x, y]) else {
            return 0.5;
        };
        if !(ray[2] > 1e-6) {
            return 0.5;
        }
        let (a, b) = (ray[0] / ray[2] / cell, ray[1] / ray[2] / cell);
        match pattern {
            TargetPattern::Checkerboard => {
                if (a.floor() + b.floor()).rem_euclid(2.0) < 1.0 {
                    0.92
                } else {
                    0.08
                }
            }
            TargetPattern::Grid => {
                let near = |t: f64| (t - t.round()).abs() < 0.04;
                if near(a) || near(b) { 0.1 } else { 0.95 }
            }
        }
    };
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    out.fill_rows(threads, |y, row| {
        for x in 0..w as usize {
            let mut sum = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let dx = (f64::from(i) + 0.5) / f64::from(n) - 0.5;
                    let dy = (f64::from(j) + 0.5) / f64::from(n) - 0.5;
                    sum += value(x as f64 + dx, f64::from(y) + dy);
                }
            }
            let v = (255.0 * sum / f64::from(n * n)).round() as u8;
            row[x * 4..x * 4 + 4].copy_from_slice(&[v, v, v, 255]);
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_prefers_ffmpeg_for_files_and_falls_back_for_h264() {
        let ff = Path::new("/usr/bin/ffmpeg");
        let c = choose_decoder(DecoderPreference::Auto, "avc1", true, Some(ff)).unwrap();
        assert_eq!(c.decoder, Decoder::Ffmpeg(ff.into()));
        let c = choose_decoder(DecoderPreference::Auto, "avc1", false, Some(ff)).unwrap();
        assert_eq!(c.decoder, Decoder::BuiltIn);
        assert!(c.reason.contains("not a file"), "{}", c.reason);
        let c = choose_decoder(DecoderPreference::Auto, "avc1", true, None).unwrap();
        assert!(c.reason.contains("not on PATH"), "{}", c.reason);
        let e = choose_decoder(DecoderPreference::Auto, "hvc1", true, None).unwrap_err();
        assert!(e.to_string().contains("hvc1"), "{e}");
        let e = choose_decoder(DecoderPreference::BuiltIn, "apch", true, Some(ff)).unwrap_err();
        assert!(e.to_string().contains("H.264 (avc1) only"), "{e}");
        assert!(choose_decoder(DecoderPreference::Ffmpeg, "avc1", true, None).is_err());
    }

    #[test]
    fn jpeg_and_png_are_told_apart_and_garbage_is_an_error() {
        let e = decode_still(&[0xFF, 0xD8, 0xFF, 0, 0], "x.jpg").unwrap_err();
        assert!(e.to_string().contains("x.jpg"), "{e}");
        let png = RgbaImage::new(3, 2).encode_png();
        assert_eq!(decode_still(&png, "x.png").unwrap().width, 3);
        assert!(decode_still(b"not an image", "y").is_err());
    }

    #[test]
    fn synthetic_target_through_a_pinhole_is_a_plain_checkerboard() {
        use crate::lens::{Intrinsics, Model, Pinhole};
        let lens = Lens {
            model: Model::Pinhole(Pinhole),
            k: Intrinsics {
                fx: 100.0,
                fy: 100.0,
                cx: 63.5,
                cy: 31.5,
            },
            width: 128,
            height: 64,
            focal_length_mm: None,
        };
        let img = synthetic_target(&lens, TargetPattern::Checkerboard, 16.0);
        // Pixel centres 4 px inside a cell are uniform; cells alternate.
        let at = |x, y| img.pixel(x, y)[0];
        let (a, b) = (at(63 + 8, 31 + 8), at(63 + 8 + 16, 31 + 8));
        assert!(a > 200 && b < 40 || a < 40 && b > 200, "{a} {b}");
        assert_eq!(at(63 + 8 + 32, 31 + 8), a);
    }
}
