//! A verification as checker findings (the `OPTICAL_*` rules of
//! [`crate::check::rules`]): what the pixels contradict, with the measured
//! value, its σ and the declared one; what they measure; and what the motion
//! could not tell.

use super::gains::GainEstimate;
use super::model::SIGNIFICANCE;
use super::offset::OFFSET_TOLERANCE_MS;
use super::pipeline::VerifyReport;
use crate::check::{Finding, Location, Options, Sink};

/// "x ± σ" with `digits` decimals.
fn pm(value: f64, sigma: f64, digits: usize) -> String {
    format!("{value:.digits$} ± {sigma:.digits$}")
}

/// The frames the verification used, as a location on `field`.
fn at(report: &VerifyReport, field: &str) -> Location {
    Location {
        frame: Some(report.frames.0),
        field: Some(field.to_owned()),
        ..Location::default()
    }
}

/// The findings of `report` alone, with the default options.
pub fn findings(report: &VerifyReport) -> Vec<Finding> {
    let options = Options::default();
    let mut sink = Sink::new(&options);
    emit(Ok(report), &mut sink);
    sink.into_findings()
}

/// Adds the findings of `outcome` (a verification, or why there is none) to `sink`.
pub fn emit(outcome: Result<&VerifyReport, &str>, sink: &mut Sink<'_>) {
    let report = match outcome {
        Ok(report) => report,
        Err(why) => {
            sink.emit(
                "OPTICAL_UNVERIFIED",
                format!("the telemetry could not be checked against the pictures: {why}"),
                Location::default(),
            );
            return;
        }
    };
    if report.offset.is_none() {
        sink.emit(
            "OPTICAL_UNVERIFIED",
            format!(
                "no frame pair of frames {}–{} could be matched inside the gyro's span ({} matches)",
                report.frames.0, report.frames.1, report.observations
            ),
            Location::default(),
        );
        return;
    }
    summary(report, sink);
    if let Some(g) = report
        .gyro_scale
        .as_ref()
        .filter(|_| !report.picture_follows_gyro)
    {
        sink.emit(
            "OPTICAL_PICTURE_NOT_FOLLOWING_GYRO",
            format!(
                "the picture moves {:.2e} ± {:.1e}× what the gyro predicts: in-camera stabilization, a gimbal-held view, or a gyro that is not this camera's? No offset, axes or readout is measured",
                g.scale, g.sigma
            ),
            at(report, "frame"),
        );
    }
    contradictions(report, sink);
    stabilizers(report, sink);
    not_observable(report, sink);
}

/// The measured values in one line.
fn summary(r: &VerifyReport, sink: &mut Sink<'_>) {
    let mut parts = Vec::new();
    if let Some(o) = r.offset.as_ref().filter(|o| o.observable) {
        parts.push(format!("time offset {} ms", pm(o.offset_ms, o.sigma_ms, 3)));
    }
    if let Some(ro) = r.readout.as_ref().filter(|ro| ro.observable) {
        parts.push(format!(
            "readout {} ms (declared {:.3})",
            pm(ro.readout_us * 1e-3, ro.sigma_us * 1e-3, 3),
            ro.declared_us * 1e-3
        ));
    }
    if let Some(g) = r.gyro_scale.as_ref().filter(|g| g.observable) {
        parts.push(format!("gyro scale {}", pm(g.scale, g.sigma, 4)));
    }
    if let Some(best) = r.ranking.scores.first().filter(|_| r.ranking.confident) {
        parts.push(format!(
            "IMU axes {} (margin {:.0})",
            best.mapping, r.ranking.margin
        ));
    }
    sink.emit(
        "OPTICAL_SUMMARY",
        format!(
            "frames {}–{}, {} matches: {}",
            r.frames.0,
            r.frames.1,
            r.observations,
            if parts.is_empty() {
                "nothing the motion fixes".to_owned()
            } else {
                parts.join("; ")
            }
        ),
        at(r, "frame"),
    );
}

