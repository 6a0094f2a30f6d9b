//! The inspector app: a toolbar with the frame selector, metadata and findings
//! on the left, timelines in the middle, the frame inspector and the
//! rolling-shutter view on the right. Panels return commands; `apply` runs them.

use std::path::PathBuf;

use eframe::egui;
use gyrolens_core::export::{CsvStream, write_csv_range};

use super::document::{Document, Loading, Source};
use super::layout;
use super::matching::Matching;
use super::optical::Optical;
use super::panels::{findings, inspector, json_path, metadata};
use super::plots::{TimelineState, timelines};
use super::position::{Position, parse_position};
use super::preview::stabilized::residual_series;
use super::preview::{LensOffer, Preview};
use super::settings::{LeftTab, Mode, RightTab, Settings, Transform};
use super::shutter::rolling_shutter;
use super::workbench::Workbench;
use crate::theme;

/// Something the user asked for, applied after drawing.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Open this file.
    Open(PathBuf),
    /// Show the open dialog.
    OpenDialog,
    /// Select a frame (0-based).
    SelectFrame(usize),
    /// Select the frame at this camera-clock time (µs).
    SelectTime(f64),
    /// Show finding `i` of the report.
    ShowFinding(usize),
    /// Show or hide a plot.
    TogglePlot(&'static str),
    /// Set a plot's transform.
    SetTransform(&'static str, Transform),
    /// Set a plot's time offset, ms.
    SetOffset(&'static str, f64),
    /// Overlay a series (an expression over the timelines' series) on a plot.
    AddOverlay(&'static str, String),
    /// Remove a plot's overlaid series, by its place in the plot's list.
    RemoveOverlay(&'static str, usize),
    /// Export the visible data as CSV (to the typed folder, else one chosen in a dialog).
    ExportCsv,
    /// Export the timelines as PNG (to the typed file, else one chosen in a dialog).
    ExportPng,
}

/// The app.
pub struct GyrolensApp {
    /// What is persisted.
    pub settings: Settings,
    /// The loaded file.
    pub doc: Option<Document>,
    /// A load in progress.
    pub loading: Option<Loading>,
    /// The last load error.
    pub error: Option<String>,
    /// A short message (e.g. "no file dialog available").
    pub notice: Option<String>,
    /// Where exports go when typed: a PNG file or a folder for the CSV files.
    pub export_entry: String,
    /// Selected frame, 0-based.
    pub selected: usize,
    /// The inspector's target field (canonical-JSON path).
    pub target: Option<Vec<String>>,
    /// A time marked on the timelines (a finding's time), µs.
    pub marked_us: Option<f64>,
    /// The undistortion preview.
    pub preview: Preview,
    /// The lens workbench.
    pub workbench: Workbench,
    /// The matching view.
    pub matching: Matching,
    /// The optical check view.
    pub optical: Optical,
    timeline: TimelineState,
    /// Whether a narrow window folded the right panel away.
    narrowing: layout::Narrowing,
    frame_entry: String,
    /// Why the position box's entry could not be gone to.
    frame_entry_error: Option<String>,
    png_outcome: std::sync::Arc<std::sync::Mutex<Option<String>>>,
    /// A timelines PNG asked for, to be taken of the next frame.
    pending_png: Option<PathBuf>,
    /// Which severities the findings panel lists.
    pub findings_filter: super::panels::SeverityFilter,
}

impl GyrolensApp {
    /// A new app with `settings`, loading `source`.
    pub fn new(ctx: &egui::Context, settings: Settings, source: Source) -> Self {
        let mut app = Self {
            settings,
            doc: None,
            loading: None,
            error: None,
            notice: None,
            export_entry: String::new(),
            selected: 0,
            target: None,
            marked_us: None,
            preview: Preview::default(),
            workbench: Workbench::default(),
            matching: Matching::default(),
            optical: Optical::default(),
            timeline: TimelineState::default(),
            narrowing: layout::Narrowing::default(),
            frame_entry: String::new(),
            frame_entry_error: None,
            png_outcome: Default::default(),
            pending_png: None,
            findings_filter: Default::default(),
        };
        app.load(ctx, source);
        app
    }

    /// Installs the GPU undistortion pipeline into eframe's wgpu renderer
    /// (without it the preview shows core's CPU rendering).
    pub fn with_gpu(mut self, render_state: Option<&eframe::egui_wgpu::RenderState>) -> Self {
        if let Some(state) = render_state {
            super::preview::renderer::install(state);
            self.preview.max_texture_side = state.device.limits().max_texture_dimension_2d;
        }
        self
    }

    /// Starts loading `source` off the UI thread.
    pub fn load(&mut self, ctx: &egui::Context, source: Source) {
        let ctx = ctx.clone();
        self.loading = Some(Loading::start(source, move || ctx.request_repaint()));
    }

    /// The time window the timelines show (camera-clock µs), once drawn.
    pub fn timeline_window(&self) -> Option<(f64, f64)> {
        self.timeline.visible_us
    }

    /// Waits for a load to finish (for tests and headless rendering).
    pub fn wait_for_load(&mut self) {
        while let Some(loading) = &self.loading {
            if let Some(result) = loading.poll() {
                self.finish_load(result);
            } else {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
        }
    }

    fn finish_load(&mut self, result: Result<Document, String>) {
        let source = self.loading.take().map(|l| l.source);
        match result {
            Ok(doc) => {
                if let Some(Source::File(path)) = &source {
                    self.settings.remember(path.clone());
                }
                self.doc = Some(doc);
                self.error = None;
                self.selected = 0;
                self.target = None;
                self.marked_us = None;
                self.timeline = TimelineState::default();
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// Applies a command that needs no window (for tests and headless rendering).
    pub fn apply_command(&mut self, command: Command) {
        let ctx = egui::Context::default();
        self.apply(&ctx, command);
    }

    fn apply(&mut self, ctx: &egui::Context, command: Command) {
        match command {
            Command::Open(path) => self.load(ctx, Source::File(path)),
            Command::OpenDialog => match rfd::FileDialog::new().add_filter("video", &["mp4", "mov", "MP4", "MOV"]).pick_file() {
                Some(path) => self.load(ctx, Source::File(path)),
                None => self.notice = Some("No file was chosen (or no file dialog is available here: drop a file on the window, or pass it on the command line).".into()),
            },
            Command::SelectFrame(n) => {
                let frames = self.doc.as_ref().map_or(0, |d| d.clip.frames.len());
                self.selected = n.min(frames.saturating_sub(1));
            }
            Command::SelectTime(t) => {
                if let Some(doc) = &self.doc {
                    self.selected = doc.frame_at(t);
                }
            }
            Command::ShowFinding(i) => {
                if let Some(f) = self.doc.as_ref().and_then(|d| d.report.findings.get(i)) {
                    if let Some(n) = f.location.frame {
                        self.selected = n.saturating_sub(1);
                    }
                    self.target = f.location.field.as_deref().filter(|p| p.starts_with("frame.")).map(json_path);
                    self.marked_us = f.location.time_us;
                    self.settings.right_tab = RightTab::Inspector;
                }
            }
            Command::TogglePlot(id) => {
                let p = self.settings.plot_mut(id);
                p.hidden = !p.hidden;
            }
            Command::SetTransform(id, t) => self.settings.plot_mut(id).transform = t,
            Command::SetOffset(id, ms) => self.settings.plot_mut(id).offset_ms = ms,
            Command::AddOverlay(id, expression) => {
                let list = self.settings.overlays.entry(id.to_owned()).or_default();
                if !list.contains(&expression) {
                    list.push(expression);
                }
            }
            Command::RemoveOverlay(id, i) => {
                if let Some(list) = self.settings.overlays.get_mut(id)
                    && i < list.len()
                {
                    list.remove(i);
                }
            }
            Command::ExportCsv => self.export_csv(),
            Command::ExportPng => match self.typed_export("timelines.png").or_else(|| {
                rfd::FileDialog::new()
                    .set_file_name("timelines.png")
                    .save_file()
            }) {
                Some(path) => {
                    self.pending_png = Some(path);
                    ctx.request_repaint();
                }
                None => {
                    self.notice = Some(
                        "No file was chosen and no file dialog is available here: type a path in the Export menu."
                            .into(),
                    )
                }
            },
        }
    }

    /// The typed export path, if any: as typed for a PNG (`default_name` in
    /// it when it is a folder); a folder for the CSV files (`default_name` "").
    fn typed_export(&self, default_name: &str) -> Option<PathBuf> {
        let typed = self.export_entry.trim();
        if typed.is_empty() {
            return None;
        }
        let path = PathBuf::from(typed);
        Some(if path.is_dir() && !default_name.is_empty() {
            path.join(default_name)
        } else {
            path
        })
    }

    fn export_csv(&mut self) {
        if self.doc.is_none() {
            return;
        }
        let Some(dir) = self
            .typed_export("")
            .or_else(|| rfd::FileDialog::new().pick_folder())
        else {
            self.notice = Some(
                "No folder was chosen and no file dialog is available here: type a folder in the Export menu."
                    .into(),
            );
            return;
        };
        if let Err(e) = std::fs::create_dir_all(&dir) {
            self.notice = Some(format!("cannot make {}: {e}", dir.display()));
            return;
        }
        let Some(doc) = &self.doc else { return };
        let streams = [
            ("imu", CsvStream::Imu),
            ("quaternions", CsvStream::Quaternions),
            ("ois", CsvStream::Ois),
            ("ibis", CsvStream::Ibis),
            ("gps", CsvStream::Gps),
            ("eis", CsvStream::Eis),
            ("lens", CsvStream::Lens),
            ("frames", CsvStream::Frames),
        ];
        let input = self.input_file();
        let inputs: Vec<&std::path::Path> = input.iter().map(PathBuf::as_path).collect();
        let mut written = Vec::new();
        for (name, stream) in streams {
            let path = dir.join(format!("{name}.csv"));
            let range = self.timeline.visible_us;
            // Whole or not at all, and never over the file being read.
            let partial = gyrolens_core::partial::Partial::beside(&path, "part");
            let result = gyrolens_core::partial::refuse_input(&path, &inputs)
                .and_then(|()| std::fs::File::create(&partial.0))
                .and_then(|f| {
                    let mut out = std::io::BufWriter::new(f);
                    write_csv_range(&doc.clip, stream, range, &mut out)?;
                    std::io::Write::flush(&mut out)
                })
                .and_then(|()| partial.finish(&path));
            match result {
                Ok(()) => written.push(name),
                Err(e) => {
                    self.notice = Some(format!("cannot write {}: {e}", path.display()));
                    return;
                }
            }
        }
        self.notice = Some(format!(
            "wrote {} CSV files to {}",
            written.len(),
            dir.display()
        ));
    }

    /// Asks for a screenshot and saves the timelines' part of it to `path`;
    /// the outcome shows up as a notice.
    /// The file the document was read from, which no export may write over.
    fn input_file(&self) -> Option<PathBuf> {
        match self.doc.as_ref().map(|d| &d.source) {
            Some(Source::File(path)) => Some(path.clone()),
            _ => None,
        }
    }

    fn request_png(&mut self, ctx: &egui::Context, path: PathBuf) {
        let ppp = ctx.pixels_per_point();
        let input = self.input_file();
        let rect = self.timeline.rect.unwrap_or(egui::Rect::EVERYTHING);
        let outcome = self.png_outcome.clone();
        let repaint = ctx.clone();
        ctx.request_screenshot(move |image| {
            let region = image.region(&rect, Some(ppp));
            let mut out =
                gyrolens_core::image::RgbaImage::new(region.size[0] as u32, region.size[1] as u32);
            out.data = region.as_raw().to_vec();
            let inputs: Vec<&std::path::Path> = input.iter().map(PathBuf::as_path).collect();
            let message =
                match gyrolens_core::partial::write_complete(&path, &out.encode_png(), &inputs) {
                    Ok(()) => format!("wrote {}", path.display()),
                    Err(e) => format!("{}: {e}", path.display()),
                };
            if let Ok(mut slot) = outcome.lock() {
                *slot = Some(message);
            }
            repaint.request_repaint();
        });
    }

    fn toolbar(&mut self, ui: &mut egui::Ui) -> Vec<Command> {
        let mut commands = Vec::new();
        ui.horizontal_wrapped(|ui| {
            for (mode, label) in [
                (Mode::Inspect, "Inspect"),
                (Mode::Preview, "Preview"),
                (Mode::Workbench, "Lens workbench"),
                (Mode::Matching, "Matching"),
                (Mode::Optical, "Optical"),
            ] {
                ui.selectable_value(&mut self.settings.mode, mode, label);
            }
            ui.separator();
            if ui.button("Open…").on_hover_text("Ctrl+O").clicked() {
                commands.push(Command::OpenDialog);
            }
            ui.menu_button("Recent", |ui| {
                if self.settings.recent.is_empty() {
                    ui.label("No recent files.");
                }
                for path in &self.settings.recent {
                    if ui.button(path.display().to_string()).clicked() {
                        commands.push(Command::Open(path.clone()));
                        ui.close();
                    }
                }
            });
            // The Plots menu stays open while boxes are ticked; a click outside closes it.
            let stay_open = egui::containers::menu::MenuConfig::new()
                .close_behavior(egui::PopupCloseBehavior::CloseOnClickOutside);
            egui::containers::menu::MenuButton::new("Plots")
                .config(stay_open)
                .ui(ui, |ui| {
                    if let Some(doc) = &self.doc {
                        for plot in doc.plots.iter().filter(|p| p.applies(&self.settings)) {
                            let mut shown = !self.settings.plot(plot.id).hidden;
                            if ui.checkbox(&mut shown, plot.title).changed() {
                                commands.push(Command::TogglePlot(plot.id));
                            }
                        }
                    }
                    ui.separator();
                    ui.checkbox(&mut self.settings.euler, "Quaternions as Euler angles");
                    ui.checkbox(&mut self.settings.shifts_in_px, "OIS/IBIS in pixels");
                });
            let stay_open = egui::containers::menu::MenuConfig::new()
                .close_behavior(egui::PopupCloseBehavior::CloseOnClickOutside);
            egui::containers::menu::MenuButton::new("Export")
                .config(stay_open)
                .ui(ui, |ui| {
                    let label = ui.label("to (empty: choose in a dialog)");
                    ui.add(
                        egui::TextEdit::singleline(&mut self.export_entry)
                            .hint_text("PNG file, or a folder for the CSV files")
                            .desired_width(280.0),
                    )
                    .labelled_by(label.id);
                    if ui.button("Timelines as PNG").clicked() {
                        commands.push(Command::ExportPng);
                        ui.close();
                    }
                    if ui.button("Data as CSV").clicked() {
                        commands.push(Command::ExportCsv);
                        ui.close();
                    }
                });
            ui.toggle_value(&mut self.settings.show_left, "Left panel");
            ui.toggle_value(&mut self.settings.show_right, "Right panel");
            ui.separator();
            if let Some(doc) = &self.doc {
                let frames = doc.clip.frames.len();
                let mut frame = self.selected + 1;
                if ui
                    .button("<")
                    .on_hover_text("previous frame (left arrow key)")
                    .clicked()
                {
                    commands.push(Command::SelectFrame(self.selected.saturating_sub(1)));
                }
                let slider = ui.add(egui::Slider::new(&mut frame, 1..=frames.max(1)).text("Frame"));
                if slider.changed() {
                    commands.push(Command::SelectFrame(frame - 1));
                }
                if ui
                    .button(">")
                    .on_hover_text("next frame (right arrow key)")
                    .clicked()
                {
                    commands.push(Command::SelectFrame(self.selected + 1));
                }
                let entry = ui.add(
                    egui::TextEdit::singleline(&mut self.frame_entry)
                        .desired_width(90.0)
                        .hint_text("frame or 1.5s"),
                );
                if entry.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter)) {
                    match parse_position(&self.frame_entry, frames, doc.duration_us()) {
                        Ok(Position::Frame(n)) => commands.push(Command::SelectFrame(n)),
                        Ok(Position::Time(t)) => {
                            commands.push(Command::SelectTime(doc.origin_us() + t));
                        }
                        Err(why) => self.frame_entry_error = Some(why),
                    }
                }
                if entry.changed() {
                    self.frame_entry_error = None;
                }
                if let Some(why) = &self.frame_entry_error {
                    ui.colored_label(theme::GAP, why);
                }
                if let Some(t) = doc.frame_starts_us.get(self.selected) {
                    ui.label(format!("t = {:.3} s", (t - doc.origin_us()) * 1e-6))
                        .on_hover_text(doc.both_times(*t));
                    ui.label(
                        egui::RichText::new(format!("camera {t:.0} µs"))
                            .small()
                            .weak(),
                    );
                }
                ui.separator();
                ui.label(doc.source.short_name())
                    .on_hover_text(doc.source.name());
            }
        });
        commands
    }

    fn shortcuts(&self, ctx: &egui::Context) -> Vec<Command> {
        let mut commands = Vec::new();
        if ctx.input_mut(|i| i.consume_key(egui::Modifiers::COMMAND, egui::Key::O)) {
            commands.push(Command::OpenDialog);
        }
        if !ctx.egui_wants_keyboard_input() {
            // Every press moves one frame, however many arrive in one frame
            // of the UI.
            let presses = |key| ctx.input(|i| i.num_presses(key));
            let (right, left) = (
                presses(egui::Key::ArrowRight),
                presses(egui::Key::ArrowLeft),
            );
            if right != left {
                let target = (self.selected + right).saturating_sub(left);
                commands.push(Command::SelectFrame(target));
            }
        }
        for file in ctx.input(|i| i.raw.dropped_files.clone()) {
            let path = file.path();
            if !path.as_os_str().is_empty() {
                commands.push(Command::Open(path.to_path_buf()));
            }
        }
        commands
    }

    /// Draws the whole window.
    pub fn draw(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        if let Some(result) = self.loading.as_ref().and_then(Loading::poll) {
            self.finish_load(result);
        }
        if let Some(message) = self.png_outcome.lock().ok().and_then(|mut m| m.take()) {
            self.notice = Some(message);
        }
        // Asked for last frame, taken of this one: the menu it was asked from has closed.
        if let Some(path) = self.pending_png.take() {
            self.request_png(&ctx, path);
        }
        let mut commands = self.shortcuts(&ctx);
        egui::Panel::top("toolbar").show(ui, |ui| commands.extend(self.toolbar(ui)));
        if self.loading.is_some() || self.error.is_some() || self.notice.is_some() {
            egui::Panel::bottom("status").show(ui, |ui| {
                if let Some(l) = &self.loading {
                    ui.horizontal(|ui| {
                        ui.spinner();
                        ui.add(
                            egui::ProgressBar::new(l.fraction())
                                .text(format!("loading {}", l.source.name())),
                        );
                    });
                    ctx.request_repaint_after(std::time::Duration::from_millis(50));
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
        match self.settings.mode {
            Mode::Inspect => {}
            Mode::Preview => {
                self.draw_preview(ui);
                for c in commands {
                    self.apply(&ctx, c);
                }
                return;
            }
            Mode::Workbench => {
                self.draw_workbench(ui);
                for c in commands {
                    self.apply(&ctx, c);
                }
                return;
            }
            Mode::Matching => {
                self.draw_matching(ui);
                for c in commands {
                    self.apply(&ctx, c);
                }
                return;
            }
            Mode::Optical => {
                self.draw_optical(ui);
                for c in commands {
                    self.apply(&ctx, c);
                }
                return;
            }
        }
        let Some(doc) = &self.doc else {
            egui::CentralPanel::default().show(ui, |ui| {
                ui.centered_and_justified(|ui| {
                    ui.label(if self.loading.is_some() {
                        "Loading…"
                    } else {
                        "Open a file (Ctrl+O) or drop one here."
                    });
                });
            });
            for c in commands {
                self.apply(&ctx, c);
            }
            return;
        };
        let window = ui.max_rect().width();
        self.narrowing.update(
            window,
            &mut self.settings.show_left,
            &mut self.settings.show_right,
        );
        // Two side panels share the window: each may take 27 % of it.
        {
            layout::side(egui::Panel::left("left"), window, 0.27, 340.0).show_collapsible(
                ui,
                &mut self.settings.show_left,
                |ui| {
                    ui.horizontal(|ui| {
                        ui.selectable_value(
                            &mut self.settings.left_tab,
                            LeftTab::Metadata,
                            "Metadata",
                        );
                        let errors = doc.report.count(gyrolens_core::check::Severity::Error);
                        ui.selectable_value(
                            &mut self.settings.left_tab,
                            LeftTab::Findings,
                            format!("Findings ({errors} errors)"),
                        );
                    });
                    ui.separator();
                    match self.settings.left_tab {
                        LeftTab::Metadata => metadata(ui, doc),
                        LeftTab::Findings => {
                            commands.extend(findings(ui, doc, &mut self.findings_filter))
                        }
                    }
                },
            );
            layout::side(egui::Panel::right("right"), window, 0.27, 420.0).show_collapsible(
                ui,
                &mut self.settings.show_right,
                |ui| {
                    ui.horizontal(|ui| {
                        ui.selectable_value(
                            &mut self.settings.right_tab,
                            RightTab::Inspector,
                            "Frame inspector",
                        );
                        ui.selectable_value(
                            &mut self.settings.right_tab,
                            RightTab::RollingShutter,
                            "Rolling shutter",
                        );
                    });
                    ui.separator();
                    match self.settings.right_tab {
                        RightTab::Inspector => {
                            inspector(ui, doc, self.selected, self.target.as_deref())
                        }
                        RightTab::RollingShutter => rolling_shutter(ui, doc, self.selected),
                    }
                },
            );
        }
        let residual = residual_series(doc, &self.preview.stabilized.residuals());
        egui::CentralPanel::default().show(ui, |ui| {
            commands.extend(timelines(
                ui,
                doc,
                &self.settings,
                &mut self.timeline,
                self.selected,
                self.marked_us,
                &residual,
            ));
        });
        for c in commands {
            self.apply(&ctx, c);
        }
    }
}

impl GyrolensApp {
    fn draw_preview(&mut self, ui: &mut egui::Ui) {
        let doc = self.doc.as_ref();
        // The optical check's measurements, when they are of this clip.
        let report = self
            .optical
            .verified()
            .filter(|v| doc.is_some_and(|d| d.source == v.key.source))
            .map(|v| &v.report);
        let window = ui.max_rect().width();
        layout::side(egui::Panel::left("preview controls"), window, 0.34, 330.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                self.preview
                    .controls(ui, &mut self.settings.decoder, doc, self.selected, report);
            });
        });
        let offer = LensOffer {
            workbench: self.workbench.source.as_ref().map(|s| &s.lens),
            fit: self.workbench.fit().map(|f| &f.lens),
        };
        egui::CentralPanel::default().show(ui, |ui| {
            self.preview.view(
                ui,
                doc,
                &mut self.selected,
                self.settings.decoder,
                &offer,
                report,
            );
        });
    }

    fn draw_workbench(&mut self, ui: &mut egui::Ui) {
        let doc = self.doc.as_ref();
        let window = ui.max_rect().width();
        layout::side(egui::Panel::left("workbench source"), window, 0.34, 380.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                self.workbench.source_panel(ui, doc, self.selected);
            });
        });
        egui::CentralPanel::default().show(ui, |ui| self.workbench.main_panel(ui));
    }
}

impl GyrolensApp {
    fn draw_matching(&mut self, ui: &mut egui::Ui) {
        let window = ui.max_rect().width();
        layout::side(egui::Panel::left("matching controls"), window, 0.34, 340.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                self.matching.controls(ui, self.selected);
            });
        });
        let doc = self.doc.as_ref();
        egui::CentralPanel::default().show(ui, |ui| {
            self.matching
                .view(ui, doc, self.selected, self.settings.decoder);
        });
    }
}

impl GyrolensApp {
    fn draw_optical(&mut self, ui: &mut egui::Ui) {
        let window = ui.max_rect().width();
        layout::side(egui::Panel::left("optical controls"), window, 0.34, 420.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                self.optical.controls(ui, &mut self.selected);
            });
        });
        let doc = self.doc.as_ref();
        egui::CentralPanel::default().show(ui, |ui| {
            self.optical
                .view(ui, doc, &mut self.selected, self.settings.decoder);
        });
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
