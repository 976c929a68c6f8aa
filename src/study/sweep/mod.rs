//! Parameter sweeps (Fig. 2): many seeded runs per swarm size and controller, aggregated on a
//! common time grid.
//!
//! A sweep file is an experiment file with a `[sweep]` section:
//!
//! ```toml
//! [sweep]
//! n_sheep = [10, 20, 50, 100, 200]
//! controllers = ["lyapunov", "farthest"]
//! seeds = [1, 100]        # first and last, inclusive
//! grid = 0.5              # aggregation grid spacing (s)
//! ```
//!
//! Runs are independent tasks in a fixed order (size, controller, seed), run by the ensemble
//! runner. Each finished run is appended to `runs.jsonl` and flushed at once, so an
//! interrupted sweep loses at most the runs in flight and the same command resumes it.
//! `--shard K/M` takes tasks i with i mod M = K−1; `merge` combines shard folders. Every
//! aggregate is computed from the sorted records alone, so a whole, a resumed and a
//! sharded-then-merged sweep give byte-identical `summary.csv` and `outcomes.csv`.

mod aggregate;
mod def;
mod store;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

pub use aggregate::{aggregate, held_curves, mean_curves, outcomes, Outcome};
pub use def::{parse_shard, Manifest, SweepDef, Task, DEFAULT_SWEEP};
pub use store::{read_runs, RunLog, RunRecord};

use super::ensemble::Ensemble;
use crate::config::{ConfigError, Law};
use crate::error::Error;
use crate::observe::{ObserveError, Observer, Sample, SampleKind};
use crate::record::{create_dir, write_atomic};
use crate::run::{Limits, StopReason};

/// Collects |x_T| at grid samples.
#[derive(Default)]
struct GridCurve {
    values: Vec<f64>,
}

impl Observer for GridCurve {
    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        if s.kind == SampleKind::Grid {
            self.values.push(s.target_distance);
        }
        Ok(())
    }
}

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
}

/// Reads a folder's manifest, if it has one.
fn read_manifest(dir: &Path) -> Result<Option<Manifest>, ConfigError> {
    let path = dir.join("sweep.json");
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| ConfigError(format!("{}: not a sweep manifest: {e}", path.display()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(ConfigError(format!("cannot read {}: {e}", path.display()))),
    }
}

/// Runs the tasks of `shard` (K, M) that `out/runs.jsonl` does not hold yet on `ensemble`,
/// then aggregates what the folder holds.
pub fn run_sweep(
    def: &SweepDef,
    out: &Path,
    shard: (usize, usize),
    ensemble: &Ensemble,
) -> Result<SweepReport, Error> {
    let manifest = def.manifest();
    match read_manifest(out)? {
        Some(old) if old != manifest => {
            return Err(Error::output(format!(
                "{} holds a different sweep (its sweep.json differs); use another --out",
                out.display()
            )))
        }
        Some(_) => {}
        None => {
            create_dir(out)?;
            let text = serde_json::to_string_pretty(&manifest).expect("a manifest serialises");
            write_atomic(&out.join("sweep.json"), text.as_bytes())?;
        }
    }
    let runs_path = out.join("runs.jsonl");
    let (done, intact) = read_runs(&runs_path)?;
    let done_keys: BTreeSet<Task> = done.iter().map(|r| r.task.clone()).collect();
    let (k, m) = shard;
    let mine: Vec<Task> = def
        .tasks()
        .into_iter()
        .enumerate()
        .filter(|(i, _)| i % m == k - 1)
        .map(|(_, t)| t)
        .collect();
    let todo: Vec<Task> = mine
        .iter()
        .filter(|t| !done_keys.contains(t))
        .cloned()
        .collect();
    let mut log = RunLog::open(&runs_path, intact)?;
    // Cost grows as N², and the baseline rarely stops early.
    let cost =
        |t: &Task| (t.n_sheep as f64) * 2.0 + f64::from(u8::from(t.controller != Law::Lyapunov));
    let ran = ensemble.run(
        &todo,
        cost,
        |task, limits| run_task(def, task, limits),
        |i, rec| {
            let rec = rec?;
            log.append(&rec)?;
            let t = &todo[i];
            Ok(format!(
                "last: N={} {} seed {} → {}",
                t.n_sheep,
                t.controller,
                t.seed,
                rec.summary.stop_reason.as_str()
            ))
        },
    )?;
    let (all, _) = read_runs(&runs_path)?;
    let files = aggregate(&manifest, &all, out)?;
    Ok(SweepReport {
        total: mine.len(),
        already_done: mine.iter().filter(|t| done_keys.contains(t)).count(),
        ran: ran.done,
        interrupted: ran.interrupted,
        files,
    })
}

/// One task; `None` if it was interrupted (it is then not recorded).
fn run_task(def: &SweepDef, task: &Task, limits: &Limits) -> Result<Option<RunRecord>, Error> {
    let mut curve = GridCurve::default();
    let summary = def.experiment(task)?.run(&mut curve, limits)?;
    if summary.stop_reason == StopReason::Interrupted {
        return Ok(None);
    }
    Ok(Some(RunRecord {
        task: task.clone(),
        summary,
        x_T: curve.values,
    }))
}

/// Merges shard folders: their manifests must agree; records are combined (a task found in
/// several folders must have the same outcome) and aggregated into `out`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(usize, Vec<PathBuf>), Error> {
    let mut manifest: Option<Manifest> = None;
    let mut records: BTreeMap<Task, RunRecord> = BTreeMap::new();
    for d in dirs {
        let m = read_manifest(d)?.ok_or_else(|| {
            ConfigError(format!(
                "{}: not a sweep folder (no sweep.json)",
                d.display()
            ))
        })?;
        match &manifest {
            Some(first) if *first != m => {
                return Err(ConfigError(format!(
                    "{} is a different sweep from {} (sweep.json differs)",
                    d.display(),
                    dirs[0].display()
                ))
                .into())
            }
            _ => manifest = Some(m),
        }
        let (runs, _) = read_runs(&d.join("runs.jsonl"))?;
        for r in runs {
            if let Some(prev) = records.get(&r.task) {
                if prev.x_T != r.x_T || prev.summary.t_end != r.summary.t_end {
                    return Err(ConfigError(format!(
                        "N={} {} seed {} has different results in two folders",
                        r.task.n_sheep, r.task.controller, r.task.seed
                    ))
                    .into());
                }
            }
            records.insert(r.task.clone(), r);
        }
    }
    let manifest = manifest.ok_or_else(|| ConfigError("merge needs at least one folder".into()))?;
    create_dir(out)?;
    let all: Vec<RunRecord> = records.into_values().collect();
    let mut lines = String::new();
    for r in &all {
        lines.push_str(&serde_json::to_string(r).expect("a record serialises"));
        lines.push('\n');
    }
    write_atomic(&out.join("runs.jsonl"), lines.as_bytes())?;
    write_atomic(
        &out.join("sweep.json"),
        serde_json::to_string_pretty(&manifest)
            .expect("a manifest serialises")
            .as_bytes(),
    )?;
    let files = aggregate(&manifest, &all, out)?;
    Ok((all.len(), files))
}
