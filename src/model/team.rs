//! A team of helper threads that one right-hand-side evaluation is split over: the pair loop
//! of a large swarm ([`super::Swarm`] with `threads > 1`) hands it a fixed list of chunks,
//! and the caller and the helpers take chunks from a shared counter until none is left.
//!
//! Which thread runs a chunk is left to chance, so a chunk must write only its own memory;
//! the kernel then reduces the chunks' results in chunk order, and the result does not depend
//! on the number of threads. Helpers spin between jobs for `SPIN` (2 ms) before they sleep: the
//! integrator calls the RHS back to back, and waking a sleeping thread costs 70–85 µs on the
//! machines we measured, as much as a whole evaluation at N = 1 000.
//!
//! A helper that the system takes off its core in the middle of a chunk (another busy process
//! on the machine) holds the whole job up for a time slice, milliseconds against a chunk's
//! tens of microseconds: on two cores beside a busy process a team of two ran 20–30 % slower
//! than one thread. The caller keeps an account of what its helpers save and what they hold
//! up ([`Ledger`]) and runs jobs by itself while they cost more than they save; the result is
//! the same bits either way.

use std::sync::atomic::{
    AtomicPtr, AtomicU32, AtomicU64, AtomicUsize, Ordering::Relaxed, Ordering::SeqCst,
};
use std::sync::{Arc, Condvar, Mutex, OnceLock};
use std::time::{Duration, Instant};

/// How long an idle helper spins before it sleeps.
const SPIN: Duration = Duration::from_millis(2);

/// A job: run chunk `i` for every i below `count`.
struct Job<'a> {
    run: &'a (dyn Fn(usize) + Sync),
    done: AtomicUsize,
}

/// Most chunks in one job (the state word has 16 bits for them).
pub const MAX_CHUNKS: usize = 0xffff;

struct Shared {
    /// Generation (bits 32–63), chunk count (16–31) and next unclaimed chunk (0–15): a helper
    /// claims a chunk with one compare-and-swap, which fails once the job has been replaced.
    state: AtomicU64,
    /// The current job (valid while its chunks are not all done).
    job: AtomicPtr<Job<'static>>,
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
}

/// Jobs over which the caller weighs what the helpers save against what they hold up.
pub const WINDOW: u32 = 32;

/// Jobs the caller runs alone once the helpers cost more than they save, before it tries
/// them again (at N = 1 000 about a third of a second; a window that shows the same again
/// costs a few per cent of that).
pub const ALONE: u32 = 256;

/// The caller's account of its team, job by job: the helpers save the time their chunks would
/// have cost the caller, and cost the time the caller waits for them once its own chunks are
/// done. On a quiet machine it waits microseconds for a helper's last chunk; with another
/// process busy on the machine a helper taken off its core mid-chunk holds the job up for a
/// time slice (measured: 4 ms, every sixth job, against 0.6 ms of helpers' work a job at
/// N = 1 000 on two cores). When the waits of a [`WINDOW`] exceed half of what the helpers
/// saved, the next [`ALONE`] jobs run on the caller alone.
#[derive(Debug, Default)]
pub struct Ledger {
    jobs: AtomicU32,
    saved_ns: AtomicU64,
    waited_ns: AtomicU64,
    alone_left: AtomicU32,
}

impl Ledger {
    /// Whether the next job runs on the caller alone (counting it down if so).
    pub fn run_alone(&self) -> bool {
        let left = self.alone_left.load(Relaxed);
        if left > 0 {
            self.alone_left.store(left - 1, Relaxed);
        }
        left > 0
    }

    /// Notes a job of `count` chunks on the team: the caller ran `mine` of them in `own` and
    /// then `waited` for the rest.
    pub fn after_job(&self, count: usize, mine: usize, own: Duration, waited: Duration) {
        if mine == 0 {
            // The helpers ran every chunk: nothing to weigh their share against.
            return;
        }
        let saved = own.as_nanos() as u64 * (count - mine) as u64 / mine as u64;
        let saved = self.saved_ns.fetch_add(saved, Relaxed) + saved;
        let waited =
            self.waited_ns.fetch_add(waited.as_nanos() as u64, Relaxed) + waited.as_nanos() as u64;
        if self.jobs.fetch_add(1, Relaxed) + 1 < WINDOW {
            return;
        }
        if 2 * waited > saved {
            self.alone_left.store(ALONE, Relaxed);
        }
        self.jobs.store(0, Relaxed);
        self.saved_ns.store(0, Relaxed);
        self.waited_ns.store(0, Relaxed);
    }
}

/// `threads − 1` helpers and the calling thread.
pub struct Team {
    shared: Arc<Shared>,
    threads: usize,
    requested: usize,
    /// One caller at a time; a second caller runs its chunks alone (same result).
    busy: Mutex<()>,
    /// What the helpers save and cost (used under `busy`).
    ledger: Ledger,
}

