//! Parameter studies (Fig. 2, success-rate maps): many seeded runs per cell of varied keys,
//! swarm size and controller, reduced to outcomes per group and statistics on a time grid.
//!
//! A sweep file is an experiment file with a `[sweep]` section:
//!
//! ```toml
//! [sweep]
//! n_sheep = [10, 20, 50, 100, 200]
//! controllers = ["lyapunov", "farthest"]
//! seeds = [1, 100]        # first and last, inclusive
//! grid = 0.5              # aggregation grid spacing (s)
//!
//! [sweep.vary]            # optional: any experiment key → its values; cells are the product
//! "model.K1" = [1.25, 1.5, 2, 3]
//! "model.l_y" = [0.25, 0.5, 1.0]
//! ```
//!
//! Runs are independent tasks in a fixed order (cell, size, controller, seed), run by the
//! ensemble runner. Each finished run is appended to `runs.jsonl` and flushed at once, so an
//! interrupted sweep loses at most the runs in flight and the same command resumes it.
//! `--shard K/M` takes tasks i with i mod M = K−1; `merge` combines shard folders. Every
//! aggregate is computed from the sorted records alone, so a whole, a resumed and a
//! sharded-then-merged sweep give byte-identical `summary.csv` and `outcomes.csv`.

pub mod adaptive;
mod aggregate;
mod def;
mod failures;
mod figures;
mod merge;
mod open;
mod outcome;
pub mod slurm;
mod status;
mod store;

use std::path::{Path, PathBuf};

pub use aggregate::{aggregate, held_curves, mean_curves, outcome_values, screen_table};
pub use def::{
    cell_label, cell_values, describe_task, parse_shard, Manifest, Status, SweepDef, Task, Varied,
    DEFAULT_SWEEP,
};
pub use failures::record_failures_in;
pub use merge::merge;
pub use open::{open, open_as, open_fresh, run_sweep, Opened};
pub use outcome::{by_group, outcomes, reached, Coverage, Group, Outcome};
pub use status::{missing, read_status};
pub use store::read_jsonl;
pub use store::{canonical, read_runs, record_line, record_value, RunLog, RunRecord};

use crate::error::Error;
use crate::record::Values;

/// The outcome of [`run_sweep`].
#[derive(Debug)]
pub struct SweepReport {
    /// Tasks of this shard.
    pub total: usize,
    /// Done before this invocation.
    pub already_done: usize,
    /// Done now.
    pub ran: usize,
    /// Whether Ctrl-C stopped it.
    pub interrupted: bool,
    /// Files written by the aggregation.
    pub files: Vec<PathBuf>,
    /// Every run record of the folder, in task order (as `runs.jsonl` holds them once done).
    pub runs: Vec<RunRecord>,
    /// The values of `outcomes.csv`, one row per cell, N and law.
    pub outcomes: Values,
}

/// Why an adaptive sweep is not sharded: which cells run on is decided after each round.
pub const ADAPTIVE_LOCALLY: &str = "sweep.adaptive: an adaptive sweep decides after each batch \
     which cells go on, so it runs on one machine: drop --shard/--slurm (or [sweep.adaptive])";

/// Removes the files and folders `names` of a study folder (those that exist).
pub(crate) fn remove_records(dir: &Path, names: &[&str]) -> Result<(), Error> {
    for name in names {
        let path = dir.join(name);
        let removed = if path.is_dir() {
            std::fs::remove_dir_all(&path)
        } else {
            std::fs::remove_file(&path)
        };
        match removed {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(crate::error::FileError::new("remove", &path, e).into())
            }
            _ => {}
        }
    }
    Ok(())
}
