//! A folder of Gyroflow lens profiles (such as Gyroflow's own lens database):
//! scanned into an index of brand, model, lens and calibration size, and
//! searched by words.

use std::path::{Path, PathBuf};

use crate::profile::LensProfile;

/// One profile of a folder.
#[derive(Debug, Clone, PartialEq)]
pub struct LibraryEntry {
    /// The file.
    pub path: PathBuf,
    /// `camera_brand`.
    pub brand: String,
    /// `camera_model`.
    pub model: String,
    /// `lens_model`.
    pub lens: String,
    /// `camera_setting` and `note`, for searching.
    pub setting: String,
    /// `calib_dimension`, if given.
    pub size: Option<(u32, u32)>,
    /// The profile's distortion model id.
    pub model_id: String,
    /// `fps`, if given.
    pub fps: Option<f64>,
    /// The calibration's `RMS_error`, px, if given.
    pub rms_px: Option<f64>,
    /// Lower-case text the search matches: brand, model, lens, setting, file name.
    haystack: String,
}

/// A scanned folder: its profiles, and the files that could not be read.
#[derive(Debug, Clone, Default)]
pub struct Library {
    /// Readable profiles, sorted by brand, model, lens.
    pub entries: Vec<LibraryEntry>,
    /// Files that are not readable profiles, with why.
    pub unreadable: Vec<(PathBuf, String)>,
}

/// Scans `dir` and its subfolders for `*.json` profiles; `progress` gets the
/// count of files read so far (and may return false to stop early).
pub fn scan(dir: &Path, progress: &mut dyn FnMut(usize) -> bool) -> Library {
    let mut files = Vec::new();
    let mut library = Library::default();
    let mut seen = std::collections::HashSet::new();
    collect(dir, &mut files, &mut library.unreadable, &mut seen);
    files.sort();
    for (i, path) in files.into_iter().enumerate() {
        if !progress(i) {
            break;
        }
        match std::fs::read_to_string(&path)
            .map_err(|e| e.to_string())
            .and_then(|text| LensProfile::from_json(&text).map_err(|e| e.to_string()))
        {
            Ok(profile) => library.entries.push(entry(path, &profile)),
            Err(e) => library.unreadable.push((path, e)),
        }
    }
    library.entries.sort_by(|a, b| {
        (&a.brand, &a.model, &a.lens, &a.path).cmp(&(&b.brand, &b.model, &b.lens, &b.path))
    });
    library
}

/// Collects the `*.json` files below `dir`, visiting each real folder once
/// (so a symbolic link back up the tree cannot loop).
fn collect(
    dir: &Path,
    files: &mut Vec<PathBuf>,
    unreadable: &mut Vec<(PathBuf, String)>,
    seen: &mut std::collections::HashSet<PathBuf>,
) {
    if let Ok(real) = dir.canonicalize()
        && !seen.insert(real)
    {
        return;
    }
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) => {
            unreadable.push((dir.to_path_buf(), e.to_string()));
            return;
        }
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            collect(&path, files, unreadable, seen);
        } else if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"))
        {
            files.push(path);
        }
    }
}

#[cfg(test)]
impl LibraryEntry {
    /// An entry of a profile that says only this (for tests of what reads entries).
    pub(crate) fn for_tests(
        path: PathBuf,
        brand: &str,
        model: &str,
        size: Option<(u32, u32)>,
        fps: Option<f64>,
    ) -> Self {
        let profile = LensProfile {
            camera_brand: Some(brand.to_owned()),
            camera_model: Some(model.to_owned()),
            fps,
            ..LensProfile::default()
        };
        let mut e = entry(path, &profile);
        e.size = size;
        e
    }
}

