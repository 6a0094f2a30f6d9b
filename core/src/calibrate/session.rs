//! A whole calibration run: pictures in, views chosen, each model fitted,
//! the fit judged over the frame (coverage, uncertainty, cross-validation,
//! the models against each other), and the Gyroflow profile out.

use serde::Serialize;

use super::board::Board;
use super::compare::{CrossValidation, cross_validate, projection_difference};
use super::detect::{BoardView, REPEATED_VIEW_PX, ViewRejection, ViewSettings, find_board};
use super::fit::{Calibration, FIT_BUDGET, calibrate_timed};
use super::input::Pictures;
use super::kind::Kind;
use super::maps::{FrameGrid, FrameMap, GRID_COLUMNS};
use super::motion::{KNOTS, Timing};
use super::sample::{choose_views, runs, sharpness};
use super::spread::{ViewSpread, view_spread};
use crate::camera::timing::ReadoutOrder;
use crate::images::gray::GrayImage;
use crate::images::limits::PixelLimit;
use crate::lens::diff::Frames;
use crate::profile::{LensProfile, ProfileFacts, new_profile};
use crate::schema::header::clip_metadata::ReadoutDirection;

/// What a run is asked.
#[derive(Debug, Clone)]
pub struct SessionSettings {
    /// The board.
    pub board: Board,
    /// The models to fit; the first is the one exported.
    pub kinds: Vec<Kind>,
    /// The most views fitted.
    pub max_views: usize,
    /// The most video frames searched for the board (the sharpest of each run).
    pub max_searched: usize,
    /// What makes a view usable.
    pub view: ViewSettings,
    /// The largest still decoded.
    pub pixel_limit: PixelLimit,
    /// Whether a video's rolling shutter is fitted.
    pub rolling_shutter: RollingShutter,
}

/// Whether a video's views are timed and its readout fitted with the lens
/// ([`super::motion`]); stills are never timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum RollingShutter {
    /// Unless the video's telemetry header says its readout is none.
    #[default]
    Auto,
    /// Always, for a video.
    On,
    /// Never: every line of a frame read at once.
    Off,
}

/// Each run of a rolling-shutter fit is a chosen frame and the frames
/// either side, as many as its motion is interpolated through: a fifth as
/// many runs as views asked.
const FRAMES_PER_RUN: usize = KNOTS;

impl SessionSettings {
    /// `board`, fitted by `kinds`, with the usual limits (40 views of at
    /// most 120 frames searched).
    pub fn new(board: Board, kinds: Vec<Kind>) -> Self {
        Self {
            board,
            kinds,
            max_views: 40,
            max_searched: 120,
            view: ViewSettings::default(),
            pixel_limit: PixelLimit::default(),
            rolling_shutter: RollingShutter::Auto,
        }
    }
}

/// What a run is doing, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Stage {
    /// Reading the pictures and scoring their sharpness.
    Reading,
    /// Fitting the models.
    Fitting,
}

/// What became of one picture searched for the board.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Outcome {
    /// It could not be read.
    Unreadable(String),
    /// No usable board, and why.
    Rejected(ViewRejection),
    /// A usable board.
    Found {
        /// Corners refined.
        corners: usize,
        /// Median edge blur, px.
        blur_px: f64,
        /// Whether it is among the views fitted.
        chosen: bool,
    },
}

impl Outcome {
    /// A usable board, not (yet) chosen.
    fn found(view: &BoardView) -> Self {
        Self::Found {
            corners: view.corners.len(),
            blur_px: view.blur_px,
            chosen: false,
        }
    }
}

/// One picture searched for the board.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Searched {
    /// Its index among the pictures.
    pub index: usize,
    /// Its name: "frame 12 (0.400 s)" or a file name.
    pub label: String,
    /// What became of it.
    pub outcome: Outcome,
}

/// One model's fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelFit {
    /// The model.
    pub kind: Kind,
    /// The fit, or why there is none.
    pub result: Result<FittedModel, String>,
    /// How far this model moves when each view (or group) is left out (its
    /// σ hold it), or why it was not measured.
    pub spread: Result<ViewSpread, String>,
}

