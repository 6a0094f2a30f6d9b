//! `gyrolens render`: a ground-truth clip (video + telemetry of one known truth,
//! faults planted on request), or the whole suite of them.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use gyrolens_core::lens::{Lens, Model};
use gyrolens_core::render::RenderConfig;
use gyrolens_core::render::encode::EncoderChoice;
use gyrolens_core::render::output::{VideoSettings, write_clip};
use gyrolens_core::render::scene::{SceneConfig, Target};
use gyrolens_core::render::suite::write_suite;
use gyrolens_core::schema::header::clip_metadata::ReadoutDirection;
use gyrolens_core::synth::SynthConfig;
use gyrolens_core::synth::faults::{Fault, Faults};
use gyrolens_core::synth::motion::MotionPreset;

use crate::Failure;
use crate::progress::Reporter;

/// The encoder asked for on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EncoderArg {
    /// ffmpeg's libx264 when available, else OpenH264.
    Auto,
    /// The system ffmpeg (libx264).
    Ffmpeg,
    /// The built-in OpenH264.
    Openh264,
}

/// What the command line asked for.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// Camera motion: still, handheld, walking, fast-pan[:DPS], vibration[:HZ[:DEG]], rate:X,Y,Z.
    #[arg(long, default_value = "handheld")]
    pub preset: String,
    /// The lens: a Gyroflow profile (.json) or a clip (its frame 1); default a 2.8 mm OpenCVFisheye.
    #[arg(long, conflicts_with = "model")]
    pub lens: Option<PathBuf>,
    /// A typed lens model: pinhole, opencv_fisheye, opencv_standard, poly3, poly5, ptlens, generic_polynomial.
    #[arg(long)]
    pub model: Option<String>,
    /// The typed model's coefficients, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        requires = "model"
    )]
    pub coefficients: Vec<f64>,
    /// The typed lens's focal length, px (principal point at the centre).
    #[arg(long, requires = "model")]
    pub focal_px: Option<f64>,
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x360")]
    pub size: String,
    /// Frame rate.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Length, s.
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f64,
    /// True rolling-shutter readout time, µs.
    #[arg(long, default_value_t = 8000.0)]
    pub readout: f64,
    /// True readout direction: TopToBottom, BottomToTop, LeftToRight, RightToLeft.
    #[arg(long, default_value = "TopToBottom")]
    pub readout_direction: String,
    /// Exposure time, µs (default 1/240 s).
    #[arg(long)]
    pub exposure: Option<f64>,
    /// Sub-samples per exposure for motion blur (1: none; at most 64).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub exposure_samples: u32,
    /// Sensor noise, σ in levels of 0–255.
    #[arg(long, default_value_t = 0.0)]
    pub noise: f64,
    /// Brightness lost in the corners, 0–1.
    #[arg(long, default_value_t = 0.0)]
    pub vignetting: f64,
    /// No OIS.
    #[arg(long)]
    pub no_ois: bool,
    /// No IBIS.
    #[arg(long)]
    pub no_ibis: bool,
    /// A zoom over the middle half of the clip: focal scale FROM:TO, e.g. 1:1.4.
    #[arg(long)]
    pub zoom: Option<String>,
    /// A planar target (repeatable): chessboard:COLSxROWS:SQUARE_MM[:DIST_M[:YAW[:PITCH]]] or dots:….
    #[arg(long)]
    pub target: Vec<String>,
    /// A flat grey environment (marks and targets only).
    #[arg(long)]
    pub no_texture: bool,
    /// Factor on the preset's translation (0: rotation only).
    #[arg(long, default_value_t = 1.0)]
    pub translation: f64,
    /// A fault planted in the telemetry (repeatable), e.g. gyro_offset_ms=4.
    #[arg(long, value_name = "NAME=VALUE")]
    pub fault: Vec<String>,
    /// Seed of the scene and the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Video encoder.
    #[arg(long, value_enum, default_value_t = EncoderArg::Auto)]
    pub encoder: EncoderArg,
    /// libx264 quality (lower is better).
    #[arg(long, default_value_t = 18, value_parser = clap::value_parser!(u8).range(0..=51))]
    pub crf: u8,
    /// The MP4 to write.
    #[arg(
        short,
        long,
        required_unless_present = "suite",
        conflicts_with = "suite"
    )]
    pub output: Option<PathBuf>,
    /// Also write the truth JSON here.
    #[arg(long, conflicts_with = "suite")]
    pub truth: Option<PathBuf>,
    /// Write the whole accuracy suite into this folder instead (the options above set its base clip).
    #[arg(long)]
    pub suite: Option<PathBuf>,
}

