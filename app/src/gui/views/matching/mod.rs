//! The matching view: the sub-pixel displacements (`core::dic`) between the
//! selected frame and the next, measured on a grid off the UI thread and drawn
//! on the next frame as arrows coloured by their σ, rejected points as red
//! crosses; hovering a point shows all its numbers.

mod job;
#[cfg(test)]
mod tests;

use std::sync::Arc;

use eframe::egui::{self, Color32, Pos2, Rect, Stroke, vec2};
use gyrolens_core::dic::field::FieldPoint;
use gyrolens_core::dic::matcher::{Settings, SubPixel};
use gyrolens_core::dic::peak::Quadratic;
use gyrolens_core::dic::surface::Normalization;
use gyrolens_core::images::colormap::colormap;
use gyrolens_core::media::frames::DecoderPreference;

use self::job::{FieldKey, Measured, measure};
use super::{View, ViewContext};
use crate::gui::state::document::Document;
use crate::gui::state::frames::SharedFrames;
use crate::gui::task::{Keyed, Task};
use crate::gui::widgets::colorbar;
use crate::gui::widgets::layout;
use crate::gui::widgets::picture::{PictureView, arrow_scale};
use crate::theme;

/// How close the cursor must come to a point to pick it, screen px.
const PICK_RADIUS: f32 = 12.0;

/// The matching view's state.
pub struct Matching {
    /// Grid spacing, px.
    pub grid: usize,
    /// The matcher's settings.
    pub settings: Settings,
    /// Arrows are drawn this many times their displacement.
    pub arrow_scale: f32,
    /// Choose the arrow scale from the field (the 90th-percentile arrow half a grid step long).
    pub auto_scale: bool,
    /// The σ drawn in the brightest colour, px.
    pub sigma_full_px: f64,
    /// The grid point under the cursor (index into the field).
    pub hovered: Option<usize>,
    fields: Keyed<FieldKey, Measured>,
    /// Why no field is wanted (no clip).
    error: Option<String>,
    frames: SharedFrames,
    picture: PictureView,
}

impl Default for Matching {
    fn default() -> Self {
        Self {
            grid: 32,
            settings: Settings::default(),
            arrow_scale: 10.0,
            auto_scale: true,
            sigma_full_px: 0.05,
            hovered: None,
            fields: Keyed::default(),
            error: None,
            frames: Default::default(),
            picture: PictureView::default(),
        }
    }
}

/// The three sub-pixel methods, as the controls name them.
const METHODS: [(SubPixel, &str); 3] = [
    (SubPixel::Refined, "Refined (Gauss–Newton on intensities)"),
    (
        SubPixel::Quadratic(Quadratic::SixTerm),
        "Quadratic peak fit, six terms",
    ),
    (
        SubPixel::Quadratic(Quadratic::FiveTerm),
        "Quadratic peak fit, five terms (thesis eq. 8.1)",
    ),
];

impl Matching {
    /// The key of the field wanted now, or why there is none.
    fn wanted(
        &self,
        doc: Option<&Document>,
        frame: usize,
        decoder: DecoderPreference,
    ) -> Result<FieldKey, String> {
        let doc = doc.ok_or("no clip is open")?;
        Ok(FieldKey {
            source: doc.source.clone(),
            frame,
            decoder,
            grid: self.grid,
            settings: self.settings,
        })
    }

    /// Starts the wanted field unless it is there, on its way, or has just failed.
    fn update(
        &mut self,
        ctx: &egui::Context,
        doc: Option<&Document>,
        key: Result<FieldKey, String>,
    ) {
        self.fields.poll();
        let (key, doc) = match (key, doc) {
            (Ok(k), Some(d)) => (k, d),
            (Err(e), _) => {
                self.error = Some(e);
                return;
            }
            (Ok(_), None) => return,
        };
        self.error = None;
        let started = self.fields.want(&key, || {
            let (ctx, clip, frames) =
                (ctx.clone(), Arc::clone(&doc.clip), Arc::clone(&self.frames));
            let job = key.clone();
            Task::spawn(
                "matching (the decoder failed)",
                move || ctx.request_repaint(),
                move |_| measure(job, &clip, &frames),
            )
        });
        if started {
            self.hovered = None;
        }
    }

    /// The field measured for the wanted key (none while another is shown).
    fn measured(&self) -> Option<&Measured> {
        self.fields.latest().map(|(_, m)| m)
    }

    /// Why the wanted field failed, or why none is wanted.
    fn failure(&self) -> Option<&str> {
        self.error.as_deref().or(self.fields.last_error())
    }

    /// The field shown, once measured.
    pub fn field(&self) -> Option<&[FieldPoint]> {
        self.measured()
            .filter(|_| self.fields.last_error().is_none())
            .map(|m| &m.field[..])
    }

    /// Where a point of the picture (px) is on screen, once drawn.
    pub fn screen_position(&self, point: [f64; 2]) -> Option<Pos2> {
        Some(self.picture.placement()?.to_screen(point))
    }

