//! Runs the real `gyrolens` binary (the integration tests pass its path,
//! `CARGO_BIN_EXE_gyrolens`), killing it past a time limit; and the
//! workspace's paths the tests read.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The workspace root.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("testkit/ has a parent")
        .to_path_buf()
}

/// The shared real recordings (`../shared/corpus/real/`), when present.
pub fn real_clip(name: &str) -> Option<PathBuf> {
    let path = workspace_root().join("../shared/corpus/real").join(name);
    path.exists().then_some(path)
}

/// The bundled demo clip.
pub fn demo_clip() -> PathBuf {
    workspace_root().join("assets/demo.mp4")
}

/// What a run of the binary produced.
#[derive(Debug)]
pub struct Run {
    /// Exit code (None if killed by a signal).
    pub code: Option<i32>,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
    /// Wall time of the run.
    pub elapsed: Duration,
}

/// Runs `bin args…`, killing it if it runs past `limit` (a hang is a failure).
pub fn run_with_limit(bin: &Path, args: &[&str], limit: Duration) -> Run {
    let path = bin;
    let start = Instant::now();
    let mut child = Command::new(path)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("gyrolens starts");
    // Drain both pipes while waiting, or a chatty child blocks on a full pipe.
    let drain = |mut pipe: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = pipe.read_to_end(&mut bytes);
            bytes
        })
    };
    let stdout = drain(Box::new(child.stdout.take().expect("piped")));
    let stderr = drain(Box::new(child.stderr.take().expect("piped")));
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait works") {
            break status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("gyrolens {args:?} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stdout = stdout.join().expect("reader thread");
    let stderr = stderr.join().expect("reader thread");
    Run {
        code: status.code(),
        stdout: String::from_utf8_lossy(&stdout).into_owned(),
        stderr: String::from_utf8_lossy(&stderr).into_owned(),
        elapsed: start.elapsed(),
    }
}
