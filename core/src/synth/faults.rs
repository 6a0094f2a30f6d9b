//! Faults planted in synthetic telemetry: each changes what the camera *writes*
//! while the truth (and so the rendered pixels) stays the same. They are the
//! firmware bugs the optical check must find.

use std::fmt;

use crate::camera::axes::AxisMapping;
use crate::schema::header::clip_metadata::ReadoutDirection;

/// One planted fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// The IMU clock is late: a motion at true time t is stamped t + ms (IMU and quaternions).
    GyroOffsetMs(f64),
    /// The IMU clock runs fast by this many ppm from the first frame on.
    ClockDriftPpm(f64),
    /// The IMU clock steps by `ms` (later if positive) `at_s` seconds after the
    /// first frame, as a clock that is reset or resynchronised does.
    ClockStep {
        /// The step, ms.
        ms: f64,
        /// When, seconds after the first frame.
        at_s: f64,
    },
    /// The IMU is mounted so that this orientation string, not the declared one,
    /// maps its raw axes to the body (raw gyro, accelerometer and magnetometer remapped).
    ImuAxes(AxisMapping),
    /// The header declares this `imu_orientation` while the data is in body axes.
    ImuOrientation(AxisMapping),
    /// The gyro reads this factor too much.
    GyroScale(f64),
    /// The gyro is written in rad/s instead of deg/s.
    GyroRadPerS,
    /// The declared readout time (header and `end_timestamp_us − start_timestamp_us`), µs.
    ReadoutUs(f64),
    /// The declared readout direction.
    ReadoutDirection(ReadoutDirection),
    /// OIS shifts are written with the wrong sign.
    OisSign,
    /// OIS shifts are written this factor too large.
    OisScale(f64),
    /// OIS values lag: the value stamped t is the true one of t − ms.
    OisLagMs(f64),
    /// IBIS shifts (and roll) are written with the wrong sign.
    IbisSign,
    /// Lens data lags the truth by this many frames (visible during a zoom).
    LensLagFrames(u32),
    /// This many IMU samples are missing (at seeded random places).
    DropImu(u32),
}

/// Why a fault flag is not understood.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("fault {flag:?}: {reason}")]
pub struct BadFault {
    /// The flag as given.
    pub flag: String,
    /// What is wrong with it.
    pub reason: String,
}

/// The names of every fault, with the value each takes, for help texts.
pub const FAULT_NAMES: &str = "gyro_offset_ms=MS, clock_drift_ppm=PPM, clock_step_ms=MS@S, \
imu_axes=STRING, \
imu_orientation=STRING, gyro_scale=FACTOR, gyro_rad_s, readout_us=US, \
readout_direction=TopToBottom|BottomToTop|LeftToRight|RightToLeft, ois_sign, ois_scale=FACTOR, \
ois_lag_ms=MS, ibis_sign, lens_lag_frames=N, drop_imu=N";

fn direction_named(s: &str) -> Option<ReadoutDirection> {
    [
        ReadoutDirection::TopToBottom,
        ReadoutDirection::BottomToTop,
        ReadoutDirection::LeftToRight,
        ReadoutDirection::RightToLeft,
    ]
    .into_iter()
    .find(|d| d.as_str_name().eq_ignore_ascii_case(s))
}

