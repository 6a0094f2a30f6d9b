//! The frame inspector: every field of the selected frame's `FrameMetadata`,
//! with the field a finding points at opened and highlighted.

use eframe::egui;
use serde_json::Value;

use crate::gui::state::document::Document;
use crate::gui::widgets::json_tree::tree;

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
