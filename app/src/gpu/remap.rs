//! The stabilize command's remap on the GPU: each frame drawn through the
//! preview's pipeline into an offscreen target and read back, the pipeline
//! and target made once for the whole run.

use eframe::egui_wgpu::{self, wgpu};
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::stabilize::frame::Remap;
use gyrolens_core::stabilize::plan::FramePlan;

use super::offscreen::Offscreen;
use super::pipeline::{LineTable, UndistortRenderer, Uniforms};

/// Stabilizes frames on a wgpu device (f32 where the CPU remap works in f64:
/// the two agree within half a level on average, `app/tests/stabilize_cli.rs`).
pub struct GpuRemap {
    state: egui_wgpu::RenderState,
    renderer: UndistortRenderer,
    target: Option<Offscreen>,
    frame: u64,
}

impl GpuRemap {
    /// A remap on `state`'s device.
    pub fn new(state: egui_wgpu::RenderState) -> Self {
        let renderer =
            UndistortRenderer::new(&state.device, &state.queue, wgpu::TextureFormat::Rgba8Unorm);
        Self {
            state,
            renderer,
            target: None,
            frame: 0,
        }
    }

    /// The device's adapter in words.
    pub fn describe(&self) -> String {
        super::device::describe(&self.state)
    }
}

impl Remap for GpuRemap {
    fn remap(&mut self, picture: &RgbaImage, plan: &FramePlan) -> Result<RgbaImage, String> {
        let got = (picture.width, picture.height);
        if got != plan.size {
            return Err(format!(
                "the picture is {got:?} px, the plan was made for {:?} px",
                plan.size
            ));
        }
        let limit = self.state.device.limits().max_texture_dimension_2d;
        if got.0 > limit || got.1 > limit || plan.lines.len() > limit as usize {
            return Err(format!(
                "{}×{} px is past this GPU's largest texture ({limit} px)",
                got.0, got.1
            ));
        }
        let (device, queue) = (&self.state.device, &self.state.queue);
        let table = LineTable::of(plan);
        let uniforms = Uniforms::of_plan(plan, &table)?;
        // Each frame is new to the renderer: its picture and table are uploaded.
        self.frame += 1;
        self.renderer
            .set_picture(device, queue, picture, self.frame);
        self.renderer.set_lines(device, queue, &table, self.frame);
        self.renderer.set_uniforms(queue, &uniforms);
        let target = match self.target.take() {
            Some(t) if t.size() == got => t,
            _ => Offscreen::new(device, got),
        };
        target.draw(device, queue, &self.renderer)?;
        let out = target.read(device, queue);
        self.target = Some(target);
        out
    }
}