fn entry(path: PathBuf, p: &LensProfile) -> LibraryEntry {
    let text = |v: &Option<String>| v.clone().unwrap_or_default();
    let setting = [text(&p.camera_setting), text(&p.note)].join(" ");
    let (brand, model, lens) = (
        text(&p.camera_brand),
        text(&p.camera_model),
        text(&p.lens_model),
    );
    let file = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let haystack = [&brand, &model, &lens, &setting, &file]
        .map(|s| s.to_lowercase())
        .join(" ");
    LibraryEntry {
        size: p.calib_dimension.map(|d| (d.w, d.h)),
        model_id: p.model_id(),
        fps: p.fps.filter(|f| f.is_finite()),
        rms_px: p
            .fisheye_params
            .as_ref()
            .or(p.calib_params.as_ref())
            .and_then(|c| c.rms_error)
            .filter(|r| r.is_finite()),
        path,
        brand,
        model,
        lens,
        setting,
        haystack,
    }
}

/// A column the library's entries can be ordered by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// Camera brand.
    Brand,
    /// Camera model.
    Model,
    /// Lens model.
    Lens,
    /// Calibration size, by pixel count.
    Resolution,
    /// Frame rate.
    Fps,
    /// The calibration's RMS error.
    Rms,
}

impl Column {
    /// Every column, in the table's order, with its heading.
    pub const ALL: [(Column, &'static str); 6] = [
        (Column::Brand, "brand"),
        (Column::Model, "model"),
        (Column::Lens, "lens"),
        (Column::Resolution, "resolution"),
        (Column::Fps, "fps"),
        (Column::Rms, "RMS px"),
    ];
}

/// How `a` and `b` order by `column` (ascending, or `descending`): entries
/// without the value go last either way, and ties keep their order (brand,
/// model, lens).
fn compare(
    a: &LibraryEntry,
    b: &LibraryEntry,
    column: Column,
    descending: bool,
) -> std::cmp::Ordering {
    use std::cmp::Ordering;
    let number = |e: &LibraryEntry| match column {
        Column::Resolution => e.size.map(|(w, h)| f64::from(w) * f64::from(h)),
        Column::Fps => e.fps,
        Column::Rms => e.rms_px,
        Column::Brand | Column::Model | Column::Lens => Some(0.0),
    };
    let text = |e: &LibraryEntry| match column {
        Column::Brand => e.brand.to_lowercase(),
        Column::Model => e.model.to_lowercase(),
        Column::Lens => e.lens.to_lowercase(),
        _ => String::new(),
    };
    match (number(a), number(b)) {
        (Some(x), Some(y)) => {
            let order = x.total_cmp(&y).then_with(|| text(a).cmp(&text(b)));
            if descending { order.reverse() } else { order }
        }
        (Some(_), None) => Ordering::Less,
        (None, Some(_)) => Ordering::Greater,
        (None, None) => Ordering::Equal,
    }
}

impl Library {
    /// The indices (into `entries`) of the entries matching every word of
    /// `query` (case-insensitive, anywhere in brand, model, lens, setting,
    /// note or file name), ordered by `column`: a table's rows.
    pub fn rows(&self, query: &str, column: Column, descending: bool) -> Vec<usize> {
        let words: Vec<String> = query.split_whitespace().map(str::to_lowercase).collect();
        let mut rows: Vec<usize> = (0..self.entries.len())
            .filter(|&i| {
                words
                    .iter()
                    .all(|w| self.entries[i].haystack.contains(w.as_str()))
            })
            .collect();
        rows.sort_by(|&a, &b| compare(&self.entries[a], &self.entries[b], column, descending));
        rows
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry_with(
        brand: &str,
        size: Option<(u32, u32)>,
        fps: Option<f64>,
        rms: Option<f64>,
    ) -> LibraryEntry {
        LibraryEntry {
            path: PathBuf::from(format!("{brand}.json")),
            brand: brand.into(),
            model: String::new(),
            lens: String::new(),
            setting: String::new(),
            size,
            model_id: "opencv_fisheye".into(),
            fps,
            rms_px: rms,
            haystack: String::new(),
        }
    }

    #[test]
    fn entries_sort_by_any_column_with_missing_values_last() {
        let library = Library {
            entries: vec![
                entry_with("b", Some((3840, 2160)), Some(30.0), None),
                entry_with("A", Some((1920, 1080)), None, Some(0.4)),
                entry_with("c", None, Some(60.0), Some(0.2)),
            ],
            unreadable: Vec::new(),
        };
        let order = |column, descending| {
            library
                .rows("", column, descending)
                .iter()
                .map(|&i| library.entries[i].brand.as_str())
                .collect::<Vec<_>>()
                .join("")
        };
        assert_eq!(order(Column::Brand, false), "Abc", "case-insensitive");
        assert_eq!(order(Column::Brand, true), "cbA");
        assert_eq!(order(Column::Resolution, false), "Abc");
        assert_eq!(order(Column::Resolution, true), "bAc", "no size goes last");
        assert_eq!(order(Column::Fps, false), "bcA");
        assert_eq!(order(Column::Fps, true), "cbA");
        assert_eq!(order(Column::Rms, false), "cAb");
        assert_eq!(order(Column::Rms, true), "Acb");
    }

    fn profile(brand: &str, model: &str, lens: &str) -> String {
        serde_json::json!({
            "camera_brand": brand, "camera_model": model, "lens_model": lens,
            "calib_dimension": {"w": 1920, "h": 1080}, "fps": 29.97,
            "fisheye_params": {"RMS_error": 0.25, "camera_matrix": [[1000.0, 0.0, 960.0], [0.0, 1000.0, 540.0], [0.0, 0.0, 1.0]],
                               "distortion_coeffs": [0.01, 0.0, 0.0, 0.0]}
        })
        .to_string()
    }

    #[test]
    fn a_folder_is_scanned_recursively_and_searched_by_every_word() {
        let dir = std::env::temp_dir().join(format!("gyrolens-library-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("Sony")).unwrap();
        std::fs::write(
            dir.join("Sony/a7s.json"),
            profile("Sony", "A7S III", "FE 24mm"),
        )
        .unwrap();
        std::fs::write(dir.join("gopro.JSON"), profile("GoPro", "HERO9", "Wide")).unwrap();
        std::fs::write(dir.join("broken.json"), "{ not json").unwrap();
        std::fs::write(dir.join("readme.txt"), "ignored").unwrap();
        let lib = scan(&dir, &mut |_| true);
        assert_eq!(lib.entries.len(), 2);
        assert_eq!(lib.entries[0].brand, "GoPro", "sorted by brand");
        assert_eq!(lib.entries[1].size, Some((1920, 1080)));
        assert_eq!(lib.entries[1].model_id, "opencv_fisheye");
        assert_eq!(lib.entries[1].fps, Some(29.97));
        assert_eq!(lib.entries[1].rms_px, Some(0.25));
        assert_eq!(lib.unreadable.len(), 1);
        assert!(lib.unreadable[0].0.ends_with("broken.json"));
        assert_eq!(lib.rows("sony 24MM", Column::Brand, false).len(), 1);
        assert_eq!(lib.rows("sony wide", Column::Brand, false).len(), 0);
        assert_eq!(lib.rows("", Column::Brand, false).len(), 2);
        assert_eq!(
            lib.rows("a7s.json", Column::Brand, false).len(),
            1,
            "file names are searched"
        );
        let stopped = scan(&dir, &mut |i| i < 1);
        assert_eq!(stopped.entries.len() + stopped.unreadable.len(), 1);
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&dir, dir.join("Sony/loop")).unwrap();
            assert_eq!(
                scan(&dir, &mut |_| true).entries.len(),
                2,
                "a link loop is visited once"
            );
        }
        let missing = scan(&dir.join("nope"), &mut |_| true);
        let rows = lib.rows("", Column::Brand, true);
        assert_eq!(lib.entries[rows[0]].brand, "Sony");
        assert_eq!(lib.rows("wide", Column::Brand, false).len(), 1);
        assert!(missing.entries.is_empty() && missing.unreadable.len() == 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
