//! Exports: JSONL (one proto3-canonical-JSON `Main` per line, the upstream
//! `gyroflow_proto_convert` interchange format) and per-stream CSV with units
//! in the column names.

use std::io::{self, Write};

use crate::clip::Clip;
use crate::schema::Main;

/// Writes one canonical-JSON `Main` per line.
pub fn write_jsonl<'a>(
    messages: impl IntoIterator<Item = &'a Main>,
    out: &mut dyn Write,
) -> io::Result<()> {
    for message in messages {
        serde_json::to_writer(&mut *out, message)?;
        out.write_all(b"\n")?;
    }
    Ok(())
}

/// The messages `selection` keeps, in sample order. When it leaves out the
/// header's sample, the first message kept carries a copy of the header, so
/// that the JSONL stands on its own (`inject` takes it as it is).
pub fn selected_messages(clip: &Clip, selection: &Selection) -> Vec<Main> {
    let keep = |s: &crate::clip::DecodedSample| {
        let frames = selection
            .frames
            .as_ref()
            .is_none_or(|r| r.contains(&s.index));
        let time = selection.time_us.is_none_or(|(a, b)| {
            s.message
                .frame
                .as_ref()
                .is_some_and(|f| f.start_timestamp_us >= a && f.start_timestamp_us <= b)
        });
        frames && time
    };
    let mut kept: Vec<Main> = clip
        .samples
        .iter()
        .filter(|s| keep(s))
        .map(|s| s.message.clone())
        .collect();
    if let (Some(first), Some(header)) = (kept.first_mut(), clip.header())
        && first.header.is_none()
    {
        first.header = Some(header.clone());
    }
    kept
}

/// A JSONL line that is not a `Main` message (or a file that is not text).
#[derive(Debug, thiserror::Error)]
#[error("line {line}{}{}: {message}", column.map_or_else(String::new, |c| format!(", column {c}")), if path.is_empty() || path == "." { String::new() } else { format!(" (at {path})") })]
pub struct JsonlError {
    /// 1-based line number.
    pub line: usize,
    /// 1-based column in that line, when known.
    pub column: Option<usize>,
    /// The field path where it went wrong (`frame.imu[3].gyroscope_x`), or "".
    pub path: String,
    /// What is wrong, without the position.
    pub message: String,
}

/// `bytes` as text, or where the first byte that is not UTF-8 is.
pub fn utf8_text(bytes: &[u8]) -> Result<&str, JsonlError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let valid = &bytes[..e.valid_up_to()];
        let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        JsonlError {
            line: valid.iter().filter(|&&b| b == b'\n').count() + 1,
            column: Some(
                std::str::from_utf8(&valid[line_start..]).map_or(0, |t| t.chars().count()) + 1,
            ),
            path: String::new(),
            message: format!("not UTF-8 text (byte {} of the file)", e.valid_up_to()),
        }
    })
}

/// Parses JSONL telemetry: one `Main` per non-blank line (a UTF-8
/// byte-order mark before the first is allowed).
pub fn read_jsonl(text: &str) -> Result<Vec<Main>, JsonlError> {
    Ok(read_jsonl_numbered(text)?
        .into_iter()
        .map(|(_, m)| m)
        .collect())
}

