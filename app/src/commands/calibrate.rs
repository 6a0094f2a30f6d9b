//! `gyrolens calibrate`: a lens calibrated from a chessboard recorded in a
//! video or a folder of stills — the views chosen, each model fitted with its
//! uncertainty, the fit cross-validated, the profile written.

use std::path::PathBuf;

use anyhow::anyhow;
use gyrolens_core::calibrate::board::Board;
use gyrolens_core::calibrate::fit::Kind;
use gyrolens_core::calibrate::input::{InputError, Pictures};
use gyrolens_core::calibrate::session::{
    FittedModel, ModelFit, Outcome, SessionReport, SessionSettings, Stage, run_session,
};
use gyrolens_core::profile::ProfileFacts;

use crate::Failure;
use crate::progress::Reporter;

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
    let inputs = [args.input.as_path()];
    for out in [&args.output, &args.report].into_iter().flatten() {
        super::refuse_overwriting(out, &inputs)?;
    }
    let mut pictures = Pictures::open(&args.input).map_err(|e| match e {
        InputError::Io { .. } | InputError::NoStills(_) => Failure::Usage(e.into()),
        other => Failure::Unreadable(other.into()),
    })?;
    let mut settings = SessionSettings::new(board, kinds);
    settings.max_views = args.max_views as usize;
    settings.max_searched = args.searched as usize;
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
        println!(
            "profile written to {} ({}, asymmetrical: {})",
            path.display(),
            settings.kinds[0].name(),
            profile.asymmetrical.unwrap_or(false)
        );
    }
    Ok(())
}

/// "a ± b" with b's precision.
fn plus_minus(value: f64, sigma: f64) -> String {
    let digits = if sigma > 0.0 && sigma.is_finite() {
        (1.0 - sigma.log10().floor()).clamp(0.0, 8.0) as usize
    } else {
        6
    };
    format!("{value:.digits$} ± {sigma:.digits$}")
}

/// The report in lines for people.
pub fn describe(name: &str, report: &SessionReport) -> Vec<String> {
    let mut lines = Vec::new();
    let [w, h] = report.size;
    let rate = report
        .fps
        .map_or(String::new(), |f| format!(" at {f:.3} fps"));
    lines.push(format!(
        "calibrate {name}: {} pictures {w}×{h}{rate}; board {}x{} inner corners, squares {:.1} mm",
        report.pictures,
        report.board.inner[0],
        report.board.inner[1],
        report.board.square_m * 1000.0
    ));
    let mut why: std::collections::BTreeMap<String, usize> = Default::default();
    let mut found = 0;
    for s in &report.searched {
        match &s.outcome {
            Outcome::Found { .. } => found += 1,
            Outcome::Rejected(r) => *why.entry(r.kind().to_owned()).or_default() += 1,
            Outcome::Unreadable(_) => *why.entry("unreadable".into()).or_default() += 1,
        }
    }
    let turned: Vec<String> = why.iter().map(|(k, n)| format!("{n} {k}")).collect();
    lines.push(format!(
        "views: {} pictures searched, {found} with a usable board{}; {} chosen by coverage and tilt",
        report.searched.len(),
        if turned.is_empty() {
            String::new()
        } else {
            format!(" (turned down: {})", turned.join(", "))
        },
        report.views.len()
    ));
    let corners: usize = report.views.iter().map(|v| v.corners.len()).sum();
    lines.push(format!(
        "coverage: {corners} corners over {:.0} % of the frame ({}×{} cells)",
        100.0 * report.coverage.fraction_positive(),
        report.coverage.grid.columns,
        report.coverage.grid.rows
    ));
    for (k, fit) in report.fits.iter().enumerate() {
        lines.extend(describe_fit(fit, k == 0, report));
    }
    lines.push(match &report.cross_validation {
        Ok(cv) => format!(
            "cross-validation ({} + {} views fitted apart): the halves differ by a median {:.3} px, at most {:.3} px where corners were seen; {:.2}× what their σ allow{}",
            cv.halves[0].len(),
            cv.halves[1].len(),
            cv.median_seen_px.unwrap_or(f64::NAN),
            cv.max_seen_px.unwrap_or(f64::NAN),
            cv.ratio_seen.unwrap_or(f64::NAN),
            if cv.ratio_seen.is_some_and(|r| r > 3.0) {
                " — more than chance: the model or the corners are off"
            } else {
                ""
            }
        ),
        Err(why) => format!("cross-validation: {why}"),
    });
    lines
}

/// One model's lines.
fn describe_fit(fit: &ModelFit, first: bool, report: &SessionReport) -> Vec<String> {
    let name = fit.kind.name();
    let f: &FittedModel = match &fit.result {
        Ok(f) => f,
        Err(e) => return vec![format!("{name}: no fit: {e}")],
    };
    let c = &f.calibration;
    let used: usize = c.views.iter().map(|v| v.corners).sum();
    let mut lines = vec![format!(
        "{name}: rms {:.4} px, worst {:.4} px over {used} corners, {} outliers (> 5σ) listed in the report; residual variance {:.2} (1 when the corners' σ are honest)",
        c.rms_px, c.worst_px, c.outliers, c.residual_variance
    )];
    if c.residual_variance > 4.0 {
        lines.push(format!(
            "  the corners scatter {:.1}× more than their σ (compression, the corner model's own bias, a lens model too simple): the σ below are the noise's alone; the cross-validation shows what else moves the lens",
            c.residual_variance.sqrt()
        ));
    }
    let sigma = |k: usize| c.covariance[(k, k)].max(0.0).sqrt();
    let names = ["fx", "fy", "cx", "cy"];
    let intrinsics: Vec<String> = (0..4)
        .map(|k| format!("{} {}", names[k], plus_minus(f.intrinsics[k], sigma(k))))
        .collect();
    lines.push(format!("  {} px", intrinsics.join(", ")));
    let fixed = usize::from(matches!(fit.kind, Kind::Generic { .. }));
    let coefficients: Vec<String> = fit
        .kind
        .coefficient_names()
        .iter()
        .zip(&f.coefficients)
        .enumerate()
        .map(|(k, (n, v))| {
            if k < fixed {
                format!("{n} {v} (fixed)")
            } else {
                format!("{n} {}", plus_minus(*v, sigma(4 + k - fixed)))
            }
        })
        .collect();
    lines.push(format!("  {}", coefficients.join(", ")));
    let frame_worst = f
        .uncertainty
        .values
        .iter()
        .flatten()
        .fold(0.0f64, |a, &b| a.max(b));
    lines.push(format!(
        "  projection 1σ: at most {:.4} px where corners were seen, up to {:.2} px elsewhere in the frame",
        f.uncertainty_seen_px.unwrap_or(f64::NAN),
        frame_worst
    ));
    if first {
        if let Some(worst) = c
            .views
            .iter()
            .enumerate()
            .filter(|v| v.1.corners > 0)
            .max_by(|a, b| a.1.rms_px.total_cmp(&b.1.rms_px))
        {
            let picture = report.view_pictures.get(worst.0).copied().unwrap_or(0);
            let label = report
                .searched
                .iter()
                .find(|s| s.index == picture)
                .map_or(String::new(), |s| s.label.clone());
            lines.push(format!(
                "  worst view: {label}, rms {:.4} px over {} corners",
                worst.1.rms_px, worst.1.corners
            ));
        }
    } else if let Some(d) = f.against_first_seen_px {
        lines.push(format!(
            "  differs from {} by at most {d:.4} px where corners were seen",
            report.fits[0].kind.name()
        ));
    }
    lines
}
