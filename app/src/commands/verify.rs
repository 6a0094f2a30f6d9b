//! `gyrolens verify`: the telemetry checked against the pixels — the gyro's
//! time offset with its σ (over the clip and per window, with the drift) and
//! the IMU axis mapping ranked among all 48 with its margin.

use std::path::PathBuf;

use anyhow::anyhow;
use gyrolens_core::verify::findings::findings;
use gyrolens_core::verify::fit::{CONFIDENT_MARGIN, OffsetEstimate};
use gyrolens_core::verify::pipeline::{VerifyReport, VerifySettings, verify_clip};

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

/// The offset in words.
fn offset_words(o: &OffsetEstimate) -> String {
    if !o.observable {
        return format!(
            "not observable (σ {:.2} ms, rate changes {:.1}× the gyro's noise, next best offset {:.1} s² worse: the motion does not fix it)",
            o.sigma_ms, o.excitation.change, o.ambiguity_margin
        );
    }
    let (sign, word) = if o.offset_ms >= 0.0 {
        (1.0, "late")
    } else {
        (-1.0, "early")
    };
    format!(
        "gyro is {:.3} ± {:.3} ms {word}",
        sign * o.offset_ms,
        o.sigma_ms
    )
}

/// The report in words, a line each (what `verify` prints and the app shows).
pub fn describe(name: &str, r: &VerifyReport) -> Vec<String> {
    let mut out = Vec::new();
    out.push(format!(
        "verify {name}: frames {}–{}, {} matches in {} frame pairs",
        r.frames.0, r.frames.1, r.observations, r.pairs
    ));
    out.push(format!("stabilizers: {}", r.stabilizers));
    if r.fitted_mapping != r.declared || r.corrected_stabilizers {
        let mut how = Vec::new();
        if r.fitted_mapping != r.declared {
            how.push(format!(
                "IMU axes {} (the ranking's best)",
                r.fitted_mapping
            ));
        }
        if r.corrected_stabilizers {
            how.push("the OIS/IBIS records read with their fitted gains".to_owned());
        }
        out.push(format!("fits below use: {}", how.join(" and ")));
    }
    match &r.offset {
        Some(o) => out.push(format!(
            "time offset: {} (declared IMU axes {}; residual variance {:.2}, {} matches used)",
            offset_words(o),
            r.declared,
            o.residual_variance,
            o.used
        )),
        None => out.push(
            "time offset: nothing to fit (too few matches inside the gyro's span)".to_owned(),
        ),
    }
    match &r.readout {
        Some(ro) if ro.observable => out.push(format!(
            "readout time: {:.3} ± {:.3} ms (declared {:.3} ms{}), fitted with the offset ({:+.3} ms)",
            ro.readout_us * 1e-3,
            ro.sigma_us * 1e-3,
            ro.declared_us * 1e-3,
            if ro.differs() { ": it differs" } else { "" },
            ro.offset_ms
        )),
        Some(ro) => out.push(format!(
            "readout time: not observable (σ {:.2} ms: the motion does not fix it; declared {:.3} ms)",
            ro.sigma_us * 1e-3,
            ro.declared_us * 1e-3
        )),
        None => out.push("readout time: nothing to fit".to_owned()),
    }
    for (what, value) in r.readouts_too_long() {
        out.push(format!(
            "readout time: the {what} {:.3} ms is longer than the frame period ({:.3} ms): impossible",
            value * 1e-3,
            r.frame_period_us.unwrap_or(0.0) * 1e-3
        ));
    }
    if let Some(d) = &r.directions
        && let [best, second, ..] = d.scores.as_slice()
    {
        let declared = r.declared_direction;
        let name = |x: &gyrolens_core::verify::fit::DirectionScore| x.direction.as_str_name();
        let verdict = if !d.confident {
            format!(
                "not observable: the motion does not tell {} from {} (margin {:.1})",
                name(best),
                name(second),
                d.margin
            )
        } else if best.direction == declared {
            format!(
                "{} fits best, as declared; margin {:.0}",
                name(best),
                d.margin
            )
        } else {
            format!(
                "looks like {}, not {} as declared: margin {:.0}",
                name(best),
                declared.as_str_name(),
                d.margin
            )
        };
        out.push(format!("readout direction: {verdict}"));
    }
    match &r.drift {
        Some(d) => out.push(format!(
            "drift: {:+.3} ± {:.3} ms/min over {} windows",
            d.ms_per_min,
            d.sigma_ms_per_min,
            r.windows.iter().filter(|w| w.observable).count()
        )),
        None => out.push(
            "drift: not observable (fewer than two windows with an observable offset)".to_owned(),
        ),
    }
    describe_gains(r, &mut out);
    let scores = &r.ranking.scores;
    if let [best, second, ..] = scores.as_slice() {
        let verdict = if !r.ranking.confident {
            format!(
                "not observable: {} and {} fit about as well (margin {:.1}, {} needed)",
                best.mapping, second.mapping, r.ranking.margin, CONFIDENT_MARGIN
            )
        } else if best.mapping == r.declared {
            format!(
                "{} fits best, as declared; next {}, margin {:.0}",
                best.mapping, second.mapping, r.ranking.margin
            )
        } else {
            format!(
                "look like {}, not {} as declared: margin {:.0} over {}",
                best.mapping, r.declared, r.ranking.margin, second.mapping
            )
        };
        out.push(format!("IMU axes: {verdict}"));
    }
    if !r.windows.is_empty() {
        out.push("windows:".to_owned());
        out.push("  frames        middle s   offset ms    σ ms".to_owned());
        for w in &r.windows {
            out.push(format!(
                "  {:>5}–{:<5} {:>9.2} {:>11} {:>7.3}",
                w.first_frame,
                w.last_frame,
                w.middle_s,
                if w.observable {
                    format!("{:+.3}", w.offset_ms)
                } else {
                    "—".into()
                },
                w.sigma_ms
            ));
        }
    }
    out
}

