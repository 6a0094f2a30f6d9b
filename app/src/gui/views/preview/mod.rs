//! The undistortion preview: a picture (video frame, still, synthetic target)
//! undistorted on the GPU through a lens (the clip's, a loaded profile, the
//! current fit), with a before/after divider, grid and rolling-shutter
//! overlays, pan and zoom, and the pixel under the cursor in both coordinates.

mod controls;
mod navigate;
pub mod picture;
pub mod renderer;
pub mod stabilized;

use std::sync::Arc;

use eframe::egui::{self, Color32, Pos2, Sense, Stroke, pos2};
use eframe::egui_wgpu;
use gyrolens_core::camera::timing::readout_marks;
use gyrolens_core::images::rgba::RgbaImage;
use gyrolens_core::lens::Lens;
use gyrolens_core::lens::source::lens_from_clip;
use gyrolens_core::lens::undistort::{output_intrinsics, source_position};
use gyrolens_core::media::frames::DecoderPreference;

use self::picture::{Made, PictureChoice, PictureKey, make};
use self::renderer::PreviewCallback;
use self::stabilized::{Ready, Stabilized};
use super::{View, ViewContext};
use crate::gpu::pipeline::{Overlay, Uniforms};
use crate::gui::state::document::Document;
use crate::gui::task::{Keyed, Task};
use crate::gui::widgets::layout;
use crate::gui::widgets::picture::PictureView;
use crate::theme;

/// How near the divider (points) a drag must start to move it.
const DIVIDER_GRAB: f32 = 10.0;

/// Which lens the preview undistorts with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LensChoice {
    /// The clip's lens data at the selected frame.
    Clip,
    /// The lens loaded in the workbench.
    Workbench,
    /// The workbench's current fit.
    Fit,
}

/// The pixel under the cursor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelReadout {
    /// In the undistorted (output) image, px.
    pub undistorted: Option<[f64; 2]>,
    /// In the picture as recorded, px.
    pub distorted: Option<[f64; 2]>,
}

/// The lenses the preview can use, from the rest of the app.
pub struct LensOffer<'a> {
    /// The workbench's loaded lens.
    pub workbench: Option<&'a Lens>,
    /// The workbench's fit.
    pub fit: Option<&'a Lens>,
}

/// The preview's state.
pub struct Preview {
    /// The picture.
    pub choice: PictureChoice,
    /// The lens.
    pub lens_choice: LensChoice,
    /// Output field-of-view scale (>1 shows more).
    pub fov_scale: f64,
    /// Show the recorded picture left of a divider.
    pub split: bool,
    /// The divider, as a fraction of the output width.
    pub split_at: f32,
    /// Grid overlay.
    pub grid: bool,
    /// Rolling-shutter overlay.
    pub shutter: bool,
    /// Zoom, 1 = the whole picture fits.
    pub zoom: f32,
    /// The output pixel at the centre of the view (`None`: the picture's centre).
    pub center: Option<[f32; 2]>,
    /// The still image path being typed.
    pub still_entry: String,
    /// The pixel under the cursor, once hovered.
    pub readout: Option<PixelReadout>,
    /// The largest texture side the GPU takes, px; 0 without the GPU
    /// pipeline (a CPU rendering is shown then).
    pub max_texture_side: u32,
    /// The Stabilized mode.
    pub stabilized: Stabilized,
    /// Whether the clip plays (a frame on as soon as the last one is shown,
    /// at most at the clip's frame rate).
    pub playing: bool,
    last_step: Option<std::time::Instant>,
    pictures: Keyed<PictureKey, Made>,
    /// Why no picture is wanted (no clip, no lens for a target).
    error: Option<String>,
    cpu: Option<(Vec<u8>, egui::TextureHandle)>,
    cpu_renderings: Keyed<Vec<u8>, RgbaImage>,
    frames: crate::gui::state::frames::SharedFrames,
    dragging_divider: bool,
    /// The picture as recorded, shown while there is no lens to undistort it.
    recorded: PictureView,
}

/// Where a lens comes from, said when the preview has none.
const NO_LENS_HINT: &str = "Shown as recorded. To undistort it, load a lens profile in the \
     Workbench (Lens: Load profile) and choose \"Workbench lens\" above; to stabilize it, open \
     the clip with its profile (gyrolens CLIP --lens PROFILE.json).";

