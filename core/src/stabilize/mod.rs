//! Stabilization: each recorded frame seen from a virtual camera that is
//! locked or smoothly follows the real one, every line turned by the camera's
//! orientation at the time it was exposed (the spec's row timing, readout
//! direction respected), the OIS and IBIS shifts taken back out, and the lens
//! undistorted. If the telemetry is right, a still scene stays still; a late
//! gyro, a flipped axis or a wrong readout shows as motion that is left over,
//! which [`residual`] measures with image matches.

pub mod estimates;
pub mod frame;
pub mod plan;
pub mod residual;
pub mod run;
pub mod smooth;
