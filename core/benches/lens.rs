//! Lens benchmarks: one refit (GenericPolynomial, auto terms) per corpus profile,
//! the whole corpus (parse + refit), the refit latency at every term count (the
//! workbench's slider), and CPU undistortion of a 3840×2160 image.
//! Run with `cargo bench -p gyrolens-core --bench lens`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use gyrolens_core::lens::refit::{DEFAULT_TOLERANCE_PX, Target, Terms, refit};
use gyrolens_core::lens::undistort::undistort;
use gyrolens_core::lens::{Fisheye, Intrinsics, Lens, Model};
use gyrolens_core::profile::LensProfile;
use gyrolens_core::render::target::{FlatTarget, synthetic_target};

// Shared bench helpers; not every bench uses all of them.
#[allow(dead_code)]
mod common;

fn profiles(dir: &Path, out: &mut Vec<PathBuf>) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                profiles(&path, out);
            } else if path.extension().is_some_and(|e| e == "json") {
                out.push(path);
            }
        }
    }
}

fn main() {
    let auto = Target::Generic(Terms::Auto {
        tolerance_px: DEFAULT_TOLERANCE_PX,
    });
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/corpus/lens_profiles");
    let mut paths = Vec::new();
    profiles(&dir, &mut paths);
    if paths.is_empty() {
        println!(
            "notice: {} is absent; the corpus benchmarks are skipped",
            dir.display()
        );
    } else {
        let texts: Vec<String> = paths
            .iter()
            .map(|p| std::fs::read_to_string(p).expect("profile"))
            .collect();
        let start = Instant::now();
        let lenses: Vec<Lens> = texts
            .iter()
            .filter_map(|t| LensProfile::from_json(t).ok()?.lens().ok())
            .collect();
        let parse = start.elapsed().as_secs_f64();
        let start = Instant::now();
        let mut slowest = 0.0f64;
        for lens in &lenses {
            let t = Instant::now();
            std::hint::black_box(refit(lens, auto, None).expect("refit"));
            slowest = slowest.max(t.elapsed().as_secs_f64());
        }
        let fits = start.elapsed().as_secs_f64();
        println!(
            "corpus: {} profiles parsed and turned into lenses in {:.0} ms",
            lenses.len(),
            parse * 1e3
        );
        println!(
            "  refit to GenericPolynomial auto: {:.3} ms per profile (mean), slowest {:.3} ms; whole corpus {:.2} s (parse + refit)",
            fits * 1e3 / lenses.len() as f64,
            slowest * 1e3,
            parse + fits
        );
    }
    let lens = Lens {
        model: Model::Fisheye(Fisheye::new([0.048, -0.012, 0.0031, -0.0006])),
        k: Intrinsics {
            fx: 1740.0,
            fy: 1740.0,
            cx: 1919.5,
            cy: 1079.5,
        },
        width: 3840,
        height: 2160,
        focal_length_mm: None,
    };
    let (single, _) = common::time(5, || refit(&lens, auto, None).expect("refit"));
    println!(
        "refit of one 4K fisheye (auto): {:.3} ms median",
        single * 1e3
    );
    // What the workbench does as its terms slider moves: one fixed-term fit per step.
    let mut slider = Vec::new();
    for n in 1..=gyrolens_core::lens::refit::MAX_TERMS {
        let (t, _) = common::time(21, || {
            refit(&lens, Target::Generic(Terms::Fixed(n)), None).expect("refit")
        });
        slider.push(format!("{n}: {:.2}", t * 1e3));
    }
    println!(
        "refit latency as the terms slider moves (terms: ms, median of 21): {}",
        slider.join(", ")
    );
    let src = synthetic_target(&lens.scaled_to(3840, 2160), FlatTarget::Checkerboard, 64.0);
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let (median, min) = common::time(5, || undistort(&src, &lens, 1.0, false, threads));
    println!(
        "undistort 3840×2160 on {threads} threads: median {:.0} ms, min {:.0} ms",
        median * 1e3,
        min * 1e3
    );
}
