//! The preview's Stabilized mode: the clip's frames seen from a locked or
//! smoothed virtual camera through the telemetry (core's `stabilize`, drawn
//! on the GPU from a per-line table), with the switches that make faults
//! show (quaternions or gyro, declared or measured telemetry, OIS on or off,
//! a live time offset) and the residual motion measured frame by frame.

use std::sync::{Arc, Mutex};

use eframe::{egui, egui_wgpu};
use egui_plot::{Line, Plot, PlotPoints, VLine};
use gyrolens_core::camera::orientation::OrientationSource;
use gyrolens_core::media::frames::DecoderPreference;
use gyrolens_core::stabilize::estimates::with_estimates;
use gyrolens_core::stabilize::frame::{CpuRemap, Remap};
use gyrolens_core::stabilize::plan::{FramePlan, StabilizeSettings, Stabilizer};
use gyrolens_core::stabilize::run::{FrameResidual, stabilize_frames};
use gyrolens_core::stabilize::smooth::Smoothing;
use gyrolens_core::verify::pipeline::VerifyReport;

use crate::gpu;
use crate::gpu::pipeline::LineTable;
use crate::gpu::remap::GpuRemap;
use crate::gui::state::document::{Document, Source};
use crate::gui::state::frames::{SharedFrames, decode_frame};
use crate::gui::task::Task;
use crate::gui::widgets::plot::show_with_readout;
use crate::theme;

/// Which telemetry the stabilization reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Telemetry {
    /// As the clip declares it.
    Declared,
    /// As the optical check measured it (offset, IMU axes, readout, OIS/IBIS gains).
    Measured,
}

/// The Stabilized mode's switches and what it has computed.
pub struct Stabilized {
    /// Whether the preview stabilizes.
    pub on: bool,
    /// The orientation's source.
    pub source: OrientationSource,
    /// Smooth (else locked).
    pub smooth: bool,
    /// The smoothing's time constant, s.
    pub time_constant_s: f64,
    /// The frame a locked camera holds, 0-based.
    pub lock_frame: usize,
    /// The gyro's lateness added on top of the telemetry's, ms.
    pub offset_ms: f64,
    /// Declared or measured telemetry.
    pub telemetry: Telemetry,
    /// Take the OIS/IBIS shifts out.
    pub stabilizers: bool,
    /// What the settings in use changed from the declared telemetry, in words.
    pub changes: Vec<String>,
    /// The GPU "Measure residual motion" remaps on (a hardware adapter);
    /// `None`: the CPU.
    pub remap_device: Option<egui_wgpu::RenderState>,
    stabilizer: Option<(StabilizerKey, Result<Arc<Stabilizer>, String>)>,
    plan: Option<(StabilizerKey, usize, Result<Planned, String>)>,
    generation: u64,
    residuals: Option<ResidualRun>,
}

impl Default for Stabilized {
    fn default() -> Self {
        Self {
            on: false,
            source: OrientationSource::Quaternions,
            smooth: false,
            time_constant_s: 0.5,
            lock_frame: 0,
            offset_ms: 0.0,
            telemetry: Telemetry::Declared,
            stabilizers: true,
            changes: Vec::new(),
            remap_device: None,
            stabilizer: None,
            plan: None,
            generation: 0,
            residuals: None,
        }
    }
}

/// A frame's plan and the table the shader reads from it.
type Planned = (Arc<LineTable>, Arc<FramePlan>);

/// What a stabilizer is made for: a new key means a new one.
#[derive(Debug, Clone, PartialEq)]
struct StabilizerKey {
    source: Source,
    clip: usize,
    size: (u32, u32),
    settings: StabilizeSettings,
}

/// A frame's stabilization ready to draw.
pub struct Ready {
    /// The table the shader reads.
    pub lines: Arc<LineTable>,
    /// Changes whenever `lines` does.
    pub generation: u64,
    /// The plan it was made from (the CPU reference, the cursor readout).
    pub plan: Arc<FramePlan>,
}

