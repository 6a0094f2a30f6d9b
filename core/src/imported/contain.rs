//! A dependency's parser, contained: run on a thread of its own under a time
//! budget, its panic caught (and kept off the user's terminal), so that no
//! panic or hang of code that is not ours reaches the user. Memory is bounded
//! before the parser runs, by what its input may hold ([`super::read`]
//! screens the file first).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::sync::{Arc, Once};
use std::time::Duration;

/// The thread name prefix that marks contained work (its panics are not printed).
const THREAD_PREFIX: &str = "gyrolens-contained";

/// Why contained work gave no result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContainError {
    /// The work panicked.
    #[error("{what} failed inside (a panic: {message})")]
    Panicked {
        /// What the work was.
        what: String,
        /// The panic's message.
        message: String,
    },
    /// The work ran past its budget and was asked to stop.
    #[error("{what} took longer than {seconds:.0} s and was stopped")]
    TimedOut {
        /// What the work was.
        what: String,
        /// The budget, s.
        seconds: f64,
    },
}

/// Keeps the panics of contained threads off standard error (they are
/// reported as [`ContainError::Panicked`] instead); every other panic is
/// printed as before.
fn quiet_contained_panics() {
    static INSTALLED: Once = Once::new();
    INSTALLED.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let contained = std::thread::current()
                .name()
                .is_some_and(|n| n.starts_with(THREAD_PREFIX));
            if !contained {
                previous(info);
            }
        }));
    });
}

/// Runs `work` on a thread of its own, at most `budget` long: its result, or
/// why there is none. On a timeout `cancel` is set (work that polls it stops)
/// and the thread is left to finish alone.
pub fn contained<T: Send + 'static>(
    what: &str,
    budget: Duration,
    cancel: Arc<AtomicBool>,
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ContainError> {
    quiet_contained_panics();
    let (sender, receiver) = channel();
    let spawned = std::thread::Builder::new()
        .name(format!("{THREAD_PREFIX} {what}"))
        .spawn(move || {
            let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work));
            let _ = sender.send(outcome.map_err(|payload| {
                payload
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_owned())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "no message".into())
            }));
        });
    let Ok(handle) = spawned else {
        return Err(ContainError::Panicked {
            what: what.to_owned(),
            message: "no thread could be started".into(),
        });
    };
    let received = receiver.recv_timeout(budget);
    if received.is_ok() {
        // The work is over and the thread about to end: wait for it, so that
        // no thread outlives the call but one that ran out of time.
        let _ = handle.join();
    }
    match received {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(message)) => Err(ContainError::Panicked {
            what: what.to_owned(),
            message,
        }),
        Err(RecvTimeoutError::Timeout) => {
            cancel.store(true, Ordering::Relaxed);
            Err(ContainError::TimedOut {
                what: what.to_owned(),
                seconds: budget.as_secs_f64(),
            })
        }
        Err(RecvTimeoutError::Disconnected) => Err(ContainError::Panicked {
            what: what.to_owned(),
            message: "the thread ended without a result".into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_and_a_hang_become_errors() {
        let cancel = Arc::new(AtomicBool::new(false));
        let e = contained("the test", Duration::from_secs(5), cancel.clone(), || {
            let v: Vec<u8> = Vec::new();
            v[3]
        })
        .unwrap_err();
        assert!(matches!(e, ContainError::Panicked { .. }), "{e}");
        assert!(e.to_string().contains("index out of bounds"), "{e}");
        let stop = cancel.clone();
        let e = contained(
            "the slow test",
            Duration::from_millis(50),
            cancel,
            move || {
                while !stop.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(1));
                }
            },
        )
        .unwrap_err();
        assert!(matches!(e, ContainError::TimedOut { .. }), "{e}");
        assert_eq!(
            contained("sums", Duration::from_secs(5), Arc::default(), || 2 + 2),
            Ok(4)
        );
    }
}
