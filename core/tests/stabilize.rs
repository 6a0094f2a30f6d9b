//! Stabilization on rendered clips whose truth is known: with right telemetry
//! a still scene seen by a shaking camera stays put to a fraction of a pixel
//! (the locked camera, OIS and IBIS taken out); a gyro planted 5 ms late, a
//! flipped gyro axis or OIS left in moves it by what the truth predicts.

use gyrolens_core::camera::axes::AxisMapping;
use gyrolens_core::camera::orientation::OrientationSource;
use gyrolens_core::clip::Clip;
use gyrolens_core::dic::matcher::Settings;
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::stabilize::frame::stabilize_picture;
use gyrolens_core::stabilize::plan::{FramePlan, StabilizeSettings, Stabilizer};
use gyrolens_core::stabilize::residual::{ResidualFrame, ResidualMotion, residual_motion};
use gyrolens_core::synth::SynthConfig;
use gyrolens_core::synth::faults::{Fault, Faults};
use gyrolens_core::synth::motion::MotionPreset;
use gyrolens_core::synth::synthesize_clip;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

const SIZE: (u32, u32) = (320, 240);
const FRAMES: usize = 7;

/// A rendered clip of a camera that only turns, its telemetry decoded, and its pictures.
struct Rendered {
    clip: Clip,
    pictures: Vec<RgbaImage>,
    renderer: Renderer,
}

fn render(faults: &[&str], stabilizers: usize) -> Rendered {
    let config = RenderConfig {
        synth: SynthConfig {
            frames: FRAMES,
            width: SIZE.0,
            height: SIZE.1,
            motion: MotionPreset::Vibration {
                hz: 4.0,
                amplitude_deg: 2.0,
            },
            translation_scale: 0.0,
            imu_noise: false,
            ois_per_frame: stabilizers,
            ibis_per_frame: stabilizers,
            faults: Faults::new(faults.iter().map(|f| Fault::parse(f).unwrap()).collect()).unwrap(),
            ..SynthConfig::default()
        },
        ..RenderConfig::default()
    };
    let clip = synthesize_clip(&config.synth).unwrap();
    let mut renderer = Renderer::new(&config);
    let pictures = (0..FRAMES).map(|n| renderer.render_frame(n)).collect();
    Rendered {
        clip,
        pictures,
        renderer,
    }
}

impl Rendered {
    fn stabilizer(&self, settings: StabilizeSettings) -> Stabilizer {
        Stabilizer::new(&self.clip, SIZE, settings).unwrap()
    }

    fn plan(&self, s: &Stabilizer, n: usize) -> FramePlan {
        s.plan(&self.clip, n).unwrap()
    }

    /// Frame `n` stabilized against frame 0 (locked): how far its content moved
    /// beyond what `turn` (a ray of frame 0 to where frame n shows it) explains.
    fn moved_beyond(&self, s: &Stabilizer, n: usize, turn: &UnitQuaternion<f64>) -> ResidualMotion {
        let first = stabilize_picture(&self.pictures[0], &self.plan(s, 0), 2).unwrap();
        let plan = self.plan(s, n);
        let later = stabilize_picture(&self.pictures[n], &plan, 2).unwrap();
        let (first, later) = (ResidualFrame::new(&first), ResidualFrame::new(&later));
        residual_motion(&first, &later, &plan.output, turn, &Settings::default()).expect("matches")
    }

    /// Frame `n` stabilized against frame 0: how far its content moved.
    fn moved(&self, s: &Stabilizer, n: usize) -> ResidualMotion {
        self.moved_beyond(s, n, &UnitQuaternion::identity())
    }

    /// The middle `side × side` of frames 0 and `n` stabilized: how far its content moved.
    fn moved_at_centre(&self, s: &Stabilizer, n: usize, side: u32) -> ResidualMotion {
        let crop = |k: usize| {
            let full = stabilize_picture(&self.pictures[k], &self.plan(s, k), 2).unwrap();
            let (x0, y0) = ((SIZE.0 - side) / 2, (SIZE.1 - side) / 2);
            let mut out = RgbaImage::new(side, side);
            for y in 0..side {
                let from = (((y0 + y) * SIZE.0 + x0) * 4) as usize;
                let to = (y * side * 4) as usize;
                out.data[to..to + side as usize * 4]
                    .copy_from_slice(&full.data[from..from + side as usize * 4]);
            }
            out
        };
        let output = self.plan(s, n).output;
        residual_motion(
            &ResidualFrame::new(&crop(0)),
            &ResidualFrame::new(&crop(n)),
            &output,
            &UnitQuaternion::identity(),
            &Settings::default(),
        )
        .expect("matches")
    }

