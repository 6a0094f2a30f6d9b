//! `gyrolens info`: a readable summary of a clip.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use gyrolens_core::clip::Clip;
use gyrolens_core::schema::header::clip_metadata::ReadoutDirection;
use gyrolens_core::streams::model_name;
use gyrolens_core::summary::ClipSummary;

use super::{finish, open_clip, output, written};
use crate::Failure;

/// Prints the summary as text or JSON.
pub fn run(file: &Path, json: bool) -> Result<(), Failure> {
    let clip = open_clip(file)?;
    let summary = ClipSummary::of(&clip);
    let mut out = output(None, &[])?;
    let text = if json {
        serde_json::to_string_pretty(&summary)? + "\n"
    } else {
        render(&clip, &summary)
    };
    written(out.write_all(text.as_bytes()))?;
    finish(out)
}

/// "3000 movie ticks from media time 1024" per edit; "empty" edits delay the track.
fn edits_text(edits: &[gyrolens_core::container::Edit]) -> String {
    let parts: Vec<String> = edits
        .iter()
        .map(|e| {
            if e.media_time < 0 {
                format!("empty for {} movie ticks", e.segment_duration)
            } else {
                format!(
                    "{} movie ticks from media time {} at rate {}",
                    e.segment_duration, e.media_time, e.media_rate
                )
            }
        })
        .collect();
    parts.join("; ")
}

fn opt_rate(rate: Option<f64>) -> String {
    rate.map_or_else(|| "-".to_owned(), |r| format!("{r:.3}"))
}

