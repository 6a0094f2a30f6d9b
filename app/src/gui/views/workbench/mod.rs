//! The lens workbench: load a lens (clip, profile, a folder of profiles, or
//! typed coefficients), refit it live into another model, see its residuals,
//! r(θ) curves and normalization, compare it with a second lens, and export
//! the result as a Gyroflow lens profile; or make one from a chessboard
//! (the Calibrate section, [`calibrate`]).

pub mod calibrate;
mod library;
mod plots;
mod typed;

use std::path::{Path, PathBuf};
use std::time::Instant;

use eframe::egui::{self, RichText};
use gyrolens_core::lens::check::{
    Normalization, SensorGeometry, normalization, normalized, references_text,
};
use gyrolens_core::lens::diff::{Frames, ProjectionDiff, grid_for, projection_diff};
use gyrolens_core::lens::export::{ExportPlan, ExportRequest, ExportWarning};
use gyrolens_core::lens::gyroflow::Reading;
use gyrolens_core::lens::refit::{
    DEFAULT_TOLERANCE_PX, FitResult, MAX_TERMS, Target, Terms, refit,
};
use gyrolens_core::lens::source::{LoadedLens, lens_from_clip, read_profile_file};
use gyrolens_core::lens::{Lens, Model};

use self::calibrate::Calibrator;
pub use self::library::{LibraryState, Pick};
pub use self::typed::TypedLens;
use super::{View, ViewContext};
use crate::gui::state::document::Document;
use crate::gui::widgets::heat::{self, Scale};
use crate::gui::widgets::layout;
use crate::theme;

/// What the refit is asked for: a new request means a new fit.
#[derive(Debug, Clone, PartialEq)]
struct FitRequest {
    lens: Lens,
    target: Target,
    max_angle: Option<f64>,
}

/// What the second lens of the comparison is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CompareWith {
    /// The current fit.
    Fit,
    /// A profile loaded for the comparison.
    Profile,
}

/// The workbench's state.
pub struct Workbench {
    /// The lens being worked on.
    pub source: Option<LoadedLens>,
    /// Why the last load failed.
    pub source_error: Option<String>,
    /// The profile path being typed.
    pub profile_entry: String,
    /// The profile folder and its search.
    pub library: LibraryState,
    /// A lens being typed in.
    pub typed: TypedLens,
    /// The refit's target model.
    pub target: Target,
    /// GenericPolynomial terms when not automatic.
    pub terms: usize,
    /// Choose the fewest terms under the tolerance.
    pub auto_terms: bool,
    /// The tolerance of `auto`, px.
    pub tolerance_px: f64,
    /// Fit over the whole frame (to the farthest corner).
    pub full_field: bool,
    /// Otherwise, up to this angle from the axis, degrees.
    pub max_angle_deg: f64,
    /// The comparison's second lens.
    pub compare_with: CompareWith,
    /// The comparison profile path being typed.
    pub compare_entry: String,
    /// The comparison profile.
    pub compare_lens: Option<LoadedLens>,
    /// Why the comparison profile could not be loaded.
    pub compare_error: Option<String>,
    /// Where to export.
    pub export_entry: String,
    /// The exported lens's focal length, mm, as typed (empty: the lens's own).
    pub export_focal_mm: String,
    /// The exported profile's identifier, as typed (empty: a new one made for it).
    pub export_identifier: String,
    /// What the last export did.
    pub export_outcome: Option<String>,
    /// Write an export the plan refuses (a refit over its tolerance or folding over).
    pub export_anyway: bool,
    /// How long the last refit took, ms.
    pub refit_ms: Option<f64>,
    /// The Calibrate section: a lens made from a chessboard.
    pub calibrator: Calibrator,
    fit: Option<(FitRequest, Result<FitResult, String>)>,
    /// The comparison as the two cameras stand, and aligned.
    diff: Option<(Lens, Lens, [ProjectionDiff; 2])>,
    /// Whether the comparison's map shows the aligned difference.
    pub compare_aligned: bool,
}

