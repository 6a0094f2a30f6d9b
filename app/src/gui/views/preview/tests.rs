//! The preview shader against `core`'s CPU undistortion: the same picture and
//! lens rendered offscreen on the software adapter must match it for every model.

use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::lens::projection::angle_of;
use gyrolens_core::lens::undistort::{output_intrinsics, source_position, undistort};
use gyrolens_core::lens::{Intrinsics, Lens, Model};

use crate::gpu::offscreen::render_offscreen;
use crate::gpu::pipeline::{Overlay, Uniforms};
use crate::gui::tests::render_state;

/// A 640×360 picture with detail at every scale: the demo clip's first frame.
fn picture() -> RgbaImage {
    let clip = gyrolens_core::clip::Clip::read(
        "demo.mp4",
        &crate::gui::state::document::DEMO_CLIP,
        &mut |_| {},
    )
    .expect("demo clip");
    let video = clip.video.as_ref().expect("video");
    gyrolens_core::media::h264::decode_frame(
        &crate::gui::state::document::DEMO_CLIP,
        &clip.movie,
        video.track_index,
        0,
    )
    .expect("frame")
    .to_rgba()
}

fn lens(id: &str, c: &[f64], fx: f64) -> Lens {
    Lens {
        model: Model::from_parts(id, c).expect("model"),
        k: Intrinsics {
            fx,
            fy: fx * 1.01,
            cx: 322.5,
            cy: 178.25,
        },
        width: 640,
        height: 360,
        focal_length_mm: None,
    }
}

/// One lens per model, each with every term it has in use.
fn lenses() -> Vec<(&'static str, Lens, f64)> {
    vec![
        ("NoDistortion", lens("pinhole", &[], 400.0), 1.0),
        (
            "OpenCVFisheye",
            lens("opencv_fisheye", &[0.08, -0.03, 0.01, -0.002], 260.0),
            1.4,
        ),
        (
            "OpenCVStandard",
            lens(
                "opencv_standard",
                &[
                    -0.28, 0.09, 1e-3, -8e-4, -0.012, 0.02, -0.01, 0.003, 2e-4, -1e-4, 3e-4, 1e-4,
                    0.01, -0.008,
                ],
                420.0,
            ),
            1.2,
        ),
        ("LensFunPoly3", lens("poly3", &[-0.06], 380.0), 1.1),
        ("LensFunPoly5", lens("poly5", &[-0.09, 0.015], 380.0), 1.1),
        (
            "LensFunPTLens",
            lens("ptlens", &[0.006, -0.02, -0.03], 380.0),
            1.1,
        ),
        (
            "GenericPolynomial",
            lens("generic_polynomial", &[1.0, 0.0, -0.04, 0.0, 0.003], 300.0),
            1.3,
        ),
    ]
}

/// Whether output pixel (x, y) sits where f32 and f64 may legitimately
/// disagree about coverage: its source position within 0.02 px of the edge of
/// what is sampled, or its ray within 1e-4 rad of the radial limit.
fn on_a_coverage_edge(lens: &Lens, out: &Intrinsics, x: u32, y: u32) -> bool {
    let (u, v) = (f64::from(x), f64::from(y));
    let ray = [(u - out.cx) / out.fx, (v - out.cy) / out.fy, 1.0];
    if (angle_of(ray) - lens.model.projection().radial_limit()).abs() < 1e-4 {
        return true;
    }
    let Some([sx, sy]) = source_position(lens, out, u, v) else {
        return false;
    };
    let near = |p: f64, hi: f64| (p + 0.5).abs() < 0.02 || (p - hi + 0.5).abs() < 0.02;
    near(sx, f64::from(lens.width)) || near(sy, f64::from(lens.height))
}

