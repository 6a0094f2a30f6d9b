//! Axis ticks for the app's plots: steps of 1, 2 or 5 × 10ⁿ giving a chosen
//! number of labels across the range (egui_plot's default, powers of ten,
//! leaves a small range with one label, "0"), and labels with as many
//! decimals as the step needs.

use egui_plot::{GridInput, GridMark, uniform_grid_spacer};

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

/// A grid spacer giving about `labels` labels across any range.
pub fn spacer(labels: f64) -> impl Fn(GridInput) -> Vec<GridMark> {
    uniform_grid_spacer(move |input: GridInput| steps(input.bounds.1 - input.bounds.0, labels))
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
    fn labels_have_the_decimals_their_step_needs() {
        let mark = |value, step_size| GridMark { value, step_size };
        assert_eq!(label(mark(0.25, 0.05), &(0.0..=1.0)), "0.25");
        assert_eq!(label(mark(200.0, 100.0), &(0.0..=1.0)), "200");
        assert_eq!(label(mark(-0.002, 0.001), &(0.0..=1.0)), "-0.002");
    }
}
