//! The telemetry streams laid out as contiguous arrays for plotting and math.
//!
//! Times are camera-clock microseconds. An entry without `sample_timestamp_us`
//! (the single-entry case, which "applies to the whole frame") is placed at the
//! middle of its frame's readout, and `timestamp_given` says so.

use serde::Serialize;

use crate::camera::timing::exposure_us;
use crate::schema::header::ClipMetadata;
use crate::schema::{FrameMetadata, eis_data, lens_data};

/// One stream: parallel arrays of time, source frame, and value.
#[derive(Debug, Clone, Serialize)]
pub struct Series<T> {
    /// Sample time in camera-clock µs.
    pub time_us: Vec<f64>,
    /// 0-based index of the frame (telemetry sample) the entry came from.
    pub frame: Vec<u32>,
    /// Index of the entry within its frame's repeated field.
    pub entry: Vec<u32>,
    /// Whether the entry carried its own `sample_timestamp_us`.
    pub timestamp_given: Vec<bool>,
    /// The values.
    pub values: Vec<T>,
}

impl<T> Default for Series<T> {
    fn default() -> Self {
        Self {
            time_us: Vec::new(),
            frame: Vec::new(),
            entry: Vec::new(),
            timestamp_given: Vec::new(),
            values: Vec::new(),
        }
    }
}

impl<T> Series<T> {
    /// An empty series with room for `n` samples.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            time_us: Vec::with_capacity(n),
            frame: Vec::with_capacity(n),
            entry: Vec::with_capacity(n),
            timestamp_given: Vec::with_capacity(n),
            values: Vec::with_capacity(n),
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the stream is empty.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    fn push(&mut self, time: Option<f64>, fallback_us: f64, frame: u32, entry: usize, value: T) {
        self.time_us.push(time.unwrap_or(fallback_us));
        self.timestamp_given.push(time.is_some());
        self.frame.push(frame);
        self.entry.push(entry as u32);
        self.values.push(value);
    }

    /// Sample rate in Hz from the median interval between stamped samples:
    /// robust to gaps and dropped samples, unlike the mean rate.
    pub fn median_rate_hz(&self) -> Option<f64> {
        let mut dt: Vec<f64> = self
            .time_us
            .iter()
            .zip(&self.timestamp_given)
            .filter_map(|(t, given)| given.then_some(*t))
            .collect::<Vec<f64>>()
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .collect();
        if dt.is_empty() {
            return None;
        }
        let mid = dt.len() / 2;
        let (_, m, _) = dt.select_nth_unstable_by(mid, f64::total_cmp);
        Some(1e6 / *m)
    }

    /// Mean sample rate in Hz over the samples that carry their own timestamps.
    pub fn measured_rate_hz(&self) -> Option<f64> {
        let stamped: Vec<f64> = self
            .time_us
            .iter()
            .zip(&self.timestamp_given)
            .filter_map(|(t, given)| given.then_some(*t))
            .collect();
        let (first, last) = (stamped.first()?, stamped.last()?);
        let span = last - first;
        (stamped.len() > 1 && span > 0.0).then(|| (stamped.len() - 1) as f64 * 1e6 / span)
    }
}

/// One raw IMU sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ImuValue {
    /// Gyroscope x, y, z in deg/s.
    pub gyro_dps: [f32; 3],
    /// Accelerometer x, y, z in m/s².
    pub accel_mps2: [f32; 3],
    /// Magnetometer x, y, z in µT; NaN where absent.
    pub mag_ut: [f32; 3],
}

/// One IBIS sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IbisValue {
    /// Image-content shift x, y in nm.
    pub shift_nm: [f32; 2],
    /// Roll about the optical axis in degrees.
    pub roll_deg: f32,
}

/// Which EIS variant an entry carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EisKind {
    /// No variant set.
    Missing,
    /// A rotation quaternion.
    Quaternion,
    /// A mesh warp.
    MeshWarp,
    /// A 4×4 matrix.
    Matrix4x4,
}

impl EisKind {
    /// The variant's name, as exports write it.
    pub fn name(self) -> &'static str {
        match self {
            EisKind::Missing => "missing",
            EisKind::Quaternion => "quaternion",
            EisKind::MeshWarp => "mesh_warp",
            EisKind::Matrix4x4 => "matrix_4x4",
        }
    }
}

/// What is plottable of one EIS entry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EisValue {
    /// The variant.
    pub kind: EisKind,
    /// w, x, y, z for the quaternion variant; NaN otherwise.
    pub quat_wxyz: [f32; 4],
    /// Mean displacement of the mesh anchors in sensor pixels; NaN otherwise.
    pub mesh_mean_shift_px: [f32; 2],
}

