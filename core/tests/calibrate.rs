//! Chessboard views against the truth they were rendered from: where each
//! inner corner is, how its labels map onto the board, how far the noise
//! moves a corner against the σ the refinement claims, and which views are
//! turned down. Expected corners are the truth's board points projected
//! through the truth's lens, not anything the detector computes.

use gyrolens_core::calibrate::board::Board;
use gyrolens_core::calibrate::detect::{BoardView, ViewRejection, ViewSettings, find_board};
use gyrolens_core::calibrate::fit::{CalibrationError, calibrate, calibrate_within};
use gyrolens_core::calibrate::kind::Kind;
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::lens::Lens;
use gyrolens_core::render::scene::Target;
use gyrolens_core::render::still::{TruthPoints, still_view};
use gyrolens_core::synth::SynthConfig;
use gyrolens_core::synth::truth::Truth;
use std::time::Duration;

/// Each inner corner's (column, row) and where the truth projects it, px.
type TruthCorners = TruthPoints;

/// A still 640×360 view of `target` with sensor noise `noise` (levels), and
/// the truth's projection of every inner corner (column, row).
fn view(target: &str, noise: f64, seed: u64) -> (GrayImage, TruthCorners) {
    view_through(None, target, noise, seed)
}

/// [`view`] through `lens` (`None`: the renderer's default).
fn view_through(
    lens: Option<&Lens>,
    target: &str,
    noise: f64,
    seed: u64,
) -> (GrayImage, TruthCorners) {
    let target = Target::parse(target).expect("target");
    let (image, mut points) = still_view(&[target], [640, 360], lens, noise, seed);
    (GrayImage::from_rgba(&image), points.remove(0))
}

fn board() -> Board {
    Board::parse("9x6", "30mm").expect("board")
}

/// Each found corner's error against the truth corner nearest it.
fn errors(found: &BoardView, truth: &[([u32; 2], [f64; 2])]) -> TruthCorners {
    found
        .corners
        .iter()
        .map(|c| {
            let p = c.corner.position;
            let (grid, q) = truth
                .iter()
                .min_by(|a, b| {
                    let d = |q: [f64; 2]| (q[0] - p[0]).hypot(q[1] - p[1]);
                    d(a.1).total_cmp(&d(b.1))
                })
                .expect("truth corners");
            (*grid, [p[0] - q[0], p[1] - q[1]])
        })
        .collect()
}

const POSES: [&str; 3] = [
    "chessboard:9x6:30mm:0.6:25:15",
    "chessboard:9x6:30mm:0.7:0:0",
    "chessboard:9x6:30mm:0.55:-35:25",
];

#[test]
fn rendered_corners_are_found_without_bias_and_their_sigma_is_the_noises() {
    let mut all = Vec::new();
    // Per pose and corner: the positions over the noisy renders and their σs.
    let mut repeats: Vec<Vec<([f64; 2], [f64; 2])>> = Vec::new();
    for (k, pose) in POSES.iter().enumerate() {
        for seed in 0..5 {
            let (image, truth) = view(pose, 2.0, 100 * k as u64 + seed);
            let found = find_board(&image, &board(), &ViewSettings::default()).expect("a board");
            assert_eq!(found.corners.len(), 54, "{pose}: {:?}", found.turned_down);
            for (c, (_, e)) in found.corners.iter().zip(errors(&found, &truth)) {
                assert!(e[0].hypot(e[1]) < 0.05, "{pose} {:?}: error {e:?}", c.grid);
                all.push(e);
                let index = k * 54 + (c.grid[1] * 9 + c.grid[0]) as usize;
                if repeats.len() <= index {
                    repeats.resize(index + 1, Vec::new());
                }
                let cov = c.corner.covariance;
                repeats[index].push((c.corner.position, [cov[0][0].sqrt(), cov[1][1].sqrt()]));
            }
        }
    }
    let n = all.len() as f64;
    let bias = [0, 1].map(|a| all.iter().map(|e| e[a]).sum::<f64>() / n);
    let rms = (all.iter().map(|e| e[0] * e[0] + e[1] * e[1]).sum::<f64>() / n).sqrt();
    assert!(
        bias[0].abs() < 0.005 && bias[1].abs() < 0.005,
        "bias {bias:?}"
    );
    assert!(rms < 0.02, "rms error {rms}");
    // The noise's spread over renders of the same view against the claimed σ.
    let mut ratios = Vec::new();
    for corner in repeats.iter().filter(|r| r.len() == 5) {
        for a in 0..2 {
            let mean = corner.iter().map(|c| c.0[a]).sum::<f64>() / 5.0;
            let spread = corner.iter().map(|c| (c.0[a] - mean).powi(2)).sum::<f64>() / 4.0;
            let claimed = corner.iter().map(|c| c.1[a] * c.1[a]).sum::<f64>() / 5.0;
            ratios.push(spread / claimed);
        }
    }
    let ratio = (ratios.iter().sum::<f64>() / ratios.len() as f64).sqrt();
    assert!(
        (0.8..=1.25).contains(&ratio),
        "spread / σ = {ratio} over {} axes",
        ratios.len()
    );
}

