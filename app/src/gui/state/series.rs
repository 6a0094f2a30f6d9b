//! The timelines' data model: every stream of a clip as plots of series
//! (gyro, accelerometer, quaternions or Euler angles, OIS/IBIS in nm or px,
//! per-frame settings, GPS), each series with its min/max pyramid, prepared
//! once per file; and how a transform renames a plot and its unit.

use std::sync::Arc;

use gyrolens_core::clip::Clip;
use gyrolens_core::timeline::{
    Pyramid, derivative_per_s, envelope_polyline, euler_deg, integral_s, reduce_min_max,
    shift_nm_to_px, shift_px_unavailable,
};

use crate::gui::state::settings::{Settings, Transform};

/// One line of a plot.
pub struct Series {
    /// Legend name.
    pub name: &'static str,
    /// Sample times, µs.
    pub time_us: Arc<Vec<f64>>,
    /// Values.
    pub values: Vec<f32>,
    pyramid: Pyramid,
}

impl Series {
    /// A series of `values` at `time_us`, with its pyramid built.
    pub fn new(name: &'static str, time_us: &Arc<Vec<f64>>, values: Vec<f32>) -> Self {
        let pyramid = Pyramid::build(time_us, &values);
        Self {
            name,
            time_us: time_us.clone(),
            values,
            pyramid,
        }
    }

    /// A series made by an expression (named by the expression where drawn).
    pub fn derived(time_us: Vec<f64>, values: Vec<f32>) -> Self {
        Self::new("derived", &Arc::new(time_us), values)
    }

    /// The (time µs, value) polyline to draw for `[t0, t1]` on `columns` pixel columns.
    pub fn polyline(&self, t0: f64, t1: f64, columns: usize) -> Vec<[f64; 2]> {
        let reduced = self
            .pyramid
            .reduce(t0, t1, columns)
            .unwrap_or_else(|| reduce_min_max(&self.time_us, &self.values, t0, t1, columns));
        envelope_polyline(&reduced)
    }

    /// The samples (time µs, value) within `[t0, t1]`.
    pub fn samples_between(&self, t0: f64, t1: f64) -> Vec<(f64, f64)> {
        let from = self.time_us.partition_point(|&t| t < t0);
        let to = self.time_us.partition_point(|&t| t <= t1);
        (from..to.max(from))
            .map(|k| (self.time_us[k], f64::from(self.values[k])))
            .collect()
    }

    /// The samples within `[t0, t1]` and one either side (so that lines
    /// and steps reach the window's edges).
    pub fn samples_around(&self, t0: f64, t1: f64) -> Vec<(f64, f64)> {
        let from = self.time_us.partition_point(|&t| t < t0).saturating_sub(1);
        let to = (self.time_us.partition_point(|&t| t <= t1) + 1).min(self.time_us.len());
        (from..to.max(from))
            .map(|k| (self.time_us[k], f64::from(self.values[k])))
            .collect()
    }

    /// The sample nearest `t` µs (time, value), `None` when there are none.
    pub fn nearest(&self, t: f64) -> Option<(f64, f64)> {
        let k = self.time_us.partition_point(|&s| s < t);
        [k.checked_sub(1), Some(k)]
            .into_iter()
            .flatten()
            .filter(|&k| k < self.time_us.len())
            .min_by(|&a, &b| {
                (self.time_us[a] - t)
                    .abs()
                    .total_cmp(&(self.time_us[b] - t).abs())
            })
            .map(|k| (self.time_us[k], f64::from(self.values[k])))
    }

    /// The sample in force at `t` µs on a plot of steps (the last at or
    /// before it), or the first when `t` is before them all.
    pub fn held(&self, t: f64) -> Option<(f64, f64)> {
        let k = self.time_us.partition_point(|&s| s <= t).saturating_sub(1);
        let v = self.values.get(k)?;
        Some((self.time_us[k], f64::from(*v)))
    }

    /// This series differentiated or integrated.
    pub fn transformed(&self, t: Transform) -> Series {
        let values = match t {
            Transform::None => self.values.clone(),
            Transform::Derivative => derivative_per_s(&self.time_us, &self.values),
            Transform::Integral => integral_s(&self.time_us, &self.values),
        };
        Series::new(self.name, &self.time_us, values)
    }
}

