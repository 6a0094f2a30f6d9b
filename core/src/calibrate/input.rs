//! Where a calibration's pictures come from: the frames of a video (any
//! movie with a video track, telemetry or not) or a folder of stills (PNG,
//! JPEG), read one at a time in grey.

use std::path::{Path, PathBuf};

use super::motion::Timing;
use crate::camera::timing::{ReadoutOrder, median_step};
use crate::clip::{Clip, VideoInfo};
use crate::container::Movie;
use crate::container::tree::BoxTree;
use crate::images::gray::GrayImage;
use crate::images::limits::PixelLimit;
use crate::lens::source::clip_facts;
use crate::media::frames::{DecoderPreference, FrameReader};
use crate::media::still::read_still;
use crate::profile::ProfileFacts;
use crate::schema::header::clip_metadata::ReadoutDirection;
use crate::source::FileSource;

/// Why the pictures cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The path cannot be read.
    #[error("cannot read {path}: {error}")]
    Io {
        /// The path.
        path: String,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The folder holds no PNG or JPEG.
    #[error("{0} holds no PNG or JPEG stills")]
    NoStills(String),
    /// The file is not a movie with a video track.
    #[error("{path} has no video track ({tracks})")]
    NoVideo {
        /// The file.
        path: String,
        /// What tracks it has.
        tracks: String,
    },
    /// No decoder can read the video here.
    #[error("{0}")]
    Decoder(String),
}

/// Pictures to calibrate from.
pub enum Pictures {
    /// A video's frames.
    Video(Box<VideoPictures>),
    /// Still images, in file-name order.
    Stills(Vec<PathBuf>),
}

/// A video's frames through one decoder.
pub struct VideoPictures {
    path: PathBuf,
    movie: Movie,
    video: VideoInfo,
    frames: FrameReader,
    camera: Option<ProfileFacts>,
    /// The readout the telemetry header states, ms (0 for a global shutter).
    stated_readout_ms: Option<f64>,
}

/// Whether a file name is a still this reads.
fn is_still(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
}

/// File names in the order people number them: runs of digits compared as
/// numbers (`left2` before `left10`), the rest as text.
fn natural_order(a: &Path, b: &Path) -> std::cmp::Ordering {
    fn runs(path: &Path) -> Vec<(bool, String)> {
        let name = path.to_string_lossy();
        let mut out: Vec<(bool, String)> = Vec::new();
        for c in name.chars() {
            let digit = c.is_ascii_digit();
            match out.last_mut() {
                Some((d, run)) if *d == digit => run.push(c),
                _ => out.push((digit, c.to_string())),
            }
        }
        out
    }
    let key = |(digit, run): &(bool, String)| {
        let trimmed = run.trim_start_matches('0');
        // Numbers by length then digits (any size), text as it is.
        if *digit {
            (0, trimmed.len(), trimmed.to_owned())
        } else {
            (1, 0, run.clone())
        }
    };
    let (ra, rb) = (runs(a), runs(b));
    ra.iter()
        .map(key)
        .cmp(rb.iter().map(key))
        .then_with(|| a.cmp(b))
}

