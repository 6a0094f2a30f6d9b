//! The frame as the calibration saw it: the selected view's picture with its
//! corners and residual vectors, or a map over the frame's cells (coverage,
//! projection 1σ, cross-validation difference) with its colour bar.

use eframe::egui::{self, Color32, Pos2, Rect, Stroke, Vec2};
use gyrolens_core::calibrate::maps::FrameMap;
use gyrolens_core::calibrate::session::SessionReport;
use gyrolens_core::image::colormap;

use super::{Calibrator, Overlay};
use crate::theme;

/// The tallest the frame is drawn, points.
const MAX_HEIGHT: f32 = 520.0;

/// Draws the frame with the calibrator's overlay.
pub fn frame(
    ui: &mut egui::Ui,
    report: &SessionReport,
    calibrator: &Calibrator,
    picture: Option<&egui::TextureHandle>,
) {
    let [w, h] = report.size.map(|v| v.max(1) as f32);
    let width = ui.available_width().min(MAX_HEIGHT * w / h).max(100.0);
    let (rect, _) = ui.allocate_exact_size(Vec2::new(width, width * h / w), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    let scale = rect.width() / w;
    let at = |px: [f64; 2]| rect.min + Vec2::new(px[0] as f32, px[1] as f32) * scale;
    painter.rect_filled(rect, 0.0, Color32::from_gray(30));
    match calibrator.overlay {
        Overlay::Residuals => {
            if let Some(t) = picture {
                let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
                painter.image(t.id(), rect, uv, Color32::from_gray(170));
            }
            residuals(ui, &painter, report, calibrator, &at);
        }
        Overlay::Coverage => {
            let map = &report.coverage;
            cells(ui, &painter, rect, map, None, "corners in a cell");
        }
        Overlay::Uncertainty => match report.exported() {
            Some(f) => cells(
                ui,
                &painter,
                rect,
                &f.uncertainty,
                Some(&report.coverage),
                "px, projection 1σ",
            ),
            None => no_map(&painter, rect, "no lens was fitted"),
        },
        Overlay::CrossValidation => match &report.cross_validation {
            Ok(cv) => cells(
                ui,
                &painter,
                rect,
                &cv.difference,
                Some(&report.coverage),
                "px between the halves",
            ),
            Err(why) => no_map(&painter, rect, why),
        },
    }
}

/// A message where the map would be.
fn no_map(painter: &egui::Painter, rect: Rect, why: &str) {
    painter.text(
        rect.center(),
        egui::Align2::CENTER_CENTER,
        why,
        egui::FontId::proportional(14.0),
        Color32::LIGHT_GRAY,
    );
}

/// The selected view's corners, each with its residual vector drawn
/// `residual_scale` times longer (outliers in red), and the legend.
fn residuals(
    ui: &mut egui::Ui,
    painter: &egui::Painter,
    report: &SessionReport,
    calibrator: &Calibrator,
    at: &dyn Fn([f64; 2]) -> Pos2,
) {
    let k = calibrator.selected;
    let Some(view) = report.views.get(k) else {
        return;
    };
    let fit = report.exported();
    match fit {
        Some(f) => {
            for r in f.calibration.residuals.iter().filter(|r| r.view == k) {
                let colour = if r.outlier { theme::GAP } else { theme::CURSOR };
                let from = at(r.seen);
                painter.circle_filled(from, 2.0, colour);
                let s = calibrator.residual_scale;
                if r.error.iter().all(|e| e.is_finite()) {
                    let to = at([r.seen[0] + s * r.error[0], r.seen[1] + s * r.error[1]]);
                    painter.line_segment([from, to], Stroke::new(1.5, colour));
                }
            }
        }
        None => {
            for c in &view.corners {
                painter.circle_filled(at(c.corner.position), 2.0, theme::CURSOR);
            }
        }
    }
    for t in &view.turned_down {
        painter.circle_stroke(at(t.detected), 4.0, Stroke::new(1.0, theme::GAP));
    }
    let rms = fit
        .and_then(|f| f.calibration.views.get(k))
        .map_or(String::new(), |v| format!(", rms {:.4} px", v.rms_px));
    ui.label(format!(
        "view {} of {}: {} corners{rms}; residual vectors ×{:.0} (yellow; red: outliers; red rings: corners refinement turned down)",
        k + 1,
        report.views.len(),
        view.corners.len(),
        calibrator.residual_scale
    ));
}

/// A map's colour scale: linear from 0, or logarithmic between the values'
/// 5th and 95th percentiles (so a few cells far past the corners do not
/// flatten the rest, and 0.01 px sits apart from 0.1 px).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Scale {
    low: f64,
    high: f64,
    log: bool,
}