/// What the pixels contradict in the header, the timestamps and the gyro.
fn contradictions(r: &VerifyReport, sink: &mut Sink<'_>) {
    let drifting = r.drifting_clock();
    if let Some(c) = drifting {
        let p = c.first();
        if p.offset_ms.abs() > SIGNIFICANCE * p.sigma_offset_ms
            && p.offset_ms.abs() > OFFSET_TOLERANCE_MS
        {
            sink.emit(
                "OPTICAL_TIME_OFFSET",
                format!(
                    "the gyro is {} ms {} against the frames at the first frame (and drifts)",
                    pm(p.offset_ms.abs(), p.sigma_offset_ms, 3),
                    if p.offset_ms > 0.0 { "late" } else { "early" }
                ),
                at(r, "frame.imu[].sample_timestamp_us"),
            );
        }
    } else if let Some(o) = r.offset.as_ref().filter(|o| o.significant()) {
        sink.emit(
            "OPTICAL_TIME_OFFSET",
            format!(
                "the gyro is {} ms {} against the frames",
                pm(o.offset_ms.abs(), o.sigma_ms, 3),
                if o.offset_ms > 0.0 { "late" } else { "early" }
            ),
            at(r, "frame.imu[].sample_timestamp_us"),
        );
    }
    if let Some(b) = r.gyro_bias.as_ref().filter(|b| b.significant()) {
        sink.emit(
            "OPTICAL_GYRO_BIAS",
            format!(
                "the gyro reads a constant bias of {} °/s (x, y, z as recorded), taken off before the other fits",
                (0..3)
                    .map(|k| pm(b.raw_dps[k], b.sigma_dps[k], 3))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            at(r, "frame.imu[].gyroscope_x"),
        );
    }
    if let Some(c) = drifting {
        let p = c.first();
        let text = if c.pieces.len() == 1 {
            format!(
                "the time offset drifts by {} ms/min along the clip ({:+.0} ppm)",
                pm(p.ms_per_min, p.sigma_ms_per_min, 3),
                c.drift_ppm()
            )
        } else {
            format!(
                "the time offset changes along the clip in {} pieces (breakpoints at {} s): {}",
                c.pieces.len(),
                c.pieces[1..]
                    .iter()
                    .map(|p| format!("{:.1}", p.from_s))
                    .collect::<Vec<_>>()
                    .join(", "),
                c.pieces
                    .iter()
                    .map(|p| format!("{} ms/min", pm(p.ms_per_min, p.sigma_ms_per_min, 2)))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        sink.emit(
            "OPTICAL_CLOCK_DRIFT",
            text,
            at(r, "frame.imu[].sample_timestamp_us"),
        );
    }
    if let Some(best) = r.ranking.contradicts(r.declared) {
        sink.emit(
            "OPTICAL_IMU_ORIENTATION",
            format!(
                "the IMU axes look like {best}, not {} as declared: margin {:.0}",
                r.declared, r.ranking.margin
            ),
            at(r, "header.camera.imu_orientation"),
        );
    }
    if let Some(g) = r.gyro_scale.as_ref().filter(|g| g.differs()) {
        let degrees = 180.0 / std::f64::consts::PI;
        let looks = if (g.scale / degrees - 1.0).abs() < 0.05 {
            ": the gyro looks like rad/s"
        } else {
            ""
        };
        sink.emit(
            "OPTICAL_GYRO_SCALE",
            format!(
                "the true rotation is {} × the gyro's{looks}",
                pm(g.scale, g.sigma, 4)
            ),
            at(r, "frame.imu[].gyroscope_x"),
        );
    }
    if let Some(f) = r.focal_scale.as_ref().filter(|f| f.differs()) {
        sink.emit(
            "OPTICAL_LENS_FOCAL_SCALE",
            format!(
                "the picture moves {} × what the lens predicts (the gyro at its recorded scale): the lens profile does not fit the footage (another field of view or lens mode?)",
                pm(f.scale, f.sigma, 3)
            ),
            at(r, "frame.lens"),
        );
    }
    if let Some(ro) = r.readout.as_ref().filter(|ro| ro.differs()) {
        sink.emit(
            "OPTICAL_READOUT_TIME",
            format!(
                "the frames are read in {} ms, not {:.3} ms as declared",
                pm(ro.readout_us * 1e-3, ro.sigma_us * 1e-3, 3),
                ro.declared_us * 1e-3
            ),
            at(r, "frame.end_timestamp_us"),
        );
    }
    for (what, value) in r.readouts_too_long() {
        sink.emit(
            "OPTICAL_READOUT_TOO_LONG",
            format!(
                "the {what} readout time {:.3} ms is longer than the frame period {:.3} ms",
                value * 1e-3,
                r.frame_period_us.unwrap_or(0.0) * 1e-3
            ),
            at(r, "frame.end_timestamp_us"),
        );
    }
    if let Some(best) = r
        .directions
        .as_ref()
        .and_then(|d| d.contradicts(r.declared_direction).map(|b| (b, d.margin)))
    {
        sink.emit(
            "OPTICAL_READOUT_DIRECTION",
            format!(
                "the frames are read {}, not {} as declared: margin {:.0}",
                best.0.as_str_name(),
                r.declared_direction.as_str_name(),
                best.1
            ),
            at(r, "header.clip.frame_readout_direction"),
        );
    }
    if let Some(lag) = &r.lens_lag
        && lag.confident
        && let Some(best) = lag.scores.first().filter(|b| b.frames != 0)
    {
        sink.emit(
            "OPTICAL_LENS_LAG",
            format!(
                "the lens data is {} frame(s) {}: frame n shows the lens recorded for frame n {:+} (margin {:.0})",
                best.frames.abs(),
                if best.frames > 0 { "late" } else { "early" },
                best.frames,
                lag.margin
            ),
            at(r, "frame.lens"),
        );
    }
}

/// The OIS and IBIS records against the pictures.
fn stabilizers(r: &VerifyReport, sink: &mut Sink<'_>) {
    let gains = &r.stabilizer_gains;
    for (gain, name, codes, field) in [
        (
            gains.ois.as_ref(),
            "OIS",
            ["OPTICAL_OIS_SIGN", "OPTICAL_OIS_SCALE", "OPTICAL_OIS_LAG"],
            "frame.ois",
        ),
        (
            gains.ibis.as_ref(),
            "IBIS",
            [
                "OPTICAL_IBIS_SIGN",
                "OPTICAL_IBIS_SCALE",
                "OPTICAL_IBIS_LAG",
            ],
            "frame.ibis",
        ),
    ] {
        let Some(g) = gain else { continue };
        gain_findings(r, g, name, codes, field, sink);
    }
}

fn gain_findings(
    r: &VerifyReport,
    g: &GainEstimate,
    name: &str,
    [sign, scale, lag]: [&'static str; 3],
    field: &str,
    sink: &mut Sink<'_>,
) {
    if g.sign_reversed() {
        sink.emit(
            sign,
            format!(
                "the picture moves against the {name} record: its factor is {} (shifts up to {:.2} px)",
                pm(g.scale, g.scale_sigma, 3),
                g.largest_shift_px
            ),
            at(r, field),
        );
    }
    if g.scale_differs() {
        sink.emit(
            scale,
            format!(
                "the picture moves {} × what the {name} record says",
                pm(g.scale.abs(), g.scale_sigma, 3)
            ),
            at(r, field),
        );
    }
    if g.lag_differs() {
        sink.emit(
            lag,
            format!(
                "the {name} record is {} ms {}",
                pm(g.lag_ms.abs(), g.lag_sigma_ms, 2),
                if g.lag_ms > 0.0 { "late" } else { "early" }
            ),
            at(r, &format!("{field}[].sample_timestamp_us")),
        );
    }
}

/// The quantities the motion could not fix, in one finding.
fn not_observable(r: &VerifyReport, sink: &mut Sink<'_>) {
    let mut unknown: Vec<String> = Vec::new();
    if r.offset.as_ref().is_some_and(|o| !o.observable) {
        unknown.push("time offset".into());
    }
    if r.readout.as_ref().is_some_and(|ro| !ro.observable) {
        unknown.push("readout time".into());
    }
    if r.directions.as_ref().is_some_and(|d| !d.confident) {
        unknown.push("readout direction".into());
    }
    if !r.ranking.confident {
        unknown.push(format!("IMU axes (margin {:.1})", r.ranking.margin));
    }
    if r.gyro_scale.as_ref().is_none_or(|g| !g.observable) {
        unknown.push("gyro scale".into());
    }
    if r.clock.is_none() {
        unknown.push("clock drift (fewer than two observable windows)".into());
    }
    if let Some(lag) = r.lens_lag.as_ref().filter(|l| !l.observable) {
        unknown.push(format!(
            "lens-data lag (the focal length changes by {:.2} %)",
            lag.focal_spread * 100.0
        ));
    }
    for (gain, name) in [
        (r.stabilizer_gains.ois.as_ref(), "OIS"),
        (r.stabilizer_gains.ibis.as_ref(), "IBIS"),
    ] {
        let Some(g) = gain else { continue };
        if !g.sign_known {
            unknown.push(format!(
                "{name} sign (shifts up to {:.2} px)",
                g.largest_shift_px
            ));
        } else if !g.scale_observable {
            unknown.push(format!("{name} scale"));
        }
        if !g.lag_observable {
            unknown.push(format!("{name} lag"));
        }
    }
    if !unknown.is_empty() {
        sink.emit(
            "OPTICAL_NOT_OBSERVABLE",
            format!(
                "the motion in frames {}–{} does not fix: {}",
                r.frames.0,
                r.frames.1,
                unknown.join(", ")
            ),
            at(r, "frame"),
        );
    }
}
