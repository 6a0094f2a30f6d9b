//! CSV: one stream per file, a header row with units in the column names,
//! then one row per sample with its 1-based video frame.

use std::io::{self, Write};

use super::floats::push_display;
use super::selection::Selection;
use crate::clip::Clip;
use crate::schema::FrameMetadata;
use crate::streams::Streams;

/// Which stream a CSV export holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CsvStream {
    /// Raw IMU.
    Imu,
    /// Fused quaternions.
    Quaternions,
    /// Lens OIS.
    Ois,
    /// IBIS.
    Ibis,
    /// GPS fixes.
    Gps,
    /// Electronic stabilization entries.
    Eis,
    /// Lens entries: focal length, aperture, focus, intrinsics, model.
    Lens,
    /// One row per frame: timestamps and camera settings.
    Frames,
}

/// One CSV row in a buffer reused for every row; absent values (NaN) are
/// empty cells, and each number is printed at its own precision (an f32 field
/// never shows f64 noise digits), exactly as `Display` prints it.
struct Row<'a>(&'a mut Vec<u8>);

impl<'a> Row<'a> {
    fn new(buf: &'a mut Vec<u8>) -> Self {
        buf.clear();
        Row(buf)
    }

    fn sep(&mut self) {
        if !self.0.is_empty() {
            self.0.push(b',');
        }
    }

    fn f32(mut self, v: f32) -> Self {
        self.sep();
        if !v.is_nan() {
            push_display(self.0, v);
        }
        self
    }

    fn f64(mut self, v: f64) -> Self {
        self.sep();
        if !v.is_nan() {
            push_display(self.0, v);
        }
        self
    }

    fn f32s(self, values: &[f32]) -> Self {
        values.iter().fold(self, |row, &v| row.f32(v))
    }

    fn int(mut self, v: impl std::fmt::Display) -> Self {
        self.sep();
        let _ = write!(self.0, "{v}");
        self
    }

    /// A word (never holding a comma or a quote).
    fn text(mut self, v: &str) -> Self {
        self.sep();
        self.0.extend_from_slice(v.as_bytes());
        self
    }

    /// The GPS fields the stream does not hold: the fix type, the accuracies
    /// and the velocity (empty cells where absent).
    fn gps_detail(self, g: Option<&crate::schema::GpsData>) -> Self {
        let f = |v: Option<f32>| v.unwrap_or(f32::NAN);
        let Some(g) = g else {
            return (0..7).fold(self, |r, _| r.f32(f32::NAN));
        };
        let fix = g
            .fix_type
            .and_then(|v| crate::schema::gps_data::FixType::try_from(v).ok())
            .map_or("", |t| t.as_str_name());
        self.text(fix)
            .f32(f(g.horizontal_accuracy_m))
            .f32(f(g.vertical_accuracy_m))
            .f32(f(g.speed_accuracy_mps))
            .f32(f(g.velocity_east_mps))
            .f32(f(g.velocity_north_mps))
            .f32(f(g.velocity_up_mps))
    }

    fn write(self, out: &mut dyn Write) -> io::Result<()> {
        self.0.push(b'\n');
        out.write_all(self.0)
    }
}

/// The row's first cells: the 1-based video frame, the time and whether it was given.
fn lead(buf: &mut Vec<u8>, video_frame: usize, t: f64, given: bool) -> Row<'_> {
    Row::new(buf)
        .int(video_frame + 1)
        .f64(t)
        .int(u8::from(given))
}

/// Writes one stream as CSV: a header row with units, then one row per sample.
/// `frame` is the 1-based video frame the sample came from (its telemetry
/// sample's place in the track, so an undecodable sample shifts nothing); `timestamp_given` is 0
/// when the entry had no `sample_timestamp_us` and its time is the frame's middle.
pub fn write_csv(clip: &Clip, stream: CsvStream, out: &mut dyn Write) -> io::Result<()> {
    write_csv_range(clip, stream, None, out)
}

/// Like [`write_csv`], keeping only the samples (frames: by start time) inside
/// `range` (camera-clock µs, inclusive) — what the app exports as "visible data".
pub fn write_csv_range(
    clip: &Clip,
    stream: CsvStream,
    range: Option<(f64, f64)>,
    out: &mut dyn Write,
) -> io::Result<()> {
    let selection = Selection {
        frames: None,
        time_us: range,
    };
    write_csv_selected(clip, stream, &selection, out)
}

