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
        path,
        brand,
        model,
        lens,
        setting,
        haystack,
    }
}

impl Library {
    /// The entries matching every word of `query` (case-insensitive, anywhere
    /// in brand, model, lens, setting, note or file name), at most `limit`.
    pub fn search(&self, query: &str, limit: usize) -> Vec<&LibraryEntry> {
        let words: Vec<String> = query.split_whitespace().map(str::to_lowercase).collect();
        self.entries
            .iter()
            .filter(|e| words.iter().all(|w| e.haystack.contains(w.as_str())))
            .take(limit)
            .collect()
    }

    /// How many entries match `query`.
    pub fn count(&self, query: &str) -> usize {
        self.search(query, usize::MAX).len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(brand: &str, model: &str, lens: &str) -> String {
        serde_json::json!({
            "camera_brand": brand, "camera_model": model, "lens_model": lens,
            "calib_dimension": {"w": 1920, "h": 1080},
            "fisheye_params": {"camera_matrix": [[1000.0, 0.0, 960.0], [0.0, 1000.0, 540.0], [0.0, 0.0, 1.0]],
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
        assert_eq!(lib.unreadable.len(), 1);
        assert!(lib.unreadable[0].0.ends_with("broken.json"));
        assert_eq!(lib.count("sony 24MM"), 1);
        assert_eq!(lib.count("sony wide"), 0);
        assert_eq!(lib.count(""), 2);
        assert_eq!(lib.search("", 1).len(), 1);
        assert_eq!(lib.count("a7s.json"), 1, "file names are searched");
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
        assert!(missing.entries.is_empty() && missing.unreadable.len() == 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
