//! Calibration speed: a 9×6 chessboard found and its corners refined in 40
//! rendered 1920×1080 views (the board at 40 poses, noise σ = 2 levels),
//! the corners' error against the truth, then an OpenCVFisheye lens fitted to
//! them all and its projection against the truth where the corners were seen.
//! Run with `cargo bench -p gyrolens-core --bench calibrate`; with
//! `CALIBRATE_VIEWS=DIR` the views and the truth's lens are also written
//! there, for `core/benches/opencv_fisheye.py` to calibrate with OpenCV.
//! With `GYROLENS_CALIBRATION_STILLS=DIR:COLSxROWS:SQUARE[:MODEL]` (real
//! photographs fetched by hand, e.g. OpenCV's `left*.jpg` as
//! `DIR:9x6:25mm:standard`) the whole session is also run on them and timed:
//! the views used, the halves' difference over their σ, fx with its σ.

use std::time::Instant;

use gyrolens_core::calibrate::board::Board;
use gyrolens_core::calibrate::detect::{ViewSettings, find_board};
use gyrolens_core::calibrate::fit::calibrate;
use gyrolens_core::calibrate::input::Pictures;
use gyrolens_core::calibrate::kind::Kind;
use gyrolens_core::calibrate::session::{Outcome, SessionSettings, run_session};
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::render::scene::Target;
use gyrolens_core::render::still::still_view;
use gyrolens_core::synth::SynthConfig;
use gyrolens_core::synth::truth::Truth;

