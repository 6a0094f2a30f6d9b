//! The optical check view: the telemetry against the pixels (`core::verify`),
//! run in the background with its progress. The gyro's rate beside the rate
//! each frame pair measures, per axis, on the clip's time (s since the first
//! frame); the cost against the time offset; the ranked IMU mappings; the
//! per-window offsets (a click selects the window's first frame); the
//! report's words and findings; and the matches of the selected frame and the
//! next drawn on the next, coloured by how far the fitted model misses them.

mod job;
#[cfg(test)]
mod tests;

use std::sync::Arc;

use eframe::egui::{self, Color32, Rect, Sense, Stroke, pos2, vec2};
use egui_plot::{Legend, Line, Plot, PlotPoints, Points, VLine};
use gyrolens_core::image::colormap;
use gyrolens_core::picture::DecoderPreference;

use self::job::{Job, PictureJob, Verified, VerifyKey};
use super::document::Document;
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
    verified: Option<Verified>,
    job: Option<Job>,
    error: Option<String>,
    failed: Option<VerifyKey>,
    frames: super::frames::SharedFrames,
    picture_frames: super::frames::SharedFrames,
    /// The picture drawn on: what it is of, which frame, its texture and size.
    picture: Option<(VerifyKey, usize, egui::TextureHandle, [u32; 2])>,
    picture_job: Option<PictureJob>,
}

impl Optical {
    /// Whether a verification or a picture is on its way.
    pub fn busy(&self) -> bool {
        self.job.is_some() || self.picture_job.is_some()
    }

    /// Waits for the verification under way (tests, headless rendering).
    pub fn wait_for_report(&mut self) {
        if let Some(job) = &self.job {
            let result = job.wait();
            self.finish(result);
        }
    }

    /// The finished verification.
    pub fn verified(&self) -> Option<&Verified> {
        self.verified.as_ref()
    }

    fn finish(&mut self, result: Result<Verified, String>) {
        let Some(job) = self.job.take() else { return };
        match result {
            Ok(v) => {
                self.verified = Some(v);
                self.error = None;
                self.failed = None;
            }
            Err(e) => {
                self.verified = None;
                self.error = Some(e);
                self.failed = Some(job.key);
            }
        }
    }

    /// Takes finished work and starts what the document wants.
    fn update(&mut self, ctx: &egui::Context, doc: Option<&Document>, decoder: DecoderPreference) {
        if let Some(result) = self.job.as_ref().and_then(Job::poll) {
            self.finish(result);
        }
        let Some(doc) = doc else { return };
        let key = VerifyKey {
            source: doc.source.clone(),
            decoder,
        };
        // A verification of the clip open before is dropped, never shown for this one.
        if self.verified.as_ref().is_some_and(|v| v.key != key) {
            self.verified = None;
        }
        let have = self.verified.is_some();
        let running = self.job.as_ref().is_some_and(|j| j.key == key);
        if !have && !running && self.job.is_none() && self.failed.as_ref() != Some(&key) {
            let repaint = ctx.clone();
            self.error = None;
            self.job = Some(Job::start(
                key,
                Arc::clone(&doc.clip),
                Arc::clone(&self.frames),
                move || repaint.request_repaint(),
            ));
        }
    }