/// A fitted model with what it says over the frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedModel {
    /// fx, fy, cx, cy, px.
    pub intrinsics: [f64; 4],
    /// The model's coefficients.
    pub coefficients: Vec<f64>,
    /// The fit.
    pub calibration: Calibration,
    /// Its projection's 1σ at each cell, px.
    pub uncertainty: FrameMap,
    /// The largest 1σ where corners were seen, px.
    pub uncertainty_seen_px: Option<f64>,
    /// How far its projection is from the first model's at each cell, px,
    /// the camera frames aligned (`None` for the first model itself).
    pub against_first: Option<FrameMap>,
    /// The largest of those differences where corners were seen, px.
    pub against_first_seen_px: Option<f64>,
}

/// Everything a run found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SessionReport {
    /// The board.
    pub board: Board,
    /// The pictures' size, px (the first picture read).
    pub size: [u32; 2],
    /// How many pictures there were.
    pub pictures: usize,
    /// The video's frame rate, fps (`None` for stills).
    pub fps: Option<f64>,
    /// What a Gyroflow clip's header says of its camera (brand, model, lens,
    /// readout), written into the profile where the user gives nothing.
    pub camera: Option<ProfileFacts>,
    /// Every picture searched for the board, in order.
    pub searched: Vec<Searched>,
    /// The views fitted.
    pub views: Vec<BoardView>,
    /// Each fitted view's picture index.
    pub view_pictures: Vec<usize>,
    /// How many of the views' corners fall in each cell.
    pub coverage: FrameMap,
    /// Each model's fit, the exported one first.
    pub fits: Vec<ModelFit>,
    /// The first model fitted to two halves of the views apart, or why not.
    pub cross_validation: Result<CrossValidation, String>,
    /// The views' timing, when a rolling shutter was fitted.
    #[serde(skip)]
    pub timing: Option<Timing>,
}

/// Why a run gave no lens.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// No picture could be read.
    #[error("no picture could be read ({0})")]
    Unreadable(String),
    /// Pictures differ in size.
    #[error(
        "{label} is {found:?} px, the first picture {first:?} px: pictures of one calibration share a size"
    )]
    SizeChanged {
        /// The picture.
        label: String,
        /// Its size.
        found: [u32; 2],
        /// The first picture's.
        first: [u32; 2],
    },
    /// No model was asked for.
    #[error("no model to fit")]
    NoModel,
    /// A rolling shutter was to be fitted from stills.
    #[error(
        "a rolling shutter cannot be fitted from stills: they carry no capture times (calibrate from a video, or leave the rolling shutter on auto or off)"
    )]
    StillsHaveNoTimes,
}

/// A picture's size, px.
fn size_of(image: &GrayImage) -> [u32; 2] {
    [image.width as u32, image.height as u32]
}

/// The pictures searched for the board: every still, or the sharpest frame
/// of each run of a video. Each comes with its index and its picture (or
/// why it could not be read).
fn searched_pictures(
    pictures: &mut Pictures,
    settings: &SessionSettings,
    progress: &mut dyn FnMut(Stage, usize, usize),
    mut found: impl FnMut(usize, Result<GrayImage, String>) -> Result<(), SessionError>,
) -> Result<(), SessionError> {
    let total = pictures.len();
    if !pictures.is_video() {
        for index in 0..total {
            progress(Stage::Reading, index, total);
            found(index, pictures.gray(index, settings.pixel_limit))?;
        }
        return Ok(());
    }
    for run in runs(total, settings.max_searched) {
        let mut best: Option<(usize, f64, GrayImage)> = None;
        let mut failure = None;
        for index in run.clone() {
            progress(Stage::Reading, index, total);
            match pictures.gray(index, settings.pixel_limit) {
                Ok(image) => {
                    let score = sharpness(&image);
                    if best.as_ref().is_none_or(|b| score > b.1) {
                        best = Some((index, score, image));
                    }
                }
                Err(e) => failure = failure.or(Some((index, e))),
            }
        }
        match (best, failure) {
            (Some((index, _, image)), _) => found(index, Ok(image))?,
            (None, Some((index, e))) => found(index, Err(e))?,
            (None, None) => {}
        }
    }
    Ok(())
}

