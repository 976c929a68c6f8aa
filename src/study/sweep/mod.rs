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
mod figures;
mod outcome;
pub mod slurm;
mod store;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

pub use aggregate::{aggregate, held_curves, mean_curves, outcome_values, screen_table};
pub use def::{
    cell_label, cell_values, parse_shard, Manifest, Status, SweepDef, Task, Varied, DEFAULT_SWEEP,
};
pub use outcome::{by_group, outcomes, reached, Coverage, Group, Outcome};
pub use store::read_jsonl;
pub use store::{canonical, read_runs, record_line, record_value, RunLog, RunRecord};

use super::ensemble::{Ensemble, Ran};
use crate::config::{ConfigError, Experiment, Law, Source};
use crate::error::Error;
use crate::observe::{ObserveError, Observer, Sample, SampleKind};
use crate::record::{create_dir, write_atomic, FolderLock, Outputs, Values};
use crate::run::{run_experiment, Limits, RunRequest, RunResult, StopReason};
use crate::study::folder::files;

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
    /// Every run record of the folder, in task order (as `runs.jsonl` holds them once done).
    pub runs: Vec<RunRecord>,
    /// The values of `outcomes.csv`, one row per cell, N and law.
    pub outcomes: Values,
}

/// Reads a folder's manifest, if it has one.
fn read_manifest(dir: &Path) -> Result<Option<Manifest>, ConfigError> {
    let path = dir.join(files::SWEEP_MANIFEST);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| {
            ConfigError::new(format!("{}: not a sweep manifest: {e}", path.display()))
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(ConfigError::new(format!(
            "cannot read {}: {e}",
            path.display()
        ))),
    }
}

/// Why an adaptive sweep is not sharded: which cells run on is decided after each round.
pub const ADAPTIVE_LOCALLY: &str = "sweep.adaptive: an adaptive sweep decides after each batch \
     which cells go on, so it runs on one machine: drop --shard/--slurm (or [sweep.adaptive])";

/// The tasks of `tasks` without a record in `records`.
fn unrecorded(tasks: &[Task], records: &[RunRecord]) -> Vec<Task> {
    let present: BTreeSet<&Task> = records.iter().map(|r| &r.task).collect();
    tasks
        .iter()
        .filter(|t| !present.contains(t))
        .cloned()
        .collect()
}

/// A sweep folder held for one shard: validated, locked, its records read.
pub struct Opened<'d> {
    def: &'d SweepDef,
    /// What the folder warns of (begun by another build).
    warnings: Vec<String>,
    out: PathBuf,
    shard: (usize, usize),
    manifest: Manifest,
    mine: Vec<Task>,
    todo: Vec<Task>,
    done_before: usize,
    log: RunLog,
    _lock: FolderLock,
}

/// Opens `out` for the tasks of `shard` (K, M): creates it or checks that it holds this sweep,
/// takes its lock, and reads what `runs.jsonl` holds. Everything that could make the sweep
/// refuse its folder is found here, before any run.
pub fn open<'d>(def: &'d SweepDef, out: &Path, shard: (usize, usize)) -> Result<Opened<'d>, Error> {
    open_as(def, out, shard, false)
}

/// [`open`], after removing what a sweep left in `out` (its records and status, its recorded
/// failures), whatever sweep that was: `--fresh`, to start over.
pub fn open_fresh<'d>(
    def: &'d SweepDef,
    out: &Path,
    shard: (usize, usize),
) -> Result<Opened<'d>, Error> {
    open_as(def, out, shard, true)
}

/// What a sweep keeps in its folder besides the tables and figures it makes from it: removed
/// by `--fresh`.
const RECORDS: [&str; 5] = [
    files::SWEEP_MANIFEST,
    files::RUNS,
    files::STATUS,
    "failures",
    super::folder::FOLDER_FILE,
];