#[test]
fn a_partly_seen_board_is_labelled_as_the_board_is_laid_out() {
    // Close and turned: the board runs off the frame's right side.
    let (image, truth) = view("chessboard:9x6:60mm:0.2:50:0", 1.0, 5);
    assert!(
        truth.iter().any(|(_, q)| q[0] > 640.0),
        "part of the board is outside"
    );
    let found = find_board(&image, &board(), &ViewSettings::default()).expect("a board");
    let matched = errors(&found, &truth);
    assert!(found.corners.len() >= 12 && found.corners.len() < 54);
    // The labels are the board's (column, row) up to one of the grid's own
    // symmetries and a shift: the same one for every corner.
    let symmetries: [fn([i64; 2]) -> [i64; 2]; 8] = [
        |[u, v]| [u, v],
        |[u, v]| [-u, v],
        |[u, v]| [u, -v],
        |[u, v]| [-u, -v],
        |[u, v]| [v, u],
        |[u, v]| [-v, u],
        |[u, v]| [v, -u],
        |[u, v]| [-v, -u],
    ];
    let consistent = symmetries.iter().any(|turn| {
        let shift = |k: usize| {
            let l = found.corners[k].grid.map(i64::from);
            let t = turn(l);
            let g = matched[k].0.map(i64::from);
            [g[0] - t[0], g[1] - t[1]]
        };
        let first = shift(0);
        (0..matched.len()).all(|k| shift(k) == first)
    });
    assert!(consistent, "labels do not follow the board");
    for ((_, e), c) in matched.iter().zip(&found.corners) {
        assert!(e[0].hypot(e[1]) < 0.05, "{:?}: {e:?}", c.grid);
    }
}

#[test]
fn a_blurred_view_is_turned_down_not_fitted() {
    let (image, _) = view(POSES[1], 1.0, 9);
    // A 9-pixel box blur along x, as a fast pan over the exposure would smear it.
    let smeared = GrayImage::from_fn(image.width, image.height, |x, y| {
        let (lo, hi) = (x.saturating_sub(4), (x + 4).min(image.width - 1));
        (lo..=hi).map(|i| image.at(i, y)).sum::<f32>() / (hi - lo + 1) as f32
    });
    match find_board(&smeared, &board(), &ViewSettings::default()) {
        Err(ViewRejection::Blurred { blur_px, .. }) => assert!(blur_px > 1.5),
        Err(ViewRejection::NoBoard | ViewRejection::TooFewCorners { .. }) => {}
        other => panic!("a smeared view was accepted: {other:?}"),
    }
    let flat = GrayImage::from_fn(640, 360, |_, _| 128.0);
    assert_eq!(
        find_board(&flat, &board(), &ViewSettings::default()),
        Err(ViewRejection::NoBoard)
    );
}

/// The lens every view here is rendered through (the renderer's default).
fn truth_lens() -> Lens {
    Truth::new(&SynthConfig {
        width: 640,
        height: 360,
        ..SynthConfig::default()
    })
    .lens_at(0)
}

/// Board poses that together fix a lens: turned each way, at three distances.
const CALIBRATION_POSES: [(f64, f64); 8] = [
    (0.0, 0.0),
    (30.0, 0.0),
    (-30.0, 0.0),
    (0.0, 30.0),
    (0.0, -30.0),
    (25.0, 25.0),
    (-25.0, -25.0),
    (25.0, -25.0),
];