#[test]
fn the_shader_matches_the_cpu_undistortion_for_every_model() {
    let Some(state) = render_state() else { return };
    let src = picture();
    for grid in [false, true] {
        for (name, lens, fov) in lenses() {
            let cpu = undistort(&src, &lens, fov, grid, 2);
            let uniforms = Uniforms::whole_image(
                &lens,
                fov,
                &Overlay {
                    grid,
                    ..Overlay::default()
                },
            )
            .unwrap();
            let gpu = render_offscreen(
                &state.device,
                &state.queue,
                &src,
                &uniforms,
                None,
                (640, 360),
            )
            .unwrap();
            let out = output_intrinsics(&lens, fov);
            let (mut sum, mut worst, mut skipped, mut covered) = (0u64, 0u8, 0, 0);
            for y in 0..360 {
                for x in 0..640 {
                    let (a, b) = (cpu.pixel(x, y), gpu.pixel(x, y));
                    let d = (0..4).map(|k| a[k].abs_diff(b[k])).max().unwrap_or(0);
                    sum += (0..4).map(|k| u64::from(a[k].abs_diff(b[k]))).sum::<u64>();
                    covered += usize::from(a[3] > 0);
                    if on_a_coverage_edge(&lens, &out, x, y) {
                        skipped += 1;
                    } else {
                        worst = worst.max(d);
                    }
                }
            }
            let mean = sum as f64 / (640.0 * 360.0 * 4.0);
            println!(
                "{name} (grid {grid}): mean {mean:.4}/255, worst {worst}/255, {skipped} edge pixels, {covered} covered"
            );
            assert!(
                covered > 640 * 360 / 2,
                "{name}: the lens covers too little to test ({covered} px)"
            );
            assert!(mean < 0.5, "{name}: mean difference {mean:.3}/255");
            assert!(worst < 4, "{name}: worst difference {worst}/255");
            assert!(skipped < 200, "{name}: {skipped} pixels on a coverage edge");
        }
    }
}

#[test]
fn the_shader_stabilizes_as_the_cpu_does() {
    use gyrolens_core::render::{RenderConfig, Renderer};
    use gyrolens_core::stabilize::frame::stabilize_picture;
    use gyrolens_core::stabilize::plan::{StabilizeSettings, Stabilizer};
    use gyrolens_core::stabilize::smooth::Smoothing;
    use gyrolens_core::synth::motion::MotionPreset;
    use gyrolens_core::synth::{SynthConfig, synthesize_clip};

    use crate::gpu::pipeline::LineTable;

    let Some(state) = render_state() else { return };
    let (w, h) = (320, 240);
    let config = RenderConfig {
        synth: SynthConfig {
            frames: 6,
            width: w,
            height: h,
            motion: MotionPreset::Vibration {
                hz: 4.0,
                amplitude_deg: 2.0,
            },
            ..SynthConfig::default()
        },
        ..RenderConfig::default()
    };
    let clip = synthesize_clip(&config.synth).unwrap();
    let picture = Renderer::new(&config).render_frame(4);
    for (smoothing, fov) in [
        (Smoothing::Locked, 1.0),
        (
            Smoothing::LowPass {
                time_constant_s: 0.2,
            },
            1.3,
        ),
    ] {
        let settings = StabilizeSettings {
            smoothing,
            fov_scale: fov,
            ..StabilizeSettings::default()
        };
        let plan = Stabilizer::new(&clip, (w, h), settings)
            .unwrap()
            .plan(&clip, 4)
            .unwrap();
        let cpu = stabilize_picture(&picture, &plan, 2).unwrap();
        let table = LineTable::of(&plan);
        let uniforms = Uniforms::whole_image(&plan.lens, fov, &Overlay::default())
            .unwrap()
            .stabilized(&table);
        let gpu = render_offscreen(
            &state.device,
            &state.queue,
            &picture,
            &uniforms,
            Some(&table),
            (w, h),
        )
        .unwrap();
        // Pixels both cover, and how many only one does (the coverage edge).
        let gyrolens_testkit::compare::Agreement { mean, both, one } =
            gyrolens_testkit::compare::agreement(&cpu, &gpu);
        println!(
            "{smoothing:?}, fov {fov}: mean {mean:.4}/255 over {both} px, {one} on one side only"
        );
        assert!(
            both > (w * h) as usize / 2,
            "{smoothing:?}: {both} px covered"
        );
        assert!(mean < 0.5, "{smoothing:?}: mean difference {mean:.3}/255");
        assert!(
            one < (w + h) as usize,
            "{smoothing:?}: {one} px covered by one only"
        );
    }
}

mod view {
    //! The preview driven through the app (without a GPU: the CPU rendering).

    use egui_kittest::kittest::Queryable as _;
    use gyrolens_core::lens::undistort::output_intrinsics;
    use gyrolens_core::media::ffmpeg::find_ffmpeg;

    use crate::gui::state::document::Source;
    use crate::gui::state::settings::{Mode, Settings};
    use crate::gui::tests::{app, workspace_file};
    use crate::gui::views::preview::LensChoice;
    use crate::gui::views::preview::picture::PictureChoice;

    fn preview_settings() -> Settings {
        Settings {
            mode: Mode::Preview,
            ..Settings::default()
        }
    }

    type App = egui_kittest::Harness<'static, crate::gui::app::GyrolensApp>;

    fn settle(h: &mut App) {
        crate::gui::screenshot::settle(h);
    }

