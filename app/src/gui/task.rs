//! Background work: one task type for everything the app does off the UI
//! thread (loading a file, decoding a picture, matching, verifying,
//! calibrating, scanning a lens library), with its progress, a way to cancel
//! it, and a result that says so when the work stopped without one (a panic
//! in a decoder, a thread that died), so no view waits for it forever; and a
//! cache keyed by what the result depends on, so a view asks for the result of
//! its current key every frame and the work starts only when needed.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::sync::{Arc, Mutex};

/// How far a task has come, shared with the thread doing it.
#[derive(Debug, Default)]
pub struct Progress {
    done: AtomicUsize,
    total: AtomicUsize,
    stage: Mutex<String>,
    cancelled: AtomicBool,
}

impl Progress {
    /// Records `done` of `total` steps.
    pub fn set(&self, done: usize, total: usize) {
        self.done.store(done, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    /// Names the stage the work is in ("fitting", "matching frame pairs").
    pub fn stage(&self, stage: &str) {
        if let Ok(mut s) = self.stage.lock() {
            stage.clone_into(&mut s);
        }
    }

    /// Whether the user asked the work to stop: long work checks this
    /// between steps and returns early.
    pub fn cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    /// The cancel flag itself, for core functions that take one.
    pub fn cancel_flag(self: &Arc<Self>) -> impl Fn() -> bool + Send + Sync + 'static {
        let progress = Arc::clone(self);
        move || progress.cancelled()
    }
}

/// Work under way on its own thread.
pub struct Task<T> {
    what: &'static str,
    receiver: Receiver<Result<T, String>>,
    progress: Arc<Progress>,
}

impl<T: Send + 'static> Task<T> {
    /// Starts `work` on a new thread. `what` names it in messages ("the
    /// optical check"); `wake` is called after each progress report a view
    /// may want to draw, and when the work ends (a repaint request).
    pub fn spawn(
        what: &'static str,
        wake: impl Fn() + Send + Sync + 'static,
        work: impl FnOnce(&Reporter) -> Result<T, String> + Send + 'static,
    ) -> Self {
        let (sender, receiver) = channel();
        let progress = Arc::new(Progress::default());
        let reporter = Reporter {
            progress: Arc::clone(&progress),
            wake: Arc::new(wake),
        };
        std::thread::spawn(move || {
            let result = work(&reporter);
            // The receiver may be gone (the view dropped the task): nothing to tell.
            let _ = sender.send(result);
            (reporter.wake)();
        });
        Self {
            what,
            receiver,
            progress,
        }
    }
}

impl<T> Task<T> {
    /// The result once the work has ended: an error saying the work
    /// "stopped unexpectedly" when its thread ended without one.
    pub fn poll(&self) -> Option<Result<T, String>> {
        match self.receiver.try_recv() {
            Ok(result) => Some(result),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(self.stopped())),
        }
    }

    /// Waits for the result (tests and headless rendering).
    pub fn wait(&self) -> Result<T, String> {
        self.receiver.recv().unwrap_or_else(|_| Err(self.stopped()))
    }

    fn stopped(&self) -> String {
        format!("{} stopped unexpectedly", self.what)
    }

    /// Steps done and in all (0 of 0 before the first report).
    pub fn progress(&self) -> (usize, usize) {
        (
            self.progress.done.load(Ordering::Relaxed),
            self.progress.total.load(Ordering::Relaxed),
        )
    }

    /// The fraction done, 0–1 (0 before the first report).
    pub fn fraction(&self) -> f32 {
        match self.progress() {
            (_, 0) => 0.0,
            (done, total) => (done as f32 / total as f32).min(1.0),
        }
    }

    /// The stage last named, empty before any.
    pub fn stage(&self) -> String {
        self.progress
            .stage
            .lock()
            .map(|s| s.clone())
            .unwrap_or_default()
    }

    /// Asks the work to stop at its next check.
    pub fn cancel(&self) {
        self.progress.cancelled.store(true, Ordering::Relaxed);
    }

    /// What the task is ("the optical check").
    pub fn what(&self) -> &'static str {
        self.what
    }
}

/// What the work itself holds: where it reports its progress and learns it
/// was cancelled.
pub struct Reporter {
    progress: Arc<Progress>,
    wake: Arc<dyn Fn() + Send + Sync>,
}

impl Reporter {
    /// Records `done` of `total` steps and wakes the UI.
    pub fn set(&self, done: usize, total: usize) {
        self.progress.set(done, total);
        (self.wake)();
    }

    /// Names the stage the work is in and wakes the UI.
    pub fn stage(&self, stage: &str) {
        self.progress.stage(stage);
        (self.wake)();
    }

    /// Whether the user asked the work to stop.
    pub fn cancelled(&self) -> bool {
        self.progress.cancelled()
    }

    /// The shared progress, for core functions that poll a cancel flag.
    pub fn progress(&self) -> &Arc<Progress> {
        &self.progress
    }
}

/// The result for one key at a time: the finished one, the task making it,
/// or why the last attempt for a key failed (so a failing key is not retried
/// every frame until asked).
pub struct Keyed<K, T> {
    done: Option<(K, T)>,
    running: Option<(K, Task<T>)>,
    failed: Option<(K, String)>,
    generation: u64,
}

impl<K, T> Default for Keyed<K, T> {
    fn default() -> Self {
        Self {
            done: None,
            running: None,
            failed: None,
            generation: 0,
        }
    }
}

