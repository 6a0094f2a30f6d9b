//! The checker's findings: the counts (each a severity filter), the
//! measured-vs-declared table, and the findings grouped by code with the
//! rule's spec citation and hint; a click shows a finding.

use eframe::egui;

use crate::gui::state::command::Command;
use crate::gui::state::document::Document;
use crate::gui::widgets::json_tree::meaningful;
use crate::gui::widgets::words::counted;
use crate::theme;

/// Which severities the findings panel lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SeverityFilter {
    /// Errors shown.
    pub errors: bool,
    /// Warnings shown.
    pub warnings: bool,
    /// Infos shown.
    pub infos: bool,
}

impl Default for SeverityFilter {
    fn default() -> Self {
        Self {
            errors: true,
            warnings: true,
            infos: true,
        }
    }
}

impl SeverityFilter {
    /// Whether findings of `severity` are listed.
    pub fn shows(&self, severity: gyrolens_core::check::Severity) -> bool {
        use gyrolens_core::check::Severity::*;
        match severity {
            Error => self.errors,
            Warning => self.warnings,
            Info => self.infos,
        }
    }
}

/// The checker's report as `gyrolens check` prints it: the counts (each a
/// filter), the measured-vs-declared table, and the findings grouped by code
/// with the rule's spec citation and hint; clicking one selects its frame.
pub fn findings(ui: &mut egui::Ui, doc: &Document, filter: &mut SeverityFilter) -> Vec<Command> {
    let mut commands = Vec::new();
    let report = &doc.report;
    ui.horizontal(|ui| {
        use gyrolens_core::check::Severity::*;
        for (s, shown) in [
            (Error, &mut filter.errors),
            (Warning, &mut filter.warnings),
            (Info, &mut filter.infos),
        ] {
            let text = egui::RichText::new(counted(report.count(s), &s.to_string()))
                .color(theme::severity(s));
            ui.checkbox(shown, text);
        }
    });
    if report.findings.is_empty() {
        ui.label("No findings: the file follows every rule.");
    }
    egui::ScrollArea::vertical()
        .id_salt("findings")
        .show(ui, |ui| {
            if !report.measured_vs_declared.is_empty() {
                egui::CollapsingHeader::new("Measured vs declared")
                    .default_open(true)
                    .show(ui, |ui| measured_table(ui, &report.measured_vs_declared));
            }
            let mut codes: Vec<&'static str> = Vec::new();
            for f in report.findings.iter().filter(|f| filter.shows(f.severity)) {
                if !codes.contains(&f.code) {
                    codes.push(f.code);
                }
            }
            for code in codes {
                let total = report.code_counts.get(code).copied().unwrap_or(0);
                let first = report
                    .findings
                    .iter()
                    .find(|f| f.code == code)
                    .expect("grouped from findings");
                let title = egui::RichText::new(format!("{code} ({total})"))
                    .color(theme::severity(first.severity));
                egui::CollapsingHeader::new(title)
                    .id_salt(code)
                    .default_open(true)
                    .show(ui, |ui| {
                        if let Some(rule) = gyrolens_core::check::rule_for(code) {
                            ui.label(egui::RichText::new(format!("Spec: {}", rule.spec)).small());
                        }
                        ui.label(egui::RichText::new(&first.hint).italics());
                        for (i, f) in report
                            .findings
                            .iter()
                            .enumerate()
                            .filter(|(_, f)| f.code == code)
                        {
                            let since = f.location.time_us.map_or(String::new(), |t| {
                                format!(
                                    " ({:.3} s since the first frame)",
                                    (t - doc.origin_us()) * 1e-6
                                )
                            });
                            let text = format!("{}{since} — {}", f.location, f.message);
                            if ui.link(text).clicked() {
                                commands.push(Command::ShowFinding(i));
                            }
                        }
                    });
            }
        });
    commands
}

/// The measured-vs-declared rows as a grid, values to a thousandth of their
/// unit (as `gyrolens check` prints them), trailing zeros left out.
fn measured_table(ui: &mut egui::Ui, rows: &[gyrolens_core::check::Comparison]) {
    let shown = |v: Option<f64>| {
        v.map_or_else(
            || "–".to_owned(),
            |v| meaningful((v * 1000.0).round() / 1000.0),
        )
    };
    egui::Grid::new("measured vs declared")
        .striped(true)
        .show(ui, |ui| {
            for heading in ["quantity", "declared", "measured", "unit"] {
                ui.label(egui::RichText::new(heading).strong());
            }
            ui.end_row();
            for row in rows {
                ui.label(row.quantity).on_hover_text(row.note);
                ui.label(shown(row.declared));
                ui.label(shown(row.measured));
                ui.label(row.unit);
                ui.end_row();
            }
        });
}
