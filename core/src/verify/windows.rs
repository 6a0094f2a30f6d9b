//! The clip's windows: where the offset is fitted (one after another over
//! every frame, or sampled where the motion fixes it), the offset fitted in
//! each, tracked in time order, and the clock model through them.

use serde::Serialize;

use super::clock::{ClockModel, ClockSample, fit_clock};
use super::model::Context;
use super::observe::Observation;
use super::offset::estimate_offset_around;
use crate::camera::gyro::GyroPath;
use crate::clip::Clip;

/// How a clip is cut into windows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowPlan {
    /// Frame pairs per window.
    pub window_frames: usize,
    /// Windows sampled over the range (`None` or 0: one after another).
    pub sampled: Option<usize>,
}

/// The offset fitted over one stretch of the clip.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowOffset {
    /// First frame, 1-based.
    pub first_frame: usize,
    /// Last frame, 1-based.
    pub last_frame: usize,
    /// The window's middle, s since the first frame.
    pub middle_s: f64,
    /// The fit (its curve left out).
    pub offset_ms: f64,
    /// Its σ, ms.
    pub sigma_ms: f64,
    /// Whether the window's motion fixes it.
    pub observable: bool,
}

/// The clock model of the observable windows.
pub fn window_clock(windows: &[WindowOffset]) -> Option<ClockModel> {
    let samples: Vec<ClockSample> = windows
        .iter()
        .filter(|w| w.observable)
        .map(|w| ClockSample {
            time_s: w.middle_s,
            offset_ms: w.offset_ms,
            sigma_ms: w.sigma_ms,
        })
        .collect();
    fit_clock(&samples)
}

/// The windows of `frames` the offset is fitted over, each as the range of
/// its pairs' first frames (0-based): one after another over every frame, or
/// [`WindowPlan::sampled`] of them spread over the range, each
/// placed in its stretch where the gyro's rate changes most.
pub fn windows_of(
    clip: &Clip,
    raw: &[(f64, [f64; 3])],
    frames: std::ops::Range<usize>,
    plan: WindowPlan,
) -> Vec<std::ops::Range<usize>> {
    let step = plan.window_frames.max(2);
    let pairs = frames.start..frames.end - 1;
    let consecutive = || {
        pairs
            .clone()
            .step_by(step)
            .map(|s| s..(s + step).min(pairs.end))
            .collect()
    };
    let Some(count) = plan.sampled.filter(|&c| c > 0) else {
        return consecutive();
    };
    if count * step >= pairs.len() {
        return consecutive();
    }
    // Σ|Δω|² over the gyro's samples, as a prefix sum by sample.
    let mut change = vec![0.0];
    for w in raw.windows(2) {
        let d: f64 = (0..3).map(|k| (w[1].1[k] - w[0].1[k]).powi(2)).sum();
        let last = *change.last().expect("starts with zero");
        change.push(last + if d.is_finite() { d } else { 0.0 });
    }
    let start_us = |n: usize| clip.frame(n).map_or(f64::NAN, |f| f.start_timestamp_us);
    let index_at = |t: f64| raw.partition_point(|s| s.0 < t);
    let excitation = |a: usize, b: usize| {
        let (i, j) = (index_at(start_us(a)), index_at(start_us(b)));
        if j > i + 1 {
            change[j - 1] - change[i]
        } else {
            0.0
        }
    };
    let stretch = pairs.len() as f64 / count as f64;
    (0..count)
        .map(|k| {
            let from = pairs.start + (k as f64 * stretch) as usize;
            let to = (pairs.start + ((k + 1) as f64 * stretch) as usize).min(pairs.end);
            let last_start = to.saturating_sub(step).max(from);
            let best = (from..=last_start)
                .step_by((step / 3).max(1))
                .max_by(|&a, &b| excitation(a, a + step).total_cmp(&excitation(b, b + step)))
                .unwrap_or(from);
            best..(best + step).min(pairs.end)
        })
        .collect()
}

/// Stage 7: the window offsets and the clock model through them. When the clock drifts, a window's own offset changes across it and
/// its σ grows with that change: the gyro is restamped by the model, the
/// windows fitted again (what is left is small and sharp) and the model
/// refitted to the model's offsets plus what is left, twice.
pub fn clocked_windows(
    clip: &Clip,
    observations: &[Observation],
    ctx: &Context<'_>,
    raw: &[(f64, [f64; 3])],
    integrate: impl Fn(&[(f64, [f64; 3])]) -> Option<GyroPath>,
    spans: &[std::ops::Range<usize>],
    range_ms: f64,
) -> (Vec<WindowOffset>, Option<ClockModel>) {
    let mut windows = window_offsets(clip, observations, ctx, spans, range_ms);
    let mut model = window_clock(&windows);
    let origin_us = clip.frame(0).map_or(0.0, |f| f.start_timestamp_us);
    for _ in 0..2 {
        let Some(m) = model.as_ref().filter(|m| m.drifts()) else {
            break;
        };
        let Some(path) = integrate(&m.restamp(raw, origin_us)) else {
            break;
        };
        let along = Context {
            path: &path,
            ..*ctx
        };
        let refined: Vec<WindowOffset> =
            window_offsets(clip, observations, &along, spans, range_ms)
                .into_iter()
                .map(|w| WindowOffset {
                    offset_ms: w.offset_ms + m.offset_ms_at(w.middle_s),
                    ..w
                })
                .collect();
        let Some(next) = window_clock(&refined) else {
            break;
        };
        windows = refined;
        model = Some(next);
    }
    (windows, model)
}

