//! The preview's controls: the picture, the decoder, the lens, the
//! Stabilized mode, the divider, grid and rolling-shutter overlays, the zoom;
//! and the play controls with the frame they move to.

use eframe::egui::{self, Color32};
use gyrolens_core::media::frames::DecoderPreference;
use gyrolens_core::render::target::FlatTarget;
use gyrolens_core::verify::pipeline::VerifyReport;

use super::picture::{PictureChoice, PictureKey};
use super::{LensChoice, Preview};
use crate::gui::state::command::Command;
use crate::gui::state::document::Document;
use crate::theme;

impl Preview {
    /// The controls, in a side panel; `report` is the optical check's, for
    /// stabilizing with the measured telemetry.
    pub fn controls(
        &mut self,
        ui: &mut egui::Ui,
        decoder: &mut DecoderPreference,
        doc: Option<&Document>,
        frame: usize,
        report: Option<&VerifyReport>,
    ) {
        let have_clip = doc.is_some();
        ui.heading("Preview");
        ui.label("Picture");
        ui.horizontal_wrapped(|ui| {
            if ui
                .add_enabled(
                    have_clip,
                    egui::Button::selectable(
                        self.choice == PictureChoice::VideoFrame,
                        "Video frame",
                    ),
                )
                .clicked()
            {
                self.choice = PictureChoice::VideoFrame;
            }
            for (pattern, label) in [
                (FlatTarget::Checkerboard, "Checkerboard target"),
                (FlatTarget::Grid, "Grid target"),
            ] {
                let on = self.choice == PictureChoice::Target(pattern);
                if ui.selectable_label(on, label).clicked() {
                    self.choice = PictureChoice::Target(pattern);
                }
            }
        });
        ui.horizontal_wrapped(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.still_entry)
                    .hint_text("still image (PNG, JPEG)")
                    .desired_width(ui.available_width().min(170.0)),
            );
            if ui.button("Show").clicked() && !self.still_entry.trim().is_empty() {
                self.choice = PictureChoice::Still(self.still_entry.trim().into());
            }
            if ui.button("Browse…").clicked()
                && let Some(path) = rfd::FileDialog::new()
                    .add_filter("image", &["png", "jpg", "jpeg", "PNG", "JPG", "JPEG"])
                    .pick_file()
            {
                self.still_entry = path.display().to_string();
                self.choice = PictureChoice::Still(path);
            }
        });
        ui.horizontal_wrapped(|ui| {
            egui::ComboBox::new("decoder", "decoder")
                .selected_text(match decoder {
                    DecoderPreference::Auto => "Auto",
                    DecoderPreference::Ffmpeg => "ffmpeg",
                    DecoderPreference::BuiltIn => "Built-in H.264",
                })
                .show_ui(ui, |ui| {
                    ui.selectable_value(decoder, DecoderPreference::Auto, "Auto");
                    ui.selectable_value(decoder, DecoderPreference::Ffmpeg, "ffmpeg");
                    ui.selectable_value(decoder, DecoderPreference::BuiltIn, "Built-in H.264");
                });
        });
        ui.separator();
        ui.label("Lens");
        ui.horizontal_wrapped(|ui| {
            ui.selectable_value(
                &mut self.lens_choice,
                LensChoice::Clip,
                "Clip at this frame",
            );
            ui.selectable_value(
                &mut self.lens_choice,
                LensChoice::Workbench,
                "Workbench lens",
            );
            ui.selectable_value(&mut self.lens_choice, LensChoice::Fit, "Current fit");
        });
        ui.add(egui::Slider::new(&mut self.fov_scale, 0.5..=3.0).text("FOV scale"));
        ui.separator();
        if self.choice == PictureChoice::VideoFrame && self.lens_choice == LensChoice::Clip {
            self.stabilized.controls(ui, doc, frame, *decoder, report);
        } else {
            ui.add_enabled(false, egui::Checkbox::new(&mut false, "Stabilized"))
                .on_disabled_hover_text(
                    "stabilizing takes a video frame and the clip's lens (for a clip that \
                     records none, open it with gyrolens CLIP --lens PROFILE.json)",
                );
        }
        ui.separator();
        ui.checkbox(&mut self.split, "Before/after divider");
        if self.split {
            ui.add(egui::Slider::new(&mut self.split_at, 0.0..=1.0).text("Divider"));
        }
        ui.checkbox(
            &mut self.grid,
            "Grid (straight where undistortion is right)",
        );
        ui.checkbox(&mut self.shutter, "Rolling-shutter overlay");
        if self.shutter {
            shutter_legend(ui);
        }
        ui.horizontal_wrapped(|ui| {
            ui.add(
                egui::Slider::new(&mut self.zoom, 0.25..=32.0)
                    .logarithmic(true)
                    .text("Zoom"),
            );
            if ui.button("Fit").clicked() {
                self.zoom = 1.0;
                self.center = None;
            }
        });
        ui.label(egui::RichText::new("drag to pan, scroll to zoom, double-click to fit").small());
    }

    /// The play controls (the toolbar steps frames): first frame, play/pause.
    pub(super) fn transport(
        &mut self,
        ui: &mut egui::Ui,
        doc: Option<&Document>,
        selected: usize,
        commands: &mut Vec<Command>,
    ) {
        let Some(doc) = doc.filter(|_| self.choice == PictureChoice::VideoFrame) else {
            self.playing = false;
            return;
        };
        let last = doc.clip.frames.len().saturating_sub(1);
        ui.horizontal_wrapped(|ui| {
            if ui.button("|<").on_hover_text("first frame").clicked() {
                commands.push(Command::SelectFrame(0));
            }
            let label = if self.playing { "Pause" } else { "Play" };
            if ui
                .button(label)
                .on_hover_text(
                    "a frame on as soon as this one is shown, at most at the clip's rate",
                )
                .clicked()
            {
                self.playing = !self.playing;
                if self.playing && selected >= last {
                    commands.push(Command::SelectFrame(0));
                }
                self.last_step = None;
            }
            ui.label(format!("frame {} of {}", selected + 1, last + 1));
        });
    }

    /// While playing: the next frame once this one is shown and its time is up.
    pub(super) fn advance(
        &mut self,
        ctx: &egui::Context,
        doc: Option<&Document>,
        selected: usize,
        commands: &mut Vec<Command>,
    ) {
        let Some(doc) = doc.filter(|_| self.playing) else {
            return;
        };
        let shown = matches!(
            self.picture(),
            Some((PictureKey::Video { frame, .. }, _)) if *frame == selected
        );
        if !shown || self.pictures.running().is_some() {
            return;
        }
        let period = gyrolens_core::camera::timing::median_step(&doc.frame_starts_us)
            .map_or(1.0 / 30.0, |us| us * 1e-6);
        let period = std::time::Duration::from_secs_f64(period.min(1.0));
        let now = std::time::Instant::now();
        match self.last_step {
            Some(t) if now.duration_since(t) < period => {
                ctx.request_repaint_after(period - now.duration_since(t));
            }
            _ => {
                if selected + 1 >= doc.clip.frames.len() {
                    self.playing = false;
                    return;
                }
                commands.push(Command::SelectFrame(selected + 1));
                self.last_step = Some(now);
                ctx.request_repaint();
            }
        }
    }
}

/// The rolling-shutter overlay's legend, in the overlay's own colours (the
/// rolling-shutter view's palette).
pub(super) fn shutter_legend(ui: &mut egui::Ui) {
    ui.label("Rows tinted by readout time:");
    ui.horizontal_wrapped(|ui| {
        ui.colored_label(Color32::from_rgb(69, 89, 217), "first read,");
        ui.colored_label(Color32::from_rgb(51, 184, 115), "middle,");
        ui.colored_label(Color32::from_rgb(252, 217, 51), "last read");
    });
    ui.label("Lines where a sample's time is a row's exposure midpoint:");
    ui.horizontal_wrapped(|ui| {
        ui.colored_label(theme::IMU_TICK, "IMU");
        ui.colored_label(theme::OIS_TICK, "OIS (just above)");
        ui.colored_label(theme::IBIS_TICK, "IBIS (just below)");
    });
}
