//! Observations: a grid of templates of one frame matched in a later one, each
//! match's first point turned into a ray through the lens, and both points
//! given the time their row was exposed (the spec's row readout instant less
//! half the exposure, readout direction respected).

use crate::camera::error::CameraError;
use crate::camera::rows::FrameTimes;
use crate::camera::stabilizers::Stabilization;
use crate::camera::timing::readout_fraction;
use crate::dic::field::{FieldPoint, FieldSummary, grid_points, match_field};
use crate::dic::matcher::{Prepared, Settings};
use crate::lens::Lens;
use crate::schema::header::clip_metadata::ReadoutDirection;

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
    /// The clip lacks what the camera's model needs (header, frames, gyro, lens).
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The telemetry holds a value no camera could have recorded.
    #[error("{place}: {message}")]
    Unusable {
        /// Where (frame, field, sample).
        place: String,
        /// What is wrong with it.
        message: String,
    },
    /// A frame could not be decoded.
    #[error("frame {frame}: {message}")]
    Decode {
        /// The frame, 1-based.
        frame: usize,
        /// What went wrong.
        message: String,
    },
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
    let meta = |n: usize| times.frame(n);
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
            frame_size: [times.size().0, times.size().1],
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
