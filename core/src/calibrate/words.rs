//! A calibration in words, a line each: what `gyrolens calibrate` prints and
//! the app's calibration view shows, written once for both.

use super::fit::LineDelay;
use super::kind::Kind;
use super::session::{FittedModel, ModelFit, Outcome, SessionReport};
use crate::camera::timing::ReadoutOrder;
use crate::profile::LensProfile;

/// "a ± b" with b's precision.
pub fn plus_minus(value: f64, sigma: f64) -> String {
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
    let chosen = match &report.timing {
        Some(t) => format!(
            "{} views in {} runs of consecutive frames (chosen by coverage and tilt, with the frames either side), their rolling shutter fitted",
            report.views.len(),
            t.runs().len()
        ),
        None => format!("{} chosen by coverage and tilt", report.views.len()),
    };
    lines.push(format!(
        "views: {} pictures searched, {found} with a usable board{}; {chosen}",
        report.searched.len(),
        if turned.is_empty() {
            String::new()
        } else {
            format!(" (turned down: {})", turned.join(", "))
        },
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
            "cross-validation ({} + {} views fitted apart): with their camera frames aligned (as mrcal compares models) the halves differ by a median {:.3} px, at most {:.3} px where corners were seen, {:.2}× what their σ allow{}; as fitted by a median {:.3} px, at most {:.3} px, {:.2}×",
            cv.halves[0].len(),
            cv.halves[1].len(),
            cv.median_seen_aligned_px.unwrap_or(f64::NAN),
            cv.max_seen_aligned_px.unwrap_or(f64::NAN),
            cv.ratio_seen_aligned.unwrap_or(f64::NAN),
            if cv.ratio_seen_aligned.is_some_and(|r| r > 3.0) {
                " — more than chance: the model or the corners are off"
            } else {
                ""
            },
            cv.median_seen_px.unwrap_or(f64::NAN),
            cv.max_seen_px.unwrap_or(f64::NAN),
            cv.ratio_seen.unwrap_or(f64::NAN),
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
            "  the corners scatter {:.1}× more than their σ (compression, the corner model's own bias, a lens model too simple)",
            c.residual_variance.sqrt()
        ));
    }
    match &fit.spread {
        Ok(s) => lines.push(format!(
            "  σ below: the noise's and the views' spread (leaving each of {} out moves fx ± {:.3}, where the noise alone allows ± {:.3}; the parameters {:.1}× in the median)",
            match (s.left_out > 1, s.runs) {
                (true, false) => format!("{} groups of views", s.fits),
                (false, false) => format!("the {} views", s.fits),
                (true, true) => format!("{} groups of runs", s.fits),
                (false, true) => format!("the {} runs", s.fits),
            },
            s.sigma.first().copied().unwrap_or(f64::NAN),
            c.noise_sigma(0),
            s.ratio
        )),
        Err(why) => lines.push(format!(
            "  σ below: the noise's alone (the views' spread: {why})"
        )),
    }
    let sigma = |k: usize| c.sigma(k);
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
    if let (Some(d), Some(t)) = (&c.line_delay, &report.timing) {
        lines.push(describe_readout(d, t.order));
    }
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

/// A fitted rolling shutter in a line: the readout with its σ, or that the
/// views do not tell it.
pub fn describe_readout(d: &LineDelay, order: ReadoutOrder) -> String {
    let (ms, sigma) = (d.readout_ms(), d.readout_sigma_ms());
    if !d.observable() {
        let spread = if sigma < 1e3 {
            format!("± {sigma:.2} ms")
        } else {
            "± more than a second".into()
        };
        return format!(
            "  rolling shutter: readout not observable ({spread}: the views do not tell it; the board moved too little between frames, or its corners are too few or too noisy), from {} views with a neighbouring frame",
            d.moving_views
        );
    }
    let first = d.measured_order(order).first_line();
    format!(
        "  rolling shutter: readout {} ms ({first}; line delay {} µs over {} {}s), from {} views with a neighbouring frame",
        plus_minus(ms.abs(), sigma),
        plus_minus(d.us.abs(), d.sigma_us()),
        d.lines,
        order.line_name(),
        d.moving_views
    )
}

/// Where `profile`'s readout came from, for the line saying it was written:
/// ", readout X ms as measured", ", readout X ms from the clip's header", or
/// nothing when it has none.
pub fn describe_written_readout(report: &SessionReport, profile: &LensProfile) -> String {
    match (
        report.measured_readout(),
        profile.frame_readout_time.flatten(),
    ) {
        (Some(_), Some(ms)) => format!(", readout {ms:.3} ms as measured"),
        (None, Some(ms)) => format!(", readout {ms:.3} ms from the clip's header"),
        _ => String::new(),
    }
}
