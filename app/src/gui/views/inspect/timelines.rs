//! The timelines: every stream as stacked plots sharing one time axis and one
//! cursor, reduced to a min/max envelope per pixel column before drawing.

use std::collections::HashMap;

use eframe::egui;
use egui_plot::{Line, Plot, PlotPoints, Points, Span, VLine};

use super::findings::SeverityFilter;
use crate::gui::state::command::Command;
use crate::gui::state::document::Document;
use crate::gui::state::series::{Series, transformed_title, transformed_unit};
use crate::gui::state::settings::{Settings, Transform};
use crate::gui::widgets::plot::{TIME_ONLY, show_with_readout, significant, value_at};
use crate::gui::widgets::ticks;
use crate::theme;

/// The steps through `samples` (time, value): each value held until the next sample.
pub fn stairs(samples: &[(f64, f64)]) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(2 * samples.len());
    for (k, &(t, v)) in samples.iter().enumerate() {
        if k > 0 {
            out.push([t, samples[k - 1].1]);
        }
        out.push([t, v]);
    }
    out
}

/// Every series' value at `t` µs (the sample nearest, or on a plot of steps
/// the one in force) with `unit`: "x 1.23, y -0.5, z 0 deg/s"; a plot of one
/// series gives its value alone, "200 ISO".
fn values_at(series: &[Series], t: f64, unit: &str, steps: bool) -> String {
    let value = |s: &Series| if steps { s.held(t) } else { s.nearest(t) };
    let with_unit = |v: String| match unit {
        "" => v,
        u => format!("{v} {u}"),
    };
    if let [one] = series {
        return with_unit(value(one).map_or_else(|| "–".into(), |(_, v)| significant(v)));
    }
    let values: Vec<String> = series
        .iter()
        .filter_map(|s| {
            let (_, v) = value(s)?;
            Some(format!("{} {}", s.name, significant(v)))
        })
        .collect();
    with_unit(values.join(", "))
}

/// The legend above a plot, outside its data: each series' name in its
/// colour, then each overlay's (dashed in the plot) with its unit.
fn legend(ui: &mut egui::Ui, series: &[Series], overlays: &[String]) {
    if series.len() + overlays.len() < 2 {
        return;
    }
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().item_spacing.x = 10.0;
        for (i, s) in series.iter().enumerate() {
            ui.label(
                egui::RichText::new(format!("— {}", s.name))
                    .color(theme::series_color(i))
                    .small(),
            );
        }
        for (k, name) in overlays.iter().enumerate() {
            ui.label(
                egui::RichText::new(format!("- - {name}"))
                    .color(theme::series_color(series.len() + k))
                    .small(),
            );
        }
    });
}

