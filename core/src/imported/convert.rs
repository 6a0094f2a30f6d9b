//! A camera's own telemetry written as a Gyroflow-protobuf track: the same
//! file with one `meta`/`gyrf` track added, its `Main` messages those the
//! import laid out (one per video frame), so that a camera maker moving to
//! the format can compare the legacy telemetry with the new, message for
//! message. The video's samples are not touched.

use crate::clip::Clip;
use crate::container::{InjectOptions, InjectReport, WriteError, inject_with};
use crate::source::ByteSource;

/// Why a file cannot be converted.
#[derive(Debug, thiserror::Error)]
pub enum ConvertError {
    /// The file already has a Gyroflow track, or no camera telemetry.
    #[error("{0}")]
    Nothing(String),
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Writes `source` (the file `clip` was opened from) to `out` with the
/// Gyroflow track built from its camera's telemetry.
pub fn convert(
    source: &dyn ByteSource,
    clip: &Clip,
    out: &mut dyn std::io::Write,
) -> Result<(InjectReport, String), ConvertError> {
    let Some(imported) = &clip.imported else {
        return Err(ConvertError::Nothing(if clip.samples.is_empty() {
            "the file has no telemetry gyrolens can read".into()
        } else {
            "the file already has a Gyroflow telemetry track: nothing to convert".into()
        }));
    };
    let messages: Vec<_> = clip.messages().cloned().collect();
    let report = inject_with(
        source,
        &messages,
        InjectOptions {
            force: false,
            replace: false,
        },
        out,
    )?;
    Ok((report, imported.format.clone()))
}
