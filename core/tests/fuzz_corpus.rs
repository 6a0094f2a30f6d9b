//! The fuzz corpus and every crash file `cargo fuzz` found, replayed on stable
//! Rust through the targets' own entry points (`gyrolens_core::hostile`), with
//! the bundled example files as container inputs too, and cut at many points:
//! none may panic.

use std::path::Path;

use gyrolens_core::hostile;
use gyrolens_testkit::run::workspace_root;

/// A fuzz target's entry point.
type Target = fn(&[u8]);

/// Every file of `dir` (none when it is absent).
fn files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out: Vec<_> = std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

#[test]
fn the_corpus_and_every_crash_file_replay_without_a_panic() {
    let fuzz = workspace_root().join("fuzz");
    let targets: [(&str, Target); 7] = [
        ("container", hostile::container),
        ("camera", hostile::camera),
        ("sample", hostile::sample),
        ("profile", hostile::profile),
        ("jsonl", hostile::jsonl),
        ("picture", hostile::picture),
        ("calibration_view", hostile::calibration_view),
    ];
    let mut replayed = 0;
    for (name, target) in targets {
        let mut inputs = files(&fuzz.join("corpus").join(name));
        assert!(!inputs.is_empty(), "the {name} corpus is empty");
        inputs.extend(files(&fuzz.join("artifacts").join(name)));
        if name == "container" {
            inputs.extend(files(&workspace_root().join("assets/examples")));
        }
        for path in inputs {
            let bytes = std::fs::read(&path).unwrap();
            // Whole, and cut at 16 points (a prefix is what a lost write leaves).
            for k in 0..=16 {
                let cut = &bytes[..bytes.len() * k / 16];
                let outcome = std::panic::catch_unwind(|| target(cut));
                assert!(
                    outcome.is_ok(),
                    "{name} panicked on {} cut to {} bytes",
                    path.display(),
                    cut.len()
                );
            }
            replayed += 1;
        }
    }
    assert!(replayed >= 8, "{replayed} inputs");
}
