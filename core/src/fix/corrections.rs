//! What a corrected clip changes: the gyro's clock, the header's IMU axes
//! and readout, the gyro's scale and bias, the stabilizer records' gains and
//! the lens data's lag, each as a user gives it or as a verification measured
//! it (only what the pictures found different, never a guess).

use serde::{Deserialize, Serialize};

use crate::camera::stabilizers::Gain;
use crate::verify::clock::{self, ClockModel};
use crate::verify::gains::GainEstimate;
use crate::verify::pipeline::VerifyReport;

/// One straight piece of the gyro's offset against the frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClockStep {
    /// Where the piece starts, s since the clip's first frame.
    pub from_s: f64,
    /// How late the gyro is there, ms.
    pub offset_ms: f64,
    /// How much later it gets per minute, ms.
    pub ms_per_min: f64,
}

impl clock::OffsetPiece for ClockStep {
    fn line(&self) -> (f64, f64, f64) {
        (self.from_s, self.offset_ms, self.ms_per_min)
    }
}

/// One kind of correction of [`Corrections`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Correction {
    /// The gyro restamped by a clock model.
    Clock,
    /// The IMU axes.
    ImuOrientation,
    /// The readout time.
    ReadoutUs,
    /// The readout direction.
    ReadoutDirection,
    /// The gyro's scale.
    GyroScale,
    /// The gyro's bias.
    GyroBiasDps,
    /// The OIS record's gain and lag.
    Ois,
    /// The IBIS record's gain and lag.
    Ibis,
    /// The lens data's lag.
    LensLagFrames,
}

impl Correction {
    /// Its field's name in [`Corrections`] (and in a report's JSON).
    pub fn name(self) -> &'static str {
        match self {
            Correction::Clock => "clock",
            Correction::ImuOrientation => "imu_orientation",
            Correction::ReadoutUs => "readout_us",
            Correction::ReadoutDirection => "readout_direction",
            Correction::GyroScale => "gyro_scale",
            Correction::GyroBiasDps => "gyro_bias_dps",
            Correction::Ois => "ois",
            Correction::Ibis => "ibis",
            Correction::LensLagFrames => "lens_lag_frames",
        }
    }
}

/// The gyro's offset as a function of time, to take off its timestamps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClockFix {
    /// Its pieces in time order (the first holds everything before it too).
    pub pieces: Vec<ClockStep>,
}

impl ClockFix {
    /// A constant offset with a steady drift (ppm: µs per s).
    pub fn linear(offset_ms: f64, drift_ppm: f64) -> Self {
        Self {
            pieces: vec![ClockStep {
                from_s: 0.0,
                offset_ms,
                ms_per_min: drift_ppm * 0.06,
            }],
        }
    }

    /// The clock model a verification fitted.
    pub fn of_model(model: &ClockModel) -> Self {
        Self {
            pieces: model
                .pieces
                .iter()
                .map(|p| ClockStep {
                    from_s: p.from_s,
                    offset_ms: p.offset_ms,
                    ms_per_min: p.ms_per_min,
                })
                .collect(),
        }
    }

    /// The frames' time of a gyro stamp (`origin_us`: the first frame's
    /// start), by fixed-point iteration: the offset is a function of the
    /// frames' time.
    pub fn frame_time_us(&self, stamp_us: f64, origin_us: f64) -> f64 {
        clock::frame_time_us(|s| self.offset_ms_at(s), stamp_us, origin_us)
    }

    /// How late the gyro is at `time_s` since the first frame, ms.
    pub fn offset_ms_at(&self, time_s: f64) -> f64 {
        clock::offset_on_pieces(&self.pieces, time_s)
    }
}

/// A stabilizer record's correction: the shift applied at `t` is `scale` ×
/// the record at `t + lag_ms` (the reading of [`Gain`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GainFix {
    /// The factor on the record (−1: its sign reversed).
    pub scale: f64,
    /// How late the record is, ms.
    pub lag_ms: f64,
}

impl GainFix {
    /// As a reading of the record.
    pub fn gain(&self) -> Gain {
        Gain {
            scale: self.scale,
            lag_us: self.lag_ms * 1e3,
        }
    }
}

/// Everything a corrected clip changes; `None` leaves a field as it is.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Corrections {
    /// The gyro's offset to take off its (and its quaternions') timestamps.
    pub clock: Option<ClockFix>,
    /// The header's `imu_orientation`.
    pub imu_orientation: Option<String>,
    /// The readout time, µs: the header's and every frame's end timestamp.
    pub readout_us: Option<f64>,
    /// The header's readout direction (`TopToBottom`, …).
    pub readout_direction: Option<String>,
    /// The factor on the gyro's rates (after the bias is taken off).
    pub gyro_scale: Option<f64>,
    /// The gyro's constant bias per raw axis, °/s, taken off every sample.
    pub gyro_bias_dps: Option<[f64; 3]>,
    /// The OIS record's gain.
    pub ois: Option<GainFix>,
    /// The IBIS record's gain.
    pub ibis: Option<GainFix>,
    /// Frame n gets the lens data recorded for frame n + this.
    pub lens_lag_frames: Option<i64>,
}

