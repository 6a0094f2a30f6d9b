//! `gyrolens verify`: the telemetry checked against the pixels — the gyro's
//! time offset with its σ (over the clip and per window, with the drift) and
//! the IMU axis mapping ranked among all 48 with its margin.

use std::path::PathBuf;

use anyhow::{Context as _, anyhow};
use gyrolens_core::fix::corrections::Corrections;
use gyrolens_core::verify::findings::findings;
use gyrolens_core::verify::offset::OffsetEstimate;
use gyrolens_core::verify::pipeline::{
    VerifyReport, VerifySettings, default_sampled_windows, verify_clip,
};
use gyrolens_core::verify::sync_points::{sync_points_csv, sync_points_json};
use gyrolens_core::verify::words::describe;

use crate::Failure;
use crate::progress::Reporter;

/// How the report is printed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum VerifyFormat {
    /// For people.
    Text,
    /// For tools.
    Json,
}

/// What `gyrolens verify` was asked.
#[derive(Debug, clap::Args)]
pub struct VerifyArgs {
    /// The clip (video with Gyroflow telemetry).
    pub clip: PathBuf,
    /// Start, s since the first frame.
    #[arg(long)]
    pub from: Option<f64>,
    /// End, s since the first frame.
    #[arg(long)]
    pub to: Option<f64>,
    /// Template grid spacing, px (default: about 300 templates a frame).
    #[arg(long, value_parser = clap::value_parser!(u64).range(8..=1024))]
    pub grid: Option<u64>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = VerifyFormat::Text)]
    pub format: VerifyFormat,
    /// A Gyroflow lens profile to read the clip through instead of its own
    /// lens data (cameras that record none need one), or a folder of
    /// profiles whose best match for the clip is taken (`gyrolens lens match`).
    #[arg(long, value_name = "PROFILE.json")]
    pub lens: Option<PathBuf>,
    /// The time offsets searched, ± ms (a camera whose clocks are not synced
    /// by design may be off by more than the default).
    #[arg(long, value_name = "MS", default_value_t = 50.0, value_parser = range_ms)]
    pub range: f64,
    /// Write the per-window offsets with their σ and the clock model (CSV
    /// when the name ends in .csv, else JSON): sync points for Gyroflow or
    /// a pipeline of one's own.
    #[arg(long, value_name = "OUT.json|csv")]
    pub sync_points: Option<PathBuf>,
    /// Match only N windows of 45 frames spread over the range, each where
    /// the gyro's rate changes most, and decode nothing else (0: every
    /// frame; default: every frame up to 3,600 pairs, 32 windows beyond).
    #[arg(long, value_name = "N")]
    pub windows: Option<usize>,
    /// Decode frames wider than this at this width (through ffmpeg; 0: as
    /// coded; default: 1280 when the range is sampled in windows, else as coded).
    #[arg(long, value_name = "PX")]
    pub decode_width: Option<u32>,
}

/// The width a sampled (long) range's frames are decoded at, at most: a 4K
/// frame crosses ffmpeg's pipe at a ninth of its size and is matched at a
/// ninth of the work, and each pixel still subtends 1/1280 of the field of
/// view (on a 10-minute clip matched at 1280×720 the windows' offsets have a
/// σ of about 0.01 ms, a hundredth of the 1 ms tolerance).
const SAMPLED_DECODE_WIDTH: u32 = 1280;

/// A search range: 1 to 2,000 ms.
fn range_ms(text: &str) -> Result<f64, String> {
    let v: f64 = text.parse().map_err(|e| format!("{e}"))?;
    if (1.0..=2000.0).contains(&v) {
        Ok(v)
    } else {
        Err("the range must be 1 to 2000 ms".into())
    }
}

/// The frame range of `[from, to]` s since the first frame.
fn frame_range(
    clip: &gyrolens_core::clip::Clip,
    from: Option<f64>,
    to: Option<f64>,
) -> Result<std::ops::Range<usize>, Failure> {
    for (name, v) in [("--from", from), ("--to", to)] {
        if v.is_some_and(|s| !s.is_finite() || s < 0.0) {
            return Err(Failure::Usage(anyhow!("{name} must be a time ≥ 0 s")));
        }
    }
    let starts: Vec<f64> = (0..clip.frames.len())
        .map(|n| clip.frame(n).map_or(f64::NAN, |f| f.start_timestamp_us))
        .collect();
    let origin = starts.first().copied().unwrap_or(0.0);
    let since = |n: usize| (starts[n] - origin) * 1e-6;
    let first = from.map_or(0, |s| {
        (0..starts.len())
            .find(|&n| since(n) >= s)
            .unwrap_or(starts.len())
    });
    let end = to.map_or(starts.len(), |s| {
        (0..starts.len())
            .rfind(|&n| since(n) <= s)
            .map_or(0, |n| n + 1)
    });
    if end < first + 2 {
        return Err(Failure::Usage(anyhow!(
            "the range holds fewer than two frames (the clip has {} frames over {:.3} s)",
            starts.len(),
            starts.len().checked_sub(1).map_or(0.0, since)
        )));
    }
    Ok(first..end)
}

