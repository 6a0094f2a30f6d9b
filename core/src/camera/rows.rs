//! When each row of a clip's frames was exposed, read in pictures of a given
//! size (the spec's row readout instant less half the exposure, readout
//! direction respected), and each frame's lens at that size.

use super::error::CameraError;
use super::timing::{exposure_time_us, exposure_us, readout_fraction};
use crate::clip::Clip;
use crate::lens::Lens;
use crate::lens::source::lens_from_clip;
use crate::schema::FrameMetadata;
use crate::schema::header::clip_metadata::ReadoutDirection;

/// What the timing of a clip's frames takes: its readout direction, exposure
/// per frame and the frames' size in the pictures.
pub struct FrameTimes<'a> {
    clip: &'a Clip,
    direction: ReadoutDirection,
    size: (u32, u32),
}

impl<'a> FrameTimes<'a> {
    /// The timing of `clip`'s frames, read in pictures of `size` px.
    pub fn new(clip: &'a Clip, size: (u32, u32)) -> Result<Self, CameraError> {
        let header = clip.header().ok_or(CameraError::NoHeader)?;
        let meta = header.clip.as_ref().ok_or(CameraError::NoHeader)?;
        Ok(Self {
            clip,
            direction: meta.frame_readout_direction(),
            size,
        })
    }

    /// The pictures' size the times are read in, px.
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// Frame `frame`'s metadata (0-based).
    pub fn frame(&self, frame: usize) -> Result<&'a FrameMetadata, CameraError> {
        self.clip
            .frame(frame)
            .ok_or(CameraError::NoFrame(frame + 1))
    }

    /// How far through the readout `point`'s row is, 0–1.
    pub fn fraction(&self, point: [f64; 2]) -> f64 {
        readout_fraction(self.direction, point, self.size.0, self.size.1)
    }

    /// When `point` of frame `frame` (0-based) was exposed, µs.
    pub fn time_us(&self, frame: usize, point: [f64; 2]) -> Result<f64, CameraError> {
        let meta = self
            .clip
            .frame(frame)
            .ok_or(CameraError::NoFrame(frame + 1))?;
        let clip_meta = self.clip.header().and_then(|h| h.clip.as_ref());
        let exposure = exposure_us(meta, clip_meta).map_or(0.0, |(e, _)| e);
        let fraction = readout_fraction(self.direction, point, self.size.0, self.size.1);
        Ok(exposure_time_us(meta, exposure, fraction))
    }
}

/// The lens of frame `frame` (0-based), scaled to pictures of `size` px.
pub fn frame_lens(clip: &Clip, frame: usize, size: (u32, u32)) -> Result<Lens, CameraError> {
    Ok(lens_from_clip(clip, frame + 1)?
        .lens
        .scaled_to(size.0, size.1))
}
