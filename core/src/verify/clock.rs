//! The gyro's clock against the frames' as a function of time, from the
//! per-window offsets: one constant offset, an offset and a steady drift, or
//! pieces of straight lines with breakpoints where the windows demand them (a
//! clock step, a restart, a drift that changes). The model is chosen by the
//! Bayesian information criterion with the windows' σ scaled by one common
//! factor that the fit estimates (σ that are all a little optimistic then
//! do not buy breakpoints), and every parameter carries its σ, scaled the
//! same way when the windows scatter more than their σ allow.

use serde::Serialize;

use super::model::SIGNIFICANCE;

/// A window's offset as the clock fit reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClockSample {
    /// The window's middle, s since the clip's first frame.
    pub time_s: f64,
    /// The offset fitted there, ms (positive: the gyro is late).
    pub offset_ms: f64,
    /// Its σ, ms.
    pub sigma_ms: f64,
}

/// One straight piece of the clock model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClockPiece {
    /// Where it starts, s since the clip's first frame (0 for the first piece).
    pub from_s: f64,
    /// Where it ends, s (the next piece's start; the last window's middle for the last).
    pub to_s: f64,
    /// The offset at `from_s`, ms.
    pub offset_ms: f64,
    /// Its σ, ms.
    pub sigma_offset_ms: f64,
    /// The drift, ms of offset gained per minute (0 for a constant model).
    pub ms_per_min: f64,
    /// Its σ (0 for a constant model).
    pub sigma_ms_per_min: f64,
    /// Windows it was fitted to.
    pub windows: usize,
}

/// Which shape the evidence chose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ClockKind {
    /// One offset for the whole clip.
    Constant,
    /// An offset at the first frame and a steady drift.
    Linear,
    /// Straight pieces with breakpoints.
    Piecewise,
}

/// The gyro's offset as a function of time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClockModel {
    /// The shape chosen.
    pub kind: ClockKind,
    /// Its pieces, in time order (one unless piecewise).
    pub pieces: Vec<ClockPiece>,
    /// Windows fitted (observable ones only).
    pub windows: usize,
    /// The windows' scatter about the model over what their σ allow
    /// (reduced χ², at least 1 in the σ above).
    pub scatter: f64,
    /// The information criterion of each shape tried: (name, value; lower is better).
    pub criteria: Vec<(String, f64)>,
}

/// The most pieces a model may have (Gyroflow users need 7–10 sync points on
/// a drifting flight controller; more pieces than that are noise).
pub const MAX_PIECES: usize = 10;
/// A straight piece of an offset that changes with time.
pub trait OffsetPiece {
    /// Where it starts (s since the clip's first frame), the offset there
    /// (ms) and its drift (ms per minute).
    fn line(&self) -> (f64, f64, f64);
}

impl OffsetPiece for ClockPiece {
    fn line(&self) -> (f64, f64, f64) {
        (self.from_s, self.offset_ms, self.ms_per_min)
    }
}

/// The offset at `time_s` of `pieces` (in time order; the first holds what
/// is before it, the last what is after), ms; 0 without pieces.
pub fn offset_on_pieces<P: OffsetPiece>(pieces: &[P], time_s: f64) -> f64 {
    let Some((from_s, offset_ms, ms_per_min)) = pieces
        .iter()
        .rev()
        .find(|p| time_s >= p.line().0)
        .or(pieces.first())
        .map(OffsetPiece::line)
    else {
        return 0.0;
    };
    offset_ms + ms_per_min * (time_s - from_s) / 60.0
}

/// The fewest windows a piece of a piecewise model is fitted to.
const MIN_PIECE_WINDOWS: usize = 3;

impl ClockModel {
    /// The offset at `time_s` s since the clip's first frame, ms.
    pub fn offset_ms_at(&self, time_s: f64) -> f64 {
        offset_on_pieces(&self.pieces, time_s)
    }

    /// The frames' time of a gyro stamp `stamp_us` (`origin_us`: the first
    /// frame's start): the stamp less the offset at the time it stands for,
    /// found by fixed-point iteration (the offset is a function of the
    /// frames' time, not of the gyro's: at 3,000 ppm and 12 ms off, reading
    /// it at the stamp would bend the slope by 0.3 %).
    pub fn frame_time_us(&self, stamp_us: f64, origin_us: f64) -> f64 {
        frame_time_us(|s| self.offset_ms_at(s), stamp_us, origin_us)
    }

