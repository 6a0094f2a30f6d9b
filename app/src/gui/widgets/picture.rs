//! A picture in a panel, the one way the app shows one: its texture uploaded
//! once per picture, fitted to the space it is given, zoomed by the wheel
//! about the pointer, panned by a drag, fitted again by a double-click; and
//! one pixel convention for everything drawn on it: pixel (i, j) is the
//! square whose centre is at (i, j), as in core (OpenCV's convention), so its
//! top-left corner is at (i − ½, j − ½) on the picture.

use std::sync::Arc;

use eframe::egui::{self, Color32, Pos2, Rect, Sense, Vec2, pos2, vec2};
use gyrolens_core::images::rgba::RgbaImage;

/// The most a picture is magnified, screen points per picture pixel over the fit.
const MAX_ZOOM: f32 = 64.0;

/// Where a picture landed on screen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// The space the picture was given.
    pub area: Rect,
    /// The whole picture's rectangle on screen (it may reach past `area` when zoomed).
    pub image: Rect,
    /// Screen points per picture pixel.
    pub scale: f32,
}

impl Placement {
    /// The picture `size` px fitted whole and centred in `area`.
    pub fn fit(area: Rect, size: [f32; 2]) -> Self {
        let [w, h] = size.map(|v| v.max(1.0));
        let scale = (area.width() / w).min(area.height() / h).max(1e-6);
        Self {
            area,
            image: Rect::from_center_size(area.center(), vec2(w, h) * scale),
            scale,
        }
    }

    /// Where the point `p` of the picture (px, pixel centres at whole numbers) is on screen.
    pub fn to_screen(&self, p: [f64; 2]) -> Pos2 {
        self.image.min + vec2(p[0] as f32 + 0.5, p[1] as f32 + 0.5) * self.scale
    }

    /// The point of the picture (px) at screen position `s`.
    pub fn to_pixel(&self, s: Pos2) -> [f64; 2] {
        let v = (s - self.image.min) / self.scale;
        [f64::from(v.x) - 0.5, f64::from(v.y) - 0.5]
    }

    /// A length of `px` picture pixels on screen.
    pub fn length(&self, px: f64) -> f32 {
        px as f32 * self.scale
    }
}

/// What a drawn picture gives back: its response (hover, clicks) and placement.
pub struct Shown {
    /// The picture area's response.
    pub response: egui::Response,
    /// Where the picture landed.
    pub placement: Placement,
    /// A painter clipped to the picture's area.
    pub painter: egui::Painter,
}

/// A picture's texture and the user's zoom and pan, kept across frames.
#[derive(Default)]
pub struct PictureView {
    texture: Option<(usize, egui::TextureHandle)>,
    /// Magnification over the fit (1: the whole picture fits).
    zoom: f32,
    /// The picture point (px) at the area's centre when zoomed.
    centre: Option<[f64; 2]>,
    last: Option<Placement>,
}

impl PictureView {
    /// Draws `image` into a `size` region of `ui` (the space available when
    /// `None`), tinted by `tint` (grey to dim it under an overlay).
    pub fn show(
        &mut self,
        ui: &mut egui::Ui,
        name: &str,
        image: &Arc<RgbaImage>,
        tint: Color32,
        size: Option<Vec2>,
    ) -> Shown {
        let id = Arc::as_ptr(image) as usize;
        if self.texture.as_ref().is_none_or(|(k, _)| *k != id) {
            let colour = egui::ColorImage::from_rgba_unmultiplied(
                [image.width as usize, image.height as usize],
                &image.data,
            );
            let texture = ui
                .ctx()
                .load_texture(name, colour, egui::TextureOptions::LINEAR);
            self.texture = Some((id, texture));
        }
        let (area, response) = ui.allocate_exact_size(
            size.unwrap_or_else(|| ui.available_size()),
            Sense::click_and_drag(),
        );
        let placement = self.navigate(&response, area, [image.width as f32, image.height as f32]);
        let painter = ui.painter_at(area);
        painter.rect_filled(area, 0.0, Color32::from_gray(30));
        if let Some((_, texture)) = &self.texture {
            painter.image(
                texture.id(),
                placement.image,
                Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
                tint,
            );
        }
        self.last = Some(placement);
        Shown {
            response,
            placement,
            painter,
        }
    }

