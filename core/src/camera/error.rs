//! Why the camera's model of a clip cannot be made: what the timing, the
//! orientation and the lens of its frames need and the clip lacks.

use crate::lens::source::LensSourceError;

/// What the clip lacks.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    /// No header, so no frame size or readout direction.
    #[error("the clip has no header (frame size and readout direction unknown)")]
    NoHeader,
    /// No frame with this number.
    #[error("there is no frame {0}")]
    NoFrame(usize),
    /// No usable gyro samples.
    #[error("the clip has fewer than two usable gyro samples")]
    NoGyro,
    /// The lens data is unusable.
    #[error("lens: {0}")]
    Lens(#[from] LensSourceError),
}
