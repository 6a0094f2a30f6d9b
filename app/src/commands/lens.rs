//! `gyrolens lens …` and `gyrolens undistort`: lens models, refits, profiles,
//! projection differences and CPU undistortion.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use gyrolens_core::lens::check::references_text;
use gyrolens_core::lens::diff::{Frames, grid_for, projection_diff, size_matching};
use gyrolens_core::lens::export::{ExportPlan, ExportRequest, ExportWarning};
use gyrolens_core::lens::gyroflow::{Reading, poly3_radial_limit_fails};
use gyrolens_core::lens::refit::{DEFAULT_TOLERANCE_PX, FitError, FitResult, Target, Terms, refit};
use gyrolens_core::lens::source::{
    LensSourceError, LoadedLens, ProfileFileError, lens_from_clip, read_profile_file,
};
use gyrolens_core::lens::summary::{LensSummary, summarize};
use gyrolens_core::lens::undistort::undistort;

use super::{finish, open_clip, output, written};
use crate::Failure;

/// Loads a lens from a profile (`.json`, as Gyroflow applies it) or from a
/// clip's lens data at `frame`.
pub fn load(path: &Path, frame: usize) -> Result<LoadedLens, Failure> {
    load_read(path, frame, Reading::Gyroflow)
}

/// [`load`], with a profile read as `reading` says.
pub fn load_read(path: &Path, frame: usize, reading: Reading) -> Result<LoadedLens, Failure> {
    let is_profile = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    if is_profile {
        read_profile_file(path, &path.display().to_string(), reading).map_err(|e| match e {
            ProfileFileError::Io { .. } => Failure::Usage(anyhow::anyhow!("{e}")),
            ProfileFileError::NotAProfile { .. } => Failure::Unreadable(anyhow::anyhow!("{e}")),
        })
    } else {
        let clip = open_clip(path)?;
        lens_from_clip(&clip, frame).map_err(|e| {
            let error = anyhow::anyhow!("{}: {e}", path.display());
            // Asking for a frame the clip lacks is a usage error; bad lens data is not.
            match e {
                LensSourceError::NoFrame { .. } => Failure::Usage(error),
                _ => Failure::Unreadable(error),
            }
        })
    }
}

/// The fit target from the command line.
pub fn target(model: &str, terms: Option<&str>, tolerance: Option<f64>) -> Result<Target, Failure> {
    let terms = match terms.unwrap_or("auto") {
        "auto" => Terms::Auto {
            tolerance_px: tolerance.unwrap_or(DEFAULT_TOLERANCE_PX),
        },
        n => Terms::Fixed(n.parse().map_err(|_| {
            Failure::Usage(anyhow::anyhow!("--terms takes a number or auto, got {n:?}"))
        })?),
    };
    Target::parse(model, terms).ok_or_else(|| {
        Failure::Usage(anyhow::anyhow!(
            "unknown target model {model:?} (generic, fisheye, poly3, poly5, ptlens)"
        ))
    })
}

fn fmt_opt(v: Option<f64>, unit: &str) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{v:.2}{unit}"))
}