/// [`open_fresh`] with `fresh`, else [`open`]: what both skins call.
pub fn open_as<'d>(
    def: &'d SweepDef,
    out: &Path,
    shard: (usize, usize),
    fresh: bool,
) -> Result<Opened<'d>, Error> {
    let manifest = def.manifest();
    if manifest.adaptive.is_some() && shard.1 > 1 {
        return Err(ConfigError::new(ADAPTIVE_LOCALLY).into());
    }
    let lock = super::StudyKind::Sweep.open(out, "sweep")?;
    if fresh {
        remove_records(out, &RECORDS)?;
    }
    match read_manifest(out)? {
        Some(old) if !old.same_sweep(&manifest) => {
            return Err(Error::output(
                out,
                format!(
                    "{} holds a different sweep (its sweep.json differs); use another --out, or \
                     --fresh to start over there",
                    out.display()
                ),
            ))
        }
        Some(old) => {
            if let Some(why) = old.law_mismatch(&manifest) {
                return Err(Error::output(
                    out,
                    format!(
                        "{}: {why}; run with --fresh to start over, or use another --out",
                        out.display()
                    ),
                ));
            }
            if old.laws.is_empty() {
                // A folder from before laws were recorded, whose built-in laws pass: it now
                // records them.
                let text = serde_json::to_string_pretty(&manifest).expect("a manifest serialises");
                write_atomic(&out.join(files::SWEEP_MANIFEST), text.as_bytes())?;
            }
        }
        None => {
            let text = serde_json::to_string_pretty(&manifest).expect("a manifest serialises");
            write_atomic(&out.join(files::SWEEP_MANIFEST), text.as_bytes())?;
        }
    }
    let warnings = super::folder::claim_folder(out)?.into_iter().collect();
    let runs_path = out.join(files::RUNS);
    let (done, intact) = read_runs(&runs_path)?;
    let (k, m) = shard;
    let mine: Vec<Task> = match &manifest.adaptive {
        Some(a) => adaptive::wanted(&manifest, a, &done),
        None => def
            .tasks()
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % m == k - 1)
            .map(|(_, t)| t)
            .collect(),
    };
    let todo = unrecorded(&mine, &done);
    Ok(Opened {
        def,
        warnings,
        out: out.to_path_buf(),
        shard,
        manifest,
        done_before: mine.len() - todo.len(),
        mine,
        todo,
        log: RunLog::open(&runs_path, intact)?,
        _lock: lock,
    })
}

impl Opened<'_> {
    /// Everything to warn of before running, for the command line to print and Python to
    /// `warnings.warn` alike: the sweep's own ([`SweepDef::warnings`]), then a folder begun by
    /// another build (its records then come from both; `shepherd provenance` says which).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = self.def.warnings();
        w.extend(self.warnings.iter().cloned());
        w
    }

    /// Tasks of the shard still to run.
    pub fn todo(&self) -> usize {
        self.todo.len()
    }

    /// Tasks of the shard already recorded.
    pub fn done_before(&self) -> usize {
        self.done_before
    }

    /// Runs what is left on `ensemble`, then aggregates what the folder holds; with
    /// `record_failures` K > 0, the first K runs of each group that did not reach are recorded
    /// in `failures/` first (see `record_failures`). An adaptive sweep runs in rounds, each the
    /// next batch of seeds of every (cell, N) that goes on, until none does.
    pub fn run(
        mut self,
        ensemble: &Ensemble,
        record_failures: usize,
    ) -> Result<SweepReport, Error> {
        let mut ran = self.run_round(ensemble)?;
        while let (Some(a), false) = (self.manifest.adaptive, ran.interrupted) {
            let (all, _) = read_runs(&self.out.join(files::RUNS))?;
            self.mine = adaptive::wanted(&self.manifest, &a, &all);
            self.todo = unrecorded(&self.mine, &all);
            if self.todo.is_empty() {
                break;
            }
            let round = self.run_round(ensemble)?;
            ran = Ran {
                done: ran.done + round.done,
                interrupted: round.interrupted,
            };
        }
        let (def, out) = (self.def, &self.out);
        let (all, _) = read_runs(&out.join(files::RUNS))?;
        // The log in task order, replacing the order the runs happened to finish in: a whole,
        // a resumed and a merged folder then hold the same runs.jsonl.
        if !ran.interrupted {
            write_atomic(&out.join(files::RUNS), canonical(&all).as_bytes())?;
        }
        let present: BTreeSet<&Task> = all.iter().map(|r| &r.task).collect();
        let done_now = self.mine.iter().filter(|t| present.contains(t)).count();
        write_status(
            out,
            &Status {
                shard: self.shard,
                tasks: self.mine.len(),
                done: done_now,
                complete: done_now == self.mine.len(),
                error: None,
            },
        )?;
        let reproduce = if record_failures > 0 && !ran.interrupted {
            Some(record_failures_in(
                def,
                &all,
                out,
                record_failures,
                ensemble,
            )?)
        } else {
            None
        };
        let (files, outcomes) = aggregate(&self.manifest, &all, out, reproduce.as_ref())?;
        let mut runs = all;
        runs.sort_by(|a, b| a.task.cmp(&b.task));
        Ok(SweepReport {
            total: self.mine.len(),
            // Of an adaptive sweep, the records of the looks it ended on that were there before.
            already_done: done_now - ran.done,
            ran: ran.done,
            interrupted: ran.interrupted,
            files,
            runs,
            outcomes,
        })
    }

    /// Runs the tasks in `todo`; a run that fails leaves the folder's status saying so.
    fn run_round(&mut self, ensemble: &Ensemble) -> Result<Ran, Error> {
        let (def, todo, log) = (self.def, &self.todo, &mut self.log);
        let raw = raw_laws(def);
        let cost = |t: &Task| {
            (t.n_sheep as f64) * 2.0 + f64::from(u8::from(raw.get(&t.controller) == Some(&true)))
        };
        let mut failed_at = None;
        let ran = ensemble.run(
            todo,
            cost,
            |task, limits| run_task(def, task, limits),
            |i, rec| {
                let rec = rec.inspect_err(|_| failed_at = Some(i))?;
                log.append(&rec)?;
                Ok(format!(
                    "last: {} → {}",
                    def.describe(&todo[i]),
                    rec.summary.stop_reason.as_str()
                ))
            },
        );
        let out = &self.out;
        match ran {
            Ok(ran) => Ok(ran),
            Err(e) => {
                // The folder says it is unfinished and why; the failed run has no record, so
                // the same command runs it again.
                let (all, _) = read_runs(&out.join(files::RUNS))?;
                let present: BTreeSet<&Task> = all.iter().map(|r| &r.task).collect();
                let done = self.mine.iter().filter(|t| present.contains(t)).count();
                let error = match failed_at {
                    Some(i) => format!("{}: {e}", def.describe(&todo[i])),
                    None => e.to_string(),
                };
                write_status(
                    out,
                    &Status {
                        shard: self.shard,
                        tasks: self.mine.len(),
                        done,
                        complete: false,
                        error: Some(error),
                    },
                )?;
                Err(e)
            }
        }
    }
}

