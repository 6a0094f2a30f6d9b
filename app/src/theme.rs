//! The one place colours are chosen: severity words in terminal output, and
//! the app's plot, marker and severity colours.

use std::io::IsTerminal as _;

use eframe::egui::Color32;
use gyrolens_core::check::Severity;

/// Whether standard output takes colour (a terminal, and `NO_COLOR` unset).
pub fn colour_on_stdout() -> bool {
    std::io::stdout().is_terminal() && std::env::var_os("NO_COLOR").is_none()
}

/// Wraps `text` in the ANSI colour of `severity`.
pub fn paint(severity: Severity, text: &str) -> String {
    let code = match severity {
        Severity::Error => "1;31",
        Severity::Warning => "1;33",
        Severity::Info => "1;36",
    };
    format!("\x1b[{code}m{text}\x1b[0m")
}

/// The colour of a severity in the app.
pub fn severity(severity: Severity) -> Color32 {
    match severity {
        Severity::Error => Color32::from_rgb(230, 80, 70),
        Severity::Warning => Color32::from_rgb(230, 170, 40),
        Severity::Info => Color32::from_rgb(90, 170, 230),
    }
}

/// Line colours of a plot's series, x/y/z first.
pub fn series_color(i: usize) -> Color32 {
    const COLORS: [Color32; 6] = [
        Color32::from_rgb(228, 87, 86),
        Color32::from_rgb(89, 161, 79),
        Color32::from_rgb(78, 121, 167),
        Color32::from_rgb(242, 142, 43),
        Color32::from_rgb(176, 122, 161),
        Color32::from_rgb(118, 183, 178),
    ];
    COLORS[i % COLORS.len()]
}

/// The selected frame's cursor.
pub const CURSOR: Color32 = Color32::from_rgb(255, 210, 60);
/// Frame boundaries.
pub const FRAME_LINE: Color32 = Color32::from_rgba_unmultiplied_const(140, 140, 140, 110);
/// A frame's readout window (first row to last row).
pub const READOUT_FILL: Color32 = Color32::from_rgba_unmultiplied_const(60, 110, 220, 45);
/// A frame's exposure window (first row's exposure start to last row's readout).
pub const EXPOSURE_FILL: Color32 = Color32::from_rgba_unmultiplied_const(60, 170, 90, 25);
/// The span OIS/IBIS samples must cover.
pub const COVERAGE_FILL: Color32 = Color32::from_rgba_premultiplied(44, 32, 9, 50);
/// The rows' exposure windows in the rolling-shutter view.
pub const EXPOSURE_BAND: Color32 = Color32::from_rgba_premultiplied(26, 69, 39, 110);
/// The rows' readout instants in the rolling-shutter view.
pub const READOUT_LINE: Color32 = Color32::from_rgb(90, 140, 230);
/// IMU samples: ticks in the rolling-shutter view, lines in the preview's
/// overlay (one palette for both, bright enough to stand out on a picture).
pub const IMU_TICK: Color32 = Color32::from_rgb(26, 230, 242);
/// OIS samples, in both views.
pub const OIS_TICK: Color32 = Color32::from_rgb(255, 140, 26);
/// IBIS samples, in both views.
pub const IBIS_TICK: Color32 = Color32::from_rgb(115, 242, 77);
/// A gap in coverage.
pub const GAP: Color32 = Color32::from_rgb(230, 80, 70);
/// The inspector's highlighted field.
pub const HIGHLIGHT: Color32 = Color32::from_rgba_unmultiplied_const(255, 210, 60, 70);
