//! The fix written back: a copy of a clip whose video bytes are identical
//! and whose telemetry is corrected — the gyro restamped by its clock model,
//! header fields set, values scaled, stabilizer records read through their
//! gains — from what a user gives or a verification measured
//! ([`corrections::Corrections::from_report`]).

pub mod apply;
pub mod corrections;

use crate::clip::Clip;
use crate::container::{InjectOptions, InjectReport, WriteError, inject_with};
use crate::source::ByteSource;

/// Why a clip cannot be corrected.
#[derive(Debug, thiserror::Error)]
pub enum FixError {
    /// A correction is out of range or names nothing the format knows.
    #[error("{0}")]
    Invalid(String),
    /// The clip's telemetry cannot be written back whole.
    #[error("{0}")]
    Unfixable(String),
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Writes `source` (the file `clip` was opened from, `clip` already
/// corrected by [`apply::apply`]) to `out` with its telemetry track replaced
/// by `clip`'s messages: every other byte keeps its offset.
pub fn write_fixed(
    source: &dyn ByteSource,
    clip: &Clip,
    out: &mut dyn std::io::Write,
) -> Result<InjectReport, FixError> {
    if let Some(e) = clip.decode_errors.first() {
        return Err(FixError::Unfixable(format!(
            "{} telemetry sample(s) cannot be decoded (the first: sample {} at byte {}: {}); `gyrolens recover` the clip first",
            clip.decode_errors.len(),
            e.index + 1,
            e.offset,
            e.message
        )));
    }
    if clip.recovery.is_some() {
        return Err(FixError::Unfixable(
            "the telemetry was recovered by scanning, not read through its index; `gyrolens recover` the clip first".into(),
        ));
    }
    let messages: Vec<_> = clip.messages().cloned().collect();
    Ok(inject_with(
        source,
        &messages,
        InjectOptions {
            force: false,
            replace: true,
        },
        out,
    )?)
}