impl Default for Workbench {
    fn default() -> Self {
        Self {
            source: None,
            source_error: None,
            profile_entry: String::new(),
            library: LibraryState::default(),
            typed: TypedLens::default(),
            target: Target::Generic(Terms::Fixed(4)),
            terms: 5,
            auto_terms: true,
            tolerance_px: DEFAULT_TOLERANCE_PX,
            full_field: true,
            max_angle_deg: 60.0,
            compare_with: CompareWith::Fit,
            compare_entry: String::new(),
            compare_lens: None,
            compare_error: None,
            export_entry: String::new(),
            export_focal_mm: String::new(),
            export_identifier: String::new(),
            export_outcome: None,
            export_anyway: false,
            refit_ms: None,
            calibrator: Calibrator::default(),
            fit: None,
            diff: None,
            compare_aligned: true,
        }
    }
}

impl Workbench {
    /// Sets the lens being worked on, or the error that stopped it.
    pub fn set_source(&mut self, loaded: Result<LoadedLens, String>) {
        match loaded {
            Ok(l) => {
                self.max_angle_deg = l.lens.field_of_view_half_angle().to_degrees();
                self.source = Some(l);
                self.source_error = None;
            }
            Err(e) => self.source_error = Some(e),
        }
    }

    /// Loads the profile at `path`.
    pub fn load_profile(&mut self, path: &Path) {
        self.profile_entry = path.display().to_string();
        self.set_source(read_profile(path));
    }

    /// Loads the clip's lens at 0-based `frame`.
    pub fn load_from_clip(&mut self, doc: &Document, frame: usize) {
        self.set_source(lens_from_clip(&doc.clip, frame + 1).map_err(|e| e.to_string()));
    }

    /// The refit target of the current settings.
    pub fn target(&self) -> Target {
        match self.target {
            Target::Generic(_) => Target::Generic(self.terms_setting()),
            other => other,
        }
    }

    /// The GenericPolynomial terms the controls ask for.
    fn terms_setting(&self) -> Terms {
        if self.auto_terms {
            Terms::Auto {
                tolerance_px: self.tolerance_px,
            }
        } else {
            Terms::Fixed(self.terms)
        }
    }

    /// Refits when the request changed; returns the current fit.
    pub fn refit(&mut self) -> Option<&Result<FitResult, String>> {
        let lens = self.source.as_ref()?.lens.clone();
        let request = FitRequest {
            lens,
            target: self.target(),
            max_angle: (!self.full_field).then(|| self.max_angle_deg.to_radians()),
        };
        if self.fit.as_ref().is_none_or(|(r, _)| *r != request) {
            let start = Instant::now();
            let result =
                refit(&request.lens, request.target, request.max_angle).map_err(|e| e.to_string());
            self.refit_ms = Some(start.elapsed().as_secs_f64() * 1e3);
            self.fit = Some((request, result));
        }
        self.fit.as_ref().map(|(_, r)| r)
    }

    /// The current fit, if it succeeded.
    pub fn fit(&self) -> Option<&FitResult> {
        self.fit.as_ref().and_then(|(_, r)| r.as_ref().ok())
    }

    /// The lens an export writes: the fit when there is one, else the source.
    fn result_lens(&self) -> Option<(Lens, f64)> {
        if let Some(f) = self.fit() {
            return Some((f.lens.clone(), f.rms_px));
        }
        self.source
            .as_ref()
            .map(|s| (s.lens.clone(), s.facts.rms_error))
    }

    /// The profile the export would write and what is wrong with it, as
    /// `gyrolens lens export` plans it (core's one rule), or why there is none.
    pub fn export_plan(&self) -> Result<ExportPlan, String> {
        let source = self.source.as_ref().ok_or("load a lens first")?;
        let (lens, rms) = self.result_lens().ok_or("nothing to export")?;
        let typed_mm = self.export_focal_mm.trim();
        let focal_length_mm = if typed_mm.is_empty() {
            None
        } else {
            match typed_mm.trim_end_matches("mm").trim().parse::<f64>() {
                Ok(mm) => Some(mm),
                Err(_) => {
                    return Err(format!(
                        "focal length: {typed_mm:?} is not a length in mm above 0"
                    ));
                }
            }
        };
        ExportPlan::new(ExportRequest {
            source,
            lens,
            rms_px: rms,
            fit: self.fit().map(|f| (f, self.tolerance_px)),
            focal_length_mm,
            identifier: Some(self.export_identifier.clone()),
        })
        .map_err(|e| e.to_string())
    }

