//! A lens and a rolling shutter's readout calibrated together from a
//! rendered hand-held recording of a chessboard, against the truth it was
//! rendered with: the board swinging before a camera that reads its rows
//! one after another, each corner seen at its own row's instant.

use gyrolens_core::calibrate::board::Board;
use gyrolens_core::calibrate::corner::RefinedCorner;
use gyrolens_core::calibrate::detect::{BoardCorner, BoardView, ViewSettings, find_board};
use gyrolens_core::calibrate::fit::{FIT_BUDGET, calibrate, calibrate_timed};
use gyrolens_core::calibrate::kind::Kind;
use gyrolens_core::calibrate::motion::Timing;
use gyrolens_core::calibrate::spread::view_spread;
use gyrolens_core::camera::timing::ReadoutOrder;
use gyrolens_core::images::gray::GrayImage;
use gyrolens_core::lens::Lens;
use gyrolens_core::render::scene::Target;
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::synth::SynthConfig;
use gyrolens_core::synth::motion::MotionPreset;
use gyrolens_core::synth::truth::{Stabilizer, Truth};

/// The frames each run centres on: 8 runs over 2 s at 30 fps, each with
/// the two frames either side.
const CENTRES: [usize; 8] = [3, 10, 18, 25, 33, 40, 48, 55];

/// The frames of the runs.
fn frames() -> impl Iterator<Item = usize> {
    CENTRES.iter().flat_map(|&c| c - 2..=c + 2)
}

fn board() -> Board {
    Board::parse("9x6", "30mm").expect("board")
}

/// A 640×360 camera at 30 fps before a 9×6 board 0.4 m away, swinging ±20°
/// at 0.5 Hz, read out over `readout_ms` top row first, noise σ 2.
fn config(readout_ms: f64) -> RenderConfig {
    let none = Stabilizer::Fixed {
        x_px: 0.0,
        y_px: 0.0,
        roll_deg: 0.0,
    };
    let mut config = RenderConfig {
        noise_sigma: 2.0,
        ..RenderConfig::default()
    };
    config.synth = SynthConfig {
        frames: 60,
        fps: 30.0,
        width: 640,
        height: 360,
        readout_us: readout_ms * 1e3,
        motion: MotionPreset::Vibration {
            hz: 0.5,
            amplitude_deg: 20.0,
        },
        ois: none,
        ibis: none,
        seed: 7,
        ..SynthConfig::default()
    };
    config.scene.texture = false;
    config.scene.targets = vec![Target::parse("chessboard:9x6:30mm:0.4").expect("target")];
    config
}

/// The timing of views taken at `times_s`.
fn timing(times_s: Vec<f64>) -> Timing {
    Timing {
        times_s,
        period_s: 1.0 / 30.0,
        order: ReadoutOrder {
            vertical: true,
            reversed: false,
        },
    }
}

/// The recording of [`config`]: the views found in the frames of the runs,
/// their timing, and the truth's lens.
fn recording(readout_ms: f64) -> (Vec<BoardView>, Timing, Lens) {
    let mut renderer = Renderer::new(&config(readout_ms));
    let mut views = Vec::new();
    let mut times = Vec::new();
    for frame in frames() {
        let image = GrayImage::from_rgba(&renderer.render_frame(frame));
        if let Ok(view) = find_board(&image, &board(), &ViewSettings::default()) {
            views.push(view);
            times.push(renderer.truth().frame_start_us(frame) * 1e-6);
        }
    }
    (views, timing(times), renderer.truth().lens_at(0))
}

/// Where the truth of [`config`] puts each corner of the board in the frames
/// of the runs, no picture drawn: the row each corner lands on, read at that
/// row's instant (solved by iterating), every corner with σ 0.01 px. With
/// `frozen`, the camera holds still through each run (at its centre frame's
/// pose) and jumps between runs.
fn exact_views(readout_ms: f64, frozen: bool) -> (Vec<BoardView>, Timing, Lens) {
    let config = config(readout_ms);
    let truth = Truth::new(&config.synth);
    let target = &config.scene.targets[0];
    let lens = truth.lens_at(0);
    let mut views = Vec::new();
    let mut times = Vec::new();
    for (k, frame) in frames().enumerate() {
        let mut corners = Vec::new();
        for (i, j) in (0..6).flat_map(|j| (0..9).map(move |i| (i, j))) {
            let x = target.point(i, j);
            let mut at = Some([320.0, 180.0]);
            for _ in 0..20 {
                at = at.and_then(|q| {
                    let t = if frozen {
                        truth.frame_start_us(CENTRES[k / 5])
                    } else {
                        truth.readout_instant_us(frame, q[1]) - config.synth.exposure_us / 2.0
                    };
                    let p = truth.camera_to_world(t).inverse() * (x - truth.position_m(t));
                    lens.project_px([p.x, p.y, p.z])
                });
            }
            if let Some(position) =
                at.filter(|q| q[0] >= 0.0 && q[0] <= 639.0 && q[1] >= 0.0 && q[1] <= 359.0)
            {
                corners.push(BoardCorner {
                    grid: [i, j],
                    corner: RefinedCorner {
                        position,
                        covariance: [[1e-4, 0.0], [0.0, 1e-4]],
                        blur_px: 0.05,
                        contrast: 100.0,
                        residual_sigma: 0.0,
                        angles: [0.0, 1.5],
                    },
                });
            }
        }
        views.push(BoardView {
            corners,
            turned_down: Vec::new(),
            blur_px: 0.05,
            square_px: 40.0,
        });
        times.push(truth.frame_start_us(frame) * 1e-6);
    }
    (views, timing(times), lens)
}