impl Fault {
    /// Parses `NAME=VALUE` (or `NAME` for the sign and unit faults).
    pub fn parse(flag: &str) -> Result<Self, BadFault> {
        let bad = |reason: String| BadFault {
            flag: flag.to_string(),
            reason,
        };
        let (name, value) = match flag.split_once('=') {
            Some((n, v)) => (n.trim(), Some(v.trim())),
            None => (flag.trim(), None),
        };
        let number = || -> Result<f64, BadFault> {
            let v = value.ok_or_else(|| bad(format!("{name} takes a value ({name}=…)")))?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(format!("{v:?} is not a number")))
        };
        let count = || -> Result<u32, BadFault> {
            let v = value.ok_or_else(|| bad(format!("{name} takes a count ({name}=N)")))?;
            v.parse::<u32>()
                .map_err(|_| bad(format!("{v:?} is not a whole number")))
        };
        let mapping = || -> Result<AxisMapping, BadFault> {
            let v = value.ok_or_else(|| bad(format!("{name} takes an orientation string")))?;
            AxisMapping::parse(v).map_err(|e| bad(e.to_string()))
        };
        let flag_only = |f: Fault| match value {
            None | Some("1") | Some("true") | Some("-1") | Some("flip") => Ok(f),
            Some(v) => Err(bad(format!("{name} takes no value, got {v:?}"))),
        };
        let fault = match name {
            "gyro_offset_ms" => Fault::GyroOffsetMs(number()?),
            "clock_drift_ppm" => Fault::ClockDriftPpm(number()?),
            "clock_step_ms" => {
                let v = value.unwrap_or_default();
                let parsed = v.split_once('@').and_then(|(ms, at)| {
                    let ms = ms.trim().parse::<f64>().ok().filter(|x| x.is_finite())?;
                    let at_s = at.trim().parse::<f64>().ok().filter(|x| x.is_finite())?;
                    Some(Fault::ClockStep { ms, at_s })
                });
                parsed.ok_or_else(|| {
                    bad(format!(
                        "{name} takes the step and when (clock_step_ms=MS@SECONDS), got {v:?}"
                    ))
                })?
            }
            "imu_axes" => Fault::ImuAxes(mapping()?),
            "imu_orientation" => Fault::ImuOrientation(mapping()?),
            "gyro_scale" => Fault::GyroScale(number()?),
            "gyro_rad_s" => flag_only(Fault::GyroRadPerS)?,
            "readout_us" => {
                let v = number()?;
                if v < 0.0 {
                    return Err(bad("a readout time is not negative".into()));
                }
                Fault::ReadoutUs(v)
            }
            "readout_direction" => {
                let v = value.unwrap_or_default();
                Fault::ReadoutDirection(direction_named(v).ok_or_else(|| {
                    bad(format!(
                        "{v:?} is not TopToBottom, BottomToTop, LeftToRight or RightToLeft"
                    ))
                })?)
            }
            "ois_sign" => flag_only(Fault::OisSign)?,
            "ois_scale" => Fault::OisScale(number()?),
            "ois_lag_ms" => Fault::OisLagMs(number()?),
            "ibis_sign" => flag_only(Fault::IbisSign)?,
            "lens_lag_frames" => Fault::LensLagFrames(count()?),
            "drop_imu" => Fault::DropImu(count()?),
            _ => return Err(bad(format!("unknown fault; the faults are {FAULT_NAMES}"))),
        };
        Ok(fault)
    }

    /// The flag's name.
    pub fn name(&self) -> &'static str {
        match self {
            Fault::GyroOffsetMs(_) => "gyro_offset_ms",
            Fault::ClockDriftPpm(_) => "clock_drift_ppm",
            Fault::ClockStep { .. } => "clock_step_ms",
            Fault::ImuAxes(_) => "imu_axes",
            Fault::ImuOrientation(_) => "imu_orientation",
            Fault::GyroScale(_) => "gyro_scale",
            Fault::GyroRadPerS => "gyro_rad_s",
            Fault::ReadoutUs(_) => "readout_us",
            Fault::ReadoutDirection(_) => "readout_direction",
            Fault::OisSign => "ois_sign",
            Fault::OisScale(_) => "ois_scale",
            Fault::OisLagMs(_) => "ois_lag_ms",
            Fault::IbisSign => "ibis_sign",
            Fault::LensLagFrames(_) => "lens_lag_frames",
            Fault::DropImu(_) => "drop_imu",
        }
    }

    /// The telemetry fields the fault changes, as proto field paths.
    pub fn changes(&self) -> &'static str {
        match self {
            Fault::GyroOffsetMs(_) | Fault::ClockDriftPpm(_) | Fault::ClockStep { .. } => {
                "frame.imu[].sample_timestamp_us and frame.quaternions[].sample_timestamp_us (the IMU clock); the values are the truth at the true time"
            }
            Fault::ImuAxes(_) => {
                "frame.imu[].gyroscope_*, accelerometer_*, magnetometer_* (raw axes remapped)"
            }
            Fault::ImuOrientation(_) => "header.camera.imu_orientation",
            Fault::GyroScale(_) | Fault::GyroRadPerS => "frame.imu[].gyroscope_*",
            Fault::ReadoutUs(_) => "header.clip.frame_readout_time_us and frame.end_timestamp_us",
            Fault::ReadoutDirection(_) => "header.clip.frame_readout_direction",
            Fault::OisSign | Fault::OisScale(_) | Fault::OisLagMs(_) => "frame.ois[].shift_*_nm",
            Fault::IbisSign => "frame.ibis[].shift_*_nm and frame.ibis[].roll_angle_degrees",
            Fault::LensLagFrames(_) => "frame.lens[] (intrinsics and focal length)",
            Fault::DropImu(_) => "frame.imu[] (samples removed)",
        }
    }

    /// The flag's value as text (empty for the flags that take none).
    pub fn value_text(&self) -> String {
        match self {
            Fault::GyroOffsetMs(v)
            | Fault::ClockDriftPpm(v)
            | Fault::GyroScale(v)
            | Fault::ReadoutUs(v)
            | Fault::OisScale(v)
            | Fault::OisLagMs(v) => v.to_string(),
            Fault::ClockStep { ms, at_s } => format!("{ms}@{at_s}"),
            Fault::ImuAxes(m) | Fault::ImuOrientation(m) => m.to_string(),
            Fault::ReadoutDirection(d) => d.as_str_name().to_string(),
            Fault::LensLagFrames(n) | Fault::DropImu(n) => n.to_string(),
            Fault::GyroRadPerS | Fault::OisSign | Fault::IbisSign => String::new(),
        }
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.value_text().as_str() {
            "" => write!(f, "{}", self.name()),
            v => write!(f, "{}={v}", self.name()),
        }
    }
}

