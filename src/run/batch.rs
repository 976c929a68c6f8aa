//! Many [`Episode`]s stepped in one call: the vectorized environment's engine. `t` threads
//! step the slots, the caller's (thread 0) and `t − 1` workers. Thread k's share is the slots
//! ⌊k·n/t⌋ ..⌊(k+1)·n/t⌋: a call hands every worker the round, every thread takes the slots of
//! its own share one at a time from the share's counter, and a thread done with its own takes
//! what is left of the others' (episodes can move between threads); each answer is kept in its
//! slot's place. So on a quiet machine every episode stays on its thread's core and cache,
//! and a thread the system takes off its core (another process busy on the machine) holds up
//! only the episode it is stepping: the others take the rest of its share. The caller steps
//! instead of waiting, so there is no thread more than the cores, and one environment (`t` = 1)
//! is stepped with no hand-off at all.
//! Episodes do not interact, so results do not depend on the number of threads or on which
//! thread stepped which episode.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering::SeqCst};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::Episode;
use crate::error::Error;

/// What [`EpisodeBatch::map`] calls for every slot: its index and its episode (if any).
pub type SlotFn<R> = Arc<dyn Fn(usize, &mut Option<Episode>) -> R + Send + Sync>;

/// The slots, shared by the caller and the workers.
type Slots = Arc<Vec<Mutex<Option<Episode>>>>;

/// A round's work for a worker.
type Task = Box<dyn FnOnce() + Send>;

struct Worker {
    tasks: Option<Sender<Task>>,
    handle: Option<JoinHandle<()>>,
}

/// `n` episode slots stepped on the caller's thread and worker threads (a slot is empty until
/// an episode starts in it).
pub struct EpisodeBatch {
    slots: Slots,
    workers: Vec<Worker>,
    /// The first slot whose step panicked, if one did: its episode is in an unknown state,
    /// and the batch answers every later call with an error.
    broken: Mutex<Option<usize>>,
}

/// One call of [`EpisodeBatch::map`]: the slots of share k are claimed one at a time from
/// `next[k]` up to `end[k]`.
struct Round<R> {
    f: SlotFn<R>,
    slots: Slots,
    next: Vec<AtomicUsize>,
    end: Vec<usize>,
    done: AtomicUsize,
    /// Each slot's answer (`None` inside: its step panicked).
    answers: Vec<Mutex<Option<Option<R>>>>,
}

impl<R> Round<R> {
    /// Thread `k`'s part: the slots left of its own share, then of the others'.
    fn work(&self, k: usize) {
        let t = self.end.len();
        for share in (k..t).chain(0..k) {
            while let Some(i) = self.claim(share) {
                self.run(i);
            }
        }
    }

    /// The next unclaimed slot of `share`, if any.
    fn claim(&self, share: usize) -> Option<usize> {
        let i = self.next[share].fetch_add(1, SeqCst);
        (i < self.end[share]).then_some(i)
    }

    /// Runs slot `i`, keeping its answer (`None` if its step panicked: the panic is caught so
    /// that the thread lives on and the round ends).
    fn run(&self, i: usize) {
        let answer = {
            let mut slot = self.slots[i].lock().unwrap_or_else(|e| e.into_inner());
            catch_unwind(AssertUnwindSafe(|| (self.f)(i, &mut slot))).ok()
        };
        *self.answers[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(answer);
        self.done.fetch_add(1, SeqCst);
    }
}

impl EpisodeBatch {
    /// `n` empty slots on `threads` threads, the caller's and `threads − 1` workers (at most
    /// one thread per slot, at least the caller's).
    pub fn new(n: usize, threads: usize) -> Result<EpisodeBatch, Error> {
        let t = threads.clamp(1, n.max(1));
        let mut slots = Vec::new();
        slots
            .try_reserve_exact(n)
            .map_err(|_| Error::Worker(format!("cannot hold {n} episodes: not enough memory")))?;
        slots.resize_with(n, || Mutex::new(None));
        let mut workers = Vec::with_capacity(t - 1);
        for k in 1..t {
            let (tx, rx): (Sender<Task>, Receiver<Task>) = channel();
            let handle = std::thread::Builder::new()
                .name(format!("shepherd-episodes-{k}"))
                .spawn(move || {
                    // The threads are the parallelism: one thread per episode.
                    crate::model::team::serial_here();
                    while let Some(task) = receive(&rx) {
                        task();
                    }
                })
                .map_err(|e| Error::Worker(format!("cannot start a worker thread: {e}")))?;
            workers.push(Worker {
                tasks: Some(tx),
                handle: Some(handle),
            });
        }
        Ok(EpisodeBatch {
            slots: Arc::new(slots),
            workers,
            broken: Mutex::new(None),
        })
    }

