//! The undistortion and stabilization pipeline: the WGSL shader, its
//! uniforms, a frame's line table, and the renderer that draws a picture
//! through them into whatever pass it is given (the app's preview, an
//! offscreen target).

use eframe::egui_wgpu::wgpu;
use gyrolens_core::camera::timing::{MarkStream, ReadoutMark};
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::lens::series::ShaderModel;
use gyrolens_core::lens::undistort::output_intrinsics;
use gyrolens_core::lens::{Intrinsics, Lens};
use gyrolens_core::stabilize::plan::FramePlan;

/// Series terms the shader takes.
pub const MAX_TERMS: usize = 16;
/// Readout marks the shader takes (more are thinned evenly).
pub const MAX_MARKS: usize = 64;
/// Size of the shader's `Params` block in vec4s: eight vec4 fields, then the
/// coefficients (4), tilt rows (3), mark lines (16) and mark kinds (16).
const UNIFORM_VEC4S: usize = 8 + MAX_TERMS / 4 + 3 + 2 * MAX_MARKS / 4;
/// Where the stabilization vec4 (on, line count, lines are rows) sits, in floats.
const STABILIZATION_AT: usize = 7 * 4;
/// Texels per line of the stabilization table (rotation rows with the shift
/// and roll cos in their w, then the roll sin).
const TEXELS_PER_LINE: u32 = 4;
/// The grid spacing of the CPU undistortion, output px.
pub const GRID_SPACING: u32 = 64;

/// How the preview looks, apart from the lens.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    /// Output pixels left of this show the picture as recorded.
    pub split_u: f32,
    /// Draw grid lines every [`GRID_SPACING`] output px.
    pub grid: bool,
    /// Tint rows by readout time.
    pub tint: bool,
    /// Rows (or columns) where samples fall.
    pub marks: Vec<ReadoutMark>,
    /// Whether the readout runs along rows (`TopToBottom`, `BottomToTop`).
    pub vertical_readout: bool,
    /// Half width of a mark line, source px.
    pub mark_half_width: f32,
    /// Grey level and alpha of pixels the source does not cover.
    pub outside: [f32; 2],
}

impl Default for Overlay {
    fn default() -> Self {
        Self {
            split_u: f32::NEG_INFINITY,
            grid: false,
            tint: false,
            marks: Vec::new(),
            vertical_readout: true,
            mark_half_width: 0.75,
            outside: [0.0, 0.0],
        }
    }
}

/// The shader's uniform block, as bytes (its layout is `Params` in the WGSL).
#[derive(Debug, Clone, PartialEq)]
pub struct Uniforms(Vec<f32>);

impl Uniforms {
    /// Uniforms for undistorting a `lens.width × lens.height` source through
    /// `lens` into an output of the same size with `fov_scale`, showing output
    /// pixels from `origin` with `span` output px across the drawn area.
    pub fn new(
        lens: &Lens,
        fov_scale: f64,
        origin: [f32; 2],
        span: [f32; 2],
        overlay: &Overlay,
    ) -> Result<Self, String> {
        let out = output_intrinsics(lens, fov_scale);
        Self::with_output(lens, &out, origin, span, overlay)
    }

    /// The uniforms that stabilize the whole of `plan`'s picture through
    /// `lines` (its table), one fragment per output pixel centre, pixels off
    /// the picture transparent (as the CPU remap leaves them).
    pub fn of_plan(plan: &FramePlan, lines: &LineTable) -> Result<Self, String> {
        let span = [plan.size.0 as f32, plan.size.1 as f32];
        let uniforms = Self::with_output(
            &plan.lens,
            &plan.output,
            [-0.5, -0.5],
            span,
            &Overlay::default(),
        )?;
        Ok(uniforms.stabilized(lines))
    }

