//! Rendered frames to an H.264 MP4, one frame at a time (a clip is never held in
//! memory): through the system ffmpeg's libx264 when it is there, otherwise
//! in-process with OpenH264 (the `openh264` crate, built from its bundled source)
//! and this crate's MP4 muxer, so rendering works on a machine without ffmpeg.

use std::fs::File;
use std::io::{self, BufWriter, Read, Seek, SeekFrom, Write};
use std::num::NonZeroU32;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

use openh264::OpenH264API;
use openh264::encoder::{
    Encoder, EncoderConfig, FrameRate, IntraFramePeriod, QpRange, RateControlMode,
};
use openh264::formats::YUVSlices;
use shiguredo_mp4::boxes::{Avc1Box, AvccBox, SampleEntry, VisualSampleEntryFields};
use shiguredo_mp4::mux::{Mp4FileMuxer, Sample};
use shiguredo_mp4::{TrackKind, Uint};

use crate::container::writer::SampleTiming;
use crate::images::rgba::RgbaImage;
use crate::media::ffmpeg::find_ffmpeg;

/// Which H.264 encoder to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EncoderChoice {
    /// ffmpeg's libx264 when ffmpeg is on PATH and has it, otherwise OpenH264.
    #[default]
    Auto,
    /// The system ffmpeg with libx264 (an error when it is missing).
    Ffmpeg,
    /// The in-process OpenH264 encoder.
    OpenH264,
}

/// How hard libx264 works on each frame (OpenH264 has one speed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Preset {
    /// libx264's `medium`: the smallest file at the quality (rendered
    /// ground truth, undistorted clips).
    #[default]
    Medium,
    /// libx264's `veryfast`: under half medium's work per frame at the same
    /// quality (a tenth larger, about), for outputs written as fast as they
    /// are made (a stabilized clip: 720p medium takes 88 ms of a core a frame,
    /// veryfast 39 ms).
    VeryFast,
}

impl Preset {
    fn x264(self) -> &'static str {
        match self {
            Preset::Medium => "medium",
            Preset::VeryFast => "veryfast",
        }
    }
}

/// Why the video could not be written.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    /// Reading or writing a file failed.
    #[error("{path}: {error}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        error: io::Error,
    },
    /// ffmpeg was asked for and cannot be used.
    #[error("ffmpeg: {0}")]
    Ffmpeg(String),
    /// OpenH264 failed.
    #[error("OpenH264: {0}")]
    OpenH264(String),
    /// The MP4 muxer failed.
    #[error("MP4 muxer: {0}")]
    Mux(String),
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> EncodeError + '_ {
    move |error| EncodeError::Io {
        path: path.display().to_string(),
        error,
    }
}

/// Whether `ffmpeg` lists the libx264 encoder.
fn has_libx264(ffmpeg: &Path) -> bool {
    Command::new(ffmpeg)
        .args(["-hide_banner", "-encoders"])
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).contains("libx264"))
}

/// A frame rate as ffmpeg's rational (NTSC rates exactly).
fn rational_rate(fps: f64) -> String {
    let ntsc = fps * 1.001;
    if (ntsc - ntsc.round()).abs() < 0.01 && (fps - fps.round()).abs() > 0.01 {
        format!("{}/1001", ntsc.round() as u64 * 1000)
    } else if (fps - fps.round()).abs() < 1e-9 {
        format!("{}", fps.round() as u64)
    } else {
        format!("{}/1000", (fps * 1000.0).round() as u64)
    }
}

struct FfmpegWriter {
    child: Child,
    stdin: Option<ChildStdin>,
}