/// What a message needs before `inject` writes it, as the checker would
/// require: the magic string, protocol version 1, a header in the first
/// message, and frame metadata with ordered timestamps in every one.
pub fn validate_for_inject(messages: &[(usize, Main)]) -> Result<(), JsonlError> {
    let fail = |line: usize, path: &str, message: String| JsonlError {
        line,
        column: None,
        path: path.to_owned(),
        message,
    };
    for (k, (line, m)) in messages.iter().enumerate() {
        if m.magic_string != crate::schema::MAGIC_STRING {
            return Err(fail(
                *line,
                "magic_string",
                format!(
                    "the magic string is {:?}, not \"GyroflowProtobuf\" (readers find telemetry by it)",
                    m.magic_string
                ),
            ));
        }
        if m.protocol_version != crate::schema::PROTOCOL_VERSION {
            return Err(fail(
                *line,
                "protocol_version",
                format!("protocol version {}, not 1", m.protocol_version),
            ));
        }
        if k == 0 && m.header.is_none() {
            return Err(fail(
                *line,
                "header",
                "the first message has no header (the spec puts camera and clip metadata in the first sample)".into(),
            ));
        }
        let Some(frame) = &m.frame else {
            return Err(fail(*line, "frame", "no frame metadata".into()));
        };
        let (start, end) = (frame.start_timestamp_us, frame.end_timestamp_us);
        if !(start.is_finite() && end.is_finite() && end >= start) {
            return Err(fail(
                *line,
                "frame.end_timestamp_us",
                format!("the frame's timestamps are not ordered: start {start} µs, end {end} µs"),
            ));
        }
    }
    Ok(())
}

/// [`read_jsonl`], with each message's 1-based line number.
pub fn read_jsonl_numbered(text: &str) -> Result<Vec<(usize, Main)>, JsonlError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            let located = |error: serde_json::Error, path: String| {
                let position = format!(" at line {} column {}", error.line(), error.column());
                let text = error.to_string();
                JsonlError {
                    line: i + 1,
                    column: (error.column() > 0).then_some(error.column()),
                    path,
                    message: text.strip_suffix(&position).unwrap_or(&text).to_owned(),
                }
            };
            let mut de = serde_json::Deserializer::from_str(l);
            let message: Main = serde_path_to_error::deserialize(&mut de).map_err(|e| {
                let path = e.path().to_string();
                located(e.into_inner(), path)
            })?;
            de.end().map_err(|e| located(e, String::new()))?;
            Ok((i + 1, message))
        })
        .collect()
}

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

/// Which samples an export keeps: those of some video frames (0-based,
/// half-open) and/or inside a camera-clock time range (µs, inclusive; frames
/// by their start time).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Selection {
    /// The video frames kept (`None`: all).
    pub frames: Option<std::ops::Range<usize>>,
    /// The times kept (`None`: all).
    pub time_us: Option<(f64, f64)>,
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

/// Appends `v` exactly as `Display` writes it, from ryu's shortest digits
/// (several times faster). The two differ only on a tie between two shortest
/// candidates: ryu rounds it to even, `Display` away from zero.
fn push_display<F>(buf: &mut Vec<u8>, v: F)
where
    F: ryu::Float + std::str::FromStr + PartialEq + std::fmt::LowerExp + Copy + Binary,
{
    let start = buf.len();
    push_plain(buf, ryu::Buffer::new().format(v));
    let text = &buf[start..];
    // A tie at one more decimal digit means v's exact expansion ends right
    // there, in a 5: v has exactly one more binary fraction bit than the
    // digits' decimal places (or is a large integer whose digits end in 0).
    let places = text
        .iter()
        .position(|&c| c == b'.')
        .map_or(0, |p| text.len() - p - 1);
    let bits = v.fraction_bits();
    let possible =
        bits == Some(places + 1) || (places == 0 && bits == Some(0) && text.last() == Some(&b'0'));
    if possible
        && let Some(up) = one_more_in_last_digit(text)
        && std::str::from_utf8(&up)
            .ok()
            .and_then(|t| t.parse::<F>().ok())
            == Some(v)
        && is_exact_tie(text, v)
    {
        buf.truncate(start);
        buf.extend_from_slice(&up);
    }
}

/// The binary layout of a float, for [`push_display`].
trait Binary {
    /// How many binary digits its exact value has after the point (0 for an
    /// integer); `None` for infinities.
    fn fraction_bits(&self) -> Option<usize>;
}

/// Fraction bits of `mantissa · 2^exponent`.
fn fraction_bits_of(mantissa: u64, exponent: i64) -> usize {
    if mantissa == 0 {
        return 0;
    }
    (-(exponent + i64::from(mantissa.trailing_zeros()))).max(0) as usize
}

