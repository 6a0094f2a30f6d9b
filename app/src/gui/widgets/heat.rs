//! Heat maps over a frame, shared by the calibration's maps and the lens
//! comparison: a robust colour scale (so a few extreme cells do not flatten
//! the rest), the cells drawn with it, pixel axes, and the colour bar.

use eframe::egui::{self, Color32, Pos2, Rect, Vec2};
use gyrolens_core::images::colormap::colormap;

use super::{colorbar, ticks};

/// Cells without a value.
const EMPTY: Color32 = Color32::from_gray(60);

/// A colour scale: linear from 0, or logarithmic between the values' 5th and
/// 95th percentiles. Values past its ends take the ends' colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    /// The value at the dark end.
    pub low: f64,
    /// The value at the bright end.
    pub high: f64,
    /// Logarithmic between `low` and `high`.
    pub log: bool,
}

impl Scale {
    /// The scale of the finite `values`; a logarithmic one over the positive values.
    pub fn of(values: impl Iterator<Item = f64>, log: bool) -> Self {
        let mut v: Vec<f64> = values
            .filter(|v| v.is_finite() && (!log || *v > 0.0))
            .collect();
        if v.is_empty() {
            return Self {
                low: if log { 1e-3 } else { 0.0 },
                high: 1.0,
                log,
            };
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        let high = at(0.95).max(1e-12);
        let low = if log { at(0.05).min(high / 10.0) } else { 0.0 };
        Self { low, high, log }
    }

    /// Logarithmic when the middle of the values spans more than a decade
    /// (differences from 0.001 to 1 px, or a few folded points at 10⁴ px),
    /// linear otherwise.
    pub fn robust(values: &[f64]) -> Self {
        let log = Self::of(values.iter().copied(), true);
        let positive = values.iter().filter(|v| v.is_finite() && **v > 0.0).count();
        let wide = positive * 2 > values.len() && {
            let mut p: Vec<f64> = values
                .iter()
                .copied()
                .filter(|v| v.is_finite() && *v > 0.0)
                .collect();
            p.sort_by(f64::total_cmp);
            p[(p.len() - 1) * 5 / 100] * 10.0 < p[(p.len() - 1) * 95 / 100]
        };
        if wide {
            log
        } else {
            Self::of(values.iter().copied(), false)
        }
    }

    /// Where `v` falls, 0–1 (clamped).
    pub fn place(&self, v: f64) -> f64 {
        let t = if self.log {
            (v.max(1e-300).ln() - self.low.ln()) / (self.high.ln() - self.low.ln())
        } else {
            (v - self.low) / (self.high - self.low)
        };
        if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) }
    }

    /// The colour of `v`, grey when it has none.
    pub fn colour(&self, v: Option<f64>) -> Color32 {
        match v {
            Some(v) if v.is_finite() => {
                let [r, g, b] = colormap(self.place(v));
                Color32::from_rgb(r, g, b)
            }
            _ => EMPTY,
        }
    }
}

/// Draws `values` (row-major, `columns` across) over `rect` in `scale`'s colours.
pub fn cells(
    painter: &egui::Painter,
    rect: Rect,
    columns: usize,
    values: &[Option<f64>],
    scale: Scale,
) {
    let columns = columns.max(1);
    let rows = values.len().div_ceil(columns).max(1);
    let (cw, ch) = (rect.width() / columns as f32, rect.height() / rows as f32);
    for (cell, value) in values.iter().enumerate() {
        let (c, r) = (cell % columns, cell / columns);
        let min = rect.min + Vec2::new(c as f32 * cw, r as f32 * ch);
        // Abutting cells (a fine grid) overlap by a hair so no seams show.
        let cell_rect = Rect::from_min_size(min, Vec2::new(cw + 0.5, ch + 0.5));
        painter.rect_filled(cell_rect, 0.0, scale.colour(*value));
    }
}

/// Room the pixel axes take: left of and under the frame, points.
pub const AXIS_ROOM: Vec2 = Vec2::new(44.0, 18.0);
/// Room above the frame for half of the top label, points.
pub const AXIS_TOP: f32 = 7.0;

