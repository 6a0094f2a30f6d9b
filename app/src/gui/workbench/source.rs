//! Where the workbench's lens comes from besides a single file: a folder of
//! profiles scanned in the background and searched, or typed coefficients.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, channel};

use eframe::egui;
use gyrolens_core::lens::library::{Library, scan};
use gyrolens_core::lens::source::LoadedLens;
use gyrolens_core::lens::{Intrinsics, Lens, Model};
use gyrolens_core::profile::ProfileFacts;

/// Rows of search results shown.
const SHOWN: usize = 200;

/// A folder of profiles: its path, scan and search.
#[derive(Default)]
pub struct LibraryState {
    /// The folder path being typed.
    pub folder_entry: String,
    /// The search words.
    pub search: String,
    /// The scanned folder.
    pub library: Option<Library>,
    scanning: Option<(Receiver<Library>, Arc<AtomicUsize>)>,
}

impl LibraryState {
    /// Starts scanning `dir` in the background.
    pub fn scan(&mut self, ctx: &egui::Context, dir: PathBuf) {
        self.folder_entry = dir.display().to_string();
        let (sender, receiver) = channel();
        let done = Arc::new(AtomicUsize::new(0));
        let counter = Arc::clone(&done);
        let ctx = ctx.clone();
        std::thread::spawn(move || {
            let library = scan(&dir, &mut |n| {
                counter.store(n, Ordering::Relaxed);
                if n % 500 == 0 {
                    ctx.request_repaint();
                }
                true
            });
            let _ = sender.send(library);
            ctx.request_repaint();
        });
        self.scanning = Some((receiver, done));
    }

    /// Waits for a scan to finish (tests).
    pub fn wait(&mut self) {
        if let Some((receiver, _)) = self.scanning.take()
            && let Ok(library) = receiver.recv()
        {
            self.library = Some(library);
        }
    }

    /// The folder controls and the results; returns a profile the user picked.
    pub fn ui(&mut self, ui: &mut egui::Ui) -> Option<PathBuf> {
        if let Some((receiver, _)) = &self.scanning {
            match receiver.try_recv() {
                Ok(library) => {
                    self.library = Some(library);
                    self.scanning = None;
                }
                Err(std::sync::mpsc::TryRecvError::Empty) => {}
                // The scan died without a result: stop waiting for it.
                Err(std::sync::mpsc::TryRecvError::Disconnected) => self.scanning = None,
            }
        }
        ui.label("Browse a folder of profiles");
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.folder_entry)
                    .hint_text("folder of .json profiles")
                    .desired_width(180.0),
            );
            if ui.button("Scan").clicked() && !self.folder_entry.trim().is_empty() {
                let dir = PathBuf::from(self.folder_entry.trim());
                self.scan(ui.ctx(), dir);
            }
            if ui.button("Folder…").clicked()
                && let Some(dir) = rfd::FileDialog::new().pick_folder()
            {
                self.scan(ui.ctx(), dir);
            }
        });
        if let Some((_, done)) = &self.scanning {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("read {} profiles…", done.load(Ordering::Relaxed)));
            });
        }
        let library = self.library.as_ref()?;
        ui.add(
            egui::TextEdit::singleline(&mut self.search)
                .hint_text("search: brand, model, lens, setting")
                .desired_width(f32::INFINITY),
        );
        let hits = library.search(&self.search, SHOWN);
        let total = library.count(&self.search);
        ui.label(format!(
            "{total} of {} profiles match{}{}",
            library.entries.len(),
            if total > SHOWN {
                format!(" (first {SHOWN} shown)")
            } else {
                String::new()
            },
            if library.unreadable.is_empty() {
                String::new()
            } else {
                format!("; {} files unreadable", library.unreadable.len())
            }
        ));
        let mut picked = None;
        egui::ScrollArea::vertical()
            .max_height(220.0)
            .id_salt("library results")
            .show(ui, |ui| {
                for e in hits {
                    let size = e.size.map_or(String::new(), |(w, h)| format!(" {w}×{h}"));
                    let file = e
                        .path
                        .file_stem()
                        .map(|f| f.to_string_lossy().into_owned())
                        .unwrap_or_default();
                    let text = format!(
                        "{} {} · {}{} · {}\n{file}",
                        e.brand, e.model, e.lens, size, e.model_id
                    );
                    if ui
                        .selectable_label(false, text)
                        .on_hover_text(e.path.display().to_string())
                        .clicked()
                    {
                        picked = Some(e.path.clone());
                    }
                }
            });
        picked
    }
}

