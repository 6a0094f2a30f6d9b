//! The matching view: the sub-pixel displacements (`core::dic`) between the
//! selected frame and the next, measured on a grid off the UI thread and drawn
//! on the next frame as arrows coloured by their σ, rejected points as red
//! crosses; hovering a point shows all its numbers.

mod job;
#[cfg(test)]
mod tests;

use std::sync::Arc;

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Stroke, pos2, vec2};
use gyrolens_core::dic::field::FieldPoint;
use gyrolens_core::dic::matcher::{Settings, SubPixel};
use gyrolens_core::dic::peak::Quadratic;
use gyrolens_core::dic::surface::Normalization;
use gyrolens_core::image::colormap;
use gyrolens_core::picture::DecoderPreference;

use self::job::{FieldKey, Job, Measured};
use super::document::Document;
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
    measured: Option<Measured>,
    job: Option<Job>,
    error: Option<String>,
    failed: Option<FieldKey>,
    frames: super::frames::SharedFrames,
    texture: Option<egui::TextureHandle>,
    /// Where the picture was drawn: its rect on screen and picture px per screen px.
    placement: Option<(Rect, f32)>,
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
            measured: None,
            job: None,
            error: None,
            failed: None,
            frames: Default::default(),
            texture: None,
            placement: None,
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

    /// Takes a finished field and starts the wanted one unless it is there, on
    /// its way, or has just failed.
    fn update(
        &mut self,
        ctx: &egui::Context,
        doc: Option<&Document>,
        key: Result<FieldKey, String>,
    ) {
        if let Some(result) = self.job.as_ref().and_then(Job::poll) {
            self.finish(ctx, result);
        }
        let (key, doc) = match (key, doc) {
            (Ok(k), Some(d)) => (k, d),
            (Err(e), _) => {
                self.error = Some(e);
                return;
            }
            (Ok(_), None) => return,
        };
        let have = self.measured.as_ref().is_some_and(|m| m.key == key);
        if !have && self.job.is_none() && self.failed.as_ref() != Some(&key) {
            let ctx = ctx.clone();
            self.error = None;
            self.job = Some(Job::start(
                key,
                Arc::clone(&doc.clip),
                Arc::clone(&self.frames),
                move || ctx.request_repaint(),
            ));
        }
    }

    fn finish(&mut self, ctx: &egui::Context, result: Result<Measured, String>) {
        let Some(job) = self.job.take() else { return };
        match result {
            Ok(m) => {
                let image = egui::ColorImage::from_rgba_unmultiplied(
                    [m.b.width as usize, m.b.height as usize],
                    &m.b.data,
                );
                self.texture =
                    Some(ctx.load_texture("matching frame B", image, egui::TextureOptions::LINEAR));
                self.measured = Some(m);
                self.hovered = None;
                self.error = None;
                self.failed = None;
            }
            Err(e) => {
                self.measured = None;
                self.texture = None;
                self.error = Some(e);
                self.failed = Some(job.key);
            }
        }
    }

    /// Whether a field is being measured.
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Waits until the field being measured is there (tests, headless rendering).
    pub fn wait_for_field(&mut self, ctx: &egui::Context) {
        if let Some(job) = &self.job {
            let result = job.wait();
            self.finish(ctx, result);
        }
    }

    /// The field shown, once measured.
    pub fn field(&self) -> Option<&[FieldPoint]> {
        self.measured.as_ref().map(|m| &m.field[..])
    }

    /// Where a point of the picture (px) is on screen, once drawn.
    pub fn screen_position(&self, point: [f64; 2]) -> Option<Pos2> {
        let (rect, scale) = self.placement?;
        Some(rect.min + vec2(point[0] as f32 + 0.5, point[1] as f32 + 0.5) / scale)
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
        if let Some(e) = &self.error {
            ui.colored_label(theme::GAP, e);
        }
        if self.job.is_some() {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("Matching…");
            });
        }
        let Some(m) = &self.measured else { return };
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
        let hovered = self
            .hovered
            .and_then(|i| self.measured.as_ref()?.field.get(i));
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
        let (Some(m), Some(texture)) = (&self.measured, &self.texture) else {
            ui.centered_and_justified(|ui| {
                if self.job.is_some() {
                    ui.spinner();
                } else {
                    ui.label(self.error.as_deref().unwrap_or("Nothing to match yet."));
                }
            });
            self.placement = None;
            return;
        };
        let (w, h) = (m.b.width as f32, m.b.height as f32);
        let (area, response) = ui.allocate_exact_size(ui.available_size(), Sense::hover());
        let fit = (area.width() / w).min(area.height() / h).max(1e-6);
        let rect = Rect::from_center_size(area.center(), vec2(w, h) * fit);
        let painter = ui.painter_at(area);
        painter.rect_filled(area, 0.0, Color32::from_gray(30));
        painter.image(
            texture.id(),
            rect,
            Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
            Color32::from_gray(120),
        );
        self.placement = Some((rect, 1.0 / fit));
        if self.auto_scale {
            self.arrow_scale = auto_arrow_scale(&m.field, m.key.grid);
        }
        let at = |p: [f64; 2]| rect.min + vec2(p[0] as f32 + 0.5, p[1] as f32 + 0.5) * fit;
        for f in &m.field {
            let p = at([f.point[0] as f64, f.point[1] as f64]);
            match &f.result {
                Ok(found) => {
                    let colour =
                        sigma_colour(found.sigma[0].max(found.sigma[1]), self.sigma_full_px);
                    let tip = p + vec2(found.displacement[0] as f32, found.displacement[1] as f32)
                        * (self.arrow_scale * fit);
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
        self.hovered = response.hover_pos().and_then(|cursor| {
            m.field
                .iter()
                .enumerate()
                .map(|(i, f)| {
                    (
                        i,
                        at([f.point[0] as f64, f.point[1] as f64]).distance(cursor),
                    )
                })
                .filter(|(_, d)| *d <= PICK_RADIUS)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i)
        });
        if let Some(f) = self.hovered.and_then(|i| m.field.get(i)) {
            let p = at([f.point[0] as f64, f.point[1] as f64]);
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

/// The colour of a match of σ `sigma` px when `full` px is the brightest: the
/// upper 70 % of the colour map, whose dark end would vanish on a dark picture.
fn sigma_colour(sigma: f64, full: f64) -> Color32 {
    let [r, g, b] = colormap(0.3 + 0.7 * (sigma / full.max(1e-12)).clamp(0.0, 1.0));
    Color32::from_rgb(r, g, b)
}

/// The arrow scale that draws the 90th-percentile displacement half a grid step long.
fn auto_arrow_scale(field: &[FieldPoint], grid: usize) -> f32 {
    let mut lengths: Vec<f64> = field
        .iter()
        .filter_map(|f| f.result.as_ref().ok())
        .map(|m| m.displacement[0].hypot(m.displacement[1]))
        .collect();
    lengths.sort_by(f64::total_cmp);
    let Some(&p90) = lengths.get(lengths.len() * 9 / 10) else {
        return 10.0;
    };
    (0.5 * grid as f64 / p90.max(1e-3)).clamp(1.0, 1000.0) as f32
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
    let (rect, _) =
        ui.allocate_exact_size(vec2(ui.available_width().min(260.0), 12.0), Sense::hover());
    let painter = ui.painter_at(rect);
    let steps = 32;
    for i in 0..steps {
        let t = i as f64 / (steps - 1) as f64;
        let colour = sigma_colour(t * full, full);
        let x0 = rect.left() + rect.width() * i as f32 / steps as f32;
        let x1 = rect.left() + rect.width() * (i + 1) as f32 / steps as f32;
        painter.rect_filled(
            Rect::from_min_max(pos2(x0, rect.top()), pos2(x1, rect.bottom())),
            0.0,
            colour,
        );
    }
    ui.horizontal(|ui| {
        ui.label("σ 0 px");
        ui.label(format!("… {full:.3} px and more; red ×: rejected"));
    });
}
