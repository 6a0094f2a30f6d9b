//! The optical check view: the telemetry against the pixels (`core::verify`),
//! run in the background with its progress. The gyro's rate beside the rate
//! each frame pair measures, per axis, on the clip's time (s since the first
//! frame); the cost against the time offset; the ranked IMU mappings; the
//! per-window offsets (a click selects the window's first frame); the
//! report's words and findings; and the matches of the selected frame and the
//! next drawn on the next, coloured by how far the fitted model misses them;
//! and what the report found different, to tick and write into a corrected clip.

mod job;
#[cfg(test)]
mod tests;

use std::sync::Arc;

use eframe::egui::{self, Color32, Rect, Stroke, vec2};
use egui_plot::{Legend, Line, Plot, PlotPoints, Points, VLine};
use gyrolens_core::fix::corrections::{Correction, Corrections};
use gyrolens_core::images::colormap::colormap;
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::media::frames::DecoderPreference;

use self::job::{Verified, VerifyKey, picture, run};
use super::{View, ViewContext};
use crate::gui::state::command::Command;
use crate::gui::state::document::{Document, Source};
use crate::gui::state::frames::SharedFrames;
use crate::gui::task::{Keyed, Task};
use crate::gui::widgets::colorbar;
use crate::gui::widgets::layout;
use crate::gui::widgets::picture::{PictureView, arrow_scale};
use crate::theme;

/// The residual (σ) drawn in the brightest colour.
const RESIDUAL_FULL: f64 = 10.0;
/// The axes' names and colours in the rate plots.
const AXES: [(&str, Color32); 3] = [
    ("X (up)", Color32::from_rgb(230, 90, 80)),
    ("Y (left)", Color32::from_rgb(90, 190, 100)),
    ("Z (back)", Color32::from_rgb(90, 140, 235)),
];

/// The optical check view's state.
#[derive(Default)]
pub struct Optical {
    runs: Keyed<VerifyKey, Verified>,
    frames: SharedFrames,
    picture_frames: SharedFrames,
    /// The picture drawn on: the clip and decoder, and the frame.
    pictures: Keyed<(VerifyKey, usize), Arc<RgbaImage>>,
    picture: PictureView,
    /// The corrected clip's file, as typed.
    fix_output: String,
    /// The corrections left out (their field names), for the clip they were chosen on.
    fix_left_out: (Option<VerifyKey>, Vec<Correction>),
}

impl Optical {
    /// Whether a verification or a picture is on its way.
    pub fn busy(&self) -> bool {
        self.runs.running().is_some() || self.pictures.running().is_some()
    }

    /// The finished verification.
    pub fn verified(&self) -> Option<&Verified> {
        self.runs.latest().map(|(_, v)| v)
    }

    /// Takes finished work and starts what the document wants.
    fn update(&mut self, ctx: &egui::Context, doc: Option<&Document>, decoder: DecoderPreference) {
        self.runs.poll();
        let Some(doc) = doc else { return };
        let key = VerifyKey {
            source: doc.source.clone(),
            decoder,
        };
        // A verification of the clip open before is dropped, never shown for this one.
        if self.runs.latest().is_some_and(|(k, _)| *k != key) {
            self.runs.take();
        }
        self.runs.want(&key, || {
            let (repaint, clip, frames) =
                (ctx.clone(), Arc::clone(&doc.clip), Arc::clone(&self.frames));
            let job = key.clone();
            Task::spawn(
                "the optical check (the decoder failed)",
                move || repaint.request_repaint(),
                move |progress| {
                    run(job, &clip, &frames, &mut |done, total| {
                        progress.set(done, total)
                    })
                },
            )
        });
    }

