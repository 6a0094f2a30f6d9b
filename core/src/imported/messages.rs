//! A camera's own telemetry laid out as the Gyroflow protobuf: one `Main`
//! per video frame, the header in the first, each frame's IMU readings (those
//! from its start to the next frame's), its exposure, and its timestamps on the
//! telemetry's clock (the movie's). What the camera does not record is left
//! unset, and said: the conversion invents nothing.

use super::read::CameraTelemetry;
use crate::camera::timing::median_step;
use crate::schema::header::clip_metadata::ReadoutDirection;
use crate::schema::header::{CameraMetadata, ClipMetadata};
use crate::schema::{FrameMetadata, Header, ImuData, Main};

/// The magic string every message starts with.
const MAGIC_STRING: &str = "GyroflowProtobuf";

/// The frame rate a log without video is cut into frames at, fps.
pub const LOG_FRAME_RATE: f64 = 30.0;

/// The frames the messages are laid out on.
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    /// Each frame's start on the telemetry's clock, µs (the video's
    /// presentation times; for a log without video, frames at [`LOG_FRAME_RATE`]).
    pub starts_us: Vec<f64>,
    /// The frames' size, px (0 × 0 without video).
    pub size: (u32, u32),
}

impl Frames {
    /// Frames at [`LOG_FRAME_RATE`] over the telemetry's span.
    pub fn for_log(telemetry: &CameraTelemetry) -> Self {
        let end = telemetry.imu.last().map_or(0.0, |r| r.time_us);
        let step = 1e6 / LOG_FRAME_RATE;
        let count = ((end / step).floor() as usize + 1).min(10_000_000);
        Self {
            starts_us: (0..count).map(|i| i as f64 * step).collect(),
            size: (0, 0),
        }
    }
}

/// The messages: one per frame of `frames`; `readout_us` the readout time
/// to declare (the camera's own when it records one).
pub fn messages(
    telemetry: &CameraTelemetry,
    frames: &Frames,
    readout_us: Option<f64>,
) -> Vec<Main> {
    let period = median_step(&frames.starts_us).unwrap_or(1e6 / LOG_FRAME_RATE);
    let readout = readout_us.or(telemetry.readout_us);
    let imu_rate = median_step(
        &telemetry
            .imu
            .iter()
            .map(|r| r.time_us)
            .collect::<Vec<f64>>(),
    )
    .map_or(0, |us| (1e6 / us).round() as u32);
    let header = Header {
        camera: Some(CameraMetadata {
            camera_brand: telemetry.format.clone(),
            camera_model: telemetry.model.clone().unwrap_or_default(),
            firmware_version: telemetry
                .setting("FMWR")
                .map(str::to_owned),
            camera_serial_number: telemetry.setting("CASN").map(str::to_owned),
            // telemetry-parser's readings are already in Gyroflow's body frame.
            imu_orientation: Some("XYZ".into()),
            additional_data: Some(
                serde_json::json!({
                    "converted_by": format!("gyrolens {}", env!("CARGO_PKG_VERSION")),
                    "source_format": telemetry.format,
                    "settings": telemetry.settings.iter().map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone()))).collect::<serde_json::Map<_, _>>(),
                })
                .to_string(),
            ),
            ..CameraMetadata::default()
        }),
        clip: Some(ClipMetadata {
            frame_width: frames.size.0,
            frame_height: frames.size.1,
            duration_us: frames.starts_us.len() as f64 * period,
            record_frame_rate: (1e6 / period) as f32,
            sensor_frame_rate: (1e6 / period) as f32,
            file_frame_rate: (1e6 / period) as f32,
            imu_sample_rate: imu_rate,
            pixel_aspect_ratio: 1.0,
            frame_readout_time_us: readout.unwrap_or(0.0),
            frame_readout_direction: ReadoutDirection::TopToBottom as i32,
            ..ClipMetadata::default()
        }),
    };
    let mut next = 0;
    let last = frames.starts_us.len().saturating_sub(1);
    frames
        .starts_us
        .iter()
        .enumerate()
        .map(|(i, &start)| {
            let until = if i == last {
                f64::INFINITY
            } else {
                frames.starts_us[i + 1]
            };
            let mut imu = Vec::new();
            while next < telemetry.imu.len() && telemetry.imu[next].time_us < until {
                let r = &telemetry.imu[next];
                let a = r.accel_mps2.unwrap_or([f64::NAN; 3]);
                imu.push(ImuData {
                    sample_timestamp_us: Some(r.time_us),
                    gyroscope_x: r.gyro_dps[0] as f32,
                    gyroscope_y: r.gyro_dps[1] as f32,
                    gyroscope_z: r.gyro_dps[2] as f32,
                    accelerometer_x: a[0] as f32,
                    accelerometer_y: a[1] as f32,
                    accelerometer_z: a[2] as f32,
                    magnetometer_x: r.mag_ut.map(|m| m[0] as f32),
                    magnetometer_y: r.mag_ut.map(|m| m[1] as f32),
                    magnetometer_z: r.mag_ut.map(|m| m[2] as f32),
                });
                next += 1;
            }
            let exposure = nearest(&telemetry.exposures, start + period / 2.0, period);
            Main {
                magic_string: MAGIC_STRING.into(),
                protocol_version: 1,
                header: (i == 0).then(|| header.clone()),
                frame: Some(FrameMetadata {
                    start_timestamp_us: start,
                    end_timestamp_us: start + readout.unwrap_or(0.0),
                    frame_number: i as u32 + 1,
                    exposure_time_us: exposure,
                    imu,
                    ..FrameMetadata::default()
                }),
            }
        })
        .collect()
}

