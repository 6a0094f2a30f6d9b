//! The app's views, each in its own folder and behind one trait: the shell
//! (`gui::app`) hands the current one a [`ViewContext`] each frame, the view
//! draws its panels into the window and sends [`Command`]s for what changes
//! the document, the selection or the settings; views never reach into one
//! another, and what one view offers another (the optical check's report to
//! the preview, the workbench's lens to the preview, the stabilized residual
//! to the timelines) passes through the context.

pub mod inspect;
pub mod matching;
pub mod optical;
pub mod preview;
pub mod workbench;

use eframe::egui;
use gyrolens_core::lens::Lens;
use gyrolens_core::verify::pipeline::VerifyReport;

use crate::gui::state::command::Command;
use crate::gui::state::document::Document;
use crate::gui::state::selection::Selection;
use crate::gui::state::settings::Settings;

/// What a view gets each frame.
pub struct ViewContext<'a> {
    /// The open file, if any.
    pub doc: Option<&'a Document>,
    /// The selection (changed by commands only).
    pub selection: &'a Selection,
    /// The persisted settings (the view's own options are changed in place).
    pub settings: &'a mut Settings,
    /// Where the view puts what the user asked for.
    pub commands: &'a mut Vec<Command>,
    /// The optical check's report, when it is of the open clip.
    pub verified: Option<&'a VerifyReport>,
    /// The lens loaded in the workbench.
    pub workbench_lens: Option<&'a Lens>,
    /// The workbench's current fit.
    pub workbench_fit: Option<&'a Lens>,
    /// The stabilized preview's residual motion (s since the first frame, px).
    pub residual: &'a [[f64; 2]],
}

impl<'a> ViewContext<'a> {
    /// A context offering nothing from the other views.
    pub fn new(
        doc: Option<&'a Document>,
        selection: &'a Selection,
        settings: &'a mut Settings,
        commands: &'a mut Vec<Command>,
    ) -> Self {
        Self {
            doc,
            selection,
            settings,
            commands,
            verified: None,
            workbench_lens: None,
            workbench_fit: None,
            residual: &[],
        }
    }

    /// Asks for `command`.
    pub fn send(&mut self, command: Command) {
        self.commands.push(command);
    }

    /// The selected frame, 0-based.
    pub fn frame(&self) -> usize {
        self.selection.frame
    }
}

/// One of the app's main views.
pub trait View {
    /// Draws the view's panels into `ui` (the window below the toolbar).
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut ViewContext<'_>);

    /// Whether work the view started is still under way (headless
    /// rendering waits for it).
    fn busy(&self) -> bool {
        false
    }

    /// Waits for the work under way (tests, headless rendering).
    fn wait(&mut self) {}

    /// Stops the work under way, if any.
    fn cancel(&mut self) {}
}
