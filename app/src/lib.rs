//! `gyrolens`: a workbench for Gyroflow protobuf telemetry in MP4 files — the
//! command-line tools and the desktop app over `gyrolens-core`.

// `!(x > 0.0)` is how this crate says "not positive, or NaN".
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cli;
pub mod commands;
pub mod gpu;
pub mod gui;
pub mod progress;
pub mod theme;

pub use cli::{CheckFormat, ExportFormat, Failure, StreamName};