/// The value of `samples` (time, value) nearest `t`, when one lies within `within`.
fn nearest(samples: &[(f64, f64)], t: f64, within: f64) -> Option<f64> {
    let k = samples.partition_point(|s| s.0 < t);
    [k.checked_sub(1), Some(k)]
        .into_iter()
        .flatten()
        .filter_map(|k| samples.get(k))
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
        .filter(|s| (s.0 - t).abs() <= within)
        .map(|s| s.1)
}

#[cfg(test)]
mod tests {
    use super::super::read::ImuReading;
    use super::*;

    #[test]
    fn every_reading_goes_to_the_frame_it_falls_in_and_nothing_is_invented() {
        let telemetry = CameraTelemetry {
            format: "GoPro".into(),
            model: Some("HERO5 Black".into()),
            imu: (0..100)
                .map(|i| ImuReading {
                    time_us: f64::from(i) * 2500.0,
                    gyro_dps: [1.0, 2.0, 3.0],
                    accel_mps2: (i % 2 == 0).then_some([9.8, 0.0, 0.0]),
                    mag_ut: None,
                })
                .collect(),
            readout_us: None,
            exposures: vec![(16_000.0, 4870.0)],
            settings: vec![("VFOV".into(), "W".into())],
            provenance: Vec::new(),
        };
        let frames = Frames {
            starts_us: (0..8).map(|i| f64::from(i) * 33_366.7).collect(),
            size: (854, 480),
        };
        let m = messages(&telemetry, &frames, None);
        assert_eq!(m.len(), 8);
        let counted: usize = m.iter().map(|m| m.frame.as_ref().unwrap().imu.len()).sum();
        assert_eq!(counted, 100, "every reading placed once");
        let first = m[0].frame.as_ref().unwrap();
        assert!(
            first
                .imu
                .iter()
                .all(|s| s.sample_timestamp_us.unwrap() < 33_366.7)
        );
        assert_eq!(
            first.end_timestamp_us, first.start_timestamp_us,
            "no readout recorded"
        );
        assert_eq!(first.exposure_time_us, Some(4870.0));
        assert_eq!(m[3].frame.as_ref().unwrap().exposure_time_us, None);
        let h = m[0].header.as_ref().unwrap();
        assert_eq!(h.clip.as_ref().unwrap().frame_width, 854);
        assert_eq!(h.camera.as_ref().unwrap().camera_model, "HERO5 Black");
        assert!(m[1].header.is_none());
        // An accelerometer reading the camera did not make is NaN, not zero.
        assert!(first.imu[1].accelerometer_x.is_nan());
    }
}