fn render_summary(origin: &str, s: &LensSummary) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "{origin}");
    let _ = writeln!(o, "Model        {} {:?}", s.model, s.coefficients);
    let _ = writeln!(
        o,
        "Intrinsics   fx {:.3} fy {:.3} cx {:.3} cy {:.3} px at {}×{}",
        s.fx, s.fy, s.cx, s.cy, s.width, s.height
    );
    let _ = writeln!(o, "Focal length {}", fmt_opt(s.focal_length_mm, " mm"));
    let f = &s.field_of_view;
    let _ = writeln!(
        o,
        "Field of view {} horizontal, {} vertical, {} diagonal; farthest corner {:.2}° off axis",
        fmt_opt(f.horizontal_deg, "°"),
        fmt_opt(f.vertical_deg, "°"),
        fmt_opt(f.diagonal_deg, "°"),
        f.corner_half_angle_deg
    );
    let _ = writeln!(o, "Radial limit {:.2}°", s.radial_limit_deg);
    let _ = writeln!(
        o,
        "Closest to   {} (distance at the farthest corner)",
        references_text(&s.references)
    );
    if let Some(n) = &s.normalization {
        let _ = writeln!(o, "Normalization (GenericPolynomial):");
        let _ = writeln!(
            o,
            "  focal_length_mm set: {}",
            if n.focal_length_mm_present {
                "yes"
            } else {
                "NO (required)"
            }
        );
        let _ = writeln!(
            o,
            "  c₀ = {} {}",
            n.c0,
            if n.c0_in_range {
                "(within [0.8, 1.2])"
            } else {
                "(OUTSIDE [0.8, 1.2])"
            }
        );
        let _ = writeln!(o, "  trailing zeros: {}", n.trailing_zeros);
        let m = &n.monotonicity;
        let _ = writeln!(
            o,
            "  monotonic over the frame: {} (reaches r = {:.4} by θ = {:.2}°, corner at r = {:.4})",
            if m.monotonic { "yes" } else { "NO" },
            m.reach,
            m.radial_limit.to_degrees(),
            m.corner_radius
        );
        if let Some(fc) = &n.focal_consistency {
            let _ = writeln!(
                o,
                "  fx vs focal_length_mm: {:.2} px vs {:.2} px ({:+.2} %)",
                fc.fx_px,
                fc.expected_px,
                fc.relative_error * 100.0
            );
        }
        if let (Some(c), Some((fx, fy, mm))) = (&n.proposed_coefficients, n.proposed_focal) {
            let _ = writeln!(
                o,
                "  proposed normalized lens: {c:?}, fx {fx:.3} fy {fy:.3} px, {}",
                fmt_opt(mm, " mm")
            );
        }
    }
    o
}

fn render_fit(origin: &str, f: &FitResult) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "{origin} → {} over 0–{:.2}°", f.model, f.max_angle_deg);
    let _ = writeln!(o, "Coefficients {:?}", f.coefficients);
    let _ = writeln!(
        o,
        "Intrinsics   fx {:.4} fy {:.4} cx {:.3} cy {:.3} px; focal length {}",
        f.fx,
        f.fy,
        f.cx,
        f.cy,
        fmt_opt(f.focal_length_mm, " mm")
    );
    let _ = writeln!(
        o,
        "Residual     worst {:.5} px, RMS {:.5} px; monotonic over the range: {}",
        f.worst_px,
        f.rms_px,
        if f.monotonic { "yes" } else { "NO" }
    );
    if let Some(tried) = f.terms_tried_list() {
        let _ = writeln!(
            o,
            "Terms tried  {tried} (worst px){}",
            if f.met_tolerance {
                ""
            } else {
                " — tolerance NOT met"
            }
        );
    }
    if let Some(nr) = &f.non_radial {
        let _ = writeln!(
            o,
            "Not radial   worst {:.4} px, RMS {:.4} px of tangential/prism/tilt distortion a radial model cannot express",
            nr.worst_px, nr.rms_px
        );
    }
    let _ = writeln!(o, "Residual curve (image radius px → error px):");
    for p in f.residual_curve.iter().step_by(10) {
        let _ = writeln!(o, "  {:8.1} px  {:+.5}", p.radius_px, p.error_px);
    }
    o
}

fn print(text: &str) -> Result<(), Failure> {
    let mut out = output(None, &[])?;
    written(out.write_all(text.as_bytes()))?;
    finish(out)
}