    /// Writes the result as a Gyroflow lens profile to `path` (as `gyrolens lens export` does).
    pub fn export(&mut self, path: &Path) {
        let outcome = (|| {
            let plan = self.export_plan()?;
            if let Some(why) = plan.refusal()
                && !self.export_anyway
            {
                return Err(format!("{why} (tick \"write it anyway\" to export it)"));
            }
            let (profile, warnings) = (&plan.profile, &plan.warnings);
            let text = profile.to_json().map_err(|e| e.to_string())?;
            // Never over the profiles it was made from.
            let (source, second) = (
                PathBuf::from(self.profile_entry.trim()),
                PathBuf::from(self.compare_entry.trim()),
            );
            gyrolens_core::partial::write_complete(
                path,
                (text + "\n").as_bytes(),
                &[&source, &second],
            )
            .map_err(|e| format!("{}: {e}", path.display()))?;
            let written = profile
                .lens()
                .map(|l| {
                    format!(
                        " ({} {:?})",
                        l.model.projection().name(),
                        l.model.projection().coefficients()
                    )
                })
                .unwrap_or_default();
            Ok::<_, String>(format!(
                "wrote {}{written}, identifier {}{}",
                path.display(),
                profile.identifier.as_deref().unwrap_or("(none)"),
                if warnings.is_empty() {
                    String::new()
                } else {
                    format!(", with {} warnings", warnings.len())
                }
            ))
        })();
        self.export_outcome = Some(outcome.unwrap_or_else(|e| format!("not exported: {e}")));
    }

    /// Makes the profile at `path` the comparison's second lens.
    pub fn compare_with_profile(&mut self, path: &Path) {
        self.compare_with = CompareWith::Profile;
        self.compare_entry = path.display().to_string();
        match read_profile(path) {
            Ok(l) => {
                self.compare_lens = Some(l);
                self.compare_error = None;
            }
            Err(e) => self.compare_error = Some(e),
        }
    }

    /// The lens the comparison sets against the source.
    fn compare_lens(&self) -> Option<Lens> {
        match self.compare_with {
            CompareWith::Fit => self.fit().map(|f| f.lens.clone()),
            CompareWith::Profile => self.compare_lens.as_ref().map(|l| l.lens.clone()),
        }
    }

    /// The projection difference of the source and the comparison lens, as
    /// the two cameras stand and aligned (as mrcal compares).
    pub fn diff(&mut self) -> Option<&[ProjectionDiff; 2]> {
        let a = self.source.as_ref()?.lens.clone();
        let b = self.compare_lens()?;
        if self
            .diff
            .as_ref()
            .is_none_or(|(da, db, _)| *da != a || *db != b)
        {
            let (columns, rows) = grid_for(&a, 64);
            let d = [Frames::AsFitted, Frames::Aligned]
                .map(|frames| projection_diff(&a, &b, columns, rows, frames));
            self.diff = Some((a, b, d));
        }
        self.diff.as_ref().map(|(_, _, d)| d)
    }