impl Default for Preview {
    fn default() -> Self {
        Self {
            choice: PictureChoice::VideoFrame,
            lens_choice: LensChoice::Clip,
            fov_scale: 1.0,
            split: true,
            split_at: 0.5,
            grid: false,
            shutter: false,
            zoom: 1.0,
            center: None,
            still_entry: String::new(),
            readout: None,
            max_texture_side: 0,
            stabilized: Stabilized::default(),
            playing: false,
            last_step: None,
            pictures: Keyed::default(),
            error: None,
            cpu: None,
            cpu_renderings: Keyed::default(),
            frames: Default::default(),
            dragging_divider: false,
            recorded: PictureView::default(),
        }
    }
}

impl Preview {
    /// The lens chosen, at its own image size, or why there is none.
    pub fn lens(
        &self,
        doc: Option<&Document>,
        frame: usize,
        offer: &LensOffer<'_>,
    ) -> Result<Lens, String> {
        match self.lens_choice {
            LensChoice::Clip => {
                let doc = doc.ok_or("no clip is open")?;
                lens_from_clip(&doc.clip, frame + 1)
                    .map(|l| l.lens)
                    .map_err(|e| e.to_string())
            }
            LensChoice::Workbench => offer
                .workbench
                .cloned()
                .ok_or_else(|| "no lens is loaded in the workbench".into()),
            LensChoice::Fit => offer
                .fit
                .cloned()
                .ok_or_else(|| "the workbench has no fit".into()),
        }
    }

    /// The key of the picture wanted now.
    fn wanted(
        &self,
        doc: Option<&Document>,
        frame: usize,
        decoder: DecoderPreference,
        lens: Option<&Lens>,
    ) -> Result<PictureKey, String> {
        match &self.choice {
            PictureChoice::VideoFrame => {
                let doc = doc.ok_or("no clip is open")?;
                Ok(PictureKey::Video {
                    source: doc.source.clone(),
                    frame,
                    decoder,
                })
            }
            PictureChoice::Still(path) => Ok(PictureKey::Still(path.clone())),
            PictureChoice::Target(pattern) => lens
                .map(|l| PictureKey::Target(*pattern, Box::new(l.clone())))
                .ok_or_else(|| "a synthetic target needs a lens".into()),
        }
    }

    /// Starts making the wanted picture unless it is there or on its way;
    /// takes a finished one.
    fn update_picture(
        &mut self,
        ctx: &egui::Context,
        key: Result<PictureKey, String>,
        doc: Option<&Document>,
    ) {
        self.pictures.poll();
        let key = match key {
            Ok(k) => k,
            Err(e) => {
                self.error = Some(e);
                return;
            }
        };
        self.error = None;
        // One picture at a time: while scrubbing, the newest wanted picture
        // starts when the one being made is done.
        self.pictures.want(&key, || {
            let ctx = ctx.clone();
            let clip = doc.map(|d| Arc::clone(&d.clip));
            let frames = Arc::clone(&self.frames);
            let job = key.clone();
            Task::spawn(
                "making the picture (the decoder failed)",
                move || ctx.request_repaint(),
                move |_| make(&job, clip.as_deref(), &frames),
            )
        });
    }

    /// The picture made last, and what it is of.
    fn picture(&self) -> Option<(&PictureKey, &Made)> {
        self.pictures.latest()
    }

    /// Why the picture could not be made, or why none is wanted.
    fn failure(&self) -> Option<&str> {
        self.error.as_deref().or(self.pictures.last_error())
    }

    /// Whether a picture is being made.
    pub fn busy(&self) -> bool {
        self.pictures.running().is_some() || self.cpu_renderings.running().is_some()
    }

    /// What made the picture shown (decoder and why), or why none is shown.
    pub fn status(&self) -> String {
        match (self.picture(), self.failure(), self.pictures.running()) {
            (_, Some(e), _) => format!("No picture: {e}"),
            (_, None, Some(_)) => "Making the picture…".into(),
            (Some((_, made)), None, None) => made.origin.clone(),
            (None, None, None) => "No picture yet.".into(),
        }
    }

    /// Whether the view stabilizes now.
    fn stabilizing(&self) -> bool {
        self.stabilized.on
            && self.choice == PictureChoice::VideoFrame
            && self.lens_choice == LensChoice::Clip
    }

