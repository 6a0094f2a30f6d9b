//! What every plot of the app shares: which axes the mouse moves, labelled
//! ticks, and a value under the pointer and how it is written.

use eframe::egui;
use egui_plot::{Plot, PlotPoint, PlotUi};

use super::ticks;

/// What the mouse moves on a timeline: time alone. The plain wheel scrolls
/// the column (a vertical scroll is not the plot's), Shift+wheel (a horizontal
/// scroll) pans time, Ctrl+wheel zooms it, and the value axis follows the
/// data shown.
pub const TIME_ONLY: [bool; 2] = [true, false];

/// `v` to four significant digits, without a trailing exponent for everyday sizes.
pub fn significant(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 9) as usize;
    format!("{v:.digits$}")
}

/// Shows `plot` with labelled ticks ([`ticks::labelled`]), drawn by `draw`;
/// under the pointer, the text `readout` writes for the plot coordinate it is
/// at (`None`: nothing). Returns the response and, when the pointer is over
/// the plot, that coordinate.
pub fn show_with_readout(
    ui: &mut egui::Ui,
    plot: Plot<'_>,
    draw: impl FnOnce(&mut PlotUi<'_>),
    readout: impl FnOnce(PlotPoint) -> Option<String>,
) -> (egui::Response, Option<PlotPoint>) {
    let shown = ticks::labelled(plot).show(ui, |plot_ui| {
        draw(plot_ui);
        plot_ui.pointer_coordinate()
    });
    let response = shown.response;
    let pointer = shown.inner.filter(|_| response.hovered());
    if let Some(text) = pointer.and_then(readout) {
        response.clone().on_hover_text_at_pointer(text);
    }
    (response, pointer)
}

/// The value of the polyline `points` (ascending in x) at `x`, linearly
/// between its vertices; `None` outside it.
pub fn value_at(points: &[[f64; 2]], x: f64) -> Option<f64> {
    let k = points.partition_point(|p| p[0] < x);
    match (k.checked_sub(1).and_then(|i| points.get(i)), points.get(k)) {
        (_, Some(b)) if b[0] == x => Some(b[1]),
        (Some(a), Some(b)) if b[0] > a[0] => {
            Some(a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_polyline_is_read_between_its_vertices() {
        let line = [[0.0, 0.0], [1.0, 10.0], [3.0, 30.0]];
        assert_eq!(value_at(&line, 0.5), Some(5.0));
        assert_eq!(value_at(&line, 2.0), Some(20.0));
        assert_eq!(value_at(&line, 0.0), Some(0.0));
        assert_eq!(value_at(&line, 3.0), Some(30.0));
        assert_eq!(value_at(&line, 3.5), None);
        assert_eq!(value_at(&line, -1.0), None);
        assert_eq!(value_at(&[], 1.0), None);
    }
}
