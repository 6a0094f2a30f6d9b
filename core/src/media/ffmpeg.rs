//! Video frames through the system `ffmpeg`: a running ffmpeg writes RGBA PAM
//! images of consecutive frames into a pipe, so stepping forward costs one
//! decode, and only a jump backwards or far ahead starts a new process.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex};

use super::error::PictureError;
use crate::images::limits::PixelLimit;
use crate::images::rgba::RgbaImage;

/// Frames ahead of a stream's position that are read through rather than
/// seeking anew (a seek costs a process start and a decode from the keyframe).
const READ_AHEAD: usize = 12;

/// The `ffmpeg` executable on PATH, if there is one.
pub fn find_ffmpeg() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| {
            dir.join(if cfg!(windows) {
                "ffmpeg.exe"
            } else {
                "ffmpeg"
            })
        })
        .find(|candidate| candidate.is_file())
}

/// The time to seek ffmpeg to for frame `index`: a quarter of the shortest
/// frame interval before its presentation time (from the first frame), so
/// rounding never skips it and the frame before it is already past.
pub(super) fn seek_time_s(times_us: &[f64], index: usize) -> Option<f64> {
    if index == 0 {
        return None;
    }
    let spacing = times_us
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .fold(f64::INFINITY, f64::min);
    let spacing = if spacing.is_finite() { spacing } else { 0.0 };
    Some(((times_us.get(index)? - times_us[0] - 0.25 * spacing) * 1e-6).max(0.0))
}

/// A running ffmpeg writing the frames of `file` from frame `next` on.
pub struct FfmpegStream {
    child: Child,
    frames: BufReader<ChildStdout>,
    last_error: Arc<Mutex<String>>,
    drain: Option<std::thread::JoinHandle<()>>,
    file: PathBuf,
    next: usize,
}

impl FfmpegStream {
    /// Starts `ffmpeg` on `file` at frame `index` (display order; `times_us`
    /// are the video's presentation times), without rotation, and scaled
    /// down (by area) to at most `max_width` px wide when that is given.
    pub fn start(
        ffmpeg: &Path,
        file: &Path,
        times_us: &[f64],
        index: usize,
        max_width: Option<u32>,
    ) -> Result<Self, PictureError> {
        let mut command = Command::new(ffmpeg);
        command.args([
            "-nostdin",
            "-hide_banner",
            "-loglevel",
            "error",
            "-noautorotate",
        ]);
        if let Some(t) = seek_time_s(times_us, index) {
            command.args(["-ss", &format!("{t:.6}")]);
        }
        command
            .arg("-i")
            .arg(file)
            .args(["-map", "0:v:0", "-an", "-sn", "-dn"]);
        if let Some(w) = max_width {
            command.args(["-vf", &format!("scale='min(iw,{w})':-2:flags=area")]);
        }
        command
            // One picture per coded frame: never duplicated or dropped to a rate.
            .args(["-vsync", "passthrough"])
            .args(["-f", "image2pipe", "-c:v", "pam", "-pix_fmt", "rgba", "-"])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = command
            .spawn()
            .map_err(|e| PictureError::Ffmpeg(format!("cannot run {}: {e}", ffmpeg.display())))?;
        let (Some(stdout), Some(stderr)) = (child.stdout.take(), child.stderr.take()) else {
            let _ = child.kill();
            return Err(PictureError::Ffmpeg("no pipe to ffmpeg".into()));
        };
        // Keep ffmpeg's last message, and never let its stderr pipe fill up.
        let last_error = Arc::new(Mutex::new(String::new()));
        let sink = Arc::clone(&last_error);
        let drain = std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if let Ok(mut last) = sink.lock()
                    && !line.trim().is_empty()
                {
                    *last = line.trim().to_owned();
                }
            }
        });
        Ok(Self {
            child,
            frames: BufReader::new(stdout),
            last_error,
            drain: Some(drain),
            file: file.to_path_buf(),
            next: index,
        })
    }

    /// Whether frame `index` of `file` is at most [`READ_AHEAD`] frames ahead.
    fn reaches(&self, file: &Path, index: usize) -> bool {
        self.file == file && index >= self.next && index - self.next <= READ_AHEAD
    }

    /// Reads on to frame `index` (which [`reaches`](Self::reaches)) and returns it.
    fn read_to(&mut self, index: usize) -> Result<RgbaImage, PictureError> {
        loop {
            let frame = read_pam(&mut self.frames).map_err(|e| self.explain(e))?;
            let Some(frame) = frame else {
                return Err(self.explain(PictureError::Ffmpeg(format!(
                    "the video ended before frame {}",
                    index + 1
                ))));
            };
            self.next += 1;
            if self.next > index {
                return Ok(frame);
            }
        }
    }

    /// `e`, or ffmpeg's own last message when it printed one (it says more).
    /// Stops ffmpeg first (it may still be running after writing bad output)
    /// and waits for its last words.
    fn explain(&mut self, e: PictureError) -> PictureError {
        let _ = self.child.kill();
        let _ = self.child.wait();
        if let Some(drain) = self.drain.take() {
            let _ = drain.join();
        }
        match self.last_error.lock().map(|m| m.clone()) {
            Ok(message) if !message.is_empty() => PictureError::Ffmpeg(message),
            _ => e,
        }
    }
}