    /// `samples` (stamp µs, value) restamped onto the frames' clock, times
    /// since `origin_us` the clock's zero.
    pub fn restamp<T: Copy>(&self, samples: &[(f64, T)], origin_us: f64) -> Vec<(f64, T)> {
        samples
            .iter()
            .map(|&(t, v)| (self.frame_time_us(t, origin_us), v))
            .collect()
    }

    /// The first piece: the offset at the first frame and the drift from there.
    pub fn first(&self) -> &ClockPiece {
        &self.pieces[0]
    }

    /// Whether the offset changes along the clip: a drift over 0.5 ms/min
    /// and 4σ, or breakpoints.
    pub fn drifts(&self) -> bool {
        match self.kind {
            ClockKind::Constant => false,
            ClockKind::Linear => {
                let p = self.first();
                p.ms_per_min.abs() > SIGNIFICANCE * p.sigma_ms_per_min && p.ms_per_min.abs() > 0.5
            }
            ClockKind::Piecewise => true,
        }
    }

    /// The drift in parts per million of the first piece (ms/min ÷ 0.06).
    pub fn drift_ppm(&self) -> f64 {
        self.first().ms_per_min / 0.06
    }
}

/// The frames' time of a gyro stamp `stamp_us`, for a clock whose offset
/// (ms) at `time_s` since the first frame (which started at `origin_us`) is
/// `offset_ms_at(time_s)`: the fixed point of t = stamp − offset(t).
pub fn frame_time_us(offset_ms_at: impl Fn(f64) -> f64, stamp_us: f64, origin_us: f64) -> f64 {
    let mut t = stamp_us;
    for _ in 0..3 {
        t = stamp_us - offset_ms_at((t - origin_us) * 1e-6) * 1e3;
    }
    t
}

/// Weighted sums over a run of samples, for a straight-line fit in O(1).
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    w: f64,
    x: f64,
    y: f64,
    xx: f64,
    xy: f64,
    yy: f64,
    n: usize,
}

impl Sums {
    fn add(mut self, x: f64, y: f64, sigma: f64) -> Self {
        let w = 1.0 / (sigma * sigma).max(1e-12);
        self.w += w;
        self.x += w * x;
        self.y += w * y;
        self.xx += w * x * x;
        self.xy += w * x * y;
        self.yy += w * y * y;
        self.n += 1;
        self
    }

    fn minus(self, o: Sums) -> Sums {
        Sums {
            w: self.w - o.w,
            x: self.x - o.x,
            y: self.y - o.y,
            xx: self.xx - o.xx,
            xy: self.xy - o.xy,
            yy: self.yy - o.yy,
            n: self.n - o.n,
        }
    }

    /// χ² of the best constant.
    fn constant_chi2(&self) -> f64 {
        (self.yy - self.y * self.y / self.w).max(0.0)
    }

    /// The best line about x = `x0`: (intercept, slope, var intercept, var slope, χ²),
    /// `None` when the x do not spread.
    fn line(&self, x0: f64) -> Option<(f64, f64, f64, f64, f64)> {
        // Shift the sums to x − x0.
        let x = self.x - x0 * self.w;
        let xx = self.xx - 2.0 * x0 * self.x + x0 * x0 * self.w;
        let xy = self.xy - x0 * self.y;
        let det = self.w * xx - x * x;
        if !(det > 1e-12 * self.w * xx.max(1e-300)) {
            return None;
        }
        let slope = (self.w * xy - x * self.y) / det;
        let intercept = (xx * self.y - x * xy) / det;
        // χ² = Σw(y − a − b·x)² expanded.
        let chi2 = self.yy - intercept * self.y - slope * xy;
        Some((intercept, slope, xx / det, self.w / det, chi2.max(0.0)))
    }
}

/// The Bayesian information criterion of a model with `k` parameters whose
/// χ² over `n` samples is `chi2`, the σ scaled by `scale`: χ²/scale + k·ln n.
fn criterion(chi2: f64, n: usize, k: usize, scale: f64) -> f64 {
    chi2 / scale + k as f64 * (n as f64).ln()
}

/// A model tried: its shape, its pieces' sample bounds, χ² and parameter count.
#[derive(Debug, Clone)]
struct Candidate {
    name: String,
    kind: ClockKind,
    bounds: Vec<usize>,
    chi2: f64,
    params: usize,
}

