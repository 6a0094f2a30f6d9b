//! The app shell, on top of every view: the toolbar, the status line, the
//! current view drawn through the [`View`] trait, and the one place where
//! what the views asked for is applied ([`apply`]).

mod apply;
mod export;
mod toolbar;

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use eframe::egui;

use super::state::command::Command;
use super::state::document::{self, Document, Source};
use super::state::selection::Selection;
use super::state::settings::{Mode, Settings};
use super::task::Task;
use super::views::inspect::Inspect;
use super::views::matching::Matching;
use super::views::optical::Optical;
use super::views::preview::Preview;
use super::views::preview::stabilized::residual_series;
use super::views::workbench::Workbench;
use super::views::{View, ViewContext};
use crate::theme;

/// The app.
pub struct GyrolensApp {
    /// What is persisted.
    pub settings: Settings,
    /// The loaded file.
    pub doc: Option<Document>,
    /// A load in progress, and what it loads.
    pub loading: Option<(Source, Task<Document>)>,
    /// The last load error.
    pub error: Option<String>,
    /// A short message (e.g. "no file dialog available").
    pub notice: Option<String>,
    /// The selected frame, the inspector's field and the marked time.
    pub selection: Selection,
    /// The inspect view (metadata, findings, timelines, inspector).
    pub inspect: Inspect,
    /// The undistortion preview.
    pub preview: Preview,
    /// The lens workbench.
    pub workbench: Workbench,
    /// The matching view.
    pub matching: Matching,
    /// The optical check view.
    pub optical: Optical,
    /// Where exports go when typed: a PNG file or a folder for the CSV files.
    pub export_entry: String,
    /// The path typed in the Open menu.
    pub open_entry: String,
    frame_entry: String,
    /// Why the position box's entry could not be gone to.
    frame_entry_error: Option<String>,
    png_outcome: Arc<Mutex<Option<String>>>,
    /// How wide a timelines PNG is drawn, px.
    pub png_width: u32,
    /// A corrected clip being written, and where.
    writing: Option<(PathBuf, Task<String>)>,
    /// The lens profile (or a folder of them) every file is read through, if any.
    lens: Option<PathBuf>,
}

impl GyrolensApp {
    /// A new app with `settings`, loading `source`.
    pub fn new(ctx: &egui::Context, settings: Settings, source: Source) -> Self {
        Self::with_lens(ctx, settings, source, None)
    }

    /// [`GyrolensApp::new`], every file read through the lens profile `lens`
    /// (a folder: its best match for the file) instead of its own lens data.
    pub fn with_lens(
        ctx: &egui::Context,
        settings: Settings,
        source: Source,
        lens: Option<PathBuf>,
    ) -> Self {
        // Camera and lens names in CJK, drawn with the system's font where there is one.
        crate::gui::fonts::install(ctx);
        let mut app = Self {
            settings,
            doc: None,
            loading: None,
            error: None,
            notice: None,
            selection: Selection::default(),
            inspect: Inspect::default(),
            preview: Preview::default(),
            workbench: Workbench::default(),
            matching: Matching::default(),
            optical: Optical::default(),
            export_entry: String::new(),
            open_entry: String::new(),
            frame_entry: String::new(),
            frame_entry_error: None,
            png_outcome: Default::default(),
            png_width: 1600,
            writing: None,
            lens,
        };
        app.load(ctx, source);
        app
    }

    /// Installs the GPU undistortion pipeline into eframe's wgpu renderer
    /// (without it the preview shows core's CPU rendering).
    pub fn with_gpu(mut self, render_state: Option<&eframe::egui_wgpu::RenderState>) -> Self {
        if let Some(state) = render_state {
            super::views::preview::renderer::install(state);
            self.preview.max_texture_side = state.device.limits().max_texture_dimension_2d;
            // A software rasterizer remaps slower than the CPU's own threads
            // (docs/benchmarks.md), as the stabilize command's --device auto has it.
            if !crate::gpu::device::is_software(state) {
                self.preview.stabilized.remap_device = Some(state.clone());
            }
        }
        self
    }

    /// Starts loading `source` off the UI thread.
    pub fn load(&mut self, ctx: &egui::Context, source: Source) {
        let ctx = ctx.clone();
        let job = source.clone();
        let lens = self.lens.clone();
        let task = Task::spawn(
            "loading",
            move || ctx.request_repaint(),
            move |progress| document::load(job, lens.as_deref(), progress),
        );
        self.loading = Some((source, task));
    }

    /// The time window the timelines show (camera-clock µs), once drawn.
    pub fn timeline_window(&self) -> Option<(f64, f64)> {
        self.inspect.timeline.visible_us
    }

    /// Waits for a load to finish (for tests and headless rendering).
    pub fn wait_for_load(&mut self) {
        if let Some((_, task)) = &self.loading {
            let result = task.wait();
            self.finish_load(result);
        }
    }

