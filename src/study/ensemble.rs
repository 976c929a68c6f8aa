//! The ensemble runner every study uses: a list of tasks, one shared queue (costliest first)
//! over worker threads, progress (a bar on a terminal, a line a minute in a log), Ctrl-C, and
//! results streamed back to the caller.
//!
//! Workers take the next task when they finish one, so long runs start at once and no core
//! idles while another works through a tail of them (a parallel iterator would split the list
//! into fixed halves instead). Each result goes to the caller's sink on the calling thread as
//! soon as it is done, in completion order; a task that panics comes back as an error, not a
//! crash. A task that an interrupt ended is not reported; the runner says it was interrupted.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use crate::error::{ConfigError, Error};
use crate::observe::{clock, progress_line, ProgressMode};
use crate::run::Limits;

/// How an ensemble runs: worker threads, the interrupt flag, the outside limits of each run,
/// and the progress report.
#[derive(Debug, Clone)]
pub struct Ensemble {
    /// Worker threads.
    pub jobs: usize,
    /// Set by Ctrl-C: no new task starts and running ones end as `interrupted`.
    pub interrupt: Arc<AtomicBool>,
    /// Wall-time budget of each run.
    pub max_wall: Option<f64>,
    /// Label and mode of the progress report; `None` reports nothing.
    pub progress: Option<(String, ProgressMode)>,
    /// Runs each worker thread's loop inside it (e.g. the Python module gives every worker a
    /// Python thread state once, so that a Python controller's calls are cheap).
    pub worker_scope: Option<WorkerScope>,
}

/// What each worker thread of an ensemble runs inside: a function that must call the loop it
/// is given exactly once.
#[derive(Clone)]
pub struct WorkerScope(pub Arc<dyn Fn(&mut WorkerLoop<'_>) + Send + Sync>);

/// A worker thread's loop over the tasks, as a [`WorkerScope`] receives it.
pub type WorkerLoop<'a> = dyn FnMut() + Send + 'a;

impl std::fmt::Debug for WorkerScope {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("WorkerScope")
    }
}

/// What an ensemble did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ran {
    /// Tasks whose result reached the sink.
    pub done: usize,
    /// Whether the interrupt stopped it before every task was done.
    pub interrupted: bool,
}

/// The number of worker threads a study may be given: at least one (`None`: every core). The
/// message names the option as the caller spells it (`--jobs`, `jobs`).
pub fn check_jobs(jobs: Option<usize>, option: &str) -> Result<(), ConfigError> {
    if jobs == Some(0) {
        return Err(ConfigError::new(format!("{option} must be at least 1")));
    }
    Ok(())
}

