//! A loaded file (clip, checker report, plot data) and how it is loaded.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use gyrolens_core::check::{Options, Report, check_clip};
use gyrolens_core::clip::Clip;
use gyrolens_core::source::FileSource;
use gyrolens_core::summary::ClipSummary;

use super::series::PlotData;
use crate::gui::task::Reporter;

/// The bundled demo clip, embedded so the app opens it from any directory.
pub const DEMO_CLIP: &[u8] = include_bytes!("../../../../assets/demo.mp4");

/// What to load.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// The embedded demo clip.
    Demo,
    /// A file on disk.
    File(PathBuf),
}

impl Source {
    /// The full name (path) of it.
    pub fn name(&self) -> String {
        match self {
            Source::Demo => "demo.mp4 (bundled)".to_owned(),
            Source::File(p) => p.display().to_string(),
        }
    }

    /// The short name shown in the toolbar: the file name alone.
    pub fn short_name(&self) -> String {
        match self {
            Source::Demo => "demo.mp4 (bundled)".to_owned(),
            Source::File(p) => p.file_name().map_or_else(
                || p.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            ),
        }
    }
}

/// A loaded file.
pub struct Document {
    /// Where it came from.
    pub source: Source,
    /// The decoded clip.
    pub clip: Arc<Clip>,
    /// The checker's report.
    pub report: Report,
    /// The plot series, prepared once.
    pub plots: Vec<PlotData>,
    /// Each frame's start timestamp, µs (ascending when the file is sane).
    pub frame_starts_us: Vec<f64>,
    /// Each frame's end timestamp (last row's readout), µs.
    pub frame_ends_us: Vec<f64>,
    /// The clip's summary (streams, rates, tracks), computed once.
    pub summary: ClipSummary,
    /// Which lens profile the clip is read through instead of its own lens
    /// data (`gyrolens --lens`), in words.
    pub lens_note: Option<String>,
    /// Which load this is (each document its own): the views key their
    /// remembered zoom and pan by it, so another file opens unzoomed.
    pub generation: u64,
}

impl Document {
    /// Prepares a clip for display.
    pub fn new(source: Source, clip: Clip) -> Self {
        let report = check_clip(&clip, &Options::default());
        let plots = PlotData::all(&clip);
        let frame_starts_us = (0..clip.frames.len())
            .filter_map(|n| clip.frame(n).map(|f| f.start_timestamp_us))
            .collect();
        let frame_ends_us = (0..clip.frames.len())
            .filter_map(|n| clip.frame(n).map(|f| f.end_timestamp_us))
            .collect();
        let summary = ClipSummary::of(&clip);
        static LOADS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        Self {
            source,
            clip: Arc::new(clip),
            report,
            plots,
            frame_starts_us,
            frame_ends_us,
            summary,
            lens_note: None,
            generation: LOADS.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        }
    }

    /// The frame (0-based) whose span contains `t_us`, or the nearest one.
    pub fn frame_at(&self, t_us: f64) -> usize {
        let i = self.frame_starts_us.partition_point(|s| *s <= t_us);
        i.saturating_sub(1)
            .min(self.frame_starts_us.len().saturating_sub(1))
    }

    /// Time of the first frame's start, the zero of the time axis.
    pub fn origin_us(&self) -> f64 {
        self.frame_starts_us.first().copied().unwrap_or(0.0)
    }

    /// A camera-clock time `t_us` in the app's time base, with the camera
    /// clock beside it: "1.667 s since the first frame, camera 2000000 µs".
    /// Findings and telemetry fields speak the camera clock; the timelines
    /// and the toolbar count from the first frame.
    pub fn both_times(&self, t_us: f64) -> String {
        format!(
            "{:.3} s since the first frame, camera {t_us:.0} µs",
            (t_us - self.origin_us()) * 1e-6
        )
    }

    /// From the first frame's start to the last frame's end, µs.
    pub fn duration_us(&self) -> f64 {
        let end = self.frame_ends_us.iter().copied().fold(f64::MIN, f64::max);
        let last_start = self.frame_starts_us.last().copied().unwrap_or(0.0);
        (end.max(last_start) - self.origin_us()).max(0.0)
    }
}

/// Reads `source` into a document, reporting samples decoded as progress
/// (run as a [`Task`](crate::gui::task::Task), so the UI never blocks on a
/// large file), through the lens profile `lens` (a folder: its best match) if given.
pub fn load(source: Source, lens: Option<&Path>, progress: &Reporter) -> Result<Document, String> {
    let mut report = |p: gyrolens_core::clip::Progress| progress.set(p.done, p.total);
    let name = source.name();
    let clip = match &source {
        Source::Demo => Clip::read(&name, &DEMO_CLIP, &mut report),
        Source::File(path) => {
            let file = FileSource::open(path).map_err(|e| format!("cannot read {name}: {e}"))?;
            Clip::read(&name, &file, &mut report)
        }
    };
    let mut clip = clip.map_err(|e| e.to_string())?;
    let lens_note = match lens {
        Some(lens) => Some(with_profile(&mut clip, lens)?),
        None => None,
    };
    let mut doc = Document::new(source, clip);
    doc.lens_note = lens_note;
    Ok(doc)
}

/// Puts the profile at `lens` (a folder: its best match for `clip`) on every
/// frame of `clip`; which one, in words.
fn with_profile(clip: &mut Clip, lens: &Path) -> Result<String, String> {
    use gyrolens_core::lens::gyroflow::Reading;
    use gyrolens_core::lens::source::read_profile_file;
    let (path, why) = if lens.is_dir() {
        let (_, path, m) = gyrolens_core::lens::matching::best_profile(clip, lens)
            .ok_or_else(|| format!("{} holds no readable lens profile", lens.display()))?;
        let why = format!(
            " (the best match of {}: {})",
            lens.display(),
            m.reasons.join(", ")
        );
        (path, why)
    } else {
        (lens.to_path_buf(), String::new())
    };
    let loaded = read_profile_file(&path, &path.display().to_string(), Reading::Gyroflow)
        .map_err(|e| e.to_string())?;
    gyrolens_core::lens::apply::apply_profile(clip, &loaded);
    Ok(format!("lens: {}{why}", path.display()))
}
