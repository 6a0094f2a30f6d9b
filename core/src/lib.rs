//! gyrolens-core: read, check and write Gyroflow protobuf telemetry in MP4 files.
//!
//! Everything the `gyrolens` app does is a function here first: the container
//! reader and writer, the decoded [`clip::Clip`], exports and synthetic telemetry.

pub mod container;
pub mod schema;
pub mod source;
pub mod clip;
pub mod streams;
pub mod timing;
pub mod synth;
