//! The stabilization's CPU costs at 1280×720 (a rendered hand-held frame):
//! making the stabilizer for a 10 s clip, planning a frame (a rotation per
//! row), remapping a frame on the CPU (the reference the GPU preview is
//! tested against), and measuring one frame pair's residual motion.
//! Run with `cargo bench -p gyrolens-core --bench stabilize`.

use std::time::Instant;

use gyrolens_core::dic::matcher::Settings;
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::stabilize::frame::stabilize_picture;
use gyrolens_core::stabilize::plan::{StabilizeSettings, Stabilizer, virtual_turn};
use gyrolens_core::stabilize::residual::{ResidualFrame, residual_motion};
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
    let (w, h) = (1280, 720);
    let config = RenderConfig {
        synth: SynthConfig {
            frames: 300,
            width: w,
            height: h,
            ..SynthConfig::default()
        },
        ..RenderConfig::default()
    };
    let clip = synthesize_clip(&config.synth).expect("decodes");
    let mut renderer = Renderer::new(&config);
    let (a, b) = (renderer.render_frame(100), renderer.render_frame(101));
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let settings = StabilizeSettings::default();
    let make = median(5, || {
        Stabilizer::new(&clip, (w, h), settings).expect("a stabilizer");
    });
    let s = Stabilizer::new(&clip, (w, h), settings).expect("a stabilizer");
    let plan = median(21, || {
        s.plan(&clip, 100).expect("a plan");
    });
    let (pa, pb) = (s.plan(&clip, 100).unwrap(), s.plan(&clip, 101).unwrap());
    let remap = median(7, || {
        stabilize_picture(&a, &pa, threads).expect("remaps");
    });
    // Every pixel's position worked out exactly (what the remap did before
    // the mesh), for the comparison.
    let exact = median(3, || {
        let mut out = gyrolens_core::images::rgba::RgbaImage::new(w, h);
        out.fill_rows(threads, |y, row| {
            for x in 0..w {
                let color = pa
                    .source_position(f64::from(x), f64::from(y))
                    .and_then(|p| a.sample_bilinear(p[0], p[1]))
                    .unwrap_or([0, 0, 0, 0]);
                row[x as usize * 4..x as usize * 4 + 4].copy_from_slice(&color);
            }
        });
    });
    let (sa, sb) = (
        stabilize_picture(&a, &pa, threads).unwrap(),
        stabilize_picture(&b, &pb, threads).unwrap(),
    );
    let turn = virtual_turn(&s, 100, 101).expect("a turn");
    let settings = Settings::default();
    // Each frame is made ready once and matched against the frames either
    // side: a frame's cost is making the new one ready and one pair's matches
    // (the frame before is ready, its spline made by the pair before it).
    let before = ResidualFrame::new(&sa);
    residual_motion(
        &before,
        &ResidualFrame::new(&sb),
        &pb.output,
        &turn,
        &settings,
    );
    let residual = median(7, || {
        let after = ResidualFrame::new(&sb);
        residual_motion(&before, &after, &pb.output, &turn, &settings).expect("matches");
    });
    println!("stabilize, {w}×{h}, {threads} threads:");
    println!(
        "  stabilizer for a 10 s clip (quaternions, locked): {:.1} ms",
        make * 1e3
    );
    println!("  plan of a frame ({h} rows): {:.2} ms", plan * 1e3);
    println!(
        "  CPU remap of a frame: {:.1} ms ({:.1} fps); every pixel exact: {:.1} ms ({:.1} fps)",
        remap * 1e3,
        1.0 / remap,
        exact * 1e3,
        1.0 / exact
    );
    println!(
        "  residual motion of a frame pair (the new frame made ready, then matched): {:.1} ms",
        residual * 1e3
    );
}