impl Pictures {
    /// A folder's stills, or a video file's frames.
    pub fn open(path: &Path) -> Result<Self, InputError> {
        let io = |error| InputError::Io {
            path: path.display().to_string(),
            error,
        };
        if path.is_dir() {
            let mut stills: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(io)?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && is_still(p))
                .collect();
            stills.sort_by(|a, b| natural_order(a, b));
            if stills.is_empty() {
                return Err(InputError::NoStills(path.display().to_string()));
            }
            return Ok(Self::Stills(stills));
        }
        let source = FileSource::open(path).map_err(io)?;
        let tree = BoxTree::read(&source);
        let movie = Movie::read(&source, &tree);
        let Some(video) = VideoInfo::of_movie(&movie) else {
            return Err(InputError::NoVideo {
                path: path.display().to_string(),
                tracks: crate::clip::describe_tracks(&movie.tracks),
            });
        };
        // A Gyroflow clip's header names the camera and its readout.
        let clip = Clip::read(&path.display().to_string(), &source, &mut |_| {}).ok();
        let camera = clip.as_ref().and_then(clip_facts);
        let stated_readout_ms = clip
            .as_ref()
            .and_then(|c| c.header()?.clip.as_ref())
            .map(|m| m.frame_readout_time_us / 1000.0);
        let frames = FrameReader::new(
            Box::new(source),
            Some(path.to_path_buf()),
            &video.codec,
            DecoderPreference::Auto,
        )
        .map_err(|e| InputError::Decoder(e.to_string()))?;
        Ok(Self::Video(Box::new(VideoPictures {
            path: path.to_path_buf(),
            movie,
            video,
            frames,
            camera,
            stated_readout_ms,
        })))
    }

    /// The files read: every still, or the video.
    pub fn files(&self) -> Vec<PathBuf> {
        match self {
            Self::Video(v) => vec![v.path.clone()],
            Self::Stills(s) => s.clone(),
        }
    }

    /// How many pictures there are.
    pub fn len(&self) -> usize {
        match self {
            Self::Video(v) => v.video.frame_times_us.len(),
            Self::Stills(s) => s.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether these are a video's frames (neighbours alike, so sampled),
    /// rather than stills (each its own view).
    pub fn is_video(&self) -> bool {
        matches!(self, Self::Video(_))
    }

    /// The video's frame rate, fps (`None` for stills).
    pub fn fps(&self) -> Option<f64> {
        match self {
            Self::Video(v) => v.video.frame_rate,
            Self::Stills(_) => None,
        }
    }

    /// What the video's telemetry header says of the camera (brand, model,
    /// lens, readout), when the video is a Gyroflow clip.
    pub fn camera(&self) -> Option<&ProfileFacts> {
        match self {
            Self::Video(v) => v.camera.as_ref(),
            Self::Stills(_) => None,
        }
    }

    /// The readout a video's telemetry header states, ms (0: a global
    /// shutter), when it has one.
    pub fn stated_readout_ms(&self) -> Option<f64> {
        match self {
            Self::Video(v) => v.stated_readout_ms,
            Self::Stills(_) => None,
        }
    }

    /// The timing of a video's frames `indices` (`None` for stills): their
    /// presentation times, the frame period, and the readout order the
    /// telemetry header names (top row first when it names none).
    pub fn timing(&self, indices: &[usize]) -> Option<Timing> {
        let Self::Video(v) = self else { return None };
        let times = &v.video.frame_times_us;
        let period_s = v
            .video
            .frame_rate
            .filter(|f| *f > 0.0)
            .map(|f| 1.0 / f)
            .or_else(|| median_step(times).map(|us| us * 1e-6))?;
        let direction = v
            .camera
            .as_ref()
            .and_then(|c| c.frame_readout_direction.as_deref())
            .and_then(ReadoutDirection::from_str_name)
            .unwrap_or(ReadoutDirection::TopToBottom);
        Some(Timing {
            times_s: indices
                .iter()
                .map(|&k| times.get(k).map_or(f64::NAN, |t| t * 1e-6))
                .collect(),
            period_s,
            order: ReadoutOrder::of(direction),
        })
    }

    /// Picture `index` named for a person: "frame 12 (0.400 s)" or a file name.
    pub fn label(&self, index: usize) -> String {
        match self {
            Self::Video(v) => {
                let times = &v.video.frame_times_us;
                let t = times.get(index).map_or(f64::NAN, |t| (t - times[0]) * 1e-6);
                format!("frame {index} ({t:.3} s)")
            }
            Self::Stills(s) => s.get(index).map_or_else(String::new, |p| {
                p.file_name()
                    .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into())
            }),
        }
    }

    /// Picture `index` in grey (a still over `limit` is refused).
    pub fn gray(&mut self, index: usize, limit: PixelLimit) -> Result<GrayImage, String> {
        let label = self.label(index);
        let rgba = match self {
            Self::Video(v) => v
                .frames
                .frame(&v.movie, &v.video, index)
                .map_err(|e| format!("{label}: {e}"))?,
            Self::Stills(s) => {
                let path = s.get(index).ok_or_else(|| format!("no still {index}"))?;
                read_still(path, limit).map_err(|e| e.to_string())?
            }
        };
        Ok(GrayImage::from_rgba(&rgba))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stills_sort_as_people_number_them() {
        let mut names: Vec<PathBuf> = [
            "left10.jpg",
            "left2.jpg",
            "left1.jpg",
            "Left3.jpg",
            "left02b.jpg",
            "a/left9.png",
        ]
        .iter()
        .map(PathBuf::from)
        .collect();
        names.sort_by(|a, b| natural_order(a, b));
        let sorted: Vec<&str> = names.iter().map(|p| p.to_str().unwrap()).collect();
        assert_eq!(
            sorted,
            [
                "Left3.jpg",
                "a/left9.png",
                "left1.jpg",
                "left2.jpg",
                "left02b.jpg",
                "left10.jpg"
            ]
        );
    }
}
