//! A movie's video frames, one at a time, through the decoder that fits: the
//! system `ffmpeg` when it is on PATH (any codec it knows), or the built-in
//! H.264 decoder. [`FrameReader`] is how every tool reads frames: the app's
//! views, `verify`, `stabilize`, `calibrate` and `undistort`.

use std::path::{Path, PathBuf};

use super::error::PictureError;
use super::ffmpeg::{FfmpegFrames, find_ffmpeg};
use super::h264::decode_frame;
use crate::clip::{Clip, VideoInfo};
use crate::container::Movie;
use crate::images::rgba::RgbaImage;
use crate::source::{ByteSource, FileSource};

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

/// Video frames through one decoder, keeping ffmpeg's stream between frames
/// so that stepping forward is cheap.
struct VideoFrames {
    decoder: Decoder,
    ffmpeg: FfmpegFrames,
}

impl VideoFrames {
    /// Frames through `decoder`.
    fn new(decoder: Decoder) -> Self {
        Self {
            decoder,
            ffmpeg: FfmpegFrames::default(),
        }
    }

    /// The decoder.
    fn decoder(&self) -> &Decoder {
        &self.decoder
    }

    /// Frame `index` (0-based, display order) of `video`, a video track of
    /// `movie` (a clip's, or any movie's without telemetry), as RGBA.
    fn movie_frame(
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

/// A movie's bytes and the decoder chosen for its video: the one reader of
/// frames every tool shares, keeping ffmpeg's stream between frames.
pub struct FrameReader {
    frames: VideoFrames,
    reason: String,
    preference: DecoderPreference,
    source: Box<dyn ByteSource + Send + Sync>,
    path: Option<PathBuf>,
}

impl FrameReader {
    /// Frames of a video of `codec` held in `source` (`path`: its file on
    /// disk, which ffmpeg needs; `None` for bytes in memory), through the
    /// decoder `preference` and what is installed allow.
    pub fn new(
        source: Box<dyn ByteSource + Send + Sync>,
        path: Option<PathBuf>,
        codec: &str,
        preference: DecoderPreference,
    ) -> Result<Self, PictureError> {
        let ffmpeg = find_ffmpeg();
        let choice = choose_decoder(preference, codec, path.is_some(), ffmpeg.as_deref())?;
        Ok(Self {
            frames: VideoFrames::new(choice.decoder),
            reason: choice.reason,
            preference,
            source,
            path,
        })
    }

    /// Frames of the video of `codec` in the file at `path`.
    pub fn open_file(
        path: &Path,
        codec: &str,
        preference: DecoderPreference,
    ) -> Result<Self, PictureError> {
        let source = FileSource::open(path)
            .map_err(|e| PictureError::NoDecoder(format!("cannot open {}: {e}", path.display())))?;
        Self::new(
            Box::new(source),
            Some(path.to_path_buf()),
            codec,
            preference,
        )
    }

    /// Has ffmpeg scale frames wider than `max_width` down to it (by area),
    /// so that a 4K clip's frames cross the pipe at a quarter of the size;
    /// the built-in decoder gives frames as coded. Every tool that reads a
    /// clip's geometry from the picture's size (verify) follows.
    pub fn limit_width(&mut self, max_width: Option<u32>) {
        self.frames.ffmpeg.max_width = max_width;
    }

    /// The decoder in use.
    pub fn decoder(&self) -> &Decoder {
        self.frames.decoder()
    }

    /// The preference it was chosen by.
    pub fn preference(&self) -> DecoderPreference {
        self.preference
    }

    /// Which decoder reads the frames, and why it was chosen.
    pub fn describe(&self) -> String {
        format!("{} ({})", self.frames.decoder().describe(), self.reason)
    }

    /// Frame `index` (0-based, display order) of `video`, a video track of `movie`.
    pub fn frame(
        &mut self,
        movie: &Movie,
        video: &VideoInfo,
        index: usize,
    ) -> Result<RgbaImage, PictureError> {
        self.frames
            .movie_frame(movie, video, &*self.source, self.path.as_deref(), index)
    }

    /// Video frame `index` (0-based, display order) of `clip`.
    pub fn clip_frame(&mut self, clip: &Clip, index: usize) -> Result<RgbaImage, PictureError> {
        let video = clip.video.as_ref().ok_or(PictureError::NoVideo)?;
        self.frame(&clip.movie, video, index)
    }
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
}
