//! The renderer against the truth it renders: where a known scene point lands,
//! how rolling shutter leans a vertical edge, how OIS and IBIS move the image,
//! and what sensor noise does. Expected values are derived by hand from the
//! lens model, the path and the spec's row timing, not from the renderer.

use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::lens::{Lens, Model, Pinhole};
use gyrolens_core::render::scene::{SceneConfig, Target};
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::schema::header::clip_metadata::ReadoutDirection;
use gyrolens_core::synth::SynthConfig;
use gyrolens_core::synth::motion::MotionPreset;
use gyrolens_core::synth::truth::{Stabilizer, Truth};
use nalgebra::{SMatrix, SVector, Vector3};

/// A small clip with a flat environment and dark marks, no stabilizers, no noise.
fn marks_only(motion: MotionPreset) -> RenderConfig {
    RenderConfig {
        synth: SynthConfig {
            frames: 4,
            width: 480,
            height: 270,
            motion,
            ois_per_frame: 0,
            ibis_per_frame: 0,
            ..SynthConfig::default()
        },
        scene: SceneConfig {
            texture: false,
            marks: 300,
            mark_sigma_deg: 0.4,
            ..SceneConfig::default()
        },
        ..RenderConfig::default()
    }
}

/// The centre of a dark mark near `guess`: a least-squares fit of
/// `background − A·exp(−r²/2s²)` to the green channel within `radius`. (A plain
/// centroid of quantized pixels is biased by ~0.04 px: the faint tails that
/// round to the background are cut unevenly.)
fn mark_centre(img: &RgbaImage, guess: [f64; 2], radius: i64) -> [f64; 2] {
    let mut p = SVector::<f64, 5>::new(guess[0], guess[1], 100.0, 1.5, 128.0);
    let (gx, gy) = (guess[0].round() as i64, guess[1].round() as i64);
    for _ in 0..30 {
        let mut jtj = SMatrix::<f64, 5, 5>::zeros();
        let mut jtr = SVector::<f64, 5>::zeros();
        for y in gy - radius..=gy + radius {
            for x in gx - radius..=gx + radius {
                if x < 0 || y < 0 || x >= i64::from(img.width) || y >= i64::from(img.height) {
                    continue;
                }
                let (dx, dy) = (x as f64 - p[0], y as f64 - p[1]);
                let (q, s2) = (dx * dx + dy * dy, p[3] * p[3]);
                let e = (-q / (2.0 * s2)).exp();
                let j = SVector::<f64, 5>::new(
                    -p[2] * e * dx / s2,
                    -p[2] * e * dy / s2,
                    -e,
                    -p[2] * e * q / (s2 * p[3]),
                    1.0,
                );
                let residual = f64::from(img.pixel(x as u32, y as u32)[1]) - (p[4] - p[2] * e);
                jtj += j * j.transpose();
                jtr += j * residual;
            }
        }
        match jtj.lu().solve(&jtr) {
            Some(step) => p += step,
            None => break,
        }
    }
    [p[0], p[1]]
}

/// Where mark `m` appears in frame `frame`: the pixel whose row's exposure
/// midpoint orientation projects `m` onto that same pixel (a fixed point).
fn expected_pixel(truth: &Truth, lens: &Lens, frame: usize, m: [f64; 3]) -> Option<[f64; 2]> {
    let e = truth.config().exposure_us;
    let mut p = [lens.k.cx, lens.k.cy];
    for _ in 0..20 {
        let t = truth.readout_instant_us(frame, truth.readout_position(p)) - e / 2.0;
        let c = truth.camera_to_world(t).inverse() * Vector3::from(m);
        p = lens.project_px([c.x, c.y, c.z])?;
    }
    Some(p)
}

/// The marks comfortably inside the frame of `lens` for a camera at `truth`'s start.
fn visible_marks(renderer: &Renderer, lens: &Lens, margin: f64) -> Vec<([f64; 3], [f64; 2])> {
    let truth = renderer.truth();
    renderer
        .scene()
        .marks()
        .iter()
        .filter_map(|&m| Some((m, expected_pixel(truth, lens, 0, m)?)))
        .filter(|(_, p)| {
            p[0] > margin
                && p[1] > margin
                && p[0] < f64::from(lens.width) - margin
                && p[1] < f64::from(lens.height) - margin
        })
        .collect()
}

#[test]
fn a_scene_point_appears_where_the_lens_and_the_orientation_put_it() {
    for motion in [MotionPreset::Still, MotionPreset::Handheld] {
        let mut renderer = Renderer::new(&marks_only(motion));
        let lens = renderer.truth().lens_at(0);
        let frame = renderer.render_frame(0);
        let marks = visible_marks(&renderer, &lens, 12.0);
        assert!(marks.len() >= 8, "{} marks in view", marks.len());
        let mut worst: f64 = 0.0;
        for (_, p) in &marks {
            let c = mark_centre(&frame, *p, 6);
            worst = worst.max((c[0] - p[0]).hypot(c[1] - p[1]));
        }
        assert!(
            worst < 0.05,
            "{motion}: worst mark {worst:.4} px from its predicted place"
        );
    }
}

