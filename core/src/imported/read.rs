//! The telemetry a camera writes in its own format, read by telemetry-parser
//! (Gyroflow's own reader: GoPro GPMF, Sony, Insta360, DJI, Blackmagic, RED,
//! RunCam, Betaflight and ArduPilot logs, phone-app logs, gcsv), contained
//! ([`super::contain`]): the file screened first so the parser's allocations
//! are bounded by sizes the container vouches for, the parser run under a
//! time budget with its panics caught. What comes back is gyrolens' own
//! record of it, with where each value came from.

use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use serde::Serialize;
use telemetry_parser::tags_impl::{GetWithType, GroupId, TagId, TagValue};

use super::contain::{ContainError, contained};
use crate::container::{BoxTree, Movie};
use crate::source::{ByteSource, FileSource};

/// The longest the parser may take over one file.
pub const PARSE_BUDGET: Duration = Duration::from_secs(120);
/// The largest metadata sample the parser is handed (its reads are sized by them).
const MAX_SAMPLE_BYTES: u64 = 64 << 20;
/// The most metadata the parser may read from one movie.
const MAX_METADATA_BYTES: u64 = 1 << 30;
/// The largest log (a file that is no movie, read whole by the parser).
const MAX_LOG_BYTES: u64 = 512 << 20;
/// The largest file copied into memory for the parser when it is not on disk.
const MAX_IN_MEMORY_BYTES: u64 = 256 << 20;

/// One IMU reading, in the body frame Gyroflow reads (X up, Y left, Z back).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ImuReading {
    /// Time since the telemetry's first sample, µs (the movie's clock for a camera's own track).
    pub time_us: f64,
    /// Angular rate, deg/s.
    pub gyro_dps: [f64; 3],
    /// Acceleration, m/s², where measured (or interpolated onto this time).
    pub accel_mps2: Option<[f64; 3]>,
    /// Magnetic field, µT, where measured.
    pub mag_ut: Option<[f64; 3]>,
}

/// What a camera's own telemetry holds, as gyrolens uses it.
#[derive(Debug, Clone, Serialize)]
pub struct CameraTelemetry {
    /// The format as telemetry-parser names it ("GoPro", "Sony", "Insta360").
    pub format: String,
    /// The camera model, when the file names it ("HERO5 Black").
    pub model: Option<String>,
    /// The IMU readings, time-ordered.
    pub imu: Vec<ImuReading>,
    /// The frame readout time the camera records, µs.
    pub readout_us: Option<f64>,
    /// Exposure times the camera records: (time µs, exposure µs).
    pub exposures: Vec<(f64, f64)>,
    /// Camera settings as the format names them (GoPro: `VFOV` = `W`, `EISE` = `Y`).
    pub settings: Vec<(String, String)>,
    /// Where each value came from, in words.
    pub provenance: Vec<String>,
}

impl CameraTelemetry {
    /// A setting's value, by the format's name for it.
    pub fn setting(&self, name: &str) -> Option<&str> {
        self.settings
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Why a camera's telemetry could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImportError {
    /// The file is larger than the parser may be handed.
    #[error("{0}")]
    TooLarge(String),
    /// The container's index points the parser past what the file holds.
    #[error("{0}")]
    Unsafe(String),
    /// The parser panicked or ran past its budget.
    #[error("telemetry-parser: {0}")]
    Contained(#[from] ContainError),
    /// The parser recognised the format but could not read it.
    #[error("telemetry-parser recognised {format} but could not read it: {message}")]
    Unreadable {
        /// The format it recognised.
        format: String,
        /// Its message.
        message: String,
    },
}

/// `Read + Seek` over a byte source the parser's thread owns.
struct Reader {
    source: Box<dyn ByteSource + Send>,
    position: u64,
}

impl Read for Reader {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let len = self.source.len();
        if self.position >= len {
            return Ok(0);
        }
        let n = (buf.len() as u64).min(len - self.position);
        let bytes = self.source.read_range(self.position, n)?;
        buf[..bytes.len()].copy_from_slice(&bytes);
        self.position += bytes.len() as u64;
        Ok(bytes.len())
    }
}

impl Seek for Reader {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        let len = self.source.len() as i128;
        let target = match to {
            SeekFrom::Start(p) => i128::from(p),
            SeekFrom::End(d) => len + i128::from(d),
            SeekFrom::Current(d) => i128::from(self.position) + i128::from(d),
        };
        if target < 0 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "seek before the start",
            ));
        }
        self.position = target as u64;
        Ok(self.position)
    }
}

