//! The shared corpus of real Gyroflow lens profiles: every profile loads, round
//! trips, and refits into GenericPolynomial `auto`. Skipped, with a notice, when
//! the corpus folder is absent.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gyrolens_core::lens::library::Column;
use gyrolens_core::lens::refit::{DEFAULT_TOLERANCE_PX, Target, Terms, refit};
use gyrolens_core::profile::LensProfile;
use gyrolens_testkit::run::workspace_root;
use serde_json::Value;

fn corpus() -> Option<PathBuf> {
    let dir = workspace_root().join("../shared/corpus/lens_profiles");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!(
            "notice: {} is absent; the corpus test is skipped",
            dir.display()
        );
        None
    }
}

fn profiles(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            profiles(&path, out);
        } else if path.extension().is_some_and(|e| e == "json") {
            out.push(path);
        }
    }
}

/// JSON equality with numbers compared by value (a profile's `14` and `14.0` are the same focal length).
fn same(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same(p, q))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
        }
        _ => a == b,
    }
}

#[test]
fn every_corpus_profile_loads_round_trips_and_refits() {
    let Some(dir) = corpus() else { return };
    let mut paths = Vec::new();
    profiles(&dir, &mut paths);
    paths.sort();
    assert_eq!(paths.len(), 9810, "the corpus has 9,810 profiles");
    let mut terms: BTreeMap<usize, usize> = BTreeMap::new();
    let mut worst: (f64, String) = (0.0, String::new());
    let mut unmet = Vec::new();
    let mut unusable = Vec::new();
    for path in &paths {
        let text = std::fs::read_to_string(path).unwrap();
        let profile =
            LensProfile::from_json(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let original: Value = serde_json::from_str(&text).unwrap();
        let written = serde_json::to_value(&profile).unwrap();
        assert!(
            same(&original, &written),
            "{} changed in the round trip",
            path.display()
        );
        let reread = LensProfile::from_json(&serde_json::to_string(&profile).unwrap()).unwrap();
        assert_eq!(reread, profile, "{}", path.display());
        // A few real profiles describe no usable lens (e.g. a negative focal length):
        // they must fail cleanly, and are listed.
        let lens = match profile.lens() {
            Ok(lens) => lens,
            Err(e) => {
                unusable.push(format!("{}: {e}", path.display()));
                continue;
            }
        };
        let fit = refit(
            &lens,
            Target::Generic(Terms::Auto {
                tolerance_px: DEFAULT_TOLERANCE_PX,
            }),
            None,
        )
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        *terms.entry(fit.coefficients.len()).or_default() += 1;
        if fit.worst_px > worst.0 {
            worst = (fit.worst_px, path.display().to_string());
        }
        if !fit.met_tolerance {
            unmet.push(path.display().to_string());
        }
    }
    println!("{} profiles describe no usable lens:", unusable.len());
    for u in &unusable {
        println!("  {u}");
    }
    assert!(unusable.len() < 10, "{} unusable profiles", unusable.len());
    println!(
        "{} profiles; GenericPolynomial terms needed for ≤ {DEFAULT_TOLERANCE_PX} px:",
        paths.len()
    );
    for (n, count) in &terms {
        println!("  {n:>2} terms: {count}");
    }
    println!("worst residual {:.4} px ({})", worst.0, worst.1);
    println!(
        "{} profiles did not reach the tolerance with 12 terms",
        unmet.len()
    );
    for p in unmet.iter().take(10) {
        println!("  {p}");
    }
}

#[test]
fn the_corpus_is_a_searchable_profile_folder() {
    let Some(dir) = corpus() else { return };
    let start = std::time::Instant::now();
    let library = gyrolens_core::lens::library::scan(&dir, &mut |_| true);
    println!(
        "scanned {} profiles ({} unreadable) in {:.2} s",
        library.entries.len(),
        library.unreadable.len(),
        start.elapsed().as_secs_f64()
    );
    let mut all = Vec::new();
    profiles(&dir, &mut all);
    assert_eq!(library.entries.len() + library.unreadable.len(), all.len());
    assert!(
        library.unreadable.is_empty(),
        "{:?}",
        &library.unreadable[..1]
    );
    // Every hit of a brand search names the brand; words narrow it down.
    let rows = |query: &str| library.rows(query, Column::Rms, false);
    let gopro = rows("gopro");
    assert!(gopro.len() > 100, "{} GoPro profiles", gopro.len());
    let hero = rows("gopro hero 9").len();
    assert!(hero > 0 && hero < gopro.len(), "{hero}");
    // Ordered by RMS: the ones that give it first, in increasing order.
    let rms: Vec<f64> = gopro
        .iter()
        .filter_map(|&i| library.entries[i].rms_px)
        .collect();
    assert!(rms.len() > 100 && rms.windows(2).all(|w| w[0] <= w[1]));
    for e in rows("sony").into_iter().map(|i| &library.entries[i]) {
        let text = format!(
            "{} {} {} {} {}",
            e.brand,
            e.model,
            e.lens,
            e.setting,
            e.path.display()
        );
        assert!(text.to_lowercase().contains("sony"), "{text}");
    }
}
