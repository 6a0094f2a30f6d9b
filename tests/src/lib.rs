//! Helpers for the end-to-end tests: hand-built MP4 files (byte by byte, so the
//! tests do not depend on the writer they test) and a runner for the real binary.

pub mod bin;
pub mod examples;
pub mod mp4;