impl Corrections {
    /// Whether nothing is to change.
    pub fn is_empty(&self) -> bool {
        *self == Corrections::default()
    }

    /// What `report` measured and found different from the record: the
    /// clock model when it drifts (else the offset when it differs), the IMU
    /// axes, the readout time and direction, the gyro's scale and bias, the
    /// stabilizers' gains and the lens data's lag. Nothing when the picture
    /// does not follow the gyro.
    pub fn from_report(report: &VerifyReport) -> Self {
        if !report.picture_follows_gyro {
            return Self::default();
        }
        let clock = match report.drifting_clock() {
            Some(model) => Some(ClockFix::of_model(model)),
            None => report
                .offset
                .as_ref()
                .filter(|o| o.significant())
                .map(|o| ClockFix::linear(o.offset_ms, 0.0)),
        };
        let readout = report.readout.as_ref().filter(|r| r.observable);
        let too_long = report
            .readouts_too_long()
            .iter()
            .any(|(w, _)| *w == "declared");
        let readout_us = readout
            .filter(|r| r.differs() || too_long)
            .map(|r| r.readout_us);
        let readout_direction = report
            .directions
            .as_ref()
            .and_then(|d| d.contradicts(report.declared_direction))
            .map(|d| d.as_str_name().to_owned());
        let gyro_scale = report
            .gyro_scale
            .as_ref()
            .filter(|g| g.differs())
            .map(|g| g.scale);
        let gyro_bias_dps = Some(report.bias_removed_dps).filter(|b| b.iter().any(|&v| v != 0.0));
        let gains = &report.stabilizer_gains;
        let lens_lag_frames = report
            .lens_lag
            .as_ref()
            .filter(|l| l.confident)
            .and_then(|l| l.scores.first())
            .map(|b| b.frames)
            .filter(|&f| f != 0);
        Self {
            clock,
            imu_orientation: report
                .ranking
                .contradicts(report.declared)
                .map(|m| m.to_string()),
            readout_us,
            readout_direction,
            gyro_scale,
            gyro_bias_dps,
            ois: gains.ois.as_ref().and_then(gain_fix),
            ibis: gains.ibis.as_ref().and_then(gain_fix),
            lens_lag_frames,
        }
    }

    /// Each correction set, as (field name, what it does in words), in the
    /// order they are applied.
    pub fn items(&self) -> Vec<(Correction, String)> {
        let mut out = Vec::new();
        if let Some(m) = &self.imu_orientation {
            out.push((Correction::ImuOrientation, format!("IMU axes {m}")));
        }
        if let Some(d) = &self.readout_direction {
            out.push((
                Correction::ReadoutDirection,
                format!("readout direction {d}"),
            ));
        }
        if let Some(r) = self.readout_us {
            out.push((
                Correction::ReadoutUs,
                format!("readout time {:.3} ms", r * 1e-3),
            ));
        }
        if let Some(b) = self.gyro_bias_dps {
            out.push((
                Correction::GyroBiasDps,
                format!("gyro bias {:+.3}, {:+.3}, {:+.3} °/s off", b[0], b[1], b[2]),
            ));
        }
        if let Some(s) = self.gyro_scale {
            out.push((Correction::GyroScale, format!("gyro rates × {s:.4}")));
        }
        if let Some(c) = &self.clock {
            let p = c.pieces.first().copied().unwrap_or(ClockStep {
                from_s: 0.0,
                offset_ms: 0.0,
                ms_per_min: 0.0,
            });
            out.push((
                Correction::Clock,
                format!(
                    "gyro restamped: {:+.3} ms at the first frame, {:+.3} ms/min{}",
                    -p.offset_ms,
                    -p.ms_per_min,
                    if c.pieces.len() > 1 {
                        format!(", {} pieces", c.pieces.len())
                    } else {
                        String::new()
                    }
                ),
            ));
        }
        for (which, gain) in [(Correction::Ois, self.ois), (Correction::Ibis, self.ibis)] {
            if let Some(g) = gain {
                out.push((
                    which,
                    format!(
                        "{} record × {:.3}, {:+.2} ms later",
                        which.name().to_uppercase(),
                        g.scale,
                        g.lag_ms
                    ),
                ));
            }
        }
        if let Some(k) = self.lens_lag_frames {
            out.push((
                Correction::LensLagFrames,
                format!("lens data moved {k:+} frames"),
            ));
        }
        out
    }

