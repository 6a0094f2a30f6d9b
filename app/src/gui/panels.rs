//! The side panels: clip metadata, the frame inspector, and the findings.

use eframe::egui;
use serde_json::Value;

use super::app::Command;
use super::document::Document;
use crate::theme;

/// The unit a canonical-JSON field name implies.
fn unit_of(key: &str) -> &'static str {
    const UNITS: [(&str, &str); 14] = [
        ("Us", " µs"),
        ("Nm", " nm"),
        ("Mm", " mm"),
        ("Degrees", " °"),
        ("Kelvin", " K"),
        ("FrameRate", " fps"),
        ("SampleRate", " Hz"),
        ("Mps", " m/s"),
        ("Meters", " m"),
        ("AltitudeM", " m"),
        ("AccuracyM", " m"),
        ("Ut", " µT"),
        ("PixelWidth", " px"),
        ("PixelHeight", " px"),
    ];
    let lower = key.to_ascii_lowercase();
    if lower.starts_with("gyroscope") {
        return " deg/s";
    }
    if lower.starts_with("accelerometer") {
        return " m/s²";
    }
    if lower.starts_with("magnetometer") {
        return " µT";
    }
    if matches!(
        key,
        "frameWidth" | "frameHeight" | "cropX" | "cropY" | "cropWidth" | "cropHeight"
    ) {
        return " px";
    }
    UNITS
        .iter()
        .find(|(suffix, _)| key.ends_with(suffix))
        .map_or("", |(_, u)| u)
}