/// `lens show`: the lens, how a profile was read, and what Gyroflow would do wrong with it.
pub fn show(file: &Path, frame: usize, as_written: bool, json: bool) -> Result<(), Failure> {
    let reading = if as_written {
        Reading::AsWritten
    } else {
        Reading::Gyroflow
    };
    let loaded = load_read(file, frame, reading)?;
    let s = summarize(&loaded.lens, loaded.sensor);
    let warnings: Vec<String> = loaded
        .profile
        .iter()
        .filter(|p| poly3_radial_limit_fails(p))
        .map(|_| "Gyroflow 1.6 computes this poly3's radial limit wrongly (k1 < 0) and renders the whole frame as background".to_owned())
        .collect();
    print(&if json {
        let mut value = serde_json::to_value(&s)?;
        if let Some(object) = value.as_object_mut() {
            object.insert("reading".into(), serde_json::json!(loaded.reading));
            object.insert("gyroflow_warnings".into(), serde_json::json!(warnings));
        }
        serde_json::to_string_pretty(&value)? + "\n"
    } else {
        let mut text = render_summary(&loaded.origin, &s);
        for line in &loaded.reading {
            let _ = writeln!(text, "Reading      {line}");
        }
        for warning in &warnings {
            let _ = writeln!(text, "Warning      {warning}");
        }
        text
    })
}

/// The fit options of `lens fit` and `lens export`.
pub struct FitArgs<'a> {
    /// Target model.
    pub to: &'a str,
    /// Term count or auto.
    pub terms: Option<&'a str>,
    /// Tolerance, px.
    pub tolerance: Option<f64>,
    /// Maximum angle, degrees.
    pub max_angle: Option<f64>,
}

fn run_fit(loaded: &LoadedLens, args: &FitArgs<'_>) -> Result<FitResult, Failure> {
    let target = target(args.to, args.terms, args.tolerance)?;
    refit(&loaded.lens, target, args.max_angle.map(f64::to_radians)).map_err(|e| match e {
        // What the command line asked for is out of range.
        FitError::Terms(_) | FitError::RangeBeyondTarget { .. } => Failure::Usage(e.into()),
        _ => Failure::Unreadable(e.into()),
    })
}

/// `lens fit`.
pub fn fit(file: &Path, frame: usize, args: &FitArgs<'_>, json: bool) -> Result<(), Failure> {
    let loaded = load(file, frame)?;
    let f = run_fit(&loaded, args)?;
    print(&if json {
        serde_json::to_string_pretty(&f)? + "\n"
    } else {
        render_fit(&loaded.origin, &f)
    })
}

/// What `lens export` may change or allow beyond the lens.
#[derive(Debug, Clone, Copy, Default)]
pub struct ExportOptions {
    /// The focal length to write, mm.
    pub focal_length_mm: Option<f64>,
    /// Write a refit that misses its tolerance or is not monotonic.
    pub force: bool,
}

/// `lens export`: the lens (refit first with `--to`) as a Gyroflow profile.
/// A refit that misses its tolerance or is not monotonic is refused unless
/// forced; what Gyroflow would do differently is said on standard error.
pub fn export(
    file: &Path,
    frame: usize,
    args: Option<&FitArgs<'_>>,
    options: ExportOptions,
    out_path: &Path,
) -> Result<(), Failure> {
    let loaded = load(file, frame)?;
    let fitted = args
        .map(|a| run_fit(&loaded, a).map(|f| (f, a.tolerance.unwrap_or(DEFAULT_TOLERANCE_PX))))
        .transpose()?;
    let (lens, rms) = match &fitted {
        Some((f, _)) => (f.lens.clone(), f.rms_px),
        None => (loaded.lens.clone(), loaded.facts.rms_error),
    };
    let plan = ExportPlan::new(ExportRequest {
        source: &loaded,
        lens: lens.clone(),
        rms_px: rms,
        fit: fitted.as_ref().map(|(f, t)| (f, *t)),
        focal_length_mm: options.focal_length_mm,
        identifier: None,
    })
    .map_err(|e| Failure::Usage(anyhow::anyhow!("--focal-length: {e}")))?;
    if let Some(why) = plan.refusal()
        && !options.force
    {
        return Err(Failure::Unreadable(anyhow::anyhow!(
            "not good enough to export: {why} (--force writes it anyway)"
        )));
    }
    let text = plan
        .profile
        .to_json()
        .map_err(|e| Failure::Unreadable(e.into()))?;
    super::write_file(out_path, (text + "\n").as_bytes(), &[file])?;
    eprintln!(
        "wrote {} ({} {:?})",
        out_path.display(),
        lens.model.projection().name(),
        lens.model.projection().coefficients()
    );
    for warning in plan.warnings.iter().filter(|w| !w.blocks()) {
        eprintln!("warning: {}", cli_words(warning));
    }
    Ok(())
}

