//! The toolbar (views, files, menus, the frame selector) and the keyboard
//! shortcuts: each returns commands, applied after drawing.

use std::path::PathBuf;

use eframe::egui;

use super::GyrolensApp;
use crate::gui::state::command::Command;
use crate::gui::state::position::{Position, parse_position};
use crate::gui::state::settings::Mode;
use crate::theme;

impl GyrolensApp {
    /// The toolbar: the views, Open and Recent, the Plots and Export menus,
    /// the panels, and the frame selector; returns what the user asked for.
    pub(super) fn toolbar(&mut self, ui: &mut egui::Ui) -> Vec<Command> {
        let mut commands = Vec::new();
        ui.horizontal_wrapped(|ui| {
            for (mode, label) in [
                (Mode::Inspect, "Inspect"),
                (Mode::Preview, "Preview"),
                (Mode::Workbench, "Lens workbench"),
                (Mode::Matching, "Matching"),
                (Mode::Optical, "Optical"),
            ] {
                ui.selectable_value(&mut self.settings.mode, mode, label);
            }
            ui.separator();
            // A path typed (no file dialog exists on many Linux set-ups), or a dialog.
            let stay_open = egui::containers::menu::MenuConfig::new()
                .close_behavior(egui::PopupCloseBehavior::CloseOnClickOutside);
            egui::containers::menu::MenuButton::new("Open")
                .config(stay_open)
                .ui(ui, |ui| {
                    let label = ui.label("file");
                    let entry = ui
                        .add(
                            egui::TextEdit::singleline(&mut self.open_entry)
                                .hint_text("path of a clip (.mp4, .mov)")
                                .desired_width(320.0),
                        )
                        .labelled_by(label.id);
                    let typed = entry.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                    let path = self.open_entry.trim();
                    if (ui.button("Open this file").clicked() || typed) && !path.is_empty() {
                        commands.push(Command::Open(PathBuf::from(path)));
                        ui.close();
                    }
                    if ui.button("Choose in a dialog… (Ctrl+O)").clicked() {
                        commands.push(Command::OpenDialog);
                        ui.close();
                    }
                });
            ui.menu_button("Recent", |ui| {
                if self.settings.recent.is_empty() {
                    ui.label("No recent files.");
                }
                for path in &self.settings.recent {
                    if ui.button(path.display().to_string()).clicked() {
                        commands.push(Command::Open(path.clone()));
                        ui.close();
                    }
                }
            });
            // The Plots menu stays open while boxes are ticked; a click outside closes it.
            let stay_open = egui::containers::menu::MenuConfig::new()
                .close_behavior(egui::PopupCloseBehavior::CloseOnClickOutside);
            egui::containers::menu::MenuButton::new("Plots")
                .config(stay_open)
                .ui(ui, |ui| {
                    if let Some(doc) = &self.doc {
                        for plot in doc.plots.iter().filter(|p| p.applies(&self.settings)) {
                            let mut shown = !self.settings.plot(plot.id).hidden;
                            if ui.checkbox(&mut shown, plot.title).changed() {
                                commands.push(Command::TogglePlot(plot.id));
                            }
                        }
                    }
                    ui.separator();
                    ui.checkbox(&mut self.settings.euler, "Quaternions as Euler angles");
                    ui.checkbox(&mut self.settings.shifts_in_px, "OIS/IBIS in pixels");
                });
            let stay_open = egui::containers::menu::MenuConfig::new()
                .close_behavior(egui::PopupCloseBehavior::CloseOnClickOutside);
            egui::containers::menu::MenuButton::new("Export")
                .config(stay_open)
                .ui(ui, |ui| {
                    let label = ui.label("to (empty: choose in a dialog)");
                    ui.add(
                        egui::TextEdit::singleline(&mut self.export_entry)
                            .hint_text("PNG file, or a folder for the CSV files")
                            .desired_width(280.0),
                    )
                    .labelled_by(label.id);
                    ui.horizontal(|ui| {
                        let label = ui.label("PNG width, px");
                        ui.add(egui::DragValue::new(&mut self.png_width).range(320..=8192))
                            .labelled_by(label.id);
                    });
                    if ui.button("Timelines as PNG").clicked() {
                        commands.push(Command::ExportPng);
                        ui.close();
                    }
                    if ui.button("Data as CSV").clicked() {
                        commands.push(Command::ExportCsv);
                        ui.close();
                    }
                });
            ui.toggle_value(&mut self.settings.show_left, "Left panel");
            ui.toggle_value(&mut self.settings.show_right, "Right panel");
            ui.separator();
            if let Some(doc) = &self.doc {
                let frames = doc.clip.frames.len();
                let mut frame = self.selection.frame + 1;
                if ui
                    .button("<")
                    .on_hover_text("previous frame (left arrow key)")
                    .clicked()
                {
                    commands.push(Command::SelectFrame(self.selection.frame.saturating_sub(1)));
                }
                let slider = ui.add(egui::Slider::new(&mut frame, 1..=frames.max(1)).text("Frame"));
                if slider.changed() {
                    commands.push(Command::SelectFrame(frame - 1));
                }
                if ui
                    .button(">")
                    .on_hover_text("next frame (right arrow key)")
                    .clicked()
                {
                    commands.push(Command::SelectFrame(self.selection.frame + 1));
                }
                let entry = ui.add(
                    egui::TextEdit::singleline(&mut self.frame_entry)
                        .desired_width(90.0)
                        .hint_text("frame or 1.5s"),
                );
                if entry.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                    match parse_position(&self.frame_entry, frames, doc.duration_us()) {
                        Ok(Position::Frame(n)) => commands.push(Command::SelectFrame(n)),
                        Ok(Position::Time(t)) => {
                            commands.push(Command::SelectTime(doc.origin_us() + t));
                        }
                        Err(why) => self.frame_entry_error = Some(why),
                    }
                }
                if entry.changed() {
                    self.frame_entry_error = None;
                }
                if let Some(why) = &self.frame_entry_error {
                    ui.colored_label(theme::GAP, why);
                }
                if let Some(t) = doc.frame_starts_us.get(self.selection.frame) {
                    ui.label(format!("t = {:.3} s", (t - doc.origin_us()) * 1e-6))
                        .on_hover_text(doc.both_times(*t));
                    ui.label(
                        egui::RichText::new(format!("camera {t:.0} µs"))
                            .small()
                            .weak(),
                    );
                }
                ui.separator();
                ui.label(doc.source.short_name())
                    .on_hover_text(doc.source.name());
            }
        });
        commands
    }

    /// Keys and dropped files.
    pub(super) fn shortcuts(&self, ctx: &egui::Context) -> Vec<Command> {
        let mut commands = Vec::new();
        if ctx.input_mut(|i| i.consume_key(egui::Modifiers::COMMAND, egui::Key::O)) {
            commands.push(Command::OpenDialog);
        }
        if !ctx.egui_wants_keyboard_input() {
            // Every press moves one frame, however many arrive in one frame
            // of the UI.
            let presses = |key| ctx.input(|i| i.num_presses(key));
            let (right, left) = (
                presses(egui::Key::ArrowRight),
                presses(egui::Key::ArrowLeft),
            );
            if right != left {
                let target = (self.selection.frame + right).saturating_sub(left);
                commands.push(Command::SelectFrame(target));
            }
        }
        for file in ctx.input(|i| i.raw.dropped_files.clone()) {
            let path = file.path();
            if !path.as_os_str().is_empty() {
                commands.push(Command::Open(path.to_path_buf()));
            }
        }
        commands
    }
}
