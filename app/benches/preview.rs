//! Preview frame time for a 3840×2160 source on whatever wgpu adapter exists
//! (a software rasterizer on machines without a GPU): the WGSL undistortion of
//! the full 4K output, of a window-sized view, and uploading a new 4K picture;
//! then the Stabilized mode on a 1280×720 clip as playback draws it (a new
//! picture and line table each frame, the plan made on the CPU).
//! Run with `cargo bench -p gyrolens --bench preview`.

use std::time::Instant;

use gyrolens::gpu::device::{Preference, open};
use gyrolens::gpu::offscreen::Offscreen;
use gyrolens::gpu::pipeline::{LineTable, Overlay, UndistortRenderer, Uniforms};
use gyrolens_core::lens::{Intrinsics, Lens, Model};
use gyrolens_core::render::target::{FlatTarget, synthetic_target};
use gyrolens_core::stabilize::plan::{StabilizeSettings, Stabilizer};
use gyrolens_core::synth::{SynthConfig, synthesize_clip};

/// Median of `runs` timings of `f`, seconds.
fn median(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    let state = match open(Preference::Software) {
        Ok(s) => s,
        Err(e) => {
            println!("notice: {e}; the preview benchmark is skipped");
            return;
        }
    };
    let info = state.adapter.get_info();
    let (device, queue) = (&state.device, &state.queue);
    let (w, h) = (3840, 2160);
    let lens = Lens {
        model: Model::from_parts("opencv_fisheye", &[0.048, -0.012, 0.0031, -0.0006]).unwrap(),
        k: Intrinsics {
            fx: 1740.0,
            fy: 1740.0,
            cx: 1919.5,
            cy: 1079.5,
        },
        width: w,
        height: h,
        focal_length_mm: None,
    };
    let picture = synthetic_target(&lens, FlatTarget::Checkerboard, 96.0);
    let mut renderer =
        UndistortRenderer::new(device, queue, eframe::wgpu::TextureFormat::Rgba8Unorm);
    let mut generation = 0;
    let upload = median(5, || {
        generation += 1;
        renderer.set_picture(device, queue, &picture, generation);
        let offscreen = Offscreen::new(device, (1, 1));
        offscreen.draw(device, queue, &renderer).expect("draws");
    });
    let overlay = Overlay {
        grid: true,
        split_u: 1500.0,
        ..Overlay::default()
    };
    println!(
        "adapter: {} ({:?}, {:?})",
        info.name, info.device_type, info.backend
    );
    for (label, size, span) in [
        ("full 3840×2160 output", (w, h), [w as f32, h as f32]),
        (
            "1100×620 window (the whole picture, scaled)",
            (1100, 620),
            [w as f32, h as f32],
        ),
        ("1100×620 window at 1:1 zoom", (1100, 620), [1100.0, 620.0]),
    ] {
        let uniforms = Uniforms::new(&lens, 1.2, [-0.5, -0.5], span, &overlay).expect("uniforms");
        renderer.set_uniforms(queue, &uniforms);
        let offscreen = Offscreen::new(device, size);
        offscreen.draw(device, queue, &renderer).expect("warm-up");
        let frame = median(9, || {
            offscreen.draw(device, queue, &renderer).expect("draws")
        });
        println!(
            "  {label}: {:.1} ms per frame ({:.0} fps)",
            frame * 1e3,
            1.0 / frame
        );
    }
    println!(
        "  uploading a new 3840×2160 picture: {:.1} ms",
        upload * 1e3
    );
    stabilized(device, queue);
}

/// Playback of the Stabilized mode at 1280×720: per frame a plan, its line
/// table and a new picture uploaded, and the draw.
fn stabilized(device: &eframe::wgpu::Device, queue: &eframe::wgpu::Queue) {
    let (w, h) = (1280, 720);
    let config = SynthConfig {
        frames: 60,
        width: w,
        height: h,
        ..SynthConfig::default()
    };
    let clip = synthesize_clip(&config).expect("decodes");
    let stabilizer =
        Stabilizer::new(&clip, (w, h), StabilizeSettings::default()).expect("stabilizes");
    let flat = |cell| {
        let lens = Lens {
            model: Model::from_parts("pinhole", &[]).expect("the pinhole"),
            k: Intrinsics {
                fx: f64::from(w),
                fy: f64::from(w),
                cx: f64::from(w) / 2.0 - 0.5,
                cy: f64::from(h) / 2.0 - 0.5,
            },
            width: w,
            height: h,
            focal_length_mm: None,
        };
        synthetic_target(&lens, FlatTarget::Checkerboard, cell)
    };
    let pictures = [flat(40.0), flat(48.0)];
    let mut renderer =
        UndistortRenderer::new(device, queue, eframe::wgpu::TextureFormat::Rgba8Unorm);
    let offscreen = Offscreen::new(device, (w, h));
    let mut n = 0usize;
    let frame = median(21, || {
        n += 1;
        let plan = stabilizer.plan(&clip, n % 60).expect("a plan");
        let table = LineTable::of(&plan);
        let uniforms = Uniforms::whole_image(&plan.lens, 1.0, &Overlay::default())
            .expect("uniforms")
            .stabilized(&table);
        renderer.set_picture(device, queue, &pictures[n % 2], n as u64);
        renderer.set_lines(device, queue, &table, n as u64);
        renderer.set_uniforms(queue, &uniforms);
        offscreen.draw(device, queue, &renderer).expect("draws");
    });
    println!(
        "  stabilized 1280×720 playback (plan, table, picture upload, draw): {:.1} ms per frame ({:.0} fps)",
        frame * 1e3,
        1.0 / frame
    );
}
