//! Hand-built malformed files: each gives a clear error naming the box or
//! sample, promptly, from both `info` and `boxes`, and nothing hangs or crashes.

mod common;

use common::{Run, run_with_limit};
use std::time::Duration;

use gyrolens_testkit::mp4::Layout;

use gyrolens_testkit::examples::{find, samples, telemetry_file};

fn write(name: &str, bytes: &[u8]) -> String {
    let dir = std::env::temp_dir().join(format!("gyrolens-malformed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path.display().to_string()
}

/// Runs `info` and `boxes`; both must finish within a few seconds and not crash.
fn check(name: &str, bytes: &[u8]) -> (Run, Run) {
    let path = write(name, bytes);
    let limit = Duration::from_secs(20);
    let info = run_with_limit(&["info", &path], limit);
    let boxes = run_with_limit(&["boxes", &path], limit);
    assert!(
        matches!(info.code, Some(0 | 1)),
        "{name}: info exit {:?}: {}",
        info.code,
        info.stderr
    );
    // `boxes` prints the tree whatever it holds, then exits 1 naming the first
    // malformed box (or what the file is, when it is no movie).
    assert!(
        boxes.code == Some(0) && boxes.stderr.is_empty()
            || boxes.code == Some(1) && boxes.stderr.starts_with("gyrolens: "),
        "{name}: boxes exit {:?}: {}",
        boxes.code,
        boxes.stderr
    );
    assert!(
        !boxes.stdout.is_empty() || bytes.is_empty(),
        "{name}: no tree"
    );
    assert!(!info.stderr.contains("panicked") && !boxes.stderr.contains("panicked"));
    (info, boxes)
}

/// A file whose index is broken still opens, by recovery: `info` succeeds
/// and its summary says why the index could not be used. Gives that text as
/// the run's `stderr`, where the error used to be.
fn recovered(info: Run) -> Run {
    assert_eq!(info.code, Some(0), "{}", info.stderr);
    let line = info
        .stdout
        .lines()
        .find(|l| l.starts_with("Recovered   recovered by scanning the data"))
        .unwrap_or_else(|| panic!("no Recovered line: {}", info.stdout))
        .to_owned();
    Run {
        stderr: line,
        ..info
    }
}

#[test]
fn size_zero_child_inside_moov() {
    let file = gyrolens_testkit::examples::size0();
    let (info, boxes) = check("size0.mp4", &file);
    let info = recovered(info);
    assert!(
        info.stderr.contains("moov/udta at offset"),
        "{}",
        info.stderr
    );
    assert!(info.stderr.contains("size 0"), "{}", info.stderr);
    assert!(
        boxes.stdout.contains("[udta]") && boxes.stdout.contains("!! error: size 0"),
        "{}",
        boxes.stdout
    );
}

#[test]
fn samples_per_chunk_zero() {
    let mut file = telemetry_file(&Layout::default());
    let stsc = find(&file, b"stsc", 0);
    // header 8, version/flags 4, entry count 4, first_chunk 4 → samples_per_chunk
    file[stsc + 20..stsc + 24].copy_from_slice(&0u32.to_be_bytes());
    let (info, _) = check("spc0.mp4", &file);
    let info = recovered(info);
    assert!(
        info.stderr.contains("moov/trak[1]/mdia/minf/stbl"),
        "{}",
        info.stderr
    );
    assert!(
        info.stderr.contains("inconsistent sample table"),
        "{}",
        info.stderr
    );
}

#[test]
fn stsz_entry_claiming_4_gib() {
    let file = gyrolens_testkit::examples::stsz4g();
    let (info, _) = check("stsz4g.mp4", &file);
    assert_eq!(info.code, Some(0), "{}", info.stderr);
    assert!(
        info.stdout.contains("Decode      2 of 4 samples failed:"),
        "{}",
        info.stdout
    );
    assert!(
        info.stdout.contains("sample 2 at offset"),
        "{}",
        info.stdout
    );
    assert!(
        info.stdout.contains("(4294967295 bytes)"),
        "{}",
        info.stdout
    );
}

#[test]
fn truncated_moov() {
    let file = telemetry_file(&Layout::default());
    let cut = &file[..file.len() - 120];
    let (info, boxes) = check("moovcut.mp4", cut);
    let info = recovered(info);
    assert!(info.stderr.contains("moov at offset"), "{}", info.stderr);
    assert!(info.stderr.contains("truncated?"), "{}", info.stderr);
    assert!(
        boxes.stdout.contains("!! error: box claims"),
        "{}",
        boxes.stdout
    );
}

#[test]
fn truncated_mdat() {
    let file = telemetry_file(&Layout {
        moov_first: true,
        ..Layout::default()
    });
    let last = samples(4).last().unwrap().len();
    let cut = &file[..file.len() - last / 2];
    let (info, _) = check("mdatcut.mp4", cut);
    assert_eq!(info.code, Some(0), "{}", info.stderr);
    assert!(info.stdout.contains("mdat[1] at offset"), "{}", info.stdout);
    assert!(
        info.stdout.contains("sample 3 at offset"),
        "{}",
        info.stdout
    );
    assert!(
        info.stdout.contains("extends past the end of the file"),
        "{}",
        info.stdout
    );
}

#[test]
fn box_larger_than_its_parent() {
    let mut file = telemetry_file(&Layout::default());
    let stsd = find(&file, b"stsd", 0);
    file[stsd..stsd + 4].copy_from_slice(&0x7FFF_FFFFu32.to_be_bytes());
    let (info, boxes) = check("overrun.mp4", &file);
    let info = recovered(info);
    assert!(
        info.stderr
            .contains("moov/trak[1]/mdia/minf/stbl/stsd at offset"),
        "{}",
        info.stderr
    );
    assert!(
        info.stderr.contains("but its parent has only"),
        "{}",
        info.stderr
    );
    assert!(
        boxes.stdout.contains("!! bytes: 7f ff ff ff 73 74 73 64"),
        "{}",
        boxes.stdout
    );
}

#[test]
fn sample_pointing_past_end_of_file() {
    let mut file = telemetry_file(&Layout::default());
    let stco = find(&file, b"stco", 0);
    file[stco + 16..stco + 20].copy_from_slice(&0xFFFF_FF00u32.to_be_bytes());
    let (info, _) = check("pasteof.mp4", &file);
    let info = recovered(info);
    assert!(
        info.stderr.contains("none could be decoded"),
        "{}",
        info.stderr
    );
    assert!(
        info.stderr.contains("sample 0 at offset 4294967040"),
        "{}",
        info.stderr
    );
}

#[test]
fn garbage_after_the_last_box() {
    let mut file = telemetry_file(&Layout::default());
    file.extend_from_slice(&[0xde, 0xad, 0xbe]);
    let (info, boxes) = check("trailing.mp4", &file);
    assert_eq!(info.code, Some(0), "{}", info.stderr);
    assert!(
        info.stdout
            .contains("3 trailing bytes, too few for a box header"),
        "{}",
        info.stdout
    );
    assert!(boxes.stdout.contains("!! error: 3 trailing bytes"));
}