/// An unfinished ffmpeg is stopped and waited for, so it cannot write its
/// output after the caller has removed it.
impl Drop for FfmpegWriter {
    fn drop(&mut self) {
        drop(self.stdin.take());
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

struct OpenH264Writer {
    encoder: Encoder,
    file: BufWriter<File>,
    muxer: Mp4FileMuxer,
    position: u64,
    entry: Option<SampleEntry>,
    timing: SampleTiming,
    frame: usize,
}

enum Backend {
    Ffmpeg(FfmpegWriter),
    OpenH264(Box<OpenH264Writer>),
}

/// Writes frames into an H.264 MP4 (video only).
pub struct VideoWriter {
    backend: Backend,
    path: PathBuf,
    size: (u32, u32),
    description: String,
}

impl VideoWriter {
    /// Starts writing `path` for frames of `width × height` at `fps`. `crf` is
    /// libx264's quality (lower is better; 18 is visually lossless) at
    /// `preset`; OpenH264 encodes at the same constant quantizer.
    pub fn create(
        path: &Path,
        (width, height): (u32, u32),
        fps: f64,
        (crf, preset): (u8, Preset),
        choice: EncoderChoice,
    ) -> Result<Self, EncodeError> {
        let ffmpeg = match choice {
            EncoderChoice::OpenH264 => None,
            _ => find_ffmpeg().filter(|f| has_libx264(f)),
        };
        if choice == EncoderChoice::Ffmpeg && ffmpeg.is_none() {
            return Err(EncodeError::Ffmpeg(
                "no ffmpeg with libx264 on PATH (leave the encoder on auto to use the built-in OpenH264)".into(),
            ));
        }
        let (backend, description) = match ffmpeg {
            Some(ffmpeg) => {
                let gop = (fps.round() as u32).max(1).to_string();
                let mut child = Command::new(&ffmpeg)
                    .args(["-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo"])
                    .args([
                        "-pix_fmt",
                        "rgba",
                        "-video_size",
                        &format!("{width}x{height}"),
                    ])
                    .args(["-framerate", &rational_rate(fps), "-i", "-", "-an"])
                    .args([
                        "-c:v",
                        "libx264",
                        "-preset",
                        preset.x264(),
                        "-crf",
                        &crf.to_string(),
                    ])
                    .args(["-pix_fmt", "yuv420p", "-g", &gop, "-bf", "2"])
                    .arg(path)
                    .stdin(Stdio::piped())
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .map_err(|e| {
                        EncodeError::Ffmpeg(format!("cannot start {}: {e}", ffmpeg.display()))
                    })?;
                let stdin = child.stdin.take();
                (
                    Backend::Ffmpeg(FfmpegWriter { child, stdin }),
                    format!(
                        "libx264 through {} (crf {crf}, {})",
                        ffmpeg.display(),
                        preset.x264()
                    ),
                )
            }
            None => {
                // A constant quantizer near libx264's crf: no rate control, no skipped frames.
                let qp = crf.clamp(10, 40);
                let config = EncoderConfig::new()
                    .max_frame_rate(FrameRate::from_hz(fps as f32))
                    .rate_control_mode(RateControlMode::Off)
                    .qp(QpRange::new(qp, qp))
                    .skip_frames(false)
                    .debug(false)
                    .intra_frame_period(IntraFramePeriod::from_num_frames(
                        (fps.round() as u32).max(1),
                    ));
                let encoder = Encoder::with_api_config(OpenH264API::from_source(), config)
                    .map_err(|e| EncodeError::OpenH264(e.to_string()))?;
                let muxer = Mp4FileMuxer::new().map_err(|e| EncodeError::Mux(e.to_string()))?;
                let mut file = BufWriter::new(File::create(path).map_err(io_err(path))?);
                let initial = muxer.initial_boxes_bytes();
                file.write_all(initial).map_err(io_err(path))?;
                let position = initial.len() as u64;
                (
                    Backend::OpenH264(Box::new(OpenH264Writer {
                        encoder,
                        file,
                        muxer,
                        position,
                        entry: None,
                        timing: SampleTiming::constant_rate(fps, 1),
                        frame: 0,
                    })),
                    format!("the built-in OpenH264 encoder (qp {qp})"),
                )
            }
        };
        Ok(Self {
            backend,
            path: path.to_path_buf(),
            size: (width, height),
            description,
        })
    }

    /// Which encoder writes the video, for people.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Appends one frame (of the size given at creation).
    pub fn write(&mut self, frame: &RgbaImage) -> Result<(), EncodeError> {
        if (frame.width, frame.height) != self.size {
            return Err(EncodeError::Mux(format!(
                "frame of {}×{} in a {}×{} video",
                frame.width, frame.height, self.size.0, self.size.1
            )));
        }
        match &mut self.backend {
            Backend::Ffmpeg(w) => {
                let Some(stdin) = w.stdin.as_mut() else {
                    return Err(EncodeError::Ffmpeg("ffmpeg's input is closed".into()));
                };
                if stdin.write_all(&frame.data).is_err() {
                    // ffmpeg stopped: its own message says why.
                    w.stdin = None;
                    return Err(EncodeError::Ffmpeg(ffmpeg_failure(&mut w.child)));
                }
                Ok(())
            }
            Backend::OpenH264(w) => w.write(frame, &self.path),
        }
    }

    /// Finishes the file.
    pub fn finish(self) -> Result<(), EncodeError> {
        match self.backend {
            Backend::Ffmpeg(mut w) => {
                drop(w.stdin.take());
                let status = w
                    .child
                    .wait()
                    .map_err(|e| EncodeError::Ffmpeg(e.to_string()))?;
                if status.success() {
                    Ok(())
                } else {
                    Err(EncodeError::Ffmpeg(ffmpeg_failure(&mut w.child)))
                }
            }
            Backend::OpenH264(w) => w.finish(&self.path),
        }
    }
}

/// ffmpeg's last error line after it stopped.
fn ffmpeg_failure(child: &mut Child) -> String {
    let _ = child.wait();
    let mut text = String::new();
    if let Some(mut err) = child.stderr.take() {
        let _ = err.read_to_string(&mut text);
    }
    text.lines()
        .rfind(|l| !l.trim().is_empty())
        .map_or_else(|| "ffmpeg stopped without a message".into(), str::to_string)
}

/// The NAL units of an Annex-B chunk, start codes removed.
fn nal_units(data: &[u8]) -> Vec<&[u8]> {
    let mut starts = Vec::new();
    let mut i = 0;
    while i + 3 <= data.len() {
        if data[i] == 0 && data[i + 1] == 0 && data[i + 2] == 1 {
            starts.push(i + 3);
            i += 3;
        } else {
            i += 1;
        }
    }
    starts
        .iter()
        .enumerate()
        .map(|(k, &s)| {
            let mut end = starts.get(k + 1).map_or(data.len(), |&n| n - 3);
            while end > s && data[end - 1] == 0 {
                end -= 1;
            }
            &data[s..end]
        })
        .filter(|n| !n.is_empty())
        .collect()
}

impl OpenH264Writer {
    fn write(&mut self, frame: &RgbaImage, path: &Path) -> Result<(), EncodeError> {
        let (w, h) = (frame.width as usize, frame.height as usize);
        let (y, u, v) = yuv420(frame);
        let yuv = YUVSlices::new((&y, &u, &v), (w, h), (w, w / 2, w / 2));
        let stream = self
            .encoder
            .encode(&yuv)
            .map_err(|e| EncodeError::OpenH264(e.to_string()))?;
        let annex_b = stream.to_vec();
        let mut sample = Vec::with_capacity(annex_b.len() + 16);
        let (mut sps, mut pps, mut keyframe) = (None, None, false);
        for nal in nal_units(&annex_b) {
            match nal[0] & 0x1F {
                7 => sps = Some(nal.to_vec()),
                8 => pps = Some(nal.to_vec()),
                t => {
                    keyframe |= t == 5;
                    sample.extend_from_slice(&(nal.len() as u32).to_be_bytes());
                    sample.extend_from_slice(nal);
                }
            }
        }
        if sample.is_empty() {
            return Err(EncodeError::OpenH264(format!(
                "frame {} produced no picture",
                self.frame
            )));
        }
        let first = self.entry.is_none();
        if first {
            let (Some(sps), Some(pps)) = (sps, pps) else {
                return Err(EncodeError::OpenH264(
                    "the first frame carries no SPS/PPS".into(),
                ));
            };
            self.entry = Some(avc1_entry(frame.width, frame.height, sps, pps));
        }
        self.file.write_all(&sample).map_err(io_err(path))?;
        let timescale = NonZeroU32::new(self.timing.timescale).unwrap_or(NonZeroU32::MIN);
        self.muxer
            .append_sample(&Sample {
                track_kind: TrackKind::Video,
                sample_entry: if first { self.entry.clone() } else { None },
                keyframe,
                timescale,
                duration: self.timing.durations[0],
                composition_time_offset: None,
                data_offset: self.position,
                data_size: sample.len(),
            })
            .map_err(|e| EncodeError::Mux(e.to_string()))?;
        self.position += sample.len() as u64;
        self.frame += 1;
        Ok(())
    }

    fn finish(mut self, path: &Path) -> Result<(), EncodeError> {
        let finalized = self
            .muxer
            .finalize()
            .map_err(|e| EncodeError::Mux(e.to_string()))?;
        let mut file = self.file.into_inner().map_err(|e| EncodeError::Io {
            path: path.display().to_string(),
            error: e.into_error(),
        })?;
        for (offset, bytes) in finalized.offset_and_bytes_pairs() {
            file.seek(SeekFrom::Start(offset)).map_err(io_err(path))?;
            file.write_all(bytes).map_err(io_err(path))?;
        }
        file.sync_all().map_err(io_err(path))
    }
}

/// BT.601 limited-range Y′CbCr 4:2:0 of an RGBA frame (even size), rounded, with
/// chroma from each 2×2 block's mean (as libx264's input conversion does; the
/// `openh264` crate's own conversion truncates, darkening every frame by half a level).
fn yuv420(frame: &RgbaImage) -> (Vec<u8>, Vec<u8>, Vec<u8>) {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let px = |x: usize, y: usize| {
        let i = (y * w + x) * 4;
        let d = &frame.data;
        [d[i], d[i + 1], d[i + 2]].map(f32::from)
    };
    let to_u8 = |v: f32| v.round().clamp(0.0, 255.0) as u8;
    let mut luma = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let [r, g, b] = px(x, y);
            luma[y * w + x] = to_u8(16.0 + (65.481 * r + 128.553 * g + 24.966 * b) / 255.0);
        }
    }
    let (cw, ch) = (w / 2, h / 2);
    let (mut cb, mut cr) = (vec![0u8; cw * ch], vec![0u8; cw * ch]);
    for y in 0..ch {
        for x in 0..cw {
            let mut m = [0f32; 3];
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let p = px(2 * x + dx, 2 * y + dy);
                for k in 0..3 {
                    m[k] += p[k] / 4.0;
                }
            }
            let [r, g, b] = m;
            cb[y * cw + x] = to_u8(128.0 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255.0);
            cr[y * cw + x] = to_u8(128.0 + (112.0 * r - 93.786 * g - 18.214 * b) / 255.0);
        }
    }
    (luma, cb, cr)
}