    /// The source panel: where the lens comes from.
    pub fn source_panel(&mut self, ui: &mut egui::Ui, doc: Option<&Document>, frame: usize) {
        ui.heading("Lens");
        match &self.source {
            Some(s) => {
                ui.label(format!(
                    "{} · {}",
                    s.origin,
                    s.lens.model.projection().name()
                ));
            }
            None => {
                ui.label("No lens loaded.");
            }
        }
        if let Some(e) = &self.source_error {
            ui.colored_label(theme::GAP, e);
        }
        ui.separator();
        if ui
            .add_enabled(
                doc.is_some(),
                egui::Button::new("From the clip at this frame"),
            )
            .clicked()
            && let Some(doc) = doc
        {
            self.load_from_clip(doc, frame);
        }
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.profile_entry)
                    .hint_text("profile JSON path")
                    .desired_width(180.0),
            );
            if ui.button("Load profile").clicked() {
                let path = PathBuf::from(self.profile_entry.trim());
                self.load_profile(&path);
            }
            if ui.button("Browse…").clicked() {
                match rfd::FileDialog::new()
                    .add_filter("lens profile", &["json"])
                    .pick_file()
                {
                    Some(path) => self.load_profile(&path),
                    None => self.source_error = Some(
                        "No file was chosen (or no file dialog is available here): type the path."
                            .into(),
                    ),
                }
            }
        });
        ui.separator();
        self.library.controls(ui);
        ui.separator();
        if let Some(lens) = self.typed.ui(ui) {
            self.set_source(lens);
        }
        ui.separator();
        if let Some(lens) = self.calibrator.section(ui) {
            self.calibrator.showing = false;
            self.set_source(lens);
        }
    }

    /// The refit, plots, normalization, comparison and export.
    pub fn main_panel(&mut self, ui: &mut egui::Ui) {
        let (has_library, has_calibration) = (
            self.library.library.is_some(),
            self.calibrator.result.is_some(),
        );
        if has_library || has_calibration {
            ui.horizontal(|ui| {
                let (library, calibration) = (self.library.showing, self.calibrator.showing);
                if ui
                    .selectable_label(!library && !calibration, "Lens")
                    .clicked()
                {
                    (self.library.showing, self.calibrator.showing) = (false, false);
                }
                if has_library
                    && ui
                        .selectable_label(library && !calibration, "Library")
                        .clicked()
                {
                    (self.library.showing, self.calibrator.showing) = (true, false);
                }
                if has_calibration && ui.selectable_label(calibration, "Calibration").clicked() {
                    (self.library.showing, self.calibrator.showing) = (false, true);
                }
            });
            if self.calibrator.showing && has_calibration {
                self.calibrator.main_view(ui);
                return;
            }
            if self.library.showing && has_library {
                match self.library.table(ui) {
                    Some(Pick::Load(path)) => {
                        self.load_profile(&path);
                        self.library.showing = false;
                    }
                    Some(Pick::Compare(path)) => {
                        self.compare_with_profile(&path);
                        self.library.showing = false;
                    }
                    None => {}
                }
                return;
            }
        }
        if self.source.is_none() {
            ui.centered_and_justified(|ui| {
                ui.label("Load a lens on the left: from the clip, a profile, a folder of profiles, or typed in.");
            });
            return;
        }
        egui::ScrollArea::vertical().show(ui, |ui| {
            self.refit_controls(ui);
            let fit = self.refit().cloned();
            match &fit {
                Some(Ok(f)) => self.fit_results(ui, f),
                Some(Err(e)) => {
                    ui.colored_label(theme::GAP, format!("No fit: {e}"));
                }
                None => {}
            }
            ui.separator();
            self.normalization_section(ui);
            ui.separator();
            self.compare_section(ui);
            ui.separator();
            self.export_section(ui);
        });
    }

    fn refit_controls(&mut self, ui: &mut egui::Ui) {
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

    fn fit_results(&self, ui: &mut egui::Ui, f: &FitResult) {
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
    fn normalization_section(&mut self, ui: &mut egui::Ui) {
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

    fn compare_section(&mut self, ui: &mut egui::Ui) {
        ui.heading("Compare");
        ui.horizontal_wrapped(|ui| {
            ui.label("the lens against");
            ui.selectable_value(&mut self.compare_with, CompareWith::Fit, "the fit");
            ui.selectable_value(&mut self.compare_with, CompareWith::Profile, "a profile");
            if self.compare_with == CompareWith::Profile {
                ui.add(
                    egui::TextEdit::singleline(&mut self.compare_entry)
                        .hint_text("second profile path")
                        .desired_width(220.0),
                );
                let mut chosen = ui
                    .button("Load second")
                    .clicked()
                    .then(|| PathBuf::from(self.compare_entry.trim()));
                if ui.button("Browse…").clicked() {
                    chosen = rfd::FileDialog::new()
                        .add_filter("lens profile", &["json"])
                        .pick_file();
                    if chosen.is_none() {
                        self.compare_error = Some("No file was chosen (or no file dialog is available here): type the path.".into());
                    }
                }
                if let Some(path) = chosen {
                    self.compare_with_profile(&path);
                }
            }
        });
        if let Some(e) = &self.compare_error {
            ui.colored_label(theme::GAP, e);
        }
        if let (CompareWith::Profile, Some(l)) = (self.compare_with, &self.compare_lens) {
            ui.label(format!(
                "second lens: {} · {}",
                l.origin,
                l.lens.model.projection().name()
            ));
        }
        let (width, height) = match &self.source {
            Some(s) => (f64::from(s.lens.width), f64::from(s.lens.height)),
            None => return,
        };
        let Some([fitted, aligned]) = self.diff().cloned() else {
            ui.label("Nothing to compare with yet.");
            return;
        };
        ui.label(format!(
            "as the cameras stand: worst {:.4} px, RMS {:.4} px; aligned (the second turned {:.4}° onto the first, a rotation any pose absorbs): worst {:.4} px, RMS {:.4} px",
            fitted.worst_px, fitted.rms_px, aligned.rotation_deg, aligned.worst_px, aligned.rms_px
        ));
        ui.checkbox(
            &mut self.compare_aligned,
            "map the aligned difference (as mrcal compares)",
        );
        let d = if self.compare_aligned {
            aligned
        } else {
            fitted
        };
        let finite: Vec<f64> = d
            .values_px
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let mut sorted = finite.clone();
        sorted.sort_by(f64::total_cmp);
        let quantile = |q: f64| {
            sorted
                .get(((sorted.len().max(1) - 1) as f64 * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        ui.label(format!(
            "projection difference over the frame: worst {:.4} px, RMS {:.4} px, median {:.4} px, 95th percentile {:.4} px{}",
            d.worst_px,
            d.rms_px,
            quantile(0.5),
            quantile(0.95),
            if d.uncovered > 0 {
                format!(
                    ", {} of {} grid points outside one of the lenses",
                    d.uncovered,
                    d.values_px.len()
                )
            } else {
                String::new()
            }
        ));
        // Robust: a few points where a lens folds over (tens of thousands of
        // px) take the top colour instead of flattening the rest.
        let scale = Scale::robust(&finite);
        let map_width = (ui.available_width() - heat::AXIS_ROOM.x).clamp(120.0, 480.0);
        let size = egui::vec2(map_width, map_width * (height / width) as f32)
            + heat::AXIS_ROOM
            + egui::vec2(0.0, heat::AXIS_TOP);
        let (rect, response) = ui.allocate_exact_size(size, egui::Sense::hover());
        let map_rect = egui::Rect::from_min_max(
            rect.min + egui::vec2(heat::AXIS_ROOM.x, heat::AXIS_TOP),
            rect.max - egui::vec2(0.0, heat::AXIS_ROOM.y),
        );
        let painter = ui.painter_at(rect);
        let values: Vec<Option<f64>> = d
            .values_px
            .iter()
            .map(|v| v.is_finite().then_some(*v))
            .collect();
        heat::cells(&painter, map_rect, d.grid_width, &values, scale);
        heat::pixel_axes(&painter, map_rect, [width, height]);
        if let Some(p) = response.hover_pos().filter(|p| map_rect.contains(*p)) {
            let u = ((p - map_rect.min) / map_rect.size())
                .clamp(egui::Vec2::ZERO, egui::Vec2::splat(0.999));
            let (c, r) = (
                (u.x * d.grid_width as f32) as usize,
                (u.y * d.grid_height as f32) as usize,
            );
            let v = d.values_px[r * d.grid_width + c];
            response.on_hover_text_at_pointer(format!(
                "at ({:.0}, {:.0}) px: {}",
                f64::from(u.x) * width,
                f64::from(u.y) * height,
                if v.is_finite() {
                    format!("{v:.4} px")
                } else {
                    "outside one of the lenses".to_owned()
                }
            ));
        }
        heat::colour_bar(ui, scale, "px of difference");
        if d.uncovered > 0 {
            ui.label(RichText::new("grey: a grid point one of the lenses does not reach").small());
        }
    }

    fn export_section(&mut self, ui: &mut egui::Ui) {
        ui.heading("Export");
        let plan = self.export_plan();
        let automatic = self
            .source
            .as_ref()
            .and_then(|s| {
                let (lens, rms) = self.result_lens()?;
                s.export_profile(&lens, rms).identifier
            })
            .unwrap_or_default();
        let own_mm = self
            .result_lens()
            .and_then(|(l, _)| l.focal_length_mm)
            .map_or_else(
                || "none: type it".to_owned(),
                |mm| format!("{mm:.4} (the lens's)"),
            );
        egui::Grid::new("export fields")
            .num_columns(2)
            .show(ui, |ui| {
                for (name, text, hint) in [
                    ("focal length, mm", &mut self.export_focal_mm, own_mm),
                    ("identifier", &mut self.export_identifier, automatic),
                ] {
                    let label = ui.label(name);
                    ui.add(
                        egui::TextEdit::singleline(text)
                            .hint_text(hint)
                            .desired_width(260.0),
                    )
                    .labelled_by(label.id);
                    ui.end_row();
                }
            });
        match &plan {
            Ok(plan) => {
                for w in &plan.warnings {
                    let severity = if w.blocks() {
                        gyrolens_core::check::Severity::Error
                    } else {
                        gyrolens_core::check::Severity::Warning
                    };
                    ui.colored_label(theme::severity(severity), app_words(w));
                }
                if plan.refusal().is_some() {
                    ui.checkbox(&mut self.export_anyway, "write it anyway");
                }
            }
            Err(e) => {
                ui.colored_label(theme::GAP, e);
            }
        }
        ui.horizontal(|ui| {
            let label = ui.label("to");
            ui.add(
                egui::TextEdit::singleline(&mut self.export_entry)
                    .hint_text("output .json path")
                    .desired_width(260.0),
            )
            .labelled_by(label.id);
            if ui.button("Export profile").clicked() && !self.export_entry.trim().is_empty() {
                let path = PathBuf::from(self.export_entry.trim());
                self.export(&path);
            }
            if ui.button("Save as…").clicked() {
                match rfd::FileDialog::new()
                    .add_filter("lens profile", &["json"])
                    .set_file_name("lens.json")
                    .save_file()
                {
                    Some(path) => {
                        self.export_entry = path.display().to_string();
                        self.export(&path);
                    }
                    None => self.export_outcome = Some(
                        "No file was chosen (or no file dialog is available here): type the path."
                            .into(),
                    ),
                }
            }
        });
        ui.label(RichText::new("writes the fit (or the lens, without one) as a Gyroflow lens profile, as `gyrolens lens export` does").small());
        if let Some(o) = &self.export_outcome {
            ui.label(o);
        }
    }
}

/// A warning with the workbench's advice: the field that mends it.
fn app_words(warning: &ExportWarning) -> String {
    let word = if warning.blocks() {
        "refused"
    } else {
        "warning"
    };
    match warning {
        ExportWarning::NoFocalLength => {
            format!(
                "{word}: {}: type it in the focal length field",
                warning.message()
            )
        }
        _ => format!("{word}: {}", warning.message()),
    }
}

/// The file name of `path`, to name a lens by.
fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The lens of the profile at `path`, as Gyroflow applies it.
fn read_profile(path: &Path) -> Result<LoadedLens, String> {
    read_profile_file(path, &file_name(path), Reading::Gyroflow).map_err(|e| e.to_string())
}

impl View for Workbench {
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut ViewContext<'_>) {
        let window = ui.max_rect().width();
        let (doc, frame) = (cx.doc, cx.frame());
        layout::side(egui::Panel::left("workbench source"), window, 0.34, 380.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.source_panel(ui, doc, frame));
        });
        egui::CentralPanel::default().show(ui, |ui| self.main_panel(ui));
    }

    fn busy(&self) -> bool {
        Workbench::busy(self)
    }

    fn wait(&mut self) {
        self.library.wait();
        self.calibrator.finish();
    }
}

impl Workbench {
    /// Whether a library scan, a calibration or its picture is under way.
    pub fn busy(&self) -> bool {
        self.library.busy() || self.calibrator.busy()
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

#[cfg(test)]
mod tests;
