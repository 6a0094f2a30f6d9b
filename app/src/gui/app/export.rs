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

    /// Asks where the timelines PNG goes; it is taken of the next frame.
    pub(super) fn export_png(&mut self, ctx: &egui::Context) {
        match self.typed_export("timelines.png").or_else(|| {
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
        }
    }

    /// Asks for a screenshot and saves the timelines' part of it to `path`;
    /// the outcome shows up as a notice.
    pub(super) fn request_png(&mut self, ctx: &egui::Context, path: PathBuf) {
        let ppp = ctx.pixels_per_point();
        let input = self.input_file();
        let rect = self.inspect.timeline.rect.unwrap_or(egui::Rect::EVERYTHING);
        let outcome = self.png_outcome.clone();
        let repaint = ctx.clone();
        ctx.request_screenshot(move |image| {
            let region = image.region(&rect, Some(ppp));
            let mut out = gyrolens_core::images::rgba::RgbaImage::new(
                region.size[0] as u32,
                region.size[1] as u32,
            );
            out.data = region.as_raw().to_vec();
            let inputs: Vec<&Path> = input.iter().map(PathBuf::as_path).collect();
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

    /// Shows how the last PNG export went, once it has.
    pub(super) fn take_png_outcome(&mut self) {
        if let Some(message) = self.png_outcome.lock().ok().and_then(|mut m| m.take()) {
            self.notice = Some(message);
        }
    }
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
