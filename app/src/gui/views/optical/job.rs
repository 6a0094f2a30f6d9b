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

/// What a verification depends on: a new key means a new run.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifyKey {
    /// The clip.
    pub source: Source,
    /// The decoder preference.
    pub decoder: DecoderPreference,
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

/// Verifies `clip` for `key` (run as a task), reporting frame pairs matched.
pub fn run(
    key: VerifyKey,
    clip: &Clip,
    frames: &SharedFrames,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Verified, String> {
    let mut frame = |n: usize| {
        decode_frame(&key.source, clip, frames, n, key.decoder)
            .map(|f| GrayImage::from_rgba(&f.image))
            .map_err(|e| e.to_string())
    };
    // A long clip is checked over sampled windows, as `gyrolens verify` does.
    let settings = VerifySettings {
        sampled_windows: default_sampled_windows(clip.frames.len().saturating_sub(1)),
        ..VerifySettings::default()
    };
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

/// Decodes frame `frame` of `clip` for the view to draw the matches on (run as a task).
pub fn picture(
    key: &VerifyKey,
    clip: &Clip,
    frames: &SharedFrames,
    frame: usize,
) -> Result<Arc<RgbaImage>, String> {
    decode_frame(&key.source, clip, frames, frame, key.decoder)
        .map(|f| Arc::new(f.image))
        .map_err(|e| e.to_string())
}
