//! What every plot of the app shares: which axes the mouse moves, and how a
//! value under the pointer is written.

/// What the mouse moves on a timeline: time alone. The plain wheel scrolls
/// the column (a vertical scroll is not the plot's), Shift+wheel (a horizontal
/// scroll) pans time, Ctrl+wheel zooms it, and the value axis follows the
/// data shown.
pub const TIME_ONLY: [bool; 2] = [true, false];

/// `v` to four significant digits, without a trailing exponent for everyday sizes.
pub fn significant(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 9) as usize;
    format!("{v:.digits$}")
}
