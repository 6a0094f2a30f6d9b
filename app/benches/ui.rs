//! The app's whole-frame UI time on a synthetic 10-minute 60 fps clip (1 kHz IMU,
//! OIS and IBIS every frame), measured in a headless harness over 100 frames
//! while the selected frame moves. Run with `cargo bench -p gyrolens --bench ui`.

use std::time::Instant;

use eframe::egui;
use egui_kittest::Harness;
use gyrolens::gui::app::GyrolensApp;
use gyrolens::gui::screenshot::{SIZE, View};
use gyrolens::gui::state::document::Source;
use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
use gyrolens_core::synth::{SynthConfig, synthesize};

fn main() {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../target/bench-ui-10min-60fps.mp4");
    let cfg = SynthConfig {
        frames: 36_000,
        fps: 60.0,
        width: 3840,
        height: 2160,
        ..SynthConfig::default()
    };
    let messages = synthesize(&cfg);
    std::fs::write(
        &path,
        telemetry_only_mp4(
            &messages,
            &SampleTiming::constant_rate(cfg.fps, messages.len()),
        )
        .expect("encodes"),
    )
    .expect("written");
    drop(messages);
    for view in [View::Overview, View::Timelines] {
        let source = Source::File(path.clone());
        let mut h = Harness::builder()
            .with_size(egui::Vec2::from(SIZE))
            .build_eframe(move |cc| GyrolensApp::new(&cc.egui_ctx, view.settings(), source));
        let start = Instant::now();
        h.state_mut().wait_for_load();
        let load = start.elapsed().as_secs_f64();
        h.run_steps(5);
        let mut frames: Vec<f64> = (0..100)
            .map(|i| {
                h.state_mut().selection.frame = i * 360;
                let t = Instant::now();
                h.step();
                t.elapsed().as_secs_f64()
            })
            .collect();
        frames.sort_by(f64::total_cmp);
        println!(
            "{view:?}: load + check {:.2} s; UI frame over 100 frames: median {:.2} ms, p95 {:.2} ms, max {:.2} ms",
            load,
            frames[50] * 1e3,
            frames[95] * 1e3,
            frames[99] * 1e3
        );
    }
}