    /// The report's words, findings, windows and mapping ranking, in a side panel.
    pub fn controls(&mut self, ui: &mut egui::Ui, selected: usize, commands: &mut Vec<Command>) {
        ui.heading("Optical check");
        ui.label(
            "Each frame matched with the next; the gyro, under each candidate reading \
             of the telemetry, must turn one match into the other.",
        );
        ui.add_space(4.0);
        if let Some(task) = self.runs.running() {
            let (done, total) = task.progress();
            ui.add(
                egui::ProgressBar::new(task.fraction())
                    .text(format!("matching frame pairs: {done} of {total}")),
            );
        }
        if let Some(e) = self.runs.last_error() {
            ui.colored_label(theme::GAP, e);
            if ui.button("Try again").clicked() {
                self.runs.retry();
            }
        }
        if self.verified().is_none() {
            return;
        }
        ui.separator();
        if let Some(v) = self.verified() {
            for f in &v.findings {
                ui.horizontal_wrapped(|ui| {
                    ui.colored_label(theme::severity(f.severity), f.code);
                    ui.label(&f.message);
                });
            }
        }
        self.corrections(ui, commands);
        let Some(v) = self.verified() else { return };
        ui.separator();
        ui.label("Per window (click to select its first frame)");
        egui::Grid::new("optical windows")
            .num_columns(3)
            .striped(true)
            .show(ui, |ui| {
                ui.strong("frames");
                ui.strong("offset, ms");
                ui.strong("σ, ms");
                ui.end_row();
                for w in &v.report.windows {
                    let label = format!("{}–{}", w.first_frame, w.last_frame);
                    let chosen = (w.first_frame - 1..w.last_frame).contains(&selected);
                    if ui.selectable_label(chosen, label).clicked() {
                        commands.push(Command::SelectFrame(w.first_frame - 1));
                    }
                    ui.label(if w.observable {
                        format!("{:+.3}", w.offset_ms)
                    } else {
                        "not observable".into()
                    });
                    ui.label(format!("{:.3}", w.sigma_ms));
                    ui.end_row();
                }
            });
        ui.separator();
        ui.label(format!(
            "IMU mappings ranked (declared {}; margin {:.0})",
            v.report.declared, v.report.ranking.margin
        ));
        egui::Grid::new("optical mappings")
            .num_columns(3)
            .striped(true)
            .show(ui, |ui| {
                ui.strong("imu_orientation");
                ui.strong("cost");
                ui.strong("offset, ms");
                ui.end_row();
                for s in v.report.ranking.scores.iter().take(6) {
                    ui.monospace(s.mapping.to_string());
                    ui.label(format!("{:.0}", s.offset.cost));
                    ui.label(format!("{:+.3}", s.offset.offset_ms));
                    ui.end_row();
                }
            });
        ui.separator();
        for line in &v.lines {
            ui.label(egui::RichText::new(line).monospace().small());
        }
    }

    /// "Write a corrected clip": what the report found different, each to
    /// tick, the file to write and the button.
    fn corrections(&mut self, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
        let Some(v) = self.runs.latest().map(|(_, v)| v) else {
            return;
        };
        let found = Corrections::from_report(&v.report);
        if found.is_empty() {
            return;
        }
        if self.fix_left_out.0.as_ref() != Some(&v.key) {
            self.fix_left_out = (Some(v.key.clone()), Vec::new());
            self.fix_output = match &v.key.source {
                Source::File(p) => p.with_extension("fixed.mp4").display().to_string(),
                Source::Demo => String::new(),
            };
        }
        ui.separator();
        ui.strong("Write a corrected clip");
        ui.label(
            "The video's bytes as they are, the telemetry corrected by what the pictures found:",
        );
        let left_out = &mut self.fix_left_out.1;
        for (which, words) in found.items() {
            let mut on = !left_out.contains(&which);
            if ui.checkbox(&mut on, words).changed() {
                if on {
                    left_out.retain(|n| *n != which);
                } else {
                    left_out.push(which);
                }
            }
        }
        let chosen = found.without(left_out);
        ui.horizontal(|ui| {
            ui.label("to");
            ui.add(
                egui::TextEdit::singleline(&mut self.fix_output)
                    .hint_text("corrected.mp4")
                    .desired_width(220.0),
            );
        });
        let typed = self.fix_output.trim();
        let ready = !typed.is_empty() && !chosen.is_empty();
        if ui
            .add_enabled(ready, egui::Button::new("Write corrected clip"))
            .clicked()
        {
            commands.push(Command::WriteCorrected(typed.into(), Box::new(chosen)));
        }
    }

