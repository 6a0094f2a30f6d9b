//! The optical check run off the UI thread: every frame decoded, turned grey
//! and matched with the next (`core::verify`), with its progress; and the one
//! picture the view draws the matches on.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::sync::{Arc, Mutex};

use gyrolens_core::check::Finding;
use gyrolens_core::clip::Clip;
use gyrolens_core::dic::gray::GrayImage;
use gyrolens_core::image::RgbaImage;
use gyrolens_core::picture::DecoderPreference;
use gyrolens_core::verify::clip::{VerifyReport, VerifySettings, verify_clip};
use gyrolens_core::verify::findings::findings;
use gyrolens_core::verify::rates::{PairRate, gyro_rates, pixel_rates};

use crate::gui::document::Source;
use crate::gui::frames::{SharedFrames, decode_frame};

/// What a verification depends on: a new key means a new run.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifyKey {
    /// The clip.
    pub source: Source,
    /// The decoder preference.
    pub decoder: DecoderPreference,
}

/// A finished verification and what the view draws from it.
pub struct Verified {
    /// What it was run for.
    pub key: VerifyKey,
    /// The report.
    pub report: VerifyReport,
    /// The rate each frame pair measures.
    pub pixel_rates: Vec<PairRate>,
    /// The gyro's rates under the fitted mapping, moved by the fitted offset (µs, deg/s).
    pub gyro_rates: Vec<(f64, [f64; 3])>,
    /// The report in words (as `gyrolens verify` prints it).
    pub lines: Vec<String>,
    /// Its findings (as `gyrolens check --optical` lists them).
    pub findings: Vec<Finding>,
}

/// What a job that died without a result says.
const STOPPED: &str = "the optical check stopped unexpectedly (the decoder failed)";

/// A verification under way.
pub struct Job {
    /// What it is for.
    pub key: VerifyKey,
    receiver: Receiver<Result<Verified, String>>,
    progress: Arc<(AtomicUsize, AtomicUsize)>,
}

impl Job {
    /// Starts verifying `clip` for `key`.
    pub fn start(
        key: VerifyKey,
        clip: Arc<Clip>,
        frames: SharedFrames,
        notify: impl Fn() + Send + 'static,
    ) -> Self {
        let (sender, receiver) = channel();
        let progress = Arc::new((AtomicUsize::new(0), AtomicUsize::new(0)));
        let (job_key, counter) = (key.clone(), Arc::clone(&progress));
        std::thread::spawn(move || {
            let result = run(job_key, &clip, &frames, &mut |done, total| {
                counter.0.store(done, Ordering::Relaxed);
                counter.1.store(total, Ordering::Relaxed);
                notify();
            });
            let _ = sender.send(result);
            notify();
        });
        Self {
            key,
            receiver,
            progress,
        }
    }

    /// Frame pairs matched so far, and in all (0 before the first).
    pub fn progress(&self) -> (usize, usize) {
        (
            self.progress.0.load(Ordering::Relaxed),
            self.progress.1.load(Ordering::Relaxed),
        )
    }

    /// The result once it is there.
    pub fn poll(&self) -> Option<Result<Verified, String>> {
        match self.receiver.try_recv() {
            Ok(result) => Some(result),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(STOPPED.into())),
        }
    }

    /// Waits for the result (tests and headless rendering).
    pub fn wait(&self) -> Result<Verified, String> {
        self.receiver.recv().unwrap_or_else(|_| Err(STOPPED.into()))
    }
}

fn run(
    key: VerifyKey,
    clip: &Clip,
    frames: &SharedFrames,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Verified, String> {
    let mut frame = |n: usize| {
        decode_frame(&key.source, clip, frames, n, key.decoder)
            .map(|f| GrayImage::from_rgba(&f.image))
            .map_err(|e| e.to_string())
    };
    let report = verify_clip(clip, &mut frame, &VerifySettings::default(), progress)
        .map_err(|e| e.to_string())?;
    let offset_us = report.offset.as_ref().map_or(0.0, |o| o.offset_ms * 1e3);
    let evidence = &report.evidence;
    Ok(Verified {
        pixel_rates: pixel_rates(&evidence.observations, &evidence.lenses),
        gyro_rates: gyro_rates(&evidence.raw_gyro, report.fitted_mapping, offset_us),
        lines: crate::commands::verify::describe(&clip.file_name, &report),
        findings: findings(&report),
        report,
        key,
    })
}

/// A picture being decoded for the view.
pub struct PictureJob {
    /// The clip and decoder it is for.
    pub key: VerifyKey,
    /// The frame, 0-based.
    pub frame: usize,
    slot: Arc<Mutex<Option<Result<RgbaImage, String>>>>,
}

impl PictureJob {
    /// Starts decoding frame `frame` of `clip`.
    pub fn start(
        key: &VerifyKey,
        clip: Arc<Clip>,
        frames: SharedFrames,
        frame: usize,
        notify: impl Fn() + Send + 'static,
    ) -> Self {
        let slot = Arc::new(Mutex::new(None));
        let (out, job_key) = (Arc::clone(&slot), key.clone());
        std::thread::spawn(move || {
            let key = job_key;
            let picture = decode_frame(&key.source, &clip, &frames, frame, key.decoder)
                .map(|f| f.image)
                .map_err(|e| e.to_string());
            if let Ok(mut slot) = out.lock() {
                *slot = Some(picture);
            }
            notify();
        });
        Self {
            key: key.clone(),
            frame,
            slot,
        }
    }

    /// The picture once decoded.
    pub fn take(&self) -> Option<Result<RgbaImage, String>> {
        self.slot.lock().ok()?.take()
    }
}
