//! Gyroflow lens-profile JSON: reading every field Gyroflow's `LensProfile`
//! reads (legacy keys included), keeping unknown keys and explicit `null`s so
//! that read → write loses nothing, and writing profiles Gyroflow loads, from a
//! clip's lens data or from a fit.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::lens::{Intrinsics, Lens, LensError, Model};

/// A field that may be absent, present as `null`, or present with a value.
/// Serde's `Option` cannot tell the first two apart; profiles written by Gyroflow
/// use both, and a lossless round trip must keep them apart.
mod nullable {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<T: Serialize, S: Serializer>(
        v: &Option<Option<T>>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        match v {
            Some(inner) => inner.serialize(s),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, T: Deserialize<'de>, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Option<Option<T>>, D::Error> {
        Option::<T>::deserialize(d).map(Some)
    }
}

/// Image dimensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Dimensions {
    /// Width, px.
    pub w: u32,
    /// Height, px.
    pub h: u32,
}

/// Calibrated camera parameters (`fisheye_params`, and the legacy `calib_params`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct CameraParams {
    /// RMS reprojection error of the calibration, px.
    #[serde(rename = "RMS_error", default, skip_serializing_if = "Option::is_none")]
    pub rms_error: Option<f64>,
    /// 3×3 camera matrix, rows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_matrix: Option<Vec<Vec<f64>>>,
    /// Distortion coefficients in the layout of the profile's model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distortion_coeffs: Option<Vec<f64>>,
    /// Largest usable angle of the distortion, if limited.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub radial_distortion_limit: Option<Option<f64>>,
    /// Keys this reader does not know.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// One entry of `interpolations` (lens parameters at one focal length).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Interpolation {
    /// 3×3 camera matrix, rows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_matrix: Option<Vec<Vec<f64>>>,
    /// Distortion coefficients.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distortion_coeffs: Option<Vec<f64>>,
    /// Focal length, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focal_length: Option<f64>,
    /// Keys this reader does not know.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

/// A Gyroflow lens profile.
#[allow(missing_docs)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct LensProfile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibrated_by: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_brand: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_model: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lens_model: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_setting: Option<String>,
    /// Size of the calibration images.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calib_dimension: Option<Dimensions>,
    /// Size of the original video.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub orig_dimension: Option<Option<Dimensions>>,
    /// Default output size.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub output_dimension: Option<Option<Dimensions>>,
    /// Rolling-shutter readout time, ms.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub frame_readout_time: Option<Option<f64>>,
    /// Readout direction name (TopToBottom, …).
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub frame_readout_direction: Option<Option<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub gyro_lpf: Option<Option<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_horizontal_stretch: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_vertical_stretch: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub num_images: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fps: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub crop: Option<Option<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub official: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub asymmetrical: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub global_shutter: Option<bool>,
    /// The calibration: camera matrix and distortion coefficients.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fisheye_params: Option<CameraParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identifier: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibrator_version: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub date: Option<String>,
    /// Other settings (resolutions, frame rates) the profile also applies to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compatible_settings: Option<Vec<Value>>,
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub sync_settings: Option<Option<Value>>,
    /// Model id; absent or null means `opencv_fisheye`.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub distortion_model: Option<Option<String>>,
    /// A digital lens applied on top (e.g. `gopro_superview`).
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub digital_lens: Option<Option<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub digital_lens_params: Option<Option<Vec<f64>>>,
    /// Lens parameters per focal length (zoom lenses), keyed by focal length.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub interpolations: Option<Option<BTreeMap<String, Interpolation>>>,
    /// Focal length, mm.
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub focal_length: Option<Option<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none", with = "nullable")]
    pub crop_factor: Option<Option<f64>>,
    /// Legacy: the model as booleans.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub use_opencv_fisheye: Option<bool>,
    /// Legacy: the model as booleans.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub use_opencv_standard: Option<bool>,
    /// Legacy: parameters of the standard model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calib_params: Option<CameraParams>,
    /// Legacy: the model as a number.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distortion_model_id: Option<i64>,
    /// Legacy: GoPro SuperView flag.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub is_superview: Option<bool>,
    /// Top-level keys this reader does not know, kept as their JSON text for
    /// the round trip (so a huge unknown array costs its text, not a tree).
    #[serde(flatten, skip_deserializing)]
    pub extra: UnknownKeys,
}

