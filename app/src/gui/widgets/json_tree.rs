//! A JSON value as a tree of collapsing headers, with units read from the
//! canonical-JSON field names, doubles at ten significant digits, lists of
//! samples as tables (each sample's offset from its frame's start), and one
//! field opened, highlighted and scrolled to: the frame inspector's and the
//! header's view.

use eframe::egui;
use serde_json::Value;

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
pub fn meaningful(f: f64) -> String {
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
            // Name over unit, never cut to the column's width ("gyroscopeX deg/").
            for c in columns {
                let text = match unit_of(c).trim() {
                    "" => (*c).to_owned(),
                    u => format!("{c}\n{u}"),
                };
                ui.add(egui::Label::new(egui::RichText::new(text).strong()).extend());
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
pub fn tree(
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
