//! Video frames of the open document, decoded off the UI thread by the views
//! that show pictures (the preview, the matching view): the decoder, and
//! ffmpeg's stream, are kept between frames.

use std::sync::{Arc, Mutex};

use gyrolens_core::clip::Clip;
use gyrolens_core::image::RgbaImage;
use gyrolens_core::picture::{
    DecoderPreference, PictureError, VideoFrames, choose_decoder, find_ffmpeg,
};
use gyrolens_core::source::FileSource;

use crate::gui::state::document::{DEMO_CLIP, Source};

/// The video decoder kept between frames.
pub type SharedFrames = Arc<Mutex<Option<VideoFrames>>>;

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
    let file = match source {
        Source::File(p) => Some(p.clone()),
        Source::Demo => None,
    };
    let ffmpeg = find_ffmpeg();
    let choice = choose_decoder(decoder, &video.codec, file.is_some(), ffmpeg.as_deref())?;
    let mut frames = frames
        .lock()
        .map_err(|_| PictureError::NoDecoder("the decoder failed earlier".into()))?;
    let frames = match &mut *frames {
        Some(f) if *f.decoder() == choice.decoder => f,
        slot => slot.insert(VideoFrames::new(choice.decoder.clone())),
    };
    let image = match &file {
        Some(path) => {
            let bytes = FileSource::open(path).map_err(|e| {
                PictureError::NoDecoder(format!("cannot open {}: {e}", path.display()))
            })?;
            frames.frame(clip, &bytes, Some(path), frame)?
        }
        None => frames.frame(clip, &DEMO_CLIP, None, frame)?,
    };
    Ok(DecodedFrame {
        image,
        origin: format!(
            "frame {} decoded by {} ({})",
            frame + 1,
            choice.decoder.describe(),
            choice.reason
        ),
    })
}
