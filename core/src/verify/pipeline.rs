//! A whole clip verified: its frames matched pair by pair, the time offset
//! fitted under the declared IMU mapping over the whole span and per window
//! (with the drift between windows), and the 48 mappings ranked.

use super::bias::{BiasEstimate, estimate_bias};
use super::clock::ClockModel;
use super::focal::{FocalScaleEstimate, estimate_focal_scale};
use super::gains::{
    GainEstimate, GyroScaleEstimate, StabilizerEstimates, estimate_gyro_scale,
    estimate_stabilizers, offset_with_corrections,
};
use super::inputs::screen;
use super::lens_lag::{LensLagRanking, rank_lens_lags};
use super::mapping::{MappingRanking, rank_mappings};
use super::model::{
    Context, FrameLenses, Model, SIGNIFICANCE, cost, information, residual, spread,
    with_stabilizers_read,
};
use super::observe::{Observation, VerifyError, observe_pair};
use super::offset::fit_set;
use super::offset::{OffsetEstimate, estimate_offset};
use super::readout::{DirectionRanking, ReadoutEstimate, estimate_readout, rank_directions};
use super::windows::{
    WindowOffset, WindowPlan, clocked_windows, window_clock, window_offsets, windows_of,
};
use crate::camera::axes::{AxisMapping, declared_mapping};
use crate::camera::bias::{self as camera_bias, SensorBias};
use crate::camera::error::CameraError;
use crate::camera::gyro::{GyroPath, raw_gyro};
use crate::camera::rows::{FrameTimes, frame_lens};
use crate::camera::stabilizers::{Gain, Stabilization};
use crate::clip::Clip;
use crate::dic::field::grid_points;
use crate::dic::matcher::{Prepared, Settings, SubPixel};
use crate::images::gray::GrayImage;
use crate::schema::header::clip_metadata::ReadoutDirection;
use crate::solve::quadratic;

/// What a verification uses.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifySettings {
    /// Frames to use, 0-based, end exclusive (clamped to the clip).
    pub frames: std::ops::Range<usize>,
    /// Grid spacing of the templates, px (`None`: about 300 templates a frame,
    /// fewer, down to 60, on a clip long enough that [`MATCH_BUDGET`] would
    /// be passed).
    pub grid: Option<usize>,
    /// The matcher's settings.
    pub matcher: Settings,
    /// The time offsets searched, ± ms.
    pub range_ms: f64,
    /// Frames per window of the per-window offsets.
    pub window_frames: usize,
    /// At most this many observations for the mapping ranking (spread evenly).
    pub ranking_observations: usize,
    /// Match only this many windows of `window_frames` frames, one in each
    /// equal stretch of the range where the gyro's rate changes most (the
    /// motion that fixes the offset), and decode nothing else (`None`: every
    /// frame, in windows one after another).
    pub sampled_windows: Option<usize>,
}

impl VerifySettings {
    /// How the clip is cut into windows.
    pub fn plan(&self) -> WindowPlan {
        WindowPlan {
            window_frames: self.window_frames,
            sampled: self.sampled_windows,
        }
    }
}

impl Default for VerifySettings {
    fn default() -> Self {
        Self {
            frames: 0..usize::MAX,
            grid: None,
            matcher: Settings {
                search: 12,
                ..Settings::default()
            },
            range_ms: 50.0,
            window_frames: 45,
            ranking_observations: 1500,
            sampled_windows: None,
        }
    }
}

/// About how many templates a clip's matching may take in all: the fits use a
/// fraction of them (at most [`FIT_OBSERVATIONS`](super::offset::FIT_OBSERVATIONS)),
/// and a 1.5 s window at 30 fps still gets 45 × 60 when a long clip is thinned.
pub const MATCH_BUDGET: usize = 20_000;

/// A range of more frame pairs than this is sampled in windows by default
/// (two minutes at 30 fps).
pub const LONG_CLIP_PAIRS: usize = 3600;
/// How many windows a long clip is sampled in by default: enough for a
/// clock model of several pieces, few enough to verify ten minutes of 4K in
/// about a minute.
pub const LONG_CLIP_WINDOWS: usize = 32;

/// The windows a range of `pairs` frame pairs is sampled in by default
/// (`None`: every frame is matched).
pub fn default_sampled_windows(pairs: usize) -> Option<usize> {
    (pairs > LONG_CLIP_PAIRS).then_some(LONG_CLIP_WINDOWS)
}