fn usage(message: String) -> Failure {
    Failure::Usage(anyhow!(message))
}

fn size(text: &str) -> Result<(u32, u32), Failure> {
    let bad = || usage(format!("--size {text:?}: use WIDTHxHEIGHT, e.g. 1280x720"));
    let (w, h) = text.split_once(['x', '×']).ok_or_else(bad)?;
    let (w, h) = (
        w.parse::<u32>().map_err(|_| bad())?,
        h.parse::<u32>().map_err(|_| bad())?,
    );
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) || w % 2 == 1 || h % 2 == 1 {
        return Err(usage(format!(
            "--size {text}: width and height must be even and from 16 to 8192 px"
        )));
    }
    Ok((w, h))
}

/// A readout direction by its schema name, or a usage error.
pub fn direction(text: &str) -> Result<ReadoutDirection, Failure> {
    ReadoutDirection::from_str_name(text).ok_or_else(|| {
        usage(format!(
            "--readout-direction {text:?}: use TopToBottom, BottomToTop, LeftToRight or RightToLeft"
        ))
    })
}

fn zoom(text: &str) -> Result<(f64, f64), Failure> {
    let bad = || {
        usage(format!(
            "--zoom {text:?}: use FROM:TO focal scales, e.g. 1:1.4"
        ))
    };
    let (a, b) = text.split_once(':').ok_or_else(bad)?;
    let (a, b) = (
        a.parse::<f64>().map_err(|_| bad())?,
        b.parse::<f64>().map_err(|_| bad())?,
    );
    if !(a > 0.0 && b > 0.0 && a.is_finite() && b.is_finite()) {
        return Err(bad());
    }
    Ok((a, b))
}

fn lens(args: &RenderArgs, width: u32, height: u32) -> Result<Option<Lens>, Failure> {
    if let Some(path) = &args.lens {
        return Ok(Some(super::lens::load(path, 1)?.lens));
    }
    let Some(model) = &args.model else {
        return Ok(None);
    };
    let model =
        Model::from_parts(model, &args.coefficients).map_err(|e| usage(format!("--model: {e}")))?;
    let f = args.focal_px.unwrap_or(f64::from(width) * 0.45);
    if !(f > 0.0 && f.is_finite()) {
        return Err(usage(format!("--focal-px must be positive, got {f}")));
    }
    Ok(Some(Lens::centred(model, f, width, height, None)))
}

