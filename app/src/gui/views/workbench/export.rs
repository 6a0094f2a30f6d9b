//! The workbench's Export section: the profile planned as `gyrolens lens
//! export` plans it (core's one rule), its warnings before it is written,
//! the focal length and identifier fields, and the writing itself.

use std::path::{Path, PathBuf};

use eframe::egui::{self, RichText};
use gyrolens_core::lens::export::{ExportPlan, ExportRequest, ExportWarning};

use super::Workbench;
use crate::theme;

impl Workbench {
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
        self.export_outcome_for = self.planned_profile();
    }

    /// The profile the export would write now, as JSON: what an export's
    /// outcome is about (a changed fit makes it stale).
    fn planned_profile(&self) -> Option<String> {
        self.export_plan().ok()?.profile.to_json().ok()
    }

    pub(super) fn export_section(&mut self, ui: &mut egui::Ui) {
        ui.heading("Export");
        let plan = self.export_plan();
        // What was written (or refused) was another profile once the fit changed.
        if self.export_outcome.is_some() {
            let planned = plan.as_ref().ok().and_then(|p| p.profile.to_json().ok());
            if planned != self.export_outcome_for {
                self.export_outcome = None;
            }
        }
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
                            .desired_width(ui.available_width().min(260.0)),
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
        ui.horizontal_wrapped(|ui| {
            let label = ui.label("to");
            ui.add(
                egui::TextEdit::singleline(&mut self.export_entry)
                    .hint_text("output .json path")
                    .desired_width(ui.available_width().min(260.0)),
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