/// The x of the dark→bright or bright→dark edge crossing row `y` within
/// [x0, x1], by the area under the normalized profile (exact for a box-filtered step).
fn edge_x(img: &RgbaImage, y: u32, x0: u32, x1: u32) -> f64 {
    let v = |x: u32| f64::from(img.pixel(x, y)[1]);
    let (left, right) = (v(x0), v(x1));
    let sum: f64 = (x0..=x1).map(|x| (v(x) - left) / (right - left)).sum();
    f64::from(x1) + 0.5 - sum
}

/// A pinhole camera turning at `rate_dps` (camera axes) in front of a far chessboard.
fn turning(direction: ReadoutDirection, rate_dps: [f64; 3]) -> (Renderer, RgbaImage) {
    let (w, h) = (400, 300);
    let lens = Lens::centred(Model::Pinhole(Pinhole), 400.0, w, h, None);
    let config = RenderConfig {
        synth: SynthConfig {
            frames: 1,
            width: w,
            height: h,
            motion: MotionPreset::ConstantRate { rate_dps },
            readout_us: 20_000.0,
            readout_direction: direction,
            exposure_us: 100.0,
            lens: Some(lens),
            ois_per_frame: 0,
            ibis_per_frame: 0,
            ..SynthConfig::default()
        },
        scene: SceneConfig {
            texture: false,
            marks: 0,
            targets: vec![Target::parse("chessboard:5x3:200mm:4").unwrap()],
            ..SceneConfig::default()
        },
        ..RenderConfig::default()
    };
    let mut renderer = Renderer::new(&config);
    let frame = renderer.render_frame(0);
    (renderer, frame)
}

#[test]
fn rolling_shutter_leans_a_vertical_edge_by_rate_times_readout() {
    let mut leans = Vec::new();
    for direction in [ReadoutDirection::TopToBottom, ReadoutDirection::BottomToTop] {
        let (renderer, frame) = turning(direction, [0.0, 30.0, 0.0]);
        let truth = renderer.truth();
        // The board's middle vertical edge is at a = 0 on the plane z = 4 m: azimuth 0.
        // A camera at yaw ψ sees it at x = cx + f·tan(0 − ψ) on every row, and row y
        // is exposed (midpoint) at its readout instant − e/2, yaw ψ = ω·t.
        let omega = 30f64.to_radians();
        let x_at = |y: u32| {
            let r = f64::from(truth.readout_line(0, y));
            let t = (truth.readout_instant_us(0, r) - 50.0 - truth.config().start_us) * 1e-6;
            200.0 + 400.0 * (-omega * t).tan()
        };
        // Rows in the top and bottom square rows of the 6 × 4-square board (0.2 m squares at 4 m: 20 px).
        let (top, bottom) = (125, 175);
        for y in [top, bottom] {
            let guess = x_at(y);
            let measured = edge_x(&frame, y, (guess - 7.0) as u32, (guess + 7.0) as u32);
            assert!(
                (measured - guess).abs() < 0.05,
                "row {y}: edge at {measured:.3}, expected {guess:.3}"
            );
        }
        let measured_lean = edge_x(
            &frame,
            bottom,
            (x_at(bottom) - 7.0) as u32,
            (x_at(bottom) + 7.0) as u32,
        ) - edge_x(
            &frame,
            top,
            (x_at(top) - 7.0) as u32,
            (x_at(top) + 7.0) as u32,
        );
        // By hand: Δx ≈ −f·ω·Δt with Δt = 50 rows of a 20 ms, 300-row readout.
        let hand = -400.0 * omega * 0.020 * 50.0 / 299.0;
        let hand = if direction == ReadoutDirection::BottomToTop {
            -hand
        } else {
            hand
        };
        assert!(
            (measured_lean - hand).abs() < 0.05,
            "{direction:?}: lean {measured_lean:.3} px, by hand {hand:.3}"
        );
        leans.push(measured_lean);
    }
    assert!(
        leans[0] < -0.5 && leans[1] > 0.5,
        "flipping the readout flips the lean: {leans:?}"
    );
}

