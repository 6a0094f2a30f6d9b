//! Rendering speed of ground-truth clips at 1280×720 (30 fps, the default
//! hand-held path, textured scene with a chessboard, OIS and IBIS on): frames per
//! second with one exposure sample and with eight (motion blur), the set-up
//! (ray table and scene textures), and the whole clip written through each
//! available encoder. Run with `cargo bench -p gyrolens-core --bench render`.

use gyrolens_core::media::ffmpeg::find_ffmpeg;
use gyrolens_core::render::encode::EncoderChoice;
use gyrolens_core::render::output::{VideoSettings, write_clip};
use gyrolens_core::render::scene::{SceneConfig, Target};
use gyrolens_core::render::{RenderConfig, Renderer};
use gyrolens_core::synth::SynthConfig;

// Shared bench helpers; not every bench uses all of them.
#[allow(dead_code)]
mod common;

fn config(exposure_samples: u32, frames: usize) -> RenderConfig {
    with_target(exposure_samples, frames, true)
}

fn with_target(exposure_samples: u32, frames: usize, target: bool) -> RenderConfig {
    RenderConfig {
        synth: SynthConfig {
            frames,
            width: 1280,
            height: 720,
            ..SynthConfig::default()
        },
        scene: SceneConfig {
            targets: if target {
                vec![Target::parse("chessboard:9x6:40mm:0.8").expect("target")]
            } else {
                Vec::new()
            },
            ..SceneConfig::default()
        },
        exposure_samples,
        noise_sigma: 1.0,
        ..RenderConfig::default()
    }
}

fn main() {
    println!(
        "1280×720, 30 fps, hand-held, textured scene + chessboard, OIS and IBIS, noise σ = 1:"
    );
    let (setup, _) = common::time(1, || Renderer::new(&config(1, 30)));
    println!(
        "  set-up (ray table, scene textures): {:.0} ms",
        setup * 1e3
    );
    for (samples, target) in [(1, true), (8, true), (1, false), (8, false)] {
        let mut renderer = Renderer::new(&with_target(samples, 30, target));
        let mut frame = 0;
        let (per_frame, best) = common::time(15, || {
            frame += 1;
            renderer.render_frame(frame % 30)
        });
        println!(
            "  {samples} exposure sample{}, {}: {:.1} ms per frame, {:.1} frames/s (best {:.1})",
            if samples == 1 { "" } else { "s" },
            if target {
                "with the chessboard"
            } else {
                "environment only"
            },
            per_frame * 1e3,
            1.0 / per_frame,
            1.0 / best
        );
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target");
    let mut encoders = vec![(EncoderChoice::OpenH264, "OpenH264")];
    if find_ffmpeg().is_some() {
        encoders.push((EncoderChoice::Ffmpeg, "ffmpeg libx264"));
    }
    for (encoder, name) in encoders {
        let out = dir.join("bench-render.mp4");
        let start = std::time::Instant::now();
        write_clip(
            &config(1, 60),
            &out,
            None,
            VideoSettings { encoder, crf: 18 },
            &mut |_, _| {},
        )
        .expect("clip written");
        let t = start.elapsed().as_secs_f64();
        println!(
            "  whole 2 s clip through {name}: {:.2} s, {:.1} frames/s end to end",
            t,
            60.0 / t
        );
    }
}