fn main() {
    real_stills();
    let board = Board::parse("9x6", "30mm").expect("board");
    println!(
        "calibrate: 40 views of a 9x6 board at 1920×1080, noise σ 2 levels (rendering excluded)"
    );
    // The views as PNGs, each with its corners as the truth projects them,
    // and the truth's lens, for OpenCV's calibration to be run on the same
    // pictures (`core/benches/opencv_fisheye.py`).
    let export = std::env::var_os("CALIBRATE_VIEWS").map(std::path::PathBuf::from);
    if let Some(dir) = &export {
        std::fs::create_dir_all(dir).expect("the views' folder");
        let truth = Truth::new(&SynthConfig {
            width: 1920,
            height: 1080,
            ..SynthConfig::default()
        })
        .lens_at(0);
        let k = truth.k;
        let json = format!(
            "{{\"size\": [1920, 1080], \"camera_matrix\": [[{}, 0, {}], [0, {}, {}], [0, 0, 1]], \"distortion_coeffs\": {:?}}}\n",
            k.fx,
            k.cx,
            k.fy,
            k.cy,
            truth.model.projection().coefficients()
        );
        std::fs::write(dir.join("truth.json"), json).expect("the truth written");
    }
    let mut views = Vec::new();
    for k in 0..40u32 {
        let (yaw, pitch) = (
            f64::from(k % 8) * 10.0 - 35.0,
            f64::from(k / 8) * 12.0 - 24.0,
        );
        let distance = 0.3 + 0.05 * f64::from(k % 3);
        let target = Target::parse(&format!("chessboard:9x6:30mm:{distance}:{yaw}:{pitch}"))
            .expect("target");
        let (image, mut points) = still_view(&[target], [1920, 1080], None, 2.0, u64::from(k));
        if let Some(dir) = &export {
            image
                .write_png(&dir.join(format!("view{k:02}.png")))
                .expect("a view written");
        }
        let image = GrayImage::from_rgba(&image);
        let corners: Vec<[f64; 2]> = points.remove(0).into_iter().map(|p| p.1).collect();
        if let Some(dir) = &export {
            let list: Vec<String> = corners
                .iter()
                .map(|c| format!("[{}, {}]", c[0], c[1]))
                .collect();
            std::fs::write(
                dir.join(format!("view{k:02}.json")),
                format!("[{}]\n", list.join(", ")),
            )
            .expect("a view's corners written");
        }
        views.push((image, corners));
    }
    let start = Instant::now();
    let found: Vec<_> = views
        .iter()
        .map(|(image, _)| find_board(image, &board, &ViewSettings::default()))
        .collect();
    let seconds = start.elapsed().as_secs_f64();
    let mut errors = Vec::new();
    let mut rejected = 0;
    for (view, (_, truth)) in found.iter().zip(&views) {
        let Ok(view) = view else {
            rejected += 1;
            continue;
        };
        for c in &view.corners {
            let p = c.corner.position;
            let nearest = truth
                .iter()
                .map(|q| [p[0] - q[0], p[1] - q[1]])
                .min_by(|a, b| a[0].hypot(a[1]).total_cmp(&b[0].hypot(b[1])))
                .expect("truth");
            errors.push(nearest);
        }
    }
    let n = errors.len().max(1) as f64;
    let bias = [0, 1].map(|a| errors.iter().map(|e| e[a]).sum::<f64>() / n);
    let rms = (errors
        .iter()
        .map(|e| e[0] * e[0] + e[1] * e[1])
        .sum::<f64>()
        / n)
        .sqrt();
    println!(
        "  detection and refinement: {seconds:.2} s ({:.0} ms a view), {} corners, {rejected} views turned down",
        seconds * 1e3 / 40.0,
        errors.len()
    );
    println!(
        "  corner error against the truth: bias ({:+.4}, {:+.4}) px, rms {rms:.4} px",
        bias[0], bias[1]
    );
    let usable: Vec<_> = found.into_iter().filter_map(Result::ok).collect();
    let start = Instant::now();
    let fitted = match calibrate(&usable, &board, [1920, 1080], Kind::Fisheye) {
        Ok(f) => f,
        Err(e) => {
            println!("  fit: {e}");
            return;
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    let truth = Truth::new(&SynthConfig {
        width: 1920,
        height: 1080,
        ..SynthConfig::default()
    })
    .lens_at(0);
    let worst = views
        .iter()
        .flat_map(|(_, corners)| corners.iter())
        .filter_map(|px| {
            let q = fitted.lens.project_px(truth.unproject_px(*px)?)?;
            Some((q[0] - px[0]).hypot(q[1] - px[1]))
        })
        .fold(0.0, f64::max);
    println!(
        "  OpenCVFisheye fit: {seconds:.2} s; rms {:.4} px, worst {:.4} px, {} outliers; worst miss of the truth where corners were seen {worst:.4} px",
        fitted.rms_px, fitted.worst_px, fitted.outliers
    );
}

/// The session on the real stills `GYROLENS_CALIBRATION_STILLS` names, if any.
fn real_stills() {
    let Some(spec) = std::env::var_os("GYROLENS_CALIBRATION_STILLS") else {
        println!(
            "real stills: GYROLENS_CALIBRATION_STILLS is not set (DIR:9x6:25mm[:standard]); skipped"
        );
        return;
    };
    let spec = spec.to_string_lossy().into_owned();
    let parts: Vec<&str> = spec.split(':').collect();
    let (dir, corners, square) = match parts.as_slice() {
        [dir, corners, square, ..] => (*dir, *corners, *square),
        _ => {
            println!("real stills: {spec:?} is not DIR:COLSxROWS:SQUARE[:MODEL]");
            return;
        }
    };
    let kind = parts
        .get(3)
        .map_or(Ok(Kind::Standard), |m| Kind::parse(m))
        .unwrap_or(Kind::Standard);
    let (Ok(board), Ok(mut pictures)) = (
        Board::parse(corners, square),
        Pictures::open(std::path::Path::new(dir)),
    ) else {
        println!("real stills: {spec:?}: no board or no stills");
        return;
    };
    let start = Instant::now();
    let report = match run_session(
        &mut pictures,
        &SessionSettings::new(board, vec![kind]),
        &mut |_, _, _| {},
    ) {
        Ok(r) => r,
        Err(e) => {
            println!("real stills: {e}");
            return;
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    let used = report
        .searched
        .iter()
        .filter(|s| matches!(s.outcome, Outcome::Found { chosen: true, .. }))
        .count();
    println!(
        "real stills {dir}: {used} of {} views used, session {seconds:.2} s ({})",
        report.searched.len(),
        kind.name()
    );
    if let Some(fit) = report.exported() {
        let c = &fit.calibration;
        println!(
            "  rms {:.4} px; fx {:.2} ± {:.2} px (the noise alone ± {:.3})",
            c.rms_px,
            fit.intrinsics[0],
            c.sigma(0),
            c.noise_sigma(0)
        );
    }
    if let Ok(cv) = &report.cross_validation {
        println!(
            "  halves: {:.3} px aligned ({:.2}× their σ), {:.3} px as fitted ({:.2}×)",
            cv.median_seen_aligned_px.unwrap_or(f64::NAN),
            cv.ratio_seen_aligned.unwrap_or(f64::NAN),
            cv.median_seen_px.unwrap_or(f64::NAN),
            cv.ratio_seen.unwrap_or(f64::NAN)
        );
    }
}
