//! The optical check's work, run off the UI thread: every frame (on a long
//! clip, the sampled windows' frames) decoded,
//! turned grey and matched with the next (`core::verify`), with its progress;
//! and the one picture the view draws the matches on.

use std::sync::Arc;

use gyrolens_core::check::Finding;
use gyrolens_core::clip::Clip;
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::media::frames::DecoderPreference;
use gyrolens_core::verify::findings::findings;
use gyrolens_core::verify::pipeline::{
    VerifyReport, VerifySettings, default_sampled_windows, verify_clip,
};
use gyrolens_core::verify::rates::{PairRate, gyro_rates, pixel_rates};

use crate::gui::state::document::Source;
use crate::gui::state::frames::{SharedFrames, decode_frame};

/// How much of the clip a check matches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Depth {
    /// Every frame pair (a long clip in `gyrolens verify`'s sampled windows).
    Full,
    /// [`QUICK_WINDOWS`] windows of [`QUICK_WINDOW_FRAMES`] frames, placed
    /// where the motion fixes the offset best.
    Quick,
}

/// Windows a quick check samples.
pub const QUICK_WINDOWS: usize = 6;
/// Frames per window of a quick check.
pub const QUICK_WINDOW_FRAMES: usize = 15;

impl Depth {
    /// The verification's settings for a clip of `pairs` frame pairs.
    pub fn settings(self, pairs: usize) -> VerifySettings {
        let quick = self == Depth::Quick && pairs > QUICK_WINDOWS * QUICK_WINDOW_FRAMES;
        if quick {
            VerifySettings {
                sampled_windows: Some(QUICK_WINDOWS),
                window_frames: QUICK_WINDOW_FRAMES,
                ..VerifySettings::default()
            }
        } else {
            VerifySettings {
                sampled_windows: default_sampled_windows(pairs),
                ..VerifySettings::default()
            }
        }
    }

    /// How many frame pairs the check matches on a clip of `pairs`.
    pub fn pairs(self, pairs: usize) -> usize {
        let settings = self.settings(pairs);
        match settings.sampled_windows {
            Some(windows) => (windows * settings.window_frames).min(pairs),
            None => pairs,
        }
    }
}

/// What a verification depends on: a new key means a new run.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifyKey {
    /// The clip.
    pub source: Source,
    /// The decoder preference.
    pub decoder: DecoderPreference,
    /// How much of it is matched.
    pub depth: Depth,
}

/// A finished verification and what the view draws from it.
pub struct Verified {
    /// What it was run for.
    pub key: VerifyKey,
    /// The report.
    pub report: VerifyReport,
    /// The rate each frame pair measures.
    pub pixel_rates: Vec<PairRate>,
    /// The gyro's rates under the fitted mapping, moved by the fitted offset (µs, deg/s).
    pub gyro_rates: Vec<(f64, [f64; 3])>,
    /// The report in words (as `gyrolens verify` prints it).
    pub lines: Vec<String>,
    /// Its findings (as `gyrolens check --optical` lists them).
    pub findings: Vec<Finding>,
}

/// Verifies `clip` for `key` (run as a task), reporting frame pairs matched;
/// stops with an error at the next frame once `cancelled` says so.
pub fn run(
    key: VerifyKey,
    clip: &Clip,
    frames: &SharedFrames,
    progress: &mut dyn FnMut(usize, usize),
    cancelled: &dyn Fn() -> bool,
) -> Result<Verified, String> {
    let mut frame = |n: usize| {
        if cancelled() {
            return Err("cancelled".to_owned());
        }
        decode_frame(&key.source, clip, frames, n, key.decoder)
            .map(|f| GrayImage::from_rgba(&f.image))
            .map_err(|e| e.to_string())
    };
    // A long clip is checked over sampled windows, as `gyrolens verify` does.
    let settings = key.depth.settings(clip.frames.len().saturating_sub(1));
    let report = verify_clip(clip, &mut frame, &settings, progress).map_err(|e| e.to_string())?;
    let offset_us = report.offset.as_ref().map_or(0.0, |o| o.offset_ms * 1e3);
    let evidence = &report.evidence;
    Ok(Verified {
        pixel_rates: pixel_rates(&evidence.observations, &evidence.lenses),
        gyro_rates: gyro_rates(&evidence.raw_gyro, report.fitted_mapping, offset_us),
        lines: gyrolens_core::verify::words::describe(&clip.file_name, &report),
        findings: findings(&report),
        report,
        key,
    })
}

/// What the picture drawn on depends on: the clip, the decoder, the frame.
pub type PictureKey = (Source, DecoderPreference, usize);

/// Decodes the frame `key` names for the view to draw the matches on (run as a task).
pub fn picture(
    key: &PictureKey,
    clip: &Clip,
    frames: &SharedFrames,
) -> Result<Arc<RgbaImage>, String> {
    let (source, decoder, frame) = key;
    decode_frame(source, clip, frames, *frame, *decoder)
        .map(|f| Arc::new(f.image))
        .map_err(|e| e.to_string())
}