fn calibration_target(k: usize) -> String {
    let (yaw, pitch) = CALIBRATION_POSES[k];
    let distance = [0.35, 0.5, 0.45][k % 3];
    format!("chessboard:9x6:30mm:{distance}:{yaw}:{pitch}")
}

#[test]
fn a_fisheye_lens_is_recovered_where_the_corners_were_seen() {
    let mut views = Vec::new();
    let mut seen = Vec::new();
    for k in 0..CALIBRATION_POSES.len() {
        let (image, truth) = view(&calibration_target(k), 2.0, 40 + k as u64);
        views.push(find_board(&image, &board(), &ViewSettings::default()).expect("a board"));
        seen.extend(truth.iter().map(|t| t.1));
    }
    // A fit out of time stops and says so (the budget that keeps a hopeless
    // fit from spinning for minutes).
    let stopped = calibrate_within(&views, &board(), [640, 360], Kind::Fisheye, Duration::ZERO);
    assert!(
        matches!(stopped, Err(CalibrationError::OverBudget { views: 8, .. })),
        "{stopped:?}"
    );
    let fitted = calibrate(&views, &board(), [640, 360], Kind::Fisheye).expect("a lens");
    let truth = truth_lens();
    assert!(fitted.rms_px < 0.02, "rms {}", fitted.rms_px);
    assert_eq!(fitted.outliers, 0);
    assert_eq!(fitted.views.len(), 8);
    assert!(
        (fitted.lens.k.fx - truth.k.fx).abs() < 0.05,
        "fx {}",
        fitted.lens.k.fx
    );
    assert!(
        (fitted.lens.k.cx - truth.k.cx).abs() < 0.05,
        "cx {}",
        fitted.lens.k.cx
    );
    for px in &seen {
        let ray = truth.unproject_px(*px).expect("a ray");
        let q = fitted.lens.project_px(ray).expect("projected");
        let miss = (q[0] - px[0]).hypot(q[1] - px[1]);
        assert!(
            miss < 0.05,
            "the fit misses the truth by {miss} px at {px:?}"
        );
    }
    // Beyond the corners the coefficients are loosely held, and the map says so.
    let centre = fitted.projection_sigma_px([320.0, 180.0]).expect("σ");
    let corner = fitted.projection_sigma_px([20.0, 20.0]).expect("σ");
    assert!(
        centre < 0.05 && corner > 5.0 * centre,
        "σ {centre} at the centre, {corner} at a corner"
    );
}

/// Gaussian noise of σ `sigma` (SplitMix64 and Box–Muller) added to `image`.
fn noisy(image: &GrayImage, sigma: f64, seed: u64) -> GrayImage {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut uniform = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out = image.clone();
    for level in &mut out.data {
        let (u, v) = (uniform().max(1e-300), uniform());
        let g = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
        *level += (sigma * g) as f32;
    }
    out
}

#[test]
fn the_projection_uncertainty_is_the_spread_over_noisy_repeats() {
    let clean: Vec<(GrayImage, TruthCorners)> = (0..6)
        .map(|k| view(&calibration_target(k), 0.0, 60 + k as u64))
        .collect();
    let truth = truth_lens();
    // Directions where the corners were seen.
    let mut rays: Vec<[f64; 3]> = clean
        .iter()
        .flat_map(|(_, t)| t.iter().step_by(7).map(|c| c.1))
        .filter_map(|px| truth.unproject_px(px))
        .collect();
    rays.dedup();
    let repeats = 16;
    let mut projections = vec![Vec::new(); rays.len()];
    let mut claimed = vec![0.0; rays.len()];
    for r in 0..repeats {
        let views: Vec<BoardView> = clean
            .iter()
            .enumerate()
            .map(|(k, (image, _))| {
                let image = noisy(image, 2.0, 1000 * r + k as u64);
                find_board(&image, &board(), &ViewSettings::default()).expect("a board")
            })
            .collect();
        let fitted = calibrate(&views, &board(), [640, 360], Kind::Fisheye).expect("a lens");
        for (k, ray) in rays.iter().enumerate() {
            let q = fitted.lens.project_px(*ray).expect("projected");
            projections[k].push(q);
            let px = truth.project_px(*ray).expect("projected");
            claimed[k] += fitted.projection_sigma_px(px).expect("σ").powi(2) / repeats as f64;
        }
    }
    let n = repeats as f64;
    let (mut spread, mut predicted) = (0.0, 0.0);
    for (qs, sigma2) in projections.iter().zip(&claimed) {
        let mean = [0, 1].map(|a| qs.iter().map(|q| q[a]).sum::<f64>() / n);
        spread += qs
            .iter()
            .map(|q| (q[0] - mean[0]).powi(2) + (q[1] - mean[1]).powi(2))
            .sum::<f64>()
            / (n - 1.0);
        predicted += sigma2;
    }
    let ratio = (spread / predicted).sqrt();
    eprintln!(
        "spread / predicted σ = {ratio} over {} directions",
        rays.len()
    );
    assert!(
        (0.8..=1.25).contains(&ratio),
        "spread / predicted σ = {ratio}"
    );
}

