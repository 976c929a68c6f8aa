//! Opening a sweep's folder for one shard (validated, locked, its records read) and running
//! what it still lacks, round after round for an adaptive sweep.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use super::{
    adaptive, aggregate, canonical, read_runs, record_failures_in, remove_records, Manifest,
    RunLog, RunRecord, Status, SweepDef, SweepReport, Task, ADAPTIVE_LOCALLY,
};
use crate::config::{ConfigError, Law};
use crate::error::Error;
use crate::observe::{ObserveError, Observer, Sample, SampleKind};
use crate::record::{write_atomic, FolderLock};
use crate::run::Limits;
use crate::study::ensemble::{Ensemble, Ran};
use crate::study::folder::files;
use crate::study::StudyKind;

use super::status::write_status;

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

/// Reads a folder's manifest, if it has one.
pub(super) fn read_manifest(dir: &Path) -> Result<Option<Manifest>, ConfigError> {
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
    crate::study::folder::FOLDER_FILE,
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
    let lock = StudyKind::Sweep.open(out, "sweep")?;
    if fresh {
        remove_records(out, &RECORDS)?;
    }
    match read_manifest(out)? {
        Some(old) if !old.same_sweep(&manifest) => {
            return Err(crate::study::folder::different_study(
                out,
                "a different sweep",
                files::SWEEP_MANIFEST,
            ))
        }
        Some(old) => {
            if let Some(why) = old.law_mismatch(&manifest) {
                return Err(crate::study::folder::other_law(out, &why));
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
    let warnings = crate::study::folder::claim_folder(out)?
        .into_iter()
        .collect();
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

/// One task; `None` if it was interrupted (it is then not recorded).
fn run_task(def: &SweepDef, task: &Task, limits: &Limits) -> Result<Option<RunRecord>, Error> {
    let mut curve = GridCurve::default();
    let Some(summary) = crate::study::admit(def.experiment(task)?.run(&mut curve, limits)?)? else {
        return Ok(None);
    };
    Ok(Some(RunRecord {
        task: task.clone(),
        summary,
        x_T: curve.values,
        build: Some(crate::provenance::Provenance::process().build()),
    }))
}
