//! The frame as the calibration saw it: the selected view's picture with its
//! corners and residual vectors, or a map over the frame's cells (coverage,
//! projection 1σ, cross-validation difference) with its colour bar.

use std::sync::Arc;

use eframe::egui::{self, Color32, Rect, Stroke, Vec2};
use gyrolens_core::calibrate::maps::FrameMap;
use gyrolens_core::calibrate::session::SessionReport;
use gyrolens_core::images::rgba::RgbaImage;

use super::Overlay;
use crate::gui::widgets::heat::{self, Scale};
use crate::gui::widgets::picture::{PictureView, Placement};
use crate::theme;

/// What the frame is drawn with.
pub struct Drawing<'a> {
    /// The overlay.
    pub overlay: Overlay,
    /// The selected view (position among the views fitted).
    pub selected: usize,
    /// How many times longer the residual vectors are drawn.
    pub residual_scale: f64,
    /// The selected view's picture, once read.
    pub image: Option<&'a Arc<RgbaImage>>,
}

/// The tallest the frame is drawn, points.
const MAX_HEIGHT: f32 = 520.0;

/// Draws the frame with the calibrator's overlay; the view's picture
/// through `picture` (zoom and pan), the maps over the frame's cells.
pub fn frame(
    ui: &mut egui::Ui,
    report: &SessionReport,
    drawing: &Drawing<'_>,
    picture: &mut PictureView,
) {
    let [w, h] = report.size.map(|v| v.max(1) as f32);
    // Room under the frame for the colour bar and its legend.
    let tallest = (ui.available_height() - 48.0).clamp(120.0, MAX_HEIGHT);
    let width = ui.available_width().min(tallest * w / h).max(100.0);
    let size = Vec2::new(width, width * h / w);
    if drawing.overlay == Overlay::Residuals {
        let shown = match drawing.image {
            Some(image) => picture.show(
                ui,
                "calibration view",
                image,
                Color32::from_gray(170),
                Some(size),
            ),
            None => {
                let (rect, response) = ui.allocate_exact_size(size, egui::Sense::hover());
                let painter = ui.painter_at(rect);
                painter.rect_filled(rect, 0.0, Color32::from_gray(30));
                crate::gui::widgets::picture::Shown {
                    response,
                    placement: Placement::fit(rect, [w, h]),
                    painter,
                }
            }
        };
        residuals(ui, &shown.painter, report, drawing, &shown.placement);
        return;
    }
    // The maps with pixel axes round them and the value under the pointer,
    // as the lens comparison's map has.
    let map_size = size * ((size.x - heat::AXIS_ROOM.x).max(60.0) / size.x);
    let (rect, response) = ui.allocate_exact_size(
        map_size + heat::AXIS_ROOM + Vec2::new(0.0, heat::AXIS_TOP),
        egui::Sense::hover(),
    );
    let map_rect = Rect::from_min_max(
        rect.min + Vec2::new(heat::AXIS_ROOM.x, heat::AXIS_TOP),
        rect.max - Vec2::new(0.0, heat::AXIS_ROOM.y),
    );
    let painter = ui.painter_at(rect);
    painter.rect_filled(map_rect, 0.0, Color32::from_gray(30));
    let frame_size = report.size.map(|v| f64::from(v.max(1)));
    heat::pixel_axes(&painter, map_rect, frame_size);
    let shown = match drawing.overlay {
        Overlay::Residuals => None,
        Overlay::Coverage => Some((&report.coverage, None, "corners in a cell")),
        Overlay::Uncertainty => match report.exported() {
            Some(f) => Some((&f.uncertainty, Some(&report.coverage), "px, projection 1σ")),
            None => {
                no_map(&painter, map_rect, "no lens was fitted");
                None
            }
        },
        Overlay::CrossValidation => match &report.cross_validation {
            Ok(cv) => Some((
                &cv.aligned,
                Some(&report.coverage),
                "px between the halves (frames aligned)",
            )),
            Err(why) => {
                no_map(&painter, map_rect, why);
                None
            }
        },
    };
    let Some((map, seen, unit)) = shown else {
        return;
    };
    cells(ui, &painter, map_rect, map, seen, unit);
    if let Some(p) = response.hover_pos().filter(|p| map_rect.contains(*p)) {
        response.on_hover_text_at_pointer(value_under(map, map_rect, p, frame_size, unit));
    }
}

/// "at (x, y) px: value unit" for the cell of `map` under `pointer` in `rect`.
fn value_under(
    map: &FrameMap,
    rect: Rect,
    pointer: egui::Pos2,
    size: [f64; 2],
    unit: &str,
) -> String {
    let u = ((pointer - rect.min) / rect.size()).clamp(Vec2::ZERO, Vec2::splat(0.999));
    let (columns, rows) = (map.grid.columns.max(1), map.grid.rows.max(1));
    let (c, r) = (
        (u.x * columns as f32) as usize,
        (u.y * rows as f32) as usize,
    );
    let value = map.values.get(r * columns + c).copied().flatten();
    format!(
        "at ({:.0}, {:.0}) px: {}",
        f64::from(u.x) * size[0],
        f64::from(u.y) * size[1],
        value.map_or_else(
            || "no value here".to_owned(),
            |v| format!("{} {unit}", heat::value_text(v))
        )
    )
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
    drawing: &Drawing<'_>,
    placed: &Placement,
) {
    let at = |p: [f64; 2]| placed.to_screen(p);
    let k = drawing.selected;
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
                let s = drawing.residual_scale;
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
        drawing.residual_scale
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
