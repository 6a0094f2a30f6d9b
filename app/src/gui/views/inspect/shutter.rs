//! The rolling-shutter timing view of the selected frame: sensor rows in readout
//! order against time, each row's readout instant and exposure window per the
//! proto's formula, the IMU, OIS and IBIS sample instants, the span OIS/IBIS must
//! cover with its guard samples, and gaps highlighted.

use eframe::egui::{
    self, Align2, Color32, FontId, Pos2, Rect, Sense, Stroke, StrokeKind, pos2, vec2,
};
use gyrolens_core::camera::timing::{
    ReadoutOrder, exposure_midpoint_span_us, exposure_us, readout_row_count, row_readout_instant_us,
};
use gyrolens_core::schema::header::clip_metadata::ReadoutDirection;

use crate::gui::state::document::Document;
use crate::gui::widgets::ticks;
use crate::theme;

/// Draws the view for frame `selected`.
pub fn rolling_shutter(ui: &mut egui::Ui, doc: &Document, selected: usize) {
    let clip = &doc.clip;
    let (Some(frame), Some(meta)) = (
        clip.frame(selected),
        clip.header().and_then(|h| h.clip.as_ref()),
    ) else {
        ui.label("The rolling-shutter view needs a frame and the clip header.");
        return;
    };
    let direction = ReadoutDirection::try_from(meta.frame_readout_direction)
        .unwrap_or(ReadoutDirection::TopToBottom);
    let rows = readout_row_count(meta).max(2);
    let exposure = exposure_us(frame, Some(meta)).map(|(e, _)| e);
    let (start, end) = (frame.start_timestamp_us, frame.end_timestamp_us);
    let e = exposure.unwrap_or(0.0);
    let (span_a, span_b) = exposure_midpoint_span_us(frame, e);
    let order = ReadoutOrder::of(direction);
    let (line, first_visual) = (order.line_name(), order.first_line());
    ui.heading(format!("Rolling shutter, frame {}", selected + 1));
    ui.label(format!(
        "{} ({first_visual}), {rows} {line}s, readout {:.1} µs, exposure {}",
        direction.as_str_name(),
        end - start,
        exposure.map_or("unknown".into(), |e| format!("{e:.1} µs"))
    ));
    ui.label(
        egui::RichText::new(
            "blue: row readout instant · yellow: exposure midpoint · green band: exposure window · amber: span OIS/IBIS must cover · lanes: IMU, OIS, IBIS samples in the preview overlay's colours · tall ticks: guard samples · red: gaps",
        )
        .small(),
    );
    // Time range: the first row's exposure start to the last row's readout, plus the guards.
    let stamps = |v: Vec<Option<f64>>| v.into_iter().flatten().collect::<Vec<f64>>();
    let ois = stamps(frame.ois.iter().map(|s| s.sample_timestamp_us).collect());
    let ibis = stamps(frame.ibis.iter().map(|s| s.sample_timestamp_us).collect());
    let imu = stamps(frame.imu.iter().map(|s| s.sample_timestamp_us).collect());
    let t_min = [start - e, span_a]
        .into_iter()
        .chain(ois.iter().copied())
        .chain(ibis.iter().copied())
        .fold(f64::INFINITY, f64::min);
    let t_max = [end, span_b]
        .into_iter()
        .chain(ois.iter().copied())
        .chain(ibis.iter().copied())
        .fold(f64::NEG_INFINITY, f64::max);
    let pad = 0.05 * (t_max - t_min).max(1.0);
    let (t0, t1) = (t_min - pad, t_max + pad);

    let size = vec2(ui.available_width(), ui.available_height().max(260.0));
    let (response, painter) = ui.allocate_painter(size, Sense::hover());
    let area = response.rect;
    let plot = Rect::from_min_max(area.min + vec2(56.0, 8.0), area.max - vec2(8.0, 86.0));
    let x_of = |t: f64| plot.left() + ((t - t0) / (t1 - t0)) as f32 * plot.width();
    // Visual position of readout index r: for BottomToTop/RightToLeft, r = 0 is at the bottom.
    let reversed = order.reversed;
    let y_of = |r: f64| {
        let f = (r / f64::from(rows - 1)) as f32;
        if reversed {
            plot.bottom() - f * plot.height()
        } else {
            plot.top() + f * plot.height()
        }
    };
    let text = ui.visuals().text_color();
    painter.rect_stroke(
        plot,
        0.0,
        Stroke::new(1.0, ui.visuals().weak_text_color()),
        StrokeKind::Inside,
    );
    // OIS/IBIS coverage span.
    painter.rect_filled(
        Rect::from_x_y_ranges(x_of(span_a)..=x_of(span_b), plot.y_range()),
        0.0,
        theme::COVERAGE_FILL,
    );
    // Exposure window of every row: a parallelogram from (readout − e) to readout.
    let (r_first, r_last) = (0.0, f64::from(rows - 1));
    let corners = [
        pos2(x_of(start - e), y_of(r_first)),
        pos2(x_of(start), y_of(r_first)),
        pos2(x_of(end), y_of(r_last)),
        pos2(x_of(end - e), y_of(r_last)),
    ];
    painter.add(egui::Shape::convex_polygon(
        corners.to_vec(),
        theme::EXPOSURE_BAND,
        Stroke::NONE,
    ));
    // Readout instants and exposure midpoints.
    painter.line_segment(
        [
            pos2(x_of(start), y_of(r_first)),
            pos2(x_of(end), y_of(r_last)),
        ],
        Stroke::new(2.0, theme::READOUT_LINE),
    );
    painter.line_segment(
        [
            pos2(x_of(start - e / 2.0), y_of(r_first)),
            pos2(x_of(end - e / 2.0), y_of(r_last)),
        ],
        Stroke::new(1.0, theme::CURSOR),
    );
    // Sample instants below the plot: IMU, OIS, IBIS lanes.
    let lanes = [
        ("IMU", &imu, theme::IMU_TICK),
        ("OIS", &ois, theme::OIS_TICK),
        ("IBIS", &ibis, theme::IBIS_TICK),
    ];
    for (k, (name, times, color)) in lanes.iter().enumerate() {
        let y = plot.bottom() + 14.0 + 16.0 * k as f32;
        painter.text(
            pos2(area.left() + 4.0, y),
            Align2::LEFT_CENTER,
            *name,
            FontId::proportional(11.0),
            *color,
        );
        for &t in times.iter() {
            let x = x_of(t);
            if x >= plot.left() && x <= plot.right() {
                let guard = (*name != "IMU") && (t < span_a || t > span_b);
                let h = if guard { 7.0 } else { 5.0 };
                painter.line_segment(
                    [pos2(x, y - h), pos2(x, y + h)],
                    Stroke::new(if guard { 2.5 } else { 1.5 }, *color),
                );
            }
        }
        // Gaps: uncovered ends of the span for OIS/IBIS, and long holes between samples.
        if *name != "IMU" && !times.is_empty() {
            let (lo, hi) = (
                times.iter().copied().fold(f64::INFINITY, f64::min),
                times.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            );
            for (a, b) in [(span_a, lo), (hi, span_b)] {
                if b > a {
                    painter.line_segment(
                        [pos2(x_of(a), y), pos2(x_of(b), y)],
                        Stroke::new(4.0, theme::GAP),
                    );
                }
            }
        }
        let mut sorted = times.to_vec();
        sorted.sort_by(f64::total_cmp);
        let typical = sorted
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        for w in sorted.windows(2) {
            if typical.is_finite() && w[1] - w[0] > 3.0 * typical {
                painter.line_segment(
                    [pos2(x_of(w[0]), y), pos2(x_of(w[1]), y)],
                    Stroke::new(4.0, theme::GAP),
                );
            }
        }
    }
    // Time axis: nice steps from the frame start, labelled under the lanes.
    let (marks, step) = time_marks(t0 - start, t1 - start, plot.width());
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let axis_y = plot.bottom() + 56.0;
    for m in marks {
        let x = x_of(start + m);
        painter.line_segment(
            [pos2(x, plot.bottom()), pos2(x, plot.bottom() + 4.0)],
            Stroke::new(1.0, ui.visuals().weak_text_color()),
        );
        painter.text(
            pos2(x, axis_y),
            Align2::CENTER_TOP,
            format!("{m:+.decimals$}"),
            FontId::proportional(11.0),
            text,
        );
    }
    painter.text(
        pos2(plot.right(), axis_y + 15.0),
        Align2::RIGHT_TOP,
        "µs from the frame start",
        FontId::proportional(11.0),
        text,
    );
    let label_first = if reversed {
        Align2::LEFT_BOTTOM
    } else {
        Align2::LEFT_TOP
    };
    painter.text(
        pos2(area.left() + 2.0, y_of(r_first)),
        label_first,
        format!("{line} 0"),
        FontId::proportional(11.0),
        text,
    );
    painter.text(
        pos2(area.left() + 2.0, y_of(r_last)),
        if reversed {
            Align2::LEFT_TOP
        } else {
            Align2::LEFT_BOTTOM
        },
        format!("{line} {}", rows - 1),
        FontId::proportional(11.0),
        text,
    );
    // Hover: the row under the pointer and its times.
    if let Some(p) = response.hover_pos().filter(|p| plot.contains(*p)) {
        let f = f64::from((p.y - plot.top()) / plot.height());
        let r = ((if reversed { 1.0 - f } else { f }) * f64::from(rows - 1)).round() as u32;
        let readout = row_readout_instant_us(frame, r, rows);
        let y = y_of(f64::from(r));
        painter.line_segment(
            [Pos2::new(plot.left(), y), Pos2::new(plot.right(), y)],
            Stroke::new(1.0, Color32::WHITE),
        );
        // Wrapped to the plot and kept inside it, whatever the panel's width.
        let galley = painter.layout(
            format!(
                "{line} {r} (readout order): readout {:+.1} µs, exposure [{:+.1}, {:+.1}] µs, midpoint {:+.1} µs",
                readout - start,
                readout - e - start,
                readout - start,
                readout - e / 2.0 - start
            ),
            FontId::proportional(12.0),
            text,
            (plot.width() - 16.0).max(80.0),
        );
        let size = galley.size();
        let at = hover_box(p, size, plot);
        let back = Rect::from_min_size(at, size).expand(3.0);
        painter.rect_filled(back, 2.0, ui.visuals().extreme_bg_color.gamma_multiply(0.9));
        painter.galley(at, galley, text);
    }
}