    /// The true camera-to-world rotation when frame `n`'s middle row was exposed.
    fn true_rotation(&self, n: usize, late_us: f64) -> Rotation3<f64> {
        let f = self.clip.frame(n).unwrap();
        let exposure = f.exposure_time_us.unwrap_or(0.0);
        let t = (f.start_timestamp_us + f.end_timestamp_us) / 2.0 - exposure / 2.0;
        self.renderer.truth().camera_to_world(t - late_us)
    }
}

impl Rendered {
    /// The turn from frame 0 to `n` (middle rows) integrated from the true
    /// rates with the camera-x rate negated, in 50 µs midpoint steps.
    fn flipped_pitch_turn(&self, n: usize) -> Rotation3<f64> {
        let middle = |k: usize| {
            let f = self.clip.frame(k).unwrap();
            (f.start_timestamp_us + f.end_timestamp_us) / 2.0
                - f.exposure_time_us.unwrap_or(0.0) / 2.0
        };
        let (from, to) = (middle(0), middle(n));
        let steps = ((to - from) / 50.0).ceil() as usize;
        let dt = (to - from) / steps as f64;
        let mut turn = Rotation3::identity();
        for k in 0..steps {
            let t = from + (k as f64 + 0.5) * dt;
            let body = self.renderer.truth().gyro_dps(t).map(f64::to_radians);
            let [x, y, z] = gyrolens_core::camera::axes::camera_from_body(body);
            turn *= Rotation3::from_scaled_axis(Vector3::new(-x, y, z) * dt * 1e-6);
        }
        turn
    }
}

/// Where the output's centre goes under `turn` (virtual ray → shown ray), px.
fn centre_shift(plan: &FramePlan, turn: &Rotation3<f64>) -> [f64; 2] {
    let r = turn * Vector3::z();
    [plan.output.fx * r.x / r.z, plan.output.fy * r.y / r.z]
}

fn locked(source: OrientationSource) -> StabilizeSettings {
    StabilizeSettings {
        source,
        ..StabilizeSettings::default()
    }
}

#[test]
fn right_telemetry_holds_a_still_scene_to_a_third_of_a_pixel() {
    let clip = render(&[], 6);
    for source in [OrientationSource::Quaternions, OrientationSource::Gyro] {
        let s = clip.stabilizer(locked(source));
        let mut raw_motion = 0.0f64;
        for n in 1..FRAMES {
            let m = clip.moved(&s, n);
            assert!(m.matched > 30, "{source:?} frame {n}: {m:?}");
            assert!(m.largest_px < 0.3, "{source:?} frame {n}: {m:?}");
            let turn = clip.true_rotation(0, 0.0).inverse() * clip.true_rotation(n, 0.0);
            raw_motion = raw_motion.max(turn.angle() * clip.plan(&s, n).output.fx);
        }
        assert!(
            raw_motion > 8.0,
            "the camera moved the picture {raw_motion} px"
        );
    }
}

#[test]
fn a_gyro_five_ms_late_moves_the_picture_by_the_motion_of_five_ms() {
    let late_us = 5000.0;
    let clip = render(&["gyro_offset_ms=5"], 0);
    let s = clip.stabilizer(locked(OrientationSource::Gyro));
    // The telemetry at t shows the true orientation at t − 5 ms, so a pixel of
    // frame n shows the world through E = R(t)·R(t − δ)⁻¹ after the virtual
    // camera S: a direction seen at the centre of frame 0 appears in frame n
    // at S⁻¹·Eₙ⁻¹·E₀·S·z.
    let error = |n: usize| clip.true_rotation(n, 0.0) * clip.true_rotation(n, late_us).inverse();
    let held = clip.true_rotation(0, late_us);
    let (mut largest, mut moved) = (0.0f64, 0.0f64);
    for n in 1..FRAMES {
        let plan = clip.plan(&s, n);
        let turn = held.inverse() * error(n).inverse() * error(0) * held;
        let expected = centre_shift(&plan, &turn);
        largest = largest.max(expected[0].hypot(expected[1]));
        let turn = UnitQuaternion::from_rotation_matrix(&turn);
        let beyond = clip.moved_beyond(&s, n, &turn);
        assert!(
            beyond.mean_px < 0.3,
            "frame {n}: {beyond:?} beyond the expected {expected:?}"
        );
        moved = moved.max(clip.moved(&s, n).mean_px);
    }
    assert!(moved > 0.8, "the picture moved {moved} px");
    assert!(
        largest > 1.0,
        "the planted error moves the picture {largest} px"
    );
    // Told the offset, it holds again.
    let told = clip.stabilizer(StabilizeSettings {
        offset_ms: 5.0,
        ..locked(OrientationSource::Gyro)
    });
    for n in [2, FRAMES - 1] {
        let m = clip.moved(&told, n);
        assert!(m.largest_px < 0.3, "frame {n} with the offset: {m:?}");
    }
}

