//! Many files at once (a camera maker's nightly run): every clip under the
//! folders given, checked in parallel, each on its own worker so one huge file
//! holds up only its worker; only each file's report is kept, never its clip.
//! An unreadable file is one more report, and the run goes on.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use serde::Serialize;

use super::{Options, Report, Severity, check_read};
use crate::clip::Clip;

/// File extensions a folder walk picks up (case-insensitive).
const CLIP_EXTENSIONS: [&str; 4] = ["mp4", "mov", "m4v", "insv"];

/// The files named: each file as it is, each folder's clips (by extension),
/// recursively, in name order. A path that does not exist is kept, so its
/// check reports it. A walk takes regular files only (no FIFO, device or
/// socket), never follows a symbolic link (so a link cannot lead it out of
/// the tree or round a loop back into it), and skips hidden names (`.x`:
/// where gyrolens and other tools keep their work in progress).
pub fn collect_files(paths: &[PathBuf]) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for path in paths {
        if path.is_dir() {
            walk(path, &mut out);
        } else {
            out.push(path.clone());
        }
    }
    out
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        out.push(dir.to_path_buf());
        return;
    };
    let mut entries: Vec<(PathBuf, std::fs::FileType)> = entries
        .flatten()
        .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
        .filter_map(|e| Some((e.path(), e.file_type().ok()?)))
        .collect();
    entries.sort_by(|a, b| a.0.cmp(&b.0));
    for (path, kind) in entries {
        if kind.is_dir() {
            walk(&path, out);
        } else if kind.is_file()
            && path
                .extension()
                .is_some_and(|e| CLIP_EXTENSIONS.iter().any(|c| e.eq_ignore_ascii_case(c)))
        {
            out.push(path);
        }
    }
}

/// One file's outcome in a batch.
#[derive(Debug, Clone, Serialize)]
pub struct BatchEntry {
    /// The file.
    pub file: String,
    /// Findings per severity.
    pub errors: usize,
    /// Warnings.
    pub warnings: usize,
    /// Infos.
    pub infos: usize,
    /// The code of the first finding of the highest severity, if any.
    pub worst_code: Option<&'static str>,
    /// The whole report.
    pub report: Report,
}

impl BatchEntry {
    fn of(report: Report) -> Self {
        let worst_code = [Severity::Error, Severity::Warning, Severity::Info]
            .iter()
            .find_map(|s| report.findings.iter().find(|f| f.severity == *s))
            .map(|f| f.code);
        Self {
            file: report.file.clone(),
            errors: report.count(Severity::Error),
            warnings: report.count(Severity::Warning),
            infos: report.count(Severity::Info),
            worst_code,
            report,
        }
    }

    /// Whether it fails the run: errors, or with `strict` warnings too.
    pub fn failed(&self, strict: bool) -> bool {
        self.errors > 0 || (strict && self.warnings > 0)
    }
}

/// Checks one file: its report, or the report of why it could not be read.
pub fn check_file(path: &Path, options: &Options) -> Report {
    let name = path.display().to_string();
    let size = std::fs::metadata(path).map_or(0, |m| m.len());
    let read = Clip::open(path, &mut |_| {});
    check_read(&name, size, &read, options)
}

/// Checks `files` on `jobs` workers (at least one), in any order, calling
/// `done` as each finishes; gives the entries in the order of `files`.
pub fn check_many(
    files: &[PathBuf],
    options: &Options,
    jobs: usize,
    done: &(dyn Fn(&BatchEntry) + Sync),
) -> Vec<BatchEntry> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<BatchEntry>>> = Mutex::new(vec![None; files.len()]);
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, files.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(path) = files.get(i) else { break };
                    let entry = BatchEntry::of(check_file(path, options));
                    done(&entry);
                    if let Ok(mut results) = results.lock() {
                        results[i] = Some(entry);
                    }
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect()
}

/// The entries as JUnit XML: one test suite, one test case per file, failed
/// when it has errors (or warnings, with `strict`), its findings in the failure.
pub fn junit_xml(entries: &[BatchEntry], strict: bool) -> String {
    let failures = entries.iter().filter(|e| e.failed(strict)).count();
    let mut xml = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites name=\"gyrolens check\" tests=\"{}\" failures=\"{failures}\">\n  <testsuite name=\"gyrolens check\" tests=\"{}\" failures=\"{failures}\">\n",
        entries.len(),
        entries.len()
    );
    for entry in entries {
        xml += &format!(
            "    <testcase classname=\"gyrolens.check\" name=\"{}\">\n",
            escape(&entry.file)
        );
        if entry.failed(strict) {
            let details: Vec<String> = entry
                .report
                .findings
                .iter()
                .filter(|f| {
                    f.severity == Severity::Error || (strict && f.severity == Severity::Warning)
                })
                .map(|f| format!("{} {}: {}", f.severity, f.code, f.message))
                .collect();
            xml += &format!(
                "      <failure message=\"{} errors, {} warnings; first: {}\" type=\"{}\">{}</failure>\n",
                entry.errors,
                entry.warnings,
                escape(entry.worst_code.unwrap_or("-")),
                escape(entry.worst_code.unwrap_or("-")),
                escape(&details.join("\n"))
            );
        }
        xml += "    </testcase>\n";
    }
    xml + "  </testsuite>\n</testsuites>\n"
}

/// `text` with XML's five special characters escaped, and control characters
/// (which XML 1.0 cannot hold) as U+FFFD.
fn escape(text: &str) -> String {
    text.chars()
        .map(|c| match c {
            '&' => "&amp;".to_owned(),
            '<' => "&lt;".to_owned(),
            '>' => "&gt;".to_owned(),
            '"' => "&quot;".to_owned(),
            '\'' => "&apos;".to_owned(),
            '\n' | '\t' => c.to_string(),
            c if c.is_control() => '\u{fffd}'.to_string(),
            c => c.to_string(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_special_characters_are_escaped() {
        assert_eq!(
            escape("a<b>&\"c'\u{1}"),
            "a&lt;b&gt;&amp;&quot;c&apos;\u{fffd}"
        );
    }
}