impl Binary for f32 {
    fn fraction_bits(&self) -> Option<usize> {
        self.is_finite().then(|| {
            let bits = self.to_bits();
            let (exp, mant) = (i64::from((bits >> 23) & 0xff), u64::from(bits & 0x7f_ffff));
            match exp {
                0 => fraction_bits_of(mant, -149),
                e => fraction_bits_of(mant | 1 << 23, e - 150),
            }
        })
    }
}

impl Binary for f64 {
    fn fraction_bits(&self) -> Option<usize> {
        self.is_finite().then(|| {
            let bits = self.to_bits();
            let (exp, mant) = (((bits >> 52) & 0x7ff) as i64, bits & ((1 << 52) - 1));
            match exp {
                0 => fraction_bits_of(mant, -1074),
                e => fraction_bits_of(mant | 1 << 52, e - 1075),
            }
        })
    }
}

/// The plain decimal `text` with its last digit one higher (carrying), by magnitude.
fn one_more_in_last_digit(text: &[u8]) -> Option<Vec<u8>> {
    let mut up = text.to_vec();
    let mut i = up.len();
    loop {
        i = i.checked_sub(1)?;
        match up[i] {
            b'9' => up[i] = b'0',
            b'0'..=b'8' => {
                up[i] += 1;
                return Some(up);
            }
            b'.' => {}
            _ => {
                // Carried past the first digit (after a sign): one more digit.
                up.insert(i + 1, b'1');
                return Some(up);
            }
        }
        if i == 0 {
            up.insert(0, b'1');
            return Some(up);
        }
    }
}

/// Whether `v` lies exactly halfway between `text` and the next candidate up:
/// its exact decimal expansion is `text`'s digits, then a 5, then zeros.
fn is_exact_tie<F: std::fmt::LowerExp>(text: &[u8], v: F) -> bool {
    let significant: Vec<u8> = text
        .iter()
        .copied()
        .filter(u8::is_ascii_digit)
        .skip_while(|&d| d == b'0')
        .collect();
    let exact = format!("{:.40e}", v);
    let digits: Vec<u8> = exact
        .split('e')
        .next()
        .unwrap_or("")
        .bytes()
        .filter(u8::is_ascii_digit)
        .collect();
    digits.len() > significant.len()
        && digits.starts_with(&significant)
        && digits[significant.len()] == b'5'
        && digits[significant.len() + 1..].iter().all(|&d| d == b'0')
}