/// Refuses what would let the parser allocate or read without bound: a
/// movie whose metadata samples reach past the file or are huge, a log too
/// large to read whole.
fn screen(name: &str, source: &dyn ByteSource) -> Result<(), ImportError> {
    screen_insta360_trailer(name, source)?;
    let tree = BoxTree::read(source);
    let movie = Movie::read(source, &tree);
    if movie.moov_offset.is_none() {
        if source.len() > MAX_LOG_BYTES {
            return Err(ImportError::TooLarge(format!(
                "{name} is no movie and has {} bytes: a log is read whole, and at most {MAX_LOG_BYTES} bytes are",
                source.len()
            )));
        }
        return Ok(());
    }
    let mut total = 0u64;
    for track in movie
        .tracks
        .iter()
        .filter(|t| &t.handler_type.0 != b"vide" && &t.handler_type.0 != b"soun")
    {
        for (i, s) in track.samples.iter().enumerate() {
            let end = s.offset.checked_add(u64::from(s.size));
            if end.is_none_or(|e| e > source.len()) {
                return Err(ImportError::Unsafe(format!(
                    "{name}: {} sample {i} at offset {} ({} bytes) reaches past the end of the file ({} bytes)",
                    track.box_path,
                    s.offset,
                    s.size,
                    source.len()
                )));
            }
            if u64::from(s.size) > MAX_SAMPLE_BYTES {
                return Err(ImportError::Unsafe(format!(
                    "{name}: {} sample {i} claims {} bytes, more than the {MAX_SAMPLE_BYTES}-byte limit",
                    track.box_path, s.size
                )));
            }
            total += u64::from(s.size);
        }
    }
    if total > MAX_METADATA_BYTES {
        return Err(ImportError::TooLarge(format!(
            "{name} holds {total} bytes of metadata samples, more than the {MAX_METADATA_BYTES}-byte limit"
        )));
    }
    Ok(())
}

/// The magic an Insta360 file ends with, after its trailer of records.
const INSTA360_MAGIC: &[u8; 32] = b"8db42d694ccc418790edff439fe026bf";
/// The trailer's header: padding (32), the trailer's size (4), its version
/// (4), the magic (32).
const INSTA360_HEADER: u64 = 72;
/// The most records an Insta360 trailer is walked through (real ones hold
/// tens).
const INSTA360_MAX_RECORDS: usize = 4096;