/// The gyro scale, the stabilizer records and the lens-data lag in words.
fn describe_gains(r: &VerifyReport, out: &mut Vec<String>) {
    match &r.gyro_scale {
        Some(g) if g.observable => out.push(format!(
            "gyro scale: the true rotation is {:.4} ± {:.4} × the gyro's{}",
            g.scale,
            g.sigma,
            if g.differs() { ": it differs" } else { "" }
        )),
        Some(g) if g.confounded => out.push(
            "gyro scale: not observable (it trades against the OIS/IBIS gains corrected below)"
                .to_owned(),
        ),
        Some(g) => out.push(format!("gyro scale: not observable (σ {:.3})", g.sigma)),
        None => out.push("gyro scale: not observable".to_owned()),
    }
    for (gain, name) in [
        (r.stabilizer_gains.ois.as_ref(), "OIS"),
        (r.stabilizer_gains.ibis.as_ref(), "IBIS"),
    ] {
        let Some(g) = gain else { continue };
        let sign = if g.sign_reversed() {
            "its sign is reversed"
        } else if g.sign_known {
            "its sign is right"
        } else {
            "its sign is not observable"
        };
        out.push(format!(
            "{name}: the picture moves {:.3} ± {:.3} × the record ({sign}; shifts up to {:.2} px), lag {}",
            g.scale,
            g.scale_sigma,
            g.largest_shift_px,
            if g.lag_observable {
                format!("{:+.2} ± {:.2} ms", g.lag_ms, g.lag_sigma_ms)
            } else {
                "not observable".into()
            }
        ));
    }
    if let Some(lag) = &r.lens_lag {
        let verdict = match lag.scores.as_slice() {
            _ if !lag.observable => format!(
                "not observable (the recorded focal length changes by {:.2} %)",
                lag.focal_spread * 100.0
            ),
            [best, ..] if lag.confident => format!(
                "{:+} frame(s){}; margin {:.0}",
                best.frames,
                if best.frames == 0 {
                    ", as recorded"
                } else {
                    ""
                },
                lag.margin
            ),
            _ => format!("not observable (margin {:.1})", lag.margin),
        };
        out.push(format!("lens-data lag: {verdict}"));
    }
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
        "drift": r.drift,
        "windows": r.windows,
        "gyro_scale": r.gyro_scale,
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
    let mut video = super::ClipPictures::open(path, clip)?;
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
    let clip = super::open_clip(&args.clip)?;
    let frames = frame_range(&clip, args.from, args.to)?;
    let settings = VerifySettings {
        frames,
        grid: args.grid.map(|g| g as usize),
        ..VerifySettings::default()
    };
    let report = measure(&args.clip, &clip, settings)?;
    let name = args.clip.file_name().map_or_else(
        || args.clip.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    match args.format {
        VerifyFormat::Text => {
            for line in describe(&name, &report) {
                println!("{line}");
            }
        }
        VerifyFormat::Json => println!("{:#}", json(&report)),
    }
    Ok(())
}
