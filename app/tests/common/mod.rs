//! What the CLI tests share: the binary under test (cargo builds it for
//! them and says where, `CARGO_BIN_EXE_gyrolens`) and a runner with a time
//! limit. Each test file uses a part of it.
#![allow(dead_code, unused_imports)]

use std::path::Path;
use std::time::Duration;

pub use gyrolens_testkit::run::{Run, demo_clip, real_clip, workspace_root};

/// The `gyrolens` binary under test.
pub fn gyrolens() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_gyrolens"))
}

/// Runs `gyrolens args…`, killing it if it runs past `limit` (a hang is a failure).
pub fn run_with_limit(args: &[&str], limit: Duration) -> Run {
    gyrolens_testkit::run::run_with_limit(gyrolens(), args, limit)
}

/// Runs `gyrolens args…` with a generous limit.
pub fn run(args: &[&str]) -> Run {
    run_with_limit(args, Duration::from_secs(60))
}
