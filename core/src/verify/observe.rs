//! Observations: a grid of templates of one frame matched in a later one, each
//! match's first point turned into a ray through the lens, and both points
//! given the time their row was exposed (the spec's row readout instant less
//! half the exposure, readout direction respected).

use crate::clip::Clip;
use crate::dic::field::{FieldPoint, FieldSummary, grid_points, match_field};
use crate::dic::matcher::{Prepared, Settings};
use crate::lens::Lens;
use crate::lens::source::{LensSourceError, lens_from_clip};
use crate::schema::FrameMetadata;
use crate::schema::header::clip_metadata::ReadoutDirection;
use crate::timing::exposure_us;

use super::model::Gain;

/// One match between two frames, ready to be compared with the gyro.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Frame A, 0-based.
    pub frame_a: usize,
    /// Frame B, 0-based.
    pub frame_b: usize,
    /// The template's centre in A, px, with the stabilizers taken out.
    pub point_a: [f64; 2],
    /// Where it was found in B, px, with the stabilizers taken out.
    pub point_b: [f64; 2],
    /// The covariance of `point_b`, px².
    pub covariance: [[f64; 2]; 2],
    /// The ray of `point_a` through A's lens (camera axes, unit length).
    pub ray_a: [f64; 3],
    /// When `point_a`'s row was exposed (its exposure midpoint), camera clock µs.
    pub time_a_us: f64,
    /// When `point_b`'s row was exposed, µs.
    pub time_b_us: f64,
    /// How far through its frame's readout each point's row is (0 first row, 1 last), A and B.
    pub readout_fraction: [f64; 2],
    /// The declared readout time (end − start timestamp) of frames A and B, µs.
    pub declared_readout_us: [f64; 2],
    /// The two points as recorded (stabilizers left in), px.
    pub seen: [[f64; 2]; 2],
    /// The pictures' size, px.
    pub frame_size: [u32; 2],
    /// Image px per sensor nm of frames A and B (`None`: the stabilizers could not be taken out).
    pub px_per_nm: [Option<[f64; 2]>; 2],
}

impl Observation {
    /// The two rows' times if the frames' readout took `readout_us` instead of
    /// what they declare (the first row's time unchanged).
    pub fn times_with_readout(&self, readout_us: f64) -> [f64; 2] {
        [
            self.time_a_us + self.readout_fraction[0] * (readout_us - self.declared_readout_us[0]),
            self.time_b_us + self.readout_fraction[1] * (readout_us - self.declared_readout_us[1]),
        ]
    }

    /// The two rows' times if the frames were read in `direction` over `readout_us`.
    pub fn times_with(&self, direction: ReadoutDirection, readout_us: f64) -> [f64; 2] {
        let declared = [self.time_a_us, self.time_b_us];
        let [w, h] = self.frame_size;
        std::array::from_fn(|k| {
            let first_row = declared[k] - self.readout_fraction[k] * self.declared_readout_us[k];
            first_row + readout_fraction(direction, self.seen[k], w, h) * readout_us
        })
    }
}

/// Why a clip cannot be verified.
#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    /// No header, so no frame size or readout direction.
    #[error("the clip has no header (frame size and readout direction unknown)")]
    NoHeader,
    /// No frame with this number.
    #[error("there is no frame {0}")]
    NoFrame(usize),
    /// No usable gyro samples.
    #[error("the clip has fewer than two usable gyro samples")]
    NoGyro,
    /// The lens data is unusable.
    #[error("lens: {0}")]
    Lens(#[from] LensSourceError),
    /// A frame could not be decoded.
    #[error("frame {frame}: {message}")]
    Decode {
        /// The frame, 1-based.
        frame: usize,
        /// What went wrong.
        message: String,
    },
}

/// The fraction of the readout at which the visual point `(x, y)` of a
/// `width × height` frame is read.
pub fn readout_fraction(
    direction: ReadoutDirection,
    [x, y]: [f64; 2],
    width: u32,
    height: u32,
) -> f64 {
    let along = |v: f64, n: u32| if n > 1 { v / f64::from(n - 1) } else { 0.0 };
    match direction {
        ReadoutDirection::TopToBottom => along(y, height),
        ReadoutDirection::BottomToTop => 1.0 - along(y, height),
        ReadoutDirection::LeftToRight => along(x, width),
        ReadoutDirection::RightToLeft => 1.0 - along(x, width),
    }
}