    /// `self` without the corrections `left_out`.
    pub fn without(&self, left_out: &[Correction]) -> Self {
        let mut c = self.clone();
        for which in left_out {
            match which {
                Correction::Clock => c.clock = None,
                Correction::ImuOrientation => c.imu_orientation = None,
                Correction::ReadoutUs => c.readout_us = None,
                Correction::ReadoutDirection => c.readout_direction = None,
                Correction::GyroScale => c.gyro_scale = None,
                Correction::GyroBiasDps => c.gyro_bias_dps = None,
                Correction::Ois => c.ois = None,
                Correction::Ibis => c.ibis = None,
                Correction::LensLagFrames => c.lens_lag_frames = None,
            }
        }
        c
    }

    /// `self` with every field `over` sets taken from it.
    pub fn overridden_by(self, over: Corrections) -> Self {
        Self {
            clock: over.clock.or(self.clock),
            imu_orientation: over.imu_orientation.or(self.imu_orientation),
            readout_us: over.readout_us.or(self.readout_us),
            readout_direction: over.readout_direction.or(self.readout_direction),
            gyro_scale: over.gyro_scale.or(self.gyro_scale),
            gyro_bias_dps: over.gyro_bias_dps.or(self.gyro_bias_dps),
            ois: over.ois.or(self.ois),
            ibis: over.ibis.or(self.ibis),
            lens_lag_frames: over.lens_lag_frames.or(self.lens_lag_frames),
        }
    }
}

/// The correction a stabilizer fit calls for: its sign (or scale, when the
/// scale is measured and differs) and its lag when that differs.
fn gain_fix(g: &GainEstimate) -> Option<GainFix> {
    let scale = if g.scale_differs() {
        g.scale
    } else if g.sign_reversed() {
        -1.0
    } else {
        1.0
    };
    let lag_ms = if g.lag_differs() { g.lag_ms } else { 0.0 };
    (scale != 1.0 || lag_ms != 0.0).then_some(GainFix { scale, lag_ms })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clock_is_read_piece_by_piece() {
        let c = ClockFix {
            pieces: vec![
                ClockStep {
                    from_s: 0.0,
                    offset_ms: 1.0,
                    ms_per_min: 6.0,
                },
                ClockStep {
                    from_s: 30.0,
                    offset_ms: 10.0,
                    ms_per_min: 0.0,
                },
            ],
        };
        assert!((c.offset_ms_at(-1.0) - 0.9).abs() < 1e-12);
        assert!((c.offset_ms_at(10.0) - 2.0).abs() < 1e-12);
        assert!((c.offset_ms_at(45.0) - 10.0).abs() < 1e-12);
        assert!((ClockFix::linear(2.0, 300.0).offset_ms_at(60.0) - 20.0).abs() < 1e-9);
    }

    #[test]
    fn flags_override_what_a_report_found() {
        let found = Corrections {
            gyro_scale: Some(1.05),
            readout_us: Some(9000.0),
            ..Corrections::default()
        };
        let given = Corrections {
            gyro_scale: Some(1.0),
            ..Corrections::default()
        };
        let both = found.overridden_by(given);
        assert_eq!(both.gyro_scale, Some(1.0));
        assert_eq!(both.readout_us, Some(9000.0));
        assert!(!both.is_empty());
        assert!(Corrections::default().is_empty());
    }

    #[test]
    fn every_item_can_be_left_out_by_its_name() {
        let all = Corrections {
            clock: Some(ClockFix::linear(1.0, 10.0)),
            imu_orientation: Some("yXZ".into()),
            readout_us: Some(9000.0),
            readout_direction: Some("TopToBottom".into()),
            gyro_scale: Some(0.95),
            gyro_bias_dps: Some([0.1, 0.0, 0.0]),
            ois: Some(GainFix {
                scale: -1.0,
                lag_ms: 0.0,
            }),
            ibis: Some(GainFix {
                scale: 1.0,
                lag_ms: 2.0,
            }),
            lens_lag_frames: Some(2),
        };
        let items = all.items();
        assert_eq!(items.len(), 9);
        let names: Vec<Correction> = items.iter().map(|i| i.0).collect();
        assert!(all.without(&names).is_empty());
        let kept = all.without(&names[1..]);
        assert_eq!(kept.items().len(), 1);
        assert_eq!(kept.items()[0].0, names[0]);
    }

    #[test]
    fn a_report_written_as_json_reads_back() {
        let c = Corrections {
            clock: Some(ClockFix::linear(0.2, 300.0)),
            imu_orientation: Some("yXZ".into()),
            ois: Some(GainFix {
                scale: -1.0,
                lag_ms: 0.0,
            }),
            ..Corrections::default()
        };
        let text = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<Corrections>(&text).unwrap(), c);
        assert!(serde_json::from_str::<Corrections>(r#"{"gyro_scal": 1}"#).is_err());
    }
}