    #[test]
    fn the_embedded_demo_previews_through_the_built_in_decoder() {
        let mut h = app(Source::Demo, preview_settings());
        settle(&mut h);
        h.get_by_label_contains("frame 1 decoded by the built-in H.264 decoder");
        h.get_by_label_contains("not a file ffmpeg can open");
        h.get_by_label_contains("CPU rendering");
        h.get_by_label(">").click();
        settle(&mut h);
        h.get_by_label_contains("frame 2 decoded by");
    }

    #[test]
    fn a_clip_file_previews_through_ffmpeg_when_it_is_on_path() {
        if find_ffmpeg().is_none() {
            println!("notice: ffmpeg is not on PATH; skipping");
            return;
        }
        let mut h = app(
            Source::File(workspace_file("assets/demo.mp4")),
            preview_settings(),
        );
        settle(&mut h);
        h.get_by_label_contains("decoded by ffmpeg (");
        h.get_by_label_contains("ffmpeg is on PATH");
        h.state_mut().settings.decoder = gyrolens_core::media::frames::DecoderPreference::BuiltIn;
        settle(&mut h);
        h.get_by_label_contains("built-in H.264 decoder (rust_h264) (chosen in the settings)");
    }

    #[test]
    fn targets_stills_and_missing_lenses_say_what_is_shown() {
        let mut h = app(Source::Demo, preview_settings());
        h.get_by_label("Checkerboard target").click();
        settle(&mut h);
        h.get_by_label_contains("synthetic Checkerboard target imaged through the lens (640×360)");
        let missing = std::env::temp_dir().join("gyrolens-no-such-still.png");
        h.state_mut().preview.still_entry = missing.display().to_string();
        h.get_by_label("Show").click();
        settle(&mut h);
        h.get_by_label_contains("No picture: ");
        h.get_by_label_contains("gyrolens-no-such-still.png");
        h.state_mut().preview.choice =
            PictureChoice::Still(workspace_file("testkit/fixtures/still/frame1.jpg"));
        settle(&mut h);
        h.get_by_label_contains("still image");
        h.get_by_label("Current fit").click();
        h.run_steps(2);
        h.get_by_label_contains("No lens: the workbench has no fit");
        // The still is shown as recorded, and the way to a lens is named.
        h.get_by_label_contains("Shown as recorded. To undistort it, load a lens profile");
        h.get_by_label_contains(
            "to stabilize it, open the clip with its profile (gyrolens CLIP --lens",
        );
        let placed = h.state_mut().preview.recorded.placement().expect("drawn");
        assert!(placed.image.width() > 100.0, "{placed:?}");
        // The same for the clip's frame under a lens not loaded.
        h.state_mut().preview.choice = PictureChoice::VideoFrame;
        h.get_by_label("Workbench lens").click();
        settle(&mut h);
        h.get_by_label_contains("No lens: no lens is loaded in the workbench");
        h.get_by_label_contains("Shown as recorded.");
    }

    #[test]
    fn the_stabilized_mode_remaps_through_the_telemetry_and_its_offset() {
        use gyrolens_core::stabilize::plan::{StabilizeSettings, Stabilizer};

        let mut h = app(Source::Demo, preview_settings());
        h.state_mut().preview.split = false;
        settle(&mut h);
        h.get_by_label("Stabilized (through the telemetry)").click();
        settle(&mut h);
        h.get_by_label("integrated gyro");
        h.get_by_label("Measure residual motion");
        h.get_by_label_contains("residual motion: not measured yet");
        // Without an optical check there are no measurements to stabilize with.
        h.get_by_label("measured").click();
        h.run_steps(2);
        assert_eq!(
            h.state().preview.stabilized.telemetry,
            crate::gui::views::preview::stabilized::Telemetry::Declared
        );
        let point = eframe::egui::pos2(1000.0, 400.0);
        let read = |h: &mut App| {
            h.hover_at(point);
            h.run_steps(2);
            let p = h.state().preview.readout.expect("a readout");
            (p.undistorted.unwrap(), p.distorted.unwrap())
        };
        let (at, seen) = read(&mut h);
        // Core's stabilization of frame 1 (locked to itself) says the same.
        let expected = {
            let app = h.state();
            let doc = app.doc.as_ref().unwrap();
            let video = doc.clip.video.as_ref().unwrap();
            let s = Stabilizer::new(
                &doc.clip,
                (video.width, video.height),
                StabilizeSettings::default(),
            )
            .unwrap();
            s.plan(&doc.clip, 0)
                .unwrap()
                .source_position(at[0], at[1])
                .unwrap()
        };
        assert!(
            (seen[0] - expected[0]).abs() < 1e-9 && (seen[1] - expected[1]).abs() < 1e-9,
            "{seen:?} vs {expected:?}"
        );
        // Twenty frames on, locked to frame 1, an extra offset moves where it samples.
        h.state_mut().selection.frame = 20;
        settle(&mut h);
        let (_, before) = read(&mut h);
        h.state_mut().preview.stabilized.offset_ms = 10.0;
        settle(&mut h);
        let (_, after) = read(&mut h);
        let moved = (after[0] - before[0]).hypot(after[1] - before[1]);
        assert!(moved > 0.2, "a 10 ms offset moved the sample by {moved} px");
    }

