//! gyrolens-core: read, check and write Gyroflow protobuf telemetry in MP4 files.
//!
//! Everything the `gyrolens` app does is a function here first: the container
//! reader and writer, the decoded [`clip::Clip`], exports and synthetic telemetry.

#![warn(missing_docs)]
// `!(x > 0.0)` is how this crate says "not positive, or NaN": bad input is normal input.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod calibrate;
pub mod camera;
pub mod check;
pub mod clip;
pub mod container;
pub mod derived;
pub mod dic;
pub mod export;
pub mod fix;
pub mod hostile;
pub mod images;
pub mod imported;
pub mod lens;
pub mod media;
pub mod partial;
pub mod profile;
pub mod rebuild;
pub mod render;
pub mod schema;
pub mod solve;
pub mod source;
pub mod stabilize;
pub mod streams;
pub mod summary;
pub mod synth;
pub mod timeline;
pub mod verify;