/// Why a profile is unusable.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// Not valid JSON, or not a profile.
    #[error("not a Gyroflow lens profile: {0}")]
    Json(#[from] serde_json::Error),
    /// A field Gyroflow requires is missing or empty.
    #[error("Gyroflow would reject this profile: {0}")]
    Rejected(String),
    /// The lens it describes is unusable.
    #[error("{0}")]
    Lens(#[from] LensError),
}

/// Unknown top-level keys of a profile, each with its value's JSON text, in file order.
#[derive(Debug, Clone, Default)]
pub struct UnknownKeys(pub Vec<(String, Box<serde_json::value::RawValue>)>);

impl PartialEq for UnknownKeys {
    fn eq(&self, other: &Self) -> bool {
        self.0.len() == other.0.len()
            && self
                .0
                .iter()
                .zip(&other.0)
                .all(|((a, x), (b, y))| a == b && x.get() == y.get())
    }
}

impl Serialize for UnknownKeys {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap as _;
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (key, value) in &self.0 {
            map.serialize_entry(key, value)?;
        }
        map.end()
    }
}

/// Reads the values of the keys in `wanted` as raw JSON text, skipping the others.
struct RawValuesOf<'a>(&'a [String]);

impl<'de> serde::de::DeserializeSeed<'de> for RawValuesOf<'_> {
    type Value = UnknownKeys;

    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<UnknownKeys, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> serde::de::Visitor<'de> for RawValuesOf<'_> {
    type Value = UnknownKeys;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a JSON object")
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<UnknownKeys, A::Error> {
        let mut found = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            if self.0.contains(&key) {
                found.push((key, map.next_value::<Box<serde_json::value::RawValue>>()?));
            } else {
                map.next_value::<serde::de::IgnoredAny>()?;
            }
        }
        Ok(UnknownKeys(found))
    }
}

