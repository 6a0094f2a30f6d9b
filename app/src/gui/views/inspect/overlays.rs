//! Series combined into a timeline plot: another plot's series (integrated
//! gyro over the Euler angles, OIS over gyro) or a typed expression over any
//! of them (difference, scale, norm), each evaluated by
//! [`gyrolens_core::derived`] and drawn dashed over the plot's own lines.

use eframe::egui;
use gyrolens_core::derived::unit::unit_of_expression;
use gyrolens_core::derived::{Sampled, derive};

use crate::gui::state::command::Command;
use crate::gui::state::document::Document;
use crate::gui::state::series::{PlotData, Series};

/// The name a plot's series goes by in expressions: the plot's id, and the
/// series' name after an underscore when the plot has several
/// (`gyro_x`, `euler_roll`, `iso`).
pub fn variable(plot: &PlotData, series: &Series) -> String {
    let base = if plot.series.len() == 1 {
        plot.id.to_owned()
    } else {
        format!("{}_{}", plot.id, series.name)
    };
    base.to_lowercase().replace(' ', "_")
}

/// Every series with data, by plot: (plot title, [variable]).
pub fn variables(doc: &Document) -> Vec<(&'static str, Vec<String>)> {
    doc.plots
        .iter()
        .filter(|p| p.note.is_none() && p.series.iter().any(|s| !s.values.is_empty()))
        .map(|p| (p.title, p.series.iter().map(|s| variable(p, s)).collect()))
        .collect()
}

/// The unit of `expression` worked out from its series' units (sums of like
/// units, scaling, products, integrals, derivatives, norms); `None` where it
/// has none, `Some("")` for a pure number.
pub fn unit_of(doc: &Document, expression: &str) -> Option<String> {
    let series_unit = |name: &str| {
        doc.plots
            .iter()
            .find(|p| p.series.iter().any(|s| variable(p, s) == name))
            .map(|p| p.unit.to_owned())
    };
    unit_of_expression(expression, &series_unit).map(|u| u.to_string())
}

/// Evaluates `expression` over the document's series, as a series to draw.
pub fn evaluate(doc: &Document, expression: &str) -> Result<Series, String> {
    let lookup = |name: &str| {
        doc.plots.iter().find_map(|p| {
            let s = p.series.iter().find(|s| variable(p, s) == name)?;
            Some(Sampled {
                time_us: s.time_us.as_ref().clone(),
                values: s.values.clone(),
            })
        })
    };
    let known: Vec<String> = variables(doc).into_iter().flat_map(|(_, v)| v).collect();
    let d = derive(expression, &lookup, &known).map_err(|e| e.to_string())?;
    Ok(Series::derived(d.time_us, d.values))
}

/// A plot menu's part for combining: the series overlaid (each removable),
/// another plot's series to add, and the expression box. `draft` is the
/// expression being typed; `error` why the last one was refused.
pub fn menu(
    ui: &mut egui::Ui,
    doc: &Document,
    plot: &'static str,
    overlaid: &[String],
    draft: &mut String,
    error: &mut Option<String>,
    commands: &mut Vec<Command>,
) {
    // Long words (every series name, an error) wrap at this width.
    ui.set_max_width(380.0);
    ui.separator();
    ui.menu_button("Add a series from…", |ui| {
        for (title, names) in variables(doc) {
            ui.menu_button(title, |ui| {
                for name in names {
                    for (shown, label) in [
                        (name.clone(), name.clone()),
                        (format!("{name}_integral"), format!("{name}, integral")),
                        (format!("{name}_derivative"), format!("{name}, derivative")),
                    ] {
                        if ui.button(label).clicked() {
                            commands.push(Command::AddOverlay(plot, shown));
                            ui.close();
                        }
                    }
                }
            });
        }
    });
    ui.horizontal(|ui| {
        let label = ui.label("Derived series");
        let entry = ui
            .add(
                egui::TextEdit::singleline(draft)
                    .hint_text("gyro_x_integral - euler_roll, 2*ois_x, norm(accel)")
                    .desired_width(260.0),
            )
            .labelled_by(label.id);
        let typed = entry.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        if (ui.button("Add").clicked() || typed) && !draft.trim().is_empty() {
            match evaluate(doc, draft) {
                Ok(_) => {
                    commands.push(Command::AddOverlay(plot, draft.trim().to_owned()));
                    draft.clear();
                    *error = None;
                }
                Err(e) => *error = Some(e),
            }
        }
    });
    if let Some(e) = error {
        ui.add(egui::Label::new(egui::RichText::new(e.as_str()).color(crate::theme::GAP)).wrap());
    }
    // Wrapped to the menu's width, never cut.
    ui.add(
        egui::Label::new(
            egui::RichText::new(
                "names: plot_series (gyro_x, euler_roll, ois_x); _integral, _derivative; \
                 norm(gyro); + - * / ^ sqrt abs min max sin cos exp ln",
            )
            .small(),
        )
        .wrap(),
    );
    egui::CollapsingHeader::new("Every series name")
        .id_salt((plot, "names"))
        .show(ui, |ui| {
            for (title, names) in variables(doc) {
                ui.add(
                    egui::Label::new(
                        egui::RichText::new(format!("{title}: {}", names.join(", ")))
                            .small()
                            .monospace(),
                    )
                    .wrap(),
                );
            }
        });
    // Last, so a series added grows the menu below the pointer, not under it.
    if !overlaid.is_empty() {
        ui.separator();
    }
    for (i, expression) in overlaid.iter().enumerate() {
        ui.horizontal(|ui| {
            ui.label(format!("overlaid: {expression}"));
            if ui.small_button("remove").clicked() {
                commands.push(Command::RemoveOverlay(plot, i));
            }
        });
    }
}
