//! The `gyrolens` desktop app (eframe, egui, egui_plot on wgpu).

pub mod app;
pub mod calibrate;
pub mod document;
mod findings_strip;
pub mod frames;
mod heat;
mod layout;
pub mod matching;
pub mod optical;
mod overlays;
mod panels;
pub mod plots;
mod position;
pub mod preview;
pub mod screenshot;
pub mod settings;
mod shutter;
pub mod ticks;
pub mod workbench;

use std::path::PathBuf;

use eframe::egui;

use self::app::GyrolensApp;
use self::document::Source;
use self::settings::Settings;
use crate::Failure;

/// Opens the app on `file`, or on the bundled demo clip.
pub fn run(file: Option<PathBuf>) -> Result<(), Failure> {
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
                GyrolensApp::new(&cc.egui_ctx, settings, source)
                    .with_gpu(cc.wgpu_render_state.as_ref()),
            ))
        }),
    )
    .map_err(|e| Failure::Usage(anyhow::anyhow!("cannot open a window: {e}")))
}

#[cfg(test)]
mod tests;