/// The render configuration the arguments describe.
pub fn config(args: &RenderArgs) -> Result<RenderConfig, Failure> {
    let (width, height) = size(&args.size)?;
    if !(args.fps > 0.0 && args.fps <= 1000.0) {
        return Err(usage(format!(
            "--fps must be in (0, 1000], got {}",
            args.fps
        )));
    }
    if !(args.seconds > 0.0 && args.seconds <= 3600.0) {
        return Err(usage(format!(
            "--seconds must be in (0, 3600], got {}",
            args.seconds
        )));
    }
    let frames = (args.seconds * args.fps).round().max(1.0) as usize;
    let motion = MotionPreset::parse(&args.preset).map_err(|e| usage(e.to_string()))?;
    let faults = args
        .fault
        .iter()
        .map(|f| Fault::parse(f))
        .collect::<Result<Vec<_>, _>>()
        .and_then(Faults::new)
        .map_err(|e| usage(e.to_string()))?;
    let targets = args
        .target
        .iter()
        .map(|t| Target::parse(t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| usage(e.to_string()))?;
    let period_us = 1e6 / args.fps;
    let exposure_us = args.exposure.unwrap_or(1e6 / 240.0);
    if !(exposure_us >= 0.0 && exposure_us <= period_us) {
        return Err(usage(format!(
            "--exposure must be from 0 to the frame period ({period_us:.0} µs), got {exposure_us}"
        )));
    }
    if !(args.readout >= 0.0 && args.readout.is_finite()) {
        return Err(usage(format!(
            "--readout must not be negative, got {}",
            args.readout
        )));
    }
    if !(args.translation.is_finite() && args.translation >= 0.0) {
        return Err(usage(format!(
            "--translation must be a factor of 0 or more, got {}",
            args.translation
        )));
    }
    if !((0.0..=1.0).contains(&args.vignetting) && (0.0..=100.0).contains(&args.noise)) {
        return Err(usage(
            "--vignetting takes 0–1 and --noise 0–100 levels".into(),
        ));
    }
    let defaults = SynthConfig::default();
    let synth = SynthConfig {
        frames,
        fps: args.fps,
        width,
        height,
        readout_us: args.readout,
        readout_direction: direction(&args.readout_direction)?,
        exposure_us,
        seed: args.seed,
        motion,
        translation_scale: args.translation,
        lens: lens(args, width, height)?,
        zoom: args.zoom.as_deref().map(zoom).transpose()?,
        ois_per_frame: if args.no_ois {
            0
        } else {
            defaults.ois_per_frame
        },
        ibis_per_frame: if args.no_ibis {
            0
        } else {
            defaults.ibis_per_frame
        },
        faults,
        ..defaults
    };
    Ok(RenderConfig {
        synth,
        scene: SceneConfig {
            seed: args.seed.wrapping_add(6),
            texture: !args.no_texture,
            targets,
            ..SceneConfig::default()
        },
        exposure_samples: args.exposure_samples,
        noise_sigma: args.noise,
        vignetting: args.vignetting,
        ..RenderConfig::default()
    })
}

impl EncoderArg {
    /// The core's encoder choice.
    pub fn choice(self) -> EncoderChoice {
        match self {
            EncoderArg::Auto => EncoderChoice::Auto,
            EncoderArg::Ffmpeg => EncoderChoice::Ffmpeg,
            EncoderArg::Openh264 => EncoderChoice::OpenH264,
        }
    }
}

fn settings(args: &RenderArgs) -> VideoSettings {
    VideoSettings {
        encoder: args.encoder.choice(),
        crf: args.crf,
    }
}

/// Renders one clip or the suite.
pub fn run(args: &RenderArgs) -> Result<(), Failure> {
    let config = config(args)?;
    if let Some(dir) = &args.suite {
        return run_suite(dir, &config, settings(args));
    }
    let out: &Path = args
        .output
        .as_deref()
        .ok_or_else(|| usage("-o is required".into()))?;
    let lens: Vec<&Path> = args.lens.iter().map(|p| p.as_path()).collect();
    super::refuse_overwriting(out, &lens)?;
    if let Some(truth) = &args.truth {
        super::refuse_overwriting(truth, &lens)?;
        if truth == out {
            return Err(usage("--truth and -o name the same file".into()));
        }
    }
    let mut reporter = Reporter::with_unit("rendering", "frames");
    let report = write_clip(
        &config,
        out,
        args.truth.as_deref(),
        settings(args),
        &mut |done, total| {
            reporter.count(done, total);
        },
    )
    .map_err(|e| Failure::Usage(anyhow!(e)))?;
    drop(reporter);
    let faults: Vec<String> = config
        .synth
        .faults
        .list()
        .iter()
        .map(ToString::to_string)
        .collect();
    eprintln!(
        "wrote {}: {} frames of {}×{} at {} fps by {}, telemetry of the same truth{}; {} bytes{}",
        out.display(),
        report.frames,
        config.synth.width,
        config.synth.height,
        config.synth.fps,
        report.encoder,
        if faults.is_empty() {
            String::new()
        } else {
            format!(" with faults {}", faults.join(", "))
        },
        report.bytes,
        args.truth
            .as_ref()
            .map_or_else(String::new, |t| format!("; truth in {}", t.display())),
    );
    Ok(())
}

fn run_suite(dir: &Path, config: &RenderConfig, video: VideoSettings) -> Result<(), Failure> {
    let mut reporter = Reporter::with_unit("suite", "clips");
    let entries = write_suite(dir, config, video, &mut |done, total, _| {
        reporter.count(done, total);
    })
    .map_err(|e| Failure::Usage(anyhow!(e)))?;
    drop(reporter);
    eprintln!(
        "wrote {} clips, their truth files and manifest.json into {}",
        entries.len(),
        dir.display()
    );
    Ok(())
}