    /// The matches of the selected frame above, the rates and the cost curve below.
    pub fn view(
        &mut self,
        ui: &mut egui::Ui,
        doc: Option<&Document>,
        selected: usize,
        decoder: DecoderPreference,
        commands: &mut Vec<Command>,
    ) {
        self.update(ui.ctx(), doc, decoder);
        if self.verified().is_none() {
            ui.centered_and_justified(|ui| {
                if self.runs.running().is_some() {
                    ui.spinner();
                } else {
                    ui.label(self.runs.last_error().unwrap_or("Open a clip with video."));
                }
            });
            return;
        }
        let height = ui.available_height();
        ui.allocate_ui(vec2(ui.available_width(), height * 0.5), |ui| {
            self.matches(ui, doc, selected, decoder);
        });
        let Some(v) = self.verified() else { return };
        ui.columns(2, |columns| {
            if let Some(frame) = rates_plot(&mut columns[0], v, selected) {
                commands.push(Command::SelectFrame(frame));
            }
            cost_plot(&mut columns[1], v);
        });
    }

    /// Frame `selected + 1` with the matches from `selected` drawn on it.
    fn matches(
        &mut self,
        ui: &mut egui::Ui,
        doc: Option<&Document>,
        selected: usize,
        decoder: DecoderPreference,
    ) {
        let Some(doc) = doc else { return };
        let wanted = selected + 1;
        let key = (
            VerifyKey {
                source: doc.source.clone(),
                decoder,
            },
            wanted,
        );
        if wanted < doc.clip.frames.len() {
            self.pictures.want(&key, || {
                let (repaint, clip, frames) = (
                    ui.ctx().clone(),
                    Arc::clone(&doc.clip),
                    Arc::clone(&self.picture_frames),
                );
                let job = key.clone();
                Task::spawn(
                    "decoding the picture",
                    move || repaint.request_repaint(),
                    move |_| picture(&job.0, &clip, &frames, job.1),
                )
            });
        }
        // Only the open clip's picture of this frame, never a previous clip's.
        let (Some(v), Some(image)) = (self.runs.latest().map(|(_, v)| v), self.pictures.get(&key))
        else {
            ui.centered_and_justified(|ui| match self.pictures.error(&key) {
                Some(e) => ui.colored_label(theme::GAP, e),
                None => ui.spinner(),
            });
            return;
        };
        let shown = self
            .picture
            .show(ui, "optical frame", image, Color32::from_gray(110), None);
        let (placed, painter) = (shown.placement, shown.painter);
        let area = placed.area;
        let offset_us = v.report.offset.as_ref().map_or(0.0, |o| o.offset_ms * 1e3);
        let evidence = &v.report.evidence;
        let pair: Vec<_> = evidence
            .observations
            .iter()
            .filter(|o| o.frame_a == selected)
            .collect();
        let side = f64::from(image.width.max(image.height));
        let scale = arrow_scale(
            pair.iter()
                .map(|o| (o.seen[1][0] - o.seen[0][0]).hypot(o.seen[1][1] - o.seen[0][1])),
            0.04 * side,
            200.0,
            1.0,
        );
        for o in &pair {
            let colour = match evidence.distance(o, offset_us) {
                Some(d) => residual_colour(d / RESIDUAL_FULL),
                None => theme::GAP,
            };
            let (a, b) = (placed.to_screen(o.seen[0]), placed.to_screen(o.seen[1]));
            painter.arrow(a, (b - a) * scale, Stroke::new(1.5, colour));
        }
        let caption = format!(
            "frame {} to {}: {} matches, arrows ×{scale:.0}, colour: how far the fitted model misses (0 … {RESIDUAL_FULL:.0} σ and more)",
            selected + 1,
            selected + 2,
            pair.len()
        );
        painter.text(
            area.left_top() + vec2(6.0, 6.0),
            egui::Align2::LEFT_TOP,
            caption,
            egui::FontId::proportional(13.0),
            Color32::WHITE,
        );
        let bar = Rect::from_min_size(area.left_bottom() + vec2(8.0, -22.0), vec2(180.0, 10.0));
        colorbar::overlay(
            &painter,
            bar,
            residual_colour,
            "0 σ",
            &format!("{RESIDUAL_FULL:.0} σ"),
        );
    }
}

