//! The named set of ground-truth clips the optical checks are scored on: all 48
//! IMU axis mappings, readout/frame ratios from 0.2 to 1.0 with and without OIS,
//! and one clip per planted fault, plus the clean, still and single-axis clips
//! on which a check must say "not observable".

use std::path::Path;

use serde::Serialize;

use super::RenderConfig;
use super::output::{ClipError, VideoSettings, write_clip};
use crate::camera::axes::AxisMapping;
use crate::schema::header::clip_metadata::ReadoutDirection;
use crate::synth::faults::{Fault, Faults};
use crate::synth::motion::MotionPreset;

/// One clip of the suite.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// File stem, e.g. `axes-yXZ`.
    pub name: String,
    /// What it tests.
    pub about: String,
    /// How it is rendered.
    pub config: RenderConfig,
}

/// One written clip, for the manifest.
#[derive(Debug, Clone, Serialize)]
pub struct SuiteEntry {
    /// File stem.
    pub name: String,
    /// What it tests.
    pub about: String,
    /// The clip's file name.
    pub clip: String,
    /// Its truth JSON's file name.
    pub truth: String,
}

fn with(base: &RenderConfig, edit: impl FnOnce(&mut RenderConfig)) -> RenderConfig {
    let mut c = base.clone();
    edit(&mut c);
    c
}

fn faulted(base: &RenderConfig, faults: Vec<Fault>) -> RenderConfig {
    with(base, |c| {
        c.synth.faults = Faults::new(faults).unwrap_or_default();
    })
}

/// The suite's scenarios, each a variation of `base` (its size, length, lens and scene).
pub fn scenarios(base: &RenderConfig) -> Vec<Scenario> {
    let scenario = |name: String, about: String, config: RenderConfig| Scenario {
        name,
        about,
        config,
    };
    let mut out = vec![
        scenario(
            "clean".into(),
            "no fault: every optical check must pass".into(),
            base.clone(),
        ),
        scenario(
            "still".into(),
            "a still camera: offset, axes and readout are not observable".into(),
            with(base, |c| c.synth.motion = MotionPreset::Still),
        ),
        scenario(
            "pan".into(),
            "a pure pan about the vertical axis: only one axis is observable".into(),
            with(base, |c| {
                c.synth.motion = MotionPreset::ConstantRate {
                    rate_dps: [0.0, 40.0, 0.0],
                };
            }),
        ),
    ];
    for m in AxisMapping::all() {
        out.push(scenario(
            format!("axes-{m}"),
            format!("raw IMU axes mapped by {m} while the header says XYZ"),
            faulted(base, vec![Fault::ImuAxes(m)]),
        ));
    }
    let period_us = 1e6 / base.synth.fps;
    for ratio in [0.2, 0.4, 0.6, 0.8, 1.0] {
        for ois in [true, false] {
            let tag = if ois { "ois" } else { "no-ois" };
            out.push(scenario(
                format!("readout-{ratio:.1}-{tag}"),
                format!("true readout {ratio:.1} of the frame period, declared correctly, {tag}"),
                with(base, |c| {
                    c.synth.readout_us = ratio * period_us;
                    if !ois {
                        c.synth.ois_per_frame = 0;
                        c.synth.ibis_per_frame = 0;
                    }
                }),
            ));
        }
    }
    // (name, what it tests, faults, zoom)
    type FaultScenario = (&'static str, &'static str, Vec<Fault>, Option<(f64, f64)>);
    let faults: [FaultScenario; 15] = [
        (
            "offset-4ms",
            "gyro 4 ms late",
            vec![Fault::GyroOffsetMs(4.0)],
            None,
        ),
        (
            "drift-500ppm",
            "IMU clock 500 ppm fast (30 ms/min: 50 ppm, 3 ms/min, needs a clip of minutes)",
            vec![Fault::ClockDriftPpm(500.0)],
            None,
        ),
        (
            "gyro-scale",
            "gyro reads 5 % high",
            vec![Fault::GyroScale(1.05)],
            None,
        ),
        (
            "gyro-rad-s",
            "gyro written in rad/s",
            vec![Fault::GyroRadPerS],
            None,
        ),
        (
            "readout-declared-long",
            "declared readout 1.5× the true one",
            vec![Fault::ReadoutUs(base.synth.readout_us * 1.5)],
            None,
        ),
        (
            "readout-direction",
            "declared bottom-to-top, read top-to-bottom",
            vec![Fault::ReadoutDirection(ReadoutDirection::BottomToTop)],
            None,
        ),
        (
            "ois-sign",
            "OIS shifts with the wrong sign",
            vec![Fault::OisSign],
            None,
        ),
        (
            "ois-scale",
            "OIS shifts written half size",
            vec![Fault::OisScale(0.5)],
            None,
        ),
        ("ois-lag", "OIS 3 ms late", vec![Fault::OisLagMs(3.0)], None),
        (
            "ibis-sign",
            "IBIS with the wrong sign",
            vec![Fault::IbisSign],
            None,
        ),
        (
            "remapped-ois-reversed",
            "raw IMU axes mapped by yXZ and OIS shifts with the wrong sign: faults that mislead each other",
            vec![
                Fault::ImuAxes(AxisMapping::parse("yXZ").expect("yXZ is a mapping")),
                Fault::OisSign,
            ],
            None,
        ),
        (
            "remapped-ZXY-ois-reversed",
            "raw IMU axes mapped by ZXY and OIS shifts with the wrong sign: another pair that misleads",
            vec![
                Fault::ImuAxes(AxisMapping::parse("ZXY").expect("ZXY is a mapping")),
                Fault::OisSign,
            ],
            None,
        ),
        (
            "offset-readout",
            "gyro 4 ms late and the readout declared 1.5× the true one: both move the rows' times",
            vec![
                Fault::GyroOffsetMs(4.0),
                Fault::ReadoutUs(base.synth.readout_us * 1.5),
            ],
            None,
        ),
        (
            "drift-offset",
            "IMU clock 500 ppm fast and 4 ms late at the first frame",
            vec![Fault::ClockDriftPpm(500.0), Fault::GyroOffsetMs(4.0)],
            None,
        ),
        (
            "lens-lag",
            "lens data 3 frames behind a 1.0→1.4 zoom",
            vec![Fault::LensLagFrames(3)],
            Some((1.0, 1.4)),
        ),
    ];
    for (name, about, list, zoom) in faults {
        let mut config = faulted(base, list);
        if zoom.is_some() {
            config.synth.zoom = zoom;
        }
        out.push(scenario(name.into(), about.into(), config));
    }
    // Each clip its own seed (its motion and its noise): the errors over the
    // suite are then independent draws, as a σ's honesty needs.
    for (k, s) in out.iter_mut().enumerate() {
        s.config.synth.seed = base.synth.seed.wrapping_add(k as u64);
    }
    out
}