/// The faults of a clip, at most one of each kind.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults(Vec<Fault>);

impl Faults {
    /// The faults, refusing two of the same kind.
    pub fn new(faults: Vec<Fault>) -> Result<Self, BadFault> {
        for (i, f) in faults.iter().enumerate() {
            if faults[..i].iter().any(|g| g.name() == f.name()) {
                return Err(BadFault {
                    flag: f.to_string(),
                    reason: "given twice".into(),
                });
            }
        }
        Ok(Self(faults))
    }

    /// Every fault.
    pub fn list(&self) -> &[Fault] {
        &self.0
    }

    fn find<T>(&self, pick: impl Fn(&Fault) -> Option<T>) -> Option<T> {
        self.0.iter().find_map(pick)
    }

    /// IMU clock offset, µs.
    pub fn imu_offset_us(&self) -> f64 {
        self.find(|f| match f {
            Fault::GyroOffsetMs(ms) => Some(ms * 1e3),
            _ => None,
        })
        .unwrap_or(0.0)
    }

    /// IMU clock drift, a fraction (ppm × 1e-6).
    pub fn imu_drift(&self) -> f64 {
        self.find(|f| match f {
            Fault::ClockDriftPpm(ppm) => Some(ppm * 1e-6),
            _ => None,
        })
        .unwrap_or(0.0)
    }

    /// The IMU clock's step, if any: (µs, seconds after the first frame).
    pub fn imu_step(&self) -> Option<(f64, f64)> {
        self.find(|f| match f {
            Fault::ClockStep { ms, at_s } => Some((ms * 1e3, *at_s)),
            _ => None,
        })
    }

    /// The mapping the raw IMU data needs (identity unless remapped).
    pub fn imu_axes(&self) -> AxisMapping {
        self.find(|f| match f {
            Fault::ImuAxes(m) => Some(*m),
            _ => None,
        })
        .unwrap_or(AxisMapping::IDENTITY)
    }

    /// The orientation string the header declares.
    pub fn declared_orientation(&self) -> AxisMapping {
        self.find(|f| match f {
            Fault::ImuOrientation(m) => Some(*m),
            _ => None,
        })
        .unwrap_or(AxisMapping::IDENTITY)
    }

