//! Video frames of the open document, decoded off the UI thread by the views
//! that show pictures (the preview, matching, the optical check): one
//! [`FrameReader`] kept between frames (its decoder, and ffmpeg's stream),
//! opened again when the decoder preference changes.

use std::sync::{Arc, Mutex};

use gyrolens_core::clip::Clip;
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::media::error::PictureError;
use gyrolens_core::media::frames::{DecoderPreference, FrameReader};

use super::document::{DEMO_CLIP, Source};

/// The video decoder kept between frames, and the file it reads.
pub type SharedFrames = Arc<Mutex<Option<(Source, FrameReader)>>>;

/// A decoded frame and the words saying how it was decoded.
pub struct DecodedFrame {
    /// The picture.
    pub image: RgbaImage,
    /// Which decoder, and why it was chosen.
    pub origin: String,
}

/// The video frame that frame `frame` (0-based) of `clip` belongs to (see
/// `Clip::video_frame`), read from `source`, through the decoder `decoder`
/// asks for.
pub fn decode_frame(
    source: &Source,
    clip: &Clip,
    frames: &SharedFrames,
    frame: usize,
    decoder: DecoderPreference,
) -> Result<DecodedFrame, PictureError> {
    let video = clip.video.as_ref().ok_or(PictureError::NoVideo)?;
    let frame = clip.video_frame(frame).unwrap_or(frame);
    let mut slot = frames
        .lock()
        .map_err(|_| PictureError::NoDecoder("the decoder failed earlier".into()))?;
    // Opened again for another file, or another decoder.
    let kept = matches!(&*slot, Some((s, r)) if s == source && r.preference() == decoder);
    if !kept {
        let reader = match source {
            Source::File(path) => FrameReader::open_file(path, &video.codec, decoder)?,
            Source::Demo => FrameReader::new(Box::new(DEMO_CLIP), None, &video.codec, decoder)?,
        };
        *slot = Some((source.clone(), reader));
    }
    let Some((_, reader)) = slot.as_mut() else {
        return Err(PictureError::NoDecoder("no decoder".into()));
    };
    let image = reader.clip_frame(clip, frame)?;
    Ok(DecodedFrame {
        image,
        origin: format!("frame {} decoded by {}", frame + 1, reader.describe()),
    })
}