/// Like [`write_csv`], keeping only the samples `selection` keeps.
pub fn write_csv_selected(
    clip: &Clip,
    stream: CsvStream,
    selection: &Selection,
    out: &mut dyn Write,
) -> io::Result<()> {
    write_csv_header(stream, out)?;
    write_csv_rows(&CsvFrames::of_clip(clip), stream, selection, out)
}

/// The frames rows are made from: their streams, and for each frame (by its
/// index in the streams) its video frame, metadata and video time. A whole
/// clip is one; an export that streams makes one per run of samples.
pub struct CsvFrames<'a> {
    /// The frames' streams.
    pub streams: &'a Streams,
    /// Each frame, in the streams' order.
    pub frames: Vec<CsvFrame<'a>>,
}

/// One frame of [`CsvFrames`].
pub struct CsvFrame<'a> {
    /// The video frame it belongs to (0-based): its sample's place in the track.
    pub video_frame: usize,
    /// Its metadata.
    pub metadata: &'a FrameMetadata,
    /// The presentation time of the video frame of its index, µs.
    pub video_time_us: Option<f64>,
}

impl<'a> CsvFrames<'a> {
    /// The frames of a whole clip.
    pub fn of_clip(clip: &'a Clip) -> Self {
        let frames = clip
            .frames
            .iter()
            .enumerate()
            .filter_map(|(n, f)| {
                Some(CsvFrame {
                    // The video frame a sample belongs to (0-based), not its
                    // place among the frames that decoded.
                    video_frame: clip.video_frame(n).unwrap_or(n),
                    metadata: clip.frame(n)?,
                    video_time_us: f.video_time_us,
                })
            })
            .collect();
        Self {
            streams: &clip.streams,
            frames,
        }
    }
}

/// The header row of `stream`, with units.
pub fn write_csv_header(stream: CsvStream, out: &mut dyn Write) -> io::Result<()> {
    let header = match stream {
        CsvStream::Imu => {
            "frame,time_us,timestamp_given,gyro_x_dps,gyro_y_dps,gyro_z_dps,accel_x_mps2,accel_y_mps2,accel_z_mps2,mag_x_ut,mag_y_ut,mag_z_ut"
        }
        CsvStream::Quaternions => "frame,time_us,timestamp_given,w,x,y,z",
        CsvStream::Ois => "frame,time_us,timestamp_given,shift_x_nm,shift_y_nm",
        CsvStream::Ibis => "frame,time_us,timestamp_given,shift_x_nm,shift_y_nm,roll_deg",
        CsvStream::Gps => {
            "frame,time_us,timestamp_given,latitude_deg,longitude_deg,altitude_m,speed_mps,track_deg,is_acquired,unix_time_s,fix_type,horizontal_accuracy_m,vertical_accuracy_m,speed_accuracy_mps,velocity_east_mps,velocity_north_mps,velocity_up_mps"
        }
        CsvStream::Eis => {
            "frame,time_us,timestamp_given,kind,w,x,y,z,mesh_mean_shift_x_px,mesh_mean_shift_y_px"
        }
        CsvStream::Lens => {
            "frame,time_us,timestamp_given,focal_length_mm,f_number,focus_distance_mm,fx_px,fy_px,model"
        }
        CsvStream::Frames => {
            "frame,frame_number,start_timestamp_us,end_timestamp_us,video_time_us,iso,exposure_us,shutter_speed_s,shutter_angle_deg,white_balance_k,white_balance_tint,digital_zoom,crop_x_px,crop_y_px,crop_width_px,crop_height_px,focal_length_mm,focus_distance_mm,imu_samples,ois_samples,ibis_samples"
        }
    };
    writeln!(out, "{header}")
}

