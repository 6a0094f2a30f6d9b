//! Headless rendering of the app's views (`gyrolens screenshot`), through the
//! real app and egui's wgpu renderer on whatever adapter exists (a software
//! rasterizer such as Mesa's lavapipe on machines without a GPU).

use clap::ValueEnum;
use eframe::egui;
use egui_kittest::Harness;
use gyrolens_core::images::rgba::RgbaImage;

use super::app::GyrolensApp;
use super::state::command::Command;
use super::state::document::Source;
use super::state::settings::{LeftTab, Mode, RightTab, Settings};

/// A main view of the app.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum View {
    /// Metadata, timelines and the frame inspector.
    Overview,
    /// Timelines alone, full width.
    Timelines,
    /// The checker's findings with the inspector on the finding's field.
    Findings,
    /// The frame inspector.
    Inspector,
    /// The rolling-shutter timing view.
    RollingShutter,
    /// The undistortion preview of the frame, with divider, grid and readout overlay.
    Preview,
    /// The preview stabilized through the telemetry, with the divider and the residual motion.
    Stabilized,
    /// The lens workbench with the clip's lens refit into GenericPolynomial.
    Workbench,
    /// The sub-pixel matches between the frame and the next, one hovered.
    Matching,
    /// The optical check: the telemetry against the pixels.
    Optical,
    /// The workbench's Calibrate section on rendered chessboard stills
    /// (calibrated first, which takes a few seconds).
    Calibration,
}

impl View {
    /// The settings that show this view.
    pub fn settings(self) -> Settings {
        let mut s = Settings::default();
        match self {
            View::Overview => {}
            View::Timelines => {
                s.show_left = false;
                s.show_right = false;
            }
            View::Findings => s.left_tab = LeftTab::Findings,
            View::Inspector => s.show_left = false,
            View::RollingShutter => {
                s.show_left = false;
                s.right_tab = RightTab::RollingShutter;
            }
            View::Preview | View::Stabilized => s.mode = Mode::Preview,
            View::Workbench | View::Calibration => s.mode = Mode::Workbench,
            View::Matching => s.mode = Mode::Matching,
            View::Optical => s.mode = Mode::Optical,
        }
        s
    }
}

/// Window size of screenshots, points.
pub const SIZE: [f32; 2] = [1440.0, 900.0];

/// Builds the real app in a headless harness on `source` with `view`'s layout,
/// waits for the file to load and settles the layout.
pub fn harness(source: Source, view: View, frame: usize) -> Harness<'static, GyrolensApp> {
    let mut harness = Harness::builder()
        .with_size(egui::Vec2::from(SIZE))
        .wgpu()
        .build_eframe(move |cc| {
            GyrolensApp::new(&cc.egui_ctx, view.settings(), source)
                .with_gpu(cc.wgpu_render_state.as_ref())
        });
    harness.state_mut().wait_for_load();
    harness.state_mut().selection.frame = frame;
    if view == View::Findings {
        let first = harness.state().doc.as_ref().and_then(|d| {
            d.report
                .findings
                .iter()
                .position(|f| f.location.frame.is_some())
        });
        if let Some(i) = first {
            harness.state_mut().apply_command(Command::ShowFinding(i));
        }
    }
    if view == View::Inspector {
        // Open one OIS entry to show the per-sample offsets from the frame start.
        harness.state_mut().selection.target =
            Some(vec!["ois".into(), "1".into(), "shiftXNm".into()]);
    }
    if view == View::Preview {
        let preview = &mut harness.state_mut().preview;
        preview.grid = true;
        preview.shutter = true;
        preview.split_at = 0.4;
        settle(&mut harness);
    }
    if view == View::Stabilized {
        harness.state_mut().preview.stabilized.on = true;
        settle(&mut harness);
        settle_residuals(&mut harness);
    }
    if view == View::Workbench {
        let app = harness.state_mut();
        if let Some(doc) = &app.doc {
            app.workbench.load_from_clip(doc, frame);
        }
        app.workbench.auto_terms = false;
        app.workbench.terms = 4;
    }
    if view == View::Matching {
        settle(&mut harness);
        // Hover the grid point nearest the picture's centre to show its numbers.
        let app = harness.state();
        let target = app.matching.field().and_then(|field| {
            let b = app.doc.as_ref()?.clip.video.as_ref()?;
            let centre = [f64::from(b.width) / 2.0, f64::from(b.height) / 2.0];
            field
                .iter()
                .filter(|f| f.result.is_ok())
                .min_by(|p, q| {
                    let d = |f: &&gyrolens_core::dic::field::FieldPoint| {
                        (f.point[0] as f64 - centre[0]).hypot(f.point[1] as f64 - centre[1])
                    };
                    d(p).total_cmp(&d(q))
                })
                .and_then(|f| {
                    app.matching
                        .screen_position([f.point[0] as f64, f.point[1] as f64])
                })
        });
        if let Some(p) = target {
            harness.hover_at(p);
        }
    }
    if view == View::Optical {
        let app = harness.state_mut();
        if let Some(source) = app.doc.as_ref().map(|d| d.source.clone()) {
            app.optical
                .request(source, crate::gui::views::optical::Depth::Full);
        }
        settle(&mut harness);
    }
    if view == View::Calibration {
        settle_calibration(&mut harness);
    }
    harness.run_steps(4);
    harness
}