    /// The picture, undistorted (or stabilized), filling `ui`; with play
    /// controls that move `selected`.
    pub fn view(&mut self, ui: &mut egui::Ui, cx: &mut ViewContext<'_>) {
        let (doc, frame, decoder, report) = (cx.doc, cx.frame(), cx.settings.decoder, cx.verified);
        let offer = LensOffer {
            workbench: cx.workbench_lens,
            fit: cx.workbench_fit,
        };
        self.transport(ui, doc, frame, cx.commands);
        let lens = self.lens(doc, frame, &offer);
        let key = self.wanted(doc, frame, decoder, lens.as_ref().ok());
        self.update_picture(ui.ctx(), key, doc);
        ui.label(self.status());
        if let Some(p) = &self.readout {
            let fmt = |v: Option<[f64; 2]>| {
                v.map_or("outside the lens".into(), |[x, y]| {
                    format!("({x:.1}, {y:.1})")
                })
            };
            let output = if self.stabilizing() {
                "stabilized"
            } else {
                "undistorted"
            };
            ui.label(format!(
                "cursor: {output} {} px · recorded {} px",
                fmt(p.undistorted),
                fmt(p.distorted)
            ));
        } else {
            ui.label("cursor: move over the picture for its coordinates");
        }
        let lens = match lens {
            Ok(l) => l,
            Err(e) => {
                ui.colored_label(theme::GAP, format!("No lens: {e}"));
                // The picture needs no lens to be seen: show it as recorded,
                // and say where a lens comes from.
                if let Some((_, made)) = self.picture() {
                    let image = Arc::clone(&made.image);
                    ui.label(NO_LENS_HINT);
                    self.recorded
                        .show(ui, "recorded picture", &image, Color32::WHITE, None);
                }
                return;
            }
        };
        let Some((_, made)) = self.picture() else {
            if self.pictures.running().is_some() {
                ui.spinner();
            }
            return;
        };
        let image = Arc::clone(&made.image);
        let generation = self.pictures.generation();
        let size = (image.width, image.height);
        let ready: Option<Ready> = match (self.stabilizing(), doc) {
            (true, Some(doc)) => {
                match self
                    .stabilized
                    .prepare(doc, frame, size, self.fov_scale, report)
                {
                    Ok(r) => Some(r),
                    Err(e) => {
                        ui.colored_label(theme::GAP, format!("Cannot stabilize: {e}"));
                        return;
                    }
                }
            }
            _ => None,
        };
        let fits_gpu = image.width.max(image.height) <= self.max_texture_side;
        if self.max_texture_side == 0 {
            ui.label("CPU rendering (no GPU pipeline here): the divider's left side and the rolling-shutter overlay need the GPU");
        } else if !fits_gpu {
            ui.label(format!(
                "CPU rendering: the picture ({}×{}) is larger than the GPU's largest texture ({} px)",
                image.width, image.height, self.max_texture_side
            ));
        }
        let lens = lens.scaled_to(image.width, image.height);
        let (w, h) = (image.width as f32, image.height as f32);
        let (rect, response) = ui.allocate_exact_size(ui.available_size(), Sense::click_and_drag());
        let fit = (rect.width() / w).min(rect.height() / h).max(1e-6);
        let scale = fit * self.zoom;
        let center = self.center.unwrap_or([w / 2.0 - 0.5, h / 2.0 - 0.5]);
        let to_output = |p: Pos2| {
            [
                center[0] + (p.x - rect.center().x) / scale,
                center[1] + (p.y - rect.center().y) / scale,
            ]
        };
        let split_u = if self.split {
            self.split_at * w - 0.5
        } else {
            f32::NEG_INFINITY
        };
        let divider_x = rect.center().x + (split_u - center[0]) * scale;
        self.navigate(ui, &response, rect, scale, center, divider_x, w);
        let origin = to_output(rect.min);
        let span = [rect.width() / scale, rect.height() / scale];
        let overlay = Overlay {
            split_u,
            grid: self.grid,
            tint: self.shutter,
            marks: if self.shutter {
                marks(doc, frame, (image.width, image.height))
            } else {
                Vec::new()
            },
            vertical_readout: vertical_readout(doc),
            mark_half_width: (1.0 / scale).max(0.5),
            outside: [0.12, 1.0],
        };
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, Color32::from_gray(30));
        if fits_gpu {
            let uniforms =
                Uniforms::new(&lens, self.fov_scale, origin, span, &overlay).map(
                    |u| match &ready {
                        Some(r) => u.stabilized(&r.lines),
                        None => u,
                    },
                );
            match uniforms {
                Ok(uniforms) => {
                    painter.add(egui_wgpu::Callback::new_paint_callback(
                        rect,
                        PreviewCallback {
                            picture: image,
                            generation,
                            uniforms,
                            lines: ready.as_ref().map(|r| (Arc::clone(&r.lines), r.generation)),
                        },
                    ));
                }
                Err(e) => {
                    painter.text(
                        rect.center(),
                        egui::Align2::CENTER_CENTER,
                        e,
                        egui::FontId::default(),
                        theme::GAP,
                    );
                }
            }
        } else {
            let plan = ready.as_ref().map(|r| (Arc::clone(&r.plan), r.generation));
            self.cpu_view(
                ui, &painter, &image, &lens, plan, rect, origin, span, generation,
            );
        }
        if self.split {
            painter.line_segment(
                [pos2(divider_x, rect.top()), pos2(divider_x, rect.bottom())],
                Stroke::new(2.0, Color32::WHITE),
            );
            let label = |x: f32, text: &str, align| {
                painter.text(
                    pos2(x, rect.top() + 6.0),
                    align,
                    text,
                    egui::FontId::proportional(13.0),
                    Color32::WHITE,
                );
            };
            label(divider_x - 8.0, "as recorded", egui::Align2::RIGHT_TOP);
            let right = if ready.is_some() {
                "stabilized"
            } else {
                "undistorted"
            };
            label(divider_x + 8.0, right, egui::Align2::LEFT_TOP);
        }
        self.readout = response.hover_pos().map(|p| {
            let [u, v] = to_output(p).map(f64::from);
            match &ready {
                Some(r) if u >= f64::from(split_u) => PixelReadout {
                    undistorted: Some([u, v]),
                    distorted: r.plan.source_position(u, v),
                },
                Some(_) => PixelReadout {
                    undistorted: None,
                    distorted: Some([u, v]),
                },
                None => readout(&lens, self.fov_scale, [u, v], f64::from(split_u)),
            }
        });
        self.advance(ui.ctx(), doc, frame, cx.commands);
    }
}

