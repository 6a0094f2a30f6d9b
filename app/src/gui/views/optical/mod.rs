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
use egui_plot::{Line, Plot, PlotPoints, Points, VLine};
use gyrolens_core::fix::corrections::{Correction, Corrections};
use gyrolens_core::images::colormap::colormap;
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::media::frames::DecoderPreference;

pub use self::job::Depth;
use self::job::{PictureKey, Verified, VerifyKey, picture, run};
use super::{View, ViewContext};
use crate::gui::state::command::Command;
use crate::gui::state::document::{Document, Source};
use crate::gui::state::frames::SharedFrames;
use crate::gui::task::{Keyed, Task};
use crate::gui::widgets::colorbar;
use crate::gui::widgets::layout;
use crate::gui::widgets::picture::{PictureView, arrow_scale};
use crate::gui::widgets::plot::{show_with_readout, significant, value_at};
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
    /// The check asked for, and of which clip: nothing starts by itself.
    requested: Option<(Source, Depth)>,
    /// When the check under way started, for its estimate.
    started: Option<std::time::Instant>,
    /// Whether the last check was cancelled (said until another starts).
    was_cancelled: bool,
    frames: SharedFrames,
    picture_frames: SharedFrames,
    /// The picture drawn on: the clip and decoder, and the frame.
    pictures: Keyed<PictureKey, Arc<RgbaImage>>,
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

    /// Asks for a check of `source` (it starts when its clip is open).
    pub fn request(&mut self, source: Source, depth: Depth) {
        self.requested = Some((source, depth));
        self.was_cancelled = false;
        self.runs.retry();
    }

    /// Stops the check under way; nothing starts again until asked.
    pub fn cancel_check(&mut self) {
        if self.runs.running().is_some() {
            self.was_cancelled = true;
        }
        self.runs.cancel();
        self.requested = None;
        self.started = None;
    }

    /// The check under way, in words with its progress and estimate, for
    /// the status line of the other views.
    pub fn background(&self) -> Option<String> {
        let task = self.runs.running()?;
        let (done, total) = task.progress();
        Some(format!(
            "the optical check: {done} of {total} frame pairs{}",
            self.remaining(done, total)
        ))
    }

    /// ", about 1 min 20 s left" from the pace so far (nothing before the
    /// first pairs are done).
    fn remaining(&self, done: usize, total: usize) -> String {
        let Some(started) = self.started else {
            return String::new();
        };
        let elapsed = started.elapsed().as_secs_f64();
        if done < 2 || total <= done || elapsed < 1.0 {
            return format!(", {}", duration_words(elapsed));
        }
        // The fits after the matching take about a fifth of it again.
        let left = elapsed / done as f64 * (total - done) as f64 + 0.2 * elapsed;
        format!(
            ", {} so far, about {} left",
            duration_words(elapsed),
            duration_words(left)
        )
    }

    /// Takes finished work and starts the check asked for, if its clip is open.
    fn update(&mut self, ctx: &egui::Context, doc: Option<&Document>, decoder: DecoderPreference) {
        self.runs.poll();
        let Some(doc) = doc else { return };
        // A verification of the clip open before is dropped, never shown for this one.
        if self
            .runs
            .latest()
            .is_some_and(|(k, _)| k.source != doc.source || k.decoder != decoder)
        {
            self.runs.take();
        }
        if self.runs.running().is_none() {
            self.started = None;
        }
        let Some(depth) = self
            .requested
            .as_ref()
            .filter(|(s, _)| *s == doc.source)
            .map(|(_, d)| *d)
        else {
            return;
        };
        let key = VerifyKey {
            source: doc.source.clone(),
            decoder,
            depth,
        };
        let started = self.runs.want(&key, || {
            let (repaint, clip, frames) =
                (ctx.clone(), Arc::clone(&doc.clip), Arc::clone(&self.frames));
            let job = key.clone();
            Task::spawn(
                "the optical check (the decoder failed)",
                move || repaint.request_repaint(),
                move |progress| {
                    run(
                        job,
                        &clip,
                        &frames,
                        &mut |done, total| progress.set(done, total),
                        &|| progress.cancelled(),
                    )
                },
            )
        });
        if started {
            self.started = Some(std::time::Instant::now());
        }
    }

    /// The buttons that start a check, each with what it will match.
    fn start_buttons(&mut self, ui: &mut egui::Ui, doc: &Document) {
        let pairs = doc.clip.frames.len().saturating_sub(1);
        let Some(video) = doc.clip.video.as_ref() else {
            ui.label("The clip has no video: there is nothing to check the telemetry against.");
            return;
        };
        let size = format!("{}×{}", video.width, video.height);
        let current = self.verified().map(|v| v.key.depth);
        for (depth, name) in [
            (Depth::Full, "Check every frame pair"),
            (Depth::Quick, "Quick check"),
        ] {
            let n = depth.pairs(pairs);
            if depth == Depth::Quick && n >= Depth::Full.pairs(pairs) {
                continue;
            }
            let what = match depth {
                Depth::Full if n < pairs => {
                    format!("{n} of {pairs} frame pairs, in sampled windows")
                }
                Depth::Full => format!("all {pairs} frame pairs"),
                Depth::Quick => format!(
                    "{n} of {pairs} frame pairs, in {} windows",
                    job::QUICK_WINDOWS
                ),
            };
            let label = if current == Some(depth) {
                format!("{name} again")
            } else {
                name.to_owned()
            };
            ui.horizontal_wrapped(|ui| {
                if ui.button(label).clicked() {
                    self.request(doc.source.clone(), depth);
                }
                ui.label(
                    egui::RichText::new(format!("{what} of {size} decoded and matched")).small(),
                );
            });
        }
    }

    /// How to start or cancel a check; the report's words, findings, windows
    /// and mapping ranking, in a side panel.
    pub fn controls(
        &mut self,
        ui: &mut egui::Ui,
        doc: Option<&Document>,
        selected: usize,
        commands: &mut Vec<Command>,
    ) {
        ui.heading("Optical check");
        ui.label(
            "Each frame matched with the next; the gyro, under each candidate reading \
             of the telemetry, must turn one match into the other.",
        );
        ui.add_space(4.0);
        let running = self
            .runs
            .running()
            .map(|task| (task.progress(), task.fraction()));
        if let Some(((done, total), fraction)) = running {
            ui.add(
                egui::ProgressBar::new(fraction)
                    .text(format!("matching frame pairs: {done} of {total}")),
            );
            ui.horizontal_wrapped(|ui| {
                ui.label(
                    self.remaining(done, total)
                        .trim_start_matches(", ")
                        .to_owned(),
                );
                if ui.button("Cancel").clicked() {
                    self.cancel_check();
                }
            });
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(250));
        } else if let Some(doc) = doc {
            self.start_buttons(ui, doc);
        }
        if self.was_cancelled {
            ui.label("The last check was cancelled.");
        }
        if let Some(e) = self.runs.last_error().filter(|_| !self.was_cancelled) {
            ui.colored_label(theme::GAP, e);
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
        ui.horizontal_wrapped(|ui| {
            ui.label("to");
            ui.add(
                egui::TextEdit::singleline(&mut self.fix_output)
                    .hint_text("corrected.mp4")
                    .desired_width(ui.available_width().min(220.0)),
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
                } else if doc.is_none() {
                    ui.label("Open a clip with video.");
                } else {
                    ui.label(
                        "The check runs when asked (left): it decodes the clip's frames and \
                         matches each with the next, which takes a while on a long clip.",
                    );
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
        let key = (doc.source.clone(), decoder, wanted);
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
                    move |_| picture(&job, &clip, &frames),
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
            egui::ScrollArea::vertical()
                .show(ui, |ui| self.controls(ui, cx.doc, frame, cx.commands));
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
        self.cancel_check();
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
    // The legend above the plot, outside its data.
    ui.horizontal_wrapped(|ui| {
        for (name, colour) in AXES {
            ui.label(
                egui::RichText::new(format!("— gyro {name}  ● pictures {name}"))
                    .color(colour)
                    .small(),
            );
        }
    });
    let plot = Plot::new("optical rates")
        .x_axis_label("s since the first frame pair")
        .y_axis_label("deg/s");
    // Under the pointer: the frame pair nearest in time, the pictures' and
    // the gyro's rate on each axis.
    let nearest = |x: f64| {
        v.pixel_rates.iter().min_by(|a, b| {
            (seconds(a.time_us) - x)
                .abs()
                .total_cmp(&(seconds(b.time_us) - x).abs())
        })
    };
    let readout = |p: egui_plot::PlotPoint| {
        let pair = nearest(p.x)?;
        let gyro = v
            .gyro_rates
            .iter()
            .min_by(|a, b| {
                (a.0 - pair.time_us)
                    .abs()
                    .total_cmp(&(b.0 - pair.time_us).abs())
            })
            .map(|g| g.1)?;
        let axes: Vec<String> = AXES
            .iter()
            .enumerate()
            .map(|(k, (name, _))| {
                format!(
                    "{name}: pictures {}, gyro {}",
                    significant(pair.body_dps[k]),
                    significant(gyro[k])
                )
            })
            .collect();
        Some(format!(
            "frames {} to {} at {:.3} s, deg/s — {}",
            pair.frame_a + 1,
            pair.frame_a + 2,
            seconds(pair.time_us),
            axes.join("; ")
        ))
    };
    let (response, pointer) = show_with_readout(
        ui,
        plot,
        |plot| {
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
        },
        readout,
    );
    let at = pointer.filter(|_| response.clicked())?;
    nearest(at.x).map(|pair| pair.frame_a)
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
    let curve: Vec<[f64; 2]> = offset.curve.iter().map(|&(ms, c)| [ms, c]).collect();
    let plot = Plot::new("optical cost")
        .x_axis_label("gyro late by, ms")
        .y_axis_label("robust cost");
    let readout = |p: egui_plot::PlotPoint| {
        let c = value_at(&curve, p.x)?;
        Some(format!(
            "gyro {} ms late: cost {}",
            significant(p.x),
            significant(c)
        ))
    };
    let drawn = curve.clone();
    show_with_readout(
        ui,
        plot,
        |plot| {
            plot.line(Line::new("cost", PlotPoints::from(drawn)).color(AXES[2].1));
            plot.vline(VLine::new("estimate", offset.offset_ms).color(theme::CURSOR));
        },
        readout,
    );
}

/// Seconds in words: "40 s", "3 min 20 s".
fn duration_words(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        _ => format!("{} min {} s", s / 60, s % 60),
    }
}