/// Fits the clock model to `samples` (observable windows, any order);
/// `None` with fewer than two.
///
/// The candidates are the constant, the line and the best split into 2 to
/// [`MAX_PIECES`] straight pieces (dynamic programming over χ²), a split
/// needing at least one degree of freedom left (a line through two windows
/// is a candidate: whether its drift counts is [`ClockModel::drifts`]'s
/// 4σ, with the windows' own σ). The windows' σ are scaled by the
/// chosen model's reduced χ² (never below 1) and the choice made again until
/// it settles: σ that are all optimistic by a common factor then buy no
/// breakpoints.
pub fn fit_clock(samples: &[ClockSample]) -> Option<ClockModel> {
    let mut s: Vec<ClockSample> = samples
        .iter()
        .copied()
        .filter(|w| {
            w.time_s.is_finite()
                && w.offset_ms.is_finite()
                && w.sigma_ms.is_finite()
                && w.sigma_ms > 0.0
        })
        .collect();
    s.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    let n = s.len();
    if n < 2 {
        return None;
    }
    // Prefix sums, x in minutes since the first frame.
    let mut prefix = vec![Sums::default()];
    for w in &s {
        let last = *prefix.last().expect("prefix starts with zero");
        prefix.push(last.add(w.time_s / 60.0, w.offset_ms, w.sigma_ms));
    }
    let run = |i: usize, j: usize| prefix[j].minus(prefix[i]);
    let all = run(0, n);
    let mut candidates = vec![Candidate {
        name: "constant".into(),
        kind: ClockKind::Constant,
        bounds: vec![0, n],
        chi2: all.constant_chi2(),
        params: 1,
    }];
    if let Some(l) = all.line(0.0) {
        candidates.push(Candidate {
            name: "linear".into(),
            kind: ClockKind::Linear,
            bounds: vec![0, n],
            chi2: l.4,
            params: 2,
        });
    }
    // Piecewise: the least-χ² split into m pieces of at least
    // MIN_PIECE_WINDOWS windows each, by dynamic programming.
    let piece_chi2 = |i: usize, j: usize| run(i, j).line(s[i].time_s / 60.0).map(|l| l.4);
    let max_pieces = MAX_PIECES.min(n / MIN_PIECE_WINDOWS);
    // cost[m][j]: the least χ² of the first j samples in m pieces; from[m][j] the last start.
    let mut cost = vec![vec![f64::INFINITY; n + 1]; max_pieces + 1];
    let mut from = vec![vec![0usize; n + 1]; max_pieces + 1];
    cost[0][0] = 0.0;
    for m in 1..=max_pieces {
        for j in m * MIN_PIECE_WINDOWS..=n {
            for i in (m - 1) * MIN_PIECE_WINDOWS..=j - MIN_PIECE_WINDOWS {
                if !cost[m - 1][i].is_finite() {
                    continue;
                }
                if let Some(c) = piece_chi2(i, j) {
                    let total = cost[m - 1][i] + c;
                    if total < cost[m][j] {
                        cost[m][j] = total;
                        from[m][j] = i;
                    }
                }
            }
        }
        // Two parameters a piece and one a breakpoint, and a degree of freedom left.
        let params = 3 * m - 1;
        if m >= 2 && cost[m][n].is_finite() && n > params {
            let mut bounds = vec![n];
            let (mut j, mut k) = (n, m);
            while k > 0 {
                j = from[k][j];
                bounds.push(j);
                k -= 1;
            }
            bounds.reverse();
            candidates.push(Candidate {
                name: format!("{m} pieces"),
                kind: ClockKind::Piecewise,
                bounds,
                chi2: cost[m][n],
                params,
            });
        }
    }
    let reduced = |c: &Candidate| c.chi2 / (n - c.params).max(1) as f64;
    let choose = |scale: f64| {
        candidates
            .iter()
            .min_by(|a, b| {
                criterion(a.chi2, n, a.params, scale)
                    .total_cmp(&criterion(b.chi2, n, b.params, scale))
            })
            .expect("the constant is a candidate")
    };
    let mut scale = 1.0;
    let mut chosen = choose(scale);
    for _ in 0..8 {
        scale = reduced(chosen).max(1.0);
        let again = choose(scale);
        if again.name == chosen.name {
            break;
        }
        chosen = again;
    }
    let build = |chosen: &Candidate| {
        let inflate = reduced(chosen).max(1.0);
        pieces_of(chosen, &s, &run, all, inflate)
    };
    let mut pieces = build(chosen);
    // Pieces that change nothing a user could act on (no step over
    // STEP_TOLERANCE_MS and 4σ, no change of drift over
    // DRIFT_CHANGE_TOLERANCE and 4σ at any breakpoint) are structure at the
    // level of microseconds: the better of the constant and the line is kept.
    if chosen.kind == ClockKind::Piecewise && !breakpoints_matter(&pieces) {
        chosen = candidates
            .iter()
            .filter(|c| c.kind != ClockKind::Piecewise)
            .min_by(|a, b| {
                criterion(a.chi2, n, a.params, scale)
                    .total_cmp(&criterion(b.chi2, n, b.params, scale))
            })
            .expect("the constant is a candidate");
        pieces = build(chosen);
    }
    if pieces.is_empty() {
        return None;
    }
    Some(ClockModel {
        kind: chosen.kind,
        pieces,
        windows: n,
        scatter: reduced(chosen),
        criteria: candidates
            .iter()
            .map(|c| (c.name.clone(), criterion(c.chi2, n, c.params, scale)))
            .collect(),
    })
}