fn json(r: &VerifyReport) -> serde_json::Value {
    let offset = |o: &OffsetEstimate| {
        serde_json::json!({
            "offset_ms": o.offset_ms,
            "sigma_ms": o.sigma_ms,
            "observable": o.observable,
            "excitation": o.excitation,
            "ambiguity_margin": o.ambiguity_margin,
            "residual_variance": o.residual_variance,
            "used": o.used,
            "curve_ms_cost": o.curve,
        })
    };
    serde_json::json!({
        "frames": [r.frames.0, r.frames.1],
        "pairs": r.pairs,
        "observations": r.observations,
        "declared_imu_orientation": r.declared.to_string(),
        "fitted_imu_orientation": r.fitted_mapping.to_string(),
        "corrected_stabilizers": r.corrected_stabilizers,
        "stabilizers": r.stabilizers,
        "offset": r.offset.as_ref().map(offset),
        "readout": r.readout.as_ref().map(|ro| serde_json::json!({
            "readout_us": ro.readout_us,
            "sigma_us": ro.sigma_us,
            "declared_us": ro.declared_us,
            "offset_ms": ro.offset_ms,
            "observable": ro.observable,
        })),
        "readout_direction": r.directions.as_ref().map(|d| serde_json::json!({
            "declared": r.declared_direction.as_str_name(),
            "best": d.scores.first().map(|s| s.direction.as_str_name()),
            "margin": d.margin,
            "confident": d.confident,
        })),
        "frame_period_us": r.frame_period_us,
        "clock": r.clock,
        "restamped_by": r.restamped_by,
        "corrections": Corrections::from_report(r),
        "windows": r.windows,
        "gyro_scale": r.gyro_scale,
        "picture_follows_gyro": r.picture_follows_gyro,
        "focal_scale": r.focal_scale,
        "bias_removed_dps": r.bias_removed_dps,
        "sensor_bias": r.sensor_bias,
        "gyro_bias": r.gyro_bias,
        "ois": r.stabilizer_gains.ois,
        "ibis": r.stabilizer_gains.ibis,
        "lens_lag": r.lens_lag,
        "findings": findings(r),
        "imu_orientation": {
            "best": r.ranking.scores.first().map(|s| s.mapping.to_string()),
            "margin": r.ranking.margin,
            "confident": r.ranking.confident,
            "ranked": r.ranking.scores.iter().map(|s| serde_json::json!({
                "imu_orientation": s.mapping.to_string(),
                "cost": s.offset.cost,
                "offset_ms": s.offset.offset_ms,
            })).collect::<Vec<_>>(),
        },
    })
}

/// Verifies `clip`, read from `path`, with a progress bar on standard error.
pub fn measure(
    path: &std::path::Path,
    clip: &gyrolens_core::clip::Clip,
    settings: VerifySettings,
) -> Result<VerifyReport, Failure> {
    measure_at(path, clip, settings, None)
}

/// [`measure`] with frames wider than `max_width` decoded at that width.
pub fn measure_at(
    path: &std::path::Path,
    clip: &gyrolens_core::clip::Clip,
    settings: VerifySettings,
    max_width: Option<u32>,
) -> Result<VerifyReport, Failure> {
    let mut video = super::ClipPictures::open(path, clip)?;
    video.limit_width(max_width);
    let mut reporter = Reporter::with_unit("matching", "frame pairs");
    verify_clip(
        clip,
        &mut |n| video.gray(clip, clip.video_frame(n).unwrap_or(n)),
        &settings,
        &mut |done, total| reporter.count(done, total),
    )
    .map_err(|e| Failure::Unreadable(anyhow!("{}: {e}", path.display())))
}

/// Runs `gyrolens verify`.
pub fn run(args: &VerifyArgs) -> Result<(), Failure> {
    let mut clip = super::open_clip(&args.clip)?;
    if let Some(profile) = &args.lens {
        for change in super::with_lens(&mut clip, profile)? {
            eprintln!("{change}");
        }
    }
    let frames = frame_range(&clip, args.from, args.to)?;
    let sampled_windows = match args.windows {
        Some(0) => None,
        Some(n) => Some(n),
        None => default_sampled_windows(frames.len() - 1),
    };
    if let (None, Some(n)) = (args.windows, sampled_windows) {
        eprintln!(
            "a long range ({} frames): {n} windows sampled where the motion fixes the offset (--windows N to choose, --windows 0 for every frame)",
            frames.len()
        );
    }
    let settings = VerifySettings {
        frames,
        sampled_windows,
        grid: args.grid.map(|g| g as usize),
        range_ms: args.range,
        ..VerifySettings::default()
    };
    let max_width = match args.decode_width {
        Some(0) => None,
        Some(w) => Some(w.max(64)),
        None => settings.sampled_windows.map(|_| SAMPLED_DECODE_WIDTH),
    };
    let report = measure_at(&args.clip, &clip, settings, max_width)?;
    if let Some(path) = &args.sync_points {
        let csv = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        let text = if csv {
            sync_points_csv(&report)
        } else {
            format!("{:#}\n", sync_points_json(&report))
        };
        let mut out = super::output(Some(path), &[args.clip.as_path()])?;
        std::io::Write::write_all(&mut out, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
        super::finish(out)?;
        eprintln!(
            "wrote {}: {} sync points",
            path.display(),
            report.windows.len()
        );
    }
    let name = args.clip.file_name().map_or_else(
        || args.clip.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let better = match (&args.lens, &report.focal_scale) {
        (Some(dir), Some(f)) if dir.is_dir() && f.differs() => {
            super::lens::nearer_focal(&clip, dir, f.scale)?
        }
        _ => None,
    };
    match args.format {
        VerifyFormat::Text => {
            for line in describe(&name, &report) {
                println!("{line}");
            }
            if let Some(line) = &better {
                println!("{line}");
            }
        }
        VerifyFormat::Json => println!("{:#}", json(&report)),
    }
    Ok(())
}
