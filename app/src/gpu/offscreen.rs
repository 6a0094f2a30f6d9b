//! Drawing through the pipeline without a window: an RGBA8 target read back
//! into an image (the stabilize command, tests, benchmarks).

use eframe::egui_wgpu::wgpu;
use gyrolens_core::images::rgba::RgbaImage;

use super::pipeline::{LineTable, UndistortRenderer, Uniforms, extent};

/// An offscreen RGBA8 render target and its readback buffer.
pub struct Offscreen {
    target: wgpu::Texture,
    view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
    size: (u32, u32),
}

impl Offscreen {
    /// A `size` target on `device`.
    pub fn new(device: &wgpu::Device, size: (u32, u32)) -> Self {
        let target = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("gyrolens offscreen preview"),
            size: extent(size),
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = target.create_view(&wgpu::TextureViewDescriptor::default());
        let padded_row = (size.0 * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("gyrolens offscreen readback"),
            size: u64::from(padded_row) * u64::from(size.1),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            target,
            view,
            readback,
            padded_row,
            size,
        }
    }

    /// The target's size, px.
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// Draws one frame with `renderer` and waits for the GPU to finish it.
    pub fn draw(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        renderer: &UndistortRenderer,
    ) -> Result<(), String> {
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("gyrolens offscreen preview"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            renderer.draw(&mut pass);
        }
        let submission = queue.submit([encoder.finish()]);
        wait(device, submission)
    }

    /// Copies the target back into an image.
    pub fn read(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<RgbaImage, String> {
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            self.target.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: None,
                },
            },
            extent(self.size),
        );
        let submission = queue.submit([encoder.finish()]);
        let slice = self.readback.slice(..);
        let (sender, receiver) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| drop(sender.send(r)));
        wait(device, submission)?;
        receiver
            .recv()
            .map_err(|e| e.to_string())?
            .map_err(|e| format!("reading the render back: {e}"))?;
        let mut out = RgbaImage::new(self.size.0, self.size.1);
        {
            let mapped = slice
                .get_mapped_range()
                .map_err(|e| format!("reading the render back: {e}"))?;
            let row = self.size.0 as usize * 4;
            for (dst, src) in out
                .data
                .chunks_exact_mut(row)
                .zip(mapped.chunks_exact(self.padded_row as usize))
            {
                dst.copy_from_slice(&src[..row]);
            }
        }
        self.readback.unmap();
        Ok(out)
    }
}

/// Waits for a submission (a minute at most: software rasterizers are slow).
fn wait(device: &wgpu::Device, submission: wgpu::SubmissionIndex) -> Result<(), String> {
    device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(submission),
            timeout: Some(std::time::Duration::from_secs(60)),
        })
        .map(|_| ())
        .map_err(|e| format!("waiting for the GPU: {e}"))
}

/// Renders `image` through the shader offscreen into a `size` RGBA8 image and
/// reads it back (stabilized through `lines` when given, with uniforms made
/// [`Uniforms::stabilized`] by the same table).
pub fn render_offscreen(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    image: &RgbaImage,
    uniforms: &Uniforms,
    lines: Option<&LineTable>,
    size: (u32, u32),
) -> Result<RgbaImage, String> {
    let mut renderer = UndistortRenderer::new(device, queue, wgpu::TextureFormat::Rgba8Unorm);
    renderer.set_picture(device, queue, image, 0);
    if let Some(table) = lines {
        renderer.set_lines(device, queue, table, 1);
    }
    renderer.set_uniforms(queue, uniforms);
    let offscreen = Offscreen::new(device, size);
    offscreen.draw(device, queue, &renderer)?;
    offscreen.read(device, queue)
}