/// The smallest clock step a breakpoint must make to count, ms.
pub const STEP_TOLERANCE_MS: f64 = 0.2;
/// The smallest change of drift a breakpoint must make to count, ms/min.
pub const DRIFT_CHANGE_TOLERANCE: f64 = 0.5;

/// Whether some breakpoint between `pieces` steps the offset or changes the
/// drift by more than its tolerance and 4σ.
fn breakpoints_matter(pieces: &[ClockPiece]) -> bool {
    pieces.windows(2).any(|w| {
        let (a, b) = (&w[0], &w[1]);
        let span_min = (b.from_s - a.from_s) / 60.0;
        let step = b.offset_ms - (a.offset_ms + a.ms_per_min * span_min);
        let step_sigma = (b.sigma_offset_ms.powi(2)
            + a.sigma_offset_ms.powi(2)
            + (span_min * a.sigma_ms_per_min).powi(2))
        .sqrt();
        let change = b.ms_per_min - a.ms_per_min;
        let change_sigma = b.sigma_ms_per_min.hypot(a.sigma_ms_per_min);
        (step.abs() > STEP_TOLERANCE_MS && step.abs() > SIGNIFICANCE * step_sigma)
            || (change.abs() > DRIFT_CHANGE_TOLERANCE && change.abs() > SIGNIFICANCE * change_sigma)
    })
}