/// One GPS fix.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GpsValue {
    /// WGS-84 latitude in degrees.
    pub latitude_deg: f64,
    /// WGS-84 longitude in degrees.
    pub longitude_deg: f64,
    /// Altitude in m; NaN where absent.
    pub altitude_m: f32,
    /// Ground speed in m/s; NaN where absent.
    pub speed_mps: f32,
    /// Course in degrees from true north; NaN where absent.
    pub track_deg: f32,
    /// Whether the receiver had a fix.
    pub is_acquired: bool,
    /// Unix time of the fix in s; NaN where absent.
    pub unix_time_s: f64,
}

/// One lens entry, summarized.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LensValue {
    /// Focal length in mm; NaN where absent.
    pub focal_length_mm: f32,
    /// Aperture f-number; NaN where absent.
    pub f_number: f32,
    /// Focus distance in mm; NaN where absent.
    pub focus_distance_mm: f32,
    /// fx, fy from the intrinsic matrix in px; NaN where absent.
    pub focal_px: [f32; 2],
    /// Distortion model name, or "none set".
    pub model: &'static str,
}

/// Per-frame camera settings; NaN where a field is absent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameSettings {
    /// ISO.
    pub iso: f32,
    /// Exposure in µs, resolved with the spec's precedence.
    pub exposure_us: f64,
    /// Shutter speed as a fraction of a second (numerator / denominator).
    pub shutter_speed_s: f64,
    /// Shutter angle in degrees.
    pub shutter_angle_deg: f32,
    /// White balance in kelvin.
    pub white_balance_k: f32,
    /// White balance tint.
    pub white_balance_tint: f32,
    /// Digital zoom ratio.
    pub digital_zoom: f32,
    /// Crop x, y, width, height in sensor px.
    pub crop_px: [f32; 4],
    /// Focal length of the frame's first lens entry in mm.
    pub focal_length_mm: f32,
    /// Focus distance of the frame's first lens entry in mm.
    pub focus_distance_mm: f32,
}

/// Every stream of a clip.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Streams {
    /// Raw IMU.
    pub imu: Series<ImuValue>,
    /// Fused orientation, w, x, y, z.
    pub quaternions: Series<[f32; 4]>,
    /// Lens OIS image shift x, y in nm.
    pub ois: Series<[f32; 2]>,
    /// IBIS shift and roll.
    pub ibis: Series<IbisValue>,
    /// EIS entries.
    pub eis: Series<EisValue>,
    /// GPS fixes.
    pub gps: Series<GpsValue>,
    /// Lens entries.
    pub lens: Series<LensValue>,
    /// One entry per frame, at the frame's start timestamp.
    pub settings: Series<FrameSettings>,
}

const NAN3: [f32; 3] = [f32::NAN; 3];

fn opt(v: Option<f32>) -> f32 {
    v.unwrap_or(f32::NAN)
}

/// The name of a distortion model variant ("none set" without one).
pub fn model_name(distortion: Option<&lens_data::Distortion>) -> &'static str {
    distortion.map_or("none set", crate::lens::model_name)
}

impl Streams {
    /// Empty streams with exactly the room the given frames need.
    pub fn with_capacity_for(frames: &[&FrameMetadata]) -> Self {
        let count = |f: fn(&FrameMetadata) -> usize| frames.iter().map(|m| f(m)).sum::<usize>();
        Self {
            imu: Series::with_capacity(count(|f| f.imu.len())),
            quaternions: Series::with_capacity(count(|f| f.quaternions.len())),
            ois: Series::with_capacity(count(|f| f.ois.len())),
            ibis: Series::with_capacity(count(|f| f.ibis.len())),
            eis: Series::with_capacity(count(|f| f.eis.len())),
            gps: Series::with_capacity(count(|f| f.gps.len())),
            lens: Series::with_capacity(count(|f| f.lens.len())),
            settings: Series::with_capacity(frames.len()),
        }
    }