impl Team {
    fn new(threads: usize) -> Team {
        let shared = Arc::new(Shared {
            state: AtomicU64::new(0),
            job: AtomicPtr::new(std::ptr::null_mut()),
            sleepers: AtomicUsize::new(0),
            lock: Mutex::new(()),
            wake: Condvar::new(),
        });
        let mut started = 1;
        for k in 1..threads {
            let s = shared.clone();
            let spawned = std::thread::Builder::new()
                .name(format!("shepherd-rhs-{k}"))
                .spawn(move || helper(&s));
            if spawned.is_ok() {
                started += 1;
            }
        }
        Team {
            shared,
            threads: started,
            requested: threads,
            busy: Mutex::new(()),
            ledger: Ledger::default(),
        }
    }

    /// Threads that work on a job, the caller included.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `run(i)` for every `i < count`, on the team and the calling thread; returns when
    /// all are done.
    pub fn run(&self, count: usize, run: &(dyn Fn(usize) + Sync)) {
        assert!(count <= MAX_CHUNKS, "too many chunks for one job");
        // The ledger is consulted only by the caller holding the team.
        let guard = self.busy.try_lock();
        if guard.is_err() || self.ledger.run_alone() {
            (0..count).for_each(run);
            return;
        }
        let job = Job {
            run,
            done: AtomicUsize::new(0),
        };
        let s = &self.shared;
        // SAFETY (lifetime): helpers load and use the pointer only after claiming a chunk
        // of this generation, and this function returns only once every chunk is done.
        let ptr = (&job as *const Job<'_>).cast_mut().cast::<Job<'static>>();
        s.job.store(ptr, SeqCst);
        let gen = ((s.state.load(SeqCst) >> 32) + 1) & 0xffff_ffff;
        s.state.store(gen << 32 | (count as u64) << 16, SeqCst);
        if s.sleepers.load(SeqCst) > 0 {
            let _l = s.lock.lock();
            s.wake.notify_all();
        }
        let start = Instant::now();
        let mut mine = 0;
        while let Some(i) = claim(s, gen) {
            run(i);
            job.done.fetch_add(1, SeqCst);
            mine += 1;
        }
        let own = start.elapsed();
        while job.done.load(SeqCst) < count {
            std::hint::spin_loop();
        }
        self.ledger
            .after_job(count, mine, own, start.elapsed() - own);
    }
}

/// The next chunk of generation `gen`, if any is left.
fn claim(s: &Shared, gen: u64) -> Option<usize> {
    let mut cur = s.state.load(SeqCst);
    loop {
        let (i, count) = ((cur & 0xffff) as usize, ((cur >> 16) & 0xffff) as usize);
        if cur >> 32 != gen || i >= count {
            return None;
        }
        match s.state.compare_exchange(cur, cur + 1, SeqCst, SeqCst) {
            Ok(_) => return Some(i),
            Err(now) => cur = now,
        }
    }
}

fn helper(s: &Shared) {
    let mut seen = 0u64;
    loop {
        let since = Instant::now();
        let gen = loop {
            let g = s.state.load(SeqCst) >> 32;
            if g != seen {
                break g;
            }
            if since.elapsed() < SPIN {
                std::hint::spin_loop();
                continue;
            }
            let mut l = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.sleepers.fetch_add(1, SeqCst);
            while s.state.load(SeqCst) >> 32 == seen {
                l = s.wake.wait(l).unwrap_or_else(|e| e.into_inner());
            }
            s.sleepers.fetch_sub(1, SeqCst);
        };
        seen = gen;
        while let Some(i) = claim(s, gen) {
            // SAFETY: the job of `gen` was stored before `gen` was published and is replaced
            // only after all its chunks are done; chunk i is claimed and not done, so the
            // caller is still waiting in `run` and the job is alive.
            unsafe {
                let job = &*s.job.load(SeqCst);
                (job.run)(i);
                job.done.fetch_add(1, SeqCst);
            }
        }
    }
}

/// The shared team of `threads` threads (created on first use, kept for the process).
pub fn team(threads: usize) -> Option<&'static Team> {
    static TEAMS: OnceLock<Mutex<Vec<&'static Team>>> = OnceLock::new();
    if threads < 2 {
        return None;
    }
    let mut teams = TEAMS
        .get_or_init(|| Mutex::new(Vec::new()))
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    if let Some(t) = teams.iter().find(|t| t.requested == threads) {
        return Some(t);
    }
    let t: &'static Team = Box::leak(Box::new(Team::new(threads)));
    teams.push(t);
    Some(t)
}

thread_local! {
    static SERIAL: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Marks the calling thread as one worker of many (a sweep's, a vector environment's): runs
/// on it keep one thread each, whatever their `run.threads`.
pub fn serial_here() {
    SERIAL.with(|s| s.set(true));
}

/// Runs `f` with the calling thread marked as [`serial_here`] for its duration (the caller's
/// share of a vector environment's step), then restores the mark it had.
pub fn serial_while<R>(f: impl FnOnce() -> R) -> R {
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            SERIAL.with(|s| s.set(self.0));
        }
    }
    let _restore = Restore(SERIAL.with(|s| s.replace(true)));
    f()
}

/// Whether the calling thread keeps its runs on one thread ([`serial_here`]).
pub fn is_serial_here() -> bool {
    SERIAL.with(|s| s.get())
}
