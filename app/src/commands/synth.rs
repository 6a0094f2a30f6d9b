//! `gyrolens synth`: synthetic telemetry as JSONL.

use std::path::Path;

use gyrolens_core::export::jsonl::write_jsonl;
use gyrolens_core::synth::{SynthConfig, synthesize};

use super::{finish, output, written};
use crate::Failure;

/// Writes `frames` synthetic messages.
pub fn run(
    frames: usize,
    fps: f64,
    width: u32,
    height: u32,
    out_path: Option<&Path>,
) -> Result<(), Failure> {
    if !(fps > 0.0 && fps.is_finite()) {
        return Err(Failure::Usage(anyhow::anyhow!(
            "--fps must be a positive number, got {fps}"
        )));
    }
    let messages = synthesize(&SynthConfig {
        frames,
        fps,
        width,
        height,
        ..SynthConfig::default()
    });
    let mut out = output(out_path, &[])?;
    written(write_jsonl(&messages, &mut out))?;
    finish(out)
}
