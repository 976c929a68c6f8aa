//! Long work off the GIL: on a worker thread that holds a Python thread state made once, while
//! the calling thread polls for signals (Ctrl-C interrupts the work, then raises
//! `KeyboardInterrupt`), with progress reported as the command line reports it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

use shepherd::observe::ProgressMode;
use shepherd::study::ensemble::WorkerLoop;
use shepherd::study::{Ensemble, WorkerScope};

use crate::ConfigError;

/// Runs `work` with the GIL released on a worker thread; the calling thread polls for
/// signals meanwhile. On Ctrl-C the interrupt flag is set and, once `work` has returned, the
/// `KeyboardInterrupt` is raised (what `work` returned is dropped: its files are finished).
pub(crate) fn detached<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(Arc<AtomicBool>) -> T + Send,
) -> PyResult<T> {
    let flag = Arc::new(AtomicBool::new(false));
    let (result, signal) = py.detach(|| {
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        std::thread::scope(|s| {
            let f = flag.clone();
            let h = s.spawn(move || {
                let r = with_thread_state(|| work(f));
                let _ = tx.send(());
                r
            });
            let mut signal: Option<PyErr> = None;
            loop {
                match rx.recv_timeout(Duration::from_millis(50)) {
                    Ok(()) | Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                        if signal.is_none() {
                            if let Err(e) = Python::attach(|py| py.check_signals()) {
                                flag.store(true, Ordering::SeqCst);
                                signal = Some(e);
                            }
                        }
                    }
                }
            }
            (h.join(), signal)
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    result.map_err(|_| PyRuntimeError::new_err("shepherd: the run's worker thread panicked"))
}

/// Runs `f` on this (non-Python) thread with a Python thread state made once and the GIL
/// released: a Python controller's calls inside then only re-take the GIL (cheap) instead of
/// making and dropping a thread state each time (8.4 µs against 0.5 µs per call).
pub(crate) fn with_thread_state<T>(f: impl FnOnce() -> T + Send) -> T
where
    T: Send,
{
    Python::attach(|py| py.detach(f))
}

/// The progress report of a call given `progress` seconds between lines in a log (`None`:
/// no report); on a terminal it is the command line's redrawn line or bar.
pub(crate) fn progress_mode(every: Option<f64>) -> PyResult<Option<ProgressMode>> {
    let Some(s) = every else { return Ok(None) };
    let every = shepherd::observe::progress_interval(s)
        .map_err(|why| ConfigError::new_err(format!("progress: {s}: {why}")))?;
    Ok(ProgressMode::stderr(true, every))
}

/// An ensemble whose workers each hold a Python thread state ([`with_thread_state`]).
pub(crate) fn python_ensemble(jobs: Option<usize>, flag: Arc<AtomicBool>) -> Ensemble {
    let mut e = Ensemble::new(jobs, flag);
    e.worker_scope = Some(WorkerScope(Arc::new(|body: &mut WorkerLoop<'_>| {
        with_thread_state(body)
    })));
    e
}