/// A warning with the CLI's advice: the flag that mends it.
fn cli_words(warning: &ExportWarning) -> String {
    match warning {
        ExportWarning::NoFocalLength => format!(
            "{}: give it with --focal-length MM (Gyroflow shows it and uses it to match profiles)",
            warning.message()
        ),
        ExportWarning::Poly3RadialLimit => format!("{} (--to generic)", warning.message()),
        _ => warning.message(),
    }
}

/// `lens diff`.
pub fn diff(
    a: &Path,
    b: &Path,
    frame: usize,
    png: Option<&Path>,
    json: bool,
) -> Result<(), Failure> {
    let (la, lb) = (load(a, frame)?, load(b, frame)?);
    let (columns, rows) = grid_for(&la.lens, 64);
    let d = projection_diff(&la.lens, &lb.lens, columns, rows, Frames::AsFitted);
    let aligned = projection_diff(&la.lens, &lb.lens, columns, rows, Frames::Aligned);
    let matching = size_matching(&la.lens, &lb.lens);
    if let Some(path) = png {
        super::write_file(path, &d.heat_map(12).encode_png(), &[a, b])?;
    }
    let text = if json {
        serde_json::to_string_pretty(&serde_json::json!({
            "a": la.origin, "b": lb.origin, "worst_px": d.worst_px, "rms_px": d.rms_px,
            "uncovered": d.uncovered, "grid": [d.grid_width, d.grid_height],
            "size_matching": matching,
            "aligned": {
                "worst_px": aligned.worst_px, "rms_px": aligned.rms_px,
                "rotation_deg": aligned.rotation_deg,
            },
        }))? + "\n"
    } else {
        format!(
            "{} vs {}\n{}Projection difference over a {}×{} grid of A's image: worst {:.4} px, RMS {:.4} px{}\naligned (B's camera turned {:.4}° onto A's, a rotation any pose absorbs, as mrcal compares): worst {:.4} px, RMS {:.4} px{}\n",
            la.origin,
            lb.origin,
            matching.map(|m| format!("{m}\n")).unwrap_or_default(),
            d.grid_width,
            d.grid_height,
            d.worst_px,
            d.rms_px,
            if d.uncovered > 0 {
                format!(
                    "; {} grid points outside one lens's field of view",
                    d.uncovered
                )
            } else {
                String::new()
            },
            aligned.rotation_deg,
            aligned.worst_px,
            aligned.rms_px,
            png.map(|p| format!(
                "\nheat map (as they stand): {} (colour scale under it: 0 px to the worst, {:.4} px)",
                p.display(),
                d.worst_px
            ))
            .unwrap_or_default()
        )
    };
    print(&text)
}

/// `undistort`.
pub fn run_undistort(
    lens: &LoadedLens,
    input: &Path,
    out_path: &Path,
    fov: f64,
    grid: bool,
    lens_file: &Path,
    limit: gyrolens_core::images::limits::PixelLimit,
) -> Result<(), Failure> {
    let inputs: &[&Path] = &[input, lens_file];
    if !(fov > 0.0 && fov.is_finite()) {
        return Err(Failure::Usage(anyhow::anyhow!(
            "--fov must be positive, got {fov}"
        )));
    }
    let src = gyrolens_core::media::still::read_still(input, limit)
        .map_err(|e| Failure::Usage(e.into()))?;
    let scaled = lens.lens.scaled_to(src.width, src.height);
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let out = undistort(&src, &scaled, fov, grid, threads);
    super::write_file(out_path, &out.encode_png(), inputs)?;
    eprintln!(
        "wrote {} ({}×{}, {} through {})",
        out_path.display(),
        out.width,
        out.height,
        scaled.model.projection().name(),
        lens.origin
    );
    Ok(())
}

