//! Colour bars: the key to every colour-coded overlay (heat maps, the
//! matcher's σ, the optical check's residuals), drawn one way.

use eframe::egui::{self, Color32, Pos2, Rect, Vec2};

/// How many pieces a bar is drawn in.
const PIECES: usize = 48;

/// Paints the colours `colour(t)` for t from 0 (left) to 1 (right) over `rect`.
pub fn paint(painter: &egui::Painter, rect: Rect, colour: impl Fn(f64) -> Color32) {
    for k in 0..PIECES {
        let t = k as f64 / (PIECES - 1) as f64;
        let x0 = rect.min.x + rect.width() * k as f32 / PIECES as f32;
        // Abutting pieces overlap by a hair so no seams show.
        let piece = Rect::from_min_max(
            Pos2::new(x0, rect.min.y),
            Pos2::new(x0 + rect.width() / PIECES as f32 + 0.5, rect.max.y),
        );
        painter.rect_filled(piece, 0.0, colour(t));
    }
}

/// A bar `width` points wide in a row of `ui`, `low` written before it and
/// `high` after it.
pub fn bar(ui: &mut egui::Ui, width: f32, colour: impl Fn(f64) -> Color32, low: &str, high: &str) {
    ui.horizontal_wrapped(|ui| {
        ui.label(low);
        let (rect, _) = ui.allocate_exact_size(Vec2::new(width, 14.0), egui::Sense::hover());
        paint(ui.painter(), rect, colour);
        ui.label(high);
    });
}

/// A bar painted over a picture at `rect`, its ends labelled above it in white.
pub fn overlay(
    painter: &egui::Painter,
    rect: Rect,
    colour: impl Fn(f64) -> Color32,
    low: &str,
    high: &str,
) {
    paint(painter, rect, colour);
    for (t, label) in [(0.0, low), (1.0, high)] {
        painter.text(
            Pos2::new(rect.left() + rect.width() * t, rect.top() - 2.0),
            egui::Align2::CENTER_BOTTOM,
            label,
            egui::FontId::proportional(11.0),
            Color32::WHITE,
        );
    }
}
