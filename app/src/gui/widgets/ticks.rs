//! Axis ticks for the app's plots: steps of 1, 2 or 5 × 10ⁿ giving a chosen
//! number of labels across the range, or labels a chosen distance apart on
//! screen at any zoom (egui_plot's default, powers of ten, leaves a small
//! range with one label, "0"), and labels with as many decimals as the step
//! needs.

use egui_plot::{GridInput, GridMark, Plot, uniform_grid_spacer};

/// Points between labels on a horizontal axis: at least this, less than
/// 2.5 times it (egui_plot hides labels closer than 60 points and fades
/// them up to 80).
pub const X_LABEL_POINTS: f64 = 80.0;
/// Points between labels on a vertical axis (egui_plot hides them closer
/// than 20).
pub const Y_LABEL_POINTS: f64 = 30.0;
/// egui_plot's smallest grid spacing, points: its `base_step_size` is the
/// plot units across this many points (the plots keep its default).
const GRID_MIN_POINTS: f64 = 8.0;

/// The minor, labelled and major step sizes for about `labels` labels over `span`.
pub fn steps(span: f64, labels: f64) -> [f64; 3] {
    let span = if span.is_finite() {
        span.abs().max(1e-12)
    } else {
        1.0
    };
    let raw = span / labels.max(1.0);
    let magnitude = 10f64.powf(raw.log10().floor());
    // The minor and major steps are nice numbers too (a major step of 2.5
    // would be labelled "2"): 0.2 | 1 | 5, 1 | 2 | 10, 1 | 5 | 10.
    let (mantissa, minor, major) = match raw / magnitude {
        n if n < 1.5 => (1.0, 0.2, 5.0),
        n if n < 3.5 => (2.0, 1.0, 10.0),
        n if n < 7.5 => (5.0, 1.0, 10.0),
        _ => (10.0, 2.0, 50.0),
    };
    [minor * magnitude, mantissa * magnitude, major * magnitude]
}

/// The minor, labelled and major steps for labels at least `points` apart,
/// with `per_point` plot units to a point: the smallest 1-2-5 step as wide.
pub fn steps_every(per_point: f64, points: f64) -> [f64; 3] {
    let least = per_point.abs() * points;
    let least = if least.is_finite() && least > 0.0 {
        least
    } else {
        1.0
    };
    let magnitude = 10f64.powf(least.log10().floor());
    let (mantissa, minor, major) = match least / magnitude {
        n if n <= 1.0 + 1e-9 => (1.0, 0.2, 5.0),
        n if n <= 2.0 + 1e-9 => (2.0, 1.0, 10.0),
        n if n <= 5.0 + 1e-9 => (5.0, 1.0, 10.0),
        _ => (10.0, 2.0, 50.0),
    };
    [minor * magnitude, mantissa * magnitude, major * magnitude]
}

/// A grid spacer labelling every `points` to 2.5 × `points` on screen, at any
/// zoom and plot size.
pub fn spacer_every(points: f64) -> impl Fn(GridInput) -> Vec<GridMark> {
    uniform_grid_spacer(move |input: GridInput| {
        steps_every(input.base_step_size / GRID_MIN_POINTS, points)
    })
}

/// `plot` with labelled 1-2-5 ticks on both axes, [`X_LABEL_POINTS`] and
/// [`Y_LABEL_POINTS`] apart.
pub fn labelled(plot: Plot<'_>) -> Plot<'_> {
    plot.x_grid_spacer(spacer_every(X_LABEL_POINTS))
        .y_grid_spacer(spacer_every(Y_LABEL_POINTS))
        .x_axis_formatter(label)
        .y_axis_formatter(label)
}

/// A tick label with as many decimals as the tick spacing needs.
pub fn label(mark: GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    let decimals = (-mark.step_size.log10().floor()).max(0.0) as usize;
    format!("{:.*}", decimals, mark.value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_range_gets_about_the_labels_asked() {
        for (span, labels) in [
            (600.0, 5.0),
            (0.004, 3.0),
            (1.0, 3.0),
            (37.0, 4.0),
            (1e6, 5.0),
        ] {
            let [_, step, _] = steps(span, labels);
            let count = span / step;
            assert!(
                (labels / 2.5..=labels * 2.0).contains(&count),
                "{span}: step {step} gives {count} labels"
            );
            let mantissa = step / 10f64.powf(step.log10().floor());
            assert!(
                [1.0, 2.0, 5.0].iter().any(|m| (mantissa - m).abs() < 1e-9),
                "{step}"
            );
        }
        assert_eq!(steps(f64::NAN, 3.0)[1], steps(1.0, 3.0)[1]);
        // Every step is a nice number, so every mark's label is exact.
        for span in [0.3, 3.0, 7.0, 15.0, 600.0] {
            for step in steps(span, 6.0) {
                let m = step / 10f64.powf(step.log10().floor());
                assert!(
                    [1.0, 2.0, 5.0, 10.0].iter().any(|n| (m - n).abs() < 1e-9),
                    "{span}: step {step}"
                );
            }
        }
    }

    #[test]
    fn labels_keep_their_distance_on_screen_at_any_zoom() {
        // A 1.05 s window across 500 points (the two labels), across
        // 1,100, and a 0.22 s window: a label every 80–200 points.
        for (span, width) in [(1.05, 500.0), (1.05, 1100.0), (0.22, 700.0), (600.0, 900.0)] {
            let per_point = span / width;
            let [minor, step, major] = steps_every(per_point, X_LABEL_POINTS);
            let apart = step / per_point;
            assert!(
                (X_LABEL_POINTS..2.5 * X_LABEL_POINTS).contains(&apart),
                "{span} s over {width} pt: labels {apart:.0} pt apart"
            );
            assert!(minor < step && step < major);
        }
        // The 1.05 s window over 500 points: 0.2 s apart, 5 labels.
        assert_eq!(steps_every(1.05 / 500.0, X_LABEL_POINTS)[1], 0.2);
        assert_eq!(steps_every(0.1, 10.0)[1], 1.0);
        assert_eq!(steps_every(f64::NAN, 10.0)[1], 1.0);
    }

    #[test]
    fn labels_have_the_decimals_their_step_needs() {
        let mark = |value, step_size| GridMark { value, step_size };
        assert_eq!(label(mark(0.25, 0.05), &(0.0..=1.0)), "0.25");
        assert_eq!(label(mark(200.0, 100.0), &(0.0..=1.0)), "200");
        assert_eq!(label(mark(-0.002, 0.001), &(0.0..=1.0)), "-0.002");
    }
}