/// A lens typed in: model id, coefficients, intrinsics and image size.
pub struct TypedLens {
    /// The Gyroflow model id.
    pub model: String,
    /// Coefficients, separated by commas or spaces.
    pub coefficients: String,
    /// `fx fy cx cy`.
    pub intrinsics: String,
    /// `width height`.
    pub size: String,
}

impl Default for TypedLens {
    fn default() -> Self {
        Self {
            model: "opencv_fisheye".into(),
            coefficients: "0.05, -0.01, 0.002, 0".into(),
            intrinsics: "1000 1000 960 540".into(),
            size: "1920 1080".into(),
        }
    }
}

/// The numbers of a typed list.
fn numbers(text: &str, what: &str) -> Result<Vec<f64>, String> {
    text.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<f64>()
                .map_err(|_| format!("{what}: {s:?} is not a number"))
        })
        .collect()
}

impl TypedLens {
    /// The typed lens, or what is wrong with it.
    pub fn lens(&self) -> Result<LoadedLens, String> {
        let c = numbers(&self.coefficients, "coefficients")?;
        let model = Model::from_parts(&self.model, &c).map_err(|e| e.to_string())?;
        let [fx, fy, cx, cy] = numbers(&self.intrinsics, "intrinsics")?[..] else {
            return Err("intrinsics: type fx fy cx cy".into());
        };
        let [w, h] = numbers(&self.size, "size")?[..] else {
            return Err("size: type width height".into());
        };
        if !(fx > 0.0 && fy > 0.0 && w >= 1.0 && h >= 1.0) {
            return Err("fx, fy, width and height must be positive".into());
        }
        let lens = Lens {
            model,
            k: Intrinsics { fx, fy, cx, cy },
            width: w as u32,
            height: h as u32,
            focal_length_mm: None,
        };
        Ok(LoadedLens {
            lens,
            facts: ProfileFacts {
                note: "typed into gyrolens".into(),
                ..ProfileFacts::default()
            },
            sensor: None,
            profile: None,
            origin: "typed".into(),
            reading: Vec::new(),
        })
    }

    /// The typing controls; returns the lens when "Use" is pressed.
    pub fn ui(&mut self, ui: &mut egui::Ui) -> Option<Result<LoadedLens, String>> {
        ui.label("Type a lens");
        egui::ComboBox::new("typed model", "model")
            .selected_text(self.model.clone())
            .show_ui(ui, |ui| {
                for id in [
                    "pinhole",
                    "opencv_fisheye",
                    "opencv_standard",
                    "poly3",
                    "poly5",
                    "ptlens",
                    "generic_polynomial",
                ] {
                    ui.selectable_value(&mut self.model, id.to_owned(), id);
                }
            });
        egui::Grid::new("typed lens").num_columns(2).show(ui, |ui| {
            for (label, text) in [
                ("coefficients", &mut self.coefficients),
                ("fx fy cx cy", &mut self.intrinsics),
                ("width height", &mut self.size),
            ] {
                let name = ui.label(label).id;
                ui.add(egui::TextEdit::singleline(text).desired_width(200.0))
                    .labelled_by(name);
                ui.end_row();
            }
        });
        ui.button("Use typed lens").clicked().then(|| self.lens())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typed_lenses_are_checked() {
        let mut t = TypedLens::default();
        let l = t.lens().unwrap();
        assert_eq!(
            l.lens.model.projection().coefficients(),
            [0.05, -0.01, 0.002, 0.0]
        );
        assert_eq!((l.lens.width, l.lens.height), (1920, 1080));
        t.coefficients = "0.1 x".into();
        assert!(t.lens().unwrap_err().contains("\"x\" is not a number"));
        t.coefficients = "0.1".into();
        assert!(t.lens().unwrap_err().contains("exactly 4"));
        t.coefficients = "0 0 0 0".into();
        t.intrinsics = "1000 1000 960".into();
        assert!(t.lens().unwrap_err().contains("fx fy cx cy"));
        t.intrinsics = "-1 1000 960 540".into();
        assert!(t.lens().unwrap_err().contains("positive"));
    }
}
