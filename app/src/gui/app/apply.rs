//! The one place where what the views asked for is carried out.

use eframe::egui;

use super::GyrolensApp;
use crate::gui::state::command::Command;
use crate::gui::state::document::Source;
use crate::gui::state::selection::json_path;
use crate::gui::state::settings::RightTab;

impl GyrolensApp {
    /// Carries out `command`.
    pub(super) fn apply(&mut self, ctx: &egui::Context, command: Command) {
        match command {
            Command::Open(path) => self.load(ctx, Source::File(path)),
            Command::OpenDialog => match rfd::FileDialog::new()
                .add_filter("video", &["mp4", "mov", "MP4", "MOV"])
                .pick_file()
            {
                Some(path) => self.load(ctx, Source::File(path)),
                None => {
                    self.notice = Some(
                        "No file was chosen (or no file dialog is available here): type its path in the Open menu, drop it on the window, or pass it on the command line."
                            .into(),
                    )
                }
            },
            Command::SelectFrame(n) => {
                let frames = self.doc.as_ref().map_or(0, |d| d.clip.frames.len());
                self.selection.frame = n.min(frames.saturating_sub(1));
            }
            Command::SelectTime(t) => {
                if let Some(doc) = &self.doc {
                    self.selection.frame = doc.frame_at(t);
                }
            }
            Command::ShowFinding(i) => {
                if let Some(f) = self.doc.as_ref().and_then(|d| d.report.findings.get(i)) {
                    if let Some(n) = f.location.frame {
                        self.selection.frame = n.saturating_sub(1);
                    }
                    self.selection.target = f
                        .location
                        .field
                        .as_deref()
                        .filter(|p| p.starts_with("frame."))
                        .map(json_path);
                    self.selection.marked_us = f.location.time_us;
                    self.settings.right_tab = RightTab::Inspector;
                }
            }
            Command::TogglePlot(id) => {
                let p = self.settings.plot_mut(id);
                p.hidden = !p.hidden;
            }
            Command::SetTransform(id, t) => self.settings.plot_mut(id).transform = t,
            Command::SetOffset(id, ms) => self.settings.plot_mut(id).offset_ms = ms,
            Command::AddOverlay(id, expression) => {
                let list = self.settings.overlays.entry(id.to_owned()).or_default();
                if !list.contains(&expression) {
                    list.push(expression);
                }
            }
            Command::RemoveOverlay(id, i) => {
                if let Some(list) = self.settings.overlays.get_mut(id)
                    && i < list.len()
                {
                    list.remove(i);
                }
            }
            Command::ExportCsv => self.export_csv(),
            Command::ExportPng => self.export_png(ctx),
            Command::WriteCorrected(path, corrections) => {
                self.write_corrected(ctx, &path, &corrections)
            }
        }
    }
}