/// Runs a calibration over `pictures`.
pub fn run_session(
    pictures: &mut Pictures,
    settings: &SessionSettings,
    progress: &mut dyn FnMut(Stage, usize, usize),
) -> Result<SessionReport, SessionError> {
    let first_kind = *settings.kinds.first().ok_or(SessionError::NoModel)?;
    if settings.rolling_shutter == RollingShutter::On && !pictures.is_video() {
        return Err(SessionError::StillsHaveNoTimes);
    }
    let mut size: Option<[u32; 2]> = None;
    let mut searched = Vec::new();
    let mut found_views: Vec<(usize, BoardView)> = Vec::new();
    let labels: Vec<String> = (0..pictures.len()).map(|i| pictures.label(i)).collect();
    searched_pictures(pictures, settings, progress, |index, image| {
        let label = labels[index].clone();
        let outcome = match image {
            Err(e) => Outcome::Unreadable(e),
            Ok(image) => {
                let here = size_of(&image);
                let first = *size.get_or_insert(here);
                if here != first {
                    return Err(SessionError::SizeChanged {
                        label,
                        found: here,
                        first,
                    });
                }
                let repeat = |view: &BoardView| {
                    found_views.iter().find_map(|(earlier, seen)| {
                        let rms_px = view.rms_distance_to(seen)?;
                        (rms_px < REPEATED_VIEW_PX).then(|| ViewRejection::Repeated {
                            of: labels[*earlier].clone(),
                            rms_px,
                        })
                    })
                };
                match find_board(&image, &settings.board, &settings.view)
                    .and_then(|view| repeat(&view).map_or(Ok(view), Err))
                {
                    Ok(view) => {
                        let outcome = Outcome::found(&view);
                        found_views.push((index, view));
                        outcome
                    }
                    Err(why) => Outcome::Rejected(why),
                }
            }
        };
        searched.push(Searched {
            index,
            label,
            outcome,
        });
        Ok(())
    })?;
    let size = size.ok_or_else(|| {
        SessionError::Unreadable(
            searched
                .iter()
                .find_map(|s| match &s.outcome {
                    Outcome::Unreadable(e) => Some(e.clone()),
                    _ => None,
                })
                .unwrap_or_else(|| "there are none".into()),
        )
    })?;
    let grid = FrameGrid::new(size, GRID_COLUMNS);
    let candidates: Vec<&BoardView> = found_views.iter().map(|(_, v)| v).collect();
    let timed = pictures.is_video()
        && match settings.rolling_shutter {
            RollingShutter::On => true,
            RollingShutter::Off => false,
            RollingShutter::Auto => pictures.stated_readout_ms().is_none_or(|ms| ms != 0.0),
        };
    let at_most = if timed {
        settings.max_views.div_ceil(FRAMES_PER_RUN)
    } else {
        settings.max_views
    };
    // A run's frames are its own: runs do not overlap.
    let frames: Vec<usize> = found_views.iter().map(|(i, _)| *i).collect();
    let apart = timed.then_some((frames.as_slice(), FRAMES_PER_RUN + 1));
    let chosen = choose_views(&candidates, &grid, at_most, apart);
    let mut chosen: Vec<(usize, BoardView)> =
        chosen.iter().map(|&k| found_views[k].clone()).collect();
    if timed {
        let centres: Vec<usize> = chosen.iter().map(|(i, _)| *i).collect();
        for index in neighbours(&centres, pictures.len()) {
            progress(Stage::Reading, index, pictures.len());
            // Found before (a repeat of its neighbour counts now), or searched.
            let view = match found_views.iter().find(|(i, _)| *i == index) {
                Some((_, view)) => Ok(view.clone()),
                None => match pictures.gray(index, settings.pixel_limit) {
                    Err(e) => Err(Outcome::Unreadable(e)),
                    Ok(image) if size_of(&image) != size => Err(Outcome::Unreadable(format!(
                        "{}: {:?} px, the first picture {size:?} px",
                        labels[index],
                        size_of(&image)
                    ))),
                    Ok(image) => find_board(&image, &settings.board, &settings.view)
                        .map_err(Outcome::Rejected),
                },
            };
            let outcome = match view {
                Ok(view) => {
                    let found = Outcome::found(&view);
                    chosen.push((index, view));
                    found
                }
                Err(outcome) => outcome,
            };
            match searched.iter_mut().find(|s| s.index == index) {
                Some(s) => s.outcome = outcome,
                None => searched.push(Searched {
                    index,
                    label: labels[index].clone(),
                    outcome,
                }),
            }
        }
        searched.sort_by_key(|s| s.index);
    }
    chosen.sort_by_key(|(i, _)| *i);
    chosen.dedup_by_key(|(i, _)| *i);
    let view_pictures: Vec<usize> = chosen.iter().map(|(i, _)| *i).collect();
    for s in &mut searched {
        if let Outcome::Found { chosen, .. } = &mut s.outcome {
            *chosen = view_pictures.contains(&s.index);
        }
    }
    let views: Vec<BoardView> = chosen.into_iter().map(|(_, v)| v).collect();
    let timing = timed.then(|| pictures.timing(&view_pictures)).flatten();
    let coverage = FrameMap::counts(
        grid,
        views
            .iter()
            .flat_map(|v| v.corners.iter().map(|c| c.corner.position)),
    );
    let steps = settings.kinds.len() + 1;
    let mut fits: Vec<ModelFit> = Vec::new();
    for (k, &kind) in settings.kinds.iter().enumerate() {
        progress(Stage::Fitting, k, steps);
        let first = fits.first().and_then(|f: &ModelFit| f.result.as_ref().ok());
        let mut spread: Result<ViewSpread, String> = Err("not done: the fit failed".into());
        let result = calibrate_timed(
            &views,
            timing.as_ref(),
            &settings.board,
            size,
            kind,
            FIT_BUDGET,
        )
        .map(|mut c| {
            // The views' spread joins the model's σ.
            spread = view_spread(&views, timing.as_ref(), &settings.board, kind, &c)
                .map_err(|e| format!("not done: {e}"));
            if let Ok(s) = &spread {
                c.view_covariance = Some(s.covariance.clone());
                if let Some(d) = c.line_delay.as_mut() {
                    d.views_sigma_us = s.line_delay_sigma_us;
                }
            }
            fitted(c, grid, &coverage, first)
        })
        .map_err(|e| e.to_string());
        fits.push(ModelFit {
            kind,
            result,
            spread,
        });
    }
    let view_covariance = fits
        .first()
        .and_then(|f| f.spread.as_ref().ok())
        .map(|s| &s.covariance);
    progress(Stage::Fitting, steps - 1, steps);
    // Halves are fitted only when the whole set fits: a fit that failed
    // (or ran out of time) would fail again, twice.
    let cross_validation = match fits.first().map(|f| &f.result) {
        Some(Err(e)) => Err(format!("not done: the fit of all the views failed ({e})")),
        _ => cross_validate(
            &views,
            timing.as_ref(),
            &settings.board,
            first_kind,
            grid,
            &coverage,
            view_covariance,
        )
        .map_err(|e| format!("not done: {e}")),
    };
    progress(Stage::Fitting, steps, steps);
    Ok(SessionReport {
        board: settings.board,
        size,
        pictures: pictures.len(),
        fps: pictures.fps(),
        camera: pictures.camera().cloned(),
        searched,
        views,
        view_pictures,
        coverage,
        fits,
        cross_validation,
        timing,
    })
}

