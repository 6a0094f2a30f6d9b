//! Lens models: the seven distortion variants of `LensData.distortion` behind
//! one trait ([`Projection`]), the intrinsics that map normalized image points
//! to pixels, and the helpers the checker shares.

pub mod apply;
pub mod check;
pub mod diff;
pub mod export;
pub mod fisheye;
pub mod generic;
pub mod gyroflow;
pub mod lensfun;
pub mod library;
pub mod matching;
pub mod pinhole;
pub mod projection;
pub mod radial;
pub mod refit;
pub mod series;
pub mod source;
pub mod standard;
pub mod summary;
pub mod undistort;

pub use fisheye::Fisheye;
pub use generic::Generic;
pub use lensfun::{poly3::Poly3, poly5::Poly5, ptlens::PtLens};
pub use pinhole::Pinhole;
pub use projection::Projection;
pub use standard::Standard;

use crate::schema::lens_data::Distortion;
use crate::schema::{
    GenericPolynomial, LensData, LensFunPoly3, LensFunPoly5, LensFunPtLens, NoDistortion,
    OpenCvFisheye, OpenCvStandard,
};

/// Why lens data cannot be turned into a model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LensError {
    /// No distortion variant.
    #[error("no distortion model is set")]
    NoModel,
    /// The coefficient count does not fit the model.
    #[error("{model} takes {expected} coefficients, got {got}")]
    CoefficientCount {
        /// The model.
        model: &'static str,
        /// What it takes.
        expected: &'static str,
        /// What was given.
        got: usize,
    },
    /// The intrinsic matrix is unusable.
    #[error("camera intrinsic matrix: {0}")]
    Intrinsics(String),
    /// A model id that is not known.
    #[error("unknown distortion model {0:?}")]
    UnknownModel(String),
}

/// One of the seven distortion models.
#[derive(Debug, Clone, PartialEq)]
pub enum Model {
    /// `NoDistortion`.
    Pinhole(Pinhole),
    /// `OpenCVFisheye`.
    Fisheye(Fisheye),
    /// `OpenCVStandard`.
    Standard(Standard),
    /// `LensFunPoly3`.
    Poly3(Poly3),
    /// `LensFunPoly5`.
    Poly5(Poly5),
    /// `LensFunPTLens`.
    PtLens(PtLens),
    /// `GenericPolynomial`.
    Generic(Generic),
}

/// Most coefficients a GenericPolynomial has: Gyroflow reads at most 12.
pub const MAX_GENERIC_COEFFICIENTS: usize = 12;

fn exactly<const N: usize>(
    model: &'static str,
    expected: &'static str,
    c: &[f64],
) -> Result<[f64; N], LensError> {
    c.try_into().map_err(|_| LensError::CoefficientCount {
        model,
        expected,
        got: c.len(),
    })
}

impl Model {
    /// The model as its trait object.
    pub fn projection(&self) -> &dyn Projection {
        match self {
            Model::Pinhole(m) => m,
            Model::Fisheye(m) => m,
            Model::Standard(m) => m,
            Model::Poly3(m) => m,
            Model::Poly5(m) => m,
            Model::PtLens(m) => m,
            Model::Generic(m) => m,
        }
    }

    /// The model of a proto distortion variant, checking its coefficient count.
    pub fn from_distortion(d: &Distortion) -> Result<Self, LensError> {
        let c: Vec<f64> = coefficients(d).iter().map(|&v| f64::from(v)).collect();
        Self::from_parts(model_id(d), &c)
    }

    /// The model of a Gyroflow model id (`opencv_fisheye`, `opencv_standard`, `poly3`,
    /// `poly5`, `ptlens`, `generic_polynomial`, or `pinhole`) and its coefficients.
    pub fn from_parts(id: &str, c: &[f64]) -> Result<Self, LensError> {
        Ok(match id {
            "pinhole" => Model::Pinhole(Pinhole),
            "opencv_fisheye" => {
                Model::Fisheye(Fisheye::new(exactly::<4>("OpenCVFisheye", "exactly 4", c)?))
            }
            "opencv_standard" => {
                Model::Standard(Standard::new(c).ok_or(LensError::CoefficientCount {
                    model: "OpenCVStandard",
                    expected: "4, 5, 8, 12 or 14",
                    got: c.len(),
                })?)
            }
            "poly3" => Model::Poly3(Poly3::new(exactly::<1>("LensFunPoly3", "exactly 1", c)?[0])),
            "poly5" => Model::Poly5(Poly5::new(exactly::<2>("LensFunPoly5", "exactly 2", c)?)),
            "ptlens" => Model::PtLens(PtLens::new(exactly::<3>("LensFunPTLens", "exactly 3", c)?)),
            "generic_polynomial" if c.is_empty() || c.len() > MAX_GENERIC_COEFFICIENTS => {
                return Err(LensError::CoefficientCount {
                    model: "GenericPolynomial",
                    expected: "1 to 12 (as many as Gyroflow reads)",
                    got: c.len(),
                });
            }
            "generic_polynomial" => Model::Generic(Generic::new(c.to_vec())),
            other => return Err(LensError::UnknownModel(other.to_owned())),
        })
    }