impl Scale {
    /// The scale of `map`.
    fn of(map: &FrameMap, log: bool) -> Self {
        let mut v: Vec<f64> = map
            .values
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite() && (!log || *v > 0.0))
            .collect();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        if v.is_empty() {
            return Self {
                low: 0.0,
                high: 1.0,
                log,
            };
        }
        let high = at(0.95).max(1e-12);
        let low = if log { at(0.05).min(high / 10.0) } else { 0.0 };
        Self { low, high, log }
    }

    /// Where `v` falls, 0–1.
    fn place(&self, v: f64) -> f64 {
        if self.log {
            (v.max(1e-300).ln() - self.low.ln()) / (self.high.ln() - self.low.ln())
        } else {
            (v - self.low) / (self.high - self.low)
        }
    }
}

/// Each cell in its colour (grey where it has no value), a dot in the cells
/// `seen` marks (which also makes the scale logarithmic), and the colour bar
/// with `unit` under the frame.
fn cells(
    ui: &mut egui::Ui,
    painter: &egui::Painter,
    rect: Rect,
    map: &FrameMap,
    seen: Option<&FrameMap>,
    unit: &str,
) {
    let scale = Scale::of(map, seen.is_some());
    let (cw, ch) = (
        rect.width() / map.grid.columns as f32,
        rect.height() / map.grid.rows as f32,
    );
    for (cell, value) in map.values.iter().enumerate() {
        let (c, r) = (cell % map.grid.columns, cell / map.grid.columns);
        let min = rect.min + Vec2::new(c as f32 * cw, r as f32 * ch);
        let cell_rect = Rect::from_min_size(min, Vec2::new(cw, ch)).shrink(0.5);
        let colour = match value {
            Some(v) if v.is_finite() => {
                let [r, g, b] = colormap(scale.place(*v));
                Color32::from_rgb(r, g, b)
            }
            _ => Color32::from_gray(60),
        };
        painter.rect_filled(cell_rect, 0.0, colour);
        if seen.is_some_and(|s| s.values[cell].is_some_and(|n| n > 0.0)) {
            painter.circle_filled(cell_rect.center(), 2.0, Color32::WHITE);
        }
    }
    colour_bar(ui, scale, unit, seen.is_some());
}

/// A horizontal colour bar over `scale` (values past its ends drawn as its ends).
fn colour_bar(ui: &mut egui::Ui, scale: Scale, unit: &str, dots: bool) {
    ui.horizontal_wrapped(|ui| {
        ui.label(if scale.log {
            format!("≤ {:.4}", scale.low)
        } else {
            "0".to_owned()
        });
        let (rect, _) = ui.allocate_exact_size(Vec2::new(200.0, 14.0), egui::Sense::hover());
        let steps = 50;
        for k in 0..steps {
            let t = k as f64 / (steps - 1) as f64;
            let [r, g, b] = colormap(t);
            let x0 = rect.min.x + rect.width() * k as f32 / steps as f32;
            let piece = Rect::from_min_max(
                Pos2::new(x0, rect.min.y),
                Pos2::new(x0 + rect.width() / steps as f32 + 0.5, rect.max.y),
            );
            ui.painter()
                .rect_filled(piece, 0.0, Color32::from_rgb(r, g, b));
        }
        let kind = if scale.log { "logarithmic" } else { "linear" };
        ui.label(format!("≥ {:.4} {unit} ({kind})", scale.high));
        if dots {
            ui.label("· white dots: cells where corners were seen · grey: the fitted lens maps no direction there");
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrolens_core::calibrate::maps::FrameGrid;

    #[test]
    fn the_log_scale_spans_the_middle_of_the_values_and_places_them_in_order() {
        let grid = FrameGrid::new([100, 100], 10);
        let map = FrameMap::at_centres(grid, |p| Some(10f64.powf(p[0] / 25.0 - 2.0)));
        let scale = Scale::of(&map, true);
        assert!(
            scale.low > 0.0 && scale.high > 10.0 * scale.low,
            "{scale:?}"
        );
        assert!(scale.place(scale.low).abs() < 1e-9);
        assert!((scale.place(scale.high) - 1.0).abs() < 1e-9);
        assert!(scale.place(0.1) < scale.place(1.0));
        let linear = Scale::of(&map, false);
        assert_eq!(linear.low, 0.0);
        let empty = FrameMap::at_centres(grid, |_| None);
        assert_eq!(Scale::of(&empty, true).high, 1.0);
    }
}