/// Walks an Insta360 trailer's records (a format byte, an id byte and a
/// little-endian u32 size before each record, read backwards from the end)
/// as telemetry-parser will, and refuses a trailer whose size or records
/// reach past the start of the file: the parser allocates each record's
/// claimed size before it reads, 4 GB for a 96-byte file.
fn screen_insta360_trailer(name: &str, source: &dyn ByteSource) -> Result<(), ImportError> {
    let len = source.len();
    let mut tail = [0u8; INSTA360_HEADER as usize];
    if len < INSTA360_HEADER
        || source
            .read_exact_at(len - INSTA360_HEADER, &mut tail)
            .is_err()
    {
        return Ok(());
    }
    if &tail[40..] != INSTA360_MAGIC {
        return Ok(());
    }
    let unsafe_trailer = |what: String| {
        ImportError::Unsafe(format!(
            "{name}: its Insta360 trailer (ending at byte {len}) {what}"
        ))
    };
    let trailer = u64::from(u32::from_le_bytes([tail[32], tail[33], tail[34], tail[35]]));
    if trailer > len {
        return Err(unsafe_trailer(format!(
            "claims {trailer} bytes, more than the file's {len}"
        )));
    }
    // The parser's walk: the record header `offset` bytes before the end,
    // its data just before that.
    let mut offset = INSTA360_HEADER + 6;
    let mut records = 0;
    while offset < trailer {
        let mut head = [0u8; 6];
        if offset > len || source.read_exact_at(len - offset, &mut head).is_err() {
            return Err(unsafe_trailer(format!(
                "has a record header {offset} bytes before the end, before the file's start"
            )));
        }
        let size = u64::from(u32::from_le_bytes([head[2], head[3], head[4], head[5]]));
        if offset + size > len {
            return Err(unsafe_trailer(format!(
                "has a record of {size} bytes at byte {} that starts before the file does",
                len - offset
            )));
        }
        records += 1;
        if records > INSTA360_MAX_RECORDS {
            return Err(unsafe_trailer(format!(
                "holds more than {INSTA360_MAX_RECORDS} records"
            )));
        }
        offset += size + 6;
    }
    Ok(())
}

/// The file for the parser's thread: reopened from disk when `name` is the
/// file `source` reads, else a copy in memory (small files only).
fn owned(name: &str, source: &dyn ByteSource) -> Result<Box<dyn ByteSource + Send>, ImportError> {
    let path = Path::new(name);
    if path.is_file()
        && let Ok(file) = FileSource::open(path)
        && file.len() == source.len()
    {
        return Ok(Box::new(file));
    }
    if source.len() > MAX_IN_MEMORY_BYTES {
        return Err(ImportError::TooLarge(format!(
            "{name} is not a file on disk and has {} bytes, more than the {MAX_IN_MEMORY_BYTES} the parser may be handed in memory",
            source.len()
        )));
    }
    source
        .read_range(0, source.len())
        .map(|bytes| Box::new(bytes) as Box<dyn ByteSource + Send>)
        .map_err(|e| ImportError::Unsafe(format!("{name}: cannot be read: {e}")))
}

/// Reads the telemetry of a camera file in its own format: `Ok(None)` when
/// telemetry-parser knows no format in it.
pub fn read_camera(
    name: &str,
    source: &dyn ByteSource,
) -> Result<Option<CameraTelemetry>, ImportError> {
    screen(name, source)?;
    let owned = owned(name, source)?;
    let size = owned.len();
    let path = PathBuf::from(name);
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&cancel);
    contained(
        "reading the camera's telemetry",
        PARSE_BUDGET,
        cancel,
        move || {
            let mut reader = Reader {
                source: owned,
                position: 0,
            };
            parse(&mut reader, size, &path, flag)
        },
    )?
}

