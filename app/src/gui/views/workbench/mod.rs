//! The lens workbench: load a lens (clip, profile, a folder of profiles, or
//! typed coefficients), refit it live into another model, see its residuals,
//! r(θ) curves and normalization, compare it with a second lens, and export
//! the result as a Gyroflow lens profile; or make one from a chessboard
//! (the Calibrate section, [`calibrate`]).

pub mod calibrate;
mod compare;
mod export;
mod library;
mod plots;
mod refit;
mod typed;

use std::path::{Path, PathBuf};
use std::time::Instant;

use eframe::egui;
use gyrolens_core::lens::Lens;
use gyrolens_core::lens::diff::ProjectionDiff;
use gyrolens_core::lens::gyroflow::Reading;
use gyrolens_core::lens::refit::{DEFAULT_TOLERANCE_PX, FitResult, Target, Terms, refit};
use gyrolens_core::lens::source::{LoadedLens, lens_from_clip, read_profile_file};

use self::calibrate::Calibrator;
pub use self::library::{LibraryState, Pick};
pub use self::typed::TypedLens;
use super::{View, ViewContext};
use crate::gui::state::document::Document;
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
    /// The profile the outcome is about, as JSON.
    export_outcome_for: Option<String>,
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
            export_outcome_for: None,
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
}

impl Workbench {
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
        ui.horizontal_wrapped(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.profile_entry)
                    .hint_text("profile JSON path")
                    .desired_width(ui.available_width().min(180.0)),
            );
            if ui.button("Load profile").clicked() {
                if self.profile_entry.trim().is_empty() {
                    self.source_error =
                        Some("type the path of a lens profile (.json), or Browse…".into());
                } else {
                    let path = PathBuf::from(self.profile_entry.trim());
                    self.load_profile(&path);
                }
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
            ui.horizontal_wrapped(|ui| {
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
}

/// The file name of `path`, to name a lens by.
pub(super) fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The lens of the profile at `path`, as Gyroflow applies it.
pub(super) fn read_profile(path: &Path) -> Result<LoadedLens, String> {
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

    fn cancel(&mut self) {
        self.library.cancel();
        self.calibrator.cancel();
    }
}

impl Workbench {
    /// Whether a library scan, a calibration or its picture is under way.
    pub fn busy(&self) -> bool {
        self.library.busy() || self.calibrator.busy()
    }
}

#[cfg(test)]
mod tests;