    /// The controls and the numbers, in a side panel.
    pub fn controls(&mut self, ui: &mut egui::Ui, frame: usize) {
        ui.heading("Matching");
        ui.label(format!(
            "Frame {} to frame {}: where each patch of the first went in the next.",
            frame + 1,
            frame + 2
        ));
        ui.add_space(4.0);
        egui::Grid::new("matching settings")
            .num_columns(2)
            .show(ui, |ui| {
                let label = ui.label("Grid spacing");
                ui.add(egui::Slider::new(&mut self.grid, 8..=128).suffix(" px"))
                    .labelled_by(label.id);
                ui.end_row();
                let label = ui.label("Template");
                ui.add(
                    egui::Slider::new(&mut self.settings.template, 9..=61)
                        .step_by(2.0)
                        .suffix(" px"),
                )
                .labelled_by(label.id)
                .on_hover_text("side of the patch of the first frame that is searched for");
                ui.end_row();
                let label = ui.label("Search");
                ui.add(
                    egui::Slider::new(&mut self.settings.search, 2..=64)
                        .prefix("±")
                        .suffix(" px"),
                )
                .labelled_by(label.id)
                .on_hover_text("how far from where it was the patch is looked for");
                ui.end_row();
            });
        ui.label("Sub-pixel method");
        for (method, label) in METHODS {
            ui.radio_value(&mut self.settings.sub_pixel, method, label);
        }
        let mut plain = self.settings.normalization == Normalization::Plain;
        if ui
            .checkbox(&mut plain, "Plain normalized correlation (thesis eq. 7.6)")
            .on_hover_text("instead of the zero-mean form (ZNCC), which ignores gain and offset")
            .changed()
        {
            self.settings.normalization = if plain {
                Normalization::Plain
            } else {
                Normalization::ZeroMean
            };
        }
        ui.separator();
        ui.label("Drawing");
        ui.add(
            egui::Slider::new(&mut self.arrow_scale, 1.0..=100.0)
                .logarithmic(true)
                .text("arrow ×"),
        );
        ui.add(
            egui::Slider::new(&mut self.sigma_full_px, 0.002..=1.0)
                .logarithmic(true)
                .text("σ at full colour, px"),
        );
        sigma_legend(ui, self.sigma_full_px);
        ui.separator();
        self.summary(ui);
        ui.separator();
        self.readout(ui);
    }

    fn summary(&self, ui: &mut egui::Ui) {
        if let Some(e) = self.failure() {
            ui.colored_label(theme::GAP, e);
        }
        if self.fields.running().is_some() {
            ui.horizontal_wrapped(|ui| {
                ui.spinner();
                ui.label("Matching…");
            });
        }
        let Some(m) = self.measured() else { return };
        let s = &m.summary;
        // The time varies from run to run: on hover, so the view's pictures stay comparable.
        ui.label(format!("{} of {} points matched", s.matched, s.points))
            .on_hover_text(format!(
                "in {:.0} ms ({:.0} matches/s)",
                m.seconds * 1e3,
                s.points as f64 / m.seconds.max(1e-9)
            ));
        if let Some([dx, dy]) = s.median_displacement {
            ui.label(format!("median displacement ({dx:+.3}, {dy:+.3}) px"));
        }
        if let (Some(median), Some(largest)) = (s.median_sigma, s.largest_sigma) {
            ui.label(format!("σ: median {median:.4} px, largest {largest:.4} px"));
        }
        for (kind, n) in &s.rejected {
            ui.label(format!("rejected, {kind}: {n}"));
        }
        ui.label(egui::RichText::new(&m.origin).small());
    }

    fn readout(&self, ui: &mut egui::Ui) {
        let hovered = self.hovered.and_then(|i| self.measured()?.field.get(i));
        match hovered {
            Some(f) => {
                ui.label(egui::RichText::new(describe(f)).monospace());
            }
            None => {
                ui.label("Hover over a point for its numbers.");
            }
        }
    }