/// Image-pixel axes along the left and bottom of `rect`, which shows an
/// image `size` px wide and high.
pub fn pixel_axes(painter: &egui::Painter, rect: Rect, size: [f64; 2]) {
    let font = egui::FontId::proportional(11.0);
    let colour = Color32::LIGHT_GRAY;
    let tick = |from: Pos2, to: Pos2| painter.line_segment([from, to], (1.0, colour));
    for (axis, length) in [(0, rect.width()), (1, rect.height())] {
        let [_, step, _] = ticks::steps(size[axis], 5.0);
        let mut v = 0.0;
        while v <= size[axis] + 1e-9 {
            let along = (v / size[axis].max(1.0)) as f32 * length;
            let text = format!("{v:.0}");
            if axis == 0 {
                let x = rect.left() + along;
                tick(
                    Pos2::new(x, rect.bottom()),
                    Pos2::new(x, rect.bottom() + 4.0),
                );
                painter.text(
                    Pos2::new(x, rect.bottom() + 4.0),
                    egui::Align2::CENTER_TOP,
                    text,
                    font.clone(),
                    colour,
                );
            } else {
                let y = rect.top() + along;
                tick(Pos2::new(rect.left() - 4.0, y), Pos2::new(rect.left(), y));
                painter.text(
                    Pos2::new(rect.left() - 6.0, y),
                    egui::Align2::RIGHT_CENTER,
                    text,
                    font.clone(),
                    colour,
                );
            }
            v += step;
        }
    }
}

/// A map's value in words: a count as the whole number it is, anything else
/// to four significant digits.
pub fn value_text(v: f64) -> String {
    if v.is_finite() && v.fract() == 0.0 && v.abs() < 1e9 {
        format!("{v:.0}")
    } else {
        super::plot::significant(v)
    }
}

/// A horizontal colour bar over `scale`, its ends labelled in `unit`.
pub fn colour_bar(ui: &mut egui::Ui, scale: Scale, unit: &str) {
    let low = if scale.log {
        format!("≤ {}", value_text(scale.low))
    } else {
        "0".to_owned()
    };
    let kind = if scale.log { "logarithmic" } else { "linear" };
    let high = format!("≥ {} {unit} ({kind})", value_text(scale.high));
    colorbar::bar(ui, 200.0, map_colour, &low, &high);
}

/// The colour map's colour at `t` (0–1).
pub fn map_colour(t: f64) -> Color32 {
    let [r, g, b] = colormap(t);
    Color32::from_rgb(r, g, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_read_as_whole_numbers_and_the_rest_to_four_digits() {
        assert_eq!(value_text(13.0), "13");
        assert_eq!(value_text(0.0), "0");
        assert_eq!(value_text(2.2696), "2.270");
        assert_eq!(value_text(0.012345), "0.01235");
        assert_eq!(value_text(f64::NAN), "–");
    }

    #[test]
    fn the_log_scale_spans_the_middle_of_the_values_and_places_them_in_order() {
        let values: Vec<f64> = (0..100)
            .map(|i| 10f64.powf(i as f64 / 25.0 - 2.0))
            .collect();
        let scale = Scale::of(values.iter().copied(), true);
        assert!(
            scale.low > 0.0 && scale.high > 10.0 * scale.low,
            "{scale:?}"
        );
        assert!(scale.place(scale.low).abs() < 1e-9);
        assert!((scale.place(scale.high) - 1.0).abs() < 1e-9);
        assert!(scale.place(0.1) < scale.place(1.0));
        assert_eq!(Scale::of(values.iter().copied(), false).low, 0.0);
        assert_eq!(Scale::of(std::iter::empty(), true).high, 1.0);
    }

    #[test]
    fn a_few_folded_points_do_not_flatten_the_rest() {
        // Differences of 0.01–0.5 px, and 3 % folded at tens of thousands of px.
        let mut values: Vec<f64> = (0..97).map(|i| 0.01 + 0.005 * i as f64).collect();
        values.extend([37_754.0, 20_000.0, 9_000.0]);
        let scale = Scale::robust(&values);
        assert!(scale.high < 1.0, "{scale:?}");
        // The ordinary differences spread over the colours...
        assert!(scale.place(0.5) - scale.place(0.02) > 0.5, "{scale:?}");
        // ...and the folded ones take the top colour.
        assert_eq!(scale.place(37_754.0), 1.0);
    }

    #[test]
    fn identical_lenses_get_a_linear_scale_without_nan() {
        let scale = Scale::robust(&[0.0; 50]);
        assert!(!scale.log);
        assert_eq!(scale.place(0.0), 0.0);
        assert_eq!(scale.place(f64::NAN), 0.0);
    }
}