/// When a plot is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// Always.
    Always,
    /// Only with quaternions as components / as Euler angles.
    Quaternion { euler: bool },
    /// Only with shifts in nm / in px.
    Shift { px: bool },
}

/// One plot: its id, title, unit and lines.
pub struct PlotData {
    /// Stable id (settings key).
    pub id: &'static str,
    /// Title shown above it and in the Plots menu.
    pub title: &'static str,
    /// Unit of the y axis.
    pub unit: &'static str,
    /// When it is shown.
    pub variant: Variant,
    /// The lines.
    pub series: Vec<Series>,
    /// Why the plot has no lines although its stream has data (shifts in
    /// pixels without the pixel pitch).
    pub note: Option<String>,
    /// Whether each value holds until the next (settings a frame carries,
    /// drawn as steps rather than slopes between frames).
    pub steps: bool,
}

fn column<T>(values: &[T], f: impl Fn(&T) -> f32) -> Vec<f32> {
    values.iter().map(f).collect()
}

impl PlotData {
    fn new(
        id: &'static str,
        title: &'static str,
        unit: &'static str,
        variant: Variant,
        series: Vec<Series>,
    ) -> Self {
        Self {
            id,
            title,
            unit,
            variant,
            series,
            note: None,
            steps: false,
        }
    }

    /// This plot drawn as steps: each value holds until the next.
    fn stepwise(mut self) -> Self {
        self.steps = true;
        self
    }

    /// This plot, explained by `note` when it has no data to draw.
    fn noted(mut self, note: Option<String>) -> Self {
        let empty = !self
            .series
            .iter()
            .any(|s| s.values.iter().any(|v| v.is_finite()));
        if empty {
            self.note = note;
        }
        self
    }

