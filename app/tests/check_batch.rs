//! `gyrolens check DIR|FILES…`: every clip under a folder checked, an
//! unreadable one reported while the run goes on, a summary table, JSON and
//! JUnit XML, and the exit status of one file.

mod common;

use common::{demo_clip, run, workspace_root};
use std::path::PathBuf;

fn folder(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gyrolens-batch-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("night/2")).unwrap();
    std::fs::copy(demo_clip(), d.join("a-demo.mp4")).unwrap();
    std::fs::copy(
        workspace_root().join("assets/examples/firmware-bug.mp4"),
        d.join("night/2/firmware.MP4"),
    )
    .unwrap();
    std::fs::write(d.join("night/notes.txt"), "not a clip, not picked up").unwrap();
    std::fs::write(d.join("night/renamed.mov"), "a text file named .mov").unwrap();
    d
}

#[test]
fn a_folder_is_checked_file_by_file_with_a_summary() {
    let dir = folder("table");
    let r = run(&["check", dir.to_str().unwrap(), "--jobs", "2"]);
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    let lines: Vec<&str> = r.stdout.lines().collect();
    assert!(lines[0].starts_with("file") && lines[0].ends_with("errors  warnings  worst"));
    assert!(
        lines[1].contains("a-demo.mp4") && lines[1].ends_with("0         0  -"),
        "{}",
        r.stdout
    );
    assert!(lines[2].contains("night/2/firmware.MP4"), "{}", r.stdout);
    assert!(
        lines[3].contains("night/renamed.mov") && lines[3].ends_with("NOT_A_MOVIE"),
        "{}",
        r.stdout
    );
    assert_eq!(lines.len(), 6, "{}", r.stdout);
    assert_eq!(lines[5], "3 files: 2 failed, 1 passed");
    // The demo alone passes, so a folder of passing clips exits 0.
    let clean = run(&[
        "check",
        dir.join("a-demo.mp4").to_str().unwrap(),
        "--format",
        "junit",
    ]);
    assert_eq!(clean.code, Some(0), "{}", clean.stdout);
    assert!(
        clean.stdout.contains("tests=\"1\" failures=\"0\""),
        "{}",
        clean.stdout
    );
}

#[test]
fn junit_and_json_carry_every_file() {
    let dir = folder("formats");
    let junit = run(&["check", dir.to_str().unwrap(), "--format", "junit"]);
    assert_eq!(junit.code, Some(1));
    let x = &junit.stdout;
    assert!(x.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"gyrolens check\" tests=\"3\" failures=\"2\">"), "{x}");
    assert_eq!(x.matches("<testcase ").count(), 3);
    assert_eq!(x.matches("<failure ").count(), 2);
    assert!(
        x.contains("type=\"NOT_A_MOVIE\">error NOT_A_MOVIE: "),
        "{x}"
    );
    let json = run(&[
        "check",
        dir.to_str().unwrap(),
        "--format",
        "json",
        "--jobs",
        "1",
    ]);
    let v: serde_json::Value = serde_json::from_str(&json.stdout).unwrap();
    assert_eq!(v["files"], 3);
    assert_eq!(v["failed"], 2);
    assert_eq!(v["reports"].as_array().unwrap().len(), 3);
    assert_eq!(v["summary"][2]["worst_code"], "NOT_A_MOVIE");
    let none = run(&[
        "check",
        dir.join("night/2").to_str().unwrap(),
        "--jobs",
        "0",
    ]);
    assert_eq!(none.code, Some(2), "{}", none.stderr);
}

#[test]
fn a_walk_takes_regular_files_only_and_follows_no_link() {
    use std::os::unix::fs::symlink;
    let dir = folder("special");
    let outside = folder("outside");
    // A loop back into the tree, a link out of it, a link to a clip inside,
    // a hidden work-in-progress file and a FIFO named like a clip.
    symlink(".", dir.join("loop")).unwrap();
    symlink(&outside, dir.join("out")).unwrap();
    symlink(dir.join("a-demo.mp4"), dir.join("again.mp4")).unwrap();
    std::fs::copy(demo_clip(), dir.join(".a-demo.mp4.x7Qz.part")).unwrap();
    let fifo = dir.join("pipe.mp4");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    let has_fifo = made.is_ok_and(|s| s.success());
    let r = common::run_with_limit(
        &["check", dir.to_str().unwrap()],
        std::time::Duration::from_secs(60),
    );
    assert_ne!(r.code, None, "the walk hung: {}", r.stderr);
    let last = r.stdout.lines().last().unwrap_or_default();
    assert_eq!(last, "3 files: 2 failed, 1 passed", "{}", r.stdout);
    assert!(
        !r.stdout.contains("loop") && !r.stdout.contains("again"),
        "{}",
        r.stdout
    );
    if !has_fifo {
        eprintln!("no mkfifo here: the FIFO case is not tried");
        return;
    }
    // Named on its own, a FIFO is refused at once, not waited on.
    for command in ["check", "info"] {
        let r = common::run_with_limit(
            &[command, fifo.to_str().unwrap()],
            std::time::Duration::from_secs(20),
        );
        assert_ne!(r.code, None, "{command} blocked on a FIFO");
        assert_ne!(r.code, Some(0), "{command}: {}", r.stdout);
        assert!(
            format!("{}{}", r.stdout, r.stderr).contains("FIFO"),
            "{command}: {}{}",
            r.stdout,
            r.stderr
        );
    }
}