impl LensProfile {
    /// Parses a profile (a UTF-8 byte-order mark before it is allowed). The
    /// known fields are read in one pass; the keys that pass ignored are then
    /// kept as their JSON text.
    pub fn from_json(text: &str) -> Result<Self, ProfileError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut unknown = Vec::new();
        let mut de = serde_json::Deserializer::from_str(text);
        let mut profile: LensProfile = serde_ignored::deserialize(&mut de, |path| {
            if let serde_ignored::Path::Map { parent, key } = path
                && matches!(parent, serde_ignored::Path::Root)
            {
                unknown.push(key);
            }
        })?;
        de.end()?;
        if !unknown.is_empty() {
            let mut de = serde_json::Deserializer::from_str(text);
            profile.extra =
                serde::de::DeserializeSeed::deserialize(RawValuesOf(&unknown), &mut de)?;
        }
        Ok(profile)
    }

    /// The profile as pretty JSON, after checking that Gyroflow would load it.
    pub fn to_json(&self) -> Result<String, ProfileError> {
        self.validate()?;
        Ok(serde_json::to_string_pretty(self)?)
    }

    /// The model id in effect: `distortion_model`, or the legacy flags, or `opencv_fisheye`.
    pub fn model_id(&self) -> String {
        if let Some(Some(id)) = &self.distortion_model {
            return id.clone();
        }
        if self.use_opencv_standard == Some(true) {
            return "opencv_standard".into();
        }
        "opencv_fisheye".into()
    }

    /// The parameters in effect (`calib_params` for a legacy standard-model profile).
    pub fn params(&self) -> Option<&CameraParams> {
        if self.use_opencv_standard == Some(true)
            && let Some(p) = &self.calib_params
            && p.camera_matrix.as_ref().is_some_and(|m| !m.is_empty())
        {
            return Some(p);
        }
        self.fisheye_params.as_ref()
    }

    /// What Gyroflow checks before it accepts a profile: a calibrator version, a
    /// 3×3 camera matrix and a non-zero calibration size.
    pub fn validate(&self) -> Result<(), ProfileError> {
        if self.calibrator_version.as_deref().is_none_or(str::is_empty) {
            return Err(ProfileError::Rejected("calibrator_version is empty".into()));
        }
        let matrix = self.params().and_then(|p| p.camera_matrix.as_ref());
        if matrix.is_none_or(|m| m.len() != 3 || m.iter().any(|row| row.len() != 3)) {
            return Err(ProfileError::Rejected(
                "the camera matrix is empty or not 3×3".into(),
            ));
        }
        match self.calib_dimension {
            Some(d) if d.w > 0 && d.h > 0 => Ok(()),
            _ => Err(ProfileError::Rejected("calib_dimension is zero".into())),
        }
    }

    /// The lens the profile describes, at its calibration size.
    pub fn lens(&self) -> Result<Lens, ProfileError> {
        let p = self
            .params()
            .ok_or_else(|| ProfileError::Rejected("no fisheye_params".into()))?;
        let m = p.camera_matrix.as_deref().unwrap_or_default();
        if m.len() != 3 || m.iter().any(|r| r.len() != 3) {
            return Err(ProfileError::Rejected(
                "the camera matrix is empty or not 3×3".into(),
            ));
        }
        let dim = self
            .calib_dimension
            .ok_or_else(|| ProfileError::Rejected("no calib_dimension".into()))?;
        let k = Intrinsics {
            fx: m[0][0],
            fy: m[1][1],
            cx: m[0][2],
            cy: m[1][2],
        };
        // Some real calibrations come out with negative focal lengths: with both
        // negative that is the same lens turned by 180°, which the pixel mapping
        // carries as it is. Zero or non-finite is unusable.
        if !(k.fx.is_finite() && k.fy.is_finite() && k.fx != 0.0 && k.fy != 0.0) {
            return Err(LensError::Intrinsics(format!("fx = {}, fy = {}", k.fx, k.fy)).into());
        }
        Ok(Lens {
            model: Model::from_parts(
                &self.model_id(),
                p.distortion_coeffs.as_deref().unwrap_or_default(),
            )?,
            k,
            width: dim.w,
            height: dim.h,
            focal_length_mm: self.focal_length.flatten(),
        })
    }

    /// Replaces the lens: camera matrix, coefficients, model id and focal length.
    pub fn set_lens(&mut self, lens: &Lens, rms_error: f64) {
        let Intrinsics { fx, fy, cx, cy } = lens.k;
        let p = lens.model.projection();
        // A pinhole is written as the standard model with zero distortion.
        let coefficients = if matches!(lens.model, Model::Pinhole(_)) {
            vec![0.0; 5]
        } else {
            p.coefficients()
        };
        self.fisheye_params = Some(CameraParams {
            rms_error: Some(rms_error),
            camera_matrix: Some(vec![
                vec![fx, 0.0, cx],
                vec![0.0, fy, cy],
                vec![0.0, 0.0, 1.0],
            ]),
            distortion_coeffs: Some(coefficients),
            radial_distortion_limit: None,
            extra: Map::new(),
        });
        self.distortion_model = Some(Some(profile_model_id(&lens.model).to_owned()));
        self.calib_dimension = Some(Dimensions {
            w: lens.width,
            h: lens.height,
        });
        self.focal_length = Some(lens.focal_length_mm);
        // The legacy flags would override distortion_model in old readers.
        self.use_opencv_fisheye = self
            .use_opencv_fisheye
            .map(|_| matches!(lens.model, Model::Fisheye(_)));
        self.use_opencv_standard = self
            .use_opencv_standard
            .map(|_| matches!(lens.model, Model::Standard(_)));
    }
}

/// The profile model id Gyroflow uses for a model (a pinhole is the standard model with no distortion).
pub fn profile_model_id(model: &Model) -> &'static str {
    match model {
        Model::Pinhole(_) => "opencv_standard",
        other => other.projection().profile_id(),
    }
}

/// What a written profile says about where its lens came from.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ProfileFacts {
    /// Camera brand.
    pub camera_brand: String,
    /// Camera model.
    pub camera_model: String,
    /// Lens model.
    pub lens_model: String,
    /// Frame rate, fps.
    pub fps: Option<f64>,
    /// Rolling-shutter readout time, ms.
    pub frame_readout_time_ms: Option<f64>,
    /// Readout direction name.
    pub frame_readout_direction: Option<String>,
    /// Crop factor.
    pub crop_factor: Option<f64>,
    /// Where the lens came from, in a sentence.
    pub note: String,
    /// RMS error of the lens (a fit's RMS residual), px.
    pub rms_error: f64,
}

/// Days since 1970-01-01 → (year, month, day), proleptic Gregorian (Hinnant's algorithm).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + i64::from(month <= 2), month, day)
}

/// Today's date as YYYY-MM-DD (UTC).
pub fn today() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (y, m, d) = civil_from_days((secs / 86_400) as i64);
    format!("{y:04}-{m:02}-{d:02}")
}