/// When the row holding `point` was exposed: its readout instant
/// start + f·(end − start), less half the exposure.
pub fn exposure_time_us(frame: &FrameMetadata, exposure: f64, fraction: f64) -> f64 {
    frame.start_timestamp_us + fraction * (frame.end_timestamp_us - frame.start_timestamp_us)
        - exposure / 2.0
}

/// What the timing of a clip's frames takes: its readout direction, exposure
/// per frame and the frames' size in the pictures.
pub struct FrameTimes<'a> {
    clip: &'a Clip,
    direction: ReadoutDirection,
    size: (u32, u32),
}

impl<'a> FrameTimes<'a> {
    /// The timing of `clip`'s frames, read in pictures of `size` px.
    pub fn new(clip: &'a Clip, size: (u32, u32)) -> Result<Self, VerifyError> {
        let header = clip.header().ok_or(VerifyError::NoHeader)?;
        let meta = header.clip.as_ref().ok_or(VerifyError::NoHeader)?;
        Ok(Self {
            clip,
            direction: meta.frame_readout_direction(),
            size,
        })
    }

    /// How far through the readout `point`'s row is, 0–1.
    pub fn fraction(&self, point: [f64; 2]) -> f64 {
        readout_fraction(self.direction, point, self.size.0, self.size.1)
    }

    /// When `point` of frame `frame` (0-based) was exposed, µs.
    pub fn time_us(&self, frame: usize, point: [f64; 2]) -> Result<f64, VerifyError> {
        let meta = self
            .clip
            .frame(frame)
            .ok_or(VerifyError::NoFrame(frame + 1))?;
        let clip_meta = self.clip.header().and_then(|h| h.clip.as_ref());
        let exposure = exposure_us(meta, clip_meta).map_or(0.0, |(e, _)| e);
        let fraction = readout_fraction(self.direction, point, self.size.0, self.size.1);
        Ok(exposure_time_us(meta, exposure, fraction))
    }
}

/// What the stabilizers did, from the clip's OIS and IBIS samples: the image
/// content's displacement (px, the spec's unified sign convention) and the IBIS
/// roll at any time, to take out of a measured point.
#[derive(Debug, Clone)]
pub struct Stabilization {
    ois_nm: Vec<(f64, [f64; 2])>,
    /// IBIS shift x, y (nm) and roll (degrees).
    ibis: Vec<(f64, [f64; 3])>,
    pitch_nm: Option<[f64; 2]>,
    size: (u32, u32),
}

/// Linear interpolation of time-ordered samples at `t`, held at the ends.
fn interpolate<const N: usize>(samples: &[(f64, [f64; N])], t: f64) -> [f64; N] {
    let Some(first) = samples.first() else {
        return [0.0; N];
    };
    let i = samples.partition_point(|s| s.0 <= t);
    if i == 0 {
        return first.1;
    }
    if i == samples.len() {
        return samples[i - 1].1;
    }
    let ((t0, a), (t1, b)) = (samples[i - 1], samples[i]);
    let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    std::array::from_fn(|k| a[k] + f * (b[k] - a[k]))
}

impl Stabilization {
    /// The stabilizer record of `clip`, for pictures of `size` px.
    pub fn from_clip(clip: &Clip, size: (u32, u32)) -> Self {
        let s = &clip.streams;
        fn ordered<const N: usize>(mut v: Vec<(f64, [f64; N])>) -> Vec<(f64, [f64; N])> {
            v.retain(|x| x.0.is_finite() && x.1.iter().all(|c| c.is_finite()));
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v
        }
        let ois = ordered(
            s.ois
                .time_us
                .iter()
                .zip(&s.ois.values)
                .map(|(&t, v)| (t, v.map(f64::from)))
                .collect(),
        );
        let ibis = ordered(
            s.ibis
                .time_us
                .iter()
                .zip(&s.ibis.values)
                .map(|(&t, v)| {
                    let [x, y] = v.shift_nm.map(f64::from);
                    (t, [x, y, f64::from(v.roll_deg)])
                })
                .collect(),
        );
        let pitch_nm = clip
            .header()
            .and_then(|h| h.camera.as_ref())
            .map(|c| [f64::from(c.pixel_pitch_x_nm), f64::from(c.pixel_pitch_y_nm)])
            .filter(|p| p[0] > 0.0 && p[1] > 0.0);
        Self {
            ois_nm: ois,
            ibis,
            pitch_nm,
            size,
        }
    }