/// The largest distance (px) between where `fitted` and `truth` send the
/// direction the truth sees at each corner of `views`.
fn worst_miss(fitted: &Lens, truth: &Lens, views: &[BoardView]) -> f64 {
    views
        .iter()
        .flat_map(|v| v.corners.iter().map(|c| c.corner.position))
        .map(|px| {
            let q = fitted
                .project_px(truth.unproject_px(px).expect("a ray"))
                .expect("a pixel");
            (q[0] - px[0]).hypot(q[1] - px[1])
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_rolling_shutter_is_fitted_with_the_lens_and_its_readout_found() {
    let (views, timing, truth) = recording(20.0);
    assert!(views.len() >= 30, "{} views found", views.len());
    let size = [640, 360];
    let still = calibrate(&views, &board(), size, Kind::Fisheye).expect("a still fit");
    let mut rolling = calibrate_timed(
        &views,
        Some(&timing),
        &board(),
        size,
        Kind::Fisheye,
        FIT_BUDGET,
    )
    .expect("a rolling fit");
    // The σ the runs' spread supports, as a session reports it.
    let spread =
        view_spread(&views, Some(&timing), &board(), Kind::Fisheye, &rolling).expect("a spread");
    assert_eq!(spread.fits, 8);
    let delay = rolling.line_delay.as_mut().expect("a line delay");
    let noise = delay.readout_sigma_ms();
    delay.views_sigma_us = spread.line_delay_sigma_us;
    let delay = rolling.line_delay.as_ref().expect("a line delay");
    let (readout, sigma) = (delay.readout_ms(), delay.readout_sigma_ms());
    let (miss_still, miss_rolling) = (
        worst_miss(&still.lens, &truth, &views),
        worst_miss(&rolling.lens, &truth, &views),
    );
    println!(
        "readout {readout:.3} ± {sigma:.3} ms (the noise alone ± {noise:.3}; truth 20); rms {:.3} px still, {:.3} px rolling; \
         worst miss against the truth {miss_still:.3} px still, {miss_rolling:.3} px rolling; \
         {} of {} views moving",
        still.rms_px,
        rolling.rms_px,
        delay.moving_views,
        views.len()
    );
    assert!(delay.observable());
    assert!(
        (readout - 20.0).abs() < 0.2,
        "readout {readout} ms, truth 20"
    );
    assert!(
        (readout - 20.0).abs() < 3.0 * sigma.max(1e-3),
        "{readout} ± {sigma}"
    );
    assert!(sigma < 0.5, "σ {sigma} ms");
    assert!(
        miss_rolling < 0.05,
        "the rolling fit misses by {miss_rolling} px"
    );
    assert!(
        miss_still > 4.0 * miss_rolling,
        "the still fit is not biased? {miss_still}"
    );
    assert!(rolling.rms_px < 0.6 * still.rms_px);
}

#[test]
fn a_global_shutter_gives_a_readout_of_none_within_its_sigma() {
    let (views, timing, truth) = recording(0.0);
    let rolling = calibrate_timed(
        &views,
        Some(&timing),
        &board(),
        [640, 360],
        Kind::Fisheye,
        FIT_BUDGET,
    )
    .expect("a rolling fit");
    let delay = rolling.line_delay.as_ref().expect("a line delay");
    let (readout, sigma) = (delay.readout_ms(), delay.readout_sigma_ms());
    println!("readout {readout:.4} ± {sigma:.4} ms (truth 0)");
    assert!(delay.observable());
    assert!(readout.abs() < 3.0 * sigma, "{readout} ± {sigma}");
    assert!(sigma < 0.5, "σ {sigma} ms");
    assert!(worst_miss(&rolling.lens, &truth, &views) < 0.05);
}

#[test]
fn exact_projections_give_the_readout_and_the_lens_exactly() {
    // The fit's own model error: corners where the truth puts them, no
    // detector. The local polynomial through five frames follows the swing
    // to well under 0.1 % of the readout (through three it erred by 0.2 %).
    let (views, timing, truth) = exact_views(20.0, false);
    let fit = calibrate_timed(
        &views,
        Some(&timing),
        &board(),
        [640, 360],
        Kind::Fisheye,
        FIT_BUDGET,
    )
    .expect("a fit");
    let readout = fit.line_delay.as_ref().expect("a line delay").readout_ms();
    let miss = worst_miss(&fit.lens, &truth, &views);
    println!(
        "readout {readout:.5} ms (truth 20), worst miss {miss:.5} px, rms {:.5} px",
        fit.rms_px
    );
    assert!((readout - 20.0).abs() < 0.01, "readout {readout} ms");
    assert!(miss < 0.005, "{miss} px");
}

#[test]
fn a_board_that_does_not_move_within_its_runs_leaves_the_readout_not_observable() {
    // Eight poses, each held through its five frames: no motion within a
    // run tells the rows' instants apart.
    let (views, timing, truth) = exact_views(20.0, true);
    let fit = calibrate_timed(
        &views,
        Some(&timing),
        &board(),
        [640, 360],
        Kind::Fisheye,
        FIT_BUDGET,
    )
    .expect("a fit");
    let delay = fit.line_delay.as_ref().expect("a line delay");
    println!(
        "readout {:.3} ± {:.3} ms",
        delay.readout_ms(),
        delay.readout_sigma_ms()
    );
    assert!(!delay.observable(), "{delay:?}");
    assert!(worst_miss(&fit.lens, &truth, &views) < 0.005);
}
