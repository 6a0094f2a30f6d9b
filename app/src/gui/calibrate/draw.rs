//! The frame as the calibration saw it: the selected view's picture with its
//! corners and residual vectors, or a map over the frame's cells (coverage,
//! projection 1σ, cross-validation difference) with its colour bar.

use eframe::egui::{self, Color32, Pos2, Rect, Stroke, Vec2};
use gyrolens_core::calibrate::maps::FrameMap;
use gyrolens_core::calibrate::session::SessionReport;

use super::{Calibrator, Overlay};
use crate::gui::heat::{self, Scale};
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
    // Room under the frame for the colour bar and its legend.
    let tallest = (ui.available_height() - 48.0).clamp(120.0, MAX_HEIGHT);
    let width = ui.available_width().min(tallest * w / h).max(100.0);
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
    // Logarithmic where corners were seen: 0.01 px sits apart from 0.1 px.
    let scale = Scale::of(map.values.iter().flatten().copied(), seen.is_some());
    heat::cells(painter, rect, map.grid.columns, &map.values, scale);
    if let Some(seen) = seen {
        let (cw, ch) = (
            rect.width() / map.grid.columns as f32,
            rect.height() / map.grid.rows as f32,
        );
        for (cell, n) in seen.values.iter().enumerate() {
            if n.is_some_and(|n| n > 0.0) {
                let (c, r) = (cell % map.grid.columns, cell / map.grid.columns);
                let centre = rect.min + Vec2::new((c as f32 + 0.5) * cw, (r as f32 + 0.5) * ch);
                painter.circle_filled(centre, 2.0, Color32::WHITE);
            }
        }
    }
    heat::colour_bar(ui, scale, unit);
    if seen.is_some() {
        ui.label("white dots: cells where corners were seen · grey: the fitted lens maps no direction there");
    }
}