    /// Appends every entry of one frame's metadata.
    pub fn push_frame(&mut self, index: u32, frame: &FrameMetadata, clip: Option<&ClipMetadata>) {
        let mid = (frame.start_timestamp_us + frame.end_timestamp_us) / 2.0;
        for (i, s) in frame.imu.iter().enumerate() {
            let mag_ut = match (s.magnetometer_x, s.magnetometer_y, s.magnetometer_z) {
                (None, None, None) => NAN3,
                (x, y, z) => [opt(x), opt(y), opt(z)],
            };
            let value = ImuValue {
                gyro_dps: [s.gyroscope_x, s.gyroscope_y, s.gyroscope_z],
                accel_mps2: [s.accelerometer_x, s.accelerometer_y, s.accelerometer_z],
                mag_ut,
            };
            self.imu.push(s.sample_timestamp_us, mid, index, i, value);
        }
        for (i, q) in frame.quaternions.iter().enumerate() {
            let wxyz = q.quat.map_or([f32::NAN; 4], |q| [q.w, q.x, q.y, q.z]);
            self.quaternions
                .push(q.sample_timestamp_us, mid, index, i, wxyz);
        }
        for (i, s) in frame.ois.iter().enumerate() {
            self.ois.push(
                s.sample_timestamp_us,
                mid,
                index,
                i,
                [s.shift_x_nm, s.shift_y_nm],
            );
        }
        for (i, s) in frame.ibis.iter().enumerate() {
            let value = IbisValue {
                shift_nm: [s.shift_x_nm, s.shift_y_nm],
                roll_deg: s.roll_angle_degrees,
            };
            self.ibis.push(s.sample_timestamp_us, mid, index, i, value);
        }
        for (i, e) in frame.eis.iter().enumerate() {
            self.eis.push(
                e.sample_timestamp_us,
                mid,
                index,
                i,
                eis_value(e.data.as_ref()),
            );
        }
        for (i, g) in frame.gps.iter().enumerate() {
            let value = GpsValue {
                latitude_deg: g.latitude_degrees,
                longitude_deg: g.longitude_degrees,
                altitude_m: opt(g.altitude_m),
                speed_mps: opt(g.speed_mps),
                track_deg: opt(g.track_degrees),
                is_acquired: g.is_acquired,
                unix_time_s: g.unix_timestamp_s.unwrap_or(f64::NAN),
            };
            self.gps.push(g.sample_timestamp_us, mid, index, i, value);
        }
        for (i, l) in frame.lens.iter().enumerate() {
            let m = &l.camera_intrinsic_matrix;
            let focal_px = if m.len() == 9 {
                [m[0], m[4]]
            } else {
                [f32::NAN; 2]
            };
            let value = LensValue {
                focal_length_mm: opt(l.focal_length_mm),
                f_number: opt(l.f_number),
                focus_distance_mm: opt(l.focus_distance_mm),
                focal_px,
                model: model_name(l.distortion.as_ref()),
            };
            self.lens.push(l.sample_timestamp_us, mid, index, i, value);
        }
        let first_lens = frame.lens.first();
        let shutter_speed_s = match (
            frame.shutter_speed_numerator,
            frame.shutter_speed_denominator,
        ) {
            (Some(n), Some(d)) if d != 0 => f64::from(n) / f64::from(d),
            _ => f64::NAN,
        };
        let crop = [
            frame.crop_x,
            frame.crop_y,
            frame.crop_width,
            frame.crop_height,
        ];
        let settings = FrameSettings {
            iso: frame.iso.map_or(f32::NAN, |v| v as f32),
            exposure_us: exposure_us(frame, clip).map_or(f64::NAN, |(t, _)| t),
            shutter_speed_s,
            shutter_angle_deg: opt(frame.shutter_angle_degrees),
            white_balance_k: frame.white_balance_kelvin.map_or(f32::NAN, |v| v as f32),
            white_balance_tint: opt(frame.white_balance_tint),
            digital_zoom: opt(frame.digital_zoom_ratio),
            crop_px: crop.map(opt),
            focal_length_mm: opt(first_lens.and_then(|l| l.focal_length_mm)),
            focus_distance_mm: opt(first_lens.and_then(|l| l.focus_distance_mm)),
        };
        self.settings
            .push(Some(frame.start_timestamp_us), mid, index, 0, settings);
    }
}

fn eis_value(data: Option<&eis_data::Data>) -> EisValue {
    let mut value = EisValue {
        kind: EisKind::Missing,
        quat_wxyz: [f32::NAN; 4],
        mesh_mean_shift_px: [f32::NAN; 2],
    };
    match data {
        None => {}
        Some(eis_data::Data::Quaternion(q)) => {
            value.kind = EisKind::Quaternion;
            value.quat_wxyz = [q.w, q.x, q.y, q.z];
        }
        Some(eis_data::Data::Matrix4x4(_)) => value.kind = EisKind::Matrix4x4,
        Some(eis_data::Data::MeshWarp(mesh)) => {
            value.kind = EisKind::MeshWarp;
            value.mesh_mean_shift_px = mesh_mean_shift(mesh);
        }
    }
    value
}

/// Mean of (warped − anchor) over the mesh, per the MeshWarpData layout.
fn mesh_mean_shift(mesh: &crate::schema::MeshWarpData) -> [f32; 2] {
    let (gw, gh) = (mesh.grid_width as usize, mesh.grid_height as usize);
    let anchors = gw.checked_mul(gh).unwrap_or(0);
    if gw < 2 || gh < 2 || mesh.warped_xy.len() != anchors * 2 {
        return [f32::NAN; 2];
    }
    let mut sum = [0f64; 2];
    for j in 0..gh {
        for i in 0..gw {
            let k = j * gw + i;
            let ax = i as f64 * f64::from(mesh.region_width) / (gw - 1) as f64;
            let ay = j as f64 * f64::from(mesh.region_height) / (gh - 1) as f64;
            sum[0] += f64::from(mesh.warped_xy[2 * k]) - ax;
            sum[1] += f64::from(mesh.warped_xy[2 * k + 1]) - ay;
        }
    }
    [
        (sum[0] / anchors as f64) as f32,
        (sum[1] / anchors as f64) as f32,
    ]
}
