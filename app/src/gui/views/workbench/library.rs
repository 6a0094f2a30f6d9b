//! A folder of profiles (Gyroflow's lens database, say): scanned in the
//! background, searched by words, shown as a table sortable by any column,
//! with the selected profile's r(θ) drawn small; a row can become the lens
//! worked on or the second lens of the comparison.

use std::path::PathBuf;

use eframe::egui;
use egui_plot::{Line, Plot, PlotPoints};
use gyrolens_core::lens::library::{Column, Library, LibraryEntry, scan};
use gyrolens_core::lens::source::LoadedLens;

use crate::gui::task::Task;
use crate::gui::widgets::plot::{show_with_readout, significant, value_at};
use crate::theme;
use gyrolens_core::lens::gyroflow::Reading;
use gyrolens_core::lens::source::read_profile_file;

/// Rows of search results on a page.
const SHOWN: usize = 500;
/// Points along the preview's r(θ).
const PREVIEW_POINTS: usize = 120;

/// What the user asked of a library row.
#[derive(Debug, Clone, PartialEq)]
pub enum Pick {
    /// Work on this profile's lens.
    Load(PathBuf),
    /// Compare the lens worked on with this profile's.
    Compare(PathBuf),
}

/// A folder of profiles: its path, scan, search, order and selection.
#[derive(Default)]
pub struct LibraryState {
    /// The folder path being typed.
    pub folder_entry: String,
    /// The search words.
    pub search: String,
    /// The scanned folder.
    pub library: Option<Library>,
    /// Whether the main panel shows the library's table.
    pub showing: bool,
    /// The column the table is ordered by, and whether descending (unset:
    /// by brand, ascending).
    pub order: Option<(Column, bool)>,
    /// The selected profile, read for its preview.
    pub selected: Option<(PathBuf, Result<LoadedLens, String>)>,
    /// The rows of the last search and order (indices into the entries), so
    /// that 9,810 profiles are not searched and sorted again every frame.
    rows: Option<(String, (Column, bool), Vec<usize>)>,
    /// Which page of [`SHOWN`] rows is shown (0: the first).
    page: usize,
    scanning: Option<Task<Library>>,
    /// Why the last scan stopped without a library.
    error: Option<String>,
}

impl LibraryState {
    /// Starts scanning `dir` in the background.
    pub fn scan(&mut self, ctx: &egui::Context, dir: PathBuf) {
        self.folder_entry = dir.display().to_string();
        let wake = ctx.clone();
        self.scanning = Some(Task::spawn(
            "the library scan",
            move || wake.request_repaint(),
            move |progress| {
                Ok(scan(&dir, &mut |n| {
                    // A repaint every 500 profiles.
                    if n % 500 == 0 {
                        progress.set(n, 0);
                    } else {
                        progress.progress().set(n, 0);
                    }
                    !progress.cancelled()
                }))
            },
        ));
    }

    /// Whether a scan is under way.
    pub fn busy(&self) -> bool {
        self.scanning.is_some()
    }

    /// Stops the scan under way (it ends at its next check).
    pub fn cancel(&mut self) {
        if let Some(task) = self.scanning.take() {
            task.cancel();
        }
    }

    /// Waits for a scan to finish (tests).
    pub fn wait(&mut self) {
        if let Some(task) = self.scanning.take() {
            self.landed(task.wait());
        }
    }

    fn landed(&mut self, result: Result<Library, String>) {
        match result {
            Ok(library) => self.finished(library),
            Err(e) => self.error = Some(e),
        }
    }

    fn finished(&mut self, library: Library) {
        self.library = Some(library);
        self.selected = None;
        self.rows = None;
        self.showing = true;
    }

    /// The folder controls in the side panel.
    pub fn controls(&mut self, ui: &mut egui::Ui) {
        if let Some(result) = self.scanning.as_ref().and_then(Task::poll) {
            self.scanning = None;
            self.landed(result);
        }
        ui.label("Browse a folder of profiles");
        ui.horizontal_wrapped(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.folder_entry)
                    .hint_text("folder of .json profiles")
                    .desired_width(ui.available_width().min(180.0)),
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
        if let Some(task) = &self.scanning {
            ui.horizontal_wrapped(|ui| {
                ui.spinner();
                ui.label(format!("read {} profiles…", task.progress().0));
            });
        }
        if let Some(e) = &self.error {
            ui.colored_label(theme::GAP, e);
        }
        if let Some(library) = &self.library {
            ui.label(format!(
                "{} profiles{}: in the Library tab",
                library.entries.len(),
                if library.unreadable.is_empty() {
                    String::new()
                } else {
                    format!(", {} files unreadable", library.unreadable.len())
                }
            ));
        }
    }