impl Drop for FfmpegStream {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Frames through ffmpeg, keeping the stream between calls.
#[derive(Default)]
pub struct FfmpegFrames {
    stream: Option<FfmpegStream>,
    /// Frames wider than this are scaled down to it (`None`: as coded).
    pub max_width: Option<u32>,
}

impl FfmpegFrames {
    /// Frame `index` of `file`: read on from the running stream when it is a
    /// little ahead, else from a new ffmpeg seeked to it.
    pub fn frame(
        &mut self,
        ffmpeg: &Path,
        file: &Path,
        times_us: &[f64],
        index: usize,
    ) -> Result<RgbaImage, PictureError> {
        let mut stream = match self.stream.take() {
            Some(s) if s.reaches(file, index) => s,
            _ => FfmpegStream::start(ffmpeg, file, times_us, index, self.max_width)?,
        };
        let frame = stream.read_to(index)?;
        self.stream = Some(stream);
        Ok(frame)
    }
}

/// Reads one 8-bit RGBA PAM image (`P7`, `TUPLTYPE RGB_ALPHA`) from a stream;
/// `None` at the end of the stream before a header.
pub fn read_pam(reader: &mut impl BufRead) -> Result<Option<RgbaImage>, PictureError> {
    let bad = |what: &str| PictureError::Ffmpeg(format!("unreadable PAM output: {what}"));
    let (mut width, mut height, mut depth, mut maxval) = (None, None, None, None);
    let mut line = Vec::new();
    let mut first = true;
    loop {
        line.clear();
        let n = reader
            .read_until(b'\n', &mut line)
            .map_err(|e| bad(&e.to_string()))?;
        if n == 0 {
            return if first {
                Ok(None)
            } else {
                Err(bad("no ENDHDR"))
            };
        }
        let text = std::str::from_utf8(&line).map_err(|_| bad("header not text"))?;
        let text = text.trim_end();
        if first {
            if text != "P7" {
                return Err(bad("not P7"));
            }
            first = false;
            continue;
        }
        if text == "ENDHDR" {
            break;
        }
        let mut words = text.split_whitespace();
        let (Some(key), Some(value)) = (words.next(), words.next()) else {
            continue;
        };
        let number = value.parse::<u32>().ok();
        match key {
            "WIDTH" => width = number,
            "HEIGHT" => height = number,
            "DEPTH" => depth = number,
            "MAXVAL" => maxval = number,
            _ => {}
        }
    }
    let (Some(width), Some(height)) = (width, height) else {
        return Err(bad("no WIDTH or HEIGHT"));
    };
    if depth != Some(4) || maxval != Some(255) {
        return Err(bad(&format!(
            "DEPTH {depth:?}, MAXVAL {maxval:?}; expected 4 and 255"
        )));
    }
    PixelLimit::default()
        .check(u64::from(width), u64::from(height))
        .map_err(|e| bad(&e))?;
    let expected = width as u64 * height as u64 * 4;
    let mut data = Vec::new();
    reader
        .take(expected)
        .read_to_end(&mut data)
        .map_err(|e| bad(&e.to_string()))?;
    if (data.len() as u64) < expected {
        return Err(bad(&format!(
            "{} bytes of pixels, {width}×{height}×4 = {expected} expected",
            data.len()
        )));
    }
    Ok(Some(RgbaImage {
        width,
        height,
        data,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pam_images_are_read_one_after_another_and_short_data_named() {
        let mut pam = Vec::new();
        for v in [1u8, 9] {
            pam.extend_from_slice(
                b"P7\nWIDTH 2\nHEIGHT 1\nDEPTH 4\nMAXVAL 255\nTUPLTYPE RGB_ALPHA\nENDHDR\n",
            );
            pam.extend_from_slice(&[v; 8]);
        }
        let mut reader = std::io::Cursor::new(pam.clone());
        let a = read_pam(&mut reader).unwrap().unwrap();
        assert_eq!((a.width, a.height, a.data[0]), (2, 1, 1));
        assert_eq!(read_pam(&mut reader).unwrap().unwrap().data, [9; 8]);
        assert!(
            read_pam(&mut reader).unwrap().is_none(),
            "the end of the stream"
        );
        pam.truncate(pam.len() - 1);
        let mut reader = std::io::Cursor::new(pam);
        read_pam(&mut reader).unwrap();
        let e = read_pam(&mut reader).unwrap_err().to_string();
        assert!(e.contains("7 bytes of pixels, 2×1×4 = 8 expected"), "{e}");
        assert!(read_pam(&mut std::io::Cursor::new(b"P6\n".to_vec())).is_err());
        let e = read_pam(&mut std::io::Cursor::new(b"P7\nWIDTH 2\n".to_vec())).unwrap_err();
        assert!(e.to_string().contains("no ENDHDR"), "{e}");
        let huge = b"P7\nWIDTH 40000\nHEIGHT 40000\nDEPTH 4\nMAXVAL 255\nENDHDR\n";
        let e = read_pam(&mut std::io::Cursor::new(huge.to_vec())).unwrap_err();
        assert!(e.to_string().contains("megapixels"), "{e}");
    }

    #[test]
    fn seek_lands_a_quarter_frame_early() {
        let times = [1000.0, 34333.0, 67666.0, 101000.0];
        assert_eq!(seek_time_s(&times, 0), None);
        let t = seek_time_s(&times, 2).unwrap();
        assert!((t - (66666.0 - 0.25 * 33333.0) * 1e-6).abs() < 1e-9, "{t}");
        assert_eq!(seek_time_s(&times, 9), None, "past the end");
    }
}