#[test]
fn models_are_compared_side_by_side_on_the_same_corners() {
    let views: Vec<BoardView> = (0..CALIBRATION_POSES.len())
        .map(|k| {
            let (image, _) = view(&calibration_target(k), 2.0, 80 + k as u64);
            find_board(&image, &board(), &ViewSettings::default()).expect("a board")
        })
        .collect();
    let fisheye = calibrate(&views, &board(), [640, 360], Kind::Fisheye).expect("a fisheye");
    let generic =
        calibrate(&views, &board(), [640, 360], Kind::Generic { terms: 5 }).expect("a polynomial");
    assert!(fisheye.rms_px < 0.02, "fisheye rms {}", fisheye.rms_px);
    assert!(generic.rms_px < 0.02, "polynomial rms {}", generic.rms_px);
    assert_eq!(generic.lens.model.projection().coefficients()[0], 1.0);
    // Over the middle of the frame the board reached, the pinhole-based
    // model follows the fisheye too.
    let standard = calibrate(&views, &board(), [640, 360], Kind::Standard).expect("a standard");
    assert!(standard.rms_px < 0.02, "standard rms {}", standard.rms_px);
    assert!(matches!(
        calibrate(&views[..2], &board(), [640, 360], Kind::Fisheye),
        Err(gyrolens_core::calibrate::fit::CalibrationError::TooFewViews { views: 2, .. })
    ));
}

/// A fresh folder under the system's temporary one.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gyrolens-calib-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    dir
}

/// A grey level image as an opaque RGBA picture.
fn rgba(image: &GrayImage) -> gyrolens_core::images::rgba::RgbaImage {
    let mut out =
        gyrolens_core::images::rgba::RgbaImage::new(image.width as u32, image.height as u32);
    for (px, v) in out.data.chunks_exact_mut(4).zip(&image.data) {
        let v = v.round().clamp(0.0, 255.0) as u8;
        px.copy_from_slice(&[v, v, v, 255]);
    }
    out
}