/// The pieces of `chosen` fitted to the samples `s` (`run(i, j)`: the sums
/// of samples i..j; `all`: of every sample), σ scaled by `inflate`.
fn pieces_of(
    chosen: &Candidate,
    s: &[ClockSample],
    run: &dyn Fn(usize, usize) -> Sums,
    all: Sums,
    inflate: f64,
) -> Vec<ClockPiece> {
    let n = s.len();
    match chosen.kind {
        ClockKind::Constant => vec![ClockPiece {
            from_s: 0.0,
            to_s: s[n - 1].time_s,
            offset_ms: all.y / all.w,
            sigma_offset_ms: (inflate / all.w).sqrt(),
            ms_per_min: 0.0,
            sigma_ms_per_min: 0.0,
            windows: n,
        }],
        _ => chosen
            .bounds
            .windows(2)
            .enumerate()
            .filter_map(|(k, w)| {
                let (i, j) = (w[0], w[1]);
                // The first piece starts at the first frame; the others halfway
                // between the last window of one piece and the first of the next.
                let from_s = if k == 0 {
                    0.0
                } else {
                    0.5 * (s[i - 1].time_s + s[i].time_s)
                };
                let to_s = if j == n {
                    s[n - 1].time_s
                } else {
                    0.5 * (s[j - 1].time_s + s[j].time_s)
                };
                let (a, b, va, vb, _) = run(i, j).line(from_s / 60.0)?;
                Some(ClockPiece {
                    from_s,
                    to_s,
                    offset_ms: a,
                    sigma_offset_ms: (va * inflate).sqrt(),
                    ms_per_min: b,
                    sigma_ms_per_min: (vb * inflate).sqrt(),
                    windows: j - i,
                })
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::Noise;

    fn samples(truth: impl Fn(f64) -> f64, n: usize, span_s: f64, sigma: f64) -> Vec<ClockSample> {
        let mut noise = Noise(7);
        (0..n)
            .map(|k| {
                let t = (k as f64 + 0.5) * span_s / n as f64;
                // Roughly normal: the sum of three uniforms, σ 1.
                let e = (0..3).map(|_| noise.next_unit()).sum::<f64>();
                ClockSample {
                    time_s: t,
                    offset_ms: truth(t) + sigma * e,
                    sigma_ms: sigma,
                }
            })
            .collect()
    }

    #[test]
    fn a_constant_offset_is_a_constant() {
        let m = fit_clock(&samples(|_| 3.0, 30, 60.0, 0.1)).unwrap();
        assert_eq!(m.kind, ClockKind::Constant, "{m:?}");
        assert!((m.first().offset_ms - 3.0).abs() < 4.0 * m.first().sigma_offset_ms);
        assert!(!m.drifts());
    }

    #[test]
    fn a_steady_drift_is_a_line_with_its_offset_at_the_first_frame() {
        // 300 ppm = 18 ms/min, 0.2 ms late at the first frame.
        let m = fit_clock(&samples(|t| 0.2 + 0.3 * t, 40, 60.0, 0.1)).unwrap();
        assert_eq!(m.kind, ClockKind::Linear, "{m:?}");
        let p = m.first();
        assert!(
            (p.ms_per_min - 18.0).abs() < 4.0 * p.sigma_ms_per_min,
            "{p:?}"
        );
        assert!((p.offset_ms - 0.2).abs() < 4.0 * p.sigma_offset_ms, "{p:?}");
        assert!((m.drift_ppm() - 300.0).abs() < 5.0);
        assert!(m.drifts());
        assert!((m.offset_ms_at(30.0) - 9.2).abs() < 0.2);
    }

    #[test]
    fn a_clock_step_is_a_breakpoint_where_it_happened() {
        let m = fit_clock(&samples(
            |t| if t < 25.0 { 1.0 } else { 6.0 },
            40,
            60.0,
            0.1,
        ))
        .unwrap();
        assert_eq!(m.kind, ClockKind::Piecewise, "{m:?}");
        assert_eq!(m.pieces.len(), 2, "{m:?}");
        assert!((m.pieces[1].from_s - 25.0).abs() < 1.6, "{m:?}");
        assert!((m.offset_ms_at(10.0) - 1.0).abs() < 0.2);
        assert!((m.offset_ms_at(50.0) - 6.0).abs() < 0.2);
    }

    #[test]
    fn a_drift_that_changes_needs_several_pieces() {
        // 10 ms/min for 20 s, then 30 ms/min, then −20 ms/min: continuous.
        let truth = |t: f64| {
            if t < 20.0 {
                t / 6.0
            } else if t < 40.0 {
                20.0 / 6.0 + (t - 20.0) / 2.0
            } else {
                20.0 / 6.0 + 10.0 - (t - 40.0) / 3.0
            }
        };
        let m = fit_clock(&samples(truth, 60, 60.0, 0.05)).unwrap();
        assert_eq!(m.pieces.len(), 3, "{m:?}");
        for (p, rate) in m.pieces.iter().zip([10.0, 30.0, -20.0]) {
            assert!((p.ms_per_min - rate).abs() < 1.5, "{m:?}");
        }
    }

    #[test]
    fn windows_scattering_more_than_their_sigma_widen_the_sigma_not_the_model() {
        // σ claimed 0.05, scatter 0.2: a line, its σ four times wider.
        let mut s = samples(|t| 0.3 * t, 40, 60.0, 0.2);
        for w in &mut s {
            w.sigma_ms = 0.05;
        }
        let m = fit_clock(&s).unwrap();
        assert_eq!(m.kind, ClockKind::Linear, "{m:?}");
        assert!(m.scatter > 4.0, "{m:?}");
        assert!((m.first().ms_per_min - 18.0).abs() < 4.0 * m.first().sigma_ms_per_min);
    }

    #[test]
    fn a_step_of_microseconds_buys_no_breakpoint() {
        // 18 ms/min with a 20 µs step at 30 s, windows ±2 µs: the step is
        // real to the windows but nothing a user could act on.
        let truth = |t: f64| 2.0 + 0.3 * t + if t > 30.0 { 0.02 } else { 0.0 };
        let m = fit_clock(&samples(truth, 32, 60.0, 0.002)).unwrap();
        assert_eq!(m.kind, ClockKind::Linear, "{m:?}");
        assert!((m.first().ms_per_min - 18.0).abs() < 0.1, "{m:?}");
    }

    #[test]
    fn too_few_windows_make_no_model() {
        assert!(fit_clock(&samples(|_| 0.0, 1, 1.0, 0.1)).is_none());
        let nan = [ClockSample {
            time_s: f64::NAN,
            offset_ms: 1.0,
            sigma_ms: 0.1,
        }; 3];
        assert!(fit_clock(&nan).is_none());
    }
}