    /// Where the picture was drawn last, for tests and for callers that
    /// place things on it between frames.
    pub fn placement(&self) -> Option<Placement> {
        self.last
    }

    /// Forgets the zoom and pan (a new picture of another size).
    pub fn reset(&mut self) {
        self.zoom = 1.0;
        self.centre = None;
    }

    /// Applies the wheel (zoom about the pointer), a drag (pan) and a
    /// double-click (fit) to the view, and places the picture.
    fn navigate(&mut self, response: &egui::Response, area: Rect, size: [f32; 2]) -> Placement {
        if self.zoom < 1.0 {
            self.zoom = 1.0;
        }
        let fitted = Placement::fit(area, size);
        if response.double_clicked() {
            self.reset();
        }
        let place = |zoom: f32, centre: [f64; 2]| {
            let scale = fitted.scale * zoom;
            let min = area.center() - vec2(centre[0] as f32 + 0.5, centre[1] as f32 + 0.5) * scale;
            Placement {
                area,
                image: Rect::from_min_size(min, vec2(size[0], size[1]) * scale),
                scale,
            }
        };
        let middle = [
            f64::from(size[0]) / 2.0 - 0.5,
            f64::from(size[1]) / 2.0 - 0.5,
        ];
        let mut centre = self.centre.unwrap_or(middle);
        let mut placed = place(self.zoom, centre);
        if response.hovered() {
            let scroll = response.ctx.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0
                && let Some(pointer) = response.hover_pos()
            {
                let under = placed.to_pixel(pointer);
                let zoom = (self.zoom * (scroll / 200.0).exp()).clamp(1.0, MAX_ZOOM);
                // Keep the pixel under the pointer where it is.
                let scale = fitted.scale * zoom;
                let offset = (pointer - area.center()) / scale;
                centre = [
                    under[0] - f64::from(offset.x),
                    under[1] - f64::from(offset.y),
                ];
                self.zoom = zoom;
                placed = place(zoom, centre);
            }
        }
        if response.dragged() && self.zoom > 1.0 {
            let d = response.drag_delta() / placed.scale;
            centre = [centre[0] - f64::from(d.x), centre[1] - f64::from(d.y)];
            placed = place(self.zoom, centre);
        }
        if self.zoom <= 1.0 {
            self.centre = None;
            return fitted;
        }
        self.centre = Some(centre);
        placed
    }
}

/// The arrow scale that draws the 90th percentile of `lengths` (px) as
/// `target` px on the picture, within `[1, most]`; `fallback` without lengths.
pub fn arrow_scale(
    lengths: impl Iterator<Item = f64>,
    target: f64,
    most: f64,
    fallback: f32,
) -> f32 {
    let mut lengths: Vec<f64> = lengths.filter(|l| l.is_finite()).collect();
    lengths.sort_by(f64::total_cmp);
    let Some(&p90) = lengths.get(lengths.len() * 9 / 10) else {
        return fallback;
    };
    (target / p90.max(1e-3)).clamp(1.0, most) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pixel_centre_is_drawn_at_the_centre_of_its_square() {
        // A 4×2 picture fitted into 400×200 points: 100 points a pixel.
        let p = Placement::fit(
            Rect::from_min_size(Pos2::ZERO, vec2(400.0, 200.0)),
            [4.0, 2.0],
        );
        assert_eq!(p.scale, 100.0);
        assert_eq!(p.to_screen([0.0, 0.0]), pos2(50.0, 50.0));
        assert_eq!(
            p.to_screen([-0.5, -0.5]),
            pos2(0.0, 0.0),
            "the picture's corner"
        );
        assert_eq!(p.to_pixel(pos2(350.0, 150.0)), [3.0, 1.0]);
        let round = p.to_pixel(p.to_screen([1.25, 0.75]));
        assert!((round[0] - 1.25).abs() < 1e-6 && (round[1] - 0.75).abs() < 1e-6);
    }

    #[test]
    fn the_arrow_scale_follows_the_ninetieth_percentile() {
        let lengths = (1..=10).map(f64::from);
        assert_eq!(arrow_scale(lengths, 100.0, 1000.0, 5.0), 10.0);
        assert_eq!(arrow_scale(std::iter::empty(), 100.0, 1000.0, 5.0), 5.0);
        assert_eq!(arrow_scale([1e-9].into_iter(), 1e9, 200.0, 5.0), 200.0);
    }
}
