//! Pan, zoom and the divider's drag over the preview, and its CPU rendering
//! where there is no GPU pipeline (or the picture is larger than its textures).

use std::sync::Arc;

use eframe::egui::{self, Color32, Rect, pos2, vec2};
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::lens::Lens;
use gyrolens_core::lens::undistort::undistort;
use gyrolens_core::stabilize::frame::stabilize_picture;
use gyrolens_core::stabilize::plan::FramePlan;

use super::{DIVIDER_GRAB, Preview};
use crate::gui::task::Task;

impl Preview {
    /// Pan, zoom and divider dragging.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn navigate(
        &mut self,
        ui: &egui::Ui,
        response: &egui::Response,
        rect: Rect,
        scale: f32,
        center: [f32; 2],
        divider_x: f32,
        width: f32,
    ) {
        if response.double_clicked() {
            self.zoom = 1.0;
            self.center = None;
            return;
        }
        // Where the press began decides: by the time egui calls it a drag,
        // a pointer moving at normal speed is already past the divider.
        let near_divider = |x: f32| self.split && (x - divider_x).abs() < DIVIDER_GRAB;
        if response.drag_started() {
            let origin = ui
                .input(|i| i.pointer.press_origin())
                .or_else(|| response.interact_pointer_pos());
            self.dragging_divider = origin.is_some_and(|p| near_divider(p.x));
        }
        if response.hover_pos().is_some_and(|p| near_divider(p.x)) || self.dragging_divider {
            ui.ctx().set_cursor_icon(egui::CursorIcon::ResizeHorizontal);
        }
        if response.dragged() {
            let d = response.drag_delta();
            if self.dragging_divider {
                // The divider follows the pointer itself, not its steps.
                if let Some(p) = response.interact_pointer_pos() {
                    let u = center[0] + (p.x - rect.center().x) / scale;
                    self.split_at = ((u + 0.5) / width).clamp(0.0, 1.0);
                }
            } else {
                self.center = Some([center[0] - d.x / scale, center[1] - d.y / scale]);
            }
        }
        if response.drag_stopped() {
            self.dragging_divider = false;
        }
        if let Some(p) = response.hover_pos() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                let zoom = (self.zoom * (scroll * 0.002).exp()).clamp(0.25, 32.0);
                let before = [
                    center[0] + (p.x - rect.center().x) / scale,
                    center[1] + (p.y - rect.center().y) / scale,
                ];
                let new_scale = scale / self.zoom * zoom;
                self.zoom = zoom;
                self.center = Some([
                    before[0] - (p.x - rect.center().x) / new_scale,
                    before[1] - (p.y - rect.center().y) / new_scale,
                ]);
            }
        }
    }

    /// Without the GPU pipeline: core's CPU undistortion (or stabilization,
    /// through `plan` and its generation) as a texture (no overlays).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn cpu_view(
        &mut self,
        ui: &egui::Ui,
        painter: &egui::Painter,
        image: &Arc<RgbaImage>,
        lens: &Lens,
        plan: Option<(Arc<FramePlan>, u64)>,
        rect: Rect,
        origin: [f32; 2],
        span: [f32; 2],
        generation: u64,
    ) {
        let key = format!(
            "{generation}|{lens:?}|{}|{}|{:?}",
            self.fov_scale,
            self.grid,
            plan.as_ref().map(|p| p.1)
        )
        .into_bytes();
        // The CPU undistortion runs off the UI thread, one at a time; the last
        // rendering stays on screen meanwhile.
        self.cpu_renderings.poll();
        if let Some((done, out)) = self.cpu_renderings.take() {
            let color = egui::ColorImage::from_rgba_unmultiplied(
                [out.width as usize, out.height as usize],
                &out.data,
            );
            let texture = ui
                .ctx()
                .load_texture("cpu preview", color, egui::TextureOptions::LINEAR);
            self.cpu = Some((done, texture));
        }
        if self.cpu.as_ref().is_none_or(|(k, _)| *k != key) {
            self.cpu_renderings.want(&key, || {
                let (image, lens, fov, grid) =
                    (Arc::clone(image), lens.clone(), self.fov_scale, self.grid);
                let ctx = ui.ctx().clone();
                Task::spawn(
                    "the CPU rendering",
                    move || ctx.request_repaint(),
                    move |_| {
                        let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
                        match plan {
                            Some((plan, _)) => {
                                stabilize_picture(&image, &plan, threads).map_err(|e| e.to_string())
                            }
                            None => Ok(undistort(&image, &lens, fov, grid, threads)),
                        }
                    },
                )
            });
        }
        if let Some((_, texture)) = &self.cpu {
            let (w, h) = (image.width as f32, image.height as f32);
            let uv = Rect::from_min_size(
                pos2((origin[0] + 0.5) / w, (origin[1] + 0.5) / h),
                vec2(span[0] / w, span[1] / h),
            );
            painter.image(texture.id(), rect, uv, Color32::WHITE);
        }
    }
}