    /// What is done with the stabilizers for `frame`, in words.
    pub fn describe(&self, frame: &FrameMetadata) -> &'static str {
        match (
            self.ois_nm.is_empty() && self.ibis.is_empty(),
            self.px_per_nm(frame).is_some(),
        ) {
            (true, _) => "no OIS or IBIS recorded",
            (false, true) => "OIS and IBIS shifts (and IBIS roll) taken out",
            (false, false) => {
                "OIS/IBIS recorded but not taken out: the pixel pitch or the crop size is missing"
            }
        }
    }

    /// Image px per sensor nm for `frame` (frame size over crop size times pitch).
    fn px_per_nm(&self, frame: &FrameMetadata) -> Option<[f64; 2]> {
        let pitch = self.pitch_nm?;
        let crop = [f64::from(frame.crop_width?), f64::from(frame.crop_height?)];
        (crop[0] > 0.0 && crop[1] > 0.0).then(|| {
            [
                f64::from(self.size.0) / (crop[0] * pitch[0]),
                f64::from(self.size.1) / (crop[1] * pitch[1]),
            ]
        })
    }

    /// Where `point` of `frame`, exposed at `t_us`, would be without the
    /// stabilizers: the shifts taken off and the IBIS roll turned back about
    /// the principal point `centre`; and the rotation (cos, sin) applied.
    pub fn remove(
        &self,
        frame: &FrameMetadata,
        point: [f64; 2],
        t_us: f64,
        centre: [f64; 2],
    ) -> ([f64; 2], [f64; 2]) {
        self.remove_with(
            self.px_per_nm(frame),
            point,
            t_us,
            centre,
            (Gain::RECORDED, Gain::RECORDED),
        )
    }

    /// [`Stabilization::remove`] at `px_per_nm` image px per sensor nm
    /// (`None`: nothing removed), the OIS and IBIS records read through `gains`.
    pub fn remove_with(
        &self,
        px_per_nm: Option<[f64; 2]>,
        point: [f64; 2],
        t_us: f64,
        centre: [f64; 2],
        (ois_gain, ibis_gain): (Gain, Gain),
    ) -> ([f64; 2], [f64; 2]) {
        let Some(scale) = px_per_nm else {
            return (point, [1.0, 0.0]);
        };
        let ois = interpolate(&self.ois_nm, t_us + ois_gain.lag_us).map(|v| v * ois_gain.scale);
        let ibis = interpolate(&self.ibis, t_us + ibis_gain.lag_us).map(|v| v * ibis_gain.scale);
        let shift = [(ois[0] + ibis[0]) * scale[0], (ois[1] + ibis[1]) * scale[1]];
        // No roll is the common case, and the fits ask millions of times.
        let (sin, cos) = if ibis[2] == 0.0 {
            (0.0, 1.0)
        } else {
            ibis[2].to_radians().sin_cos()
        };
        let d = [
            point[0] - shift[0] - centre[0],
            point[1] - shift[1] - centre[1],
        ];
        (
            [
                cos * d[0] - sin * d[1] + centre[0],
                sin * d[0] + cos * d[1] + centre[1],
            ],
            [cos, sin],
        )
    }

    /// What the stabilizers did at `t_us` in `frame`, read through `gains`:
    /// the image shift (px, the spec's `uv_source = uv_output + shift`) and
    /// the IBIS roll (degrees); `None` when the pixel pitch or the crop size
    /// is missing, so that shifts in nm cannot become px.
    pub fn applied(
        &self,
        frame: &FrameMetadata,
        t_us: f64,
        (ois_gain, ibis_gain): (Gain, Gain),
    ) -> Option<([f64; 2], f64)> {
        let scale = self.px_per_nm(frame)?;
        let ois = interpolate(&self.ois_nm, t_us + ois_gain.lag_us).map(|v| v * ois_gain.scale);
        let ibis = interpolate(&self.ibis, t_us + ibis_gain.lag_us).map(|v| v * ibis_gain.scale);
        Some((
            [(ois[0] + ibis[0]) * scale[0], (ois[1] + ibis[1]) * scale[1]],
            ibis[2],
        ))
    }

    /// Whether any OIS or any IBIS samples are recorded.
    pub fn recorded(&self) -> (bool, bool) {
        (!self.ois_nm.is_empty(), !self.ibis.is_empty())
    }

    /// The largest image shift (px) the OIS and the IBIS records make at the
    /// first point of any observation of `set`.
    pub fn largest_shift(&self, set: &[Observation]) -> (f64, f64) {
        let shift = |samples: &[(f64, [f64; 3])], o: &Observation| {
            let Some(scale) = o.px_per_nm[0] else {
                return 0.0;
            };
            let v = interpolate(samples, o.time_a_us);
            (v[0] * scale[0]).hypot(v[1] * scale[1])
        };
        let ois: Vec<(f64, [f64; 3])> = self
            .ois_nm
            .iter()
            .map(|&(t, [x, y])| (t, [x, y, 0.0]))
            .collect();
        set.iter().fold((0.0f64, 0.0f64), |(o_max, i_max), o| {
            (o_max.max(shift(&ois, o)), i_max.max(shift(&self.ibis, o)))
        })
    }
}