/// The text form of the summary.
fn render(clip: &Clip, s: &ClipSummary) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{} ({} bytes{})",
        s.file,
        s.file_size,
        if s.fragmented { ", fragmented" } else { "" }
    );
    if let Some(header) = clip.header() {
        if let Some(c) = &header.camera {
            let mut extra = Vec::new();
            if let Some(serial) = &c.camera_serial_number {
                extra.push(format!("serial {serial}"));
            }
            if let Some(fw) = &c.firmware_version {
                extra.push(format!("firmware {fw}"));
            }
            let _ = writeln!(
                o,
                "Camera      {} {}{}",
                c.camera_brand,
                c.camera_model,
                if extra.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", extra.join(", "))
                }
            );
            let _ = writeln!(o, "Lens        {} {}", c.lens_brand, c.lens_model);
            let crop = c
                .crop_factor
                .map_or(String::new(), |f| format!(", crop factor {f}"));
            let _ = writeln!(
                o,
                "Sensor      {}×{} px, pixel pitch {}×{} nm{crop}",
                c.sensor_pixel_width, c.sensor_pixel_height, c.pixel_pitch_x_nm, c.pixel_pitch_y_nm
            );
            let _ = writeln!(
                o,
                "IMU axes    orientation {}",
                c.imu_orientation.as_deref().unwrap_or("(unset: XYZ)")
            );
        }
        if let Some(c) = &header.clip {
            let _ = writeln!(
                o,
                "Clip        {}×{} px, {} fps recorded / {} sensor / {} file, {:.3} s, rotation {}°",
                c.frame_width,
                c.frame_height,
                c.record_frame_rate,
                c.sensor_frame_rate,
                c.file_frame_rate,
                c.duration_us / 1e6,
                c.rotation_degrees
            );
            let direction = ReadoutDirection::try_from(c.frame_readout_direction).map_or_else(
                |_| format!("unknown ({})", c.frame_readout_direction),
                |d| d.as_str_name().to_owned(),
            );
            let measured = s.measured_readout_us.map_or(String::new(), |m| {
                format!(", measured end − start {m:.1} µs")
            });
            let _ = writeln!(
                o,
                "Readout     {} µs, {direction}{measured}",
                c.frame_readout_time_us
            );
            let _ = writeln!(o, "IMU rate    declared {} Hz", c.imu_sample_rate);
        }
    } else {
        let _ = writeln!(o, "Header      none: no sample carries a header");
    }
    if let Some(lens) = clip.frame(0).and_then(|f| f.lens.first()) {
        let model = model_name(lens.distortion.as_ref());
        let coeffs = lens
            .distortion
            .as_ref()
            .map(|d| gyrolens_core::lens::coefficients(d).to_vec())
            .unwrap_or_default();
        let k = &lens.camera_intrinsic_matrix;
        let intrinsics = if k.len() == 9 {
            format!(", fx {} fy {} cx {} cy {} px", k[0], k[4], k[2], k[5])
        } else {
            format!(", intrinsic matrix has {} values", k.len())
        };
        let focal = lens
            .focal_length_mm
            .map_or(String::new(), |f| format!(", {f} mm"));
        let _ = writeln!(o, "Lens model  {model} {coeffs:?}{intrinsics}{focal}");
    }
    let t = &s.telemetry;
    let _ = writeln!(
        o,
        "Telemetry   track {}, {}/{} \"{}\", {} samples, {} bytes, timescale {}",
        t.track_id, t.handler, t.sample_entry, t.handler_name, t.samples, t.bytes, t.timescale
    );
    let _ = writeln!(o, "            found by {}", t.found_by);
    if let Some(imported) = &clip.imported {
        let _ = writeln!(
            o,
            "Source      {} telemetry ({} camera settings named); {}",
            imported.format,
            imported.settings.len(),
            imported.provenance.join("; ")
        );
    }
    if let Some(recovery) = &s.recovery {
        let _ = writeln!(o, "Recovered   {}", recovery.describe());
    }
    if !t.edits.is_empty() {
        let _ = writeln!(o, "            edit list: {}", edits_text(&t.edits));
    }
    if !t.other_candidates.is_empty() {
        let _ = writeln!(
            o,
            "            other telemetry-like tracks: {:?}",
            t.other_candidates
        );
    }
    match &s.video {
        Some(v) => {
            let _ = writeln!(
                o,
                "Video       track {}, {} {}×{}, {} frames, {} fps, {:.3} s",
                v.track_id,
                v.codec,
                v.width,
                v.height,
                v.frames,
                opt_rate(v.frame_rate),
                v.duration_us / 1e6
            );
            if !v.edits.is_empty() {
                let _ = writeln!(o, "            edit list: {}", edits_text(&v.edits));
            }
        }
        None => {
            let _ = writeln!(o, "Video       none");
        }
    }
    let range = s
        .time_range_us
        .map_or(String::new(), |(a, b)| format!(", {a:.0} → {b:.0} µs"));
    let _ = writeln!(
        o,
        "Frames      {}{range}, measured {} fps",
        s.frames,
        opt_rate(s.measured_frame_rate)
    );
    let _ = writeln!(
        o,
        "Streams     {:<12} {:>9} {:>8} {:>12} {:>10}",
        "name", "samples", "frames", "rate (Hz)", "no stamp"
    );
    for st in &s.streams {
        if st.count == 0 {
            let _ = writeln!(o, "            {:<12} {:>9}", st.name, "absent");
        } else {
            let rate = st
                .measured_rate_hz
                .map_or_else(|| "-".to_owned(), |r| format!("{r:.1}"));
            let _ = writeln!(
                o,
                "            {:<12} {:>9} {:>8} {:>12} {:>10}",
                st.name, st.count, st.frames_with_samples, rate, st.without_timestamp
            );
        }
    }
    if s.decode_errors.is_empty() {
        let _ = writeln!(o, "Decode      all {} samples decoded", t.samples);
    } else {
        let _ = writeln!(
            o,
            "Decode      {} of {} samples failed:",
            s.decode_errors.len(),
            t.samples
        );
        for e in s.decode_errors.iter().take(10) {
            let _ = writeln!(
                o,
                "            sample {} at offset {} ({} bytes): {}",
                e.index, e.offset, e.size, e.message
            );
        }
        if s.decode_errors.len() > 10 {
            let _ = writeln!(o, "            … and {} more", s.decode_errors.len() - 10);
        }
    }
    if !s.container_problems.is_empty() {
        let _ = writeln!(o, "Container   {} problems:", s.container_problems.len());
        for p in &s.container_problems {
            let _ = writeln!(
                o,
                "            {} at offset {}: {}",
                p.path, p.offset, p.message
            );
        }
    }
    o
}