/// `undistort --clip CLIP` without a picture: every frame of the clip's video
/// (or `--frames A-B`) undistorted through that frame's own lens data, into
/// an MP4 or a folder of PNGs.
pub fn run_undistort_clip(
    clip_path: &Path,
    frames: Option<&str>,
    out_path: &Path,
    fov: f64,
    grid: bool,
) -> Result<(), Failure> {
    if !(fov > 0.0 && fov.is_finite()) {
        return Err(Failure::Usage(anyhow::anyhow!(
            "--fov must be positive, got {fov}"
        )));
    }
    super::refuse_overwriting(out_path, &[clip_path])?;
    super::frames::FrameSink::is_folder(out_path)?;
    let clip = open_clip(clip_path)?;
    let range = match frames {
        Some(text) => super::frame_range(text, clip.frames.len())?,
        None => 0..clip.frames.len(),
    };
    let mut pictures = super::ClipPictures::open(clip_path, &clip)?;
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let mut sink = None;
    let mut reporter = crate::progress::Reporter::with_unit("undistorting", "frames");
    for (done, n) in range.clone().enumerate() {
        let failed = |e: String| {
            Failure::Unreadable(anyhow::anyhow!(
                "{}: frame {}: {e}",
                clip_path.display(),
                n + 1
            ))
        };
        let src = pictures
            .rgba(&clip, clip.video_frame(n).unwrap_or(n))
            .map_err(failed)?;
        let lens = gyrolens_core::camera::rows::frame_lens(&clip, n, (src.width, src.height))
            .map_err(|e| failed(e.to_string()))?;
        let out = undistort(&src, &lens, fov, grid, threads);
        if sink.is_none() {
            sink = Some(super::frames::FrameSink::open(
                out_path,
                (out.width, out.height),
                super::frames::frame_rate(&clip),
                (
                    18,
                    gyrolens_core::render::encode::Preset::Medium,
                    gyrolens_core::render::encode::EncoderChoice::Auto,
                ),
            )?);
        }
        if let Some(sink) = sink.as_mut() {
            sink.write(n, &out).map_err(failed)?;
        }
        reporter.count(done + 1, range.len());
    }
    drop(reporter);
    let sink = sink.ok_or_else(|| Failure::Usage(anyhow::anyhow!("no frames to undistort")))?;
    eprintln!("{}", sink.finish(out_path, range.len())?);
    Ok(())
}

/// The profiles of `library` ranked for the clip at `clip`.
fn ranked(
    clip: &gyrolens_core::clip::Clip,
    library: &Path,
) -> Result<
    (
        gyrolens_core::lens::library::Library,
        Vec<gyrolens_core::lens::matching::LensMatch>,
    ),
    Failure,
> {
    use gyrolens_core::lens::{library, matching};
    if !library.is_dir() {
        return Err(Failure::Usage(anyhow::anyhow!(
            "{} is not a folder of lens profiles",
            library.display()
        )));
    }
    let scanned = library::scan(library, &mut |_| true);
    let ranking = matching::rank(&scanned, &matching::clip_facts(clip));
    Ok((scanned, ranking))
}

/// The best-ranked profile of `library` for `clip`, with a line saying why.
pub fn best_match(
    clip: &gyrolens_core::clip::Clip,
    library: &Path,
) -> Result<(std::path::PathBuf, String), Failure> {
    let (scanned, ranking) = ranked(clip, library)?;
    let best = ranking.first().ok_or_else(|| {
        Failure::Usage(anyhow::anyhow!(
            "{} holds no readable lens profile",
            library.display()
        ))
    })?;
    let path = scanned.entries[best.entry].path.clone();
    let why = format!(
        "lens: the best match of {} profiles in {}: {} (score {:.0}: {})",
        scanned.entries.len(),
        library.display(),
        path.display(),
        best.score,
        best.reasons.join(", ")
    );
    Ok((path, why))
}

