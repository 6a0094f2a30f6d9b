//! The truth JSON of a rendered clip: every true value it was made from and every
//! fault planted in its telemetry, so a measurement can be scored against it.

use serde::Serialize;

use super::Renderer;
use super::scene::SceneConfig;
use crate::synth::motion::MotionPreset;
use crate::synth::truth::Stabilizer;

/// The conventions the values below are stated in.
const CONVENTIONS: &str = "Camera axes are OpenCV's (x right, y down, z forward); the body frame \
is Gyroflow's (X up, Y left, Z back): camera = (-body_y, -body_x, -body_z). World: camera axes at \
the start, down = +y. quaternion_wxyz is the body's orientation in a body-style world (Hamilton, \
identity = level and looking forward), as the telemetry's quaternions are. OIS/IBIS shifts are \
image-content displacements (uv_source = uv_output + shift). IBIS roll turns the sensor \
counterclockwise seen from the lens (+z camera); content turns the other way. Times are on the \
camera clock, µs.";

/// The lens as it was used.
#[derive(Debug, Clone, Serialize)]
pub struct LensRecord {
    /// Gyroflow model id.
    pub model: &'static str,
    /// Coefficients in the proto's layout.
    pub coefficients: Vec<f64>,
    /// fx, fy, cx, cy, px (at the start, before any zoom).
    pub intrinsics: [f64; 4],
    /// Focal length, mm.
    pub focal_length_mm: Option<f64>,
    /// Image size the intrinsics are for.
    pub size: [u32; 2],
}

/// A stabilizer as it was used.
#[derive(Debug, Clone, Serialize)]
pub struct StabilizerRecord {
    /// Samples written per frame (plus two guards); 0 for none.
    pub samples_per_frame: usize,
    /// What it did.
    pub behaviour: Stabilizer,
}

/// A planted fault.
#[derive(Debug, Clone, Serialize)]
pub struct FaultRecord {
    /// The flag as given to `--fault`.
    pub flag: String,
    /// Its name.
    pub name: &'static str,
    /// Its value (empty for flags without one).
    pub value: String,
    /// What it changes in the telemetry.
    pub changes: &'static str,
}

/// One frame's true state at its centre of capture.
#[derive(Debug, Clone, Serialize)]
pub struct FrameRecord {
    /// 1-based frame number.
    pub frame: usize,
    /// `start + readout/2 − exposure/2`, µs.
    pub centre_us: f64,
    /// The body orientation (w, x, y, z).
    pub quaternion_wxyz: [f64; 4],
    /// fx, px (changes during a zoom).
    pub fx_px: f64,
}

/// Everything true about a rendered clip.
#[derive(Debug, Clone, Serialize)]
pub struct TruthRecord {
    /// Tool and version that made it.
    pub generator: String,
    /// The conventions of every value.
    pub conventions: &'static str,
    /// Frame size, px.
    pub size: [u32; 2],
    /// Frames.
    pub frames: usize,
    /// Frame rate, fps.
    pub fps: f64,
    /// Start of the first frame, µs.
    pub start_us: f64,
    /// True readout time, µs.
    pub readout_us: f64,
    /// True readout direction.
    pub readout_direction: String,
    /// Exposure time, µs.
    pub exposure_us: f64,
    /// Sub-samples per exposure.
    pub exposure_samples: u32,
    /// IMU rate, Hz.
    pub imu_rate_hz: f64,
    /// The orientation string that maps the file's raw IMU axes to the body.
    pub imu_orientation: String,
    /// The motion.
    pub motion: MotionPreset,
    /// Factor on the preset's translation.
    pub translation_scale: f64,
    /// The lens.
    pub lens: LensRecord,
    /// Focal-length zoom (from, to) over the middle half, if any.
    pub zoom: Option<(f64, f64)>,
    /// OIS.
    pub ois: StabilizerRecord,
    /// IBIS.
    pub ibis: StabilizerRecord,
    /// Sensor noise σ, levels.
    pub noise_sigma: f64,
    /// Brightness lost in the corners.
    pub vignetting: f64,
    /// The scene.
    pub scene: SceneConfig,
    /// Directions of the scene's marks (world, unit).
    pub marks: Vec<[f64; 3]>,
    /// Planted faults.
    pub faults: Vec<FaultRecord>,
    /// Each frame's true state.
    pub per_frame: Vec<FrameRecord>,
}

impl TruthRecord {
    /// The record of what `renderer` renders.
    pub fn of(renderer: &Renderer) -> Self {
        let cfg = renderer.config();
        let synth = &cfg.synth;
        let truth = renderer.truth();
        let lens = truth.base_lens();
        let p = lens.model.projection();
        Self {
            generator: format!("gyrolens {}", env!("CARGO_PKG_VERSION")),
            conventions: CONVENTIONS,
            size: [synth.width, synth.height],
            frames: synth.frames,
            fps: synth.fps,
            start_us: synth.start_us,
            readout_us: synth.readout_us,
            readout_direction: synth.readout_direction.as_str_name().to_string(),
            exposure_us: synth.exposure_us,
            exposure_samples: cfg.exposure_samples,
            imu_rate_hz: synth.imu_rate_hz,
            imu_orientation: synth.faults.imu_axes().to_string(),
            motion: synth.motion,
            translation_scale: synth.translation_scale,
            lens: LensRecord {
                model: p.profile_id(),
                coefficients: p.coefficients(),
                intrinsics: [lens.k.fx, lens.k.fy, lens.k.cx, lens.k.cy],
                focal_length_mm: lens.focal_length_mm,
                size: [lens.width, lens.height],
            },
            zoom: synth.zoom,
            ois: StabilizerRecord {
                samples_per_frame: synth.ois_per_frame,
                behaviour: synth.ois,
            },
            ibis: StabilizerRecord {
                samples_per_frame: synth.ibis_per_frame,
                behaviour: synth.ibis,
            },
            noise_sigma: cfg.noise_sigma,
            vignetting: cfg.vignetting,
            scene: cfg.scene.clone(),
            marks: renderer.scene().marks().to_vec(),
            faults: synth
                .faults
                .list()
                .iter()
                .map(|f| FaultRecord {
                    flag: f.to_string(),
                    name: f.name(),
                    value: f.value_text(),
                    changes: f.changes(),
                })
                .collect(),
            per_frame: (0..synth.frames)
                .map(|i| {
                    let centre_us =
                        truth.frame_start_us(i) + synth.readout_us / 2.0 - synth.exposure_us / 2.0;
                    FrameRecord {
                        frame: i + 1,
                        centre_us,
                        quaternion_wxyz: truth.body_quaternion(centre_us),
                        fx_px: truth.lens_at(i).k.fx,
                    }
                })
                .collect(),
        }
    }

    /// The record as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}
