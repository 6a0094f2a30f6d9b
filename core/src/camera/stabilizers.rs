//! What OIS and IBIS did to the picture, from the clip's records: the image
//! content's displacement (px, the spec's unified sign convention) and the
//! IBIS roll at any time, read through a gain (scale and lag) so that a
//! record with a wrong sign, scale or clock can be tested.

use crate::clip::Clip;
use crate::schema::FrameMetadata;

/// How a stabilizer's record is read: the shift (and roll) actually applied
/// at `t` is `scale` × the record at `t + lag_us`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gain {
    /// The factor on the recorded values (1: as recorded; −1: sign reversed).
    pub scale: f64,
    /// How late the record is, µs (positive: a motion is stamped after it happened).
    pub lag_us: f64,
}

impl Gain {
    /// The record as it stands.
    pub const RECORDED: Gain = Gain {
        scale: 1.0,
        lag_us: 0.0,
    };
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
pub(crate) fn interpolate<const N: usize>(samples: &[(f64, [f64; N])], t: f64) -> [f64; N] {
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
    pub fn px_per_nm(&self, frame: &FrameMetadata) -> Option<[f64; 2]> {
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

    /// The largest image shift (px) the OIS and the IBIS records make at
    /// any of `points`: (time µs, image px per sensor nm there).
    pub fn largest_shift(&self, points: &[(f64, Option<[f64; 2]>)]) -> (f64, f64) {
        let shift = |samples: &[(f64, [f64; 3])], &(t, px_per_nm): &(f64, Option<[f64; 2]>)| {
            let Some(scale) = px_per_nm else {
                return 0.0;
            };
            let v = interpolate(samples, t);
            (v[0] * scale[0]).hypot(v[1] * scale[1])
        };
        let ois: Vec<(f64, [f64; 3])> = self
            .ois_nm
            .iter()
            .map(|&(t, [x, y])| (t, [x, y, 0.0]))
            .collect();
        points.iter().fold((0.0f64, 0.0f64), |(o_max, i_max), o| {
            (o_max.max(shift(&ois, o)), i_max.max(shift(&self.ibis, o)))
        })
    }
}
