//! A verification in words, a line each: what `gyrolens verify` prints and
//! the app's optical view shows, written once for both.

use super::clock::{ClockKind, ClockModel};
use super::offset::{CONFIDENT_MARGIN, OffsetEstimate};
use super::pipeline::VerifyReport;

/// Why nothing timed against the gyro is measured when the picture does not follow it.
const NOT_FOLLOWING: &str = "not observable: the picture does not follow the gyro";

/// `x` to three significant digits, in scientific notation when small.
fn significant(x: f64) -> String {
    if x != 0.0 && x.abs() < 0.01 {
        format!("{x:.2e}")
    } else {
        format!("{x:.3}")
    }
}

/// The offset in words.
fn offset_words(o: &OffsetEstimate, follows: bool) -> String {
    if !follows {
        return NOT_FOLLOWING.to_owned();
    }
    if !o.observable {
        return format!(
            "not observable (σ {:.2} ms, rate changes {:.1}× the gyro's noise, the next valley {:.1}× the residual variance worse: the motion does not fix it)",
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

/// "gyro 0.19 ± 0.05 ms late at the first frame, drifting +18.0 ± 0.04 ms/min".
fn drifting_words(c: &ClockModel) -> String {
    let p = c.first();
    let word = if p.offset_ms >= 0.0 { "late" } else { "early" };
    format!(
        "gyro {:.3} ± {:.3} ms {word} at the first frame, drifting {:+.3} ± {:.3} ms/min ({:+.0} ppm){}",
        p.offset_ms.abs(),
        p.sigma_offset_ms,
        p.ms_per_min,
        p.sigma_ms_per_min,
        c.drift_ppm(),
        if c.pieces.len() > 1 {
            format!(" until {:.1} s", p.to_s)
        } else {
            String::new()
        }
    )
}

/// The clock model in words: its shape, each piece, and what it was chosen over.
fn clock_words(r: &VerifyReport) -> String {
    let Some(c) = r.clock.as_ref().filter(|_| r.picture_follows_gyro) else {
        return "clock: not observable (fewer than two windows with an observable offset)"
            .to_owned();
    };
    let shape = match c.kind {
        ClockKind::Constant => {
            let p = c.first();
            format!(
                "constant, {:+.3} ± {:.3} ms",
                p.offset_ms, p.sigma_offset_ms
            )
        }
        ClockKind::Linear => {
            let p = c.first();
            format!(
                "{:+.3} ± {:.3} ms at the first frame, drifting {:+.3} ± {:.3} ms/min ({:+.0} ppm)",
                p.offset_ms,
                p.sigma_offset_ms,
                p.ms_per_min,
                p.sigma_ms_per_min,
                c.drift_ppm()
            )
        }
        ClockKind::Piecewise => {
            let pieces: Vec<String> = c
                .pieces
                .iter()
                .map(|p| {
                    format!(
                        "from {:.1} s {:+.3} ± {:.3} ms, {:+.3} ± {:.3} ms/min",
                        p.from_s, p.offset_ms, p.sigma_offset_ms, p.ms_per_min, p.sigma_ms_per_min
                    )
                })
                .collect();
            format!("{} pieces: {}", c.pieces.len(), pieces.join("; "))
        }
    };
    let others: Vec<String> = c
        .criteria
        .iter()
        .map(|(name, v)| format!("{name} {v:.1}"))
        .collect();
    format!(
        "clock: {shape} over {} windows (scatter {:.2}× their σ²; information criterion {})",
        c.windows,
        c.scatter,
        others.join(", ")
    )
}

/// A bias σ beyond this, °/s, is printed as "unseen" (gravity sees nothing
/// along itself, a still test nothing without a still stretch).
const UNSEEN_DPS: f64 = 5.0;

/// The gyro's bias in words: the IMU's and the pictures'.
fn bias_words(r: &VerifyReport) -> String {
    let axes = |v: [f64; 3], sigma: [f64; 3]| {
        (0..3)
            .map(|k| {
                if sigma[k] < UNSEEN_DPS {
                    format!("{:+.3} ± {:.3}", v[k], sigma[k])
                } else {
                    "unseen".to_owned()
                }
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let imu = r.sensor_bias.as_ref().map_or_else(
        || "the IMU shows none (no still stretch, no usable gravity)".to_owned(),
        |b| {
            format!(
                "IMU {} °/s ({:?}, {:.1} s)",
                axes(b.dps, b.sigma_dps),
                b.source,
                b.seconds
            )
        },
    );
    let pixels = r.gyro_bias.as_ref().map_or_else(
        || "the pictures: too few matches".to_owned(),
        |b| format!("the pictures {} °/s after it", axes(b.raw_dps, b.sigma_dps)),
    );
    format!("gyro bias (x, y, z as recorded): {imu}; {pixels}")
}

/// Whether the lens fits, in words.
fn focal_words(r: &VerifyReport) -> Option<String> {
    let f = r.focal_scale.as_ref()?;
    let joint = format!(
        "with the gyro's scale free too: {:.3} ± {:.3} (gyro ×{:.3} ± {:.3})",
        f.joint_scale, f.joint_sigma, f.joint_gyro_scale.0, f.joint_gyro_scale.1
    );
    Some(if !f.observable {
        format!(
            "lens focal length: not observable (σ {:.3}: the motion does not fix it); {joint}",
            f.sigma
        )
    } else {
        format!(
            "lens focal length: the picture moves {:.3} ± {:.3}× what the lens predicts{}; {joint}",
            f.scale,
            f.sigma,
            if f.differs() {
                ": the profile does not fit the footage"
            } else {
                ", as it should"
            }
        )
    })
}

/// The report in words, a line each (what `verify` prints and the app shows).
pub fn describe(name: &str, r: &VerifyReport) -> Vec<String> {
    let mut out = Vec::new();
    out.push(format!(
        "verify {name}: frames {}–{}, {} matches in {} frame pairs",
        r.frames.0, r.frames.1, r.observations, r.pairs
    ));
    out.push(format!("stabilizers: {}", r.stabilizers));
    if let Some(g) = r.gyro_scale.as_ref().filter(|_| !r.picture_follows_gyro) {
        out.push(format!(
            "picture: moves {} ± {}× what the gyro predicts: in-camera stabilization, a gimbal-held view, or not this camera's gyro? Nothing timed against the gyro is measured",
            significant(g.scale),
            significant(g.sigma)
        ));
    }
    out.push(bias_words(r));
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
        Some(_) if r.drifting_clock().is_some() => out.push(format!(
            "time offset: {} (from the clock model below; one offset for the whole clip does not fit a drifting clock, and every fit below is made against the gyro restamped by it)",
            drifting_words(r.drifting_clock().expect("a drifting clock"))
        )),
        Some(o) => out.push(format!(
            "time offset: {} (declared IMU axes {}; residual variance {:.2}, {} matches used)",
            offset_words(o, r.picture_follows_gyro),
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
        let name = |x: &crate::verify::readout::DirectionScore| x.direction.as_str_name();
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
    out.push(clock_words(r));
    describe_gains(r, &mut out);
    out.extend(focal_words(r));
    let scores = &r.ranking.scores;
    if let [best, second, ..] = scores.as_slice() {
        let verdict = if !r.picture_follows_gyro {
            NOT_FOLLOWING.to_owned()
        } else if !r.ranking.confident {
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