    fn finish_load(&mut self, result: Result<Document, String>) {
        let source = self.loading.take().map(|(s, _)| s);
        match result {
            Ok(doc) => {
                if let Some(Source::File(path)) = &source {
                    self.settings.remember(path.clone());
                }
                if doc.lens_note.is_some() {
                    self.notice = doc.lens_note.clone();
                }
                self.doc = Some(doc);
                self.error = None;
                self.selection = Selection::default();
                self.inspect.reset();
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// Applies a command that needs no window (for tests and headless rendering).
    pub fn apply_command(&mut self, command: Command) {
        let ctx = egui::Context::default();
        self.apply(&ctx, command);
    }

    /// Whether any view's background work is under way (headless rendering waits for it).
    pub fn busy(&self) -> bool {
        self.loading.is_some()
            || self.writing.is_some()
            || self.preview.busy()
            || self.workbench.busy()
            || self.matching.busy()
            || self.optical.busy()
    }

    /// Waits for the load and the current view's work under way (tests and
    /// headless rendering; a view may start more work when next drawn).
    pub fn wait_for_work(&mut self) {
        self.wait_for_load();
        self.wait_for_writing();
        self.view_mut(self.settings.mode).wait();
    }

    /// The view of `mode`.
    fn view_mut(&mut self, mode: Mode) -> &mut dyn View {
        match mode {
            Mode::Inspect => &mut self.inspect,
            Mode::Preview => &mut self.preview,
            Mode::Workbench => &mut self.workbench,
            Mode::Matching => &mut self.matching,
            Mode::Optical => &mut self.optical,
        }
    }

    /// The views other than the one shown (and the optical check, said on
    /// its own) with work under way: their names, for the status line.
    fn working_elsewhere(&mut self) -> Vec<(Mode, &'static str)> {
        let shown = self.settings.mode;
        [
            (Mode::Preview, "Preview"),
            (Mode::Workbench, "Lens workbench"),
            (Mode::Matching, "Matching"),
        ]
        .into_iter()
        .filter(|(m, _)| *m != shown)
        .filter(|(m, _)| self.view_mut(*m).busy())
        .collect()
    }

    /// The status line: a load's progress, a load's error, a notice.
    fn status(&mut self, ui: &mut egui::Ui) {
        // The optical check runs on when its view is left: said here, with a way to stop it.
        let background = self
            .optical
            .background()
            .filter(|_| self.settings.mode != Mode::Optical);
        let elsewhere = self.working_elsewhere();
        if self.loading.is_none()
            && self.writing.is_none()
            && self.error.is_none()
            && self.notice.is_none()
            && background.is_none()
            && elsewhere.is_empty()
        {
            return;
        }
        egui::Panel::bottom("status").show(ui, |ui| {
            if let Some((source, task)) = &self.loading {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.add(
                        egui::ProgressBar::new(task.fraction())
                            .text(format!("loading {}", source.name())),
                    );
                });
                ui.ctx()
                    .request_repaint_after(std::time::Duration::from_millis(50));
            }
            if let Some((path, _)) = &self.writing {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(format!("writing {}…", path.display()));
                });
                ui.ctx()
                    .request_repaint_after(std::time::Duration::from_millis(100));
            }
            if let Some(words) = background {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(words);
                    if ui.small_button("Cancel").clicked() {
                        self.optical.cancel_check();
                    }
                });
                ui.ctx()
                    .request_repaint_after(std::time::Duration::from_millis(250));
            }
            // Work another view started runs on when it is left: said, with a way to stop it.
            for (mode, name) in elsewhere {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(format!("the {name} view is still working"));
                    if ui.small_button(format!("Cancel ({name})")).clicked() {
                        self.view_mut(mode).cancel();
                    }
                });
                ui.ctx()
                    .request_repaint_after(std::time::Duration::from_millis(250));
            }
            if let Some(e) = &self.error {
                ui.colored_label(theme::GAP, format!("Could not open the file: {e}"));
            }
            if let Some(n) = self.notice.clone() {
                ui.horizontal(|ui| {
                    ui.label(n);
                    if ui.small_button("dismiss").clicked() {
                        self.notice = None;
                    }
                });
            }
        });
    }

    /// Draws the whole window.
    pub fn draw(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        if let Some(result) = self.loading.as_ref().and_then(|(_, t)| t.poll()) {
            self.finish_load(result);
        }
        self.take_png_outcome();
        self.take_written();
        let mut commands = self.shortcuts(&ctx);
        egui::Panel::top("toolbar").show(ui, |ui| commands.extend(self.toolbar(ui)));
        self.status(ui);
        if self.doc.is_none() && self.loading.is_some() && self.settings.mode == Mode::Inspect {
            egui::CentralPanel::default().show(ui, |ui| {
                ui.centered_and_justified(|ui| ui.label("Loading…"));
            });
        } else {
            self.draw_view(ui, &mut commands);
        }
        for c in commands {
            self.apply(&ctx, c);
        }
    }

    /// The current view, with what the others offer it.
    fn draw_view(&mut self, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
        let Self {
            settings,
            doc,
            selection,
            inspect,
            preview,
            workbench,
            matching,
            optical,
            ..
        } = self;
        let doc = doc.as_ref();
        match settings.mode {
            Mode::Inspect => {
                let residual = doc.map_or_else(Vec::new, |d| {
                    residual_series(d, &preview.stabilized.residuals())
                });
                let mut cx = ViewContext::new(doc, selection, settings, commands);
                cx.residual = &residual;
                inspect.ui(ui, &mut cx);
            }
            Mode::Preview => {
                // The optical check's measurements, when they are of this clip.
                let verified = optical
                    .verified()
                    .filter(|v| doc.is_some_and(|d| d.source == v.key.source))
                    .map(|v| &v.report);
                let mut cx = ViewContext::new(doc, selection, settings, commands);
                cx.verified = verified;
                cx.workbench_lens = workbench.source.as_ref().map(|s| &s.lens);
                cx.workbench_fit = workbench.fit().map(|f| &f.lens);
                preview.ui(ui, &mut cx);
            }
            Mode::Workbench => {
                workbench.ui(
                    ui,
                    &mut ViewContext::new(doc, selection, settings, commands),
                );
            }
            Mode::Matching => {
                matching.ui(
                    ui,
                    &mut ViewContext::new(doc, selection, settings, commands),
                );
            }
            Mode::Optical => {
                optical.ui(
                    ui,
                    &mut ViewContext::new(doc, selection, settings, commands),
                );
            }
        }
    }
}

impl eframe::App for GyrolensApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.draw(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, &self.settings);
    }
}