/// How much worse per match than the chosen reading a sign-reversed stabilizer
/// reading may fit a quarter of the ranking sample and still be ranked on all
/// of it (a reading that is right fits about as well per match on any part).
const SCREEN_TOLERANCE: f64 = 1.5;

/// What a verification's fits were made from, for views that draw them.
#[derive(Debug, Clone)]
pub struct Evidence {
    /// Every match kept.
    pub observations: Vec<Observation>,
    /// The gyro integrated under [`VerifyReport::fitted_mapping`].
    pub path: GyroPath,
    /// The raw gyro samples (time µs, deg/s), the bias the IMU and the pictures show taken off.
    pub raw_gyro: Vec<(f64, [f64; 3])>,
    /// The frames' lenses.
    pub lenses: FrameLenses,
    /// The stabilizers' record.
    pub stabilization: Stabilization,
    /// How the stabilizer records were read.
    pub assumed: Model,
}

impl Evidence {
    /// The context the fits used.
    pub fn context(&self) -> Context<'_> {
        Context {
            path: &self.path,
            lenses: &self.lenses,
            stabilization: &self.stabilization,
            assumed: self.assumed,
        }
    }

    /// How far (Mahalanobis distance, σ) `o` lies from the model with the
    /// gyro `offset_us` late; `None` when the model cannot place it.
    pub fn distance(&self, o: &Observation, offset_us: f64) -> Option<f64> {
        let ctx = self.context();
        let e = residual(o, &ctx, &ctx.start(offset_us))?;
        Some(quadratic(&information(&o.covariance)?, e, e).sqrt())
    }
}

/// Everything a verification found.
#[derive(Debug, Clone)]
pub struct VerifyReport {
    /// Frames used, 1-based, inclusive.
    pub frames: (usize, usize),
    /// Frame pairs matched.
    pub pairs: usize,
    /// Matches kept.
    pub observations: usize,
    /// The mapping the header declares.
    pub declared: AxisMapping,
    /// The readout direction the header declares.
    pub declared_direction: ReadoutDirection,
    /// What was done with the stabilizers.
    pub stabilizers: &'static str,
    /// The offset under the declared mapping (`None`: nothing to fit).
    pub offset: Option<OffsetEstimate>,
    /// The readout time fitted with the offset, along the readout direction
    /// the pictures confirm (the declared one unless the ranking contradicts it).
    pub readout: Option<ReadoutEstimate>,
    /// The median frame period over the frames used, µs (a readout cannot be longer).
    pub frame_period_us: Option<f64>,
    /// The four readout directions ranked (`None` without an offset fit).
    pub directions: Option<DirectionRanking>,
    /// Per-window offsets.
    pub windows: Vec<WindowOffset>,
    /// The offset as a function of time (constant, drifting, or in pieces),
    /// from two or more observable windows.
    pub clock: Option<ClockModel>,
    /// The clock model the gyro was restamped by before every fit, when the
    /// clock drifts: the offset, readout, axes and gains are then fitted
    /// against the restamped gyro, and [`VerifyReport::offset`] is what is
    /// left after the model (the windows and `clock` are the whole offset).
    pub restamped_by: Option<ClockModel>,
    /// The 48 mappings ranked.
    pub ranking: MappingRanking,
    /// The factor the gyro's rates need (`None` without an offset fit).
    pub gyro_scale: Option<GyroScaleEstimate>,
    /// The gyro's bias from the IMU alone (still stretches, gravity) over the
    /// whole record; the axes it knows are taken off first.
    pub sensor_bias: Option<SensorBias>,
    /// The footage's focal length over the lens's (`None` without an offset fit).
    pub focal_scale: Option<FocalScaleEstimate>,
    /// The bias taken off the raw gyro before the fits, °/s per raw axis:
    /// the IMU's on the axes it knows, the pictures' on the others.
    pub bias_removed_dps: [f64; 3],
    /// Whether the picture follows the gyro (see
    /// [`GyroScaleEstimate::picture_not_following`]); when it does not,
    /// nothing timed against the gyro is observable.
    pub picture_follows_gyro: bool,
    /// The gyro's constant bias as the pictures show it (`None`: too few
    /// matches); when significant it is taken off the raw gyro before every
    /// other fit.
    pub gyro_bias: Option<BiasEstimate>,
    /// The OIS and IBIS records' gains.
    pub stabilizer_gains: StabilizerEstimates,
    /// The lens data's lag ranked (`None` without an offset fit).
    pub lens_lag: Option<LensLagRanking>,
    /// The mapping the offset, readout, scale and lag fits use: the declared
    /// one, or the ranking's best when it confidently contradicts it.
    pub fitted_mapping: AxisMapping,
    /// Whether those fits read the OIS/IBIS records with their fitted gains
    /// (because the pictures contradict the records).
    pub corrected_stabilizers: bool,
    /// What the fits were made from.
    pub evidence: Evidence,
}