/// The residual motion measured over the clip, frame by frame, off the UI
/// thread: each frame's as it comes, and the task (its error, if it fails).
struct ResidualRun {
    key: (StabilizerKey, DecoderPreference),
    /// Where the frames are remapped, in words.
    device: String,
    found: Arc<Mutex<Vec<FrameResidual>>>,
    task: Task<()>,
    error: Option<String>,
}

impl Drop for ResidualRun {
    fn drop(&mut self) {
        self.task.cancel();
    }
}

impl Stabilized {
    /// The settings the switches make, with the measured telemetry when chosen and there.
    fn settings(&mut self, report: Option<&VerifyReport>) -> StabilizeSettings {
        let base = StabilizeSettings {
            source: self.source,
            smoothing: if self.smooth {
                Smoothing::LowPass {
                    time_constant_s: self.time_constant_s,
                }
            } else {
                Smoothing::Locked
            },
            reference_frame: self.lock_frame,
            stabilizers: if self.stabilizers {
                StabilizeSettings::default().stabilizers
            } else {
                None
            },
            ..StabilizeSettings::default()
        };
        let (mut settings, changes) = match (self.telemetry, report) {
            (Telemetry::Measured, Some(r)) => with_estimates(base, r),
            _ => (base, Vec::new()),
        };
        self.changes = changes;
        settings.offset_ms += self.offset_ms;
        settings
    }

    /// The stabilization of `frame` for pictures of `size`, or why there is none.
    pub fn prepare(
        &mut self,
        doc: &Document,
        frame: usize,
        size: (u32, u32),
        fov_scale: f64,
        report: Option<&VerifyReport>,
    ) -> Result<Ready, String> {
        let mut settings = self.settings(report);
        settings.fov_scale = fov_scale;
        if settings.source == OrientationSource::Quaternions
            && doc.clip.streams.quaternions.values.len() < 2
        {
            settings.source = OrientationSource::Gyro;
        }
        let key = StabilizerKey {
            source: doc.source.clone(),
            clip: Arc::as_ptr(&doc.clip) as usize,
            size,
            settings,
        };
        if self.stabilizer.as_ref().is_none_or(|(k, _)| *k != key) {
            let made = Stabilizer::new(&doc.clip, size, settings)
                .map(Arc::new)
                .map_err(|e| e.to_string());
            self.stabilizer = Some((key.clone(), made));
        }
        let stabilizer = match &self.stabilizer {
            Some((_, Ok(s))) => Arc::clone(s),
            Some((_, Err(e))) => return Err(e.clone()),
            None => return Err("no stabilizer".into()),
        };
        let have = self
            .plan
            .as_ref()
            .is_some_and(|(k, f, _)| *k == key && *f == frame);
        if !have {
            self.generation += 1;
            let made = stabilizer
                .plan(&doc.clip, frame)
                .map(|plan| (Arc::new(LineTable::of(&plan)), Arc::new(plan)))
                .map_err(|e| e.to_string());
            self.plan = Some((key, frame, made));
        }
        match &self.plan {
            Some((_, _, Ok((lines, plan)))) => Ok(Ready {
                lines: Arc::clone(lines),
                generation: self.generation,
                plan: Arc::clone(plan),
            }),
            Some((_, _, Err(e))) => Err(e.clone()),
            None => Err("no plan".into()),
        }
    }

    /// The residual motion measured so far: (frame, mean px, its σ).
    pub fn residuals(&self) -> Vec<(usize, f64, f64)> {
        self.residuals.as_ref().map_or_else(Vec::new, |r| {
            r.found
                .lock()
                .map(|found| {
                    found
                        .iter()
                        .filter_map(|f| f.motion.map(|m| (f.frame, m.mean_px, m.sigma_px)))
                        .collect()
                })
                .unwrap_or_default()
        })
    }

    /// Whether the residual motion is being measured (takes the run's end).
    pub fn measuring(&mut self) -> bool {
        let Some(run) = &mut self.residuals else {
            return false;
        };
        if run.error.is_some() {
            return false;
        }
        match run.task.poll() {
            None => true,
            Some(Ok(())) => {
                run.error = Some(String::new());
                false
            }
            Some(Err(e)) => {
                run.error = Some(e);
                false
            }
        }
    }

