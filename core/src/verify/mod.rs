//! The telemetry checked against the pixels: frame pairs matched with the
//! sub-pixel matcher ([`crate::dic`]), each match's two points turned into rays
//! at their rows' exposure-midpoint times, and the gyro's rotation between
//! those times fitted to them: the time offset with its σ, and the IMU axis
//! mapping ranked over all 48 with the margin between the best and the next,
//! the readout time and direction, the gyro's scale, the OIS and IBIS records'
//! sign, scale and lag, and the lens data's lag in frames.

pub mod bias;
pub mod clock;
pub mod findings;
pub mod focal;
pub mod gains;
pub mod inputs;
pub mod lens_lag;
pub mod mapping;
pub mod model;
pub mod observe;
pub mod offset;
pub mod pipeline;
pub mod rates;
pub mod readout;
pub mod sync_points;
pub mod windows;
pub mod words;