/// Appends ryu's shortest round-trip digits as `Display` writes them: never
/// an exponent, no ".0" on whole numbers ("1e-7" → "0.0000001", "1.0" → "1").
fn push_plain(buf: &mut Vec<u8>, ryu: &str) {
    let (sign, body) = match ryu.strip_prefix('-') {
        Some(rest) => ("-", rest),
        None => ("", ryu),
    };
    buf.extend_from_slice(sign.as_bytes());
    let Some((mantissa, exponent)) = body.split_once('e') else {
        buf.extend_from_slice(body.strip_suffix(".0").unwrap_or(body).as_bytes());
        return;
    };
    let exponent: i64 = exponent.parse().unwrap_or(0);
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let digits: Vec<u8> = int.bytes().chain(frac.bytes()).collect();
    let point = int.len() as i64 + exponent;
    if point <= 0 {
        buf.extend_from_slice(b"0.");
        buf.extend(std::iter::repeat_n(b'0', (-point) as usize));
        buf.extend_from_slice(&digits);
    } else if point as usize >= digits.len() {
        buf.extend_from_slice(&digits);
        buf.extend(std::iter::repeat_n(b'0', point as usize - digits.len()));
    } else {
        buf.extend_from_slice(&digits[..point as usize]);
        buf.push(b'.');
        buf.extend_from_slice(&digits[point as usize..]);
    }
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
    let s = &clip.streams;
    // The video frame a sample belongs to (0-based), not its place among the
    // frames that decoded.
    let video_frame = |n: usize| clip.video_frame(n).unwrap_or(n);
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
            writeln!(
                out,
                "frame,time_us,timestamp_given,gyro_x_dps,gyro_y_dps,gyro_z_dps,accel_x_mps2,accel_y_mps2,accel_z_mps2,mag_x_ut,mag_y_ut,mag_z_ut"
            )?;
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
            writeln!(out, "frame,time_us,timestamp_given,w,x,y,z")?;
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
            writeln!(out, "frame,time_us,timestamp_given,shift_x_nm,shift_y_nm")?;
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
            writeln!(
                out,
                "frame,time_us,timestamp_given,shift_x_nm,shift_y_nm,roll_deg"
            )?;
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
            writeln!(
                out,
                "frame,time_us,timestamp_given,latitude_deg,longitude_deg,altitude_m,speed_mps,track_deg,is_acquired,unix_time_s,fix_type,horizontal_accuracy_m,vertical_accuracy_m,speed_accuracy_mps,velocity_east_mps,velocity_north_mps,velocity_up_mps"
            )?;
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
                    clip.frame(g.frame[i] as usize)
                        .and_then(|m| m.gps.get(g.entry[i] as usize)),
                )
                .write(out)?;
            }
        }
        CsvStream::Eis => {
            writeln!(
                out,
                "frame,time_us,timestamp_given,kind,w,x,y,z,mesh_mean_shift_x_px,mesh_mean_shift_y_px"
            )?;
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
            writeln!(
                out,
                "frame,time_us,timestamp_given,focal_length_mm,f_number,focus_distance_mm,fx_px,fy_px,model"
            )?;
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
            writeln!(
                out,
                "frame,frame_number,start_timestamp_us,end_timestamp_us,video_time_us,iso,exposure_us,shutter_speed_s,shutter_angle_deg,white_balance_k,white_balance_tint,digital_zoom,crop_x_px,crop_y_px,crop_width_px,crop_height_px,focal_length_mm,focus_distance_mm,imu_samples,ois_samples,ibis_samples"
            )?;
            for (n, f) in clip.frames.iter().enumerate() {
                let Some(m) = clip
                    .frame(n)
                    .filter(|m| inside(n as u32, m.start_timestamp_us))
                else {
                    continue;
                };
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

    #[test]
    fn numbers_are_written_exactly_as_display_writes_them() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut f64s: Vec<f64> = (0..200_000).map(|_| f64::from_bits(next())).collect();
        let mut f32s: Vec<f32> = (0..200_000)
            .map(|_| f32::from_bits(next() as u32))
            .collect();
        // Magnitudes people write, where the plain and exponent forms meet.
        for k in -30..30 {
            let p = 10f64.powi(k);
            f64s.extend([p, -p, 1.5 * p, 1.0 / 3.0 * p, p - p * 1e-15]);
            f32s.extend([p as f32, -(p as f32), 1.5 * p as f32]);
        }
        f64s.extend([
            0.0,
            -0.0,
            1.0,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::INFINITY,
        ]);
        f32s.extend([
            0.0,
            -0.0,
            f32::MAX,
            f32::MIN_POSITIVE,
            1e-45,
            f32::NEG_INFINITY,
        ]);
        let mut buf = Vec::new();
        for v in f64s.into_iter().filter(|v| !v.is_nan()) {
            buf.clear();
            push_display(&mut buf, v);
            assert_eq!(std::str::from_utf8(&buf).unwrap(), format!("{v}"), "{v:e}");
        }
        for v in f32s.into_iter().filter(|v| !v.is_nan()) {
            buf.clear();
            push_display(&mut buf, v);
            assert_eq!(std::str::from_utf8(&buf).unwrap(), format!("{v}"), "{v:e}");
        }
    }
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