/// A JSON scalar for display. Numbers that are exactly an f32 (the proto's float
/// fields) print at f32 precision, so 5.58 does not show as 5.579999923706055.
fn scalar(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Number(n) => match n.as_f64() {
            Some(f) if n.is_f64() && f64::from(f as f32) == f => format!("{}", f as f32),
            Some(f) if n.is_f64() => meaningful(f),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

/// `f` at ten significant digits, trailing zeros dropped: a double's last
/// digits (2000833.3333333335 µs) are the arithmetic's noise, not data.
fn meaningful(f: f64) -> String {
    if f == 0.0 || !f.is_finite() {
        return f.to_string();
    }
    let magnitude = f.abs().log10().floor() as i32;
    let decimals = (9 - magnitude).clamp(0, 17) as usize;
    let text = format!("{f:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        text
    }
}

/// The column names of `items` when every item is an object of scalars (a
/// list of samples), in the order they first appear; `None` otherwise.
fn table_columns(items: &[Value]) -> Option<Vec<&str>> {
    let mut columns: Vec<&str> = Vec::new();
    for item in items {
        for (k, v) in item.as_object()? {
            if v.is_object() || v.is_array() {
                return None;
            }
            if !columns.contains(&k.as_str()) {
                columns.push(k);
            }
        }
    }
    Some(columns)
}

/// A list of samples as a table, one row per sample, with each sample's
/// offset from the frame start (`frame_start`) when it has a timestamp; the
/// row (or cell) `target` names is highlighted and scrolled to.
fn sample_table(
    ui: &mut egui::Ui,
    items: &[Value],
    columns: &[&str],
    path: &[String],
    target: Option<&[String]>,
    frame_start: Option<f64>,
) {
    let inside = target.filter(|t| t.len() > path.len() && t[..path.len()] == path[..]);
    let row = inside.and_then(|t| t[path.len()].parse::<usize>().ok());
    let column = inside
        .and_then(|t| t.get(path.len() + 1))
        .map(String::as_str);
    let timed = frame_start.is_some() && columns.contains(&"sampleTimestampUs");
    egui::Grid::new(path.join("/"))
        .striped(true)
        .num_columns(columns.len() + 1 + usize::from(timed))
        .show(ui, |ui| {
            ui.strong("#");
            if timed {
                ui.strong("Δt µs");
            }
            for c in columns {
                ui.strong(format!("{c}{}", unit_of(c)));
            }
            ui.end_row();
            for (i, item) in items.iter().enumerate() {
                let cell = |ui: &mut egui::Ui, text: String, lit: bool| {
                    if lit {
                        ui.label(egui::RichText::new(text).background_color(theme::HIGHLIGHT))
                    } else {
                        ui.label(text)
                    }
                };
                let this_row = row == Some(i);
                let index = cell(ui, i.to_string(), this_row && column.is_none());
                // Scrolled to by its first cell, so the table stays at its left edge.
                if this_row {
                    index.scroll_to_me(Some(egui::Align::Center));
                }
                if let (true, Some(start)) = (timed, frame_start) {
                    let t = item.get("sampleTimestampUs").and_then(Value::as_f64);
                    ui.label(t.map_or(String::new(), |t| format!("{:+.1}", t - start)));
                }
                for c in columns {
                    let text = item.get(*c).map_or(String::new(), scalar);
                    cell(ui, text, this_row && column == Some(*c));
                }
                ui.end_row();
            }
        });
}

/// Renders a JSON value as a tree; `target` (a path of keys and indices) is opened,
/// highlighted and scrolled to. `frame_start` adds each sample's offset from the frame start.
fn tree(
    ui: &mut egui::Ui,
    key: &str,
    v: &Value,
    path: &mut Vec<String>,
    target: Option<&[String]>,
    frame_start: Option<f64>,
) {
    let here = target.is_some_and(|t| t.len() >= path.len() && t[..path.len()] == path[..]);
    let exact = target.is_some_and(|t| t == &path[..]);
    match v {
        Value::Object(map) => {
            let header = egui::CollapsingHeader::new(key)
                .id_salt(path.join("/"))
                .default_open(path.len() <= 2);
            let header = if here {
                header.open(Some(true))
            } else {
                header
            };
            let r = header.show(ui, |ui| {
                for (k, child) in map {
                    path.push(k.clone());
                    tree(ui, k, child, path, target, frame_start);
                    path.pop();
                }
            });
            if exact {
                r.header_response.scroll_to_me(Some(egui::Align::Center));
            }
        }
        Value::Array(items) => {
            let header = egui::CollapsingHeader::new(format!("{key} [{}]", items.len()))
                .id_salt(path.join("/"))
                .default_open(false);
            let header = if here {
                header.open(Some(true))
            } else {
                header
            };
            let r = header.show(ui, |ui| {
                if let Some(columns) = table_columns(items) {
                    sample_table(ui, items, &columns, path, target, frame_start);
                    return;
                }
                for (i, child) in items.iter().enumerate() {
                    path.push(i.to_string());
                    let label = match child
                        .get("sampleTimestampUs")
                        .and_then(Value::as_f64)
                        .zip(frame_start)
                    {
                        Some((t, start)) => format!("[{i}] at {:+.1} µs", t - start),
                        None => format!("[{i}]"),
                    };
                    tree(ui, &label, child, path, target, frame_start);
                    path.pop();
                }
            });
            if exact {
                r.header_response.scroll_to_me(Some(egui::Align::Center));
            }
        }
        _ => {
            let text = format!("{key}: {}{}", scalar(v), unit_of(key));
            if exact {
                ui.add(egui::Label::new(
                    egui::RichText::new(text).background_color(theme::HIGHLIGHT),
                ))
                .scroll_to_me(Some(egui::Align::Center));
            } else {
                ui.label(text);
            }
        }
    }
}

/// A proto field path (`frame.imu[3].sample_timestamp_us`) as canonical-JSON keys.
pub fn json_path(field: &str) -> Vec<String> {
    let camel = |s: &str| {
        let mut out = String::new();
        let mut up = false;
        for c in s.chars() {
            if c == '_' {
                up = true;
            } else if up {
                out.extend(c.to_uppercase());
                up = false;
            } else {
                out.push(c);
            }
        }
        out
    };
    let mut path = Vec::new();
    for part in field.split('.').skip_while(|p| *p == "frame") {
        match part.split_once('[') {
            Some((name, rest)) => {
                path.push(camel(name));
                path.push(rest.trim_end_matches(']').to_owned());
            }
            None => path.push(camel(part)),
        }
    }
    path
}

/// The frame inspector: every field of the selected frame.
pub fn inspector(ui: &mut egui::Ui, doc: &Document, selected: usize, target: Option<&[String]>) {
    let Some(frame) = doc.clip.frame(selected) else {
        ui.label("No frame selected.");
        return;
    };
    let sample = &doc.clip.samples[doc.clip.frames[selected].sample];
    ui.heading(format!(
        "Frame {} of {}",
        selected + 1,
        doc.clip.frames.len()
    ));
    ui.label(format!(
        "telemetry sample {} · {} bytes at offset {}",
        sample.index, sample.size, sample.offset
    ));
    if let Some(v) = doc.clip.frames[selected].video_time_us {
        ui.label(format!("video frame time {:.3} ms", v / 1e3));
    }
    ui.separator();
    let value = serde_json::to_value(frame).unwrap_or(Value::Null);
    egui::ScrollArea::both()
        .id_salt("inspector")
        .show(ui, |ui| {
            let mut path = Vec::new();
            if let Value::Object(map) = &value {
                for (k, v) in map {
                    path.push(k.clone());
                    tree(ui, k, v, &mut path, target, Some(frame.start_timestamp_us));
                    path.pop();
                }
            }
        });
}

/// Clip metadata: the header (every field, with units), the container and the streams.
pub fn metadata(ui: &mut egui::Ui, doc: &Document) {
    let summary = &doc.summary;
    egui::ScrollArea::vertical()
        .id_salt("metadata")
        .show(ui, |ui| {
            ui.heading("Header");
            match doc.clip.header().map(serde_json::to_value) {
                Some(Ok(v)) => {
                    let mut path = vec!["header".to_owned()];
                    tree(ui, "header", &v, &mut path, None, None);
                }
                _ => {
                    ui.colored_label(theme::GAP, "No sample carries a header.");
                }
            }
            ui.separator();
            ui.heading("Telemetry track");
            if let Some(recovery) = &summary.recovery {
                ui.colored_label(
                    theme::GAP,
                    format!("This file has no usable index: {}.", recovery.describe()),
                );
            }
            let t = &summary.telemetry;
            egui::Grid::new("telemetry").striped(true).show(ui, |ui| {
                for (k, v) in [
                    ("track", t.track_id.to_string()),
                    ("handler", format!("{} \"{}\"", t.handler, t.handler_name)),
                    ("sample entry", t.sample_entry.clone()),
                    ("found by", t.found_by.to_owned()),
                    ("samples", t.samples.to_string()),
                    ("bytes", t.bytes.to_string()),
                    ("timescale", t.timescale.to_string()),
                    ("decode errors", summary.decode_errors.len().to_string()),
                ] {
                    ui.label(k);
                    ui.label(v);
                    ui.end_row();
                }
            });
            ui.separator();
            ui.heading("Video track");
            match &summary.video {
                Some(v) => {
                    egui::Grid::new("video").striped(true).show(ui, |ui| {
                        for (k, val) in [
                            ("track", v.track_id.to_string()),
                            ("codec", v.codec.clone()),
                            ("size", format!("{}×{} px", v.width, v.height)),
                            ("frames", v.frames.to_string()),
                            (
                                "frame rate",
                                v.frame_rate.map_or("-".into(), |r| format!("{r:.3} fps")),
                            ),
                            ("duration", format!("{:.3} s", v.duration_us / 1e6)),
                        ] {
                            ui.label(k);
                            ui.label(val);
                            ui.end_row();
                        }
                    });
                }
                None => {
                    ui.label("none");
                }
            }
            ui.separator();
            ui.heading("Streams");
            egui::Grid::new("streams").striped(true).show(ui, |ui| {
                ui.strong("stream");
                ui.strong("samples");
                ui.strong("rate");
                ui.end_row();
                for s in &summary.streams {
                    ui.label(s.name);
                    ui.label(s.count.to_string());
                    ui.label(
                        s.measured_rate_hz
                            .map_or("-".into(), |r| format!("{r:.1} Hz")),
                    );
                    ui.end_row();
                }
            });
            if !summary.container_problems.is_empty() {
                ui.separator();
                ui.heading("Container problems");
                for p in &summary.container_problems {
                    ui.colored_label(
                        theme::GAP,
                        format!("{} at offset {}: {}", p.path, p.offset, p.message),
                    );
                }
            }
            ui.separator();
            ui.label(format!(
                "file: {} ({} bytes)",
                summary.file, summary.file_size
            ));
        });
}

/// Which severities the findings panel lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SeverityFilter {
    /// Errors shown.
    pub errors: bool,
    /// Warnings shown.
    pub warnings: bool,
    /// Infos shown.
    pub infos: bool,
}

impl Default for SeverityFilter {
    fn default() -> Self {
        Self {
            errors: true,
            warnings: true,
            infos: true,
        }
    }
}

impl SeverityFilter {
    /// Whether findings of `severity` are listed.
    pub fn shows(&self, severity: gyrolens_core::check::Severity) -> bool {
        use gyrolens_core::check::Severity::*;
        match severity {
            Error => self.errors,
            Warning => self.warnings,
            Info => self.infos,
        }
    }
}

/// The checker's report as `gyrolens check` prints it: the counts (each a
/// filter), the measured-vs-declared table, and the findings grouped by code
/// with the rule's spec citation and hint; clicking one selects its frame.
pub fn findings(ui: &mut egui::Ui, doc: &Document, filter: &mut SeverityFilter) -> Vec<Command> {
    let mut commands = Vec::new();
    let report = &doc.report;
    ui.horizontal(|ui| {
        use gyrolens_core::check::Severity::*;
        for (s, shown) in [
            (Error, &mut filter.errors),
            (Warning, &mut filter.warnings),
            (Info, &mut filter.infos),
        ] {
            let text =
                egui::RichText::new(format!("{} {s}s", report.count(s))).color(theme::severity(s));
            ui.checkbox(shown, text);
        }
    });
    if report.findings.is_empty() {
        ui.label("No findings: the file follows every rule.");
    }
    egui::ScrollArea::vertical()
        .id_salt("findings")
        .show(ui, |ui| {
            if !report.measured_vs_declared.is_empty() {
                egui::CollapsingHeader::new("Measured vs declared")
                    .default_open(true)
                    .show(ui, |ui| measured_table(ui, &report.measured_vs_declared));
            }
            let mut codes: Vec<&'static str> = Vec::new();
            for f in report.findings.iter().filter(|f| filter.shows(f.severity)) {
                if !codes.contains(&f.code) {
                    codes.push(f.code);
                }
            }
            for code in codes {
                let total = report.code_counts.get(code).copied().unwrap_or(0);
                let first = report
                    .findings
                    .iter()
                    .find(|f| f.code == code)
                    .expect("grouped from findings");
                let title = egui::RichText::new(format!("{code} ({total})"))
                    .color(theme::severity(first.severity));
                egui::CollapsingHeader::new(title)
                    .id_salt(code)
                    .default_open(true)
                    .show(ui, |ui| {
                        if let Some(rule) = gyrolens_core::check::rule_for(code) {
                            ui.label(egui::RichText::new(format!("Spec: {}", rule.spec)).small());
                        }
                        ui.label(egui::RichText::new(&first.hint).italics());
                        for (i, f) in report
                            .findings
                            .iter()
                            .enumerate()
                            .filter(|(_, f)| f.code == code)
                        {
                            let since = f.location.time_us.map_or(String::new(), |t| {
                                format!(
                                    " ({:.3} s since the first frame)",
                                    (t - doc.origin_us()) * 1e-6
                                )
                            });
                            let text = format!("{}{since} — {}", f.location, f.message);
                            if ui.link(text).clicked() {
                                commands.push(Command::ShowFinding(i));
                            }
                        }
                    });
            }
        });
    commands
}

/// The measured-vs-declared rows as a grid, values to a thousandth of their
/// unit (as `gyrolens check` prints them), trailing zeros left out.
fn measured_table(ui: &mut egui::Ui, rows: &[gyrolens_core::check::Comparison]) {
    let shown = |v: Option<f64>| {
        v.map_or_else(
            || "–".to_owned(),
            |v| meaningful((v * 1000.0).round() / 1000.0),
        )
    };
    egui::Grid::new("measured vs declared")
        .striped(true)
        .show(ui, |ui| {
            for heading in ["quantity", "declared", "measured", "unit"] {
                ui.label(egui::RichText::new(heading).strong());
            }
            ui.end_row();
            for row in rows {
                ui.label(row.quantity).on_hover_text(row.note);
                ui.label(shown(row.declared));
                ui.label(shown(row.measured));
                ui.label(row.unit);
                ui.end_row();
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_double_shows_ten_significant_digits_and_no_trailing_zeros() {
        assert_eq!(meaningful(2_000_833.333_333_333_5), "2000833.333");
        assert_eq!(meaningful(0.1 + 0.2), "0.3");
        assert_eq!(meaningful(-1.5e-7), "-0.00000015");
        assert_eq!(meaningful(33_333.0), "33333");
        assert_eq!(meaningful(0.0), "0");
        assert_eq!(meaningful(f64::NAN), "NaN");
    }

    #[test]
    fn only_lists_of_flat_objects_become_tables() {
        let samples: Vec<Value> = serde_json::from_str(
            r#"[{"sampleTimestampUs": 1.5, "gyroscopeX": 2}, {"gyroscopeX": 3, "gyroscopeY": 4}]"#,
        )
        .unwrap();
        assert_eq!(
            table_columns(&samples),
            Some(vec!["sampleTimestampUs", "gyroscopeX", "gyroscopeY"])
        );
        let nested: Vec<Value> = serde_json::from_str(r#"[{"a": {"b": 1}}]"#).unwrap();
        assert_eq!(table_columns(&nested), None);
        let numbers: Vec<Value> = serde_json::from_str("[1, 2]").unwrap();
        assert_eq!(table_columns(&numbers), None);
    }
}
