//! The undistortion preview on the GPU inside egui: the paint callback that
//! draws the [`crate::gpu::pipeline`] into the preview's rectangle, and its
//! installation into eframe's renderer.

use std::sync::Arc;

use eframe::egui_wgpu::{self, wgpu};
use gyrolens_core::images::rgba::RgbaImage;

use crate::gpu::pipeline::{LineTable, UndistortRenderer, Uniforms};

/// Draws the preview inside egui: uploads the picture when it changed and
/// the uniforms every frame, then draws into the callback's rectangle.
pub struct PreviewCallback {
    /// The source picture.
    pub picture: Arc<RgbaImage>,
    /// Changes whenever `picture` does.
    pub generation: u64,
    /// The uniforms of this frame.
    pub uniforms: Uniforms,
    /// The stabilization's line table and its generation (`None`: not stabilized).
    pub lines: Option<(Arc<LineTable>, u64)>,
}

impl egui_wgpu::CallbackTrait for PreviewCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(renderer) = resources.get_mut::<UndistortRenderer>() {
            renderer.set_picture(device, queue, &self.picture, self.generation);
            if let Some((table, generation)) = &self.lines {
                renderer.set_lines(device, queue, table, *generation);
            }
            renderer.set_uniforms(queue, &self.uniforms);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: eframe::egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(renderer) = resources.get::<UndistortRenderer>() {
            renderer.draw(pass);
        }
    }
}

/// Installs the preview pipeline into eframe's wgpu renderer.
pub fn install(render_state: &egui_wgpu::RenderState) {
    let renderer = UndistortRenderer::new(
        &render_state.device,
        &render_state.queue,
        render_state.target_format,
    );
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(renderer);
}
