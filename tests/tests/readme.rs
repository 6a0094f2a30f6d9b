//! The README's examples are run as written and print what the README says,
//! so they cannot drift: every ```text block's `$ ` lines are run by `sh` in
//! a scratch folder that sees the repository's `assets/` (the examples run
//! from the repository root), with `gyrolens` on PATH, standard error merged
//! into standard output. In the expected text a line `…` stands for any
//! number of lines and a `…` inside a line for any text (timings, paths).
//! The broken files the examples read are shipped in `assets/examples/`, and
//! a test checks that they are what their builders make.

use std::process::Command;

use gyrolens_tests::bin::{gyrolens_path, workspace_root};
use gyrolens_tests::examples;

#[test]
fn the_shipped_examples_are_what_their_builders_make() {
    let dir = workspace_root().join("assets/examples");
    for (name, build) in examples::all() {
        let path = dir.join(name);
        let expected = build();
        if std::env::var_os("UPDATE_EXAMPLES").is_some() {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&path, &expected).unwrap();
        }
        let shipped = std::fs::read(&path).unwrap_or_default();
        assert!(
            shipped == expected,
            "assets/examples/{name} is stale: run this test with UPDATE_EXAMPLES=1"
        );
    }
}

/// One example: the command line and the output the README shows.
struct Example {
    line: usize,
    command: String,
    expected: Vec<String>,
}

/// The examples of every ```text block that has `$ ` lines.
fn examples_of(readme: &str) -> Vec<Example> {
    let mut out: Vec<Example> = Vec::new();
    let mut in_block = false;
    let mut continued = false;
    for (i, line) in readme.lines().enumerate() {
        if line.starts_with("```") {
            in_block = line == "```text";
            continue;
        }
        if !in_block {
            continue;
        }
        if continued {
            let last = out.last_mut().expect("a command continues");
            last.command.push(' ');
            last.command.push_str(line.trim().trim_end_matches('\\'));
            continued = line.ends_with('\\');
        } else if let Some(command) = line.strip_prefix("$ ") {
            out.push(Example {
                line: i + 1,
                command: command.trim_end_matches('\\').to_owned(),
                expected: Vec::new(),
            });
            continued = line.ends_with('\\');
        } else if let Some(last) = out.last_mut() {
            last.expected.push(line.to_owned());
        }
    }
    for e in &mut out {
        while e.expected.last().is_some_and(|l| l.trim().is_empty()) {
            e.expected.pop();
        }
    }
    out
}

/// Whether `actual` matches the `pattern` line (`…` stands for any text).
fn line_matches(pattern: &str, actual: &str) -> bool {
    let parts: Vec<&str> = pattern.split('…').collect();
    if parts.len() == 1 {
        return pattern == actual;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !actual.starts_with(first) || !actual[first.len()..].ends_with(last) {
        return false;
    }
    let mut rest = &actual[first.len()..actual.len() - last.len()];
    for part in &parts[1..parts.len() - 1] {
        match rest.find(part) {
            Some(at) => rest = &rest[at + part.len()..],
            None => return false,
        }
    }
    true
}

/// Whether `actual` matches the `expected` lines (a line `…` skips any lines).
fn lines_match(expected: &[String], actual: &[&str]) -> bool {
    match expected.split_first() {
        None => actual.is_empty(),
        Some((first, rest)) if first == "…" => {
            (0..=actual.len()).any(|skip| lines_match(rest, &actual[skip..]))
        }
        Some((first, rest)) => actual
            .split_first()
            .is_some_and(|(a, more)| line_matches(first, a) && lines_match(rest, more)),
    }
}

#[test]
fn every_readme_example_prints_what_the_readme_says() {
    let root = workspace_root();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let examples = examples_of(&readme);
    assert!(examples.len() >= 15, "{} examples found", examples.len());
    let scratch = std::env::temp_dir().join(format!("gyrolens-readme-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).unwrap();
    std::os::unix::fs::symlink(root.join("assets"), scratch.join("assets")).unwrap();
    let bin = gyrolens_path()
        .parent()
        .expect("the binary's folder")
        .to_path_buf();
    let path = std::env::join_paths(std::iter::once(bin).chain(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    )))
    .unwrap();
    let mut failures = Vec::new();
    for e in &examples {
        let run = Command::new("sh")
            .arg("-c")
            .arg(format!("exec 2>&1; {}", e.command))
            .current_dir(&scratch)
            .env("PATH", &path)
            .output()
            .expect("sh runs");
        let text = String::from_utf8_lossy(&run.stdout).into_owned();
        let actual: Vec<&str> = text.lines().collect();
        if !lines_match(&e.expected, &actual) {
            failures.push(format!(
                "README.md:{}: $ {}\n--- the README says:\n{}\n--- it printed:\n{}",
                e.line,
                e.command,
                e.expected.join("\n"),
                text.trim_end()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn the_matcher_takes_ellipses_for_lines_and_text() {
    let e = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    assert!(lines_match(&e(&["a", "…", "d"]), &["a", "b", "c", "d"]));
    assert!(lines_match(&e(&["a", "…"]), &["a"]));
    assert!(!lines_match(&e(&["a", "d"]), &["a", "b", "d"]));
    assert!(line_matches(
        "in … ms (… matches/s)",
        "in 6.0 ms (4698 matches/s)"
    ));
    assert!(!line_matches("in … ms", "in 6.0 s"));
    assert!(line_matches("abc…", "abcdef"));
}