    /// The proto distortion variant of this model.
    pub fn to_distortion(&self) -> Distortion {
        let c: Vec<f32> = self
            .projection()
            .coefficients()
            .iter()
            .map(|&v| v as f32)
            .collect();
        match self {
            Model::Pinhole(_) => Distortion::NoDistortion(NoDistortion {}),
            Model::Fisheye(_) => Distortion::OpencvFisheye(OpenCvFisheye { coefficients: c }),
            Model::Standard(_) => Distortion::OpencvStandard(OpenCvStandard { coefficients: c }),
            Model::Poly3(_) => Distortion::LensfunPoly3(LensFunPoly3 { coefficients: c }),
            Model::Poly5(_) => Distortion::LensfunPoly5(LensFunPoly5 { coefficients: c }),
            Model::PtLens(_) => Distortion::LensfunPtlens(LensFunPtLens { coefficients: c }),
            Model::Generic(_) => {
                Distortion::GenericPolynomial(GenericPolynomial { coefficients: c })
            }
        }
    }
}

/// The Gyroflow model ids [`Model::from_parts`] takes, every model once.
pub const MODEL_IDS: [&str; 7] = [
    "pinhole",
    "opencv_fisheye",
    "opencv_standard",
    "poly3",
    "poly5",
    "ptlens",
    "generic_polynomial",
];

/// The proto's name of a distortion variant ("OpenCVFisheye").
pub fn model_name(d: &Distortion) -> &'static str {
    match d {
        Distortion::NoDistortion(_) => "NoDistortion",
        Distortion::OpencvFisheye(_) => "OpenCVFisheye",
        Distortion::OpencvStandard(_) => "OpenCVStandard",
        Distortion::LensfunPoly3(_) => "LensFunPoly3",
        Distortion::LensfunPoly5(_) => "LensFunPoly5",
        Distortion::LensfunPtlens(_) => "LensFunPTLens",
        Distortion::GenericPolynomial(_) => "GenericPolynomial",
    }
}

/// The Gyroflow model id of a proto variant.
pub fn model_id(d: &Distortion) -> &'static str {
    match d {
        Distortion::NoDistortion(_) => "pinhole",
        Distortion::OpencvFisheye(_) => "opencv_fisheye",
        Distortion::OpencvStandard(_) => "opencv_standard",
        Distortion::LensfunPoly3(_) => "poly3",
        Distortion::LensfunPoly5(_) => "poly5",
        Distortion::LensfunPtlens(_) => "ptlens",
        Distortion::GenericPolynomial(_) => "generic_polynomial",
    }
}

/// Pixel focal lengths and principal point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Focal length along x, px.
    pub fx: f64,
    /// Focal length along y, px.
    pub fy: f64,
    /// Principal point x, px.
    pub cx: f64,
    /// Principal point y, px.
    pub cy: f64,
}

/// A lens: a model, its intrinsics, and the image size they apply to.
#[derive(Debug, Clone, PartialEq)]
pub struct Lens {
    /// The distortion model.
    pub model: Model,
    /// The intrinsics.
    pub k: Intrinsics,
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Physical focal length, mm, if known.
    pub focal_length_mm: Option<f64>,
}

impl Lens {
    /// A lens with square pixels of focal length `f_px` and its principal point
    /// at the centre of a `width × height` image.
    pub fn centred(
        model: Model,
        f_px: f64,
        width: u32,
        height: u32,
        focal_length_mm: Option<f64>,
    ) -> Self {
        Self {
            model,
            k: Intrinsics {
                fx: f_px,
                fy: f_px,
                cx: f64::from(width) / 2.0,
                cy: f64::from(height) / 2.0,
            },
            width,
            height,
            focal_length_mm,
        }
    }

    /// The lens of a proto `LensData` entry for a `width × height` frame.
    pub fn from_lens_data(lens: &LensData, width: u32, height: u32) -> Result<Self, LensError> {
        let [fx, fy, cx, cy] = intrinsics(lens).ok_or_else(|| {
            LensError::Intrinsics(format!(
                "{} values, expected 9",
                lens.camera_intrinsic_matrix.len()
            ))
        })?;
        if !(fx > 0.0 && fy > 0.0) {
            return Err(LensError::Intrinsics(format!(
                "fx = {fx}, fy = {fy}: both must be positive"
            )));
        }
        let model = Model::from_distortion(lens.distortion.as_ref().ok_or(LensError::NoModel)?)?;
        Ok(Self {
            model,
            k: Intrinsics { fx, fy, cx, cy },
            width,
            height,
            focal_length_mm: lens.focal_length_mm.map(f64::from),
        })
    }