/// Which of the sweep's laws are integrated raw (no sliding surface, like the baseline), for
/// the cost order of its tasks: cost grows as N², and a raw law rarely stops early.
fn raw_laws(def: &SweepDef) -> BTreeMap<Law, bool> {
    def.controllers
        .iter()
        .map(|l| {
            let sliding = def
                .base
                .with(|s| s.controller.law = l.clone())
                .and_then(|e| e.controller())
                .is_ok_and(|c| c.surface().is_some());
            (l.clone(), !sliding)
        })
        .collect()
}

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

/// Runs the tasks of `shard` (K, M) that `out/runs.jsonl` does not hold yet on `ensemble`,
/// then aggregates what the folder holds ([`open`], then [`Opened::run`]).
pub fn run_sweep(
    def: &SweepDef,
    out: &Path,
    shard: (usize, usize),
    ensemble: &Ensemble,
) -> Result<SweepReport, Error> {
    open(def, out, shard)?.run(ensemble, 0)
}

/// Records, for each group (cell, N, controller), its first `k` runs (by seed) that did not
/// reach the stop radius: each is run again with `.rrd` and `.mcap` recorders into
/// `out/failures/<name>.*`, and its experiment is written to `failures/<name>.toml`. A run
/// already recorded is not run again. Returns, per recorded task, the command that reproduces
/// it from the sweep folder. A re-run must end as its record did (runs are deterministic); a
/// run stopped by a wall limit is not recorded (it could not be reproduced).
pub fn record_failures_in(
    def: &SweepDef,
    records: &[RunRecord],
    out: &Path,
    k: usize,
    ensemble: &Ensemble,
) -> Result<BTreeMap<Task, String>, Error> {
    let dir = out.join("failures");
    let mut chosen: Vec<&RunRecord> = Vec::new();
    for rs in by_group(records).values() {
        chosen.extend(
            rs.iter()
                .filter(|r| !reached(r) && r.summary.stop_reason != StopReason::WallLimit)
                .take(k),
        );
    }
    let mut commands = BTreeMap::new();
    let mut todo: Vec<(Experiment, &RunRecord)> = Vec::new();
    for r in &chosen {
        let exp = def.experiment(&r.task)?.with(|s| {
            // The reproducing run writes everything a run writes, where a run writes it.
            s.output.csv = true;
            s.output.rrd = true;
            s.output.mcap = true;
            s.output.dir = "recordings".into();
        })?;
        commands.insert(
            r.task.clone(),
            format!("shepherd run failures/{}.toml", exp.name),
        );
        let done = ["toml", "rrd", "mcap"]
            .iter()
            .all(|ext| dir.join(format!("{}.{ext}", exp.name)).exists());
        if !done {
            todo.push((exp, r));
        }
    }
    if todo.is_empty() {
        return Ok(commands);
    }
    create_dir(&dir)?;
    let ensemble = ensemble.clone().with_progress("recording failures", None);
    let ran = ensemble.run(
        &todo,
        |(e, _)| e.n_sheep() as f64,
        |(exp, rec), limits| {
            let toml = exp.to_commented_toml();
            let outputs = Outputs {
                csv: false,
                rrd: true,
                mcap: true,
                viewer: None,
                force: true,
                csv_sheep: false,
            };
            let RunResult { summary, files, .. } = run_experiment(
                exp,
                RunRequest {
                    outputs,
                    dir: Some(dir.clone()),
                    limits: limits.clone(),
                    ..RunRequest::default()
                },
            )?;
            let summary = match super::admit(summary) {
                Ok(Some(s)) => s,
                interrupted_or_failed => {
                    // Not the recorded run: its files must not stand under its name.
                    for f in files.iter() {
                        let _ = std::fs::remove_file(f);
                    }
                    interrupted_or_failed?;
                    return Ok(None);
                }
            };
            let wrong = summary.t_end != rec.summary.t_end
                || summary.x_T_norm_final != rec.summary.x_T_norm_final;
            if wrong {
                for f in files.iter() {
                    let _ = std::fs::remove_file(f);
                }
                return Err(Error::study(format!(
                    "recording {} did not reproduce its run (t_end {} against {}): the sweep \
                     folder's records come from another build or machine",
                    exp.name, summary.t_end, rec.summary.t_end
                )));
            }
            write_atomic(&dir.join(format!("{}.toml", exp.name)), toml.as_bytes())?;
            Ok(Some(()))
        },
        |_, r| r.map(|_| String::new()),
    )?;
    if ran.interrupted {
        return Err(Error::Interrupted(
            "interrupted while recording failures; run the same command again to finish".into(),
        ));
    }
    Ok(commands)
}

