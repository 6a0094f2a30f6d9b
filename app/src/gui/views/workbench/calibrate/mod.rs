//! The workbench's Calibrate section: a video or a folder of stills of a
//! chessboard calibrated in the background (as `gyrolens calibrate` does),
//! then its views, detected corners and residual vectors, the coverage,
//! uncertainty and cross-validation maps, and the lens handed to the
//! workbench to refit, compare and export as any other.

mod draw;
mod job;
#[cfg(test)]
mod tests;

use std::path::PathBuf;
use std::sync::Arc;

use eframe::egui::{self, RichText};
use gyrolens_core::calibrate::board::Board;
use gyrolens_core::calibrate::kind::Kind;
use gyrolens_core::calibrate::session::{FittedModel, Outcome, RollingShutter, SessionSettings};
use gyrolens_core::calibrate::words::{describe_readout, describe_written_readout};
use gyrolens_core::lens::source::{LoadedLens, lens_from_profile};
use gyrolens_core::profile::ProfileFacts;

pub use self::job::Calibrated;
use self::job::{calibrate, read_picture};
use crate::gui::task::{Keyed, Task};
use crate::gui::widgets::picture::PictureView;
use crate::theme;

/// What the calibration view draws over the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overlay {
    /// The selected view's corners and their residual vectors.
    Residuals,
    /// How many corners each cell of the frame saw.
    Coverage,
    /// The projection's 1σ over the frame.
    Uncertainty,
    /// How far two halves of the views, fitted apart, differ.
    CrossValidation,
}

impl Overlay {
    const ALL: [(Overlay, &'static str); 4] = [
        (Overlay::Residuals, "Residuals"),
        (Overlay::Coverage, "Coverage"),
        (Overlay::Uncertainty, "Uncertainty"),
        (Overlay::CrossValidation, "Cross-validation"),
    ];
}

/// The Calibrate section's state.
pub struct Calibrator {
    /// The video or stills folder being typed.
    pub input_entry: String,
    /// The board's inner corners being typed, e.g. "9x6".
    pub board_entry: String,
    /// The square's side being typed, e.g. "25mm".
    pub square_entry: String,
    /// Whether to fit OpenCVFisheye (the first model asked is exported).
    pub fisheye: bool,
    /// Whether to fit a GenericPolynomial too.
    pub generic: bool,
    /// Its coefficient count.
    pub generic_terms: usize,
    /// Whether to fit OpenCVStandard too.
    pub standard: bool,
    /// Whether a video's rolling shutter is fitted with the lens.
    pub rolling_shutter: RollingShutter,
    /// Why the last run could not start or failed.
    pub error: Option<String>,
    /// The run under way.
    pub job: Option<Task<Calibrated>>,
    /// The last finished run.
    pub result: Option<Calibrated>,
    /// Whether the main panel shows the calibration (else the lens).
    pub showing: bool,
    /// What is drawn over the frame.
    pub overlay: Overlay,
    /// The view selected (position among the views fitted).
    pub selected: usize,
    /// How many times the residual vectors are drawn longer.
    pub residual_scale: f64,
    /// The profile path being typed.
    pub export_entry: String,
    /// What the last export did.
    pub export_outcome: Option<String>,
    /// The selected view's picture, by its index among the pictures.
    pictures: Keyed<usize, Arc<gyrolens_core::images::rgba::RgbaImage>>,
    picture: PictureView,
}

impl Default for Calibrator {
    fn default() -> Self {
        Self {
            input_entry: String::new(),
            board_entry: "9x6".into(),
            square_entry: "25mm".into(),
            fisheye: true,
            generic: false,
            generic_terms: 5,
            standard: false,
            rolling_shutter: RollingShutter::Auto,
            error: None,
            job: None,
            result: None,
            showing: false,
            overlay: Overlay::Residuals,
            selected: 0,
            residual_scale: 200.0,
            export_entry: String::new(),
            export_outcome: None,
            pictures: Keyed::default(),
            picture: PictureView::default(),
        }
    }
}

impl Calibrator {
    /// The models asked for, the exported first.
    fn kinds(&self) -> Vec<Kind> {
        let mut kinds = Vec::new();
        if self.fisheye {
            kinds.push(Kind::Fisheye);
        }
        if self.generic {
            kinds.push(Kind::Generic {
                terms: self.generic_terms,
            });
        }
        if self.standard {
            kinds.push(Kind::Standard);
        }
        kinds
    }