/// The direction that reads lines in `order`.
fn direction(order: ReadoutOrder) -> ReadoutDirection {
    match (order.vertical, order.reversed) {
        (true, false) => ReadoutDirection::TopToBottom,
        (true, true) => ReadoutDirection::BottomToTop,
        (false, false) => ReadoutDirection::LeftToRight,
        (false, true) => ReadoutDirection::RightToLeft,
    }
}

/// The frames either side of each of `centres` (of `frames`), up to half a
/// run's, that are not centres themselves, in order.
fn neighbours(centres: &[usize], frames: usize) -> Vec<usize> {
    let reach = FRAMES_PER_RUN / 2;
    let mut out: Vec<usize> = centres
        .iter()
        .flat_map(|&c| c.saturating_sub(reach)..(c + reach + 1).min(frames))
        .filter(|n| !centres.contains(n))
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// A fit with its maps over `grid` (`seen` marks where corners were seen),
/// compared with `first` when there is one.
fn fitted(
    calibration: Calibration,
    grid: FrameGrid,
    seen: &FrameMap,
    first: Option<&FittedModel>,
) -> FittedModel {
    let uncertainty = FrameMap::at_centres(grid, |px| calibration.projection_sigma_px(px));
    let against_first = first.map(|f| {
        projection_difference(
            &f.calibration.lens,
            &calibration.lens,
            grid,
            seen,
            Frames::Aligned,
        )
    });
    let k = calibration.lens.k;
    FittedModel {
        intrinsics: [k.fx, k.fy, k.cx, k.cy],
        coefficients: calibration.lens.model.projection().coefficients(),
        uncertainty_seen_px: uncertainty.max_where(seen),
        against_first_seen_px: against_first.as_ref().and_then(|d| d.max_where(seen)),
        uncertainty,
        against_first,
        calibration,
    }
}

/// How far the principal point must be from the frame's centre, in its own
/// σ, to be written as off centre (`asymmetrical`): Gyroflow puts it at the
/// centre otherwise.
pub const ASYMMETRY_SIGMAS: f64 = 3.0;

impl SessionReport {
    /// The exported model's fit, when it succeeded.
    pub fn exported(&self) -> Option<&FittedModel> {
        self.fits.first()?.result.as_ref().ok()
    }

    /// Whether the exported fit's principal point is off the frame's centre
    /// by more than [`ASYMMETRY_SIGMAS`] of its σ (the noise's σ grown by
    /// the views' spread, or by the residual scatter when that is larger:
    /// an off-centre claim must survive what the noise does not explain).
    pub fn asymmetrical(&self) -> Option<bool> {
        let fit = self.exported()?;
        let c = &fit.calibration;
        let centre = [f64::from(self.size[0]) / 2.0, f64::from(self.size[1]) / 2.0];
        let off = [c.lens.k.cx - centre[0], c.lens.k.cy - centre[1]];
        let scatter = c.residual_variance.max(1.0);
        Some((0..2).any(|a| {
            let sigma = (scatter * c.covariance[(2 + a, 2 + a)])
                .max(c.sigma(2 + a).powi(2))
                .sqrt();
            off[a].abs() > ASYMMETRY_SIGMAS * sigma
        }))
    }

    /// The readout the exported fit measured, ms, and its direction, when
    /// the views tell it: none when within 2σ of none.
    pub fn measured_readout(&self) -> Option<(f64, ReadoutDirection)> {
        let d = self.exported()?.calibration.line_delay.as_ref()?;
        let order = self.timing.as_ref()?.order;
        if !d.observable() {
            return None;
        }
        if d.none_within_noise() {
            return Some((0.0, direction(order)));
        }
        Some((d.readout_ms().abs(), direction(d.measured_order(order))))
    }

    /// The exported fit as a Gyroflow lens profile; `facts` name the camera
    /// (what they leave empty comes from the fit's readout when it measured
    /// one, and from the clip's header when there is one: names, readout,
    /// crop factor; their RMS is replaced by the fit's).
    pub fn profile(&self, facts: &ProfileFacts) -> Option<LensProfile> {
        let fit = self.exported()?;
        let header = self.camera.clone().unwrap_or_default();
        let measured = self.measured_readout();
        let or = |given: &String, known: String| {
            if given.trim().is_empty() {
                known
            } else {
                given.clone()
            }
        };
        let facts = ProfileFacts {
            camera_brand: or(&facts.camera_brand, header.camera_brand),
            camera_model: or(&facts.camera_model, header.camera_model),
            lens_model: or(&facts.lens_model, header.lens_model),
            frame_readout_time_ms: facts
                .frame_readout_time_ms
                .or(measured.map(|m| m.0))
                .or(header.frame_readout_time_ms),
            frame_readout_direction: facts
                .frame_readout_direction
                .clone()
                .or(measured.map(|m| m.1.as_str_name().to_owned()))
                .or(header.frame_readout_direction),
            crop_factor: facts.crop_factor.or(header.crop_factor),
            rms_error: fit.calibration.rms_px,
            // As Gyroflow writes it: 29.97, not 29.970029970029973.
            fps: facts
                .fps
                .or(self.fps)
                .or(header.fps)
                .map(|f| (f * 1000.0).round() / 1000.0),
            note: facts.note.clone(),
        };
        let mut profile = new_profile(&fit.calibration.lens, &facts);
        profile.num_images = Some(self.views.len() as u32);
        profile.asymmetrical = self.asymmetrical();
        Some(profile)
    }
}