#[test]
fn a_folder_of_stills_is_calibrated_judged_and_exported() {
    use gyrolens_core::calibrate::input::Pictures;
    use gyrolens_core::calibrate::session::{Outcome, SessionSettings, run_session};
    let dir = scratch("stills");
    for k in 0..CALIBRATION_POSES.len() {
        let (image, _) = view(&calibration_target(k), 2.0, 120 + k as u64);
        rgba(&image)
            .write_png(&dir.join(format!("view{k}.png")))
            .expect("written");
    }
    // A picture without a board is searched, listed and left out.
    let (blank, _) = view("chessboard:9x6:30mm:0.4:0:0", 2.0, 7);
    let empty = GrayImage::from_fn(blank.width, blank.height, |x, _| 100.0 + x as f32 * 0.1);
    rgba(&empty)
        .write_png(&dir.join("wall.png"))
        .expect("written");
    // The first view again, as a copy and as a board that did not move
    // (other noise): each is a repeat, left out.
    std::fs::copy(dir.join("view0.png"), dir.join("view0r.png")).expect("copied");
    let (still, _) = view(&calibration_target(0), 2.0, 999);
    rgba(&still)
        .write_png(&dir.join("view0s.png"))
        .expect("written");
    let mut pictures = Pictures::open(&dir).expect("the stills");
    assert!(!pictures.is_video());
    assert_eq!(pictures.len(), 11);
    let settings = SessionSettings::new(board(), vec![Kind::Fisheye, Kind::Generic { terms: 5 }]);
    let mut steps = 0;
    let report = run_session(&mut pictures, &settings, &mut |_, _, _| steps += 1).expect("a run");
    // Stills carry no times: a rolling-shutter fit asked of them is refused,
    // not quietly skipped.
    let timed = SessionSettings {
        rolling_shutter: gyrolens_core::calibrate::session::RollingShutter::On,
        ..settings.clone()
    };
    let refused = run_session(&mut pictures, &timed, &mut |_, _, _| ()).unwrap_err();
    assert!(
        refused.to_string().contains("cannot be fitted from stills"),
        "{refused}"
    );
    assert!(steps >= 11);
    assert_eq!(report.size, [640, 360]);
    assert_eq!(report.views.len(), 8);
    let wall = report
        .searched
        .iter()
        .find(|s| s.label == "wall.png")
        .expect("listed");
    assert_eq!(wall.outcome, Outcome::Rejected(ViewRejection::NoBoard));
    for name in ["view0r.png", "view0s.png"] {
        let repeat = report
            .searched
            .iter()
            .find(|s| s.label == name)
            .expect("listed");
        match &repeat.outcome {
            Outcome::Rejected(ViewRejection::Repeated { of, rms_px }) => {
                assert_eq!(of, "view0.png", "{name}");
                assert!(*rms_px < 0.1, "{name}: {rms_px}");
            }
            other => panic!("{name}: {other:?}"),
        }
    }
    let fisheye = report.exported().expect("a fisheye");
    let truth = truth_lens();
    for cell in 0..report.coverage.grid.cells() {
        if report.coverage.values[cell].is_some_and(|n| n >= 3.0) {
            let px = report.coverage.grid.centre(cell);
            let q = fisheye
                .calibration
                .lens
                .project_px(truth.unproject_px(px).expect("a ray"))
                .expect("projected");
            let miss = (q[0] - px[0]).hypot(q[1] - px[1]);
            assert!(
                miss < 0.05,
                "the fit misses the truth by {miss} px at {px:?}"
            );
        }
    }
    let covered = report.coverage.fraction_positive();
    assert!(
        (0.05..0.9).contains(&covered),
        "corners over {covered} of the frame"
    );
    // The polynomial says the same where corners were seen.
    let generic = report.fits[1].result.as_ref().expect("a polynomial");
    let apart = generic.against_first_seen_px.expect("compared");
    assert!(apart < 0.05, "the models differ by {apart} px");
    // Its σ are not the noise's alone either: the views' spread is measured
    // on every model (the renders' per-view corner bias moves fx past the
    // noise's σ).
    let spread = report.fits[1].spread.as_ref().expect("measured");
    assert_eq!(spread.sigma.len(), generic.calibration.parameters().len());
    let (sigma, noise) = (
        generic.calibration.sigma(0),
        generic.calibration.noise_sigma(0),
    );
    assert!(
        sigma > 1.2 * noise,
        "fx ± {sigma}, the noise alone ± {noise}"
    );
    // Halves of 4 views each differ by about what their σ allow.
    let cv = report.cross_validation.as_ref().expect("cross-validated");
    assert_eq!((cv.halves[0].len(), cv.halves[1].len()), (4, 4));
    let ratio = cv.ratio_seen.expect("a ratio");
    assert!(
        (0.2..4.0).contains(&ratio),
        "halves differ {ratio}× their σ"
    );
    // Aligned, the rotation between the halves' frames is taken out: never
    // more apart than as fitted.
    let aligned = cv.ratio_seen_aligned.expect("an aligned ratio");
    assert!(
        aligned <= ratio * 1.01,
        "aligned {aligned}× against {ratio}×"
    );
    assert!(cv.median_seen_aligned_px.unwrap() <= cv.median_seen_px.unwrap() * 1.01);
    let profile = report
        .profile(&gyrolens_core::profile::ProfileFacts::default())
        .expect("a profile");
    assert_eq!(profile.num_images, Some(8));
    assert_eq!(profile.asymmetrical, Some(false), "the truth is centred");
    assert_eq!(profile.fps, None);
    let back = gyrolens_core::profile::LensProfile::from_json(&profile.to_json().expect("json"))
        .expect("read back");
    assert_eq!(back.lens().expect("a lens").k, fisheye.calibration.lens.k);
}