/// One task; `None` if it was interrupted (it is then not recorded).
fn run_task(def: &SweepDef, task: &Task, limits: &Limits) -> Result<Option<RunRecord>, Error> {
    let mut curve = GridCurve::default();
    let Some(summary) = super::admit(def.experiment(task)?.run(&mut curve, limits)?)? else {
        return Ok(None);
    };
    Ok(Some(RunRecord {
        task: task.clone(),
        summary,
        x_T: curve.values,
        build: Some(crate::provenance::Provenance::process().build()),
    }))
}

fn write_status(dir: &Path, s: &Status) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(s).expect("a status serialises");
    Ok(write_atomic(&dir.join(files::STATUS), text.as_bytes())?)
}

/// A folder's `status.json`, if it has one.
pub fn read_status(dir: &Path) -> Option<Status> {
    let text = std::fs::read_to_string(dir.join(files::STATUS)).ok()?;
    serde_json::from_str(&text).ok()
}

/// The tasks of a sweep without a record in `records` (of an adaptive sweep: those its
/// looks under way want), with their places in the task order.
pub fn missing(manifest: &Manifest, records: &[RunRecord]) -> Vec<(usize, Task)> {
    let present: BTreeSet<&Task> = records.iter().map(|r| &r.task).collect();
    let wanted: Option<BTreeSet<Task>> = manifest.adaptive.map(|a| {
        adaptive::wanted(manifest, &a, records)
            .into_iter()
            .collect()
    });
    manifest
        .tasks()
        .into_iter()
        .enumerate()
        .filter(|(_, t)| !present.contains(t) && wanted.as_ref().is_none_or(|w| w.contains(t)))
        .collect()
}

/// `N=50 lyapunov seed 7`, with the cell's values first when the sweep varies keys.
pub fn describe_task(manifest: &Manifest, t: &Task) -> String {
    describe_in(&manifest.vary, t)
}