impl<K: PartialEq + Clone, T> Keyed<K, T> {
    /// Takes a finished task's result (or failure).
    pub fn poll(&mut self) {
        let Some(result) = self.running.as_ref().and_then(|(_, t)| t.poll()) else {
            return;
        };
        let Some((key, _)) = self.running.take() else {
            return;
        };
        self.land(key, result);
    }

    fn land(&mut self, key: K, result: Result<T, String>) {
        match result {
            Ok(value) => {
                self.done = Some((key, value));
                self.failed = None;
                self.generation += 1;
            }
            Err(why) => self.failed = Some((key, why)),
        }
    }

    /// Counts the results that have landed: it changes whenever the result does.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Makes sure the result for `key` is there or on its way: starts
    /// `start()` unless it is done, running, failed, or another key's task
    /// is still running (one at a time: it is polled first, then this key's
    /// is started). Returns whether a task was started.
    pub fn want(&mut self, key: &K, start: impl FnOnce() -> Task<T>) -> bool {
        self.poll();
        let have = self.done.as_ref().is_some_and(|(k, _)| k == key);
        let failed = self.failed.as_ref().is_some_and(|(k, _)| k == key);
        if have || failed || self.running.is_some() {
            return false;
        }
        self.running = Some((key.clone(), start()));
        true
    }

    /// The result for `key`, when it is there.
    pub fn get(&self, key: &K) -> Option<&T> {
        self.done.as_ref().filter(|(k, _)| k == key).map(|(_, v)| v)
    }

    /// The last result, whatever its key, with the key.
    pub fn latest(&self) -> Option<(&K, &T)> {
        self.done.as_ref().map(|(k, v)| (k, v))
    }

    /// Why the attempt for `key` failed, if it did.
    pub fn error(&self, key: &K) -> Option<&str> {
        self.failed
            .as_ref()
            .filter(|(k, _)| k == key)
            .map(|(_, e)| e.as_str())
    }

    /// Why the last attempt failed, whatever its key.
    pub fn last_error(&self) -> Option<&str> {
        self.failed.as_ref().map(|(_, e)| e.as_str())
    }

    /// The task under way, if any.
    pub fn running(&self) -> Option<&Task<T>> {
        self.running.as_ref().map(|(_, t)| t)
    }

    /// Whether a task is under way for `key`.
    pub fn running_for(&self, key: &K) -> bool {
        self.running.as_ref().is_some_and(|(k, _)| k == key)
    }

    /// Forgets a failure so the next [`Keyed::want`] tries again.
    pub fn retry(&mut self) {
        self.failed = None;
    }

    /// Cancels the task under way (its result, if it still comes, is kept
    /// only when it is not an error).
    pub fn cancel(&mut self) {
        if let Some((_, task)) = self.running.take() {
            task.cancel();
        }
    }

    /// Forgets everything (a new file is open).
    pub fn clear(&mut self) {
        self.cancel();
        self.done = None;
        self.failed = None;
    }

    /// Waits for the task under way and takes its result (tests, headless rendering).
    pub fn wait(&mut self) {
        if let Some((key, task)) = self.running.take() {
            let result = task.wait();
            self.land(key, result);
        }
    }

    /// Takes the finished result out, leaving nothing done.
    pub fn take(&mut self) -> Option<(K, T)> {
        self.done.take()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_task_that_panics_says_it_stopped() {
        let task: Task<u32> = Task::spawn("the test work", || {}, |_| panic!("boom"));
        let result = task.wait();
        assert_eq!(
            result.err().as_deref(),
            Some("the test work stopped unexpectedly")
        );
    }

    #[test]
    fn progress_and_cancel_reach_the_work() {
        let (go, wait) = channel::<()>();
        let task = Task::spawn(
            "counting",
            || {},
            move |r| {
                r.set(3, 10);
                r.stage("counting");
                let _ = wait.recv();
                Ok(r.cancelled())
            },
        );
        while task.progress() != (3, 10) {
            std::thread::yield_now();
        }
        assert!((task.fraction() - 0.3).abs() < 1e-6);
        assert_eq!(task.stage(), "counting");
        task.cancel();
        go.send(()).expect("the work waits");
        assert_eq!(task.wait(), Ok(true), "the work saw the cancel");
    }

    #[test]
    fn a_keyed_cache_starts_once_per_key_and_remembers_failures() {
        let started = Arc::new(AtomicUsize::new(0));
        let start = |v: Result<u32, String>| {
            let started = Arc::clone(&started);
            move || {
                started.fetch_add(1, Ordering::Relaxed);
                Task::spawn("work", || {}, move |_| v)
            }
        };
        let mut cache: Keyed<u32, u32> = Keyed::default();
        assert!(cache.want(&1, start(Ok(10))));
        cache.wait();
        assert_eq!(cache.get(&1), Some(&10));
        assert!(!cache.want(&1, start(Ok(11))), "done: not started again");
        assert!(cache.want(&2, start(Err("bad".into()))));
        cache.wait();
        assert_eq!(cache.error(&2), Some("bad"));
        assert_eq!(cache.get(&2), None);
        assert!(
            !cache.want(&2, start(Ok(0))),
            "a failure is not retried by itself"
        );
        cache.retry();
        assert!(cache.want(&2, start(Ok(20))));
        cache.wait();
        assert_eq!(cache.get(&2), Some(&20));
        assert_eq!(started.load(Ordering::Relaxed), 3);
    }
}
