//! The conformance checker: data-driven rules over a decoded clip, producing a
//! report firmware engineers can act on (stable codes, severities, precise
//! locations, hints that cite the spec).

pub mod batch;
mod container;
mod context;
mod frames;
mod gps;
mod header;
mod imu;
mod lens;
mod measured;
mod orientation;
mod report;
pub mod rules;
mod stabilizer;

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use serde::Serialize;

use crate::clip::{Clip, ClipError};
pub use measured::Comparison;
pub use report::{render_text, report_json};
pub use rules::{RULES, Rule, rule_for};

/// How bad a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// Worth knowing.
    Info,
    /// Violates a SHOULD, or is very likely a bug.
    Warning,
    /// Violates a MUST/REQUIRED, or makes the data unusable.
    Error,
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Severity::Info => "info",
            Severity::Warning => "warning",
            Severity::Error => "error",
        })
    }
}

impl FromStr for Severity {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "info" => Ok(Severity::Info),
            "warning" | "warn" => Ok(Severity::Warning),
            "error" => Ok(Severity::Error),
            other => Err(format!(
                "unknown severity {other:?} (info, warning or error)"
            )),
        }
    }
}

/// Where a finding is. Every part is optional; the more the better.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Location {
    /// 1-based frame (telemetry sample with FrameMetadata) number.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<usize>,
    /// 0-based index of the sample within its stream (or the telemetry sample index).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample: Option<usize>,
    /// Proto path of the field, e.g. `frame.imu[3].sample_timestamp_us`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// Byte offset in the file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offset: Option<u64>,
    /// Camera-clock time, µs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_us: Option<f64>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut parts = Vec::new();
        if let Some(n) = self.frame {
            parts.push(format!("frame {n}"));
        }
        if let Some(s) = self.sample {
            parts.push(format!("sample {s}"));
        }
        if let Some(field) = &self.field {
            parts.push(field.clone());
        }
        if let Some(o) = self.offset {
            parts.push(format!("offset {o}"));
        }
        if let Some(t) = self.time_us {
            parts.push(format!("t={t:.0} µs"));
        }
        if parts.is_empty() {
            f.write_str("(file)")
        } else {
            f.write_str(&parts.join(", "))
        }
    }
}

/// One finding.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// Stable code.
    pub code: &'static str,
    /// Severity after any override.
    pub severity: Severity,
    /// One sentence with the measured and expected values.
    pub message: String,
    /// Where.
    pub location: Location,
    /// How to fix it, citing the spec.
    pub hint: String,
}

/// What the user asked of the checker.
#[derive(Debug, Clone)]
pub struct Options {
    /// Codes not to report.
    pub ignore: Vec<String>,
    /// Severity overrides per code.
    pub severity: BTreeMap<String, Severity>,
    /// At most this many findings per code are kept (the rest are counted).
    pub max_per_code: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            ignore: Vec::new(),
            severity: BTreeMap::new(),
            max_per_code: 50,
        }
    }
}

/// Collects findings, applying ignores, severity overrides and the per-code cap.
pub struct Sink<'a> {
    options: &'a Options,
    findings: Vec<Finding>,
    counts: BTreeMap<&'static str, usize>,
    truncated: bool,
}

impl<'a> Sink<'a> {
    /// An empty sink applying `options`.
    pub fn new(options: &'a Options) -> Self {
        Self {
            options,
            findings: Vec::new(),
            counts: BTreeMap::new(),
            truncated: false,
        }
    }

    /// The findings kept, in the order emitted.
    pub fn into_findings(self) -> Vec<Finding> {
        self.findings
    }

    /// Reports a finding of rule `code`.
    pub fn emit(&mut self, code: &'static str, message: String, location: Location) {
        let Some(rule) = rule_for(code) else {
            debug_assert!(false, "rule {code} is not in the table");
            return;
        };
        if self.options.ignore.iter().any(|c| c == code) {
            return;
        }
        let count = self.counts.entry(code).or_insert(0);
        *count += 1;
        if *count > self.options.max_per_code {
            self.truncated = true;
            return;
        }
        let severity = self
            .options
            .severity
            .get(code)
            .copied()
            .unwrap_or(rule.severity);
        self.findings.push(Finding {
            code,
            severity,
            message,
            location,
            hint: rule.hint.to_owned(),
        });
    }
}