/// The offset fitted over each window (the range of its pairs'
/// first frames), under the final reading. The windows are taken in time
/// order, each searched within the range around the offset the windows
/// before it predict, so that a drift carrying the offset past the range is
/// followed rather than folded into a wrong valley.
pub fn window_offsets(
    clip: &Clip,
    observations: &[Observation],
    ctx: &Context<'_>,
    spans: &[std::ops::Range<usize>],
    range_ms: f64,
) -> Vec<WindowOffset> {
    let origin_us = clip.frame(0).map_or(0.0, |f| f.start_timestamp_us);
    let mut order: Vec<&std::ops::Range<usize>> = spans.iter().collect();
    order.sort_by_key(|s| s.start);
    let mut windows: Vec<WindowOffset> = Vec::with_capacity(spans.len());
    for span in order {
        let inside: Vec<Observation> = observations
            .iter()
            .filter(|o| span.contains(&o.frame_a))
            .cloned()
            .collect();
        if inside.is_empty() {
            continue;
        }
        let middle_us = inside.iter().map(|o| o.time_a_us).sum::<f64>() / inside.len() as f64;
        let middle_s = (middle_us - origin_us) * 1e-6;
        let center = predicted_offset_ms(&windows, middle_s);
        let Some(fit) = estimate_offset_around(&inside, ctx, center, range_ms, 1.0) else {
            continue;
        };
        windows.push(WindowOffset {
            first_frame: span.start + 1,
            last_frame: span.end + 1,
            middle_s,
            offset_ms: fit.offset_ms,
            sigma_ms: fit.sigma_ms,
            observable: fit.observable,
        });
    }
    windows
}

/// The observable windows a prediction is drawn from: the latest few, so
/// that a clock whose drift changes is followed.
const PREDICTING_WINDOWS: usize = 4;

/// The offset at `time_s` the observable windows of `before` (in time
/// order) predict: the line through the latest [`PREDICTING_WINDOWS`] of
/// them, their offset when there is one, 0 when there is none.
fn predicted_offset_ms(before: &[WindowOffset], time_s: f64) -> f64 {
    let latest: Vec<&WindowOffset> = before
        .iter()
        .rev()
        .filter(|w| w.observable)
        .take(PREDICTING_WINDOWS)
        .collect();
    let n = latest.len() as f64;
    if latest.is_empty() {
        return 0.0;
    }
    let mean_t = latest.iter().map(|w| w.middle_s).sum::<f64>() / n;
    let mean_y = latest.iter().map(|w| w.offset_ms).sum::<f64>() / n;
    let sxx: f64 = latest.iter().map(|w| (w.middle_s - mean_t).powi(2)).sum();
    let sxy: f64 = latest
        .iter()
        .map(|w| (w.middle_s - mean_t) * (w.offset_ms - mean_y))
        .sum();
    // Windows closer together than a second say nothing of a slope.
    let slope = if latest.len() >= 2 && sxx > n {
        sxy / sxx
    } else {
        0.0
    };
    let predicted = mean_y + slope * (time_s - mean_t);
    if predicted.is_finite() {
        predicted
    } else {
        mean_y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::verify::clock::ClockKind;

    fn window(middle_s: f64, offset_ms: f64) -> WindowOffset {
        WindowOffset {
            first_frame: 1,
            last_frame: 2,
            middle_s,
            offset_ms,
            sigma_ms: 0.1,
            observable: true,
        }
    }

    #[test]
    fn the_clock_is_fitted_to_the_observable_windows_only() {
        let mut windows = vec![window(0.0, 1.0), window(30.0, 1.5), window(60.0, 2.0)];
        let mut stray = window(45.0, 40.0);
        stray.observable = false;
        windows.push(stray);
        let c = window_clock(&windows).unwrap();
        let p = c.first();
        assert_eq!((c.kind, c.windows), (ClockKind::Linear, 3), "{c:?}");
        assert!((p.ms_per_min - 1.0).abs() < 1e-9, "{c:?}");
        // σ of a slope through three points 0.5 min apart, each ±0.1 ms.
        assert!(
            (p.sigma_ms_per_min - 0.1 / 0.5f64.sqrt()).abs() < 1e-9,
            "{c:?}"
        );
        assert!(window_clock(&windows[..1]).is_none());
    }
}
