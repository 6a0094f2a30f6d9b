//! A calibration run off the UI thread (`core::calibrate::session`), with
//! its progress, and the picture of the view the user looks at.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::sync::{Arc, Mutex};

use gyrolens_core::calibrate::input::Pictures;
use gyrolens_core::calibrate::session::{SessionReport, SessionSettings, Stage, run_session};
use gyrolens_core::dic::gray::GrayImage;

/// What a job that died without a result says.
const STOPPED: &str = "the calibration stopped unexpectedly";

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

/// A calibration under way.
pub struct Job {
    receiver: Receiver<Result<Calibrated, String>>,
    /// Pictures read, pictures in all, and whether fitting has begun (1).
    progress: Arc<[AtomicUsize; 3]>,
}

impl Job {
    /// Starts calibrating the pictures at `input`.
    pub fn start(
        input: PathBuf,
        settings: SessionSettings,
        notify: impl Fn() + Send + 'static,
    ) -> Self {
        let (sender, receiver) = channel();
        let progress = Arc::new([0, 0, 0].map(AtomicUsize::new));
        let counter = Arc::clone(&progress);
        std::thread::spawn(move || {
            let result = run(input, &settings, &mut |stage, done, total| {
                match stage {
                    Stage::Reading => {
                        counter[0].store(done + 1, Ordering::Relaxed);
                        counter[1].store(total, Ordering::Relaxed);
                    }
                    Stage::Fitting => counter[2].store(1, Ordering::Relaxed),
                }
                notify();
            });
            let _ = sender.send(result);
            notify();
        });
        Self { receiver, progress }
    }

    /// Pictures read so far and in all, and whether the fitting has begun.
    pub fn progress(&self) -> (usize, usize, bool) {
        (
            self.progress[0].load(Ordering::Relaxed),
            self.progress[1].load(Ordering::Relaxed),
            self.progress[2].load(Ordering::Relaxed) == 1,
        )
    }

    /// The result once it is there.
    pub fn poll(&self) -> Option<Result<Calibrated, String>> {
        match self.receiver.try_recv() {
            Ok(result) => Some(result),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(STOPPED.into())),
        }
    }

    /// Waits for the result (tests and headless rendering).
    pub fn wait(&self) -> Result<Calibrated, String> {
        self.receiver.recv().unwrap_or_else(|_| Err(STOPPED.into()))
    }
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
        lines: crate::commands::calibrate::describe(&name, &report),
        report,
        input,
        pictures: Arc::new(Mutex::new(pictures)),
    })
}

/// One of a run's pictures, read off the UI thread.
pub struct PictureJob {
    /// Its index among the pictures.
    pub index: usize,
    slot: Arc<Mutex<Option<Result<GrayImage, String>>>>,
}

impl PictureJob {
    /// Starts reading picture `index` of `pictures`.
    pub fn start(
        pictures: Arc<Mutex<Pictures>>,
        index: usize,
        notify: impl Fn() + Send + 'static,
    ) -> Self {
        let slot = Arc::new(Mutex::new(None));
        let out = Arc::clone(&slot);
        std::thread::spawn(move || {
            let picture = match pictures.lock() {
                Ok(mut p) => p.gray(index),
                Err(_) => Err("the pictures are unreadable after a failed read".into()),
            };
            if let Ok(mut slot) = out.lock() {
                *slot = Some(picture);
            }
            notify();
        });
        Self { index, slot }
    }

    /// The picture once read.
    pub fn take(&self) -> Option<Result<GrayImage, String>> {
        self.slot.lock().ok()?.take()
    }
}