    /// Presses "Measure residual motion" and waits for the run: each
    /// frame's (frame, mean px, σ).
    fn measure_residuals(h: &mut App) -> Vec<(usize, f64, f64)> {
        h.get_by_label("Measure residual motion").click();
        h.run_steps(2);
        let start = std::time::Instant::now();
        while h.state_mut().preview.stabilized.measuring() {
            assert!(
                start.elapsed().as_secs() < 300,
                "the measurement never ended"
            );
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        h.run_steps(3);
        h.state().preview.stabilized.residuals()
    }

    #[test]
    fn residual_motion_is_measured_and_joins_the_timelines() {
        let mut h = app(Source::Demo, preview_settings());
        h.state_mut().preview.stabilized.on = true;
        h.state_mut().selection.frame = 10;
        settle(&mut h);
        let residuals = measure_residuals(&mut h);
        assert_eq!(residuals.len(), 89, "every frame after the first");
        let mean = residuals.iter().map(|r| r.1).sum::<f64>() / residuals.len() as f64;
        assert!(
            mean > 0.0 && mean < 1.0,
            "the demo's telemetry is right: {mean} px"
        );
        h.get_by_label_contains("residual motion: mean");
        h.get_by_label_contains("this frame: ");
        h.get_by_label("remapped on the CPU");
        h.state_mut().settings.mode = Mode::Inspect;
        h.run_steps(3);
        h.get_by_label("Stabilized residual motion (Preview)");
        // On a GPU, the same residuals: every frame within 0.02 px (0.0099
        // here). Before wrong matches were left out, one that jumped to
        // another peak on one side only moved a frame's mean by up to 0.24 px.
        let state = match crate::gpu::device::open(crate::gpu::device::Preference::Software) {
            Ok(state) => state,
            Err(e) => {
                assert!(
                    std::env::var_os("CI").is_none(),
                    "no wgpu adapter on CI: {e}"
                );
                println!("notice: no wgpu adapter ({e}); the GPU measurement is skipped");
                return;
            }
        };
        h.state_mut().settings.mode = Mode::Preview;
        h.state_mut().preview.stabilized.remap_device = Some(state);
        h.run_steps(3);
        let on_gpu = measure_residuals(&mut h);
        h.get_by_label_contains("remapped on the GPU (");
        assert_eq!(on_gpu.len(), residuals.len());
        let worst = residuals
            .iter()
            .zip(&on_gpu)
            .map(|(cpu, gpu)| {
                assert_eq!(cpu.0, gpu.0);
                (cpu.1 - gpu.1).abs()
            })
            .fold(0.0, f64::max);
        assert!(
            worst < 0.02,
            "the GPU's residual is {worst} px from the CPU's"
        );
    }

    #[test]
    fn the_optical_check_s_measurements_can_be_stabilized_with() {
        let mut h = app(
            Source::Demo,
            Settings {
                mode: Mode::Optical,
                ..Settings::default()
            },
        );
        h.run_steps(2);
        h.get_by_label("Check every frame pair").click();
        h.run_steps(2);
        crate::gui::screenshot::settle(&mut h);
        assert!(
            h.state().optical.verified().is_some(),
            "the optical check ran"
        );
        h.state_mut().settings.mode = Mode::Preview;
        h.state_mut().preview.stabilized.on = true;
        settle(&mut h);
        h.get_by_label("measured").click();
        settle(&mut h);
        let changes = h.state().preview.stabilized.changes.clone();
        // The demo's telemetry is right: at most its (observable) offset, well under a ms.
        assert!(changes.len() <= 1, "{changes:?}");
        if let Some(c) = changes.first() {
            assert!(c.starts_with("offset "), "{c}");
            h.get_by_label_contains("using offset ");
        } else {
            h.get_by_label_contains("the measurements agree with the declared telemetry");
        }
    }

    #[test]
    fn play_steps_through_the_frames() {
        let mut h = app(Source::Demo, preview_settings());
        settle(&mut h);
        h.get_by_label("Play").click();
        let start = std::time::Instant::now();
        while h.state().selection.frame < 3 {
            assert!(
                start.elapsed().as_secs() < 60,
                "playing never got to frame 4"
            );
            h.run_steps(1);
            h.state_mut().wait_for_work();
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        assert!(h.state().preview.playing);
        h.run_steps(1);
        h.get_by_label("Pause").click();
        settle(&mut h);
        let stopped = h.state().selection.frame;
        for _ in 0..3 {
            settle(&mut h);
        }
        assert_eq!(h.state().selection.frame, stopped);
        h.get_by_label("|<").click();
        h.run_steps(2);
        assert_eq!(h.state().selection.frame, 0);
    }

    #[test]
    fn the_cursor_reads_both_coordinates_and_they_round_trip() {
        let mut h = app(Source::Demo, preview_settings());
        h.state_mut().preview.split = false;
        settle(&mut h);
        h.hover_at(eframe::egui::pos2(1300.0, 250.0));
        h.run_steps(2);
        let p = h
            .state()
            .preview
            .readout
            .expect("a readout under the cursor");
        let (Some([u, v]), Some([x, y])) = (p.undistorted, p.distorted) else {
            panic!("{p:?}")
        };
        h.get_by_label_contains("cursor: undistorted (");
        // The distorted position, taken back through the lens and the output
        // camera, is the undistorted one.
        let doc = h.state().doc.as_ref().unwrap();
        let lens = gyrolens_core::lens::source::lens_from_clip(&doc.clip, 1)
            .unwrap()
            .lens;
        let out = output_intrinsics(&lens, 1.0);
        let ray = lens.unproject_px([x, y]).unwrap();
        let back = [
            out.fx * ray[0] / ray[2] + out.cx,
            out.fy * ray[1] / ray[2] + out.cy,
        ];
        assert!(
            (back[0] - u).abs() < 1e-6 && (back[1] - v).abs() < 1e-6,
            "{back:?} vs {u} {v}"
        );
        // Far from the centre the fisheye moves pixels inwards.
        let (cx, cy) = (lens.k.cx, lens.k.cy);
        assert!((x - cx).hypot(y - cy) < (u - cx).hypot(v - cy), "{p:?}");
        assert_eq!(h.state().preview.lens_choice, LensChoice::Clip);
    }

    #[test]
    fn the_divider_follows_a_drag_at_normal_speed() {
        use eframe::egui::{Event, Modifiers, PointerButton, pos2};
        let mut h = app(Source::Demo, preview_settings());
        settle(&mut h);
        // Left of the divider the cursor reads the recorded picture's pixel:
        // two readouts there give the picture's scale and place on screen.
        let y = 300.0;
        let recorded_u = |h: &mut App, x: f32| {
            h.hover_at(pos2(x, y));
            h.run_steps(2);
            h.state()
                .preview
                .readout
                .and_then(|r| r.distorted)
                .expect("a readout")[0] as f32
        };
        let (u1, u2) = (recorded_u(&mut h, 500.0), recorded_u(&mut h, 520.0));
        let scale = 20.0 / (u2 - u1);
        let width = 640.0;
        let centre_x = 500.0 - (u1 - (width / 2.0 - 0.5)) * scale;
        let split_u = h.state().preview.split_at * width - 0.5;
        let divider = centre_x + (split_u - (width / 2.0 - 0.5)) * scale;
        let before = h.state().preview.split_at;
        // Pressed on it and moved 60 points in one step, as a quick hand does.
        let press = |h: &mut App, x: f32, pressed: bool| {
            h.event(Event::PointerButton {
                pos: pos2(x, y),
                button: PointerButton::Primary,
                pressed,
                modifiers: Modifiers::NONE,
            });
            h.run_steps(1);
        };
        press(&mut h, divider, true);
        h.hover_at(pos2(divider + 60.0, y));
        h.run_steps(1);
        h.hover_at(pos2(divider + 61.0, y));
        h.run_steps(1);
        press(&mut h, divider + 61.0, false);
        let preview = &h.state().preview;
        assert!(preview.center.is_none(), "the picture was panned instead");
        assert!(
            preview.split_at > before + 0.02,
            "{before} → {}",
            preview.split_at
        );
        // The divider is where the drag ended.
        let moved = (preview.split_at - before) * width * scale;
        assert!((moved - 61.0).abs() < 1.0, "moved {moved} points of 61");
    }
}
