//! The vocabulary between the views and the app: what the user asked for,
//! sent by any view while it draws and applied in one place afterwards
//! (`gui::app`), as rerun's viewer sends its system commands.

use std::path::PathBuf;

use gyrolens_core::fix::corrections::Corrections;

use crate::gui::state::settings::Transform;

/// Something the user asked for, applied after drawing.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Open this file.
    Open(PathBuf),
    /// Show the open dialog.
    OpenDialog,
    /// Select a frame (0-based).
    SelectFrame(usize),
    /// Select the frame at this camera-clock time (µs).
    SelectTime(f64),
    /// Show finding `i` of the report.
    ShowFinding(usize),
    /// Show or hide a plot.
    TogglePlot(&'static str),
    /// Set a plot's transform.
    SetTransform(&'static str, Transform),
    /// Set a plot's time offset, ms.
    SetOffset(&'static str, f64),
    /// Overlay a series (an expression over the timelines' series) on a plot.
    AddOverlay(&'static str, String),
    /// Remove a plot's overlaid series, by its place in the plot's list.
    RemoveOverlay(&'static str, usize),
    /// Export the visible data as CSV (to the typed folder, else one chosen in a dialog).
    ExportCsv,
    /// Export the timelines as PNG (to the typed file, else one chosen in a dialog).
    ExportPng,
    /// Write a copy of the clip with these corrections to this file.
    WriteCorrected(PathBuf, Box<Corrections>),
}