#[test]
fn stills_of_another_size_stop_the_run_and_say_which() {
    use gyrolens_core::calibrate::input::Pictures;
    use gyrolens_core::calibrate::session::{SessionError, SessionSettings, run_session};
    let dir = scratch("sizes");
    let (image, _) = view(&calibration_target(0), 2.0, 5);
    rgba(&image).write_png(&dir.join("a.png")).expect("written");
    rgba(&GrayImage::from_fn(320, 180, |_, _| 50.0))
        .write_png(&dir.join("b.png"))
        .expect("written");
    let mut pictures = Pictures::open(&dir).expect("the stills");
    let settings = SessionSettings::new(board(), vec![Kind::Fisheye]);
    match run_session(&mut pictures, &settings, &mut |_, _, _| {}) {
        Err(SessionError::SizeChanged {
            label,
            found,
            first,
        }) => {
            assert_eq!(
                (label.as_str(), found, first),
                ("b.png", [320, 180], [640, 360])
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn distinct_poses_are_chosen_over_repeats_of_one() {
    use gyrolens_core::calibrate::maps::FrameGrid;
    use gyrolens_core::calibrate::sample::choose_views;
    let distinct: Vec<BoardView> = (0..CALIBRATION_POSES.len())
        .map(|k| {
            let (image, _) = view(&calibration_target(k), 2.0, 200 + k as u64);
            find_board(&image, &board(), &ViewSettings::default()).expect("a board")
        })
        .collect();
    // Eight copies of the first pose come first among the candidates.
    let mut candidates: Vec<&BoardView> = vec![&distinct[0]; 8];
    candidates.extend(distinct.iter().skip(1));
    let chosen = choose_views(&candidates, &FrameGrid::new([640, 360], 16), 8, None);
    assert_eq!(chosen.iter().filter(|&&k| k < 8).count(), 1, "{chosen:?}");
    assert_eq!(chosen.len(), 8);
}

#[test]
fn every_model_is_recovered_from_views_through_a_lens_of_its_own_kind() {
    use gyrolens_core::lens::{Intrinsics, Model};
    let fisheye = truth_lens();
    let generic = gyrolens_core::lens::refit::refit(
        &fisheye,
        gyrolens_core::lens::refit::Target::Generic(gyrolens_core::lens::refit::Terms::Fixed(5)),
        None,
    )
    .expect("a polynomial")
    .lens;
    // A standard lens with its principal point off the centre.
    let standard = Lens {
        model: Model::from_parts("opencv_standard", &[-0.28, 0.09, 0.0005, -0.0003, -0.01])
            .expect("a model"),
        k: Intrinsics {
            fx: 420.0,
            fy: 421.0,
            cx: 326.0,
            cy: 176.0,
        },
        width: 640,
        height: 360,
        focal_length_mm: None,
    };
    for (truth, kind) in [
        (&standard, Kind::Standard),
        (&generic, Kind::Generic { terms: 5 }),
    ] {
        let mut views = Vec::new();
        let mut seen = Vec::new();
        for k in 0..CALIBRATION_POSES.len() {
            let (image, corners) =
                view_through(Some(truth), &calibration_target(k), 2.0, 500 + k as u64);
            views.push(find_board(&image, &board(), &ViewSettings::default()).expect("a board"));
            seen.extend(corners.iter().map(|c| c.1));
        }
        let fitted = calibrate(&views, &board(), [640, 360], kind).expect("a lens");
        let worst = seen
            .iter()
            .map(|px| {
                let q = fitted
                    .lens
                    .project_px(truth.unproject_px(*px).expect("a ray"))
                    .expect("projected");
                (q[0] - px[0]).hypot(q[1] - px[1])
            })
            .fold(0.0, f64::max);
        eprintln!(
            "{}: worst miss of the truth {worst:.4} px where corners were seen",
            kind.name()
        );
        assert!(
            worst < 0.05,
            "{}: misses the truth by {worst} px",
            kind.name()
        );
        for (got, want, name) in [
            (fitted.lens.k.cx, truth.k.cx, "cx"),
            (fitted.lens.k.cy, truth.k.cy, "cy"),
        ] {
            assert!(
                (got - want).abs() < 0.1,
                "{}: {name} {got}, not {want}",
                kind.name()
            );
        }
    }
}

#[test]
fn a_mislabelled_view_is_left_out_whole_and_the_lens_still_found() {
    let mut views = Vec::new();
    let mut seen = Vec::new();
    for k in 0..CALIBRATION_POSES.len() {
        let (image, truth) = view(&calibration_target(k), 2.0, 700 + k as u64);
        views.push(find_board(&image, &board(), &ViewSettings::default()).expect("a board"));
        seen.extend(truth.iter().map(|t| t.1));
    }
    // A detector's bad day: one view's corners each given another's label.
    let mut bad = views[3].clone();
    let positions: Vec<_> = bad.corners.iter().map(|c| c.corner).collect();
    let n = positions.len();
    for (i, c) in bad.corners.iter_mut().enumerate() {
        c.corner = positions[(i * 7 + 3) % n];
    }
    views.push(bad);
    let fitted = calibrate(&views, &board(), [640, 360], Kind::Fisheye).expect("a lens");
    assert_eq!(fitted.views[8].corners, 0, "{:?}", fitted.views[8]);
    assert!(fitted.views[8].rms_px.is_nan());
    assert!(fitted.outliers >= n, "{} outliers", fitted.outliers);
    assert!(fitted.views[..8].iter().all(|v| v.corners >= 50));
    let truth = truth_lens();
    for px in &seen {
        let q = fitted
            .lens
            .project_px(truth.unproject_px(*px).expect("a ray"))
            .expect("projected");
        let miss = (q[0] - px[0]).hypot(q[1] - px[1]);
        assert!(
            miss < 0.05,
            "the fit misses the truth by {miss} px at {px:?}"
        );
    }
}

#[test]
fn a_board_showing_more_corners_than_named_is_used_not_refused() {
    // A board whose squares run past the corners named (as the outer squares
    // of a board printed to its edge meet what lies beyond): a 10×7 grid seen,
    // a 9×6 board named. Every view is used, with the board's 54 corners.
    let mut views = Vec::new();
    for k in 0..CALIBRATION_POSES.len() {
        let (yaw, pitch) = CALIBRATION_POSES[k];
        let distance = [0.35, 0.5, 0.45][k % 3];
        let target = format!("chessboard:10x7:30mm:{distance}:{yaw}:{pitch}");
        let (image, _) = view(&target, 2.0, 300 + k as u64);
        let found = find_board(&image, &board(), &ViewSettings::default())
            .unwrap_or_else(|e| panic!("view {k}: {e}"));
        assert_eq!(found.corners.len(), 54, "view {k}");
        views.push(found);
    }
    let fitted = calibrate(&views, &board(), [640, 360], Kind::Fisheye).expect("a lens");
    let truth = truth_lens();
    assert!(fitted.rms_px < 0.05, "rms {}", fitted.rms_px);
    assert!(
        (fitted.lens.k.fx - truth.k.fx).abs() < 0.5,
        "fx {} against {}",
        fitted.lens.k.fx,
        truth.k.fx
    );
}

/// A public calibration set of real photographs, named by
/// `GYROLENS_CALIBRATION_STILLS=DIR:COLSxROWS:SQUARE` (OpenCV's `left*.jpg`:
/// `DIR:9x6:25mm`), fetched by the developer; skipped with a notice without.
#[test]
fn real_photographs_are_all_used_and_their_halves_compared_aligned() {
    use gyrolens_core::calibrate::input::Pictures;
    use gyrolens_core::calibrate::session::{Outcome, SessionSettings, run_session};
    let Some(spec) = std::env::var_os("GYROLENS_CALIBRATION_STILLS") else {
        println!(
            "notice: GYROLENS_CALIBRATION_STILLS is not set (DIR:9x6:25mm of real stills); skipped"
        );
        return;
    };
    let spec = spec.to_string_lossy().into_owned();
    let mut parts = spec.rsplitn(3, ':');
    let (square, corners, dir) = (
        parts.next().expect("SQUARE"),
        parts.next().expect("COLSxROWS"),
        parts.next().expect("DIR"),
    );
    let board = Board::parse(corners, square).expect("a board");
    let mut pictures = Pictures::open(std::path::Path::new(dir)).expect("the stills");
    let settings = SessionSettings::new(board, vec![Kind::Standard]);
    let report = run_session(&mut pictures, &settings, &mut |_, _, _| {}).expect("a run");
    for s in &report.searched {
        assert!(
            matches!(s.outcome, Outcome::Found { .. }),
            "{}: {:?}",
            s.label,
            s.outcome
        );
    }
    let cv = report.cross_validation.as_ref().expect("cross-validated");
    let aligned = cv.ratio_seen_aligned.expect("a ratio");
    println!(
        "{dir}: {} views; halves apart {:.3} px aligned ({aligned:.2}×), {:.3} px as fitted ({:.2}×)",
        report.views.len(),
        cv.median_seen_aligned_px.unwrap_or(f64::NAN),
        cv.median_seen_px.unwrap_or(f64::NAN),
        cv.ratio_seen.unwrap_or(f64::NAN)
    );
    // How far apart the halves are depends on the set (OpenCV's 12 views:
    // 0.09 px aligned, 3.3 px as fitted); aligned they are never further
    // apart than as fitted, and with the views' spread in the σ they differ
    // by less than 2σ (OpenCV's set: 0.76× as fitted, 28.7× on the noise's σ).
    let ratio = cv.ratio_seen.expect("a ratio");
    assert!(aligned <= ratio * 1.01);
    assert!(ratio < 2.0, "the halves differ {ratio}× their σ as fitted");
    let fit = report.exported().expect("a fit");
    println!(
        "fx {:.2} ± {:.2} (the noise alone ± {:.3})",
        fit.intrinsics[0],
        fit.calibration.sigma(0),
        fit.calibration.noise_sigma(0)
    );
}

/// The views of [`CALIBRATION_POSES`], rendered with noise and found.
fn calibration_views() -> Vec<BoardView> {
    (0..CALIBRATION_POSES.len())
        .map(|k| {
            let (image, _) = view(&calibration_target(k), 2.0, 40 + k as u64);
            find_board(&image, &board(), &ViewSettings::default()).expect("a board")
        })
        .collect()
}

#[test]
fn corners_worse_than_their_sigma_say_get_the_sigma_their_views_support() {
    use gyrolens_core::calibrate::spread::view_spread;
    let truth = truth_lens();
    let honest = calibration_views();
    let covered = |fitted: &gyrolens_core::calibrate::fit::Calibration| {
        let k = fitted.lens.k;
        for (name, i, got, want) in [
            ("fx", 0, k.fx, truth.k.fx),
            ("fy", 1, k.fy, truth.k.fy),
            ("cx", 2, k.cx, truth.k.cx),
            ("cy", 3, k.cy, truth.k.cy),
        ] {
            let sigma = fitted.sigma(i);
            assert!(
                (got - want).abs() < 4.0 * sigma,
                "{name} {got:.4} ± {sigma:.4}, truth {want:.4} (noise σ {:.4})",
                fitted.noise_sigma(i)
            );
        }
    };
    let mut fitted = calibrate(&honest, &board(), [640, 360], Kind::Fisheye).expect("a lens");
    let spread = view_spread(&honest, None, &board(), Kind::Fisheye, &fitted).expect("a spread");
    // Rendered corners carry the noise their σ claim and the corner model's
    // own small bias, fixed in each view: the views move the lens by both
    // (measured 2.9× the noise's σ in fx), and the σ that say so cover the truth.
    assert_eq!(spread.fits, 8);
    assert!(spread.ratio < 6.0, "{spread:?}");
    let honest_ratio = spread.ratio;
    fitted.view_covariance = Some(spread.covariance.clone());
    covered(&fitted);

    // The same corners each moved by 0.25 px more than their σ say (as a
    // detector's bias or a board that is not flat move them), in a
    // pseudo-random direction.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut biased = honest.clone();
    for v in &mut biased {
        for c in &mut v.corners {
            let a = next() * std::f64::consts::TAU;
            c.corner.position[0] += 0.25 * a.cos();
            c.corner.position[1] += 0.25 * a.sin();
        }
    }
    let mut fitted = calibrate(&biased, &board(), [640, 360], Kind::Fisheye).expect("a lens");
    let spread = view_spread(&biased, None, &board(), Kind::Fisheye, &fitted).expect("a spread");
    assert!(spread.ratio > 3.0 * honest_ratio, "{spread:?}");
    fitted.view_covariance = Some(spread.covariance.clone());
    // The σ reported now cover the truth; the noise's alone are far smaller.
    covered(&fitted);
    for i in 0..4 {
        assert!(
            fitted.sigma(i) > 5.0 * fitted.noise_sigma(i),
            "{i}: {spread:?}"
        );
    }
}
