//! The one verb for "run this experiment": [`run_experiment`]. The command line's `run`, the
//! Fig. 1 panels, a sweep's failure recordings and the Python package all call it, so what a
//! run writes and returns is decided here once: the recorders it attaches, the limits it
//! merges, the trace it keeps.

use std::path::PathBuf;
use std::sync::Arc;

use serde::Serialize;

use crate::config::Experiment;
use crate::control::Controller;
use crate::error::Error;
use crate::observe::{Observer, Progress, ProgressMode, Trace};
use crate::problem::Problem;
use crate::record::{recorders, Outputs, RunFiles};
use crate::run::{simulate, Limits, Summary};

/// The run verbs of an experiment. They are written here, in the layer that runs problems, so
/// that `config` (below it) never calls the driver.
impl Experiment {
    /// The limits a run of this experiment gets under `outside` limits: its own step limit,
    /// the smaller of the two wall budgets, the outside interrupt.
    pub fn limits_within(&self, outside: &Limits) -> Limits {
        let max_wall = match (self.max_wall, outside.max_wall) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        Limits {
            max_steps: self.max_steps,
            max_wall,
            interrupt: outside.interrupt.clone(),
        }
    }

    /// The limits the experiment sets (step limit, wall budget); callers add interrupts.
    pub fn limits(&self) -> Limits {
        Limits {
            max_steps: self.max_steps,
            max_wall: self.max_wall,
            ..Limits::default()
        }
    }

    /// Runs the experiment with its integrator under `outside` limits (interrupt, wall time)
    /// and its own step limit, reporting to `observer`.
    pub fn run(&self, observer: &mut dyn Observer, outside: &Limits) -> Result<Summary, Error> {
        self.run_problem(&self.problem()?, observer, outside)
    }

    /// [`Experiment::run`] of `problem`, one of this experiment's (with its hash set, say).
    fn run_problem(
        &self,
        problem: &Problem,
        observer: &mut dyn Observer,
        outside: &Limits,
    ) -> Result<Summary, Error> {
        let limits = self.limits_within(outside);
        let mut integrator = problem.integrator(&self.integrator)?;
        Ok(simulate(problem, integrator.as_mut(), observer, &limits)?)
    }
}

/// What a run keeps in memory besides its summary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Keep {
    /// Nothing.
    #[default]
    Nothing,
    /// Every sample's scalars and every event ([`Trace`]).
    Scalars,
    /// Scalars and the full state at every sample.
    States,
}

/// What to run an experiment with, and what to write and keep. The default writes nothing,
/// keeps nothing and runs the experiment's own law under its own limits.
#[derive(Default)]
pub struct RunRequest<'o> {
    /// A controller in place of the experiment's law ([`Experiment::with_controller`]).
    pub controller: Option<Arc<dyn Controller>>,
    /// Files (and a live viewer) to write.
    pub outputs: Outputs,
    /// Their folder (default: the experiment's `output.dir`).
    pub dir: Option<PathBuf>,
    /// Limits from outside (interrupt, wall-time budget); the experiment's step limit and its
    /// own `run.max_wall` apply as well (the smaller budget wins).
    pub limits: Limits,
    /// What to keep in memory.
    pub keep: Keep,
    /// A progress report on stderr, and how ([`ProgressMode::stderr`] picks one for this
    /// process).
    pub progress: Option<ProgressMode>,
    /// One more observer of the run (a study's own reduction).
    pub observer: Option<&'o mut dyn Observer>,
}

/// What a run gives back.
#[derive(Debug)]
pub struct RunResult {
    /// Its summary (stopping is data: a failed run has a failing `stop_reason`).
    pub summary: Summary,
    /// The files written (each complete under its final name).
    pub files: RunFiles,
    /// The samples and events, when asked for.
    pub trace: Option<Trace>,
    /// What made it: the build, the experiment's hash and seed.
    pub provenance: crate::provenance::Provenance,
}

/// A run's summary as `run --json` prints it and Python's `Run.summary` holds it: every key
/// of the [`Summary`], then `provenance`.
#[derive(Serialize)]
pub struct ReportedSummary<'a> {
    /// The summary's keys.
    #[serde(flatten)]
    pub summary: &'a Summary,
    /// What made the run.
    pub provenance: &'a crate::provenance::Provenance,
}

impl RunResult {
    /// The summary with its provenance, as reported.
    pub fn reported(&self) -> ReportedSummary<'_> {
        ReportedSummary {
            summary: &self.summary,
            provenance: &self.provenance,
        }
    }
}

/// The recorders of a run of `exp` writing `outputs` into `dir` (default: its `output.dir`),
/// with the experiment's text stored in the recordings (a run that records nothing skips
/// rendering it, and hashing it). A recording names the experiment by its hash: `problem`
/// gets it here, unless the caller hashed already. [`run_experiment`] and [`super::Episode`]
/// attach theirs here.
pub(crate) fn experiment_recorders(
    exp: &Experiment,
    problem: &mut Problem,
    outputs: &Outputs,
    dir: Option<&std::path::Path>,
) -> Result<(Vec<Box<dyn Observer>>, RunFiles), Error> {
    let dir = dir.map_or_else(|| exp.out_dir.clone(), |d| d.to_path_buf());
    let toml = if outputs.records() {
        if problem.experiment_sha256.is_none() {
            problem.experiment_sha256 = Some(exp.sha256());
        }
        exp.to_commented_toml()
    } else {
        String::new()
    };
    recorders(&dir, &exp.name, &toml, outputs)
}

/// Runs `exp` as `request` asks: builds the problem (with the given controller, if any),
/// attaches the recorders, integrates with the experiment's method, and returns the summary,
/// the files and the trace. Errors are bad input ([`Error::Config`]), an unusable output
/// location or a file that cannot be written; a run that fails numerically is not an error
/// here (its summary says when and why).
pub fn run_experiment(exp: &Experiment, request: RunRequest<'_>) -> Result<RunResult, Error> {
    let given;
    let exp = match &request.controller {
        Some(c) => {
            given = exp.with_controller(c.clone())?;
            &given
        }
        None => exp,
    };
    // The experiment is hashed once, for the result and the recordings alike.
    let provenance = exp.provenance();
    let mut problem = exp.problem()?;
    problem.experiment_sha256 = provenance.experiment_sha256.clone();
    let (files_observers, files) =
        experiment_recorders(exp, &mut problem, &request.outputs, request.dir.as_deref())?;
    let mut trace = match request.keep {
        Keep::Nothing => None,
        Keep::Scalars => Some(Trace::default()),
        Keep::States => Some(Trace::with_states()),
    };
    let summary = {
        let mut observers: Vec<Box<dyn Observer + '_>> = Vec::new();
        observers.extend(
            files_observers
                .into_iter()
                .map(|o| o as Box<dyn Observer + '_>),
        );
        if let Some(t) = trace.as_mut() {
            observers.push(Box::new(t));
        }
        if let Some(o) = request.observer {
            observers.push(Box::new(o));
        }
        if let Some(mode) = request.progress {
            observers.push(Box::new(Progress::new(exp.t_max, mode)));
        }
        exp.run_problem(&problem, &mut observers, &request.limits)?
    };
    Ok(RunResult {
        summary,
        files,
        trace,
        provenance,
    })
}
