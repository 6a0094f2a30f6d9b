//! The inspect view: clip metadata and the checker's findings on the left,
//! the timelines in the middle, the frame inspector and the rolling-shutter
//! view on the right.

pub mod findings;
mod findings_strip;
mod inspector;
mod metadata;
mod overlays;
mod shutter;
pub mod timelines;

use eframe::egui;

use self::findings::SeverityFilter;
use self::timelines::TimelineState;
use super::{View, ViewContext};
use crate::gui::state::settings::{LeftTab, RightTab};
use crate::gui::widgets::layout;
use crate::gui::widgets::words::counted;

/// The inspect view's state.
#[derive(Default)]
pub struct Inspect {
    /// The timelines' caches and what they show.
    pub timeline: TimelineState,
    /// Whether a narrow window folded a side panel away.
    narrowing: layout::Narrowing,
    /// Which severities the findings panel lists.
    pub findings_filter: SeverityFilter,
}

impl Inspect {
    /// Forgets what belonged to the file open before.
    pub fn reset(&mut self) {
        self.timeline = TimelineState::default();
    }
}

impl View for Inspect {
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut ViewContext<'_>) {
        let Some(doc) = cx.doc else {
            egui::CentralPanel::default().show(ui, |ui| {
                ui.centered_and_justified(|ui| {
                    ui.label("Open a file (Ctrl+O) or drop one here.");
                });
            });
            return;
        };
        let window = ui.max_rect().width();
        let settings = &mut *cx.settings;
        self.narrowing
            .update(window, &mut settings.show_left, &mut settings.show_right);
        // Two side panels share the window: each may take 27 % of it.
        layout::side(egui::Panel::left("left"), window, 0.27, 340.0).show_collapsible(
            ui,
            &mut settings.show_left,
            |ui| {
                ui.horizontal(|ui| {
                    ui.selectable_value(&mut settings.left_tab, LeftTab::Metadata, "Metadata");
                    let errors = doc.report.count(gyrolens_core::check::Severity::Error);
                    ui.selectable_value(
                        &mut settings.left_tab,
                        LeftTab::Findings,
                        format!("Findings ({})", counted(errors, "error")),
                    );
                });
                ui.separator();
                match settings.left_tab {
                    LeftTab::Metadata => metadata::metadata(ui, doc),
                    LeftTab::Findings => {
                        cx.commands
                            .extend(findings::findings(ui, doc, &mut self.findings_filter))
                    }
                }
            },
        );
        layout::side(egui::Panel::right("right"), window, 0.27, 420.0).show_collapsible(
            ui,
            &mut settings.show_right,
            |ui| {
                ui.horizontal(|ui| {
                    ui.selectable_value(
                        &mut settings.right_tab,
                        RightTab::Inspector,
                        "Frame inspector",
                    );
                    ui.selectable_value(
                        &mut settings.right_tab,
                        RightTab::RollingShutter,
                        "Rolling shutter",
                    );
                });
                ui.separator();
                match settings.right_tab {
                    RightTab::Inspector => inspector::inspector(
                        ui,
                        doc,
                        cx.selection.frame,
                        cx.selection.target.as_deref(),
                    ),
                    RightTab::RollingShutter => {
                        shutter::rolling_shutter(ui, doc, cx.selection.frame)
                    }
                }
            },
        );
        egui::CentralPanel::default().show(ui, |ui| {
            let commands = timelines::timelines(
                ui,
                doc,
                cx.settings,
                &mut self.timeline,
                cx.selection.frame,
                cx.selection.marked_us,
                cx.residual,
                &self.findings_filter,
            );
            cx.commands.extend(commands);
        });
    }
}
