//! Clip metadata: the header (every field, with units), the telemetry and
//! video tracks, the streams with their rates, and the container's problems.

use eframe::egui;

use crate::gui::state::document::Document;
use crate::gui::widgets::json_tree::tree;
use crate::theme;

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
