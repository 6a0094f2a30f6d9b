//! The `gyrolens` desktop app (eframe, egui, egui_plot on wgpu). The module
//! map is in `docs/architecture.md`.

// Layers, each depending only on those below it: the state and the task
// type at the bottom, the widgets above them, the views above those, and
// the app shell (and the headless screenshots of it) on top.
pub mod app;
pub mod fonts;
pub mod screenshot;
pub mod state;
pub mod task;
pub mod views;
pub mod widgets;

use std::path::PathBuf;

use eframe::egui;

use self::app::GyrolensApp;
use self::state::document::Source;
use self::state::settings::Settings;
use crate::Failure;

/// Opens the app on `file`, or on the bundled demo clip, read through the
/// lens profile `lens` (a folder: its best match) when one is given.
pub fn run(file: Option<PathBuf>, lens: Option<PathBuf>) -> Result<(), Failure> {
    let source = file.map_or(Source::Demo, Source::File);
    let options = eframe::NativeOptions {
        renderer: eframe::Renderer::Wgpu,
        viewport: egui::ViewportBuilder::default()
            .with_title("gyrolens")
            .with_inner_size([1440.0, 900.0])
            .with_drag_and_drop(true),
        ..Default::default()
    };
    eframe::run_native(
        "gyrolens",
        options,
        Box::new(move |cc| {
            let settings: Settings = cc
                .storage
                .and_then(|s| eframe::get_value(s, eframe::APP_KEY))
                .unwrap_or_default();
            Ok(Box::new(
                GyrolensApp::with_lens(&cc.egui_ctx, settings, source, lens.clone())
                    .with_gpu(cc.wgpu_render_state.as_ref()),
            ))
        }),
    )
    .map_err(|e| Failure::Usage(anyhow::anyhow!("cannot open a window: {e}")))
}

#[cfg(test)]
mod tests;