/// Writes every scenario into `dir` (`NAME.mp4`, `NAME.truth.json`) and
/// `manifest.json`; `progress(clip, clips, name)` before each clip.
pub fn write_suite(
    dir: &Path,
    base: &RenderConfig,
    video: VideoSettings,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<Vec<SuiteEntry>, ClipError> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |error| ClipError::Io { path, error }
    };
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let list = scenarios(base);
    let mut entries = Vec::with_capacity(list.len());
    for (i, s) in list.iter().enumerate() {
        progress(i, list.len(), &s.name);
        let clip = format!("{}.mp4", s.name);
        let truth = format!("{}.truth.json", s.name);
        write_clip(
            &s.config,
            &dir.join(&clip),
            Some(&dir.join(&truth)),
            video,
            &mut |_, _| {},
        )?;
        entries.push(SuiteEntry {
            name: s.name.clone(),
            about: s.about.clone(),
            clip,
            truth,
        });
    }
    let manifest = dir.join("manifest.json");
    let text = serde_json::to_string_pretty(&entries).unwrap_or_default();
    std::fs::write(&manifest, text).map_err(io(&manifest))?;
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_suite_covers_every_mapping_and_ratio_with_unique_names() {
        let list = scenarios(&RenderConfig::default());
        let names: std::collections::BTreeSet<&str> =
            list.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names.len(), list.len());
        assert_eq!(
            list.iter().filter(|s| s.name.starts_with("axes-")).count(),
            48
        );
        assert_eq!(
            list.iter()
                .filter(|s| s.name.starts_with("readout-0") || s.name.starts_with("readout-1"))
                .count(),
            10
        );
        assert!(names.contains("still") && names.contains("lens-lag"));
    }
}