    /// The next frame with the field drawn on it, filling `ui`.
    pub fn view(
        &mut self,
        ui: &mut egui::Ui,
        doc: Option<&Document>,
        frame: usize,
        decoder: DecoderPreference,
    ) {
        let key = self.wanted(doc, frame, decoder);
        self.update(ui.ctx(), doc, key);
        let failed = self.failure().map(str::to_owned);
        let Some(m) = self
            .fields
            .latest()
            .map(|(_, m)| m)
            .filter(|_| failed.is_none())
        else {
            ui.centered_and_justified(|ui| {
                if self.fields.running().is_some() {
                    ui.spinner();
                } else {
                    ui.label(failed.as_deref().unwrap_or("Nothing to match yet."));
                }
            });
            return;
        };
        let shown = self
            .picture
            .show(ui, "matching frame B", &m.b, Color32::from_gray(120), None);
        let (placed, painter, response) = (shown.placement, shown.painter, shown.response);
        if self.auto_scale {
            self.arrow_scale = arrow_scale(
                m.field
                    .iter()
                    .filter_map(|f| f.result.as_ref().ok())
                    .map(|m| m.displacement[0].hypot(m.displacement[1])),
                0.5 * m.key.grid as f64,
                1000.0,
                10.0,
            );
        }
        let at = |p: [usize; 2]| placed.to_screen([p[0] as f64, p[1] as f64]);
        for f in &m.field {
            let p = at(f.point);
            match &f.result {
                Ok(found) => {
                    let colour =
                        sigma_colour(found.sigma[0].max(found.sigma[1]), self.sigma_full_px);
                    let tip = p + vec2(found.displacement[0] as f32, found.displacement[1] as f32)
                        * (self.arrow_scale * placed.scale);
                    painter.arrow(p, tip - p, Stroke::new(1.5, colour));
                    painter.circle_filled(p, 1.5, colour);
                }
                Err(_) => {
                    let d = 3.0;
                    let stroke = Stroke::new(1.5, theme::GAP);
                    painter.line_segment([p + vec2(-d, -d), p + vec2(d, d)], stroke);
                    painter.line_segment([p + vec2(-d, d), p + vec2(d, -d)], stroke);
                }
            }
        }
        let area = placed.area;
        self.hovered = response.hover_pos().and_then(|cursor| {
            m.field
                .iter()
                .enumerate()
                .map(|(i, f)| (i, at(f.point).distance(cursor)))
                .filter(|(_, d)| *d <= PICK_RADIUS)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i)
        });
        if let Some(f) = self.hovered.and_then(|i| m.field.get(i)) {
            let p = at(f.point);
            painter.circle_stroke(p, PICK_RADIUS * 0.6, Stroke::new(2.0, theme::CURSOR));
            let galley =
                painter.layout_no_wrap(describe(f), egui::FontId::monospace(12.0), Color32::WHITE);
            let mut box_at = p + vec2(14.0, 14.0);
            if box_at.x + galley.size().x > area.right() {
                box_at.x = p.x - 14.0 - galley.size().x;
            }
            if box_at.y + galley.size().y > area.bottom() {
                box_at.y = p.y - 14.0 - galley.size().y;
            }
            let frame = Rect::from_min_size(box_at, galley.size()).expand(4.0);
            painter.rect_filled(frame, 3.0, Color32::from_black_alpha(210));
            painter.galley(box_at, galley, Color32::WHITE);
        }
    }
}

impl View for Matching {
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut ViewContext<'_>) {
        let window = ui.max_rect().width();
        let frame = cx.frame();
        layout::side(egui::Panel::left("matching controls"), window, 0.34, 340.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.controls(ui, frame));
        });
        let decoder = cx.settings.decoder;
        egui::CentralPanel::default().show(ui, |ui| self.view(ui, cx.doc, frame, decoder));
    }

    fn busy(&self) -> bool {
        self.fields.running().is_some()
    }

    fn wait(&mut self) {
        self.fields.wait();
    }

    fn cancel(&mut self) {
        self.fields.cancel();
    }
}

/// The colour of a match of σ `sigma` px when `full` px is the brightest: the
/// upper 70 % of the colour map, whose dark end would vanish on a dark picture.
fn sigma_colour(sigma: f64, full: f64) -> Color32 {
    let [r, g, b] = colormap(0.3 + 0.7 * (sigma / full.max(1e-12)).clamp(0.0, 1.0));
    Color32::from_rgb(r, g, b)
}

/// All the numbers of one grid point, or why it was rejected.
fn describe(f: &FieldPoint) -> String {
    let [x, y] = f.point;
    match &f.result {
        Ok(m) => {
            let rho = m.covariance[0][1] / (m.sigma[0] * m.sigma[1]).max(1e-300);
            format!(
                "point    ({x}, {y}) px\n\
                 d        ({:+.4}, {:+.4}) px\n\
                 σ        ({:.4}, {:.4}) px, ρ {rho:+.2}\n\
                 ZNCC     {:.4}\n\
                 ratio    {:.2} (peak / next peak)\n\
                 texture  {:.1} (levels/px)²",
                m.displacement[0],
                m.displacement[1],
                m.sigma[0],
                m.sigma[1],
                m.correlation,
                m.peak_ratio,
                m.texture
            )
        }
        Err(e) => format!("point    ({x}, {y}) px\nrejected: {e}"),
    }
}

/// A colour bar from σ = 0 to `full` px.
fn sigma_legend(ui: &mut egui::Ui, full: f64) {
    let (rect, _) = ui.allocate_exact_size(
        vec2(ui.available_width().min(260.0), 12.0),
        egui::Sense::hover(),
    );
    colorbar::paint(&ui.painter_at(rect), rect, |t| sigma_colour(t * full, full));
    ui.horizontal_wrapped(|ui| {
        ui.label("σ 0 px");
        ui.label(format!("… {full:.3} px and more; red ×: rejected"));
    });
}