/// Time marks (µs from the frame start) over `[from, to]` for an axis
/// `width` points wide, one about every 70 points, and their step.
fn time_marks(from: f64, to: f64, width: f32) -> (Vec<f64>, f64) {
    let [_, step, _] = ticks::steps(to - from, f64::from((width / 70.0).max(2.0)));
    let first = (from / step).ceil() as i64;
    let last = (to / step).floor() as i64;
    ((first..=last).map(|k| k as f64 * step).collect(), step)
}

/// Where a hover text of `size` goes for pointer `p`: beside it, but kept
/// inside `plot` (left of the pointer near the right edge, under it near the top).
fn hover_box(p: Pos2, size: egui::Vec2, plot: Rect) -> Pos2 {
    let x = (p.x + 12.0)
        .min(plot.right() - size.x - 4.0)
        .max(plot.left() + 4.0);
    let y = if p.y - 12.0 - size.y > plot.top() {
        p.y - 12.0 - size.y
    } else {
        p.y + 12.0
    };
    pos2(x, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_time_axis_gets_a_label_every_hundred_points_or_so() {
        // A 1080-row readout of 16 ms with a 2 ms exposure, on a 320-point panel.
        let (marks, step) = time_marks(-2500.0, 17_000.0, 320.0);
        assert!(marks.len() >= 3, "{marks:?}");
        assert!(marks.contains(&0.0), "the frame start is marked: {marks:?}");
        assert!(marks.windows(2).all(|w| (w[1] - w[0] - step).abs() < 1e-9));
        assert!(marks[0] >= -2500.0 && *marks.last().unwrap() <= 17_000.0);
    }

    #[test]
    fn the_hover_text_stays_inside_the_plot() {
        let plot = Rect::from_min_max(pos2(56.0, 8.0), pos2(360.0, 300.0));
        let size = egui::vec2(250.0, 32.0);
        for p in [pos2(350.0, 290.0), pos2(60.0, 12.0), pos2(200.0, 150.0)] {
            let at = hover_box(p, size, plot);
            let shown = Rect::from_min_size(at, size);
            assert!(plot.contains_rect(shown), "{p:?}: {shown:?}");
        }
    }
}