    /// Every plot a clip can have (streams it lacks give plots without data, which are left out).
    pub fn all(clip: &Clip) -> Vec<PlotData> {
        let s = &clip.streams;
        let t = |times: &[f64]| Arc::new(times.to_vec());
        let (ti, tq, to, tb, te, tg, ts) = (
            t(&s.imu.time_us),
            t(&s.quaternions.time_us),
            t(&s.ois.time_us),
            t(&s.ibis.time_us),
            t(&s.eis.time_us),
            t(&s.gps.time_us),
            t(&s.settings.time_us),
        );
        let imu = &s.imu.values;
        let q = &s.quaternions.values;
        let euler: Vec<[f32; 3]> = q.iter().map(|q| euler_deg(*q)).collect();
        // Pixel conversion of OIS/IBIS per the spec: frame size, crop and pixel pitch.
        let header = clip.header();
        let frame_size = header
            .and_then(|h| h.clip.as_ref())
            .map(|c| (f64::from(c.frame_width), f64::from(c.frame_height)));
        let pitch = header
            .and_then(|h| h.camera.as_ref())
            .map(|c| (f64::from(c.pixel_pitch_x_nm), f64::from(c.pixel_pitch_y_nm)));
        let crop_of = |frame: u32| {
            let c = s
                .settings
                .values
                .get(frame as usize)
                .map(|v| v.crop_px)
                .unwrap_or([f32::NAN; 4]);
            (f64::from(c[2]), f64::from(c[3]))
        };
        let to_px = |shift: [f32; 2], frame: u32| match (frame_size, pitch) {
            (Some((w, h)), Some((px, py))) if px > 0.0 && py > 0.0 => {
                let (cw, ch) = crop_of(frame);
                [
                    shift_nm_to_px(shift[0], w, cw, px),
                    shift_nm_to_px(shift[1], h, ch, py),
                ]
            }
            _ => [f32::NAN; 2],
        };
        let ois_px: Vec<[f32; 2]> = s
            .ois
            .values
            .iter()
            .zip(&s.ois.frame)
            .map(|(v, f)| to_px(*v, *f))
            .collect();
        let ibis_px: Vec<[f32; 2]> = s
            .ibis
            .values
            .iter()
            .zip(&s.ibis.frame)
            .map(|(v, f)| to_px(v.shift_nm, *f))
            .collect();
        // Why a stream with shifts (`recorded`) shows none in pixels.
        let unavailable = shift_px_unavailable(header);
        let no_px = |recorded: bool| {
            recorded
                .then(|| unavailable.as_ref().map(|why| format!("not shown in pixels: {why}; switch the shifts to nm (Plots menu) to see them")))
                .flatten()
        };
        let set = &s.settings.values;
        let gps = &s.gps.values;
        let eis = &s.eis.values;
        let plots = vec![
            PlotData::new(
                "gyro",
                "Gyroscope",
                "deg/s",
                Variant::Always,
                vec![
                    Series::new("x", &ti, column(imu, |v| v.gyro_dps[0])),
                    Series::new("y", &ti, column(imu, |v| v.gyro_dps[1])),
                    Series::new("z", &ti, column(imu, |v| v.gyro_dps[2])),
                ],
            ),
            PlotData::new(
                "accel",
                "Accelerometer",
                "m/s²",
                Variant::Always,
                vec![
                    Series::new("x", &ti, column(imu, |v| v.accel_mps2[0])),
                    Series::new("y", &ti, column(imu, |v| v.accel_mps2[1])),
                    Series::new("z", &ti, column(imu, |v| v.accel_mps2[2])),
                ],
            ),
            PlotData::new(
                "mag",
                "Magnetometer",
                "µT",
                Variant::Always,
                vec![
                    Series::new("x", &ti, column(imu, |v| v.mag_ut[0])),
                    Series::new("y", &ti, column(imu, |v| v.mag_ut[1])),
                    Series::new("z", &ti, column(imu, |v| v.mag_ut[2])),
                ],
            ),
            PlotData::new(
                "quaternions",
                "Quaternions",
                "component",
                Variant::Quaternion { euler: false },
                vec![
                    Series::new("w", &tq, column(q, |v| v[0])),
                    Series::new("x", &tq, column(q, |v| v[1])),
                    Series::new("y", &tq, column(q, |v| v[2])),
                    Series::new("z", &tq, column(q, |v| v[3])),
                ],
            ),
            PlotData::new(
                "euler",
                "Orientation (Euler)",
                "deg",
                Variant::Quaternion { euler: true },
                vec![
                    Series::new("roll", &tq, column(&euler, |v| v[0])),
                    Series::new("pitch", &tq, column(&euler, |v| v[1])),
                    Series::new("yaw", &tq, column(&euler, |v| v[2])),
                ],
            ),
            PlotData::new(
                "ois",
                "OIS shift",
                "nm",
                Variant::Shift { px: false },
                vec![
                    Series::new("x", &to, column(&s.ois.values, |v| v[0])),
                    Series::new("y", &to, column(&s.ois.values, |v| v[1])),
                ],
            ),
            PlotData::new(
                "ois_px",
                "OIS shift (px)",
                "px",
                Variant::Shift { px: true },
                vec![
                    Series::new("x", &to, column(&ois_px, |v| v[0])),
                    Series::new("y", &to, column(&ois_px, |v| v[1])),
                ],
            )
            .noted(no_px(!s.ois.values.is_empty())),
            PlotData::new(
                "ibis",
                "IBIS shift",
                "nm",
                Variant::Shift { px: false },
                vec![
                    Series::new("x", &tb, column(&s.ibis.values, |v| v.shift_nm[0])),
                    Series::new("y", &tb, column(&s.ibis.values, |v| v.shift_nm[1])),
                ],
            ),
            PlotData::new(
                "ibis_px",
                "IBIS shift (px)",
                "px",
                Variant::Shift { px: true },
                vec![
                    Series::new("x", &tb, column(&ibis_px, |v| v[0])),
                    Series::new("y", &tb, column(&ibis_px, |v| v[1])),
                ],
            )
            .noted(no_px(!s.ibis.values.is_empty())),
            PlotData::new(
                "ibis_roll",
                "IBIS roll",
                "deg",
                Variant::Always,
                vec![Series::new(
                    "roll",
                    &tb,
                    column(&s.ibis.values, |v| v.roll_deg),
                )],
            ),
            PlotData::new(
                "eis",
                "EIS",
                "quaternion / px",
                Variant::Always,
                vec![
                    Series::new("q w", &te, column(eis, |v| v.quat_wxyz[0])),
                    Series::new("q x", &te, column(eis, |v| v.quat_wxyz[1])),
                    Series::new("q y", &te, column(eis, |v| v.quat_wxyz[2])),
                    Series::new("q z", &te, column(eis, |v| v.quat_wxyz[3])),
                    Series::new("mesh dx", &te, column(eis, |v| v.mesh_mean_shift_px[0])),
                    Series::new("mesh dy", &te, column(eis, |v| v.mesh_mean_shift_px[1])),
                ],
            ),
            PlotData::new(
                "iso",
                "ISO",
                "ISO",
                Variant::Always,
                vec![Series::new("ISO", &ts, column(set, |v| v.iso))],
            )
            .stepwise(),
            PlotData::new(
                "exposure",
                "Exposure",
                "µs",
                Variant::Always,
                vec![Series::new(
                    "exposure",
                    &ts,
                    column(set, |v| v.exposure_us as f32),
                )],
            )
            .stepwise(),
            PlotData::new(
                "white_balance",
                "White balance",
                "K",
                Variant::Always,
                vec![Series::new("WB", &ts, column(set, |v| v.white_balance_k))],
            )
            .stepwise(),
            PlotData::new(
                "focal_length",
                "Focal length",
                "mm",
                Variant::Always,
                vec![Series::new(
                    "focal length",
                    &ts,
                    column(set, |v| v.focal_length_mm),
                )],
            )
            .stepwise(),
            PlotData::new(
                "focus",
                "Focus distance",
                "mm",
                Variant::Always,
                vec![Series::new(
                    "focus",
                    &ts,
                    column(set, |v| v.focus_distance_mm),
                )],
            )
            .stepwise(),
            PlotData::new(
                "zoom",
                "Digital zoom",
                "ratio",
                Variant::Always,
                vec![Series::new("zoom", &ts, column(set, |v| v.digital_zoom))],
            )
            .stepwise(),
            PlotData::new(
                "crop",
                "Crop",
                "sensor px",
                Variant::Always,
                vec![
                    Series::new("x", &ts, column(set, |v| v.crop_px[0])),
                    Series::new("y", &ts, column(set, |v| v.crop_px[1])),
                    Series::new("width", &ts, column(set, |v| v.crop_px[2])),
                    Series::new("height", &ts, column(set, |v| v.crop_px[3])),
                ],
            ),
            PlotData::new(
                "gps_speed",
                "GPS speed",
                "m/s",
                Variant::Always,
                vec![Series::new("speed", &tg, column(gps, |v| v.speed_mps))],
            ),
            PlotData::new(
                "gps_altitude",
                "GPS altitude",
                "m",
                Variant::Always,
                vec![Series::new("altitude", &tg, column(gps, |v| v.altitude_m))],
            ),
        ];
        plots
            .into_iter()
            .filter(|p| {
                p.note.is_some()
                    || p.series
                        .iter()
                        .any(|s| s.values.iter().any(|v| v.is_finite()))
            })
            .collect()
    }