/// The rows of `stream` for `frames` that `selection` keeps (no header).
pub fn write_csv_rows(
    frames: &CsvFrames<'_>,
    stream: CsvStream,
    selection: &Selection,
    out: &mut dyn Write,
) -> io::Result<()> {
    let s = frames.streams;
    let video_frame = |n: usize| frames.frames.get(n).map_or(n, |f| f.video_frame);
    let inside = |n: u32, t: f64| {
        selection.time_us.is_none_or(|(a, b)| t >= a && t <= b)
            && selection
                .frames
                .as_ref()
                .is_none_or(|r| r.contains(&video_frame(n as usize)))
    };
    let mut buf = Vec::with_capacity(256);
    match stream {
        CsvStream::Imu => {
            let imu = &s.imu;
            for i in (0..imu.len()).filter(|&i| inside(imu.frame[i], imu.time_us[i])) {
                let v = &imu.values[i];
                lead(
                    &mut buf,
                    video_frame(imu.frame[i] as usize),
                    imu.time_us[i],
                    imu.timestamp_given[i],
                )
                .f32s(&v.gyro_dps)
                .f32s(&v.accel_mps2)
                .f32s(&v.mag_ut)
                .write(out)?;
            }
        }
        CsvStream::Quaternions => {
            let q = &s.quaternions;
            for i in (0..q.len()).filter(|&i| inside(q.frame[i], q.time_us[i])) {
                lead(
                    &mut buf,
                    video_frame(q.frame[i] as usize),
                    q.time_us[i],
                    q.timestamp_given[i],
                )
                .f32s(&q.values[i])
                .write(out)?;
            }
        }
        CsvStream::Ois => {
            let o = &s.ois;
            for i in (0..o.len()).filter(|&i| inside(o.frame[i], o.time_us[i])) {
                lead(
                    &mut buf,
                    video_frame(o.frame[i] as usize),
                    o.time_us[i],
                    o.timestamp_given[i],
                )
                .f32s(&o.values[i])
                .write(out)?;
            }
        }
        CsvStream::Ibis => {
            let b = &s.ibis;
            for i in (0..b.len()).filter(|&i| inside(b.frame[i], b.time_us[i])) {
                let v = &b.values[i];
                lead(
                    &mut buf,
                    video_frame(b.frame[i] as usize),
                    b.time_us[i],
                    b.timestamp_given[i],
                )
                .f32s(&v.shift_nm)
                .f32(v.roll_deg)
                .write(out)?;
            }
        }
        CsvStream::Gps => {
            let g = &s.gps;
            for i in (0..g.len()).filter(|&i| inside(g.frame[i], g.time_us[i])) {
                let v = &g.values[i];
                lead(
                    &mut buf,
                    video_frame(g.frame[i] as usize),
                    g.time_us[i],
                    g.timestamp_given[i],
                )
                .f64(v.latitude_deg)
                .f64(v.longitude_deg)
                .f32(v.altitude_m)
                .f32(v.speed_mps)
                .f32(v.track_deg)
                .int(u8::from(v.is_acquired))
                .f64(v.unix_time_s)
                .gps_detail(
                    frames
                        .frames
                        .get(g.frame[i] as usize)
                        .and_then(|f| f.metadata.gps.get(g.entry[i] as usize)),
                )
                .write(out)?;
            }
        }
        CsvStream::Eis => {
            let e = &s.eis;
            for i in (0..e.len()).filter(|&i| inside(e.frame[i], e.time_us[i])) {
                let v = &e.values[i];
                lead(
                    &mut buf,
                    video_frame(e.frame[i] as usize),
                    e.time_us[i],
                    e.timestamp_given[i],
                )
                .text(v.kind.name())
                .f32s(&v.quat_wxyz)
                .f32s(&v.mesh_mean_shift_px)
                .write(out)?;
            }
        }
        CsvStream::Lens => {
            let l = &s.lens;
            for i in (0..l.len()).filter(|&i| inside(l.frame[i], l.time_us[i])) {
                let v = &l.values[i];
                lead(
                    &mut buf,
                    video_frame(l.frame[i] as usize),
                    l.time_us[i],
                    l.timestamp_given[i],
                )
                .f32(v.focal_length_mm)
                .f32(v.f_number)
                .f32(v.focus_distance_mm)
                .f32s(&v.focal_px)
                .text(v.model)
                .write(out)?;
            }
        }
        CsvStream::Frames => {
            for (n, f) in frames.frames.iter().enumerate() {
                let m = f.metadata;
                if !inside(n as u32, m.start_timestamp_us) {
                    continue;
                }
                let v = &s.settings.values[n];
                Row::new(&mut buf)
                    .int(video_frame(n) + 1)
                    .int(m.frame_number)
                    .f64(m.start_timestamp_us)
                    .f64(m.end_timestamp_us)
                    .f64(f.video_time_us.unwrap_or(f64::NAN))
                    .f32(v.iso)
                    .f64(v.exposure_us)
                    .f64(v.shutter_speed_s)
                    .f32(v.shutter_angle_deg)
                    .f32(v.white_balance_k)
                    .f32(v.white_balance_tint)
                    .f32(v.digital_zoom)
                    .f32s(&v.crop_px)
                    .f32(v.focal_length_mm)
                    .f32(v.focus_distance_mm)
                    .int(m.imu.len())
                    .int(m.ois.len())
                    .int(m.ibis.len())
                    .write(out)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::container::{SampleTiming, telemetry_only_mp4};
    use crate::synth::{SynthConfig, synthesize};

    #[test]
    fn a_sample_that_does_not_decode_shifts_no_frame_number_after_it() {
        let messages = synthesize(&SynthConfig {
            frames: 8,
            ..SynthConfig::default()
        });
        let mut file =
            telemetry_only_mp4(&messages, &SampleTiming::constant_rate(30.0, 8)).unwrap();
        let good = Clip::read("good.mp4", &file, &mut |_| {}).unwrap();
        // Sample 5 (frame 5) made garbage: an unterminated field of type 7.
        let s = &good.samples[4];
        file[s.offset as usize..(s.offset + u64::from(s.size)) as usize].fill(0xff);
        let clip = Clip::read("bad.mp4", &file, &mut |_| {}).unwrap();
        assert_eq!(clip.frames.len(), 7);
        assert_eq!(clip.decode_errors.len(), 1);
        for stream in [CsvStream::Frames, CsvStream::Imu] {
            let mut out = Vec::new();
            write_csv(&clip, stream, &mut out).unwrap();
            let text = String::from_utf8(out).unwrap();
            let frames: std::collections::BTreeSet<&str> = text
                .lines()
                .skip(1)
                .map(|l| l.split(',').next().unwrap())
                .collect();
            let expected: std::collections::BTreeSet<&str> =
                ["1", "2", "3", "4", "6", "7", "8"].into_iter().collect();
            assert_eq!(frames, expected, "{stream:?}");
        }
        let mut frames = Vec::new();
        write_csv(&clip, CsvStream::Frames, &mut frames).unwrap();
        let row6 = String::from_utf8(frames)
            .unwrap()
            .lines()
            .nth(5)
            .unwrap()
            .to_owned();
        // The sixth row is frame 6, as its own frame_number says.
        assert!(row6.starts_with("6,6,"), "{row6}");
    }

    #[test]
    fn a_range_keeps_only_the_samples_inside_it() {
        let messages = synthesize(&SynthConfig {
            frames: 10,
            ..SynthConfig::default()
        });
        let file = telemetry_only_mp4(&messages, &SampleTiming::constant_rate(30.0, 10)).unwrap();
        let clip = Clip::read("t.mp4", &file, &mut |_| {}).unwrap();
        let mut all = Vec::new();
        write_csv(&clip, CsvStream::Imu, &mut all).unwrap();
        let mut some = Vec::new();
        write_csv_range(
            &clip,
            CsvStream::Imu,
            Some((1_000_000.0, 1_100_000.0)),
            &mut some,
        )
        .unwrap();
        let rows = |b: &[u8]| String::from_utf8_lossy(b).lines().count() - 1;
        let expected = clip
            .streams
            .imu
            .time_us
            .iter()
            .filter(|t| (1_000_000.0..=1_100_000.0).contains(*t))
            .count();
        assert_eq!(rows(&some), expected);
        assert!(
            (99..=101).contains(&expected),
            "1 kHz over 100 ms: {expected}"
        );
        assert!(rows(&all) > rows(&some));
        let mut frames = Vec::new();
        write_csv_range(
            &clip,
            CsvStream::Frames,
            Some((1_000_000.0, 1_090_000.0)),
            &mut frames,
        )
        .unwrap();
        assert_eq!(rows(&frames), 3, "frames starting at 0, 33.3 and 66.7 ms");
    }
}