fn describe_in(vary: &[Varied], t: &Task) -> String {
    let cell = if vary.is_empty() {
        String::new()
    } else {
        format!("{} ", cell_label(vary, t.cell))
    };
    format!("{cell}N={} {} seed {}", t.n_sheep, t.controller, t.seed)
}

impl SweepDef {
    /// What to warn of before running: varied keys that a controller of the sweep ignores
    /// (its cells would repeat the same runs), and what its experiments warn of, each once
    /// with the cells it concerns ([`SweepDef::new`]).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        for v in &self.vary {
            for law in &self.controllers {
                let mut spec = self.base.spec.clone();
                spec.controller.law = law.clone();
                if let Some(by) = crate::config::keys::applies_only_to(&spec, &v.key) {
                    w.push(format!(
                        "sweep.vary: {} applies only to {by}; the {law} cells repeat the same runs",
                        v.key
                    ));
                }
            }
        }
        w.extend(self.notes().iter().cloned());
        w
    }

    /// The folder a sweep writes into unless given one: `<output.dir>/<name>`.
    pub fn default_out(&self) -> PathBuf {
        self.base.out_dir.join(&self.name)
    }

    /// The line a sweep starts with: what it runs, how much of it is left, where it goes.
    pub fn banner(&self, shard: (usize, usize), todo: usize, jobs: usize, out: &Path) -> String {
        // The threads that will work: no more than runs to do.
        let jobs = jobs.min(todo).max(1);
        let laws: Vec<&str> = self.controllers.iter().map(|l| l.as_str()).collect();
        let cells = if self.vary.is_empty() {
            String::new()
        } else {
            let keys: Vec<String> = self
                .vary
                .iter()
                .map(|v| format!("{} ({})", v.key, v.values.len()))
                .collect();
            format!("{} cells of {} × ", self.cell_count(), keys.join(" × "))
        };
        format!(
            "shepherd sweep {}: {cells}N ∈ {:?}, {:?}, seeds {}–{}: {} runs{}, {todo} to do{}, \
             {jobs} thread{}, into {}",
            self.name,
            self.sizes,
            laws,
            self.seeds[0],
            self.seeds[self.seeds.len() - 1],
            self.tasks().len(),
            match (&self.adaptive, shard.1 > 1) {
                (Some(a), _) => format!(" at most (adaptive, {} seeds a look)", a.batch),
                (None, true) => format!(" (shard {}/{})", shard.0, shard.1),
                (None, false) => String::new(),
            },
            if self.adaptive.is_some() {
                " in the first round"
            } else {
                ""
            },
            if jobs == 1 { "" } else { "s" },
            out.display()
        )
    }

    /// One task for messages ([`describe_task`]).
    pub fn describe(&self, t: &Task) -> String {
        describe_in(&self.vary, t)
    }

    /// The sweep a manifest was written by (its experiment is stored in it), for re-running
    /// its tasks after a merge.
    pub fn from_manifest(m: &Manifest) -> Result<SweepDef, Error> {
        let source = Source {
            text: m.experiment.clone(),
            origin: "the sweep's manifest".into(),
            stem: m.name.clone(),
            base_dir: PathBuf::from("."),
        };
        let (spec, _) = source.spec(&[])?;
        let def = SweepDef::new(Experiment::resolve(spec, &m.name, &source.base_dir)?)?;
        if !def.manifest().same_sweep(m) {
            return Err(Error::study(
                "the sweep cannot be rebuilt from its manifest (written by another version?)",
            ));
        }
        Ok(def)
    }
}

/// What shard folders hold together.
struct Shards {
    /// Their manifest (they must agree, laws too); `None` without folders.
    manifest: Option<Manifest>,
    /// Their records (a task found in several must have the same outcome).
    records: BTreeMap<Task, RunRecord>,
    /// The shard counts their status files name.
    shards: BTreeSet<usize>,
}

