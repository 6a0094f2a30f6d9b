//! The timelines' exports: the visible data as CSV files, the timelines as a
//! PNG; never over the file being read, and each file whole or not at all.

use std::path::{Path, PathBuf};

use eframe::egui;
use gyrolens_core::export::csv::{CsvStream, write_csv_range};

use super::GyrolensApp;
use crate::gui::task::Task;
use gyrolens_core::fix::apply::apply;
use gyrolens_core::fix::corrections::Corrections;
use gyrolens_core::fix::write_fixed;
use gyrolens_core::source::FileSource;

use crate::gui::state::document::{DEMO_CLIP, Source};

impl GyrolensApp {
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

    /// The file the document was read from, which no export may write over.
    fn input_file(&self) -> Option<PathBuf> {
        match self.doc.as_ref().map(|d| &d.source) {
            Some(Source::File(path)) => Some(path.clone()),
            _ => None,
        }
    }

    /// Every stream's visible data as CSV files in the typed folder (or one chosen).
    pub(super) fn export_csv(&mut self) {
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
        let inputs: Vec<&Path> = input.iter().map(PathBuf::as_path).collect();
        let mut written = Vec::new();
        for (name, stream) in streams {
            let path = dir.join(format!("{name}.csv"));
            let range = self.inspect.timeline.visible_us;
            // Whole or not at all, and never over the file being read.
            let result = gyrolens_core::partial::refuse_input(&path, &inputs)
                .and_then(|()| gyrolens_core::partial::Partial::create(&path, "part"))
                .and_then(|(partial, f)| {
                    let mut out = std::io::BufWriter::new(f);
                    write_csv_range(&doc.clip, stream, range, &mut out)?;
                    std::io::Write::flush(&mut out)?;
                    partial.finish(&path)
                });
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

    /// A copy of the open clip with `corrections` written to `path`, off the
    /// UI thread (a long clip's copy takes a while): the video's bytes as
    /// they were, never over the file being read, whole or not at all; what
    /// changed said in the status line when it is done.
    pub(super) fn write_corrected(
        &mut self,
        ctx: &egui::Context,
        path: &Path,
        corrections: &Corrections,
    ) {
        let Some(doc) = &self.doc else { return };
        if self.writing.is_some() {
            self.notice = Some("a corrected clip is being written already".into());
            return;
        }
        let clip = std::sync::Arc::clone(&doc.clip);
        let source = doc.source.clone();
        let input = self.input_file();
        let (path, corrections) = (path.to_path_buf(), corrections.clone());
        let ctx = ctx.clone();
        let target = path.clone();
        let task = Task::spawn(
            "writing the corrected clip",
            move || ctx.request_repaint(),
            move |_| {
                let inputs: Vec<&Path> = input.iter().map(PathBuf::as_path).collect();
                write_corrected_clip(&clip, &source, &inputs, &path, &corrections)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))
            },
        );
        self.writing = Some((target, task));
    }

    /// The corrected clip's outcome, once written: into the status line.
    pub(super) fn take_written(&mut self) {
        if let Some(result) = self.writing.as_ref().and_then(|(_, t)| t.poll()) {
            self.writing = None;
            self.notice = Some(result.unwrap_or_else(|e| e));
        }
    }

    /// Waits for a corrected clip being written (tests and headless rendering).
    pub fn wait_for_writing(&mut self) {
        if let Some((_, task)) = self.writing.take() {
            self.notice = Some(task.wait().unwrap_or_else(|e| e));
        }
    }

    /// Writes the timelines as a PNG to the typed path (or one chosen): the
    /// whole stack of plots drawn apart at [`GyrolensApp::png_width`], without
    /// the pointer; the outcome shows up as a notice.
    pub(super) fn export_png(&mut self, ctx: &egui::Context) {
        let Some(doc) = &self.doc else { return };
        let Some(path) = self.typed_export("timelines.png").or_else(|| {
            rfd::FileDialog::new()
                .set_file_name("timelines.png")
                .save_file()
        }) else {
            self.notice = Some(
                "No file was chosen and no file dialog is available here: type a path in the Export menu."
                    .into(),
            );
            return;
        };
        let job = PictureJob {
            source: doc.source.clone(),
            settings: self.settings.clone(),
            lens: self.lens.clone(),
            frame: self.selection.frame,
            width: self.png_width,
        };
        let input = self.input_file();
        let outcome = self.png_outcome.clone();
        let repaint = ctx.clone();
        self.notice = Some(format!("drawing the timelines for {}…", path.display()));
        std::thread::spawn(move || {
            let inputs: Vec<&Path> = input.iter().map(PathBuf::as_path).collect();
            let message = match timelines_picture(job) {
                Ok(picture) => match gyrolens_core::partial::write_complete(
                    &path,
                    &picture.encode_png(),
                    &inputs,
                ) {
                    Ok(()) => format!(
                        "wrote {} ({}×{} px)",
                        path.display(),
                        picture.width,
                        picture.height
                    ),
                    Err(e) => format!("{}: {e}", path.display()),
                },
                Err(e) => format!("the timelines could not be drawn: {e}"),
            };
            if let Ok(mut slot) = outcome.lock() {
                *slot = Some(message);
            }
            repaint.request_repaint();
        });
    }

