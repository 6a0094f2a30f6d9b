//! `gyrolens fix`: a corrected copy of a clip — the video's bytes as they
//! were, the telemetry restamped, its header set and its values scaled as the
//! flags say or as a `verify --format json` report measured — and a line for
//! every change.

use std::path::PathBuf;

use anyhow::{Context as _, anyhow};
use gyrolens_core::fix::apply::apply;
use gyrolens_core::fix::corrections::{ClockFix, Corrections, GainFix};
use gyrolens_core::fix::{FixError, write_fixed};
use gyrolens_core::source::FileSource;

use crate::Failure;

/// What `gyrolens fix` was asked.
#[derive(Debug, clap::Args)]
pub struct FixArgs {
    /// The clip to correct (never changed).
    pub clip: PathBuf,
    /// The corrected copy (never over an input).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Everything a `gyrolens verify --format json` report of this clip
    /// measured and found different; the flags below override it.
    #[arg(long, value_name = "REPORT.json")]
    pub from_verify: Option<PathBuf>,
    /// How late the gyro is against the frames, ms (its samples are stamped that much earlier).
    #[arg(long, value_name = "MS", allow_hyphen_values = true)]
    pub offset_ms: Option<f64>,
    /// How fast the gyro's clock runs against the frames', ppm (with --offset-ms: the offset at the first frame).
    #[arg(long, value_name = "PPM", allow_hyphen_values = true)]
    pub drift_ppm: Option<f64>,
    /// The header's IMU orientation (e.g. `yXZ`).
    #[arg(long, value_name = "AXES")]
    pub imu_orientation: Option<String>,
    /// The readout time, µs (the header's and every frame's end timestamp).
    #[arg(long, value_name = "US")]
    pub readout_us: Option<f64>,
    /// The readout direction: TopToBottom, BottomToTop, LeftToRight or RightToLeft.
    #[arg(long, value_name = "DIRECTION")]
    pub readout_direction: Option<String>,
    /// The factor on the gyro's rates.
    #[arg(long, value_name = "FACTOR", allow_hyphen_values = true)]
    pub gyro_scale: Option<f64>,
    /// The gyro's bias per raw axis, °/s, taken off every sample.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub gyro_bias: Option<String>,
    /// The factor on the OIS record.
    #[arg(long, value_name = "FACTOR", allow_hyphen_values = true)]
    pub ois_scale: Option<f64>,
    /// The OIS record's sign reversed (with --ois-scale: its factor negated).
    #[arg(long)]
    pub ois_sign: bool,
    /// How late the OIS record is, ms.
    #[arg(long, value_name = "MS", allow_hyphen_values = true)]
    pub ois_lag_ms: Option<f64>,
    /// The factor on the IBIS record.
    #[arg(long, value_name = "FACTOR", allow_hyphen_values = true)]
    pub ibis_scale: Option<f64>,
    /// The IBIS record's sign reversed.
    #[arg(long)]
    pub ibis_sign: bool,
    /// How late the IBIS record is, ms.
    #[arg(long, value_name = "MS", allow_hyphen_values = true)]
    pub ibis_lag_ms: Option<f64>,
    /// Frame n takes the lens data recorded for frame n + this.
    #[arg(long, value_name = "FRAMES", allow_hyphen_values = true)]
    pub lens_lag_frames: Option<i64>,
    /// A Gyroflow lens profile put on every frame (a folder: its best match).
    #[arg(long, value_name = "PROFILE.json")]
    pub lens: Option<PathBuf>,
}

/// "x,y,z" as three numbers.
fn three(text: &str) -> Result<[f64; 3], Failure> {
    let v: Vec<f64> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| Failure::Usage(anyhow!("--gyro-bias {text:?}: {e}")))?;
    <[f64; 3]>::try_from(v)
        .map_err(|_| Failure::Usage(anyhow!("--gyro-bias {text:?}: three numbers, x,y,z (°/s)")))
}

