//! `gyrolens stabilize`: a clip's frames seen from a locked or smoothed
//! virtual camera through its own telemetry (declared, corrected by hand, or
//! as `verify` measures it), written as a video or PNGs, with the residual
//! motion of each frame: the artefact to attach to a bug report.

use std::path::PathBuf;

use anyhow::anyhow;
use gyrolens_core::camera::axes::AxisMapping;
use gyrolens_core::camera::orientation::OrientationSource;
use gyrolens_core::render::encode::Preset;
use gyrolens_core::stabilize::estimates::with_estimates;
use gyrolens_core::stabilize::frame::{CpuRemap, Remap};
use gyrolens_core::stabilize::plan::{Readout, StabilizeSettings, Stabilizer};
use gyrolens_core::stabilize::run::{FrameResidual, stabilize_frames};
use gyrolens_core::stabilize::smooth::Smoothing;
use gyrolens_core::verify::pipeline::VerifySettings;

use super::frames::{FrameSink, frame_rate};
use super::render::{EncoderArg, direction};
use crate::Failure;
use crate::gpu;
use crate::gpu::device::Preference;
use crate::gpu::remap::GpuRemap;
use crate::progress::Reporter;

/// How the virtual camera follows the real one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// Held at the first frame's orientation (or --lock-frame's).
    Locked,
    /// A two-way low-pass of the camera's path (--time-constant).
    Smooth,
}

/// Where the orientation comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SourceArg {
    /// The fused quaternions (the gyro when the clip has none).
    Quaternions,
    /// The raw gyro, integrated under the IMU orientation.
    Gyro,
}

/// Where the frames are remapped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceArg {
    /// A hardware GPU through wgpu when there is one, else the CPU (a
    /// software rasterizer is slower than the CPU's remap).
    Auto,
    /// wgpu on whatever adapter there is, a software rasterizer too (an
    /// error when there is none).
    Gpu,
    /// The CPU.
    Cpu,
}

/// What the command line asked for.
#[derive(Debug, clap::Args)]
pub struct StabilizeArgs {
    /// The clip.
    pub clip: PathBuf,
    /// Frames to stabilize, 1-based and inclusive: A-B (default: all).
    #[arg(long, value_name = "A-B")]
    pub frames: Option<String>,
    /// How the virtual camera follows the real one.
    #[arg(long, value_enum, default_value_t = ModeArg::Locked)]
    pub mode: ModeArg,
    /// The smoothing's time constant, s (with --mode smooth).
    #[arg(long, default_value_t = 0.5)]
    pub time_constant: f64,
    /// The frame a locked camera holds, 1-based (default: the first stabilized).
    #[arg(long)]
    pub lock_frame: Option<usize>,
    /// The orientation's source.
    #[arg(long, value_enum, default_value_t = SourceArg::Quaternions)]
    pub source: SourceArg,
    /// How late the gyro's (and quaternions') clock is, ms.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub offset_ms: f64,
    /// Read the gyro under this IMU orientation instead of the declared one, e.g. yXz.
    #[arg(long)]
    pub imu_orientation: Option<String>,
    /// A factor on the gyro's rates (57.2958 for a gyro written in rad/s).
    #[arg(long, default_value_t = 1.0)]
    pub gyro_scale: f64,
    /// Readout time, µs, instead of what the frames declare.
    #[arg(long)]
    pub readout_us: Option<f64>,
    /// Readout direction instead of the declared one.
    #[arg(long)]
    pub readout_direction: Option<String>,
    /// The gyro's constant bias to take off: auto (what the IMU shows where
    /// the camera is still and from gravity), off, or X,Y,Z in °/s (raw axes).
    #[arg(long, default_value = "auto", value_name = "auto|off|X,Y,Z", value_parser = bias_arg)]
    pub bias: BiasArg,
    /// Hold the horizon level with the accelerometer's gravity.
    #[arg(long)]
    pub horizon: bool,
    /// A Gyroflow lens profile to read the clip through instead of its own
    /// lens data (cameras that record none need one), or a folder of
    /// profiles whose best match for the clip is taken (`gyrolens lens match`).
    #[arg(long, value_name = "PROFILE.json")]
    pub lens: Option<PathBuf>,
    /// Leave the OIS and IBIS shifts in.
    #[arg(long)]
    pub no_stabilizers: bool,
    /// Measure the telemetry against the pixels first and stabilize with what
    /// it finds (offset, IMU orientation, readout, stabilizer gains).
    #[arg(long)]
    pub verified: bool,
    /// Output field-of-view scale (> 1 shows more, < 1 crops).
    #[arg(long, default_value_t = 1.0)]
    pub fov: f64,
    /// Print each frame's residual motion.
    #[arg(long)]
    pub per_frame: bool,
    /// Where the frames are remapped.
    #[arg(long, value_enum, default_value_t = DeviceArg::Auto)]
    pub device: DeviceArg,
    /// Video encoder (for an .mp4 output).
    #[arg(long, value_enum, default_value_t = EncoderArg::Auto)]
    pub encoder: EncoderArg,
    /// libx264 quality (lower is better; its veryfast preset).
    #[arg(long, default_value_t = 18, value_parser = clap::value_parser!(u8).range(0..=51))]
    pub crf: u8,
    /// The video to write (.mp4), or a folder (ending in /, or existing) for PNGs.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Which gyro bias to take off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BiasArg {
    /// The IMU's own estimate.
    Auto,
    /// None.
    Off,
    /// This one, °/s per raw axis.
    Given([f64; 3]),
}

