//! Which profiles of a library fit a clip, by what the clip says of itself:
//! the camera's brand and model, the picture's size and aspect, the frame
//! rate, and the lens mode its settings name (a GoPro's field of view and
//! stabilization). Each profile gets a score and the reasons for it; a
//! profile of another brand or aspect is ranked last, never hidden.
//!
//! Metadata only says which profiles could fit; `verify`'s focal-length scale
//! says from the pixels whether the one taken does.

use crate::clip::Clip;
use crate::profile::LensProfile;

use super::library::{Library, LibraryEntry};

/// What a clip says that a profile can be matched on.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClipFacts {
    /// `camera_brand`, if any.
    pub brand: String,
    /// `camera_model`, if any.
    pub model: String,
    /// The frame's size, px.
    pub size: Option<(u32, u32)>,
    /// The recorded frame rate, fps.
    pub fps: Option<f64>,
    /// Lens-mode words the camera's settings name ("Wide", "HS", "HLevel",
    /// "EIS" or "NO-EIS"), as profile names spell them.
    pub mode: Vec<String>,
}

/// One profile's fit to a clip.
#[derive(Debug, Clone, PartialEq)]
pub struct LensMatch {
    /// Its index in [`Library::entries`].
    pub entry: usize,
    /// Higher is better.
    pub score: f64,
    /// Why, a phrase each ("same model", "aspect 16:9 differs from 4:3").
    pub reasons: Vec<String>,
}

/// The words a GoPro's `VFOV` letter stands for in profile names.
fn field_of_view(letter: &str) -> Option<&'static str> {
    Some(match letter {
        "W" => "Wide",
        "M" => "Medium",
        "N" => "Narrow",
        "L" => "Linear",
        "S" => "SuperView",
        "H" => "HyperView",
        "X" => "Max",
        _ => return None,
    })
}

/// The facts of `clip`: its header's camera and clip metadata, and the lens
/// mode the imported camera settings (`additional_data.settings`) name.
pub fn clip_facts(clip: &Clip) -> ClipFacts {
    let header = clip.header();
    let camera = header.and_then(|h| h.camera.as_ref());
    let meta = header.and_then(|h| h.clip.as_ref());
    let settings: serde_json::Map<String, serde_json::Value> = camera
        .and_then(|c| c.additional_data.as_deref())
        .and_then(|d| serde_json::from_str::<serde_json::Value>(d).ok())
        .and_then(|v| v.get("settings").and_then(|s| s.as_object().cloned()))
        .unwrap_or_default();
    let setting = |key: &str| settings.get(key).and_then(|v| v.as_str());
    let mut mode = Vec::new();
    if let Some(fov) = setting("VFOV").and_then(field_of_view) {
        mode.push(fov.to_owned());
    }
    if let Some(eis) = setting("EISA") {
        mode.extend(eis.split_whitespace().map(str::to_owned));
    }
    match setting("EISE") {
        Some("Y") => mode.push("EIS".into()),
        Some("N") => mode.push("NO-EIS".into()),
        _ => {}
    }
    let size = meta
        .map(|m| (m.frame_width, m.frame_height))
        .filter(|&(w, h)| w > 0 && h > 0)
        .or_else(|| clip.video.as_ref().map(|v| (v.width, v.height)));
    ClipFacts {
        brand: camera.map(|c| c.camera_brand.clone()).unwrap_or_default(),
        model: camera.map(|c| c.camera_model.clone()).unwrap_or_default(),
        size,
        fps: meta
            .map(|m| f64::from(m.record_frame_rate))
            .filter(|f| f.is_finite() && *f > 0.0),
        mode,
    }
}

/// Lower-case words of `text`, split at anything not a letter or digit.
fn words(text: &str) -> Vec<String> {
    text.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect()
}

/// `w × h` as the nearest common aspect ("16:9"), or the ratio.
fn aspect_name(w: u32, h: u32) -> String {
    let r = f64::from(w) / f64::from(h);
    for (name, value) in [
        ("16:9", 16.0 / 9.0),
        ("4:3", 4.0 / 3.0),
        ("3:2", 1.5),
        ("1:1", 1.0),
        ("17:9", 17.0 / 9.0),
        ("2.4:1", 2.4),
        ("8:7", 8.0 / 7.0),
    ] {
        if (r / value - 1.0).abs() < 0.01 {
            return name.to_owned();
        }
    }
    format!("{r:.3}:1")
}