/// A Gyroflow-style identifier: brand-model-lens-WxH@fps×1000, lowercase, dashes.
pub fn identifier(facts: &ProfileFacts, lens: &Lens) -> String {
    let fps = facts.fps.map_or(String::new(), |f| {
        format!("@{}", (f * 1000.0).round() as i64)
    });
    let size = format!("{}x{}{fps}", lens.width, lens.height);
    [
        facts.camera_brand.as_str(),
        &facts.camera_model,
        &facts.lens_model,
        &size,
    ]
    .iter()
    .flat_map(|part| part.split_whitespace())
    .map(str::to_lowercase)
    .collect::<Vec<_>>()
    .join("-")
}

/// A new profile for `lens`, which Gyroflow loads.
pub fn new_profile(lens: &Lens, facts: &ProfileFacts) -> LensProfile {
    let dims = Dimensions {
        w: lens.width,
        h: lens.height,
    };
    let mut profile = LensProfile {
        name: Some(
            [
                facts.camera_brand.as_str(),
                &facts.camera_model,
                &facts.lens_model,
                &format!("{}x{}", dims.w, dims.h),
            ]
            .iter()
            .map(|part| part.trim())
            .filter(|part| !part.is_empty())
            .collect::<Vec<_>>()
            .join(" "),
        ),
        note: Some(facts.note.clone()),
        calibrated_by: Some("gyrolens".into()),
        camera_brand: Some(facts.camera_brand.clone()),
        camera_model: Some(facts.camera_model.clone()),
        lens_model: Some(facts.lens_model.clone()),
        camera_setting: Some(String::new()),
        calib_dimension: Some(dims),
        orig_dimension: Some(Some(dims)),
        output_dimension: Some(Some(dims)),
        frame_readout_time: Some(facts.frame_readout_time_ms),
        frame_readout_direction: facts.frame_readout_direction.clone().map(Some),
        input_horizontal_stretch: Some(1.0),
        input_vertical_stretch: Some(1.0),
        num_images: Some(0),
        fps: facts.fps,
        official: Some(false),
        identifier: Some(identifier(facts, lens)),
        calibrator_version: Some(format!("gyrolens {}", env!("CARGO_PKG_VERSION"))),
        date: Some(today()),
        compatible_settings: Some(Vec::new()),
        crop_factor: Some(facts.crop_factor),
        ..LensProfile::default()
    };
    profile.set_lens(lens, facts.rms_error);
    profile
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"{"calibrator_version":"1","calib_dimension":{"w":100,"h":80},"fisheye_params":{"camera_matrix":[[50,0,50],[0,50,40],[0,0,1]],"distortion_coeffs":[0.1,0,0,0]}"#;

    #[test]
    fn unknown_keys_are_kept_as_their_text_in_file_order() {
        let text = format!(r#"{MINIMAL},"zeta":[1.50, 2e3],"alpha":{{"x":null}}}}"#);
        let profile = LensProfile::from_json(&text).unwrap();
        let keys: Vec<(&str, &str)> = profile
            .extra
            .0
            .iter()
            .map(|(k, v)| (k.as_str(), v.get()))
            .collect();
        assert_eq!(keys, [("zeta", "[1.50, 2e3]"), ("alpha", r#"{"x":null}"#)]);
        let written = serde_json::to_string(&profile).unwrap();
        assert!(
            written.ends_with(r#""zeta":[1.50, 2e3],"alpha":{"x":null}}"#),
            "{written}"
        );
        assert_eq!(LensProfile::from_json(&written).unwrap(), profile);
    }

    #[test]
    fn a_byte_order_mark_is_allowed_and_trailing_text_is_not() {
        let text = format!("\u{feff}{MINIMAL}}}");
        assert_eq!(
            LensProfile::from_json(&text).unwrap().lens().unwrap().width,
            100
        );
        let error = LensProfile::from_json(&format!("{MINIMAL}}} x")).unwrap_err();
        assert!(error.to_string().contains("trailing characters"), "{error}");
    }

    #[test]
    fn civil_dates_match_known_days() {
        assert_eq!(civil_from_days(0), (1970, 1, 1));
        assert_eq!(civil_from_days(11_016), (2000, 2, 29));
        assert_eq!(civil_from_days(20_435), (2025, 12, 13));
        assert_eq!(civil_from_days(-1), (1969, 12, 31));
    }
}