/// The lens of frame `frame` (0-based), scaled to pictures of `size` px.
pub fn frame_lens(clip: &Clip, frame: usize, size: (u32, u32)) -> Result<Lens, VerifyError> {
    Ok(lens_from_clip(clip, frame + 1)?
        .lens
        .scaled_to(size.0, size.1))
}

/// The median displacement of a few widely searched templates: where to look
/// for the rest (a gyro prediction would assume the mapping being tested).
fn coarse_prediction(a: &Prepared, b: &Prepared, settings: &Settings) -> [i64; 2] {
    let wide = Settings {
        search: 48,
        ..*settings
    };
    let (w, h) = (a.image.width, a.image.height);
    // A handful of points (about 3 × 2): a wide search is costly.
    let spacing = (w.max(h) / 3).max(1);
    let points = grid_points(w, h, spacing, &wide);
    let found: Vec<[f64; 2]> = match_field(a, b, &points, |_| [0, 0], &wide)
        .into_iter()
        .filter_map(|f| f.result.ok().map(|m| m.displacement))
        .collect();
    if found.is_empty() {
        return [0, 0];
    }
    let median = |k: usize| {
        let mut v: Vec<f64> = found.iter().map(|d| d[k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2].round() as i64
    };
    [median(0), median(1)]
}

/// How the previous pair of frames matched: where to search first in the next.
#[derive(Debug, Clone, PartialEq)]
pub struct PairHint {
    /// Each template's displacement, px, in the order of the points matched.
    displacements: Vec<Option<[i64; 2]>>,
    /// The median displacement, px, for a template that did not match.
    median: [i64; 2],
    /// How many templates matched.
    matched: usize,
}

impl PairHint {
    /// How `field` matched; `None` when nothing did.
    fn of(field: &[FieldPoint]) -> Option<Self> {
        let summary = FieldSummary::of(field);
        let round = |d: [f64; 2]| d.map(|v| v.round() as i64);
        Some(Self {
            displacements: field
                .iter()
                .map(|f| f.result.as_ref().ok().map(|m| round(m.displacement)))
                .collect(),
            median: round(summary.median_displacement?),
            matched: summary.matched,
        })
    }

    /// Where to search for the template at `index`.
    fn at(&self, index: usize) -> [i64; 2] {
        self.displacements
            .get(index)
            .copied()
            .flatten()
            .unwrap_or(self.median)
    }
}

/// The field of `points` from `a` into `b`. Frame pairs follow each other
/// closely, so each template is searched first around where it moved in the
/// previous pair (`hint`), over half the search distance; when that finds
/// fewer than three quarters of the previous pair's matches (a jolt, a cut),
/// the whole distance is searched around a [`coarse_prediction`]. With how it
/// matched, for the next pair.
fn predicted_field(
    a: &Prepared,
    b: &Prepared,
    points: &[[usize; 2]],
    hint: Option<&PairHint>,
    settings: &Settings,
) -> (Vec<FieldPoint>, Option<PairHint>) {
    let matched = |h: &Option<PairHint>| h.as_ref().map_or(0, |h| h.matched);
    let near = Settings {
        search: (settings.search / 2).max(2),
        ..*settings
    };
    let hinted = hint.map(|h| {
        let index = |p: [usize; 2]| points.binary_search_by(|q| (q[1], q[0]).cmp(&(p[1], p[0])));
        let field = match_field(
            a,
            b,
            points,
            |p| index(p).map_or(h.median, |i| h.at(i)),
            &near,
        );
        let next = PairHint::of(&field);
        ((field, next), h.matched)
    });
    match hinted {
        Some((found, before)) if 4 * matched(&found.1) >= 3 * before => found,
        hinted => {
            let predicted = coarse_prediction(a, b, settings);
            let field = match_field(a, b, points, |_| predicted, settings);
            let searched = (PairHint::of(&field), field);
            match hinted {
                Some((found, _)) if matched(&found.1) > matched(&searched.0) => found,
                _ => (searched.1, searched.0),
            }
        }
    }
}

/// The observations between frames `frame_a` and `frame_b` (0-based) of `clip`,
/// whose pictures are `a` and `b` and lenses `lens_a` and `lens_b`: templates
/// at `points`, searched around the previous pair's displacement (`hint`,
/// when it still holds); with the hint for the next pair.
pub fn observe_pair(
    times: &FrameTimes<'_>,
    stabilization: &Stabilization,
    (frame_a, a, lens_a): (usize, &Prepared, &Lens),
    (frame_b, b, lens_b): (usize, &Prepared, &Lens),
    points: &[[usize; 2]],
    hint: Option<&PairHint>,
    settings: &Settings,
) -> Result<(Vec<Observation>, Option<PairHint>), VerifyError> {
    let (field, next_hint) = predicted_field(a, b, points, hint, settings);
    let mut out = Vec::new();
    let meta = |n: usize| times.clip.frame(n).ok_or(VerifyError::NoFrame(n + 1));
    let (meta_a, meta_b) = (meta(frame_a)?, meta(frame_b)?);
    for f in field {
        let Ok(m) = f.result else { continue };
        let seen_b = [
            m.point[0] + m.displacement[0],
            m.point[1] + m.displacement[1],
        ];
        let (time_a_us, time_b_us) = (
            times.time_us(frame_a, m.point)?,
            times.time_us(frame_b, seen_b)?,
        );
        let centre = |lens: &Lens| [lens.k.cx, lens.k.cy];
        let (point_a, _) = stabilization.remove(meta_a, m.point, time_a_us, centre(lens_a));
        let (point_b, [cos, sin]) = stabilization.remove(meta_b, seen_b, time_b_us, centre(lens_b));
        let Some(ray) = lens_a.unproject_px(point_a) else {
            continue;
        };
        let norm = (ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]).sqrt();
        // The covariance turned with the point: R Σ Rᵀ.
        let [[xx, xy], [_, yy]] = m.covariance;
        let covariance = [
            [
                cos * cos * xx - 2.0 * cos * sin * xy + sin * sin * yy,
                cos * sin * (xx - yy) + (cos * cos - sin * sin) * xy,
            ],
            [
                cos * sin * (xx - yy) + (cos * cos - sin * sin) * xy,
                sin * sin * xx + 2.0 * cos * sin * xy + cos * cos * yy,
            ],
        ];
        out.push(Observation {
            frame_a,
            frame_b,
            point_a,
            point_b,
            covariance,
            ray_a: ray.map(|v| v / norm),
            time_a_us,
            time_b_us,
            readout_fraction: [times.fraction(m.point), times.fraction(seen_b)],
            seen: [m.point, seen_b],
            frame_size: [times.size.0, times.size.1],
            declared_readout_us: [
                meta_a.end_timestamp_us - meta_a.start_timestamp_us,
                meta_b.end_timestamp_us - meta_b.start_timestamp_us,
            ],
            px_per_nm: [
                stabilization.px_per_nm(meta_a),
                stabilization.px_per_nm(meta_b),
            ],
        });
    }
    Ok((out, next_hint))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_readout_fraction_follows_the_direction() {
        use ReadoutDirection as D;
        let p = [99.0, 30.0];
        assert_eq!(readout_fraction(D::TopToBottom, p, 100, 61), 0.5);
        assert_eq!(readout_fraction(D::BottomToTop, p, 100, 61), 0.5);
        assert_eq!(readout_fraction(D::LeftToRight, p, 100, 61), 1.0);
        assert_eq!(readout_fraction(D::RightToLeft, p, 100, 61), 0.0);
        assert_eq!(readout_fraction(D::TopToBottom, [0.0, 0.0], 1, 1), 0.0);
    }

    #[test]
    fn a_row_is_exposed_half_an_exposure_before_it_is_read() {
        let frame = FrameMetadata {
            start_timestamp_us: 1000.0,
            end_timestamp_us: 9000.0,
            ..FrameMetadata::default()
        };
        assert_eq!(exposure_time_us(&frame, 2000.0, 0.25), 2000.0);
    }
}