/// The `avc1` sample entry of a stream with these parameter sets.
fn avc1_entry(width: u32, height: u32, sps: Vec<u8>, pps: Vec<u8>) -> SampleEntry {
    let byte = |i: usize| sps.get(i).copied().unwrap_or(0);
    SampleEntry::Avc1(Avc1Box {
        visual: VisualSampleEntryFields {
            data_reference_index: VisualSampleEntryFields::DEFAULT_DATA_REFERENCE_INDEX,
            width: width as u16,
            height: height as u16,
            horizresolution: VisualSampleEntryFields::DEFAULT_HORIZRESOLUTION,
            vertresolution: VisualSampleEntryFields::DEFAULT_VERTRESOLUTION,
            frame_count: VisualSampleEntryFields::DEFAULT_FRAME_COUNT,
            compressorname: VisualSampleEntryFields::NULL_COMPRESSORNAME,
            depth: VisualSampleEntryFields::DEFAULT_DEPTH,
        },
        avcc_box: AvccBox {
            avc_profile_indication: byte(1),
            profile_compatibility: byte(2),
            avc_level_indication: byte(3),
            length_size_minus_one: Uint::new(3),
            sps_list: vec![sps],
            pps_list: vec![pps],
            chroma_format: None,
            bit_depth_luma_minus8: None,
            bit_depth_chroma_minus8: None,
            sps_ext_list: Vec::new(),
        },
        unknown_boxes: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn annex_b_splits_at_three_and_four_byte_start_codes() {
        let data = [
            0, 0, 0, 1, 0x67, 1, 2, 0, 0, 1, 0x68, 3, 0, 0, 0, 1, 0x65, 4, 5,
        ];
        let nals = nal_units(&data);
        assert_eq!(nals, vec![&[0x67, 1, 2][..], &[0x68, 3], &[0x65, 4, 5]]);
    }

    #[test]
    fn frame_rates_become_ffmpeg_rationals() {
        assert_eq!(rational_rate(30.0), "30");
        assert_eq!(rational_rate(29.97), "30000/1001");
        assert_eq!(rational_rate(12.5), "12500/1000");
    }
}