impl Ensemble {
    /// An ensemble on `jobs` threads (all cores if `None`), with no progress report.
    pub fn new(jobs: Option<usize>, interrupt: Arc<AtomicBool>) -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        Ensemble {
            jobs: jobs.unwrap_or(cores).max(1),
            interrupt,
            max_wall: None,
            progress: None,
            worker_scope: None,
        }
    }

    /// A fresh interrupt flag, for callers (tests, libraries) without Ctrl-C.
    pub fn no_interrupt() -> Arc<AtomicBool> {
        Arc::new(AtomicBool::new(false))
    }

    /// Reports progress labelled `label` on stderr in `mode` (none if `None`; see
    /// [`ProgressMode::stderr`]).
    pub fn with_progress(mut self, label: impl Into<String>, mode: Option<ProgressMode>) -> Self {
        self.progress = mode.map(|m| (label.into(), m));
        self
    }

    /// A wall-time budget for each run.
    pub fn with_max_wall(mut self, max_wall: Option<f64>) -> Self {
        self.max_wall = max_wall;
        self
    }

    /// The limits each run gets: the interrupt and the wall budget (a task adds its step limit).
    pub fn limits(&self) -> Limits {
        Limits {
            max_steps: None,
            max_wall: self.max_wall,
            interrupt: Some(self.interrupt.clone()),
        }
    }

    /// Runs `work` on every task, costliest first (`cost`, ties in list order), and hands each
    /// result to `sink(index, result)`, which returns a note for the progress report. `work`
    /// returns `Ok(None)` for a run the interrupt ended. An error from the sink stops the
    /// ensemble (running tasks are interrupted) and is returned.
    pub fn run<T, R>(
        &self,
        tasks: &[T],
        cost: impl Fn(&T) -> f64,
        work: impl Fn(&T, &Limits) -> Result<Option<R>, Error> + Sync,
        mut sink: impl FnMut(usize, Result<R, Error>) -> Result<String, Error>,
    ) -> Result<Ran, Error>
    where
        T: Sync,
        R: Send,
    {
        let mut order: Vec<usize> = (0..tasks.len()).collect();
        order.sort_by(|&a, &b| cost(&tasks[b]).total_cmp(&cost(&tasks[a])).then(a.cmp(&b)));
        let bar = self.bar(tasks.len());
        let mut lines = self.lines();
        let next = AtomicUsize::new(0);
        let limits = self.limits();
        let (tx, rx) = mpsc::channel::<(usize, Result<Option<R>, Error>)>();
        let mut done = 0;
        let mut failed: Option<Error> = None;
        std::thread::scope(|scope| {
            for _ in 0..self.jobs.min(tasks.len()) {
                let tx = tx.clone();
                let (order, next, limits, work) = (&order, &next, &limits, &work);
                let scoped = &self.worker_scope;
                scope.spawn(move || {
                    // Studies run one thread per run (the workers are the parallelism).
                    crate::model::team::serial_here();
                    let mut body = || loop {
                        if self.interrupt.load(Ordering::Relaxed) {
                            break;
                        }
                        let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) else {
                            break;
                        };
                        let result = catch_unwind(AssertUnwindSafe(|| work(&tasks[i], limits)))
                            .unwrap_or_else(|p| {
                                Err(Error::study(format!(
                                    "task {i} panicked: {}",
                                    panic_text(&p)
                                )))
                            });
                        if tx.send((i, result)).is_err() {
                            break;
                        }
                    };
                    match scoped {
                        Some(WorkerScope(around)) => around(&mut body),
                        None => body(),
                    }
                });
            }
            drop(tx);
            // In a log, wake at the report interval even when no run ends in it, so that a
            // shard of long runs still shows it is alive.
            while let Some(arrived) = next_answer(&rx, lines.as_ref().map(|l| l.every)) {
                // A run the interrupt ended (`Ok(None)`) is not reported, nor is anything
                // after the sink failed.
                if let Some((i, Some(result))) = arrived.map(|(i, r)| (i, r.transpose())) {
                    if failed.is_none() {
                        match sink(i, result) {
                            Ok(note) => {
                                done += 1;
                                if let Some(b) = &bar {
                                    b.set_message(note);
                                    b.inc(1);
                                } else if let Some(l) = lines.as_mut() {
                                    l.note = note;
                                }
                            }
                            Err(e) => {
                                self.interrupt.store(true, Ordering::Relaxed);
                                failed = Some(e);
                            }
                        }
                    }
                }
                if let Some(l) = lines.as_mut() {
                    l.report(done, tasks.len());
                }
            }
        });
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        match failed {
            Some(e) => Err(e),
            None => Ok(Ran {
                done,
                interrupted: done < tasks.len() && self.interrupt.load(Ordering::Relaxed),
            }),
        }
    }

    fn bar(&self, len: usize) -> Option<indicatif::ProgressBar> {
        let (label, ProgressMode::Live) = self.progress.as_ref()? else {
            return None;
        };
        let bar = indicatif::ProgressBar::new(len as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} runs  {elapsed_precise} elapsed, ETA {eta_precise}  {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_prefix(label.clone());
        Some(bar)
    }

    fn lines(&self) -> Option<Lines> {
        let (label, ProgressMode::Lines(every)) = self.progress.as_ref()? else {
            return None;
        };
        let now = Instant::now();
        Some(Lines {
            label: label.clone(),
            every: *every,
            start: now,
            last: now,
            note: String::new(),
        })
    }
}

/// Progress as plain lines in a log, at most one per `every`.
struct Lines {
    label: String,
    every: Duration,
    start: Instant,
    last: Instant,
    /// What the sink said of the last run done ("last: …").
    note: String,
}

impl Lines {
    fn report(&mut self, done: usize, len: usize) {
        if self.last.elapsed() < self.every {
            return;
        }
        self.last = Instant::now();
        let elapsed = self.start.elapsed();
        // The costliest runs go first, so this pace overstates what is left: say so.
        let left = if done > 0 && done < len {
            let rest = elapsed.mul_f64((len - done) as f64 / done as f64);
            format!(", at most about {} left at this pace", clock(rest))
        } else {
            String::new()
        };
        let note = if self.note.is_empty() {
            String::new()
        } else {
            format!(" ({})", self.note)
        };
        progress_line(&format!(
            "{}: {done}/{len} runs ({:.0}%), {} elapsed{left}{note}",
            self.label,
            100.0 * done as f64 / len.max(1) as f64,
            clock(elapsed)
        ));
    }
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// The next answer of a worker: `Some(None)` when `every` (a log's report interval) passed
/// without one, `None` once every worker is done.
fn next_answer<M>(rx: &mpsc::Receiver<M>, every: Option<std::time::Duration>) -> Option<Option<M>> {
    match every {
        Some(e) => match rx.recv_timeout(e) {
            Ok(m) => Some(Some(m)),
            Err(mpsc::RecvTimeoutError::Timeout) => Some(None),
            Err(mpsc::RecvTimeoutError::Disconnected) => None,
        },
        None => rx.recv().ok().map(Some),
    }
}
