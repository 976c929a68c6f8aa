//! Many [`Episode`]s on worker threads, all stepped in one call: the vectorized environment's
//! engine. Episode i lives on worker ⌊i·W/n⌋ from its start to its end (an episode is not
//! `Send`: the BDF integrator keeps non-`Send` state), and a call sends every worker one job
//! over its own episodes and collects the answers in episode order. Episodes do not interact,
//! so results do not depend on the number of workers.

use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;
use std::thread::JoinHandle;

use super::Episode;
use crate::error::Error;

/// What [`EpisodeBatch::map`] calls for every slot: its index and its episode (if any).
pub type SlotFn<R> = Arc<dyn Fn(usize, &mut Option<Episode>) -> R + Send + Sync>;

/// A job for one worker: its episodes and their global indices.
type Job = Box<dyn FnOnce(&mut [Option<Episode>], usize) + Send>;

struct Worker {
    jobs: Option<Sender<Job>>,
    handle: Option<JoinHandle<()>>,
    /// Index of its first episode; it holds `count`.
    first: usize,
    count: usize,
}

/// `n` episode slots on worker threads (a slot is empty until an episode starts in it).
pub struct EpisodeBatch {
    workers: Vec<Worker>,
    n: usize,
}

impl EpisodeBatch {
    /// `n` empty slots on `threads` workers (at most one per slot, at least one).
    pub fn new(n: usize, threads: usize) -> Result<EpisodeBatch, Error> {
        let w = threads.clamp(1, n.max(1));
        let mut workers = Vec::with_capacity(w);
        for k in 0..w {
            let (first, end) = (k * n / w, (k + 1) * n / w);
            let (tx, rx): (Sender<Job>, Receiver<Job>) = channel();
            let count = end - first;
            // A worker says whether it could make its slots (episodes are not `Send`, so it
            // makes them itself): a batch too large for memory is an error of `new`, not an
            // abort of the process in a worker thread.
            let (made_tx, made_rx) = channel::<bool>();
            let handle = std::thread::Builder::new()
                .name(format!("shepherd-episodes-{k}"))
                .spawn(move || {
                    // The workers are the parallelism: one thread per episode.
                    crate::model::team::serial_here();
                    let mut slots: Vec<Option<Episode>> = Vec::new();
                    let made = slots.try_reserve_exact(count).is_ok();
                    let _ = made_tx.send(made);
                    if !made {
                        return;
                    }
                    slots.resize_with(count, || None);
                    while let Some(job) = receive(&rx) {
                        job(&mut slots, first);
                    }
                    // Episodes still running when the batch goes finish their recordings.
                    for e in slots.iter_mut().flatten() {
                        let _ = e.end();
                    }
                })
                .map_err(|e| Error::Worker(format!("cannot start a worker thread: {e}")))?;
            if made_rx.recv() != Ok(true) {
                drop(tx);
                let _ = handle.join();
                return Err(Error::Worker(format!(
                    "cannot hold {n} episodes: not enough memory"
                )));
            }
            workers.push(Worker {
                jobs: Some(tx),
                handle: Some(handle),
                first,
                count,
            });
        }
        Ok(EpisodeBatch { workers, n })
    }

    /// Number of slots.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no slots.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Number of worker threads.
    pub fn threads(&self) -> usize {
        self.workers.len()
    }

    /// Calls `f(i, slot_i)` for every slot, each on its worker, all workers at once; returns
    /// the answers in slot order.
    pub fn map<R: Send + 'static>(&self, f: SlotFn<R>) -> Result<Vec<R>, Error> {
        let mut answers = Vec::with_capacity(self.workers.len());
        for w in &self.workers {
            let (tx, rx) = channel::<Vec<R>>();
            let f = f.clone();
            let job: Job = Box::new(move |slots, first| {
                let out = slots
                    .iter_mut()
                    .enumerate()
                    .map(|(k, e)| f(first + k, e))
                    .collect();
                let _ = tx.send(out);
            });
            let sent = w.jobs.as_ref().is_some_and(|j| j.send(job).is_ok());
            answers.push((sent, rx, w.count));
        }
        let mut out = Vec::with_capacity(self.n);
        for (k, (sent, rx, count)) in answers.into_iter().enumerate() {
            match receive(&rx) {
                Some(part) if sent && part.len() == count => out.extend(part),
                _ => {
                    return Err(Error::Worker(format!(
                        "episode worker {k} (episodes {}..{}) stopped: a step panicked",
                        self.workers[k].first,
                        self.workers[k].first + count
                    )))
                }
            }
        }
        Ok(out)
    }
}

/// How long a waiting thread polls before it sleeps. An environment's caller sends the next
/// step within microseconds of the last answer, and waking a sleeping thread costs tens of
/// microseconds on a virtual machine (measured: a sleeping round trip 70–85 µs, against a
/// few µs polling), more than a small swarm's whole step.
const SPIN: std::time::Duration = std::time::Duration::from_micros(200);

/// The next message, polling for [`SPIN`] before blocking; `None` once the sender is gone.
/// A waiting thread yields its core between polls: a caller's Python, another waiting
/// thread or another process may need it. Measured (2 cores, rkc, best of 3, one session):
/// 64 envs at N = 10, 137 000 env-steps/s yielding against 57 000 busy-spinning and 87 000
/// sleeping at once (which pays the wake-up every step); one env, N = 10, 21 000 steps/s
/// yielding against 16 000 busy-spinning, and with another process busy on the machine
/// 11 500 against 3 700 (N = 50: 8 600 against 2 600); the performance guide.
fn receive<T>(rx: &Receiver<T>) -> Option<T> {
    let start = std::time::Instant::now();
    loop {
        match rx.try_recv() {
            Ok(m) => return Some(m),
            Err(std::sync::mpsc::TryRecvError::Disconnected) => return None,
            Err(std::sync::mpsc::TryRecvError::Empty) if start.elapsed() < SPIN => {
                std::thread::yield_now();
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => return rx.recv().ok(),
        }
    }
}

impl Drop for EpisodeBatch {
    fn drop(&mut self) {
        for w in &mut self.workers {
            w.jobs.take();
        }
        for w in &mut self.workers {
            if let Some(h) = w.handle.take() {
                let _ = h.join();
            }
        }
    }
}
