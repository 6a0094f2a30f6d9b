//! A calibration's work, run off the UI thread (`core::calibrate::session`)
//! with its progress, and the picture of the view the user looks at.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use gyrolens_core::calibrate::input::Pictures;
use gyrolens_core::calibrate::session::{SessionReport, SessionSettings, Stage, run_session};
use gyrolens_core::images::limits::PixelLimit;
use gyrolens_core::images::rgba::RgbaImage;

use crate::gui::task::Reporter;

/// A finished calibration.
pub struct Calibrated {
    /// The pictures' path.
    pub input: PathBuf,
    /// The report.
    pub report: SessionReport,
    /// The report in words (as `gyrolens calibrate` prints it).
    pub lines: Vec<String>,
    /// The pictures, kept open (the movie's index, its decoder, the clip's
    /// header read once) for the view to show any of them.
    pub pictures: Arc<Mutex<Pictures>>,
}

/// Calibrates the pictures at `input` (run as a task): pictures read, then
/// the fit, reported as the stage and the pictures read of all.
pub fn calibrate(
    input: PathBuf,
    settings: &SessionSettings,
    progress: &Reporter,
) -> Result<Calibrated, String> {
    run(input, settings, &mut |stage, done, total| match stage {
        Stage::Reading => {
            progress.progress().stage("reading");
            progress.set(done + 1, total);
        }
        Stage::Fitting => progress.stage("fitting"),
    })
}

fn run(
    input: PathBuf,
    settings: &SessionSettings,
    progress: &mut dyn FnMut(Stage, usize, usize),
) -> Result<Calibrated, String> {
    let mut pictures = Pictures::open(&input).map_err(|e| e.to_string())?;
    let report = run_session(&mut pictures, settings, progress).map_err(|e| e.to_string())?;
    let name = input.file_name().map_or_else(
        || input.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    Ok(Calibrated {
        lines: gyrolens_core::calibrate::words::describe(&name, &report),
        report,
        input,
        pictures: Arc::new(Mutex::new(pictures)),
    })
}

/// Picture `index` of a run's pictures, in grey as the calibration saw it
/// (run as a task).
pub fn read_picture(pictures: &Mutex<Pictures>, index: usize) -> Result<Arc<RgbaImage>, String> {
    let gray = match pictures.lock() {
        Ok(mut p) => p.gray(index, PixelLimit::default())?,
        Err(_) => return Err("the pictures are unreadable after a failed read".into()),
    };
    let mut image = RgbaImage::new(gray.width as u32, gray.height as u32);
    for (pixel, v) in image.data.chunks_exact_mut(4).zip(&gray.data) {
        let v = v.round().clamp(0.0, 255.0) as u8;
        pixel.copy_from_slice(&[v, v, v, 255]);
    }
    Ok(Arc::new(image))
}
