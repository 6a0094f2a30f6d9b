//! Why a picture could not be had: no decoder, no video, no such frame, a
//! decoder's failure, or an unreadable still.

use super::h264::VideoError;
use crate::images::rgba::ImageError;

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
    #[error(
        "frame {} (counting from 1) was asked for but the video has {count} frames",
        wanted + 1
    )]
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
