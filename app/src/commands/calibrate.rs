//! `gyrolens calibrate`: a lens calibrated from a chessboard recorded in a
//! video or a folder of stills — the views chosen, each model fitted with its
//! uncertainty, the fit cross-validated, the profile written.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use gyrolens_core::calibrate::board::Board;
use gyrolens_core::calibrate::input::{InputError, Pictures};
use gyrolens_core::calibrate::kind::Kind;
use gyrolens_core::calibrate::session::{RollingShutter, SessionSettings, Stage, run_session};
use gyrolens_core::calibrate::words::{describe, describe_written_readout};
use gyrolens_core::profile::ProfileFacts;

use crate::Failure;
use crate::progress::Reporter;

/// Whether a video's rolling shutter is fitted (`--rolling-shutter`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RollingShutterArg {
    /// Unless the clip's telemetry header says its readout is 0.
    Auto,
    /// Always, for a video.
    On,
    /// Never: every line of a frame read at once.
    Off,
}

/// What `gyrolens calibrate` was asked.
#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// A video of the board, or a folder of PNG/JPEG stills.
    pub input: PathBuf,
    /// The board's inner corners, COLUMNSxROWS (as OpenCV counts them), e.g. 9x6.
    #[arg(long)]
    pub board: String,
    /// A square's side with its unit (mm, cm, m), e.g. 25mm.
    #[arg(long)]
    pub square: String,
    /// A model to fit (repeatable; the first is written): fisheye, standard,
    /// generic[:TERMS] or Gyroflow's ids.
    #[arg(long, default_value = "fisheye")]
    pub model: Vec<String>,
    /// The most views fitted.
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(3..=500))]
    pub max_views: u64,
    /// The most video frames searched for the board: the frames are cut
    /// into this many runs and the sharpest of each is searched.
    #[arg(long, default_value_t = 120, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub searched: u64,
    /// Whether a video's rolling shutter is fitted with the lens (each
    /// corner projected at its row's instant, the board's pose a smooth
    /// function of time, the readout measured and written into the
    /// profile). Stills are never timed.
    #[arg(long, value_enum, default_value_t = RollingShutterArg::Auto)]
    pub rolling_shutter: RollingShutterArg,
    /// Camera brand written into the profile.
    #[arg(long, default_value = "")]
    pub camera_brand: String,
    /// Camera model written into the profile.
    #[arg(long, default_value = "")]
    pub camera_model: String,
    /// Lens model written into the profile.
    #[arg(long, default_value = "")]
    pub lens_model: String,
    /// Where to write the Gyroflow lens profile.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Where to write the whole report as JSON (views, corners, residuals, maps).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// The largest picture decoded, in megapixels (a picture whose header
    /// claims more is refused before it is decoded).
    #[arg(long, value_name = "MEGAPIXELS", default_value = "100", value_parser = super::parse_pixel_limit)]
    pub max_pixels: gyrolens_core::images::limits::PixelLimit,
}

/// Runs `gyrolens calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<(), Failure> {
    let board = Board::parse(&args.board, &args.square).map_err(|e| Failure::Usage(e.into()))?;
    let kinds = args
        .model
        .iter()
        .map(|m| Kind::parse(m))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| Failure::Usage(e.into()))?;
    let mut pictures = Pictures::open(&args.input).map_err(|e| match e {
        InputError::Io { .. } | InputError::NoStills(_) => Failure::Usage(e.into()),
        other => Failure::Unreadable(other.into()),
    })?;
    // Every still is an input, not only the folder that holds them.
    let files = pictures.files();
    let inputs: Vec<&Path> = std::iter::once(args.input.as_path())
        .chain(files.iter().map(PathBuf::as_path))
        .collect();
    for out in [&args.output, &args.report].into_iter().flatten() {
        super::refuse_overwriting(out, &inputs)?;
    }
    if let (Some(profile), Some(report)) = (&args.output, &args.report)
        && super::same_target(profile, report)
    {
        return Err(Failure::Usage(anyhow!(
            "-o and --report both name {}: give them different files",
            profile.display()
        )));
    }
    let mut settings = SessionSettings::new(board, kinds);
    settings.max_views = args.max_views as usize;
    settings.max_searched = args.searched as usize;
    settings.pixel_limit = args.max_pixels;
    settings.rolling_shutter = match args.rolling_shutter {
        RollingShutterArg::Auto => RollingShutter::Auto,
        RollingShutterArg::On => RollingShutter::On,
        RollingShutterArg::Off => RollingShutter::Off,
    };
    let mut reading = Reporter::with_unit("reading", "pictures");
    let mut fitting = Reporter::with_unit("fitting", "steps");
    let report = run_session(
        &mut pictures,
        &settings,
        &mut |stage, done, total| match stage {
            Stage::Reading => reading.count(done + 1, total),
            Stage::Fitting => fitting.count(done, total),
        },
    )
    .map_err(|e| Failure::Unreadable(e.into()))?;
    drop((reading, fitting));
    let name = args.input.file_name().map_or_else(
        || args.input.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    for line in describe(&name, &report) {
        println!("{line}");
    }
    if let Some(path) = &args.report {
        let json = serde_json::to_string_pretty(&report).map_err(|e| Failure::Usage(e.into()))?;
        super::write_file(path, json.as_bytes(), &inputs)?;
        println!("report written to {}", path.display());
    }
    let facts = ProfileFacts {
        camera_brand: args.camera_brand.clone(),
        camera_model: args.camera_model.clone(),
        lens_model: args.lens_model.clone(),
        note: format!(
            "calibrated by gyrolens from {} views of a {}x{} chessboard in {name}",
            report.views.len(),
            report.board.inner[0],
            report.board.inner[1]
        ),
        ..ProfileFacts::default()
    };
    let Some(profile) = report.profile(&facts) else {
        let why = report
            .fits
            .first()
            .and_then(|f| f.result.as_ref().err())
            .cloned()
            .unwrap_or_default();
        return Err(Failure::Unreadable(anyhow!("no lens was fitted: {why}")));
    };
    if let Some(path) = &args.output {
        let json = profile.to_json().map_err(|e| Failure::Usage(e.into()))?;
        super::write_file(path, json.as_bytes(), &inputs)?;
        let readout = describe_written_readout(&report, &profile);
        println!(
            "profile written to {} ({}, asymmetrical: {}{readout})",
            path.display(),
            settings.kinds[0].name(),
            profile.asymmetrical.unwrap_or(false)
        );
    }
    Ok(())
}
