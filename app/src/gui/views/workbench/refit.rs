//! The workbench's Refit and Normalization sections: the target model and
//! its terms, the fit's residuals and curves, and the GenericPolynomial
//! checks with the proposed fix.

use eframe::egui::{self, RichText};
use gyrolens_core::lens::check::{
    Normalization, SensorGeometry, normalization, normalized, references_text,
};
use gyrolens_core::lens::refit::{FitResult, MAX_TERMS, Target};
use gyrolens_core::lens::{Lens, Model};

use super::{Workbench, plots};
use crate::theme;

impl Workbench {
    pub(super) fn refit_controls(&mut self, ui: &mut egui::Ui) {
        ui.heading("Refit");
        ui.horizontal_wrapped(|ui| {
            egui::ComboBox::new("target model", "target model")
                .selected_text(self.target.name())
                .show_ui(ui, |ui| {
                    for m in Target::all(self.terms_setting()) {
                        if ui
                            .selectable_label(self.target.same_model(m), m.name())
                            .clicked()
                        {
                            self.target = m;
                        }
                    }
                });
            if matches!(self.target, Target::Generic(_)) {
                let toggled = ui.checkbox(&mut self.auto_terms, "auto terms").changed();
                // Leaving auto starts the slider at the count auto chose.
                if toggled
                    && !self.auto_terms
                    && let Some(f) = self.fit()
                    && f.model == "GenericPolynomial"
                {
                    self.terms = f.coefficients.len();
                }
                if self.auto_terms {
                    ui.add(
                        egui::DragValue::new(&mut self.tolerance_px)
                            .range(0.001..=10.0)
                            .speed(0.01)
                            .prefix("tolerance ")
                            .suffix(" px"),
                    );
                } else {
                    ui.add(egui::Slider::new(&mut self.terms, 1..=MAX_TERMS).text("terms"));
                }
            }
        });
        ui.horizontal_wrapped(|ui| {
            ui.checkbox(&mut self.full_field, "whole frame");
            if !self.full_field {
                ui.add(
                    egui::Slider::new(&mut self.max_angle_deg, 1.0..=120.0).text("max angle, °"),
                );
            }
        });
    }