    /// Starts a run with the typed settings, or says what is wrong with them.
    pub fn start(&mut self, ctx: &egui::Context) {
        let board = match Board::parse(self.board_entry.trim(), self.square_entry.trim()) {
            Ok(b) => b,
            Err(e) => {
                self.error = Some(e.to_string());
                return;
            }
        };
        let kinds = self.kinds();
        if kinds.is_empty() {
            self.error = Some("choose at least one model".into());
            return;
        }
        if self.input_entry.trim().is_empty() {
            self.error = Some("type a folder of stills or a video of the board".into());
            return;
        }
        let input = PathBuf::from(self.input_entry.trim());
        if !input.exists() {
            self.error = Some(format!("{} does not exist", input.display()));
            return;
        }
        self.error = None;
        let ctx = ctx.clone();
        let mut settings = SessionSettings::new(board, kinds);
        settings.rolling_shutter = self.rolling_shutter;
        self.job = Some(Task::spawn(
            "the calibration",
            move || ctx.request_repaint(),
            move |progress| calibrate(input, &settings, progress),
        ));
    }

    /// Takes a finished run's result.
    pub fn poll(&mut self) {
        let Some(result) = self.job.as_ref().and_then(Task::poll) else {
            return;
        };
        self.job = None;
        match result {
            Ok(done) => self.take(done),
            Err(e) => self.error = Some(e),
        }
    }

    /// Shows a finished run: its first view, its vectors scaled so that the
    /// rms residual is drawn 2 % of the frame's width long.
    fn take(&mut self, done: Calibrated) {
        if let Some(f) = done.report.exported()
            && f.calibration.rms_px > 0.0
        {
            let wanted = 0.02 * f64::from(done.report.size[0]) / f.calibration.rms_px;
            // A round factor: 1, 2 or 5 times a power of ten.
            let power = 10f64.powf(wanted.log10().floor());
            let step = [1.0, 2.0, 5.0, 10.0]
                .into_iter()
                .rfind(|s| s * power <= wanted)
                .unwrap_or(1.0);
            self.residual_scale = (step * power).clamp(1.0, 100_000.0);
        }
        self.result = Some(done);
        self.showing = true;
        self.selected = 0;
        self.pictures.clear();
        self.picture.reset();
    }

    /// The exported model's fit of the last run.
    fn exported(&self) -> Option<&FittedModel> {
        self.result.as_ref()?.report.exported()
    }

    /// The last run's lens as the workbench works on it (read back from its
    /// profile as Gyroflow applies it).
    pub fn lens(&self) -> Option<Result<LoadedLens, String>> {
        let done = self.result.as_ref()?;
        let profile = done.report.profile(&ProfileFacts::default())?;
        let name = format!(
            "calibration of {}",
            done.input
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        );
        Some(lens_from_profile(profile, &name).map_err(|e| e.to_string()))
    }

    /// Writes the last run's profile to `path`.
    pub fn export(&mut self, path: &std::path::Path) {
        let outcome = (|| {
            let done = self.result.as_ref().ok_or("calibrate first")?;
            let profile = done
                .report
                .profile(&ProfileFacts::default())
                .ok_or("no lens was fitted")?;
            let text = profile.to_json().map_err(|e| e.to_string())?;
            let input = PathBuf::from(self.input_entry.trim());
            gyrolens_core::partial::write_complete(path, (text + "\n").as_bytes(), &[&input])
                .map_err(|e| format!("{}: {e}", path.display()))?;
            let readout = describe_written_readout(&done.report, &profile);
            Ok::<_, String>(format!(
                "wrote {} ({} views, asymmetrical: {}{readout})",
                path.display(),
                done.report.views.len(),
                profile.asymmetrical.unwrap_or(false)
            ))
        })();
        self.export_outcome = Some(outcome.unwrap_or_else(|e| format!("not exported: {e}")));
    }

