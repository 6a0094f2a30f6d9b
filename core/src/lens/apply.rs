//! A lens profile put on a clip: every frame's lens data becomes the
//! profile's lens, scaled to the clip's frames as Gyroflow scales a profile,
//! and a readout time the clip does not declare is taken from the profile.
//! How `--lens PROFILE` (and the best match of a library) reaches every
//! tool that reads a clip's lens: verify, stabilize, the app.

use super::source::LoadedLens;
use crate::clip::Clip;

/// Puts `lens` on every frame of `clip`; what changed, in words.
pub fn apply_profile(clip: &mut Clip, lens: &LoadedLens) -> Vec<String> {
    let size = clip
        .header()
        .and_then(|h| h.clip.as_ref())
        .map(|c| (c.frame_width, c.frame_height))
        .filter(|&(w, h)| w > 0 && h > 0)
        .or_else(|| clip.video.as_ref().map(|v| (v.width, v.height)))
        .unwrap_or((lens.lens.width, lens.lens.height));
    let scaled = lens.lens.scaled_to(size.0, size.1);
    let data = scaled.to_lens_data();
    let readout_us = lens
        .facts
        .frame_readout_time_ms
        .filter(|ms| ms.is_finite() && *ms > 0.0)
        .map(|ms| ms * 1e3);
    let declares_readout = (0..clip.frames.len())
        .filter_map(|n| clip.frame(n))
        .any(|f| f.end_timestamp_us > f.start_timestamp_us);
    let mut changes = vec![format!(
        "lens: {} ({}), scaled from {}×{} to {}×{}",
        lens.origin,
        scaled.model.projection().name(),
        lens.lens.width,
        lens.lens.height,
        size.0,
        size.1
    )];
    let readout = readout_us.filter(|_| !declares_readout);
    if let Some(r) = readout {
        changes.push(format!(
            "readout time: {r:.0} µs from the profile (the clip declares none)"
        ));
    }
    for sample in &mut clip.samples {
        if let Some(header) = sample.message.header.as_mut() {
            if let Some(camera) = header.camera.as_mut()
                && !lens.facts.lens_model.is_empty()
            {
                camera.lens_model.clone_from(&lens.facts.lens_model);
            }
            if let (Some(c), Some(r)) = (header.clip.as_mut(), readout) {
                c.frame_readout_time_us = r;
            }
        }
        if let Some(frame) = sample.message.frame.as_mut() {
            frame.lens = vec![data.clone()];
            if let Some(r) = readout {
                frame.end_timestamp_us = frame.start_timestamp_us + r;
            }
        }
    }
    clip.refresh_streams();
    changes
}
