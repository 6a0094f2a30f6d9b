//! The workbench's plots: the fit's residual against image radius, and the
//! r(θ) curves of the source, the fit and the reference projections.

use eframe::egui;
use egui_plot::{Corner, Legend, Line, Plot, PlotPoints};
use gyrolens_core::lens::Lens;
use gyrolens_core::lens::check::Reference;
use gyrolens_core::lens::refit::FitResult;

use crate::gui::widgets::plot::{show_with_readout, significant, value_at};
use crate::theme;

/// Points along each r(θ) curve.
const CURVE_POINTS: usize = 200;

/// Residual (px) against image radius (px).
pub fn residuals(ui: &mut egui::Ui, fit: &FitResult) {
    ui.label("residual: error (px) against image radius (px)");
    let points: Vec<[f64; 2]> = fit
        .residual_curve
        .iter()
        .map(|p| [p.radius_px, p.error_px])
        .collect();
    let plot = Plot::new("fit residuals")
        .height(220.0)
        .x_axis_label("image radius, px")
        .y_axis_label("error, px");
    let readout = |p: egui_plot::PlotPoint| {
        let e = value_at(&points, p.x)?;
        Some(format!(
            "at radius {} px: fit − source {} px",
            significant(p.x),
            significant(e)
        ))
    };
    let drawn = points.clone();
    show_with_readout(
        ui,
        plot,
        |plot| {
            plot.line(
                Line::new("fit − source", PlotPoints::from(drawn))
                    .color(theme::series_color(0))
                    .width(1.5),
            );
        },
        readout,
    );
}

/// r(θ) in px (along x) of the source, the fit and the reference projections,
/// up to `max_deg` (or the source's radial limit, if nearer).
pub fn radius_curves(ui: &mut egui::Ui, source: &Lens, fit: &Lens, max_deg: f64) {
    ui.label("r(θ): image radius (px) against angle from the axis (°)");
    let limit = source.model.projection().radial_limit().to_degrees();
    let end = (max_deg * 1.1).min(limit).max(1.0);
    let curve = |rho: &dyn Fn(f64) -> Option<f64>, fx: f64| -> Vec<[f64; 2]> {
        (0..=CURVE_POINTS)
            .filter_map(|i| {
                let deg = end * i as f64 / CURVE_POINTS as f64;
                rho(deg.to_radians()).map(|r| [deg, r * fx])
            })
            .filter(|p| p[1].is_finite())
            .collect()
    };
    let (sp, fp) = (source.model.projection(), fit.model.projection());
    let source_curve = curve(&|t| Some(sp.radius(t)), source.k.fx);
    let fit_curve = curve(&|t| Some(fp.radius(t)), fit.k.fx);
    let top = source_curve.iter().map(|p| p[1]).fold(0.0, f64::max) * 1.5;
    let plot = Plot::new("radius curves")
        .height(220.0)
        // Top left: the curves rise from the bottom left and part at the right.
        .legend(Legend::default().position(Corner::LeftTop))
        .x_axis_label("θ, °")
        .y_axis_label("r, px")
        .include_y(0.0);
    let readout = |p: egui_plot::PlotPoint| {
        let (s, f) = (value_at(&source_curve, p.x)?, value_at(&fit_curve, p.x)?);
        Some(format!(
            "θ {}°: source {} px, fit {} px ({:+.3} px)",
            significant(p.x),
            significant(s),
            significant(f),
            f - s
        ))
    };
    let (source_line, fit_line) = (source_curve.clone(), fit_curve.clone());
    show_with_readout(
        ui,
        plot,
        |plot| {
            for (i, reference) in Reference::ALL.iter().enumerate() {
                // The references at the lens's paraxial focal length, clipped
                // to the plot (rectilinear runs off to infinity near 90°).
                let points: Vec<[f64; 2]> = curve(&|t| reference.rho(t), fit.k.fx)
                    .into_iter()
                    .filter(|p| p[1] <= top)
                    .collect();
                plot.line(
                    Line::new(reference.name(), PlotPoints::from(points))
                        .color(theme::series_color(i + 2).gamma_multiply(0.6))
                        .width(1.0),
                );
            }
            plot.line(
                Line::new("source", PlotPoints::from(source_line))
                    .color(theme::series_color(0))
                    .width(2.5),
            );
            plot.line(
                Line::new("fit", PlotPoints::from(fit_line))
                    .color(theme::series_color(1))
                    .width(1.5),
            );
        },
        readout,
    );
}
