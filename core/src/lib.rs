//! gyrolens-core: read, check and write Gyroflow protobuf telemetry in MP4 files.
//!
//! Everything the `gyrolens` app does is a function here first: the container
//! reader and writer, the decoded [`clip::Clip`], exports and synthetic telemetry.

#![warn(missing_docs)]

pub mod check;
pub mod clip;
pub mod container;
pub mod export;
pub mod lens;
pub mod schema;
pub mod source;
pub mod streams;
pub mod summary;
pub mod synth;
pub mod timing;