    /// Number of slots.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether there are no slots.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Number of threads stepping the episodes: the caller's and the workers.
    pub fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Calls `f(i, slot_i)` for every slot, the slots spread over the caller's thread (on one
    /// core: [`crate::model::team::serial_while`]) and the workers; returns the answers in
    /// slot order.
    pub fn map<R: Send + 'static>(&self, f: SlotFn<R>) -> Result<Vec<R>, Error> {
        let stopped = |i: usize| Error::Worker(format!("episode {i} stopped: a step panicked"));
        let mut broken = self.broken.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = *broken {
            return Err(stopped(i));
        }
        let n = self.slots.len();
        let mut answers = Vec::with_capacity(n);
        answers.resize_with(n, || Mutex::new(None));
        let t = self.threads();
        let round = Arc::new(Round {
            f,
            slots: self.slots.clone(),
            next: (0..t).map(|k| AtomicUsize::new(k * n / t)).collect(),
            end: (0..t).map(|k| (k + 1) * n / t).collect(),
            done: AtomicUsize::new(0),
            answers,
        });
        for (k, w) in self.workers.iter().enumerate() {
            let r = round.clone();
            if let Some(tasks) = &w.tasks {
                // A worker that is gone (it cannot be: tasks catch their panics) leaves its
                // share to the others.
                let _ = tasks.send(Box::new(move || r.work(k + 1)));
            }
        }
        crate::model::team::serial_while(|| round.work(0));
        wait_until(|| round.done.load(SeqCst) == n);
        let mut out = Vec::with_capacity(n);
        for (i, a) in round.answers.iter().enumerate() {
            match a.lock().unwrap_or_else(|e| e.into_inner()).take() {
                Some(Some(r)) => out.push(r),
                _ => {
                    *broken = Some(i);
                    return Err(stopped(i));
                }
            }
        }
        Ok(out)
    }

    /// Ends every episode still running (as [`Episode::end`]: `interrupted`, its recordings
    /// finished); what dropping the batch does, for a caller that would rather do it at a
    /// time of its choosing (the Python module, without the GIL).
    pub fn end_running(&mut self) {
        for slot in self.slots.iter() {
            if let Some(e) = slot.lock().unwrap_or_else(|e| e.into_inner()).as_mut() {
                let _ = e.end();
            }
        }
    }
}

/// Waits until `done()`, polling for [`SPIN`] yielding the core, then in naps of 20 µs (the
/// threads still stepping were taken off their cores: the wait is a time slice).
fn wait_until(done: impl Fn() -> bool) {
    let start = Instant::now();
    while !done() {
        if start.elapsed() < SPIN {
            std::thread::yield_now();
        } else {
            std::thread::sleep(Duration::from_micros(20));
        }
    }
}

/// How long a waiting thread polls before it sleeps. An environment's caller sends the next
/// step within microseconds of the last answer, and waking a sleeping thread costs tens of
/// microseconds on a virtual machine (measured: a sleeping round trip 70–85 µs, against a
/// few µs polling), more than a small swarm's whole step.
const SPIN: Duration = Duration::from_micros(200);

/// The next message, polling for [`SPIN`] before blocking; `None` once the sender is gone.
/// A waiting thread yields its core between polls: a caller's Python, another waiting
/// thread or another process may need it. Measured (2 cores, rkc, best of 3, one session):
/// 64 envs at N = 10, 137 000 env-steps/s yielding against 57 000 busy-spinning and 87 000
/// sleeping at once (which pays the wake-up every step); one env, N = 10, 21 000 steps/s
/// yielding against 16 000 busy-spinning, and with another process busy on the machine
/// 11 500 against 3 700 (N = 50: 8 600 against 2 600); the performance guide.
fn receive<T>(rx: &Receiver<T>) -> Option<T> {
    let start = Instant::now();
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
            w.tasks.take();
        }
        for w in &mut self.workers {
            if let Some(h) = w.handle.take() {
                let _ = h.join();
            }
        }
        self.end_running();
    }
}
