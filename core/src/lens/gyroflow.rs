//! A lens profile as Gyroflow applies it, and what Gyroflow would do with a
//! profile we write: it places the principal point at the image centre unless
//! the profile sets `asymmetrical`, divides fx and fy by `crop` when present,
//! scales the matrix to the video size (an aspect change being a crop, see
//! [`Lens::scaled_to`](super::Lens::scaled_to)), and (1.6) paints the whole
//! frame as background for a `poly3` with k1 < 0,
//! whose radial-limit search fails.

use super::Lens;
use crate::profile::LensProfile;

/// Which reading of a profile's camera matrix to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reading {
    /// As Gyroflow applies it (the default: what users see in Gyroflow).
    #[default]
    Gyroflow,
    /// The numbers as written in the file.
    AsWritten,
}

/// Principal points closer than this to the centre count as centred, px.
const CENTRED_PX: f64 = 0.5;

/// `lens`, read from `profile` as written, the way Gyroflow applies it, and
/// what that changed, in words (empty when nothing changed).
pub fn as_gyroflow_applies(profile: &LensProfile, lens: &Lens) -> (Lens, Vec<String>) {
    let mut applied = lens.clone();
    let mut changes = Vec::new();
    let centre = (f64::from(lens.width) / 2.0, f64::from(lens.height) / 2.0);
    let off_centre =
        (lens.k.cx - centre.0).abs() > CENTRED_PX || (lens.k.cy - centre.1).abs() > CENTRED_PX;
    if profile.asymmetrical != Some(true) && off_centre {
        changes.push(format!(
            "principal point moved from ({:.2}, {:.2}) to the image centre ({:.1}, {:.1}), as `asymmetrical` is not set",
            lens.k.cx, lens.k.cy, centre.0, centre.1
        ));
        applied.k.cx = centre.0;
        applied.k.cy = centre.1;
    }
    if let Some(Some(crop)) = profile.crop
        && crop.is_finite()
        && crop > 0.0
        && crop != 1.0
    {
        changes.push(format!(
            "fx, fy divided by `crop` {crop}: {:.3}, {:.3} px become {:.3}, {:.3} px",
            lens.k.fx,
            lens.k.fy,
            lens.k.fx / crop,
            lens.k.fy / crop
        ));
        applied.k.fx /= crop;
        applied.k.fy /= crop;
    }
    (applied, changes)
}

/// Whether the profile trips Gyroflow 1.6's `poly3` radial limit (k1 < 0).
pub fn poly3_radial_limit_fails(profile: &LensProfile) -> bool {
    profile.model_id() == "poly3"
        && profile
            .params()
            .and_then(|p| p.distortion_coeffs.as_ref())
            .and_then(|c| c.first())
            .is_some_and(|&k1| k1 < 0.0)
}

/// Marks a profile whose principal point is off centre as `asymmetrical`, so
/// Gyroflow keeps it where it is, and drops a `crop` already applied to fx, fy.
pub fn prepare_for_export(profile: &mut LensProfile, lens: &Lens) {
    let off_centre = (lens.k.cx - f64::from(lens.width) / 2.0).abs() > CENTRED_PX
        || (lens.k.cy - f64::from(lens.height) / 2.0).abs() > CENTRED_PX;
    if off_centre {
        profile.asymmetrical = Some(true);
    }
    if matches!(profile.crop, Some(Some(c)) if c != 1.0) {
        profile.crop = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lens::{Intrinsics, Model};

    fn lens(cx: f64, cy: f64) -> Lens {
        Lens {
            model: Model::from_parts("opencv_fisheye", &[0.0; 4]).unwrap(),
            k: Intrinsics {
                fx: 1000.0,
                fy: 1000.0,
                cx,
                cy,
            },
            width: 1920,
            height: 1080,
            focal_length_mm: None,
        }
    }

    #[test]
    fn the_principal_point_is_centred_unless_asymmetrical_and_crop_divides() {
        let mut profile = LensProfile {
            crop: Some(Some(1.25)),
            ..LensProfile::default()
        };
        let (applied, changes) = as_gyroflow_applies(&profile, &lens(1000.0, 500.0));
        assert_eq!((applied.k.cx, applied.k.cy), (960.0, 540.0));
        assert_eq!((applied.k.fx, applied.k.fy), (800.0, 800.0));
        assert_eq!(changes.len(), 2);
        profile.asymmetrical = Some(true);
        profile.crop = None;
        let (applied, changes) = as_gyroflow_applies(&profile, &lens(1000.0, 500.0));
        assert_eq!((applied.k.cx, applied.k.cy), (1000.0, 500.0));
        assert!(changes.is_empty());
    }

    #[test]
    fn another_aspect_is_a_crop_of_the_calibration_frame() {
        // 1920×1080 calibration on a 1440×1080 (4:3) video: the same scale
        // vertically, 240 columns cut from each side.
        let scaled = lens(960.0, 540.0).scaled_to(1440, 1080);
        assert_eq!(
            (scaled.k.fx, scaled.k.fy, scaled.k.cx, scaled.k.cy),
            (1000.0, 1000.0, 720.0, 540.0)
        );
        // Half the size, same aspect: every number halves.
        let half = lens(1000.0, 500.0).scaled_to(960, 540);
        assert_eq!((half.k.fx, half.k.cx, half.k.cy), (500.0, 500.0, 250.0));
    }

    #[test]
    fn an_off_centre_export_is_marked_asymmetrical() {
        let mut profile = LensProfile::default();
        prepare_for_export(&mut profile, &lens(960.2, 540.0));
        assert_eq!(profile.asymmetrical, None);
        prepare_for_export(&mut profile, &lens(970.0, 540.0));
        assert_eq!(profile.asymmetrical, Some(true));
    }
}
