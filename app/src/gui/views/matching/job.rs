//! A field of matches, measured off the UI thread: both frames decoded,
//! turned grey and matched on a grid.

use std::sync::Arc;

use gyrolens_core::clip::Clip;
use gyrolens_core::dic::field::{FieldPoint, FieldSummary, grid_points, match_field};
use gyrolens_core::dic::matcher::{Prepared, Settings};
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::media::frames::DecoderPreference;

use crate::gui::state::document::Source;
use crate::gui::state::frames::{SharedFrames, decode_frame};

/// Everything a field depends on: a new key means a new field.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldKey {
    /// The clip.
    pub source: Source,
    /// Frame A, 0-based; B is the next one.
    pub frame: usize,
    /// The decoder preference.
    pub decoder: DecoderPreference,
    /// Grid spacing, px.
    pub grid: usize,
    /// The matcher's settings.
    pub settings: Settings,
}

/// A measured field.
pub struct Measured {
    /// What it was measured for.
    pub key: FieldKey,
    /// Frame B, on which the field is drawn.
    pub b: Arc<RgbaImage>,
    /// Every grid point and its match or rejection.
    pub field: Vec<FieldPoint>,
    /// Its summary.
    pub summary: FieldSummary,
    /// Time the matching took (not the decoding), s.
    pub seconds: f64,
    /// How the frames were decoded.
    pub origin: String,
}

/// Measures the field of `key` in `clip` (run as a task).
pub fn measure(key: FieldKey, clip: &Clip, frames: &SharedFrames) -> Result<Measured, String> {
    let count = clip.frames.len();
    if key.frame + 1 >= count {
        return Err(format!(
            "frame {} is the last of {count}: select an earlier one to match it with the next",
            key.frame + 1
        ));
    }
    let decode = |n: usize| {
        decode_frame(&key.source, clip, frames, n, key.decoder)
            .map_err(|e| format!("frame {}: {e}", n + 1))
    };
    let a = decode(key.frame)?;
    let b = decode(key.frame + 1)?;
    let (pa, pb) = (
        Prepared::new(GrayImage::from_rgba(&a.image)),
        Prepared::new(GrayImage::from_rgba(&b.image)),
    );
    let points = grid_points(pb.image.width, pb.image.height, key.grid, &key.settings);
    let start = std::time::Instant::now();
    let field = match_field(&pa, &pb, &points, |_| [0, 0], &key.settings);
    let seconds = start.elapsed().as_secs_f64();
    Ok(Measured {
        summary: FieldSummary::of(&field),
        origin: b.origin,
        b: Arc::new(b.image),
        field,
        seconds,
        key,
    })
}