    /// Shows how the last PNG export went, once it has.
    pub(super) fn take_png_outcome(&mut self) {
        if let Some(message) = self.png_outcome.lock().ok().and_then(|mut m| m.take()) {
            self.notice = Some(message);
        }
    }
}

/// What a timelines picture is drawn from.
struct PictureJob {
    source: Source,
    settings: crate::gui::state::settings::Settings,
    lens: Option<PathBuf>,
    frame: usize,
    width: u32,
}

/// The timelines of the job's clip, drawn apart in a window of their own
/// `width` points wide and as tall as the whole stack (the plots shown,
/// their transforms and overlays as set), with no pointer over them.
fn timelines_picture(job: PictureJob) -> Result<gyrolens_core::images::rgba::RgbaImage, String> {
    use crate::gui::state::settings::Mode;
    let settings = crate::gui::state::settings::Settings {
        mode: Mode::Inspect,
        show_left: false,
        show_right: false,
        ..job.settings
    };
    let (source, lens) = (job.source, job.lens);
    let width = job.width.clamp(320, 8192) as f32;
    let mut harness = egui_kittest::Harness::builder()
        .with_size(egui::vec2(width, 900.0))
        .wgpu()
        .build_eframe(move |cc| {
            GyrolensApp::with_lens(&cc.egui_ctx, settings, source, lens)
                .with_gpu(cc.wgpu_render_state.as_ref())
        });
    harness.state_mut().wait_for_load();
    harness.state_mut().selection.frame = job.frame;
    harness.run_steps(3);
    // Grown until the whole stack fits below the toolbar (the column then
    // needs no scrolling), and widened by the panel's margins so that the
    // picture is `width` wide.
    for _ in 0..4 {
        let window = harness.ctx.content_rect();
        let timeline = &harness.state().inspect.timeline;
        let Some(rect) = timeline.rect else { break };
        let needed = rect.top() + timeline.stack_height + 40.0;
        let wide = width + (window.width() - rect.width());
        if needed <= window.height() && (wide - window.width()).abs() < 0.5 {
            break;
        }
        harness.set_size(egui::vec2(wide, needed.max(window.height()).min(16_000.0)));
        harness.run_steps(3);
    }
    let rect = harness
        .state()
        .inspect
        .timeline
        .rect
        .ok_or("the timelines were not drawn")?;
    let image = harness.render()?;
    let ppp = harness.ctx.pixels_per_point();
    let (x0, y0) = ((rect.left() * ppp) as u32, (rect.top() * ppp) as u32);
    let w = ((rect.width() * ppp) as u32).min(image.width().saturating_sub(x0));
    let h = ((rect.height() * ppp) as u32).min(image.height().saturating_sub(y0));
    let mut out = gyrolens_core::images::rgba::RgbaImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let p = image.get_pixel(x0 + x, y0 + y).0;
            let at = ((y * w + x) * 4) as usize;
            out.data[at..at + 4].copy_from_slice(&p);
        }
    }
    Ok(out)
}

/// `clip` with `corrections` put on it, written to `path` from the bytes of
/// `source` (none of `inputs` written over): what changed, in words.
fn write_corrected_clip(
    clip: &gyrolens_core::clip::Clip,
    source: &Source,
    inputs: &[&Path],
    path: &Path,
    corrections: &Corrections,
) -> Result<String, String> {
    let mut clip = clip.clone();
    let said = apply(&mut clip, corrections).map_err(|e| e.to_string())?;
    gyrolens_core::partial::refuse_input(path, inputs).map_err(|e| e.to_string())?;
    let (partial, file) =
        gyrolens_core::partial::Partial::create(path, "part").map_err(|e| e.to_string())?;
    let mut out = std::io::BufWriter::new(file);
    let report = match source {
        Source::Demo => write_fixed(&DEMO_CLIP, &clip, &mut out),
        Source::File(p) => {
            let bytes = FileSource::open(p).map_err(|e| e.to_string())?;
            write_fixed(&bytes, &clip, &mut out)
        }
    }
    .map_err(|e| e.to_string())?;
    std::io::Write::flush(&mut out).map_err(|e| e.to_string())?;
    drop(out);
    partial.finish(path).map_err(|e| e.to_string())?;
    Ok(format!(
        "wrote {} ({} bytes, the video as it was): {}",
        path.display(),
        report.output_bytes,
        said.join("; ")
    ))
}