    /// The factor the gyro is written with (scale, and rad/s).
    pub fn gyro_factor(&self) -> f64 {
        let scale = self
            .find(|f| match f {
                Fault::GyroScale(s) => Some(*s),
                _ => None,
            })
            .unwrap_or(1.0);
        let unit = if self.0.contains(&Fault::GyroRadPerS) {
            1f64.to_radians()
        } else {
            1.0
        };
        scale * unit
    }

    /// The declared readout time, if faulted, µs.
    pub fn readout_us(&self) -> Option<f64> {
        self.find(|f| match f {
            Fault::ReadoutUs(v) => Some(*v),
            _ => None,
        })
    }

    /// The declared readout direction, if faulted.
    pub fn readout_direction(&self) -> Option<ReadoutDirection> {
        self.find(|f| match f {
            Fault::ReadoutDirection(d) => Some(*d),
            _ => None,
        })
    }

    /// The factor OIS shifts are written with (sign and scale).
    pub fn ois_factor(&self) -> f64 {
        let scale = self
            .find(|f| match f {
                Fault::OisScale(s) => Some(*s),
                _ => None,
            })
            .unwrap_or(1.0);
        if self.0.contains(&Fault::OisSign) {
            -scale
        } else {
            scale
        }
    }

    /// OIS lag, µs.
    pub fn ois_lag_us(&self) -> f64 {
        self.find(|f| match f {
            Fault::OisLagMs(ms) => Some(ms * 1e3),
            _ => None,
        })
        .unwrap_or(0.0)
    }

    /// The factor IBIS shifts and roll are written with.
    pub fn ibis_factor(&self) -> f64 {
        if self.0.contains(&Fault::IbisSign) {
            -1.0
        } else {
            1.0
        }
    }

    /// Lens-data lag, frames.
    pub fn lens_lag_frames(&self) -> usize {
        self.find(|f| match f {
            Fault::LensLagFrames(n) => Some(*n as usize),
            _ => None,
        })
        .unwrap_or(0)
    }

    /// IMU samples to drop.
    pub fn dropped_imu(&self) -> usize {
        self.find(|f| match f {
            Fault::DropImu(n) => Some(*n as usize),
            _ => None,
        })
        .unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_fault_parses_and_prints_back() {
        for flag in [
            "gyro_offset_ms=4",
            "clock_drift_ppm=-50",
            "clock_step_ms=6@20",
            "clock_step_ms=-1.5@2.25",
            "imu_axes=yXZ",
            "imu_orientation=Xyz",
            "gyro_scale=1.05",
            "gyro_rad_s",
            "readout_us=12000",
            "readout_direction=BottomToTop",
            "ois_sign",
            "ois_scale=0.5",
            "ois_lag_ms=3",
            "ibis_sign",
            "lens_lag_frames=3",
            "drop_imu=20",
        ] {
            let f = Fault::parse(flag).unwrap();
            assert_eq!(f.to_string(), flag);
            assert_eq!(Fault::parse(&f.to_string()), Ok(f));
        }
    }

    #[test]
    fn bad_flags_say_what_is_wrong() {
        let e = Fault::parse("gyro_offset_ms").unwrap_err();
        assert!(e.reason.contains("takes a value"), "{e}");
        let e = Fault::parse("imu_axes=XXZ").unwrap_err();
        assert!(e.reason.contains("not an IMU orientation"), "{e}");
        let e = Fault::parse("gyro_late=3").unwrap_err();
        assert!(e.reason.contains("gyro_offset_ms=MS"), "{e}");
        assert!(Fault::parse("readout_direction=Up").is_err());
        assert!(Fault::parse("ois_sign=2").is_err());
        let twice = vec![Fault::OisSign, Fault::OisSign];
        assert!(Faults::new(twice).is_err());
    }

    #[test]
    fn the_factors_combine_sign_scale_and_unit() {
        let f = Faults::new(vec![
            Fault::OisSign,
            Fault::OisScale(0.5),
            Fault::GyroRadPerS,
            Fault::GyroScale(2.0),
        ])
        .unwrap();
        assert_eq!(f.ois_factor(), -0.5);
        assert!((f.gyro_factor() - 2.0 * std::f64::consts::PI / 180.0).abs() < 1e-15);
        assert_eq!(Faults::default().gyro_factor(), 1.0);
    }
}