impl VerifyReport {
    /// The matches the report was fitted from, to fit them again.
    fn into_matched(self) -> Matched {
        Matched {
            observations: self.evidence.observations,
            lenses: self.evidence.lenses,
            stabilization: self.evidence.stabilization,
            pairs: self.pairs,
        }
    }

    /// The clock model when it, not one offset, describes the clip: it
    /// drifts, or the gyro was restamped by it (and the picture follows the gyro).
    pub fn drifting_clock(&self) -> Option<&ClockModel> {
        self.clock
            .as_ref()
            .filter(|c| self.picture_follows_gyro && (c.drifts() || self.restamped_by.is_some()))
    }

    /// The readout times longer than the frame period: ("measured" or
    /// "declared", µs). The measured one counts when it exceeds by 4σ.
    pub fn readouts_too_long(&self) -> Vec<(&'static str, f64)> {
        let (Some(period), Some(ro)) = (self.frame_period_us, &self.readout) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        if ro.observable && ro.readout_us - SIGNIFICANCE * ro.sigma_us > period {
            out.push(("measured", ro.readout_us));
        }
        if ro.declared_us > period {
            out.push(("declared", ro.declared_us));
        }
        out
    }
}

/// `raw` with `bias_dps` taken off every sample.
fn without_bias(raw: &[(f64, [f64; 3])], bias_dps: [f64; 3]) -> Vec<(f64, [f64; 3])> {
    raw.iter()
        .map(|&(t, r)| (t, std::array::from_fn(|k| r[k] - bias_dps[k])))
        .collect()
}

/// The median difference of consecutive frames' start timestamps over `frames`, µs.
fn frame_period_us(clip: &Clip, frames: std::ops::Range<usize>) -> Option<f64> {
    let starts: Vec<f64> = frames
        .filter_map(|n| clip.frame(n).map(|f| f.start_timestamp_us))
        .collect();
    crate::camera::timing::median_step(&starts)
}