/// Transient state of the timelines (caches of transformed series).
#[derive(Default)]
pub struct TimelineState {
    transformed: HashMap<(&'static str, Transform), Vec<Series>>,
    /// Overlaid series by expression, evaluated once per file.
    derived: HashMap<String, Result<Series, String>>,
    /// Each overlaid expression's unit (`None`: it has none), worked out once per file.
    units: HashMap<String, Option<String>>,
    /// Per plot: the expression being typed in its menu, and why the last was refused.
    drafts: HashMap<&'static str, (String, Option<String>)>,
    /// Screen rectangle of the timelines, for PNG export.
    pub rect: Option<egui::Rect>,
    /// Height of the whole stack of plots, points (more than the rectangle
    /// when the column scrolls), for PNG export.
    pub stack_height: f32,
    /// The visible time window (camera-clock µs), for CSV export.
    pub visible_us: Option<(f64, f64)>,
}

/// Frames visible before frame boundaries are drawn.
const MAX_MARKED_FRAMES: f64 = 40.0;
/// Keeps the value axis fitted to the data shown: panning time (which egui_plot
/// takes as leaving auto bounds on both axes) must not freeze it.
fn follow_the_data(plot_ui: &mut egui_plot::PlotUi<'_>) {
    let auto = plot_ui.auto_bounds();
    if !auto.y {
        plot_ui.set_auto_bounds([auto.x, true]);
    }
}
/// Height of one plot, points.
const PLOT_HEIGHT: f32 = 130.0;

/// Draws every visible plot; returns what the user asked for.
#[allow(clippy::too_many_arguments)]
pub fn timelines(
    ui: &mut egui::Ui,
    doc: &Document,
    settings: &Settings,
    state: &mut TimelineState,
    selected: usize,
    marked_us: Option<f64>,
    residual: &[[f64; 2]],
    filter: &SeverityFilter,
) -> Vec<Command> {
    let mut commands = Vec::new();
    let origin = doc.origin_us();
    let span_us = doc.frame_starts_us.last().copied().unwrap_or(origin) - origin + 1.0;
    let cursor_s = doc
        .frame_starts_us
        .get(selected)
        .map(|t| (t - origin) * 1e-6);
    let group = egui::Id::unique(("timeline", doc.generation));
    let exposure = &doc.clip.streams.settings.values;
    let top = ui.cursor().min;
    // The file's name heads the stack, so an exported picture says what it shows.
    let name = std::path::Path::new(&doc.clip.file_name)
        .file_name()
        .map_or_else(
            || doc.clip.file_name.clone(),
            |n| n.to_string_lossy().into_owned(),
        );
    ui.label(egui::RichText::new(name).small());
    let stack = egui::ScrollArea::vertical()
        .id_salt("plots")
        .show(ui, |ui| {
            if !residual.is_empty() {
                residual_timeline(
                    ui,
                    group,
                    residual,
                    cursor_s,
                    span_us,
                    &mut commands,
                    origin,
                );
            }
            super::findings_strip::findings_strip(
                ui,
                doc,
                group,
                span_us,
                cursor_s,
                filter,
                &mut commands,
            );
            let last_shown = doc
                .plots
                .iter()
                .rfind(|p| p.applies(settings) && !settings.plot(p.id).hidden && p.note.is_none())
                .map(|p| p.id);
            for plot in doc.plots.iter().filter(|p| p.applies(settings)) {
                let options = settings.plot(plot.id);
                if options.hidden {
                    continue;
                }
                let overlaid = settings.overlays.get(plot.id).cloned().unwrap_or_default();
                for e in &overlaid {
                    state
                        .derived
                        .entry(e.clone())
                        .or_insert_with(|| super::overlays::evaluate(doc, e));
                }
                let series: &[Series] = if options.transform == Transform::None {
                    &plot.series
                } else {
                    state
                        .transformed
                        .entry((plot.id, options.transform))
                        .or_insert_with(|| {
                            plot.series
                                .iter()
                                .map(|s| s.transformed(options.transform))
                                .collect()
                        })
                };
                let unit = transformed_unit(plot.unit, options.transform);
                let offset_s = options.offset_ms * 1e-3;
                ui.label(
                    egui::RichText::new(transformed_title(plot.title, options.transform)).strong(),
                );
                if let Some(note) = &plot.note {
                    ui.colored_label(theme::GAP, note);
                    continue;
                }
                // Each overlay's legend name, with its unit where it is not the axis's.
                let mut overlay_names = Vec::with_capacity(overlaid.len());
                let mut overlay_units = Vec::with_capacity(overlaid.len());
                for e in &overlaid {
                    if let Some(Err(why)) = state.derived.get(e) {
                        ui.colored_label(theme::GAP, format!("{e}: {why}"));
                    }
                    let u = state
                        .units
                        .entry(e.clone())
                        .or_insert_with(|| super::overlays::unit_of(doc, e))
                        .clone();
                    if u.as_deref() == Some(unit.as_str()) {
                        overlay_names.push(e.clone());
                    } else {
                        let (said, short) = match u.as_deref() {
                            None => ("has no unit (unlike units combined)".to_owned(), "no unit"),
                            Some("") => ("is a pure number".to_owned(), "pure number"),
                            Some(u) => (format!("is in {u}"), u),
                        };
                        ui.label(
                            egui::RichText::new(format!("{e} {said}, the axis in {unit}"))
                                .small()
                                .weak(),
                        );
                        overlay_names.push(format!("{e} ({short})"));
                    }
                    overlay_units.push(u.unwrap_or_default());
                }
                legend(ui, series, &overlay_names);
                let derived = &state.derived;
                let last = Some(plot.id) == last_shown;
                let response = Plot::new((plot.id, doc.generation))
                    .height(PLOT_HEIGHT)
                    .link_axis(group, [true, false])
                    .link_cursor(group, [true, false])
                    .y_axis_label(unit.clone())
                    // Equal axis widths keep the stacked plots' time axes aligned.
                    .y_axis_min_width(76.0)
                    .x_grid_spacer(ticks::spacer_every(ticks::X_LABEL_POINTS))
                    .y_grid_spacer(ticks::spacer_every(ticks::Y_LABEL_POINTS))
                    .x_axis_formatter(ticks::label)
                    .y_axis_formatter(ticks::label)
                    // One time label for the stack, under the last plot.
                    .x_axis_label(if last {
                        "time since the first frame (s)"
                    } else {
                        ""
                    })
                    .allow_double_click_reset(true)
                    .allow_scroll(TIME_ONLY)
                    .allow_zoom(TIME_ONLY)
                    .allow_drag(TIME_ONLY)
                    // Auto bounds always take in the whole clip, so the first view is all of it.
                    .include_x(-0.02 * span_us * 1e-6)
                    .include_x(1.02 * span_us * 1e-6)
                    .show(ui, |plot_ui| {
                        follow_the_data(plot_ui);
                        let b = plot_ui.plot_bounds();
                        let (mut t0, mut t1) = (
                            origin + (b.min()[0] - offset_s) * 1e6,
                            origin + (b.max()[0] - offset_s) * 1e6,
                        );
                        if !(t1 > t0)
                            || t1 < origin - span_us
                            || t0 > origin + 2.0 * span_us
                            || t1 - t0 < 1.0
                        {
                            (t0, t1) = (origin - 0.05 * span_us, origin + 1.05 * span_us);
                        }
                        let columns = plot_ui.response().rect.width().max(10.0) as usize;
                        let shown = (origin + b.min()[0] * 1e6, origin + b.max()[0] * 1e6);
                        for (i, s) in series.iter().enumerate() {
                            let samples = s.samples_between(t0, t1);
                            // Steps where the samples can be told apart; the
                            // envelope where they are many to a column.
                            let line = if plot.steps && samples.len() < columns {
                                stairs(&s.samples_around(t0, t1))
                            } else {
                                s.polyline(t0, t1, columns)
                            };
                            let points: Vec<[f64; 2]> = line
                                .into_iter()
                                .map(|[t, v]| [(t - origin) * 1e-6 + offset_s, v])
                                .collect();
                            if !points.is_empty() {
                                plot_ui.line(
                                    Line::new(s.name, PlotPoints::from(points))
                                        .color(theme::series_color(i)),
                                );
                            }
                            // Zoomed in far enough to tell them apart, the samples themselves.
                            if !samples.is_empty() && samples.len() * 4 < columns {
                                let at: Vec<[f64; 2]> = samples
                                    .iter()
                                    .map(|&(t, v)| [(t - origin) * 1e-6 + offset_s, v])
                                    .collect();
                                plot_ui.points(
                                    Points::new(s.name, PlotPoints::from(at))
                                        .radius(2.0)
                                        .color(theme::series_color(i)),
                                );
                            }
                        }
                        // Overlaid series, dashed, in the colours after the plot's own,
                        // at their recorded times (this plot's offset is its own stream's).
                        for (k, e) in overlaid.iter().enumerate() {
                            let Some(Ok(s)) = derived.get(e) else {
                                continue;
                            };
                            let points: Vec<[f64; 2]> = s
                                .polyline(t0 + offset_s * 1e6, t1 + offset_s * 1e6, columns)
                                .into_iter()
                                .map(|[t, v]| [(t - origin) * 1e-6, v])
                                .collect();
                            plot_ui.line(
                                Line::new(overlay_names[k].as_str(), PlotPoints::from(points))
                                    .color(theme::series_color(series.len() + k))
                                    .style(egui_plot::LineStyle::dashed_loose())
                                    .width(1.5),
                            );
                        }
                        // Frame boundaries, readout windows and exposure windows when zoomed in.
                        let period = span_us / doc.frame_starts_us.len().max(1) as f64;
                        if (t1 - t0) / period < MAX_MARKED_FRAMES {
                            let first = doc.frame_at(t0);
                            let last = doc.frame_at(t1);
                            for n in first..=last {
                                let start = doc.frame_starts_us[n];
                                let end = doc.frame_ends_us.get(n).copied().unwrap_or(start);
                                let x = |t: f64| (t - origin) * 1e-6;
                                plot_ui.vline(
                                    VLine::new("", x(start)).color(theme::FRAME_LINE).width(1.0),
                                );
                                plot_ui.span(
                                    Span::new("", x(start)..=x(end)).fill(theme::READOUT_FILL),
                                );
                                if let Some(e) = exposure
                                    .get(n)
                                    .map(|v| v.exposure_us)
                                    .filter(|e| e.is_finite())
                                {
                                    plot_ui.span(
                                        Span::new("", x(start - e)..=x(end))
                                            .fill(theme::EXPOSURE_FILL),
                                    );
                                }
                            }
                        }
                        if let Some(c) = cursor_s {
                            plot_ui.vline(VLine::new("", c).color(theme::CURSOR).width(1.5));
                        }
                        if let Some(m) = marked_us {
                            plot_ui.vline(
                                VLine::new("", (m - origin) * 1e-6)
                                    .color(theme::GAP)
                                    .width(1.0),
                            );
                        }
                        (plot_ui.pointer_coordinate(), shown)
                    });
                let (pointer, shown) = response.inner;
                state.visible_us = Some(shown);
                if let Some(p) = pointer
                    && response.response.hovered()
                {
                    let t = origin + (p.x - offset_s) * 1e6;
                    let mut values = values_at(series, t, &unit, plot.steps);
                    let recorded = origin + p.x * 1e6;
                    for (e, u) in overlaid.iter().zip(&overlay_units) {
                        if let Some(Ok(s)) = derived.get(e)
                            && let Some((_, v)) = s.nearest(recorded)
                        {
                            let u = if u.is_empty() {
                                String::new()
                            } else {
                                format!(" {u}")
                            };
                            values.push_str(&format!("; {e} {}{u}", significant(v)));
                        }
                    }
                    response.response.clone().on_hover_text_at_pointer(format!(
                        "{} at {:.4} s (camera {t:.0} µs): {values}",
                        plot.title, p.x
                    ));
                }
                if response.response.clicked()
                    && let Some(p) = pointer
                {
                    commands.push(Command::SelectTime(origin + (p.x - offset_s) * 1e6));
                }
                let id = plot.id;
                // Open while the offset is typed or a transform picked; a
                // click outside (or a button that acts) closes it.
                egui::Popup::context_menu(&response.response)
                    .close_behavior(egui::PopupCloseBehavior::CloseOnClickOutside)
                    .show(|ui| {
                        ui.label(egui::RichText::new(plot.title).strong());
                        let mut t = options.transform;
                        ui.radio_value(&mut t, Transform::None, "As recorded");
                        ui.radio_value(&mut t, Transform::Derivative, "Derivative (per s)");
                        ui.radio_value(&mut t, Transform::Integral, "Integral (over s)");
                        if t != options.transform {
                            commands.push(Command::SetTransform(id, t));
                        }
                        let mut offset = options.offset_ms;
                        ui.horizontal(|ui| {
                            let label = ui.label("Time offset vs frames (ms)");
                            ui.add(egui::DragValue::new(&mut offset).speed(0.1))
                                .labelled_by(label.id);
                        });
                        if offset != options.offset_ms {
                            commands.push(Command::SetOffset(id, offset));
                        }
                        let (draft, error) = state.drafts.entry(id).or_default();
                        super::overlays::menu(ui, doc, id, &overlaid, draft, error, &mut commands);
                        ui.separator();
                        if ui.button("Hide this plot").clicked() {
                            commands.push(Command::TogglePlot(id));
                            ui.close();
                        }
                        if ui.button("Export visible data as CSV…").clicked() {
                            commands.push(Command::ExportCsv);
                            ui.close();
                        }
                    });
            }
            gps_track(ui, doc, selected);
        });
    state.stack_height = stack.content_size.y;
    state.rect = Some(egui::Rect::from_min_max(top, ui.min_rect().max));
    commands
}

/// The GPS track as latitude over longitude, with the fix nearest the selected frame marked.
fn gps_track(ui: &mut egui::Ui, doc: &Document, selected: usize) {
    let gps = &doc.clip.streams.gps;
    let points: Vec<[f64; 2]> = gps
        .values
        .iter()
        .filter(|g| g.latitude_deg.is_finite())
        .map(|g| [g.longitude_deg, g.latitude_deg])
        .collect();
    if points.is_empty() {
        return;
    }
    let here = gps
        .frame
        .iter()
        .rposition(|f| (*f as usize) <= selected)
        .map(|i| [gps.values[i].longitude_deg, gps.values[i].latitude_deg]);
    ui.label(egui::RichText::new("GPS track").strong());
    let plot = Plot::new("gps_track")
        .height(PLOT_HEIGHT * 1.5)
        .data_aspect(1.0)
        .x_axis_label("longitude (deg)")
        .y_axis_label("latitude (deg)");
    let readout =
        |p: egui_plot::PlotPoint| Some(format!("longitude {:.6}°, latitude {:.6}°", p.x, p.y));
    show_with_readout(
        ui,
        plot,
        |plot_ui| {
            plot_ui
                .line(Line::new("track", PlotPoints::from(points)).color(theme::series_color(0)));
            if let Some(p) = here {
                plot_ui.points(
                    egui_plot::Points::new("selected frame", PlotPoints::from(vec![p]))
                        .radius(4.0)
                        .color(theme::CURSOR),
                );
            }
        },
        readout,
    );
}

/// The stabilized preview's residual motion (s since the first frame, px) on
/// the shared time axis; a click selects the time.
fn residual_timeline(
    ui: &mut egui::Ui,
    group: egui::Id,
    residual: &[[f64; 2]],
    cursor_s: Option<f64>,
    span_us: f64,
    commands: &mut Vec<Command>,
    origin: f64,
) {
    ui.label(egui::RichText::new("Stabilized residual motion (Preview)").strong());
    let plot = Plot::new(("stabilized residual", group))
        .height(PLOT_HEIGHT)
        .allow_scroll(TIME_ONLY)
        .allow_zoom(TIME_ONLY)
        .allow_drag(TIME_ONLY)
        .link_axis(group, [true, false])
        .link_cursor(group, [true, false])
        .y_axis_label("px")
        .y_axis_min_width(76.0)
        .x_axis_label("time since the first frame (s)")
        .include_x(-0.02 * span_us * 1e-6)
        .include_x(1.02 * span_us * 1e-6)
        .include_y(0.0);
    let readout = |p: egui_plot::PlotPoint| {
        let v = value_at(residual, p.x)?;
        Some(format!(
            "stabilized residual motion at {:.4} s: {} px",
            p.x,
            significant(v)
        ))
    };
    let (response, pointer) = show_with_readout(
        ui,
        plot,
        |plot_ui| {
            plot_ui.line(
                Line::new("mean residual motion", PlotPoints::from(residual.to_vec()))
                    .color(theme::series_color(0)),
            );
            if let Some(c) = cursor_s {
                plot_ui.vline(VLine::new("", c).color(theme::CURSOR).width(1.5));
            }
        },
        readout,
    );
    if response.clicked()
        && let Some(p) = pointer
    {
        commands.push(Command::SelectTime(origin + p.x * 1e6));
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::gui::state::series::PlotData;

    #[test]
    fn transforms_name_their_units() {
        assert_eq!(transformed_unit("deg/s", Transform::Integral), "deg");
        assert_eq!(transformed_unit("deg/s", Transform::Derivative), "deg/s²");
        assert_eq!(transformed_unit("m/s²", Transform::Integral), "m/s");
        assert_eq!(transformed_unit("m/s²", Transform::Derivative), "m/s³");
        assert_eq!(transformed_unit("nm", Transform::Derivative), "nm/s");
        assert_eq!(transformed_unit("nm", Transform::Integral), "nm·s");
        assert_eq!(transformed_unit("µT", Transform::None), "µT");
        assert_eq!(
            transformed_title("Gyroscope", Transform::Derivative),
            "Gyroscope, derivative"
        );
    }

    #[test]
    fn settings_are_drawn_as_steps_that_hold_each_value() {
        assert_eq!(
            stairs(&[(0.0, 100.0), (10.0, 200.0), (20.0, 200.0)]),
            vec![
                [0.0, 100.0],
                [10.0, 100.0],
                [10.0, 200.0],
                [20.0, 200.0],
                [20.0, 200.0]
            ]
        );
        assert!(stairs(&[]).is_empty());
        let t = Arc::new(vec![0.0, 10.0, 20.0, 30.0]);
        let s = Series::new("x", &t, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.samples_around(12.0, 18.0), vec![(10.0, 2.0), (20.0, 3.0)]);
        assert_eq!(s.samples_around(-5.0, 0.0).len(), 2);
        let clip = gyrolens_core::clip::Clip::read(
            "demo.mp4",
            &crate::gui::state::document::DEMO_CLIP,
            &mut |_| {},
        )
        .expect("the demo clip");
        let plots = PlotData::all(&clip);
        let by = |id: &str| plots.iter().find(|p| p.id == id).map(|p| p.steps);
        assert_eq!(by("gyro"), Some(false));
        for id in ["iso", "exposure"] {
            assert_eq!(by(id), Some(true), "{id} is not drawn as steps");
        }
    }

    #[test]
    fn the_nearest_sample_and_the_samples_in_a_window_are_found() {
        let t = Arc::new(vec![0.0, 10.0, 20.0, 30.0]);
        let s = Series::new("x", &t, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.nearest(14.0), Some((10.0, 2.0)));
        assert_eq!(s.nearest(16.0), Some((20.0, 3.0)));
        assert_eq!(s.nearest(-5.0), Some((0.0, 1.0)));
        assert_eq!(s.nearest(99.0), Some((30.0, 4.0)));
        assert_eq!(s.samples_between(5.0, 20.0), vec![(10.0, 2.0), (20.0, 3.0)]);
        assert!(s.samples_between(40.0, 50.0).is_empty());
        assert_eq!(significant(1234.5678), "1235");
        assert_eq!(significant(-0.012345), "-0.01235");
        assert_eq!(significant(0.0), "0");
    }
}