    /// The section in the workbench's source panel; returns the lens when
    /// the user asks to work on it.
    pub fn section(&mut self, ui: &mut egui::Ui) -> Option<Result<LoadedLens, String>> {
        self.poll();
        let mut chosen = None;
        egui::CollapsingHeader::new("Calibrate from a chessboard")
            .default_open(true)
            .show(ui, |ui| {
                ui.add(
                    egui::TextEdit::singleline(&mut self.input_entry)
                        .hint_text("video or folder of stills")
                        .desired_width(ui.available_width().min(220.0)),
                );
                ui.horizontal_wrapped(|ui| {
                    let label = ui.label("board");
                    ui.add(
                        egui::TextEdit::singleline(&mut self.board_entry)
                            .desired_width(ui.available_width().min(50.0)),
                    )
                    .labelled_by(label.id);
                    let label = ui.label("square");
                    ui.add(
                        egui::TextEdit::singleline(&mut self.square_entry)
                            .desired_width(ui.available_width().min(60.0)),
                    )
                    .labelled_by(label.id);
                });
                ui.horizontal_wrapped(|ui| {
                    ui.checkbox(&mut self.fisheye, "OpenCVFisheye");
                    ui.checkbox(&mut self.standard, "OpenCVStandard");
                    ui.checkbox(&mut self.generic, "GenericPolynomial");
                    if self.generic {
                        ui.add(egui::Slider::new(&mut self.generic_terms, 2..=12).text("terms"));
                    }
                });
                ui.horizontal_wrapped(|ui| {
                    ui.label("rolling shutter").on_hover_text(
                        "A video's readout fitted with the lens: each corner projected at its \
                         row's instant, the board's pose a smooth function of time through runs \
                         of five consecutive frames. Auto fits it unless the clip's telemetry \
                         says its readout is 0. Stills are never timed.",
                    );
                    for (mode, name) in [
                        (RollingShutter::Auto, "auto"),
                        (RollingShutter::On, "fit"),
                        (RollingShutter::Off, "off"),
                    ] {
                        ui.selectable_value(&mut self.rolling_shutter, mode, name);
                    }
                });
                match &self.job {
                    Some(job) => {
                        let (done, total) = job.progress();
                        let text = if job.stage() == "fitting" {
                            "fitting…".to_owned()
                        } else {
                            format!("reading {done}/{total} pictures")
                        };
                        ui.add(egui::ProgressBar::new(job.fraction()).text(text));
                    }
                    None => {
                        if ui.button("Calibrate").clicked() {
                            self.start(ui.ctx());
                        }
                    }
                }
                if let Some(e) = &self.error {
                    ui.colored_label(theme::GAP, e);
                }
                if let Some(f) = self.exported() {
                    let c = &f.calibration;
                    ui.label(format!(
                        "{}: rms {:.4} px over {} views",
                        c.kind.name(),
                        c.rms_px,
                        c.views.len()
                    ));
                    let order = self
                        .result
                        .as_ref()
                        .and_then(|d| Some(d.report.timing.as_ref()?.order));
                    if let (Some(d), Some(order)) = (&c.line_delay, order) {
                        ui.label(describe_readout(d, order).trim());
                    }
                    ui.horizontal_wrapped(|ui| {
                        if ui.button("Work on this lens").clicked() {
                            chosen = self.lens();
                        }
                        if ui.button("Show the calibration").clicked() {
                            self.showing = true;
                        }
                    });
                }
            });
        chosen
    }

    /// The calibration's results in the main panel.
    pub fn main_view(&mut self, ui: &mut egui::Ui) {
        let Some(done) = &self.result else {
            ui.label("No calibration yet: run one from the Calibrate section on the left.");
            return;
        };
        let views = done.report.views.len();
        self.selected = self.selected.min(views.saturating_sub(1));
        egui::Panel::right("calibration views")
            .resizable(true)
            .default_size(260.0)
            .show(ui, |ui| self.views_list(ui));
        egui::ScrollArea::vertical().show(ui, |ui| {
            if let Some(done) = &self.result {
                for line in &done.lines {
                    ui.label(RichText::new(line).monospace().size(11.0));
                }
            }
            ui.separator();
            ui.horizontal_wrapped(|ui| {
                for (overlay, name) in Overlay::ALL {
                    ui.selectable_value(&mut self.overlay, overlay, name);
                }
                if self.overlay == Overlay::Residuals {
                    ui.add(
                        egui::DragValue::new(&mut self.residual_scale)
                            .range(1.0..=100_000.0)
                            .prefix("vectors ×"),
                    );
                }
            });
            let image = self.update_picture(ui.ctx());
            if let Some(done) = &self.result {
                let drawing = draw::Drawing {
                    overlay: self.overlay,
                    selected: self.selected,
                    residual_scale: self.residual_scale,
                    image: image.as_ref(),
                };
                draw::frame(ui, &done.report, &drawing, &mut self.picture);
            }
            ui.separator();
            ui.horizontal_wrapped(|ui| {
                ui.add(
                    egui::TextEdit::singleline(&mut self.export_entry)
                        .hint_text("profile JSON path")
                        .desired_width(ui.available_width().min(260.0)),
                );
                if ui.button("Export profile").clicked() {
                    let path = PathBuf::from(self.export_entry.trim());
                    self.export(&path);
                }
            });
            if let Some(o) = &self.export_outcome {
                ui.label(o);
            }
        });
    }