    /// The search, the table and the selection's preview; returns what the
    /// user picked.
    pub fn table(&mut self, ui: &mut egui::Ui) -> Option<Pick> {
        let library = self.library.as_ref()?;
        let search = ui.label("search");
        ui.add(
            egui::TextEdit::singleline(&mut self.search)
                .hint_text("brand, model, lens, setting, file name")
                .desired_width(f32::INFINITY),
        )
        .labelled_by(search.id);
        let order = self.order.unwrap_or((Column::Brand, false));
        let stale = self
            .rows
            .as_ref()
            .is_none_or(|(search, o, _)| *search != self.search || *o != order);
        if stale {
            let rows = library.rows(&self.search, order.0, order.1);
            self.rows = Some((self.search.clone(), order, rows));
            self.page = 0;
        }
        let rows = self.rows.as_ref().map_or(&[][..], |(_, _, r)| r);
        let total = rows.len();
        let pages = total.div_ceil(SHOWN).max(1);
        self.page = self.page.min(pages - 1);
        let first = self.page * SHOWN;
        let hits: Vec<&LibraryEntry> = rows
            .iter()
            .skip(first)
            .take(SHOWN)
            .map(|&i| &library.entries[i])
            .collect();
        ui.horizontal_wrapped(|ui| {
            ui.label(format!(
                "{total} of {} profiles match",
                library.entries.len()
            ));
            if pages > 1 {
                ui.label(format!(
                    "· rows {}–{} (page {} of {pages})",
                    first + 1,
                    first + hits.len(),
                    self.page + 1
                ));
                if ui
                    .add_enabled(self.page > 0, egui::Button::new("◀ previous"))
                    .clicked()
                {
                    self.page -= 1;
                }
                if ui
                    .add_enabled(self.page + 1 < pages, egui::Button::new("next ▶"))
                    .clicked()
                {
                    self.page += 1;
                }
            }
        });
        let mut clicked = None;
        let mut pick = None;
        let preview_height = if self.selected.is_some() { 230.0 } else { 0.0 };
        egui::ScrollArea::both()
            .max_height((ui.available_height() - preview_height).max(120.0))
            .id_salt("library table")
            .show(ui, |ui| {
                egui::Grid::new("library rows")
                    .striped(true)
                    .num_columns(Column::ALL.len() + 1)
                    .show(ui, |ui| {
                        for (column, heading) in Column::ALL {
                            let arrow = match order {
                                (c, true) if c == column => " (desc)",
                                (c, false) if c == column => " (asc)",
                                _ => "",
                            };
                            if ui
                                .button(egui::RichText::new(format!("{heading}{arrow}")).strong())
                                .on_hover_text("order by this column; again to reverse")
                                .clicked()
                            {
                                self.order = Some(match order {
                                    (c, d) if c == column => (column, !d),
                                    _ => (column, false),
                                });
                            }
                        }
                        ui.strong("model id");
                        ui.end_row();
                        for e in &hits {
                            if row(ui, e, self.selected.as_ref().map(|(p, _)| p)) {
                                clicked = Some(e.path.clone());
                            }
                        }
                    });
            });
        if let Some(path) = clicked {
            let name = path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            let lens =
                read_profile_file(&path, &name, Reading::Gyroflow).map_err(|e| e.to_string());
            self.selected = Some((path, lens));
        }
        if let Some((path, lens)) = &self.selected {
            ui.separator();
            match lens {
                Ok(l) => {
                    ui.horizontal_wrapped(|ui| {
                        ui.strong(&l.origin);
                        ui.label(format!(
                            "{} · {}×{} · fx {:.1} px",
                            l.lens.model.projection().name(),
                            l.lens.width,
                            l.lens.height,
                            l.lens.k.fx
                        ));
                        if ui.button("Work on this lens").clicked() {
                            pick = Some(Pick::Load(path.clone()));
                        }
                        if ui.button("Compare with the lens").clicked() {
                            pick = Some(Pick::Compare(path.clone()));
                        }
                    });
                    preview(ui, l);
                }
                Err(e) => {
                    ui.colored_label(theme::GAP, e);
                }
            }
        }
        pick
    }
}

/// One row of the table; returns whether it was clicked.
fn row(ui: &mut egui::Ui, e: &LibraryEntry, selected: Option<&PathBuf>) -> bool {
    let on = selected == Some(&e.path);
    let dash = |s: &str| {
        if s.trim().is_empty() {
            "–".to_owned()
        } else {
            s.to_owned()
        }
    };
    let cells = [
        dash(&e.brand),
        dash(&e.model),
        dash(&e.lens),
        e.size.map_or("–".into(), |(w, h)| format!("{w}×{h}")),
        e.fps.map_or("–".into(), |f| {
            format!("{f:.3}")
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_owned()
        }),
        e.rms_px.map_or("–".into(), |r| format!("{r:.3}")),
        e.model_id.clone(),
    ];
    let mut clicked = false;
    for (i, text) in cells.into_iter().enumerate() {
        let response = ui.selectable_label(on, text);
        let response = if i == 0 {
            response.on_hover_text(e.path.display().to_string())
        } else {
            response
        };
        clicked |= response.clicked();
    }
    ui.end_row();
    clicked
}

/// The lens's r(θ) in px from the axis to its frame's corner (or its radial limit).
fn preview(ui: &mut egui::Ui, l: &LoadedLens) {
    let p = l.lens.model.projection();
    let end = l
        .lens
        .field_of_view_half_angle()
        .min(p.radial_limit())
        .to_degrees()
        .max(1.0);
    let points: Vec<[f64; 2]> = (0..=PREVIEW_POINTS)
        .map(|i| end * i as f64 / PREVIEW_POINTS as f64)
        .map(|deg| [deg, p.radius(deg.to_radians()) * l.lens.k.fx])
        .filter(|q| q[1].is_finite())
        .collect();
    ui.label(
        egui::RichText::new(
            "r(θ): image radius (px) against angle from the axis (°), to the frame's corner",
        )
        .small(),
    );
    let plot = Plot::new("library preview")
        .height(170.0)
        .x_axis_label("θ, °")
        .y_axis_label("r, px")
        .include_x(0.0)
        .include_y(0.0)
        .allow_scroll(false);
    let readout = |p: egui_plot::PlotPoint| {
        let r = value_at(&points, p.x)?;
        Some(format!("θ {}°: r {} px", significant(p.x), significant(r)))
    };
    let drawn = points.clone();
    show_with_readout(
        ui,
        plot,
        |plot| {
            plot.line(
                Line::new("r(θ)", PlotPoints::from(drawn))
                    .color(theme::series_color(0))
                    .width(2.0),
            );
        },
        readout,
    );
}