    /// The report's words, findings, windows and mapping ranking, in a side panel.
    pub fn controls(&mut self, ui: &mut egui::Ui, selected: &mut usize) {
        ui.heading("Optical check");
        ui.label(
            "Each frame matched with the next; the gyro, under each candidate reading \
             of the telemetry, must turn one match into the other.",
        );
        ui.add_space(4.0);
        if let Some(job) = &self.job {
            let (done, total) = job.progress();
            let fraction = if total > 0 {
                done as f32 / total as f32
            } else {
                0.0
            };
            ui.add(
                egui::ProgressBar::new(fraction)
                    .text(format!("matching frame pairs: {done} of {total}")),
            );
        }
        if let Some(e) = &self.error {
            ui.colored_label(theme::GAP, e);
            if ui.button("Try again").clicked() {
                self.failed = None;
            }
        }
        let Some(v) = &self.verified else { return };
        ui.separator();
        for f in &v.findings {
            ui.horizontal_wrapped(|ui| {
                ui.colored_label(theme::severity(f.severity), f.code);
                ui.label(&f.message);
            });
        }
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
                    let chosen = (w.first_frame - 1..w.last_frame).contains(selected);
                    if ui.selectable_label(chosen, label).clicked() {
                        *selected = w.first_frame - 1;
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

    /// The matches of the selected frame above, the rates and the cost curve below.
    pub fn view(
        &mut self,
        ui: &mut egui::Ui,
        doc: Option<&Document>,
        selected: &mut usize,
        decoder: DecoderPreference,
    ) {
        self.update(ui.ctx(), doc, decoder);
        if self.verified.is_none() {
            ui.centered_and_justified(|ui| {
                if self.job.is_some() {
                    ui.spinner();
                } else {
                    ui.label(self.error.as_deref().unwrap_or("Open a clip with video."));
                }
            });
            return;
        }
        let height = ui.available_height();
        ui.allocate_ui(vec2(ui.available_width(), height * 0.5), |ui| {
            self.matches(ui, doc, *selected, decoder);
        });
        let Some(v) = &self.verified else { return };
        ui.columns(2, |columns| {
            rates_plot(&mut columns[0], v, selected);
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
        let key = VerifyKey {
            source: doc.source.clone(),
            decoder,
        };
        if let Some(picture) = self.picture_job.as_ref().and_then(PictureJob::take)
            && let Some(job) = self.picture_job.take()
        {
            match picture {
                Ok(image) => {
                    let colour = egui::ColorImage::from_rgba_unmultiplied(
                        [image.width as usize, image.height as usize],
                        &image.data,
                    );
                    let texture = ui.ctx().load_texture(
                        "optical frame",
                        colour,
                        egui::TextureOptions::LINEAR,
                    );
                    self.picture = Some((job.key, job.frame, texture, [image.width, image.height]));
                }
                Err(e) => self.error = Some(e),
            }
        }
        let shown = self
            .picture
            .as_ref()
            .is_some_and(|p| p.0 == key && p.1 == wanted);
        if !shown && self.picture_job.is_none() && wanted < doc.clip.frames.len() {
            let repaint = ui.ctx().clone();
            self.picture_job = Some(PictureJob::start(
                &key,
                Arc::clone(&doc.clip),
                Arc::clone(&self.picture_frames),
                wanted,
                move || repaint.request_repaint(),
            ));
        }
        // Only the open clip's picture of this frame, never a previous clip's.
        let picture = self
            .picture
            .as_ref()
            .filter(|p| p.0 == key && p.1 == wanted);
        let (Some(v), Some((_, _, texture, [w, h]))) = (&self.verified, picture) else {
            ui.centered_and_justified(|ui| ui.spinner());
            return;
        };
        let (w, h) = (*w as f32, *h as f32);
        let (area, _) = ui.allocate_exact_size(ui.available_size(), Sense::hover());
        let fit = (area.width() / w).min(area.height() / h).max(1e-6);
        let rect = Rect::from_center_size(area.center(), vec2(w, h) * fit);
        let painter = ui.painter_at(area);
        painter.rect_filled(area, 0.0, Color32::from_gray(30));
        painter.image(
            texture.id(),
            rect,
            Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
            Color32::from_gray(110),
        );
        let offset_us = v.report.offset.as_ref().map_or(0.0, |o| o.offset_ms * 1e3);
        let evidence = &v.report.evidence;
        let pair: Vec<_> = evidence
            .observations
            .iter()
            .filter(|o| o.frame_a == selected)
            .collect();
        let scale = arrow_scale(&pair, w.max(h));
        let at = |p: [f64; 2]| rect.min + vec2(p[0] as f32 + 0.5, p[1] as f32 + 0.5) * fit;
        for o in &pair {
            let colour = match evidence.distance(o, offset_us) {
                Some(d) => {
                    let [r, g, b] = colormap((d / RESIDUAL_FULL).clamp(0.0, 1.0));
                    Color32::from_rgb(r, g, b)
                }
                None => theme::GAP,
            };
            let (a, b) = (at(o.seen[0]), at(o.seen[1]));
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
        residual_legend(&painter, area);
    }
}

/// A colour bar of the residual, 0 to [`RESIDUAL_FULL`] σ, at the bottom left of `area`.
fn residual_legend(painter: &egui::Painter, area: Rect) {
    let bar = Rect::from_min_size(area.left_bottom() + vec2(8.0, -22.0), vec2(180.0, 10.0));
    let steps = 30;
    for i in 0..steps {
        let t = i as f64 / (steps - 1) as f64;
        let [r, g, b] = colormap(t);
        let x = |k: usize| bar.left() + bar.width() * k as f32 / steps as f32;
        painter.rect_filled(
            Rect::from_min_max(pos2(x(i), bar.top()), pos2(x(i + 1), bar.bottom())),
            0.0,
            Color32::from_rgb(r, g, b),
        );
    }
    for (t, label) in [
        (0.0, "0 σ".to_owned()),
        (1.0, format!("{RESIDUAL_FULL:.0} σ")),
    ] {
        painter.text(
            pos2(bar.left() + bar.width() * t, bar.top() - 2.0),
            egui::Align2::CENTER_BOTTOM,
            label,
            egui::FontId::proportional(11.0),
            Color32::WHITE,
        );
    }
}

/// The arrow scale that draws the 90th-percentile displacement 4 % of the picture long.
fn arrow_scale(pair: &[&gyrolens_core::verify::observe::Observation], side: f32) -> f32 {
    let mut lengths: Vec<f64> = pair
        .iter()
        .map(|o| (o.seen[1][0] - o.seen[0][0]).hypot(o.seen[1][1] - o.seen[0][1]))
        .collect();
    lengths.sort_by(f64::total_cmp);
    let Some(&p90) = lengths.get(lengths.len() * 9 / 10) else {
        return 1.0;
    };
    (0.04 * f64::from(side) / p90.max(1e-3)).clamp(1.0, 200.0) as f32
}

/// The gyro's rate (lines) and the pictures' (points) per axis against the
/// clip's time; a click selects the frame pair nearest.
fn rates_plot(ui: &mut egui::Ui, v: &Verified, selected: &mut usize) {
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
        .find(|r| r.frame_a == *selected)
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
    if response.response.clicked()
        && let Some(at) = response.inner
        && let Some(nearest) = v.pixel_rates.iter().min_by(|a, b| {
            (seconds(a.time_us) - at.x)
                .abs()
                .total_cmp(&(seconds(b.time_us) - at.x).abs())
        })
    {
        *selected = nearest.frame_a;
    }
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