/// Verifies `clip`, whose frames `frame(n)` (0-based) supplies, calling
/// `progress(done, total)` after each frame pair.
pub fn verify_clip(
    clip: &Clip,
    frame: &mut dyn FnMut(usize) -> Result<GrayImage, String>,
    settings: &VerifySettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<VerifyReport, VerifyError> {
    let count = clip.frames.len();
    let frames = settings.frames.start..settings.frames.end.min(count);
    if frames.start + 1 >= frames.end {
        return Err(CameraError::NoFrame(frames.start + 2).into());
    }
    screen(clip, frames.clone())?;
    let recorded_raw = raw_gyro(clip);
    let windows = windows_of(clip, &recorded_raw, frames.clone(), settings.plan());
    let mut matched = match_frames(clip, frames.clone(), &windows, frame, settings, progress)?;
    let origin_us = clip.frame(0).map_or(0.0, |f| f.start_timestamp_us);
    // A drifting clock: one offset cannot fit the whole clip, so every fit is
    // made against the gyro restamped by the clock model. The model comes
    // first from the windows alone under the declared reading (cheap), so that
    // the fits run once; they run again only when what is left after it still
    // drifts, or when it drifts no more at all.
    let mut model = quick_clock(clip, &matched, &recorded_raw, &windows, settings);
    let mut pass = 0;
    loop {
        let last = pass == 2;
        pass += 1;
        let raw: Vec<(f64, [f64; 3])> = match &model {
            Some(m) => m.restamp(&recorded_raw, origin_us),
            None => recorded_raw.clone(),
        };
        let mut report = fit_matched(clip, matched, raw, frames.clone(), &windows, settings)?;
        let Some(m) = model.take() else {
            match report
                .clock
                .clone()
                .filter(|c| c.drifts() && report.picture_follows_gyro && !last)
            {
                Some(c) => {
                    model = Some(c);
                    matched = report.into_matched();
                    continue;
                }
                None => return Ok(report),
            }
        };
        let left_drifts = report.clock.as_ref().is_some_and(ClockModel::drifts);
        for w in &mut report.windows {
            w.offset_ms += m.offset_ms_at(w.middle_s);
        }
        let whole = window_clock(&report.windows).unwrap_or_else(|| m.clone());
        if !last && report.picture_follows_gyro && (left_drifts || !whole.drifts()) {
            // Restamped by a model the fits do not confirm: again, by theirs.
            model = whole.drifts().then_some(whole);
            matched = report.into_matched();
            continue;
        }
        report.clock = Some(whole);
        report.restamped_by = Some(m);
        return Ok(report);
    }
}

/// The clock model of the windows under the declared reading, the gyro as
/// recorded, when it drifts: what the full fits are made against first.
fn quick_clock(
    clip: &Clip,
    matched: &Matched,
    raw: &[(f64, [f64; 3])],
    spans: &[std::ops::Range<usize>],
    settings: &VerifySettings,
) -> Option<ClockModel> {
    let declared = declared_mapping(clip);
    let path = GyroPath::integrate(raw.iter().map(|&(t, r)| (t, declared.apply(r))))?;
    let ctx = Context {
        path: &path,
        lenses: &matched.lenses,
        stabilization: &matched.stabilization,
        assumed: Model::recorded(0.0),
    };
    let windows = window_offsets(clip, &matched.observations, &ctx, spans, settings.range_ms);
    window_clock(&windows).filter(ClockModel::drifts)
}

/// Stages 1b to 8 on the matches of stage 1, against the gyro's samples
/// `recorded_raw` (time µs, °/s per raw axis).
fn fit_matched(
    clip: &Clip,
    matched: Matched,
    recorded_raw: Vec<(f64, [f64; 3])>,
    frames: std::ops::Range<usize>,
    windows: &[std::ops::Range<usize>],
    settings: &VerifySettings,
) -> Result<VerifyReport, VerifyError> {
    let declared = declared_mapping(clip);
    let integrate = |raw: &[(f64, [f64; 3])], mapping: AxisMapping| {
        GyroPath::integrate(raw.iter().map(|&(t, r)| (t, mapping.apply(r))))
    };
    let as_recorded = integrate(&recorded_raw, declared).ok_or(CameraError::NoGyro)?;
    let observations = &matched.observations;
    let range = settings.range_ms;
    // Stage 1b: the gyro's bias, taken off the raw samples when the pictures
    // show one, before anything else is fitted.
    // The IMU's own measure of the bias (still stretches, gravity) over the
    // whole record comes first: it does not trade against the offset as the
    // pictures' does on a steadily accelerating pan.
    let sensor_bias = camera_bias::of_clip(clip);
    let sensor_removed = sensor_bias.as_ref().map(SensorBias::removable_dps);
    let after_sensor = match sensor_removed.filter(|b| b.iter().any(|&v| v != 0.0)) {
        Some(b) => {
            let raw = without_bias(&recorded_raw, b);
            let path = integrate(&raw, declared).ok_or(CameraError::NoGyro)?;
            (raw, path)
        }
        None => (recorded_raw, as_recorded),
    };
    let mut gyro_bias = estimate_bias(
        observations,
        &Context {
            path: &after_sensor.1,
            lenses: &matched.lenses,
            stabilization: &matched.stabilization,
            assumed: Model::recorded(0.0),
        },
        declared,
        range,
    );
    // What the pictures still show is taken off too: on the axes the IMU
    // could not measure, and where a slow steady turn passed for stillness.
    let removed = gyro_bias
        .as_ref()
        .filter(|b| b.significant())
        .map(BiasEstimate::removable_dps);
    let bias_removed_dps: [f64; 3] = std::array::from_fn(|k| {
        sensor_removed.map_or(0.0, |b| b[k]) + removed.map_or(0.0, |b| b[k])
    });
    let (raw, path) = match removed {
        Some(bias) => {
            let raw = without_bias(&after_sensor.0, bias);
            let path = integrate(&raw, declared).ok_or(CameraError::NoGyro)?;
            (raw, path)
        }
        None => after_sensor,
    };
    let base = Context {
        path: &path,
        lenses: &matched.lenses,
        stabilization: &matched.stabilization,
        assumed: Model::recorded(0.0),
    };
    let first = first_reading(observations, &base, range);
    let (mut ranking, assumed) = rank_readings(observations, &raw, &base, &first, settings);
    // Then under the mapping the pictures confirm.
    let fitted_mapping = ranking.contradicts(declared).unwrap_or(declared);
    let remapped = (fitted_mapping != declared)
        .then(|| GyroPath::integrate(raw.iter().map(|&(t, r)| (t, fitted_mapping.apply(r)))))
        .flatten();
    let recorded = Context {
        path: remapped.as_ref().unwrap_or(&path),
        ..base
    };
    let reread = remapped.is_some()
        || assumed.ois != Gain::RECORDED
        || assumed.ibis != Gain::RECORDED
        || assumed.gyro_scale != 1.0;
    // When the mapping or the reading changed, the gains are fitted again
    // (against the record, the gyro read at its fitted scale) from the better
    // offset, and the offset from the better reading.
    let (offset, stabilizer_gains, assumed) = if reread {
        refit_under(observations, &recorded, assumed, range)
    } else {
        (first.offset, first.gains, assumed)
    };
    let declared_direction = clip
        .header()
        .and_then(|h| h.clip.as_ref())
        .map_or(ReadoutDirection::TopToBottom, |c| {
            c.frame_readout_direction()
        });
    let mut timed = fit_timing(
        observations,
        &recorded,
        (offset, stabilizer_gains, assumed),
        declared_direction,
        range,
    );
    let ctx = Context {
        assumed: timed.assumed,
        ..recorded
    };
    // Every quantity the reading corrected is fitted again beside the
    // offset, so that the offset's σ carries their trade-off with it.
    let mut offset = timed
        .offset
        .map(|o| offset_with_corrections(observations, &ctx, o, range));
    let gyro_scale = offset
        .as_ref()
        .and_then(|o| estimate_gyro_scale(observations, &ctx, o, range));
    let focal_scale = offset
        .as_ref()
        .and_then(|o| estimate_focal_scale(observations, &ctx, o, range));
    let mut lens_lag = offset
        .as_ref()
        .map(|o| rank_lens_lags(observations, &ctx, o, range));
    let (mut windows, clock_model) = clocked_windows(
        clip,
        observations,
        &ctx,
        &raw,
        |raw: &[(f64, [f64; 3])]| integrate(raw, fitted_mapping),
        windows,
        settings.range_ms,
    );
    let picture_follows_gyro = !gyro_scale
        .as_ref()
        .is_some_and(GyroScaleEstimate::picture_not_following);
    if !picture_follows_gyro {
        // Whatever fits best against a gyro the picture does not follow
        // is noise: nothing timed against it is claimed.
        if let Some(o) = offset.as_mut() {
            o.observable = false;
        }
        if let Some(ro) = timed.readout.as_mut() {
            ro.observable = false;
        }
        if let Some(d) = timed.directions.as_mut() {
            d.confident = false;
        }
        ranking.confident = false;
        if let Some(l) = lens_lag.as_mut() {
            l.confident = false;
        }
        if let Some(b) = gyro_bias.as_mut() {
            b.observable = [false; 3];
        }
        for w in &mut windows {
            w.observable = false;
        }
    }
    let Matched {
        observations,
        lenses,
        stabilization,
        pairs,
    } = matched;
    Ok(VerifyReport {
        frames: (frames.start + 1, frames.end),
        pairs,
        observations: observations.len(),
        declared,
        declared_direction,
        stabilizers: clip
            .frame(frames.start)
            .map_or("no frame metadata", |f| stabilization.describe(f)),
        offset,
        readout: timed.readout,
        frame_period_us: frame_period_us(clip, frames),
        directions: timed.directions,
        clock: clock_model,
        restamped_by: None,
        windows,
        ranking,
        gyro_scale,
        picture_follows_gyro,
        focal_scale: focal_scale.filter(|_| picture_follows_gyro),
        sensor_bias,
        bias_removed_dps,
        gyro_bias,
        stabilizer_gains: timed.gains,
        lens_lag,
        fitted_mapping,
        corrected_stabilizers: timed.assumed.ois != Gain::RECORDED
            || timed.assumed.ibis != Gain::RECORDED,
        evidence: Evidence {
            observations,
            path: remapped.unwrap_or(path),
            raw_gyro: raw,
            lenses,
            stabilization,
            assumed: timed.assumed,
        },
    })
}

/// The first stage: every frame pair of `frames` matched, each match turned
/// into an observation (its rows' times, its ray, the stabilizers taken out).
struct Matched {
    observations: Vec<Observation>,
    lenses: FrameLenses,
    stabilization: Stabilization,
    /// Frame pairs matched.
    pairs: usize,
}

/// Stage 1: decodes the frames of each window one after another (the next
/// prepared while this pair is matched) and observes each pair.
fn match_frames(
    clip: &Clip,
    frames: std::ops::Range<usize>,
    windows: &[std::ops::Range<usize>],
    frame: &mut dyn FnMut(usize) -> Result<GrayImage, String>,
    settings: &VerifySettings,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Matched, VerifyError> {
    let (first, end) = (frames.start, frames.end);
    let decode = |frame: &mut dyn FnMut(usize) -> Result<GrayImage, String>, n: usize| {
        frame(n).map_err(|message| VerifyError::Decode {
            frame: n + 1,
            message,
        })
    };
    let refined = settings.matcher.sub_pixel == SubPixel::Refined;
    let prepare = |image: GrayImage| {
        let prepared = Prepared::new(image);
        if refined {
            prepared.spline();
        }
        prepared
    };
    let total: usize = windows.iter().map(|w| w.len()).sum();
    let Some(opening) = windows.first().map(|w| w.start) else {
        return Err(CameraError::NoFrame(first + 2).into());
    };
    let mut previous = prepare(decode(frame, opening)?);
    let size = (previous.image.width as u32, previous.image.height as u32);
    let times = FrameTimes::new(clip, size)?;
    let lenses = FrameLenses::new(
        first,
        (first..end)
            .map(|n| frame_lens(clip, n, size))
            .collect::<Result<_, _>>()?,
    );
    let grid = settings.grid.unwrap_or_else(|| {
        let templates = (MATCH_BUDGET / total.max(1)).clamp(60, 300) as f64;
        ((f64::from(size.0) * f64::from(size.1) / templates).sqrt() as usize).max(16)
    });
    let stabilization = Stabilization::from_clip(clip, size);
    let points = grid_points(size.0 as usize, size.1 as usize, grid, &settings.matcher);
    let mut observations: Vec<Observation> = Vec::new();
    let mut done = 0;
    let mut hint = None;
    // The last frame matched, when the next window goes on from it.
    let mut carried: Option<(usize, Prepared)> = None;
    for (k, window) in windows.iter().enumerate() {
        if k > 0 {
            previous = match carried.take() {
                Some((n, picture)) if n == window.start => picture,
                _ => {
                    hint = None;
                    prepare(decode(frame, window.start)?)
                }
            };
        }
        let last = window.end; // the last frame of the window's last pair
        let mut current = Prepared::new(decode(frame, window.start + 1)?);
        for n in window.start + 1..=last {
            // The next picture is prepared while this pair is matched.
            let upcoming = if n < last {
                Some(decode(frame, n + 1)?)
            } else {
                None
            };
            let (upcoming, found) = rayon::join(
                || upcoming.map(prepare),
                || {
                    observe_pair(
                        &times,
                        &stabilization,
                        (n - 1, &previous, lenses.at(n - 1, 0)),
                        (n, &current, lenses.at(n, 0)),
                        &points,
                        hint.as_ref(),
                        &settings.matcher,
                    )
                },
            );
            let (found, next_hint) = found?;
            observations.extend(found);
            hint = next_hint;
            done += 1;
            progress(done, total);
            if let Some(upcoming) = upcoming {
                previous = std::mem::replace(&mut current, upcoming);
            }
        }
        carried = Some((last, current));
    }
    Ok(Matched {
        observations,
        lenses,
        stabilization,
        pairs: total,
    })
}

/// Stage 2's result: the offset, the stabilizers' gains and the reading of
/// the records first fitted under the declared mapping.
struct FirstReading {
    offset: Option<OffsetEstimate>,
    gains: StabilizerEstimates,
    reading: Model,
}

/// Stage 2: the offset, gains and gyro scale under the declared mapping and
/// the stabilizers as recorded. A stabilizer record that is wrong (a reversed
/// OIS sign makes the picture move against the gyro) would mislead the
/// mapping ranking, so its fitted gains are taken before the mappings are ranked.
fn first_reading(observations: &[Observation], base: &Context<'_>, range: f64) -> FirstReading {
    let offset = estimate_offset(observations, base, range, 0.5);
    let gains = offset
        .as_ref()
        .map(|o| estimate_stabilizers(observations, base, o, range))
        .unwrap_or_default();
    let scale = offset
        .as_ref()
        .and_then(|o| estimate_gyro_scale(observations, base, o, range));
    let reading = best_reading(
        observations,
        base,
        offset.as_ref(),
        &gains,
        scale.as_ref(),
        range,
    );
    FirstReading {
        offset,
        gains,
        reading,
    }
}

/// Stage 3: the 48 mappings ranked under each reading of the records that
/// could be right, and the ranking (with its reading) whose best mapping fits best.
fn rank_readings(
    observations: &[Observation],
    raw: &[(f64, [f64; 3])],
    base: &Context<'_>,
    first: &FirstReading,
    settings: &VerifySettings,
) -> (MappingRanking, Model) {
    let range = settings.range_ms;
    let sample = spread(observations, settings.ranking_observations.max(1));
    let rank_on = |sample: &[Observation], assumed: Model| {
        let (read, model) = with_stabilizers_read(sample, &Context { assumed, ..*base });
        let ranking = rank_mappings(
            &read,
            raw,
            &Context {
                assumed: model,
                ..*base
            },
            range.min(20.0),
            2.0,
        );
        (ranking, assumed)
    };
    let rank = |assumed: Model| rank_on(&sample, assumed);
    // Gains (or a scale) fitted under a wrong mapping are wrong too: the
    // mappings are ranked with the record as it is and as the first fits read
    // it, and the reading whose best mapping fits better is kept.
    let best = |r: &MappingRanking| r.scores.first().map_or(f64::INFINITY, |s| s.offset.cost);
    let recorded = rank(base.assumed);
    let chosen = if first.reading == base.assumed {
        recorded
    } else {
        let alternative = rank(first.reading);
        if best(&alternative.0) < best(&recorded.0) {
            alternative
        } else {
            recorded
        }
    };
    // Gains fitted under a wrong mapping can be too wrong to read the
    // records by, and a wrong record can make a wrong mapping look
    // confident (a reversed OIS under a swapped gyro): the mappings are
    // ranked once more for each record read with its sign reversed, the
    // commonest stabilizer fault, and the reading that fits best is kept.
    let (ois, ibis) = base.stabilization.recorded();
    let removable = observations.iter().any(|o| o.px_per_nm[0].is_some());
    if !removable {
        return chosen;
    }
    let reversed = Gain {
        scale: -1.0,
        lag_us: 0.0,
    };
    let readings = [(true, false), (false, true), (true, true)]
        .into_iter()
        .filter(|&(o, i)| (o <= ois) && (i <= ibis))
        .map(|(o, i)| Model {
            ois: if o { reversed } else { Gain::RECORDED },
            ibis: if i { reversed } else { Gain::RECORDED },
            ..base.assumed
        });
    // A reading that fits a quarter of the sample clearly worse per
    // match than the chosen one fits all of it is not ranked in full.
    let screen: Vec<Observation> = sample.iter().step_by(4).cloned().collect();
    let per_match = |r: &MappingRanking| {
        r.scores.first().map_or(f64::INFINITY, |s| {
            s.offset.cost / s.offset.used.max(1) as f64
        })
    };
    let bar = SCREEN_TOLERANCE * per_match(&chosen.0);
    readings
        .filter(|&m| m != chosen.1)
        .filter(|&m| per_match(&rank_on(&screen, m).0) < bar)
        .map(rank)
        .min_by(|a, b| best(&a.0).total_cmp(&best(&b.0)))
        .filter(|r| best(&r.0) < best(&chosen.0))
        .unwrap_or(chosen)
}

/// Stage 5's result: the readout direction and time the pictures confirm,
/// and the offset and gains fitted along them.
struct Timed {
    directions: Option<DirectionRanking>,
    readout: Option<ReadoutEstimate>,
    offset: Option<OffsetEstimate>,
    gains: StabilizerEstimates,
    assumed: Model,
}

/// Stage 5: the readout direction ranked, the readout time measured along
/// the direction the pictures confirm; a readout time or direction they
/// contradict moves every row, so the gains and the offset are fitted again
/// along the measured timing.
fn fit_timing(
    observations: &[Observation],
    recorded: &Context<'_>,
    (offset, gains, assumed): (Option<OffsetEstimate>, StabilizerEstimates, Model),
    declared_direction: ReadoutDirection,
    range: f64,
) -> Timed {
    let ctx = Context {
        assumed,
        ..*recorded
    };
    let directions = offset
        .as_ref()
        .map(|o| rank_directions(observations, &ctx, o, range));
    let along = Context {
        assumed: Model {
            direction: directions
                .as_ref()
                .and_then(|d| d.contradicts(declared_direction)),
            ..ctx.assumed
        },
        ..ctx
    };
    let readout = offset
        .as_ref()
        .and_then(|o| estimate_readout(observations, &along, o, range));
    let timing = Model {
        direction: along.assumed.direction,
        readout_us: readout
            .as_ref()
            .filter(|r| r.differs())
            .map(|r| r.readout_us),
        ..assumed
    };
    let (offset, gains, assumed) = if timing == assumed {
        (offset, gains, assumed)
    } else {
        let (offset, refitted, assumed) = refit_under(observations, recorded, timing, range);
        let measured = gains.ois.is_some() || gains.ibis.is_some();
        (offset, if measured { refitted } else { gains }, assumed)
    };
    Timed {
        directions,
        readout,
        offset,
        gains,
        assumed,
    }
}

/// The offset, the stabilizer gains and the reading they establish, under
/// `reading` (a gyro scale, a readout time or direction the pictures
/// confirmed, stabilizer gains): the offset first, then the gains against the
/// record from it, then the offset again under the record read with the gains
/// that differ (the gains stay as recorded when the reading scales the gyro:
/// a shift of the picture and a small turn trade against each other).
fn refit_under(
    observations: &[Observation],
    recorded: &Context<'_>,
    reading: Model,
    range_ms: f64,
) -> (Option<OffsetEstimate>, StabilizerEstimates, Model) {
    let offset_with = |assumed: Model| {
        let ctx = Context {
            assumed,
            ..*recorded
        };
        estimate_offset(observations, &ctx, range_ms, 0.5)
    };
    let record = Model {
        ois: Gain::RECORDED,
        ibis: Gain::RECORDED,
        ..reading
    };
    let gains = offset_with(reading)
        .map(|o| {
            let ctx = Context {
                assumed: record,
                ..*recorded
            };
            estimate_stabilizers(observations, &ctx, &o, range_ms)
        })
        .unwrap_or_default();
    let assumed = if reading.gyro_scale != 1.0 {
        record
    } else {
        let read = corrected(&gains);
        Model {
            ois: read.ois,
            ibis: read.ibis,
            ..record
        }
    };
    (offset_with(assumed), gains, assumed)
}

/// A wrong gyro scale and wrong stabilizer gains can pass for each other (a
/// shift of the picture looks like a small turn): of the telemetry as
/// recorded, read with the stabilizer gains fitted, and read with the gyro
/// scale fitted, the reading whose model costs least on the matches.
fn best_reading(
    observations: &[Observation],
    base: &Context<'_>,
    offset: Option<&super::offset::OffsetEstimate>,
    gains: &StabilizerEstimates,
    scale: Option<&GyroScaleEstimate>,
    range_ms: f64,
) -> Model {
    let set = fit_set(observations, base.path, range_ms * 1e3 + 5e3);
    let common = spread(&set, 4000);
    let tau = offset.map_or(0.0, |o| o.offset_ms * 1e3);
    let mut candidates = vec![Model::recorded(tau)];
    let read = corrected(gains);
    if read != Model::recorded(0.0) {
        candidates.push(Model {
            offset_us: gains.offset_ms * 1e3,
            ..read
        });
    }
    if let Some(g) = scale.filter(|g| g.differs()) {
        candidates.push(Model {
            gyro_scale: g.scale,
            ..Model::recorded(g.offset_ms * 1e3)
        });
    }
    candidates
        .into_iter()
        .map(|m| (cost(&common, base, &m), m))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map_or(base.assumed, |(_, m)| Model {
            offset_us: 0.0,
            ..m
        })
}

/// The reading of the stabilizer records the pictures establish: a record
/// whose sign, scale or lag the fit contradicts is read with its fitted gain.
fn corrected(gains: &StabilizerEstimates) -> Model {
    let gain = |g: &Option<GainEstimate>| match g {
        Some(g) if g.sign_reversed() || g.scale_differs() || g.lag_differs() => Gain {
            scale: g.scale,
            lag_us: if g.lag_observable {
                g.lag_ms * 1e3
            } else {
                0.0
            },
        },
        _ => Gain::RECORDED,
    };
    Model {
        ois: gain(&gains.ois),
        ibis: gain(&gains.ibis),
        ..Model::recorded(0.0)
    }
}