/// How well `entry` fits `facts`, and why.
fn score(entry: &LibraryEntry, facts: &ClipFacts) -> (f64, Vec<String>) {
    let mut score = 0.0;
    let mut reasons = Vec::new();
    if !facts.brand.is_empty() {
        if entry.brand.eq_ignore_ascii_case(&facts.brand) {
            score += 20.0;
            reasons.push(format!("brand {}", entry.brand));
        } else {
            score -= 100.0;
            reasons.push(format!("another brand ({})", entry.brand));
        }
    }
    if !facts.model.is_empty() {
        let (want, got) = (words(&facts.model), words(&entry.model));
        // A clip's "GoPro Max" is the profiles' "Max" of brand GoPro.
        let want: Vec<&String> = want
            .iter()
            .filter(|w| !w.eq_ignore_ascii_case(&facts.brand))
            .collect();
        let shared = want.iter().filter(|w| got.contains(w)).count();
        if !want.is_empty() && shared == want.len() && got.len() == want.len() {
            score += 40.0;
            reasons.push(format!("model {}", entry.model));
        } else if shared > 0 {
            score += 40.0 * shared as f64 / (want.len().max(got.len())) as f64 - 10.0;
            reasons.push(format!("a similar model ({})", entry.model));
        } else {
            score -= 40.0;
            reasons.push(format!("another model ({})", entry.model));
        }
    }
    if let (Some((w, h)), Some((pw, ph))) = (facts.size, entry.size)
        && h > 0
        && ph > 0
    {
        let ratio = (f64::from(w) / f64::from(h)) / (f64::from(pw) / f64::from(ph));
        if (ratio - 1.0).abs() < 0.01 {
            score += 15.0;
            if (w, h) == (pw, ph) {
                score += 5.0;
                reasons.push(format!("calibrated at {w}×{h}"));
            } else {
                reasons.push(format!(
                    "aspect {} (calibrated at {pw}×{ph}, scaled)",
                    aspect_name(w, h)
                ));
            }
        } else {
            score -= 30.0;
            reasons.push(format!(
                "aspect {} differs from the clip's {}",
                aspect_name(pw, ph),
                aspect_name(w, h)
            ));
        }
    }
    if let (Some(fps), Some(pfps)) = (facts.fps, entry.fps) {
        if (fps / pfps - 1.0).abs() < 0.005 {
            score += 4.0;
            reasons.push(format!("{pfps:.2} fps"));
        } else {
            reasons.push(format!("{pfps:.2} fps (the clip {fps:.2})"));
        }
    }
    let text = words(&format!(
        "{} {} {}",
        entry.lens,
        entry.setting,
        entry
            .path
            .file_name()
            .map_or(String::new(), |n| n.to_string_lossy().into_owned())
    ));
    let has = |mode: &str| {
        let want = words(mode);
        want.iter().all(|w| text.contains(w))
    };
    for mode in &facts.mode {
        // "EIS" is found in "NO-EIS" too: the one excludes the other.
        let found = match mode.as_str() {
            "EIS" => has("EIS") && !has("NO-EIS"),
            other => has(other),
        };
        if found {
            score += 10.0;
            reasons.push(format!("mode {mode}"));
        } else {
            score -= 5.0;
            reasons.push(format!("mode {mode} not named"));
        }
    }
    if let Some(rms) = entry.rms_px.filter(|r| r.is_finite() && *r >= 0.0) {
        // A well-calibrated profile wins a tie.
        score += (2.0 - rms).clamp(0.0, 2.0);
    }
    (score, reasons)
}

/// Every profile of `library` ranked for `facts`, best first (ties by path).
pub fn rank(library: &Library, facts: &ClipFacts) -> Vec<LensMatch> {
    let mut out: Vec<LensMatch> = library
        .entries
        .iter()
        .enumerate()
        .map(|(entry, e)| {
            let (score, reasons) = score(e, facts);
            LensMatch {
                entry,
                score,
                reasons,
            }
        })
        .collect();
    out.sort_by(|a, b| {
        b.score.total_cmp(&a.score).then_with(|| {
            library.entries[a.entry]
                .path
                .cmp(&library.entries[b.entry].path)
        })
    });
    out
}

/// The best-ranked readable profile of the folder `library` for `clip`: the
/// profile, its path and the match (its score and reasons); `None` when the
/// folder holds no readable profile.
pub fn best_profile(
    clip: &Clip,
    library: &std::path::Path,
) -> Option<(LensProfile, std::path::PathBuf, LensMatch)> {
    let scanned = super::library::scan(library, &mut |_| true);
    rank(&scanned, &clip_facts(clip)).into_iter().find_map(|m| {
        let path = scanned.entries[m.entry].path.clone();
        let text = std::fs::read_to_string(&path).ok()?;
        Some((LensProfile::from_json(&text).ok()?, path, m))
    })
}