    /// Uniforms drawing through `lens` into the output camera `out`.
    fn with_output(
        lens: &Lens,
        out: &Intrinsics,
        origin: [f32; 2],
        span: [f32; 2],
        overlay: &Overlay,
    ) -> Result<Self, String> {
        let model = ShaderModel::of(&lens.model);
        let (kind, series) = match &model {
            ShaderModel::AngleSeries(c) => (0.0, c.clone()),
            ShaderModel::TangentSeries(c) => (1.0, c.clone()),
            ShaderModel::Standard { k, p, s, .. } => (2.0, [&k[..], &p[..], &s[..]].concat()),
        };
        if series.len() > MAX_TERMS {
            return Err(format!(
                "the preview shader takes up to {MAX_TERMS} coefficients; this lens has {}",
                series.len()
            ));
        }
        let tilt = match model {
            ShaderModel::Standard { tilt, .. } => tilt,
            _ => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        };
        let limit = lens.model.projection().radial_limit();
        let (w, h) = (lens.width as f32, lens.height as f32);
        let mut v = Vec::with_capacity(UNIFORM_VEC4S * 4);
        let k = lens.k;
        v.extend([k.fx, k.fy, k.cx, k.cy].map(|x| x as f32));
        v.extend([out.fx, out.fy, out.cx, out.cy].map(|x| x as f32));
        v.extend([origin[0], origin[1], span[0], span[1]]);
        v.extend([w, h, w, h]);
        v.extend([kind, series.len() as f32, limit as f32, overlay.split_u]);
        let marks = thin(&overlay.marks);
        let spacing = if overlay.grid {
            GRID_SPACING as f32
        } else {
            0.0
        };
        v.extend([
            spacing,
            f32::from(u8::from(overlay.tint)),
            marks.len() as f32,
            f32::from(u8::from(overlay.vertical_readout)),
        ]);
        v.extend([
            overlay.mark_half_width,
            0.35,
            overlay.outside[0],
            overlay.outside[1],
        ]);
        v.extend([0.0; 4]);
        let mut coeffs = [0.0f32; MAX_TERMS];
        for (slot, c) in coeffs.iter_mut().zip(&series) {
            *slot = *c as f32;
        }
        v.extend(coeffs);
        for row in tilt {
            v.extend([row[0] as f32, row[1] as f32, row[2] as f32, 0.0]);
        }
        let mut lines = [0.0f32; MAX_MARKS];
        let mut kinds = [0.0f32; MAX_MARKS];
        for (i, m) in marks.iter().enumerate() {
            lines[i] = m.line as f32;
            kinds[i] = match m.stream {
                MarkStream::Imu => 0.0,
                MarkStream::Ois => 1.0,
                MarkStream::Ibis => 2.0,
            };
        }
        v.extend(lines);
        v.extend(kinds);
        debug_assert_eq!(v.len(), UNIFORM_VEC4S * 4, "Params layout");
        Ok(Self(v))
    }

    /// The uniforms that draw the whole output, one fragment per output pixel
    /// centre (for offscreen renders compared with the CPU).
    pub fn whole_image(lens: &Lens, fov_scale: f64, overlay: &Overlay) -> Result<Self, String> {
        let span = [lens.width as f32, lens.height as f32];
        Self::new(lens, fov_scale, [-0.5, -0.5], span, overlay)
    }

    /// The same view stabilized through `lines` (each output pixel's ray
    /// turned by its line's rotation before the lens, then the stabilizers'
    /// shift and roll applied): the table must be the one drawn with.
    pub fn stabilized(mut self, lines: &LineTable) -> Self {
        self.0[STABILIZATION_AT..STABILIZATION_AT + 4].copy_from_slice(&[
            1.0,
            lines.count as f32,
            f32::from(u8::from(lines.along_rows)),
            0.0,
        ]);
        self
    }

    fn bytes(&self) -> Vec<u8> {
        self.0.iter().flat_map(|x| x.to_le_bytes()).collect()
    }
}

/// A frame's stabilization, line by line, as the shader reads it (an
/// `Rgba32Float` texture of [`TEXELS_PER_LINE`] × lines).
#[derive(Debug, Clone, PartialEq)]
pub struct LineTable {
    texels: Vec<f32>,
    count: u32,
    along_rows: bool,
}

impl LineTable {
    /// The table of `plan`.
    pub fn of(plan: &FramePlan) -> Self {
        let mut texels = Vec::with_capacity(plan.lines.len() * 16);
        for l in &plan.lines {
            let m = &l.rotation;
            texels.extend([m[(0, 0)], m[(0, 1)], m[(0, 2)], l.shift_px[0]].map(|x| x as f32));
            texels.extend([m[(1, 0)], m[(1, 1)], m[(1, 2)], l.shift_px[1]].map(|x| x as f32));
            texels.extend([m[(2, 0)], m[(2, 1)], m[(2, 2)], l.roll[0]].map(|x| x as f32));
            texels.extend([l.roll[1] as f32, 0.0, 0.0, 0.0]);
        }
        Self {
            count: plan.lines.len() as u32,
            texels,
            along_rows: plan.along_rows,
        }
    }

    /// One identity line (what an unstabilized draw binds).
    fn identity() -> Self {
        Self {
            texels: vec![
                1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0,
            ],
            count: 1,
            along_rows: true,
        }
    }
}

/// The preview's shader with the app's sample-mark palette written in.
fn shader_source() -> String {
    let vec3 = |c: eframe::egui::Color32| {
        let [r, g, b, _] = c.to_array().map(|v| f32::from(v) / 255.0);
        format!("vec3<f32>({r:?}, {g:?}, {b:?})")
    };
    include_str!("undistort.wgsl")
        .replace("IMU_COLOUR", &vec3(crate::theme::IMU_TICK))
        .replace("OIS_COLOUR", &vec3(crate::theme::OIS_TICK))
        .replace("IBIS_COLOUR", &vec3(crate::theme::IBIS_TICK))
}

