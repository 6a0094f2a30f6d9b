//! The findings strip atop the timelines: every finding that has a time or a
//! frame (IMU gaps among them) as a tick in its severity's colour, on the
//! timelines' shared time axis; hovering names the nearest, clicking shows it.

use eframe::egui;
use egui_plot::{Plot, VLine};
use gyrolens_core::check::Finding;

use super::findings::SeverityFilter;
use crate::gui::state::command::Command;
use crate::gui::state::document::Document;
use crate::theme;

/// Height of the strip, points.
const STRIP_HEIGHT: f32 = 34.0;
/// How near the pointer must be to a tick to pick it, points.
const PICK_RADIUS: f64 = 6.0;

/// Where `finding` sits on the camera clock: its own time, else its frame's start.
pub fn finding_time_us(doc: &Document, finding: &Finding) -> Option<f64> {
    finding.location.time_us.or_else(|| {
        let frame = finding.location.frame?;
        doc.frame_starts_us.get(frame.checked_sub(1)?).copied()
    })
}

/// Every placed finding the filter shows: (index in the report, time in s
/// since the first frame).
fn placed(doc: &Document, filter: &SeverityFilter) -> Vec<(usize, f64)> {
    let origin = doc.origin_us();
    doc.report
        .findings
        .iter()
        .enumerate()
        .filter(|(_, f)| filter.shows(f.severity))
        .filter_map(|(i, f)| Some((i, (finding_time_us(doc, f)? - origin) * 1e-6)))
        .filter(|(_, t)| t.is_finite())
        .collect()
}

/// The placed finding nearest `x` s, if within `radius` s.
fn nearest(placed: &[(usize, f64)], x: f64, radius: f64) -> Option<usize> {
    placed
        .iter()
        .map(|&(i, t)| (i, (t - x).abs()))
        .filter(|&(_, d)| d <= radius)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// Draws the strip linked to the timelines' `group`, spanning the clip's
/// `span_us`, with the selected frame's cursor at `cursor_s` (s since the
/// first frame), the findings of the severities `filter` shows; a click on a
/// tick pushes [`Command::ShowFinding`].
pub fn findings_strip(
    ui: &mut egui::Ui,
    doc: &Document,
    group: egui::Id,
    span_us: f64,
    cursor_s: Option<f64>,
    filter: &SeverityFilter,
    commands: &mut Vec<Command>,
) {
    let placed = placed(doc, filter);
    if placed.is_empty() {
        return;
    }
    ui.label(egui::RichText::new(format!("Findings ({} on the time axis)", placed.len())).strong());
    let response = Plot::new(("findings strip", doc.generation))
        .height(STRIP_HEIGHT)
        .link_axis(group, [true, false])
        .link_cursor(group, [true, false])
        .y_axis_min_width(76.0)
        .y_axis_formatter(|_, _| String::new())
        .x_axis_formatter(|_, _| String::new())
        .show_grid(false)
        .allow_scroll(crate::gui::widgets::plot::TIME_ONLY)
        .allow_zoom(crate::gui::widgets::plot::TIME_ONLY)
        .allow_drag(crate::gui::widgets::plot::TIME_ONLY)
        .allow_double_click_reset(true)
        .include_x(-0.02 * span_us * 1e-6)
        .include_x(1.02 * span_us * 1e-6)
        .include_y(0.0)
        .include_y(1.0)
        .show(ui, |plot_ui| {
            for &(i, t) in &placed {
                let colour = theme::severity(doc.report.findings[i].severity);
                plot_ui.vline(VLine::new("", t).color(colour).width(2.0));
            }
            if let Some(c) = cursor_s {
                plot_ui.vline(VLine::new("", c).color(theme::CURSOR).width(1.0));
            }
            let radius = PICK_RADIUS / plot_ui.transform().dpos_dvalue_x().abs().max(1e-9);
            plot_ui
                .pointer_coordinate()
                .and_then(|p| nearest(&placed, p.x, radius))
        });
    let Some(i) = response.inner else { return };
    let f = &doc.report.findings[i];
    if response.response.hovered() {
        let since = finding_time_us(doc, f).map_or(String::new(), |t| {
            format!(
                " ({:.3} s since the first frame)",
                (t - doc.origin_us()) * 1e-6
            )
        });
        response.response.clone().on_hover_text_at_pointer(format!(
            "{} {}: {}{since} — {} (click to show)",
            f.severity, f.code, f.location, f.message
        ));
    }
    if response.response.clicked() {
        commands.push(Command::ShowFinding(i));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_tick_within_reach_is_picked() {
        let placed = [(0, 1.0), (3, 1.5), (7, 2.0)];
        assert_eq!(nearest(&placed, 1.6, 0.2), Some(3));
        assert_eq!(nearest(&placed, 1.8, 0.25), Some(7));
        assert_eq!(nearest(&placed, 3.0, 0.5), None);
    }
}
