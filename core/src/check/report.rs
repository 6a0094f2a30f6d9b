//! Rendering a report as text (grouped by code) or JSON.

use std::fmt::Write as _;

use super::{Report, Severity, rule_for};

/// The report as pretty JSON.
pub fn report_json(report: &Report) -> String {
    serde_json::to_string_pretty(report).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

/// How many locations of each code the text report lists.
const SHOWN_PER_CODE: usize = 5;

fn number(v: Option<f64>) -> String {
    match v {
        Some(v) if v.fract() == 0.0 && v.abs() < 1e15 => format!("{v:.0}"),
        Some(v) => format!("{v:.3}"),
        None => "-".to_owned(),
    }
}

/// The report as text: a header, the measured-vs-declared table, findings
/// grouped by code with the first few locations, and a summary line. `paint`
/// wraps a severity word in colour (identity when not on a terminal).
pub fn render_text(report: &Report, paint: &dyn Fn(Severity, &str) -> String) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{} — {} ({} bytes)",
        report.tool, report.file, report.file_size
    );
    let _ = writeln!(o, "schema sha256 {}", report.schema_sha256);
    if !report.measured_vs_declared.is_empty() {
        let _ = writeln!(
            o,
            "\n{:<16} {:>14} {:>14}  {:<7} source",
            "quantity", "declared", "measured", "unit"
        );
        for c in &report.measured_vs_declared {
            let _ = writeln!(
                o,
                "{:<16} {:>14} {:>14}  {:<7} {}",
                c.quantity,
                number(c.declared),
                number(c.measured),
                c.unit,
                c.note
            );
        }
    }
    let mut codes: Vec<&'static str> = Vec::new();
    for f in &report.findings {
        if !codes.contains(&f.code) {
            codes.push(f.code);
        }
    }
    for code in codes {
        let group: Vec<_> = report.findings.iter().filter(|f| f.code == code).collect();
        let total = report.code_counts.get(code).copied().unwrap_or(group.len());
        let severity = group[0].severity;
        let _ = writeln!(
            o,
            "\n{} {code} ({total}×)",
            paint(severity, &severity.to_string())
        );
        for f in group.iter().take(SHOWN_PER_CODE) {
            let _ = writeln!(o, "  at {}: {}", f.location, f.message);
        }
        if total > SHOWN_PER_CODE {
            let _ = writeln!(o, "  … and {} more", total - SHOWN_PER_CODE);
        }
        let spec = rule_for(code).map_or("", |r| r.spec);
        let _ = writeln!(o, "  fix: {} (spec: {spec})", group[0].hint);
    }
    let (e, w, i) = (
        report.count(Severity::Error),
        report.count(Severity::Warning),
        report.count(Severity::Info),
    );
    let plural = |n: usize, word: &str| format!("{n} {word}{}", if n == 1 { "" } else { "s" });
    let _ = writeln!(
        o,
        "\n{}: {}, {}, {}{}",
        if e > 0 {
            paint(Severity::Error, "FAIL")
        } else {
            "OK".to_owned()
        },
        plural(e, "error"),
        plural(w, "warning"),
        plural(i, "info"),
        if report.truncated {
            " (some codes truncated; raise --max-per-code to see all)"
        } else {
            ""
        }
    );
    o
}