    /// Why the last measurement of the residual motion stopped, if it failed.
    fn residual_error(&self) -> Option<&str> {
        self.residuals
            .as_ref()
            .and_then(|r| r.error.as_deref())
            .filter(|e| !e.is_empty())
    }

    /// Starts measuring the residual motion over the whole clip with the
    /// stabilizer in use (a run for other settings is stopped).
    pub fn measure(&mut self, ctx: &egui::Context, doc: &Document, decoder: DecoderPreference) {
        let Some((key, Ok(stabilizer))) = &self.stabilizer else {
            return;
        };
        let found: Arc<Mutex<Vec<FrameResidual>>> = Arc::default();
        let (clip, source, stabilizer, repaint, out) = (
            Arc::clone(&doc.clip),
            doc.source.clone(),
            Arc::clone(stabilizer),
            ctx.clone(),
            Arc::clone(&found),
        );
        let wake = ctx.clone();
        let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
        let device = match &self.remap_device {
            Some(state) => format!("remapped on the GPU ({})", gpu::device::describe(state)),
            None => "remapped on the CPU".to_string(),
        };
        let gpu = self.remap_device.clone();
        let task = Task::spawn(
            "measuring the residual motion",
            move || wake.request_repaint(),
            move |progress| {
                let frames = SharedFrames::default();
                let count = clip.frames.len();
                let mut remap: Box<dyn Remap> = match gpu {
                    Some(state) => Box::new(GpuRemap::new(state)),
                    None => Box::new(CpuRemap { threads }),
                };
                stabilize_frames(
                    &clip,
                    &stabilizer,
                    0..count,
                    &mut |n| {
                        if progress.cancelled() {
                            return Err("stopped".into());
                        }
                        decode_frame(&source, &clip, &frames, n, decoder)
                            .map(|d| d.image)
                            .map_err(|e| e.to_string())
                    },
                    &mut |_, _| Ok(()),
                    &mut |n, _, residual| {
                        if let (Some(r), Ok(mut found)) = (residual, out.lock()) {
                            found.push(*r);
                        }
                        progress.set(n + 1, count);
                        repaint.request_repaint();
                    },
                    remap.as_mut(),
                )
                .map(|_| ())
                .map_err(|e| {
                    if progress.cancelled() {
                        String::new()
                    } else {
                        e.to_string()
                    }
                })
            },
        );
        let run = ResidualRun {
            key: (key.clone(), decoder),
            device,
            found,
            task,
            error: None,
        };
        self.residuals = Some(run);
    }