/// telemetry-parser over `reader` (on the contained thread).
fn parse(
    reader: &mut Reader,
    size: u64,
    path: &Path,
    cancel: Arc<AtomicBool>,
) -> Result<Option<CameraTelemetry>, ImportError> {
    let input =
        match telemetry_parser::Input::from_stream(reader, size as usize, path, |_| (), cancel) {
            Ok(input) => input,
            Err(e) if e.to_string().contains("Unsupported file format") => return Ok(None),
            Err(e) => {
                return Err(ImportError::Unreadable {
                    format: "a camera format".into(),
                    message: e.to_string(),
                });
            }
        };
    let format = input.camera_type();
    let imu = telemetry_parser::util::normalized_imu(&input, None).map_err(|e| {
        ImportError::Unreadable {
            format: format.clone(),
            message: e.to_string(),
        }
    })?;
    let mut provenance = vec![format!(
        "IMU: telemetry-parser's normalized readings ({} of them), in Gyroflow's body frame (the camera's own IMU orientation applied)",
        imu.len()
    )];
    let mut imu: Vec<ImuReading> = imu
        .iter()
        .filter_map(|s| {
            let gyro = s.gyro?;
            let finite = |v: [f64; 3]| v.iter().all(|c| c.is_finite()).then_some(v);
            Some(ImuReading {
                time_us: s.timestamp_ms * 1e3,
                gyro_dps: finite(gyro)?,
                accel_mps2: s.accl.and_then(finite),
                mag_ut: s.magn.and_then(finite),
            })
        })
        .filter(|r| r.time_us.is_finite())
        .collect();
    let filled = fill_accelerometer(&mut imu);
    if filled > 0 {
        provenance.push(format!(
            "accelerometer: measured on {} readings, interpolated linearly between its neighbours on the other {filled} (it runs slower than the gyro)",
            imu.len() - filled
        ));
    }
    let readout_us = input
        .frame_readout_time()
        .filter(|ms| ms.is_finite() && *ms > 0.0)
        .map(|ms| ms * 1e3);
    if let Some(r) = readout_us {
        provenance.push(format!(
            "readout time: {:.1} µs, as the camera records it",
            r
        ));
    }
    let (exposures, settings) = exposures_and_settings(&input);
    if !exposures.is_empty() {
        provenance.push(format!(
            "exposure: {} values from the camera's exposure stream",
            exposures.len()
        ));
    }
    Ok(Some(CameraTelemetry {
        format,
        model: input.camera_model().cloned(),
        imu,
        readout_us,
        exposures,
        settings,
        provenance,
    }))
}

/// Gives every reading without an accelerometer value the one interpolated
/// between the nearest readings with one (held at the ends); the readings
/// filled, 0 when none lacked one or none had one.
fn fill_accelerometer(imu: &mut [ImuReading]) -> usize {
    let known: Vec<usize> = (0..imu.len())
        .filter(|&i| imu[i].accel_mps2.is_some())
        .collect();
    if known.is_empty() || known.len() == imu.len() {
        return 0;
    }
    let mut filled = 0;
    for i in 0..imu.len() {
        if imu[i].accel_mps2.is_some() {
            continue;
        }
        let k = known.partition_point(|&j| j < i);
        let value = match (k.checked_sub(1).map(|k| known[k]), known.get(k).copied()) {
            (Some(a), Some(b)) => {
                let (ta, tb) = (imu[a].time_us, imu[b].time_us);
                let f = if tb > ta {
                    (imu[i].time_us - ta) / (tb - ta)
                } else {
                    0.0
                };
                let (va, vb) = (imu[a].accel_mps2, imu[b].accel_mps2);
                va.zip(vb)
                    .map(|(va, vb)| std::array::from_fn(|c| va[c] + f * (vb[c] - va[c])))
            }
            (Some(a), None) => imu[a].accel_mps2,
            (None, Some(b)) => imu[b].accel_mps2,
            (None, None) => None,
        };
        imu[i].accel_mps2 = value;
        filled += 1;
    }
    filled
}

/// Exposure times as (time µs, exposure µs).
type Exposures = Vec<(f64, f64)>;
/// Camera settings as (tag, value) text.
type Settings = Vec<(String, String)>;