    /// Whether the plot shows under the current settings.
    pub fn applies(&self, settings: &Settings) -> bool {
        match self.variant {
            Variant::Always => true,
            Variant::Quaternion { euler } => euler == settings.euler,
            Variant::Shift { px } => px == settings.shifts_in_px,
        }
    }
}

/// A plot's title with its transform: "Gyroscope, derivative".
pub fn transformed_title(title: &str, transform: Transform) -> String {
    match transform {
        Transform::None => title.to_owned(),
        Transform::Derivative => format!("{title}, derivative"),
        Transform::Integral => format!("{title}, integral"),
    }
}

/// A unit with its transform: the integral of deg/s is deg, the derivative
/// of deg/s is deg/s², of nm is nm/s.
pub fn transformed_unit(unit: &str, transform: Transform) -> String {
    if let Some(base) = unit.strip_suffix("/s²") {
        return match transform {
            Transform::None => unit.to_owned(),
            Transform::Integral => format!("{base}/s"),
            Transform::Derivative => format!("{base}/s³"),
        };
    }
    let per_second = unit.strip_suffix("/s");
    match (transform, per_second) {
        (Transform::None, _) => unit.to_owned(),
        (Transform::Integral, Some(base)) => base.trim_end().to_owned(),
        (Transform::Integral, None) => format!("{unit}·s"),
        (Transform::Derivative, Some(base)) => format!("{base}/s²"),
        (Transform::Derivative, None) => format!("{unit}/s"),
    }
}