    /// The switches, in the preview's side panel.
    pub fn controls(
        &mut self,
        ui: &mut egui::Ui,
        doc: Option<&Document>,
        frame: usize,
        decoder: DecoderPreference,
        report: Option<&VerifyReport>,
    ) {
        ui.checkbox(&mut self.on, "Stabilized (through the telemetry)");
        if !self.on {
            return;
        }
        ui.horizontal_wrapped(|ui| {
            ui.label("orientation");
            ui.selectable_value(
                &mut self.source,
                OrientationSource::Quaternions,
                "quaternions",
            );
            ui.selectable_value(&mut self.source, OrientationSource::Gyro, "integrated gyro");
        });
        ui.horizontal_wrapped(|ui| {
            ui.selectable_value(&mut self.smooth, false, "locked");
            ui.selectable_value(&mut self.smooth, true, "smoothed");
        });
        // Sliders on lines of their own, their names above: a narrow panel
        // cuts nothing and does not widen when smoothing is picked.
        if self.smooth {
            ui.label("smoothing time constant τ, s");
            ui.add(egui::Slider::new(&mut self.time_constant_s, 0.02..=5.0).logarithmic(true));
        }
        if !self.smooth {
            ui.horizontal_wrapped(|ui| {
                ui.label(format!("locked to frame {}", self.lock_frame + 1));
                if ui.button("lock here").clicked() {
                    self.lock_frame = frame;
                }
            });
        }
        ui.horizontal_wrapped(|ui| {
            ui.label("telemetry");
            ui.selectable_value(&mut self.telemetry, Telemetry::Declared, "declared");
            ui.add_enabled_ui(report.is_some(), |ui| {
                ui.selectable_value(&mut self.telemetry, Telemetry::Measured, "measured")
                    .on_disabled_hover_text("run the Optical check first");
            });
        });
        if self.telemetry == Telemetry::Measured && report.is_some() {
            let text = if self.changes.is_empty() {
                "the measurements agree with the declared telemetry".to_owned()
            } else {
                format!("using {}", self.changes.join("; "))
            };
            ui.label(egui::RichText::new(text).small());
        }
        ui.label("extra gyro offset, ms");
        ui.add(egui::Slider::new(&mut self.offset_ms, -50.0..=50.0).step_by(0.1));
        ui.checkbox(&mut self.stabilizers, "take the OIS/IBIS shifts out");
        let Some(doc) = doc else { return };
        ui.separator();
        let current = self.stabilizer.as_ref().map(|(k, _)| (k.clone(), decoder));
        let stale = self
            .residuals
            .as_ref()
            .is_some_and(|r| Some(&r.key) != current.as_ref());
        let running = self.measuring();
        ui.horizontal_wrapped(|ui| {
            let label = if running && !stale {
                "measuring…"
            } else {
                "Measure residual motion"
            };
            if ui
                .add_enabled(!running || stale, egui::Button::new(label))
                .on_hover_text("every frame stabilized (on a hardware GPU when there is one, else the CPU) and matched with the one before")
                .clicked()
            {
                self.measure(ui.ctx(), doc, decoder);
            }
            if running {
                ui.spinner();
            }
        });
        if stale {
            ui.colored_label(
                theme::GAP,
                "settings changed since the measurement: measure again",
            );
        }
        if let Some(e) = self.residual_error() {
            ui.colored_label(theme::GAP, e);
        }
        if let Some(run) = &self.residuals {
            ui.label(egui::RichText::new(&run.device).small());
        }
        residual_plot(ui, &self.residuals(), frame);
    }
}

/// The residual motion against the frame, the current frame marked.
fn residual_plot(ui: &mut egui::Ui, residuals: &[(usize, f64, f64)], frame: usize) {
    if residuals.is_empty() {
        ui.label(egui::RichText::new("residual motion: not measured yet").small());
        return;
    }
    let mean = residuals.iter().map(|r| r.1).sum::<f64>() / residuals.len() as f64;
    let worst = residuals
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .copied()
        .unwrap_or_default();
    ui.label(format!(
        "residual motion: mean {mean:.2} px, largest {:.2} px (frame {})",
        worst.1,
        worst.0 + 1
    ));
    match residuals.iter().find(|r| r.0 == frame) {
        Some(r) => ui.label(format!("this frame: {:.3} ± {:.3} px", r.1, r.2)),
        None if frame == 0 => ui.label("this frame: the first (no frame before it)"),
        None => ui.label("this frame: not measured (no matches)"),
    };
    let points: PlotPoints = residuals.iter().map(|r| [(r.0 + 1) as f64, r.1]).collect();
    let plot = Plot::new("residual motion")
        .height(120.0)
        .include_y(0.0)
        .x_axis_label("frame")
        .y_axis_label("px");
    let readout = |p: egui_plot::PlotPoint| {
        let n = p.x.round();
        let r = residuals.iter().find(|r| (r.0 + 1) as f64 == n)?;
        Some(format!("frame {n:.0}: {:.3} ± {:.3} px", r.1, r.2))
    };
    show_with_readout(
        ui,
        plot,
        |plot| {
            plot.line(Line::new("mean residual px", points).color(theme::READOUT_LINE));
            plot.vline(VLine::new("frame", (frame + 1) as f64));
        },
        readout,
    );
}

/// The residual motion on the timelines' time axis: (s since the first frame, mean px).
pub fn residual_series(doc: &Document, residuals: &[(usize, f64, f64)]) -> Vec<[f64; 2]> {
    let origin = doc.origin_us();
    residuals
        .iter()
        .filter_map(|&(n, px, _)| {
            doc.frame_starts_us
                .get(n)
                .map(|t| [(t - origin) * 1e-6, px])
        })
        .collect()
}