    /// The same lens for an image of another size, as Gyroflow scales a
    /// profile calibrated at another resolution: by the same factor on both
    /// axes, an aspect change being a crop of the sensor about the centre
    /// (a 4:3 calibration on a 16:9 video loses rows at the top and bottom).
    /// With the same aspect this is the plain per-axis scale.
    pub fn scaled_to(&self, width: u32, height: u32) -> Lens {
        let (w0, h0) = (f64::from(self.width.max(1)), f64::from(self.height.max(1)));
        let (w, h) = (f64::from(width), f64::from(height));
        let (sx, sy) = (w / w0, h / h0);
        let same_aspect = (sx - sy).abs() <= 1e-9 * sx.max(sy);
        let (fx, fy, cx, cy) = if same_aspect {
            (
                self.k.fx * sx,
                self.k.fy * sy,
                self.k.cx * sx,
                self.k.cy * sy,
            )
        } else {
            // The video is the centre of the calibration frame scaled to cover it.
            let s = sx.max(sy);
            (
                self.k.fx * s,
                self.k.fy * s,
                self.k.cx * s - (w0 * s - w) / 2.0,
                self.k.cy * s - (h0 * s - h) / 2.0,
            )
        };
        Lens {
            k: Intrinsics { fx, fy, cx, cy },
            width,
            height,
            ..self.clone()
        }
    }

    /// Pixel of a ray, or `None` outside the model's field of view.
    pub fn project_px(&self, ray: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y] = self.model.projection().project(ray)?;
        Some([self.k.fx * x + self.k.cx, self.k.fy * y + self.k.cy])
    }

    /// Unit ray of a pixel, or `None` outside the usable field of view.
    pub fn unproject_px(&self, px: [f64; 2]) -> Option<[f64; 3]> {
        let p = [
            (px[0] - self.k.cx) / self.k.fx,
            (px[1] - self.k.cy) / self.k.fy,
        ];
        self.model.projection().unproject(p).map(|(ray, _)| ray)
    }

    /// The largest angle from the axis that the image sees: the image corners
    /// pushed through the inverse (capped at the radial limit).
    pub fn field_of_view_half_angle(&self) -> f64 {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let limit = self.model.projection().radial_limit();
        [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]
            .iter()
            .map(|&c| self.unproject_px(c).map_or(limit, projection::angle_of))
            .fold(0.0, f64::max)
    }

    /// The proto `LensData` of this lens (intrinsic matrix, focal length, model).
    pub fn to_lens_data(&self) -> LensData {
        let Intrinsics { fx, fy, cx, cy } = self.k;
        LensData {
            sample_timestamp_us: None,
            camera_intrinsic_matrix: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
                .map(|v| v as f32)
                .to_vec(),
            focal_length_mm: self.focal_length_mm.map(|f| f as f32),
            f_number: None,
            focus_distance_mm: None,
            distortion: Some(self.model.to_distortion()),
        }
    }
}

/// The coefficients of a distortion variant (empty for `NoDistortion`).
pub fn coefficients(d: &Distortion) -> &[f32] {
    match d {
        Distortion::NoDistortion(_) => &[],
        Distortion::OpencvFisheye(c) => &c.coefficients,
        Distortion::OpencvStandard(c) => &c.coefficients,
        Distortion::LensfunPoly3(c) => &c.coefficients,
        Distortion::LensfunPoly5(c) => &c.coefficients,
        Distortion::LensfunPtlens(c) => &c.coefficients,
        Distortion::GenericPolynomial(c) => &c.coefficients,
    }
}

/// The coefficient counts a model allows, per the proto (and for
/// GenericPolynomial, Gyroflow's reader); `None` for any count.
pub fn allowed_coefficient_counts(d: &Distortion) -> Option<&'static [usize]> {
    match d {
        Distortion::NoDistortion(_) => Some(&[0]),
        Distortion::OpencvFisheye(_) => Some(&[4]),
        Distortion::OpencvStandard(_) => Some(&[4, 5, 8, 12, 14]),
        Distortion::LensfunPoly3(_) => Some(&[1]),
        Distortion::LensfunPoly5(_) => Some(&[2]),
        Distortion::LensfunPtlens(_) => Some(&[3]),
        // As many as Gyroflow reads.
        Distortion::GenericPolynomial(_) => Some(&[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]),
    }
}

/// fx, fy, cx, cy of a row-major 3×3 intrinsic matrix, if it has 9 values.
pub fn intrinsics(lens: &LensData) -> Option<[f64; 4]> {
    let k = &lens.camera_intrinsic_matrix;
    (k.len() == 9).then(|| [k[0], k[4], k[2], k[5]].map(f64::from))
}

/// `f_x_pixels = focal_length_mm · output_width / sensor_width_used_mm`, where
/// `sensor_width_used_mm = pixel_pitch_x_nm · crop_width / 1e6` (the proto's
/// RELATIONSHIP TO camera_intrinsic_matrix).
pub fn focal_px_from_mm(
    focal_length_mm: f64,
    output_width_px: f64,
    pixel_pitch_x_nm: f64,
    crop_width_px: f64,
) -> f64 {
    focal_length_mm * output_width_px / (pixel_pitch_x_nm * crop_width_px / 1e6)
}