/// Reads shard folders ([`Shards`]).
fn read_shards(dirs: &[PathBuf]) -> Result<Shards, Error> {
    let mut manifest: Option<Manifest> = None;
    let mut records: BTreeMap<Task, RunRecord> = BTreeMap::new();
    let mut shards = BTreeSet::new();
    for d in dirs {
        if let Some(s) = read_status(d) {
            shards.insert(s.shard.1);
        }
        let m = read_manifest(d)?.ok_or_else(|| {
            ConfigError::new(format!(
                "{}: not a sweep folder (no sweep.json)",
                d.display()
            ))
        })?;
        match &manifest {
            Some(first) if !first.same_sweep(&m) => {
                return Err(ConfigError::new(format!(
                    "{} is a different sweep from {} (sweep.json differs)",
                    d.display(),
                    dirs[0].display()
                ))
                .into())
            }
            Some(first) => {
                let why = m.law_mismatch(first).or_else(|| first.law_mismatch(&m));
                if let Some(why) = why {
                    return Err(ConfigError::new(format!(
                        "{} cannot be merged with {}: {why}",
                        d.display(),
                        dirs[0].display()
                    ))
                    .into());
                }
            }
            None => {}
        }
        // The first folder's manifest, or a later one that records its laws.
        if manifest.as_ref().is_none_or(|f| f.laws.is_empty()) {
            manifest = Some(m);
        }
        let (runs, _) = read_runs(&d.join(files::RUNS))?;
        for r in runs {
            if let Some(prev) = records.get(&r.task) {
                if prev.x_T != r.x_T || prev.summary.t_end != r.summary.t_end {
                    return Err(ConfigError::new(format!(
                        "{} has different results in two folders",
                        describe_task(manifest.as_ref().expect("set above"), &r.task)
                    ))
                    .into());
                }
            }
            records.insert(r.task.clone(), r);
        }
    }
    Ok(Shards {
        manifest,
        records,
        shards,
    })
}

/// Merges shard folders: their manifests must agree; records are combined (a task found in
/// several folders must have the same outcome) and aggregated into `out`. A set of folders
/// that lacks runs of the sweep is refused, naming the missing shards, unless `partial`.
/// With `record_failures` (K, ensemble), the merged sweep's failures are recorded as by
/// [`record_failures_in`].
pub fn merge(
    dirs: &[PathBuf],
    out: &Path,
    partial: bool,
    record_failures: Option<(usize, &Ensemble)>,
) -> Result<(usize, Vec<PathBuf>), Error> {
    // The merged tables would overwrite a shard's own: refuse before reading anything.
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    if let Some(d) = dirs.iter().find(|d| same(d, out)) {
        return Err(ConfigError::new(format!(
            "--out {} is one of the shards to merge: give a new folder",
            d.display()
        ))
        .into());
    }
    let Shards {
        manifest,
        records,
        shards,
    } = read_shards(dirs)?;
    let manifest = manifest.ok_or_else(|| ConfigError::new("merge needs at least one folder"))?;
    let all: Vec<RunRecord> = records.into_values().collect();
    let absent = missing(&manifest, &all);
    if !absent.is_empty() && !partial {
        let total = manifest.tasks().len();
        let which = match shards.iter().collect::<Vec<_>>().as_slice() {
            // One shard count among the folders: say which slices lack runs.
            [&m] => {
                let ks: BTreeSet<usize> = absent.iter().map(|(i, _)| i % m + 1).collect();
                let ks: Vec<String> = ks.iter().map(|k| format!("{k}/{m}")).collect();
                format!(" (shards {} missing or unfinished)", ks.join(", "))
            }
            _ => String::new(),
        };
        return Err(ConfigError::new(format!(
            "the folders hold {} of the sweep's {total} runs{which}; merge the other shards too, \
             or give --partial to merge what is there",
            total - absent.len()
        ))
        .into());
    }
    let _lock = super::StudyKind::Sweep.open(out, "merge")?;
    write_atomic(&out.join(files::RUNS), canonical(&all).as_bytes())?;
    write_atomic(
        &out.join(files::SWEEP_MANIFEST),
        serde_json::to_string_pretty(&manifest)
            .expect("a manifest serialises")
            .as_bytes(),
    )?;
    // After sweep.json: the folder is a sweep's when its provenance is written.
    super::folder::stamp_folder(out)?;
    let tasks = manifest.tasks().len();
    write_status(
        out,
        &Status {
            shard: (1, 1),
            tasks,
            done: tasks - absent.len(),
            complete: absent.is_empty(),
            error: None,
        },
    )?;
    let reproduce = match record_failures {
        Some((k, ensemble)) if k > 0 => {
            let def = SweepDef::from_manifest(&manifest)?;
            Some(record_failures_in(&def, &all, out, k, ensemble)?)
        }
        _ => None,
    };
    let (files, _) = aggregate(&manifest, &all, out, reproduce.as_ref())?;
    Ok((all.len(), files))
}