/// Runs `gyrolens lens match`.
pub fn matches(clip_path: &Path, library: &Path, top: usize, json: bool) -> Result<(), Failure> {
    let clip = super::open_clip(clip_path)?;
    let facts = gyrolens_core::lens::matching::clip_facts(&clip);
    let (scanned, ranking) = ranked(&clip, library)?;
    let shown = ranking.iter().take(top.max(1));
    if json {
        let rows: Vec<serde_json::Value> = shown
            .map(|m| {
                serde_json::json!({
                    "path": scanned.entries[m.entry].path,
                    "score": m.score,
                    "reasons": m.reasons,
                })
            })
            .collect();
        println!(
            "{:#}",
            serde_json::json!({
                "clip": {
                    "brand": facts.brand,
                    "model": facts.model,
                    "size": facts.size,
                    "fps": facts.fps,
                    "mode": facts.mode,
                },
                "profiles": scanned.entries.len(),
                "matches": rows,
            })
        );
        return Ok(());
    }
    println!(
        "clip: {} {}, {}, {}, lens mode {}",
        facts.brand,
        facts.model,
        facts
            .size
            .map_or_else(|| "size unknown".to_owned(), |(w, h)| format!("{w}×{h}")),
        facts.fps.map_or_else(
            || "frame rate unknown".to_owned(),
            |f| format!("{f:.2} fps")
        ),
        if facts.mode.is_empty() {
            "not recorded".to_owned()
        } else {
            facts.mode.join(" ")
        }
    );
    println!(
        "{} profiles in {} ({} unreadable), best first:",
        scanned.entries.len(),
        library.display(),
        scanned.unreadable.len()
    );
    for m in shown {
        let e = &scanned.entries[m.entry];
        println!("  {:>5.0}  {}", m.score, e.path.display());
        println!("         {}", m.reasons.join(", "));
    }
    println!(
        "metadata says which profiles could fit; `gyrolens verify --lens PROFILE` measures from the pixels whether one does (its focal-length scale)"
    );
    Ok(())
}

/// When the pictures measured the footage's focal length at `wanted` × the
/// profile `library`'s best match gives, the profile of the library's
/// close matches (brand and model alike) whose focal length comes nearest,
/// in words; `None` when none comes nearer than the one taken.
pub fn nearer_focal(
    clip: &gyrolens_core::clip::Clip,
    library: &Path,
    wanted: f64,
) -> Result<Option<String>, Failure> {
    use gyrolens_core::lens::matching::{focal_at_width, nearest_focal};
    let (scanned, ranking) = ranked(clip, library)?;
    let Some(best) = ranking.first() else {
        return Ok(None);
    };
    let width = gyrolens_core::lens::matching::clip_facts(clip)
        .size
        .map_or(0, |s| s.0);
    let chosen = std::fs::read_to_string(&scanned.entries[best.entry].path)
        .ok()
        .and_then(|t| gyrolens_core::profile::LensProfile::from_json(&t).ok());
    let Some(current) = chosen.and_then(|p| focal_at_width(&p, width)) else {
        return Ok(None);
    };
    // The profiles that match as well as the one taken but for the lens mode.
    let close: Vec<usize> = ranking
        .iter()
        .take_while(|m| m.score >= best.score - 25.0)
        .map(|m| m.entry)
        .collect();
    Ok(
        nearest_focal(&scanned, &close, (current, wanted), width).and_then(|(i, ratio)| {
            ((ratio / wanted).ln().abs() < wanted.ln().abs()).then(|| {
                format!(
                    "lens: the library's profile that fits better: {} (its focal length is {ratio:.3}× the one taken; the pictures measured {wanted:.3}×)",
                    scanned.entries[i].path.display()
                )
            })
        }),
    )
}