/// Calibrates the demo stills (written to a temporary folder) and runs
/// frames until the first view's picture is drawn.
pub fn settle_calibration(harness: &mut Harness<'static, GyrolensApp>) {
    let dir = std::env::temp_dir().join(format!("gyrolens-calibration-{}", std::process::id()));
    if let Err(e) = crate::gui::views::workbench::calibrate::demo_stills(&dir) {
        harness.state_mut().workbench.calibrator.error = Some(e);
        return;
    }
    let ctx = harness.ctx.clone();
    let calibrator = &mut harness.state_mut().workbench.calibrator;
    calibrator.input_entry = dir.display().to_string();
    calibrator.square_entry = "30mm".into();
    calibrator.generic = true;
    calibrator.start(&ctx);
    calibrator.finish();
    calibrator.overlay = crate::gui::views::workbench::calibrate::Overlay::Uncertainty;
    // The picture names the stills by what they are, never by the temporary
    // folder they were written to.
    let folder = dir.display().to_string();
    let name = dir
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    calibrator.input_entry = "demo-stills/".into();
    if let Some(done) = &mut calibrator.result {
        for line in &mut done.lines {
            *line = line
                .replace(&folder, "demo-stills")
                .replace(&name, "demo-stills");
        }
    }
    settle(harness);
}

/// Runs frames until the file is loaded and the view's work is done, and
/// drawing starts nothing new (each frame may ask for new work: commands
/// from one frame are applied after it is drawn, so the next asks for their
/// results); three minutes at most.
pub fn settle(harness: &mut Harness<'static, GyrolensApp>) {
    let start = std::time::Instant::now();
    while start.elapsed() < std::time::Duration::from_secs(180) {
        harness.run_steps(2);
        if !harness.state().busy() {
            break;
        }
        harness.state_mut().wait_for_work();
    }
    harness.run_steps(2);
}

/// Measures the stabilized preview's residual motion over the clip and runs
/// frames until it is done (two minutes at most).
pub fn settle_residuals(harness: &mut Harness<'static, GyrolensApp>) {
    let ctx = harness.ctx.clone();
    let app = harness.state_mut();
    if let Some(doc) = &app.doc {
        app.preview
            .stabilized
            .measure(&ctx, doc, app.settings.decoder);
    }
    let start = std::time::Instant::now();
    while harness.state_mut().preview.stabilized.measuring()
        && start.elapsed() < std::time::Duration::from_secs(120)
    {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    harness.run_steps(3);
}

/// Renders `view` of `source` (for `gyrolens screenshot`, which writes it as a PNG).
pub fn screenshot(source: Source, view: View, frame: usize) -> Result<RgbaImage, String> {
    let mut harness = harness(source, view, frame);
    let image = harness.render()?;
    let mut out = RgbaImage::new(image.width(), image.height());
    out.data = image.as_raw().clone();
    Ok(out)
}