impl View for Preview {
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut ViewContext<'_>) {
        let window = ui.max_rect().width();
        let (doc, frame, report) = (cx.doc, cx.frame(), cx.verified);
        layout::side(egui::Panel::left("preview controls"), window, 0.34, 330.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                self.controls(ui, &mut cx.settings.decoder, doc, frame, report);
            });
        });
        egui::CentralPanel::default().show(ui, |ui| self.view(ui, cx));
    }

    fn busy(&self) -> bool {
        Preview::busy(self)
    }

    fn wait(&mut self) {
        self.pictures.wait();
        self.cpu_renderings.wait();
    }

    fn cancel(&mut self) {
        self.pictures.cancel();
        self.cpu_renderings.cancel();
    }
}

/// Both coordinates of output pixel `[u, v]`: left of `split_u` the view shows
/// the recorded picture, so `[u, v]` is a distorted position there.
fn readout(lens: &Lens, fov_scale: f64, [u, v]: [f64; 2], split_u: f64) -> PixelReadout {
    let out = output_intrinsics(lens, fov_scale);
    if u < split_u {
        let undistorted = lens
            .unproject_px([u, v])
            .filter(|r| r[2] > 0.0)
            .map(|r| [out.fx * r[0] / r[2] + out.cx, out.fy * r[1] / r[2] + out.cy]);
        PixelReadout {
            undistorted,
            distorted: Some([u, v]),
        }
    } else {
        PixelReadout {
            undistorted: Some([u, v]),
            distorted: source_position(lens, &out, u, v),
        }
    }
}

/// Whether the clip's readout runs along rows (the default without a header).
fn vertical_readout(doc: Option<&Document>) -> bool {
    doc.and_then(|d| d.clip.header())
        .and_then(|h| h.clip.as_ref())
        .is_none_or(|m| {
            gyrolens_core::camera::timing::ReadoutOrder::of(m.frame_readout_direction()).vertical
        })
}

/// The frame's sample marks, scaled from the clip's frame rows (or columns,
/// for horizontal readout) to the picture's.
fn marks(
    doc: Option<&Document>,
    frame: usize,
    (width, height): (u32, u32),
) -> Vec<gyrolens_core::camera::timing::ReadoutMark> {
    let Some(doc) = doc else { return Vec::new() };
    let (Some(f), Some(meta)) = (
        doc.clip.frame(frame),
        doc.clip.header().and_then(|h| h.clip.as_ref()),
    ) else {
        return Vec::new();
    };
    let rows = gyrolens_core::camera::timing::readout_row_count(meta).max(1);
    let along = if vertical_readout(Some(doc)) {
        height
    } else {
        width
    };
    let scale = f64::from(along) / f64::from(rows);
    readout_marks(f, meta)
        .into_iter()
        .map(|mut m| {
            m.line = (m.line + 0.5) * scale - 0.5;
            m
        })
        .collect()
}

#[cfg(test)]
mod tests;
