//! `gyrolens synth`: synthetic telemetry as JSONL.

use std::path::Path;

use gyrolens_core::export::jsonl::write_jsonl;
use gyrolens_core::synth::{SynthConfig, synthesized};

use super::{finish, output};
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
    let config = SynthConfig {
        frames,
        fps,
        width,
        height,
        ..SynthConfig::default()
    };
    let mut out = output(out_path, &[])?;
    // Each message is written as it is made: memory stays flat however
    // many frames are asked for.
    for message in synthesized(&config) {
        match write_jsonl([&message], &mut out) {
            // The reader went away (`| head`): nothing more is wanted.
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => return Ok(()),
            other => other?,
        }
    }
    finish(out)
}