impl View for Optical {
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut ViewContext<'_>) {
        let window = ui.max_rect().width();
        let frame = cx.frame();
        layout::side(egui::Panel::left("optical controls"), window, 0.34, 420.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui, frame, cx.commands));
        });
        let decoder = cx.settings.decoder;
        egui::CentralPanel::default().show(ui, |ui| {
            self.view(ui, cx.doc, frame, decoder, cx.commands);
        });
    }

    fn busy(&self) -> bool {
        Optical::busy(self)
    }

    fn wait(&mut self) {
        self.runs.wait();
        self.pictures.wait();
    }

    fn cancel(&mut self) {
        self.runs.cancel();
        self.pictures.cancel();
    }
}

/// The colour of a residual at `t` of [`RESIDUAL_FULL`] (clamped to 0–1).
fn residual_colour(t: f64) -> Color32 {
    let [r, g, b] = colormap(t.clamp(0.0, 1.0));
    Color32::from_rgb(r, g, b)
}

/// The gyro's rate (lines) and the pictures' (points) per axis against the
/// clip's time; a click selects the frame pair nearest.
fn rates_plot(ui: &mut egui::Ui, v: &Verified, selected: usize) -> Option<usize> {
    let origin = v
        .report
        .evidence
        .observations
        .first()
        .map_or(0.0, |o| o.time_a_us);
    let origin = v
        .pixel_rates
        .first()
        .map_or(origin, |r| r.time_us.min(origin));
    let seconds = |t: f64| (t - origin) * 1e-6;
    let end = v.pixel_rates.last().map_or(f64::INFINITY, |r| r.time_us) + 20e3;
    let start = v.pixel_rates.first().map_or(0.0, |r| r.time_us) - 20e3;
    let selected_time = v
        .pixel_rates
        .iter()
        .find(|r| r.frame_a == selected)
        .map(|r| seconds(r.time_us));
    ui.label(format!(
        "Rates, body axes, deg/s: gyro (lines, moved by the fitted offset, axes {}) and frame pairs (points)",
        v.report.fitted_mapping
    ));
    let response = Plot::new("optical rates")
        .legend(Legend::default().position(egui_plot::Corner::LeftBottom))
        .x_axis_label("s")
        .show(ui, |plot| {
            for (k, (name, colour)) in AXES.iter().enumerate() {
                let gyro: PlotPoints = v
                    .gyro_rates
                    .iter()
                    .filter(|(t, _)| (start..=end).contains(t))
                    .map(|(t, r)| [seconds(*t), r[k]])
                    .collect();
                plot.line(
                    Line::new(format!("gyro {name}"), gyro)
                        .color(colour.gamma_multiply(0.8))
                        .width(1.0),
                );
                let pixels: PlotPoints = v
                    .pixel_rates
                    .iter()
                    .map(|r| [seconds(r.time_us), r.body_dps[k]])
                    .collect();
                plot.points(
                    Points::new(format!("pictures {name}"), pixels)
                        .color(*colour)
                        .radius(2.5),
                );
            }
            if let Some(t) = selected_time {
                plot.vline(VLine::new("selected frame", t).color(theme::CURSOR));
            }
            plot.pointer_coordinate()
        });
    let at = response.inner.filter(|_| response.response.clicked())?;
    v.pixel_rates
        .iter()
        .min_by(|a, b| {
            (seconds(a.time_us) - at.x)
                .abs()
                .total_cmp(&(seconds(b.time_us) - at.x).abs())
        })
        .map(|nearest| nearest.frame_a)
}

/// The robust cost against the time offset, the estimate marked.
fn cost_plot(ui: &mut egui::Ui, v: &Verified) {
    let Some(offset) = &v.report.offset else {
        ui.label("No offset fit.");
        return;
    };
    ui.label(if offset.observable {
        format!(
            "Cost against the gyro's lateness: {:+.3} ± {:.3} ms",
            offset.offset_ms, offset.sigma_ms
        )
    } else {
        format!(
            "Cost against the gyro's lateness: not observable (σ {:.2} ms)",
            offset.sigma_ms
        )
    });
    Plot::new("optical cost")
        .x_axis_label("gyro late by, ms")
        .show(ui, |plot| {
            let curve: PlotPoints = offset.curve.iter().map(|&(ms, c)| [ms, c]).collect();
            plot.line(Line::new("cost", curve).color(AXES[2].1));
            plot.vline(VLine::new("estimate", offset.offset_ms).color(theme::CURSOR));
        });
}