#[test]
fn a_flipped_gyro_axis_turns_the_picture_twice_that_axis_motion() {
    // Body Y negated is camera x negated: the pitch is corrected the wrong way.
    let clip = render(&["imu_axes=XyZ"], 0);
    let s = clip.stabilizer(locked(OrientationSource::Gyro));
    let mut largest = 0.0f64;
    for n in 1..FRAMES {
        let plan = clip.plan(&s, n);
        // The true turn T from frame 0 to n, and G, the true rates with their
        // camera-x part negated, integrated: a direction frame 0 shows at ray ρ
        // shows in frame n at G·T⁻¹·ρ.
        let truth = clip.true_rotation(0, 0.0).inverse() * clip.true_rotation(n, 0.0);
        let turn = clip.flipped_pitch_turn(n) * truth.inverse();
        let expected = centre_shift(&plan, &turn);
        largest = largest.max(expected[0].hypot(expected[1]));
        let beyond = clip.moved_beyond(&s, n, &UnitQuaternion::from_rotation_matrix(&turn));
        // The turn is taken at the middle row; the error grows over the readout, so
        // the field varies about the prediction by a share of it, its mean does not.
        let size = expected[0].hypot(expected[1]);
        let [x, y] = beyond.mean_vector_px;
        assert!(
            x.hypot(y) < 0.3 + 0.05 * size && beyond.mean_px < 0.3 + 0.1 * size,
            "frame {n}: {beyond:?} beyond the expected {expected:?}"
        );
    }
    assert!(largest > 3.0, "the flip moves the picture {largest} px");
    // The mapping that is true holds it again; the quaternions never flipped.
    let right = clip.stabilizer(StabilizeSettings {
        mapping: Some(AxisMapping::parse("XyZ").unwrap()),
        ..locked(OrientationSource::Gyro)
    });
    let fused = clip.stabilizer(locked(OrientationSource::Quaternions));
    for s in [&right, &fused] {
        let m = clip.moved(s, FRAMES - 1);
        assert!(m.largest_px < 0.3, "{m:?}");
    }
}

#[test]
fn ois_left_in_moves_the_picture_by_its_recorded_shift() {
    let clip = render(&[], 6);
    let s = clip.stabilizer(StabilizeSettings {
        stabilizers: None,
        ..locked(OrientationSource::Quaternions)
    });
    let with = clip.stabilizer(locked(OrientationSource::Quaternions));
    let mut largest = 0.0f64;
    for n in 1..FRAMES {
        // The shift at the middle line, frame n less frame 0: the recorded
        // picture holds the content at output + shift, so left in it moves
        // the content by Δshift (at the centre, where the lens scales by 1).
        let mid = |k: usize| clip.plan(&with, k).lines[SIZE.1 as usize / 2].shift_px;
        let (a, b) = (mid(0), mid(n));
        let expected = [b[0] - a[0], b[1] - a[1]];
        let got = clip.moved_at_centre(&s, n, 100).mean_vector_px;
        let miss = (got[0] - expected[0]).hypot(got[1] - expected[1]);
        largest = largest.max(expected[0].hypot(expected[1]));
        assert!(
            miss < 0.3,
            "frame {n}: moved {got:?}, expected {expected:?}"
        );
    }
    assert!(largest > 0.5, "OIS and IBIS shift the picture {largest} px");
}

#[test]
fn a_gyro_written_in_rad_s_is_held_once_its_scale_is_given() {
    let clip = render(&["gyro_rad_s"], 0);
    let wrong = clip.stabilizer(locked(OrientationSource::Gyro));
    let moved = clip.moved(&wrong, FRAMES - 1);
    assert!(moved.mean_px > 3.0, "{moved:?}");
    let right = clip.stabilizer(StabilizeSettings {
        gyro_scale: 180.0 / std::f64::consts::PI,
        ..locked(OrientationSource::Gyro)
    });
    for n in 1..FRAMES {
        let m = clip.moved(&right, n);
        assert!(m.largest_px < 0.3, "frame {n}: {m:?}");
    }
}