/// The checker's report.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// `gyrolens <version>`.
    pub tool: String,
    /// SHA-256 of `proto/gyroflow.proto` the checker was built with.
    pub schema_sha256: &'static str,
    /// File name as given.
    pub file: String,
    /// File size in bytes.
    pub file_size: u64,
    /// Findings per severity (all of them, also those past the cap).
    pub counts: BTreeMap<Severity, usize>,
    /// Findings per code (all of them).
    pub code_counts: BTreeMap<&'static str, usize>,
    /// Whether the per-code cap dropped findings.
    pub truncated: bool,
    /// Measured vs declared values.
    pub measured_vs_declared: Vec<Comparison>,
    /// The findings, in rule order and then in order found.
    pub findings: Vec<Finding>,
}

impl Report {
    /// Number of findings of a severity.
    pub fn count(&self, severity: Severity) -> usize {
        self.counts.get(&severity).copied().unwrap_or(0)
    }
}

/// SHA-256 of the schema, computed at build time.
pub const SCHEMA_SHA256: &str = env!("GYROLENS_SCHEMA_SHA256");

fn finish(
    file: &str,
    file_size: u64,
    sink: Sink<'_>,
    measured_vs_declared: Vec<Comparison>,
) -> Report {
    let mut counts = BTreeMap::new();
    for (code, n) in &sink.counts {
        let rule = rule_for(code).expect("emit only counts known codes");
        let severity = sink
            .options
            .severity
            .get(*code)
            .copied()
            .unwrap_or(rule.severity);
        *counts.entry(severity).or_insert(0) += n;
    }
    let order = |code: &str| {
        RULES
            .iter()
            .position(|r| r.code == code)
            .unwrap_or(usize::MAX)
    };
    let mut findings = sink.findings;
    findings.sort_by_key(|f| order(f.code));
    Report {
        tool: format!("gyrolens {}", env!("CARGO_PKG_VERSION")),
        schema_sha256: SCHEMA_SHA256,
        file: file.to_owned(),
        file_size,
        counts,
        code_counts: sink.counts,
        truncated: sink.truncated,
        measured_vs_declared,
        findings,
    }
}

/// Checks a decoded clip against every rule.
pub fn check_clip(clip: &Clip, options: &Options) -> Report {
    check_clip_and(clip, options, |_| {})
}

/// [`check_clip`], `more` adding findings of its own (the optical check's).
pub fn check_clip_and(clip: &Clip, options: &Options, more: impl FnOnce(&mut Sink<'_>)) -> Report {
    let mut sink = Sink::new(options);
    let ctx = context::Context::new(clip);
    container::check(&ctx, &mut sink);
    header::check(&ctx, &mut sink);
    frames::check(&ctx, &mut sink);
    lens::check(&ctx, &mut sink);
    imu::check(&ctx, &mut sink);
    orientation::check(&ctx, &mut sink);
    stabilizer::check(&ctx, &mut sink);
    gps::check(&ctx, &mut sink);
    more(&mut sink);
    let table = measured::table(&ctx);
    finish(&clip.file_name, clip.file_size, sink, table)
}

/// Checks the outcome of reading a file: a clip, or the reason there is none.
pub fn check_read(
    file: &str,
    file_size: u64,
    read: &Result<Clip, ClipError>,
    options: &Options,
) -> Report {
    match read {
        Ok(clip) => check_clip(clip, options),
        Err(error) => {
            let mut sink = Sink::new(options);
            match error {
                ClipError::Io { .. } | ClipError::Directory(_) | ClipError::NotAMovie(_) => {
                    sink.emit("NOT_A_MOVIE", error.to_string(), Location::default())
                }
                ClipError::NoTelemetryTrack {
                    tracks, located, ..
                } => {
                    container::problems(located, &mut sink);
                    sink.emit(
                        "NO_TELEMETRY_TRACK",
                        format!("no Gyroflow telemetry track among {tracks}"),
                        Location::default(),
                    );
                }
                ClipError::Import { .. } => sink.emit(
                    "CAMERA_TELEMETRY_UNREADABLE",
                    error.to_string(),
                    Location::default(),
                ),
                ClipError::NoReadableSample {
                    located,
                    sample_errors,
                    ..
                } => {
                    container::problems(located, &mut sink);
                    container::sample_errors(sample_errors, &mut sink);
                }
            }
            finish(file, file_size, sink, Vec::new())
        }
    }
}