    pub(super) fn fit_results(&self, ui: &mut egui::Ui, f: &FitResult) {
        let summary = ui.label(
            RichText::new(format!(
                "{}: worst {:.4} px, RMS {:.4} px over 0–{:.1}°",
                f.model, f.worst_px, f.rms_px, f.max_angle_deg
            ))
            .strong(),
        );
        if let Some(ms) = self.refit_ms {
            summary.on_hover_text(format!("refit in {ms:.2} ms"));
        }
        ui.label(format!(
            "coefficients: {}",
            f.coefficients
                .iter()
                .map(|c| format!("{c:.6e}"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        ui.label(format!(
            "fx {:.3}, fy {:.3}, cx {:.3}, cy {:.3}{}",
            f.fx,
            f.fy,
            f.cx,
            f.cy,
            f.focal_length_mm
                .map_or(String::new(), |mm| format!(", focal length {mm:.4} mm"))
        ));
        if let Some(tried) = f.terms_tried_list() {
            ui.label(format!(
                "terms tried (worst px): {tried}{}",
                if f.met_tolerance {
                    ""
                } else {
                    " (tolerance not met)"
                }
            ));
        }
        if !f.monotonic {
            ui.colored_label(
                theme::GAP,
                "the fit stops increasing inside the range: it folds over",
            );
        }
        if let Some(nr) = &f.non_radial {
            ui.label(format!(
                "the source's non-radial terms (tangential, prism, tilt) move pixels up to {:.3} px (RMS {:.3}); a radial model cannot follow them",
                nr.worst_px, nr.rms_px
            ));
        }
        if let Some(source) = &self.source {
            ui.columns(2, |columns| {
                plots::residuals(&mut columns[0], f);
                plots::radius_curves(&mut columns[1], &source.lens, &f.lens, f.max_angle_deg);
            });
        }
    }

    /// The normalization checks of the loaded lens and of the fit, each its
    /// own block: a loaded GenericPolynomial may need the fix (its c₀ off 1)
    /// even when the fit, whose c₀ is 1 by construction, does not.
    pub(super) fn normalization_section(&mut self, ui: &mut egui::Ui) {
        ui.heading("Normalization");
        let Some(source) = &self.source else { return };
        let sensor = source.sensor;
        let lens = source.lens.clone();
        let fit = self.fit().map(|f| f.lens.clone());
        let lens_generic = matches!(lens.model, Model::Generic(_));
        if lens_generic || fit.is_none() {
            let (apply, _) = normalization_block(ui, "the lens", &lens, sensor, true);
            if apply
                && let Some(s) = &mut self.source
                && let Some(fixed) = normalized(&s.lens)
            {
                s.lens = fixed;
                s.origin = format!("{} (normalized)", s.origin);
            }
        }
        let Some(fit) = fit else { return };
        if lens_generic {
            ui.separator();
        }
        let (_, checked) = normalization_block(ui, "the fit", &fit, sensor, false);
        // A source that itself folds over before the corners cannot be followed there.
        let monotonic = checked.is_none_or(|n| n.monotonicity.monotonic);
        let p = lens.model.projection();
        let corner = gyrolens_core::lens::check::corner_radius(&lens.k, lens.width, lens.height);
        let source_reach = p.radius(p.radial_limit());
        if !monotonic && source_reach < corner {
            ui.colored_label(
                theme::GAP,
                format!(
                    "the source lens itself stops increasing at θ = {:.2}° (r = {:.4}), short of the frame's corners (r = {corner:.4}): no model can follow it there, and the corners have no ray",
                    p.radial_limit().to_degrees(),
                    source_reach
                ),
            );
        }
    }
}

/// The normalization checks of `lens` (`what`: "the lens", "the fit") as
/// labels; with `fixable`, a button that applies the proposed fix. Returns
/// whether the button was clicked, and the checks (`None` for a model they
/// do not apply to).
fn normalization_block(
    ui: &mut egui::Ui,
    what: &str,
    lens: &Lens,
    sensor: Option<SensorGeometry>,
    fixable: bool,
) -> (bool, Option<Normalization>) {
    let Some(n) = normalization(lens, sensor) else {
        ui.label(format!(
            "{what} is {}; the normalization checks apply to GenericPolynomial",
            lens.model.projection().name()
        ));
        return (false, None);
    };
    let mark = |ok: bool| if ok { "ok" } else { "PROBLEM" };
    let m = &n.monotonicity;
    ui.label(format!(
        "{what}: c0 = {:.6} ({}), trailing zeros {}, focal_length_mm {}",
        n.c0,
        mark(n.c0_in_range),
        n.trailing_zeros,
        if n.focal_length_mm_present {
            "set"
        } else {
            "MISSING"
        },
    ));
    ui.label(format!(
        "monotonic over the frame: {} (reaches r = {:.4} by θ = {:.2}°, farthest corner at r = {:.4})",
        mark(m.monotonic),
        m.reach,
        m.radial_limit.to_degrees(),
        m.corner_radius,
    ));
    if let Some(fc) = &n.focal_consistency {
        ui.label(format!(
            "fx {:.1} px vs {:.1} px expected from the focal length and sensor ({:+.2}%)",
            fc.fx_px,
            fc.expected_px,
            fc.relative_error * 100.0
        ));
    }
    ui.label(format!(
        "nearest reference projections at the corner: {}",
        references_text(&n.references)
    ));
    let (Some(c), Some((fx, fy, mm))) = (&n.proposed_coefficients, n.proposed_focal) else {
        return (false, Some(n));
    };
    ui.label(format!(
        "proposed fix: fold c0 into the focal lengths: fx {fx:.3}, fy {fy:.3}{}, coefficients {}",
        mm.map_or(String::new(), |m| format!(", focal length {m:.4} mm")),
        c.iter()
            .map(|v| format!("{v:.6e}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    let clicked = fixable && ui.button("Apply the fix to the lens").clicked();
    (clicked, Some(n))
}
