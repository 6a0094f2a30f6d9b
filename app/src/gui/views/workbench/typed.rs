//! A lens typed in: its model, coefficients, intrinsics and image size.

use eframe::egui;
use gyrolens_core::lens::source::LoadedLens;
use gyrolens_core::lens::{Intrinsics, Lens, Model};
use gyrolens_core::profile::ProfileFacts;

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
                for id in gyrolens_core::lens::MODEL_IDS {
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
                ui.add(
                    egui::TextEdit::singleline(text).desired_width(ui.available_width().min(200.0)),
                )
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