#[test]
fn ois_and_ibis_move_the_image_by_their_shift_and_roll() {
    let base = marks_only(MotionPreset::Still);
    let mut plain = Renderer::new(&base);
    let lens = plain.truth().lens_at(0);
    let reference = plain.render_frame(0);
    let marks = visible_marks(&plain, &lens, 20.0);
    let centroids: Vec<[f64; 2]> = marks
        .iter()
        .map(|(_, p)| mark_centre(&reference, *p, 6))
        .collect();
    let (ois, ibis, roll_deg) = ([1.25, -0.5], [-0.4, 0.75], 1.5f64);
    let shifted = RenderConfig {
        synth: SynthConfig {
            ois_per_frame: 6,
            ibis_per_frame: 6,
            ois: Stabilizer::Fixed {
                x_px: ois[0],
                y_px: ois[1],
                roll_deg: 0.0,
            },
            ibis: Stabilizer::Fixed {
                x_px: ibis[0],
                y_px: ibis[1],
                roll_deg,
            },
            ..base.synth.clone()
        },
        ..base.clone()
    };
    let frame = Renderer::new(&shifted).render_frame(0);
    // The sensor turns by +β about the principal point, so content turns by −β,
    // then both shifts add: s = c + R(−β)(p − c) + ois + ibis.
    let (cx, cy) = (lens.k.cx, lens.k.cy);
    let (c, s) = (
        (-roll_deg).to_radians().cos(),
        (-roll_deg).to_radians().sin(),
    );
    let mut worst: f64 = 0.0;
    for p in &centroids {
        let (dx, dy) = (p[0] - cx, p[1] - cy);
        let expected = [
            cx + c * dx - s * dy + ois[0] + ibis[0],
            cy + s * dx + c * dy + ois[1] + ibis[1],
        ];
        let got = mark_centre(&frame, expected, 6);
        worst = worst.max((got[0] - expected[0]).hypot(got[1] - expected[1]));
    }
    assert!(worst < 0.05, "worst mark {worst:.4} px off");
}

fn difference_stats(a: &RgbaImage, b: &RgbaImage) -> (f64, f64) {
    let d: Vec<f64> = a
        .data
        .iter()
        .zip(&b.data)
        .enumerate()
        .filter(|(i, _)| i % 4 != 3)
        .map(|(_, (&x, &y))| f64::from(x) - f64::from(y))
        .collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / d.len() as f64;
    (mean, var.sqrt())
}

#[test]
fn a_still_camera_renders_identical_frames_and_noise_of_the_asked_level() {
    let mut config = marks_only(MotionPreset::Still);
    config.scene.texture = true;
    let mut renderer = Renderer::new(&config);
    let (a, b) = (renderer.render_frame(0), renderer.render_frame(3));
    assert!(
        a.data == b.data,
        "a still, noiseless camera must render the same frame twice"
    );
    config.noise_sigma = 2.0;
    let mut renderer = Renderer::new(&config);
    let (a, b) = (renderer.render_frame(0), renderer.render_frame(1));
    // Two independent draws of σ differ by σ·√2 (the quantization adds 1/12 level²).
    let (mean, sd) = difference_stats(&a, &b);
    let expected: f64 = (2.0 * (4.0 + 1.0 / 12.0f64)).sqrt();
    assert!(mean.abs() < 0.02, "mean difference {mean}");
    assert!(
        (sd - expected).abs() / expected < 0.05,
        "difference σ {sd:.3}, expected {expected:.3}"
    );
}

/// The y of the horizontal edge crossing column `x` within [y0, y1] (as [`edge_x`]).
fn edge_y(img: &RgbaImage, x: u32, y0: u32, y1: u32) -> f64 {
    let v = |y: u32| f64::from(img.pixel(x, y)[1]);
    let (top, bottom) = (v(y0), v(y1));
    let sum: f64 = (y0..=y1).map(|y| (v(y) - top) / (bottom - top)).sum();
    f64::from(y1) + 0.5 - sum
}

#[test]
fn a_horizontal_readout_leans_a_horizontal_edge_under_a_pitch() {
    for direction in [ReadoutDirection::LeftToRight, ReadoutDirection::RightToLeft] {
        let (renderer, frame) = turning(direction, [20.0, 0.0, 0.0]);
        let truth = renderer.truth();
        // The board's middle horizontal edge (b = 0 at 4 m) is seen at y = cy + f·tan φ
        // in every column; column x is read (midpoint) at its readout instant − e/2.
        let omega = 20f64.to_radians();
        let y_at = |x: u32| {
            let r = f64::from(truth.readout_line(x, 0));
            let t = (truth.readout_instant_us(0, r) - 50.0 - truth.config().start_us) * 1e-6;
            150.0 + 400.0 * (omega * t).tan()
        };
        // Columns in the leftmost and rightmost of the board's 6 square columns (x 140–260).
        for x in [150, 250] {
            let guess = y_at(x);
            let measured = edge_y(&frame, x, (guess - 7.0) as u32, (guess + 7.0) as u32);
            assert!(
                (measured - guess).abs() < 0.05,
                "{direction:?} column {x}: edge at {measured:.3}, expected {guess:.3}"
            );
        }
        let lean = y_at(250) - y_at(150);
        let flip = if direction == ReadoutDirection::LeftToRight {
            1.0
        } else {
            -1.0
        };
        assert!(lean * flip > 0.5, "{direction:?}: lean {lean:.3} px");
    }
}