/// A stabilizer's correction from its flags (`None`: none given).
fn gain(scale: Option<f64>, sign: bool, lag_ms: Option<f64>) -> Option<GainFix> {
    (scale.is_some() || sign || lag_ms.is_some()).then(|| GainFix {
        scale: scale.unwrap_or(1.0) * if sign { -1.0 } else { 1.0 },
        lag_ms: lag_ms.unwrap_or(0.0),
    })
}

/// The corrections the flags give.
fn from_flags(args: &FixArgs) -> Result<Corrections, Failure> {
    let clock = (args.offset_ms.is_some() || args.drift_ppm.is_some())
        .then(|| ClockFix::linear(args.offset_ms.unwrap_or(0.0), args.drift_ppm.unwrap_or(0.0)));
    Ok(Corrections {
        clock,
        imu_orientation: args.imu_orientation.clone(),
        readout_us: args.readout_us,
        readout_direction: args.readout_direction.clone(),
        gyro_scale: args.gyro_scale,
        gyro_bias_dps: args.gyro_bias.as_deref().map(three).transpose()?,
        ois: gain(args.ois_scale, args.ois_sign, args.ois_lag_ms),
        ibis: gain(args.ibis_scale, args.ibis_sign, args.ibis_lag_ms),
        lens_lag_frames: args.lens_lag_frames,
    })
}

/// The corrections a verify report's JSON carries.
fn from_report(path: &std::path::Path) -> Result<Corrections, Failure> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read {}", path.display()))
        .map_err(Failure::Usage)?;
    let not_a_report = |why: String| {
        Failure::Usage(anyhow!(
            "{} is not a `gyrolens verify --format json` report: {why}",
            path.display()
        ))
    };
    let value: serde_json::Value =
        serde_json::from_slice(&bytes).map_err(|e| not_a_report(e.to_string()))?;
    let corrections = value
        .get("corrections")
        .ok_or_else(|| not_a_report("it has no \"corrections\"".into()))?;
    serde_path_to_error::deserialize(corrections)
        .map_err(|e| not_a_report(format!("corrections.{}: {}", e.path(), e.inner())))
}

/// Runs `gyrolens fix`.
pub fn run(args: &FixArgs) -> Result<(), Failure> {
    let mut clip = super::open_clip(&args.clip)?;
    let mut inputs = vec![args.clip.as_path()];
    let found = match &args.from_verify {
        Some(report) => {
            inputs.push(report);
            from_report(report)?
        }
        None => Corrections::default(),
    };
    let corrections = found.overridden_by(from_flags(args)?);
    if let Some(profile) = &args.lens {
        inputs.push(profile);
    }
    if corrections.is_empty() && args.lens.is_none() {
        return Err(Failure::Usage(anyhow!(
            "nothing to correct: {} (see `gyrolens fix --help`)",
            if args.from_verify.is_some() {
                "the report found nothing different"
            } else {
                "give a correction or --from-verify REPORT.json"
            }
        )));
    }
    let mut said = Vec::new();
    if let Some(profile) = &args.lens {
        said.extend(super::with_lens(&mut clip, profile)?);
    }
    said.extend(apply(&mut clip, &corrections).map_err(|e| Failure::Usage(e.into()))?);
    let source = FileSource::open(&args.clip)
        .with_context(|| format!("cannot read {}", args.clip.display()))?;
    let mut out = super::output(Some(&args.output), &inputs)?;
    let report = write_fixed(&source, &clip, &mut out).map_err(|e| match e {
        FixError::Write(gyrolens_core::container::WriteError::Io(_)) => Failure::Usage(e.into()),
        other => Failure::Unreadable(
            anyhow::Error::new(other).context(format!("cannot correct {}", args.clip.display())),
        ),
    })?;
    super::finish(out)?;
    for line in &said {
        println!("{line}");
    }
    eprintln!(
        "wrote {}: telemetry track {} with {} messages for {} video frames, the video's samples as they were; {} bytes in all",
        args.output.display(),
        report.track_id,
        report.samples,
        report.video_frames,
        report.output_bytes,
    );
    Ok(())
}