/// At most [`MAX_MARKS`] marks, evenly thinned.
fn thin(marks: &[ReadoutMark]) -> Vec<ReadoutMark> {
    if marks.len() <= MAX_MARKS {
        return marks.to_vec();
    }
    (0..MAX_MARKS)
        .map(|i| marks[i * marks.len() / MAX_MARKS])
        .collect()
}

/// The pipeline, its uniform buffer, the current source picture and line table.
pub struct UndistortRenderer {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    picture: Option<(u64, wgpu::TextureView)>,
    lines: (u64, wgpu::TextureView),
    bind_group: Option<wgpu::BindGroup>,
}

/// A texture of `size` and `format` holding `bytes` (rows of `row_bytes`).
fn texture_with(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    (size, format, row_bytes): (wgpu::Extent3d, wgpu::TextureFormat, u32),
    bytes: &[u8],
) -> wgpu::TextureView {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("gyrolens preview"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    if !bytes.is_empty() {
        queue.write_texture(
            texture.as_image_copy(),
            bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row_bytes),
                rows_per_image: None,
            },
            size,
        );
    }
    texture.create_view(&wgpu::TextureViewDescriptor::default())
}

/// The line table's texture.
fn lines_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    table: &LineTable,
) -> wgpu::TextureView {
    let bytes: Vec<u8> = table.texels.iter().flat_map(|x| x.to_le_bytes()).collect();
    texture_with(
        device,
        queue,
        (
            extent((TEXELS_PER_LINE, table.count.max(1))),
            wgpu::TextureFormat::Rgba32Float,
            TEXELS_PER_LINE * 16,
        ),
        &bytes,
    )
}

impl UndistortRenderer {
    /// The pipeline for render targets of `format`.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, format: wgpu::TextureFormat) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("gyrolens undistort"),
            source: wgpu::ShaderSource::Wgsl(shader_source().into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("gyrolens undistort"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                texture_entry(1),
                texture_entry(2),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("gyrolens undistort"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("gyrolens undistort"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("gyrolens undistort uniforms"),
            size: (UNIFORM_VEC4S * 16) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let lines = (0, lines_texture(device, queue, &LineTable::identity()));
        Self {
            pipeline,
            layout,
            uniforms,
            picture: None,
            lines,
            bind_group: None,
        }
    }

    /// Uploads `image` as the source unless picture `generation` is already there.
    pub fn set_picture(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        image: &RgbaImage,
        generation: u64,
    ) {
        if self.picture.as_ref().is_some_and(|p| p.0 == generation) {
            return;
        }
        let size = extent((image.width.max(1), image.height.max(1)));
        let bytes = if image.width > 0 && image.height > 0 {
            &image.data[..]
        } else {
            &[]
        };
        let view = texture_with(
            device,
            queue,
            (size, wgpu::TextureFormat::Rgba8Unorm, image.width * 4),
            bytes,
        );
        self.picture = Some((generation, view));
        self.bind(device);
    }

    /// Uploads the line table unless table `generation` is already there (0
    /// is the identity table bound at first).
    pub fn set_lines(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        table: &LineTable,
        generation: u64,
    ) {
        if self.lines.0 == generation {
            return;
        }
        self.lines = (generation, lines_texture(device, queue, table));
        self.bind(device);
    }

    fn bind(&mut self, device: &wgpu::Device) {
        let Some((_, picture)) = &self.picture else {
            return;
        };
        self.bind_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("gyrolens undistort"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(picture),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&self.lines.1),
                },
            ],
        }));
    }

    /// Writes the uniforms for the next draw.
    pub fn set_uniforms(&self, queue: &wgpu::Queue, uniforms: &Uniforms) {
        queue.write_buffer(&self.uniforms, 0, &uniforms.bytes());
    }

    /// Draws into the pass's current viewport; nothing before a picture is set.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        if let Some(bind_group) = &self.bind_group {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}

/// A fragment-stage, non-filterable float texture at `binding`.
fn texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// The extent of a 2-D texture of `(width, height)`.
pub(crate) fn extent((width, height): (u32, u32)) -> wgpu::Extent3d {
    wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shader_draws_sample_marks_in_the_rolling_shutter_view_s_palette() {
        let source = shader_source();
        assert!(!source.contains("_COLOUR"), "a palette placeholder is left");
        // theme::OIS_TICK, (255, 140, 26), as the shader reads it.
        assert!(
            source.contains("vec3<f32>(1.0, 0.54901963, 0.101960786)"),
            "{}",
            &source[source.find("fn mark_colour").unwrap_or(0)..][..200]
        );
    }
}