/// The focal length `profile` gives a picture `width` px wide, px: its
/// `fx` divided by its `crop` (as Gyroflow applies it) and scaled from its
/// calibration width. `None` without a camera matrix or a calibration size.
pub fn focal_at_width(profile: &LensProfile, width: u32) -> Option<f64> {
    let fx = *profile.params()?.camera_matrix.as_ref()?.first()?.first()?;
    let calibrated = profile.calib_dimension?.w;
    let crop = profile
        .crop
        .flatten()
        .filter(|c| c.is_finite() && *c > 0.0)
        .unwrap_or(1.0);
    (fx.is_finite() && fx > 0.0 && calibrated > 0)
        .then(|| fx / crop * f64::from(width) / f64::from(calibrated))
}

/// Of `candidates` (indices into `library.entries`), the profile whose focal
/// length at `width` over `current_px` is nearest `wanted` (the focal-length
/// scale the pictures measured), with that ratio; `None` when no candidate
/// reads.
pub fn nearest_focal(
    library: &Library,
    candidates: &[usize],
    (current_px, wanted): (f64, f64),
    width: u32,
) -> Option<(usize, f64)> {
    candidates
        .iter()
        .filter_map(|&i| {
            let text = std::fs::read_to_string(&library.entries.get(i)?.path).ok()?;
            let profile = LensProfile::from_json(&text).ok()?;
            let ratio = focal_at_width(&profile, width)? / current_px;
            Some((i, ratio))
        })
        .min_by(|a, b| {
            (a.1 / wanted)
                .ln()
                .abs()
                .total_cmp(&(b.1 / wanted).ln().abs())
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn entry(name: &str, model: &str, size: (u32, u32), fps: f64) -> LibraryEntry {
        LibraryEntry::for_tests(
            PathBuf::from(format!("{name}.json")),
            "GoPro",
            model,
            Some(size),
            Some(fps),
        )
    }

    #[test]
    fn the_model_aspect_and_mode_rank_a_profile_first_with_its_reasons() {
        let library = Library {
            entries: vec![
                entry(
                    "GoPro_Max_Wide_HS EIS_1080p_16by9_1920x1080-50.00fps",
                    "Max",
                    (1920, 1080),
                    50.0,
                ),
                entry(
                    "GoPro_Max_Max_HS HLevel_1080p_4by3_1920x1440-25.00fps",
                    "Max",
                    (1920, 1440),
                    25.0,
                ),
                entry(
                    "GoPro_HERO9 Black_Wide_HS EIS_1080p_16by9",
                    "HERO9 Black",
                    (1920, 1080),
                    29.97,
                ),
            ],
            unreadable: Vec::new(),
        };
        let facts = ClipFacts {
            brand: "GoPro".into(),
            model: "GoPro Max".into(),
            size: Some((848, 480)),
            fps: Some(29.97),
            mode: vec!["Wide".into(), "HS".into(), "HLevel".into(), "EIS".into()],
        };
        let ranked = rank(&library, &facts);
        assert_eq!(ranked[0].entry, 0, "{ranked:?}");
        assert!(ranked[0].reasons.iter().any(|r| r == "model Max"));
        assert!(ranked[0].reasons.iter().any(|r| r == "mode Wide"));
        assert!(
            ranked[0]
                .reasons
                .iter()
                .any(|r| r.starts_with("aspect 16:9"))
        );
        let four_by_three = ranked.iter().find(|m| m.entry == 1).unwrap();
        assert!(
            four_by_three
                .reasons
                .iter()
                .any(|r| r == "aspect 4:3 differs from the clip's 16:9")
        );
        assert_eq!(ranked[2].entry, 2, "another model is last: {ranked:?}");
    }

    #[test]
    fn a_profile_focal_length_is_scaled_to_the_picture_and_divided_by_its_crop() {
        let profile = LensProfile::from_json(
            r#"{"calib_dimension": {"w": 2704, "h": 1520}, "crop": 1.25,
                "fisheye_params": {"camera_matrix": [[1352.0, 0, 1352], [0, 1352.0, 760], [0, 0, 1]],
                "distortion_coeffs": [0, 0, 0, 0]}}"#,
        )
        .unwrap();
        let f = focal_at_width(&profile, 854).unwrap();
        assert!((f - 1352.0 / 1.25 * 854.0 / 2704.0).abs() < 1e-9, "{f}");
    }

    #[test]
    fn an_eis_mode_is_not_found_in_no_eis() {
        let library = Library {
            entries: vec![
                entry("GoPro_X_Wide_NO-EIS_1080p", "X", (1920, 1080), 30.0),
                entry("GoPro_X_Wide_HS EIS_1080p", "X", (1920, 1080), 30.0),
            ],
            unreadable: Vec::new(),
        };
        let facts = ClipFacts {
            brand: "GoPro".into(),
            model: "X".into(),
            size: Some((1920, 1080)),
            fps: None,
            mode: vec!["EIS".into()],
        };
        assert_eq!(rank(&library, &facts)[0].entry, 1);
    }
}
