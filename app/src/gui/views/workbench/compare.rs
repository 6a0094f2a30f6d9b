//! The workbench's Compare section: the lens against its fit or a second
//! profile, as the cameras stand and aligned, with the heat map over the frame.

use std::path::{Path, PathBuf};

use eframe::egui::{self, RichText};
use gyrolens_core::lens::Lens;
use gyrolens_core::lens::diff::{Frames, ProjectionDiff, grid_for, projection_diff};

use super::{CompareWith, Workbench, read_profile};
use crate::gui::widgets::heat::{self, Scale};
use crate::theme;

impl Workbench {
    /// Makes the profile at `path` the comparison's second lens.
    pub fn compare_with_profile(&mut self, path: &Path) {
        self.compare_with = CompareWith::Profile;
        self.compare_entry = path.display().to_string();
        match read_profile(path) {
            Ok(l) => {
                self.compare_lens = Some(l);
                self.compare_error = None;
            }
            Err(e) => self.compare_error = Some(e),
        }
    }

    /// The lens the comparison sets against the source.
    fn compare_lens(&self) -> Option<Lens> {
        match self.compare_with {
            CompareWith::Fit => self.fit().map(|f| f.lens.clone()),
            CompareWith::Profile => self.compare_lens.as_ref().map(|l| l.lens.clone()),
        }
    }

    /// The projection difference of the source and the comparison lens, as
    /// the two cameras stand and aligned (as mrcal compares).
    pub fn diff(&mut self) -> Option<&[ProjectionDiff; 2]> {
        let a = self.source.as_ref()?.lens.clone();
        let b = self.compare_lens()?;
        if self
            .diff
            .as_ref()
            .is_none_or(|(da, db, _)| *da != a || *db != b)
        {
            let (columns, rows) = grid_for(&a, 64);
            let d = [Frames::AsFitted, Frames::Aligned]
                .map(|frames| projection_diff(&a, &b, columns, rows, frames));
            self.diff = Some((a, b, d));
        }
        self.diff.as_ref().map(|(_, _, d)| d)
    }

    pub(super) fn compare_section(&mut self, ui: &mut egui::Ui) {
        ui.heading("Compare");
        ui.horizontal_wrapped(|ui| {
            ui.label("the lens against");
            ui.selectable_value(&mut self.compare_with, CompareWith::Fit, "the fit");
            ui.selectable_value(&mut self.compare_with, CompareWith::Profile, "a profile");
            if self.compare_with == CompareWith::Profile {
                ui.add(
                    egui::TextEdit::singleline(&mut self.compare_entry)
                        .hint_text("second profile path")
                        .desired_width(ui.available_width().min(220.0)),
                );
                let mut chosen = ui
                    .button("Load second")
                    .clicked()
                    .then(|| PathBuf::from(self.compare_entry.trim()));
                if ui.button("Browse…").clicked() {
                    chosen = rfd::FileDialog::new()
                        .add_filter("lens profile", &["json"])
                        .pick_file();
                    if chosen.is_none() {
                        self.compare_error = Some("No file was chosen (or no file dialog is available here): type the path.".into());
                    }
                }
                if let Some(path) = chosen {
                    self.compare_with_profile(&path);
                }
            }
        });
        if let Some(e) = &self.compare_error {
            ui.colored_label(theme::GAP, e);
        }
        if let (CompareWith::Profile, Some(l)) = (self.compare_with, &self.compare_lens) {
            ui.label(format!(
                "second lens: {} · {}",
                l.origin,
                l.lens.model.projection().name()
            ));
        }
        let (width, height) = match &self.source {
            Some(s) => (f64::from(s.lens.width), f64::from(s.lens.height)),
            None => return,
        };
        let Some([fitted, aligned]) = self.diff().cloned() else {
            ui.label("Nothing to compare with yet.");
            return;
        };
        ui.label(format!(
            "as the cameras stand: worst {:.4} px, RMS {:.4} px; aligned (the second turned {:.4}° onto the first, a rotation any pose absorbs): worst {:.4} px, RMS {:.4} px",
            fitted.worst_px, fitted.rms_px, aligned.rotation_deg, aligned.worst_px, aligned.rms_px
        ));
        ui.checkbox(
            &mut self.compare_aligned,
            "map the aligned difference (as mrcal compares)",
        );
        let d = if self.compare_aligned {
            aligned
        } else {
            fitted
        };
        let finite: Vec<f64> = d
            .values_px
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let mut sorted = finite.clone();
        sorted.sort_by(f64::total_cmp);
        let quantile = |q: f64| {
            sorted
                .get(((sorted.len().max(1) - 1) as f64 * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        ui.label(format!(
            "projection difference over the frame: worst {:.4} px, RMS {:.4} px, median {:.4} px, 95th percentile {:.4} px{}",
            d.worst_px,
            d.rms_px,
            quantile(0.5),
            quantile(0.95),
            if d.uncovered > 0 {
                format!(
                    ", {} of {} grid points outside one of the lenses",
                    d.uncovered,
                    d.values_px.len()
                )
            } else {
                String::new()
            }
        ));
        // Robust: a few points where a lens folds over (tens of thousands of
        // px) take the top colour instead of flattening the rest.
        let scale = Scale::robust(&finite);
        let map_width = (ui.available_width() - heat::AXIS_ROOM.x).clamp(120.0, 480.0);
        let size = egui::vec2(map_width, map_width * (height / width) as f32)
            + heat::AXIS_ROOM
            + egui::vec2(0.0, heat::AXIS_TOP);
        let (rect, response) = ui.allocate_exact_size(size, egui::Sense::hover());
        let map_rect = egui::Rect::from_min_max(
            rect.min + egui::vec2(heat::AXIS_ROOM.x, heat::AXIS_TOP),
            rect.max - egui::vec2(0.0, heat::AXIS_ROOM.y),
        );
        let painter = ui.painter_at(rect);
        let values: Vec<Option<f64>> = d
            .values_px
            .iter()
            .map(|v| v.is_finite().then_some(*v))
            .collect();
        heat::cells(&painter, map_rect, d.grid_width, &values, scale);
        heat::pixel_axes(&painter, map_rect, [width, height]);
        if let Some(p) = response.hover_pos().filter(|p| map_rect.contains(*p)) {
            let u = ((p - map_rect.min) / map_rect.size())
                .clamp(egui::Vec2::ZERO, egui::Vec2::splat(0.999));
            let (c, r) = (
                (u.x * d.grid_width as f32) as usize,
                (u.y * d.grid_height as f32) as usize,
            );
            let v = d.values_px[r * d.grid_width + c];
            response.on_hover_text_at_pointer(format!(
                "at ({:.0}, {:.0}) px: {}",
                f64::from(u.x) * width,
                f64::from(u.y) * height,
                if v.is_finite() {
                    format!("{v:.4} px")
                } else {
                    "outside one of the lenses".to_owned()
                }
            ));
        }
        heat::colour_bar(ui, scale, "px of difference");
        if d.uncovered > 0 {
            ui.label(RichText::new("grey: a grid point one of the lenses does not reach").small());
        }
    }
}
