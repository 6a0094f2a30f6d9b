//! The camera, as every tool that compares telemetry with pixels sees it
//! (verify, stabilize, calibrate): the body frame and the IMU axis mappings
//! ([`axes`]), when each row of a frame is exposed ([`timing`], [`rows`]), the
//! orientation from the gyro or the quaternions ([`gyro`], [`orientation`]),
//! the gyro's own noise and its bias ([`noise`], [`bias`]),
//! and what OIS and IBIS did to the picture ([`stabilizers`]).

pub mod axes;
pub mod bias;
pub mod error;
pub mod gyro;
pub mod noise;
pub mod orientation;
pub mod rows;
pub mod stabilizers;
pub mod timing;