/// `auto`, `off` or three finite numbers separated by commas.
fn bias_arg(text: &str) -> Result<BiasArg, String> {
    match text {
        "auto" => return Ok(BiasArg::Auto),
        "off" => return Ok(BiasArg::Off),
        _ => {}
    }
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>().map_err(|e| format!("{v:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match values.as_slice() {
        &[x, y, z] if values.iter().all(|v| v.is_finite() && v.abs() < 100.0) => {
            Ok(BiasArg::Given([x, y, z]))
        }
        _ => Err("the bias is auto, off, or X,Y,Z in °/s (each under 100)".into()),
    }
}

fn usage(message: String) -> Failure {
    Failure::Usage(anyhow!(message))
}

/// The stabilization settings the arguments ask for (before `--verified`).
fn settings(
    args: &StabilizeArgs,
    clip: &gyrolens_core::clip::Clip,
    range: &std::ops::Range<usize>,
) -> Result<StabilizeSettings, Failure> {
    if !(args.fov.is_finite() && args.fov > 0.05 && args.fov <= 20.0) {
        return Err(usage(format!(
            "--fov {}: use a scale from 0.05 to 20",
            args.fov
        )));
    }
    if !(args.time_constant.is_finite() && args.time_constant >= 0.0) {
        return Err(usage("--time-constant must be a time ≥ 0 s".into()));
    }
    if !(args.gyro_scale.is_finite() && args.gyro_scale > 0.0) {
        return Err(usage("--gyro-scale must be a positive factor".into()));
    }
    if !args.offset_ms.is_finite() {
        return Err(usage("--offset-ms must be a number".into()));
    }
    let mapping = args
        .imu_orientation
        .as_deref()
        .map(AxisMapping::parse)
        .transpose()
        .map_err(|e| usage(format!("--imu-orientation: {e}")))?;
    if args
        .readout_us
        .is_some_and(|r| !(r.is_finite() && r >= 0.0))
    {
        return Err(usage("--readout-us must be a time ≥ 0 µs".into()));
    }
    let readout = match (&args.readout_direction, args.readout_us) {
        (None, None) => None,
        (d, readout_us) => Some(Readout {
            direction: d.as_deref().map(direction).transpose()?,
            readout_us,
        }),
    };
    let reference = match args.lock_frame {
        Some(0) => return Err(usage("--lock-frame is 1-based".into())),
        Some(n) if n > clip.frames.len() => {
            return Err(usage(format!(
                "--lock-frame {n}: the clip has {} frames (1 to {})",
                clip.frames.len(),
                clip.frames.len()
            )));
        }
        Some(n) => n - 1,
        None => range.start,
    };
    Ok(StabilizeSettings {
        source: match args.source {
            SourceArg::Quaternions => OrientationSource::Quaternions,
            SourceArg::Gyro => OrientationSource::Gyro,
        },
        smoothing: match args.mode {
            ModeArg::Locked => Smoothing::Locked,
            ModeArg::Smooth => Smoothing::LowPass {
                time_constant_s: args.time_constant,
            },
        },
        reference_frame: reference,
        offset_ms: args.offset_ms,
        mapping,
        gyro_scale: args.gyro_scale,
        gyro_bias_dps: match args.bias {
            BiasArg::Auto => {
                gyrolens_core::camera::bias::of_clip(clip).map_or([0.0; 3], |b| b.removable_dps())
            }
            BiasArg::Off => [0.0; 3],
            BiasArg::Given(b) => b,
        },
        horizon: args.horizon,
        readout,
        stabilizers: if args.no_stabilizers {
            None
        } else {
            StabilizeSettings::default().stabilizers
        },
        fov_scale: args.fov,
    })
}

/// The settings in words.
fn describe(settings: &StabilizeSettings) -> String {
    let mode = match settings.smoothing {
        Smoothing::Locked => format!("locked to frame {}", settings.reference_frame + 1),
        Smoothing::LowPass { time_constant_s } => format!("smoothed over {time_constant_s} s"),
    };
    let stabilizers = if settings.stabilizers.is_some() {
        "OIS/IBIS taken out"
    } else {
        "OIS/IBIS left in"
    };
    let [x, y, z] = settings.gyro_bias_dps;
    format!(
        "{mode}, orientation from the {}, gyro {:+.3} ms late, bias {x:+.3}, {y:+.3}, {z:+.3} °/s taken off, {}{stabilizers}",
        settings.source.name(),
        settings.offset_ms,
        if settings.horizon {
            "horizon held level, "
        } else {
            ""
        }
    )
}

/// The residual motion, summed up in lines.
fn summary(residuals: &[FrameResidual], per_frame: bool) -> Vec<String> {
    let mut lines = Vec::new();
    if per_frame {
        lines.push("  frame   mean px   ± px   largest px   matches   outliers".to_owned());
        for r in residuals {
            lines.push(match r.motion {
                Some(m) => format!(
                    "  {:>5}   {:>7.3}   {:>4.3}   {:>10.3}   {:>7}   {:>8}",
                    r.frame + 1,
                    m.mean_px,
                    m.sigma_px,
                    m.largest_px,
                    format!("{}/{}", m.matched, m.points),
                    m.outliers
                ),
                None => format!("  {:>5}   no matches", r.frame + 1),
            });
        }
    }
    let measured: Vec<(usize, f64)> = residuals
        .iter()
        .filter_map(|r| r.motion.map(|m| (r.frame, m.mean_px)))
        .collect();
    if measured.is_empty() {
        lines.push("residual motion: not observable (no frame pair matched)".into());
        return lines;
    }
    let mut sorted: Vec<f64> = measured.iter().map(|m| m.1).collect();
    sorted.sort_by(f64::total_cmp);
    let mean = sorted.iter().sum::<f64>() / sorted.len() as f64;
    let worst = measured
        .iter()
        .copied()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("not empty");
    let over = measured.iter().filter(|m| m.1 > 1.0).count();
    lines.push(format!(
        "residual motion frame to frame (image matches, beyond the virtual camera's turn): mean {mean:.3} px, median {:.3} px, largest {:.3} px (frame {}); {over} of {} frames over 1 px",
        sorted[sorted.len() / 2],
        worst.1,
        worst.0 + 1,
        measured.len()
    ));
    lines
}

/// The remap `device` asks for, said on stdout.
fn remap_on(device: DeviceArg) -> Result<Box<dyn Remap>, Failure> {
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let cpu = || -> Box<dyn Remap> { Box::new(CpuRemap { threads }) };
    if device == DeviceArg::Cpu {
        println!("remapping on the CPU ({threads} threads)");
        return Ok(cpu());
    }
    match (device, gpu::device::open(Preference::Hardware)) {
        (DeviceArg::Auto, Ok(state)) if gpu::device::is_software(&state) => {
            println!(
                "remapping on the CPU ({threads} threads): the only GPU adapter, {}, is slower",
                gpu::device::describe(&state)
            );
            Ok(cpu())
        }
        (DeviceArg::Auto, Err(e)) => {
            println!("remapping on the CPU ({threads} threads): {e}");
            Ok(cpu())
        }
        (_, Ok(state)) => {
            let remap = GpuRemap::new(state);
            println!("remapping on the GPU ({})", remap.describe());
            Ok(Box::new(remap))
        }
        (_, Err(e)) => Err(Failure::Unreadable(anyhow!("--device gpu: {e}"))),
    }
}

/// Runs `gyrolens stabilize`.
pub fn run(args: &StabilizeArgs) -> Result<(), Failure> {
    super::refuse_overwriting(&args.output, &[&args.clip])?;
    FrameSink::is_folder(&args.output)?;
    let mut clip = super::open_clip(&args.clip)?;
    if let Some(profile) = &args.lens {
        for change in super::with_lens(&mut clip, profile)? {
            eprintln!("{change}");
        }
    }
    let range = match args.frames.as_deref() {
        Some(text) => super::frame_range(text, clip.frames.len())?,
        None => 0..clip.frames.len(),
    };
    if range.is_empty() {
        return Err(usage(format!("{} has no frames", args.clip.display())));
    }
    let mut settings = settings(args, &clip, &range)?;
    if args.verified {
        let verify = VerifySettings {
            frames: range.clone(),
            ..VerifySettings::default()
        };
        let report = super::verify::measure(&args.clip, &clip, verify)?;
        let (measured, changed) = with_estimates(settings, &report);
        settings = measured;
        if changed.is_empty() {
            println!("verified: the pictures agree with the declared telemetry (or cannot tell)");
        } else {
            println!("verified: stabilizing with {}", changed.join("; "));
        }
    }
    let mut pictures = super::ClipPictures::open(&args.clip, &clip)?;
    let first = pictures
        .rgba(&clip, clip.video_frame(range.start).unwrap_or(range.start))
        .map_err(|e| Failure::Unreadable(anyhow!("frame {}: {e}", range.start + 1)))?;
    let size = (first.width, first.height);
    if settings.source == OrientationSource::Quaternions
        && clip.streams.quaternions.values.len() < 2
    {
        println!("the clip has no quaternions: the orientation comes from the gyro");
        settings.source = OrientationSource::Gyro;
    }
    let stabilizer = Stabilizer::new(&clip, size, settings)
        .map_err(|e| Failure::Unreadable(anyhow!("{}: {e}", args.clip.display())))?;
    let name = args.clip.file_name().map_or_else(
        || args.clip.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    println!(
        "stabilize {name}: frames {}–{}, {}",
        range.start + 1,
        range.end,
        describe(stabilizer.settings())
    );
    // The device first: a GPU asked for and missing leaves no output behind.
    let mut remap = remap_on(args.device)?;
    let mut sink = FrameSink::open(
        &args.output,
        size,
        frame_rate(&clip),
        // Written as fast as frames are made: the stabilized clip is a
        // diagnostic view, and medium would take more than the remap.
        (args.crf, Preset::VeryFast, args.encoder.choice()),
    )?;
    let mut first = Some(first);
    let mut reporter = Reporter::with_unit("stabilizing", "frames");
    let residuals = stabilize_frames(
        &clip,
        &stabilizer,
        range.clone(),
        &mut |n| match first.take() {
            Some(p) if n == range.start => Ok(p),
            _ => pictures.rgba(&clip, clip.video_frame(n).unwrap_or(n)),
        },
        &mut |n, picture| sink.write(n, picture),
        &mut |done, total, _| reporter.count(done, total),
        remap.as_mut(),
    )
    .map_err(|e| Failure::Unreadable(anyhow!("{name}: {e}")))?;
    drop(reporter);
    println!("{}", sink.finish(&args.output, range.len())?);
    for line in summary(&residuals, args.per_frame) {
        println!("{line}");
    }
    Ok(())
}