/// The exposure times and the camera's settings (the short text and number
/// tags of the samples' default group, first value of each).
fn exposures_and_settings(input: &telemetry_parser::Input) -> (Exposures, Settings) {
    let mut exposures = Vec::new();
    let mut settings: Settings = Vec::new();
    let Some(samples) = &input.samples else {
        return (exposures, settings);
    };
    for info in samples {
        let Some(map) = &info.tag_map else { continue };
        if let Some(group) = map.get(&GroupId::Exposure)
            && let Some(values) = group.get_t(TagId::Data) as Option<&Vec<f32>>
        {
            let n = values.len().max(1) as f64;
            for (j, v) in values.iter().enumerate() {
                let seconds = f64::from(*v);
                if seconds.is_finite() && seconds > 0.0 {
                    let t_ms = info.timestamp_ms + j as f64 * info.duration_ms / n;
                    exposures.push((t_ms * 1e3, seconds * 1e6));
                }
            }
        }
        if let Some(group) = map.get(&GroupId::Default) {
            for tag in group.values() {
                let value = match &tag.value {
                    TagValue::String(v) => v.get().clone(),
                    TagValue::f32(v) => v.get().to_string(),
                    TagValue::u32(v) => v.get().to_string(),
                    TagValue::u8(v) => v.get().to_string(),
                    _ => continue,
                };
                let name = tag.description.clone();
                if name.len() <= 8 && value.len() <= 64 && !settings.iter().any(|(k, _)| *k == name)
                {
                    settings.push((name, value));
                }
            }
        }
    }
    exposures.sort_by(|a, b| a.0.total_cmp(&b.0));
    (exposures, settings)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An Insta360 trailer: `records` (format, id, data) laid out as the
    /// camera writes them, ending in the header and the magic.
    fn trailer(prefix: usize, records: &[(u8, u8, Vec<u8>)], claimed: Option<u32>) -> Vec<u8> {
        let mut bytes = vec![0u8; prefix];
        for (format, id, data) in records {
            bytes.extend_from_slice(data);
            bytes.extend_from_slice(&[*format, *id]);
            bytes.extend_from_slice(&(data.len() as u32).to_le_bytes());
        }
        let size = records.iter().map(|r| r.2.len() + 6).sum::<usize>() + 72;
        bytes.extend_from_slice(&[0u8; 32]);
        bytes.extend_from_slice(&claimed.unwrap_or(size as u32).to_le_bytes());
        bytes.extend_from_slice(&3u32.to_le_bytes());
        bytes.extend_from_slice(INSTA360_MAGIC);
        bytes
    }

    /// The refusal `bytes` gets from the screen, in words.
    fn refusal(bytes: &[u8]) -> String {
        match screen_insta360_trailer("x", &bytes) {
            Err(ImportError::Unsafe(why)) => why,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn an_insta360_trailer_claiming_more_than_the_file_is_refused_before_parsing() {
        // The fuzzer's 96-byte inputs: a trailer size past the file, and a
        // record claiming 4 GB, which the parser would zero before reading.
        let bytes = trailer(16, &[], Some(1000));
        let source: &[u8] = &bytes;
        match read_camera("fuzz.mp4", &source) {
            Err(ImportError::Unsafe(why)) => assert!(why.contains("Insta360 trailer"), "{why}"),
            other => panic!("{other:?}"),
        }
        assert!(refusal(&bytes).contains("claims 1000 bytes, more than the file's 88"));
        // A trailer size within the file, its first record's size past it.
        let mut bytes = trailer(200, &[], Some(150));
        let record = bytes.len() - 78;
        bytes[record..record + 6].copy_from_slice(&[1, 2, 0xf0, 0xff, 0xff, 0xff]);
        let why = refusal(&bytes);
        assert!(
            why.contains("has a record of 4294967280 bytes at byte 194"),
            "{why}"
        );
        // Records of no size, more of them than any camera writes (the walk,
        // like the parser's, stops one record short of the trailer size this
        // fixture writes, hence two past the limit).
        let empty: Vec<(u8, u8, Vec<u8>)> = (0..INSTA360_MAX_RECORDS + 2)
            .map(|_| (0, 0, vec![]))
            .collect();
        let why = refusal(&trailer(0, &empty, None));
        assert!(why.contains("more than 4096 records"), "{why}");
    }

    #[test]
    fn a_sound_insta360_trailer_passes_the_screen() {
        let records = [(0, 1, vec![7u8; 40]), (0, 3, vec![9u8; 100])];
        let bytes = trailer(200, &records, None);
        assert!(screen_insta360_trailer("x", &&bytes[..]).is_ok());
        // One record more than the trailer's size says is not walked.
        let bytes = trailer(0, &records, Some(72 + 46));
        assert!(screen_insta360_trailer("x", &&bytes[..]).is_ok());
    }
}