    /// The views fitted, each with its picture, corners, blur and rms.
    fn views_list(&mut self, ui: &mut egui::Ui) {
        let Some(done) = &self.result else { return };
        let report = &done.report;
        ui.heading("Views");
        let found = report
            .searched
            .iter()
            .filter(|s| matches!(s.outcome, Outcome::Found { .. }))
            .count();
        ui.label(format!(
            "{} searched, {found} usable, {} fitted",
            report.searched.len(),
            report.views.len()
        ));
        let fit = report.exported();
        let mut clicked = None;
        egui::ScrollArea::vertical().show(ui, |ui| {
            for (k, view) in report.views.iter().enumerate() {
                let picture = report.view_pictures.get(k).copied().unwrap_or(0);
                let label = report
                    .searched
                    .iter()
                    .find(|s| s.index == picture)
                    .map_or(String::new(), |s| s.label.clone());
                let rms = fit
                    .and_then(|f| f.calibration.views.get(k))
                    .map_or(String::new(), |v| format!(", rms {:.4} px", v.rms_px));
                let text = format!(
                    "{label}: {} corners, blur {:.2} px{rms}",
                    view.corners.len(),
                    view.blur_px
                );
                if ui.selectable_label(self.selected == k, text).clicked() {
                    clicked = Some(k);
                }
            }
            let rejected: Vec<String> = report
                .searched
                .iter()
                .filter_map(|s| match &s.outcome {
                    Outcome::Rejected(why) => Some(format!("{}: {why}", s.label)),
                    Outcome::Unreadable(why) => Some(format!("{}: {why}", s.label)),
                    Outcome::Found { .. } => None,
                })
                .collect();
            if !rejected.is_empty() {
                ui.separator();
                ui.label(RichText::new("Turned down").strong());
                for r in rejected {
                    ui.label(RichText::new(r).small());
                }
            }
        });
        if let Some(k) = clicked {
            self.selected = k;
            self.overlay = Overlay::Residuals;
        }
    }

    /// Reads the selected view's picture when it is not there; the picture, once read.
    fn update_picture(
        &mut self,
        ctx: &egui::Context,
    ) -> Option<Arc<gyrolens_core::images::rgba::RgbaImage>> {
        let done = self.result.as_ref()?;
        let &index = done.report.view_pictures.get(self.selected)?;
        self.pictures.want(&index, || {
            let (ctx, pictures) = (ctx.clone(), Arc::clone(&done.pictures));
            Task::spawn(
                "reading the picture",
                move || ctx.request_repaint(),
                move |_| read_picture(&pictures, index),
            )
        });
        self.pictures.get(&index).cloned()
    }

    /// Whether the selected view's picture is read (tests, screenshots).
    pub fn picture_shown(&self) -> bool {
        self.result
            .as_ref()
            .and_then(|d| d.report.view_pictures.get(self.selected))
            .is_some_and(|i| self.pictures.get(i).is_some())
    }

    /// Whether a run or a picture is under way.
    pub fn busy(&self) -> bool {
        self.job.is_some() || self.pictures.running().is_some()
    }

    /// Drops the run and the picture under way: the view is free at once
    /// and nothing the run still sends is shown (the session itself has no
    /// point to stop at and runs to its end on its own thread).
    pub fn cancel(&mut self) {
        if let Some(job) = self.job.take() {
            job.cancel();
            self.error = Some("the calibration was cancelled".into());
        }
        self.pictures.cancel();
    }

    /// Where the selected view's picture was drawn last (tests).
    pub fn placement(&self) -> Option<crate::gui::widgets::picture::Placement> {
        self.picture.placement()
    }

    /// Waits for the run under way and takes its result (tests, screenshots).
    pub fn finish(&mut self) {
        if let Some(job) = self.job.take() {
            match job.wait() {
                Ok(done) => self.take(done),
                Err(e) => self.error = Some(e),
            }
        }
        self.pictures.wait();
    }
}

/// The board poses of [`demo_stills`]: (yaw, pitch), degrees.
const DEMO_POSES: [(i32, i32); 6] = [(0, 0), (30, 0), (-30, 0), (0, 30), (0, -30), (25, 25)];

/// Writes six 640×360 stills of a 9×6 board of 30 mm squares, turned each
/// way, into `dir` (rendered through the renderer's default lens, noise σ 2):
/// something to calibrate for tests and screenshots.
pub fn demo_stills(dir: &std::path::Path) -> Result<(), String> {
    use gyrolens_core::render::scene::Target;
    use gyrolens_core::render::still::still_view;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for (k, (yaw, pitch)) in DEMO_POSES.iter().enumerate() {
        let distance = [0.35, 0.5, 0.45][k % 3];
        let target = Target::parse(&format!("chessboard:9x6:30mm:{distance}:{yaw}:{pitch}"))
            .map_err(|e| e.to_string())?;
        let (image, _) = still_view(&[target], [640, 360], None, 2.0, 300 + k as u64);
        image
            .write_png(&dir.join(format!("view{k}.png")))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}
