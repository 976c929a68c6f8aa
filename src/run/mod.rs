//! Running one problem: `simulate(&problem, integrator, observer, &limits) → Summary`, and
//! the verbs above it that wire recorders to it: a whole experiment ([`run_experiment`]), an
//! episode stepped by its caller ([`Episode`]) and a batch of them ([`EpisodeBatch`]), with
//! what an agent observes of one ([`Observation`]). The executor is `driver/` (the loop and
//! its events); the files beside it orchestrate.
//!
//! The driver owns the output clock (samples at k·Δt, exactly, and at every event), the events
//! (`events`: watched at every accepted step through the integrator's step monitor, then
//! located inside the step on the integrator's own solution) and the statistics. Any
//! [`Integrator`] runs, built from an [`crate::integrate::IntegratorSpec`] or not. Stopping is
//! data ([`StopReason`] in the [`Summary`]): a non-finite state, the step limit, a solver
//! failure, an interrupt or the wall-time budget end the run with a reason and a message that
//! says when; only an observer's failure (a file that cannot be written) is an error.
//!
//! ```
//! use shepherd::{config::Experiment, observe::Trace, run::{simulate, Limits}};
//! let mut exp = Experiment::default_experiment().unwrap();
//! exp.t_max = 1.0;
//! let problem = exp.problem().unwrap();
//! let mut integrator = exp.integrator.build(problem.layout().len());
//! let mut trace = Trace::default();
//! let summary = simulate(&problem, integrator.as_mut(), &mut trace, &Limits::default()).unwrap();
//! assert_eq!(summary.stop_reason.as_str(), "t_max");
//! assert!(summary.V_final < summary.V_initial);
//! ```

mod batch;
mod driver;
mod episode;
mod experiment;
mod observation;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

pub use crate::summary::{EpisodeEnd, Event, EventKind, SolverStats, StopReason, Summary};
pub use batch::{EpisodeBatch, SlotFn};
pub use episode::{Episode, EpisodeSpec, Snapshot};
pub use experiment::{run_experiment, Keep, RunRequest, RunResult};
pub use observation::{field_rows, Observation};

pub use crate::error::SimError;
use crate::integrate::Integrator;
use crate::observe::Observer;
use crate::problem::Problem;
use driver::{Driver, Flow, Hold, RunState};

/// Limits from outside the problem: the step limit, a wall-time budget and an interrupt flag.
/// All are checked at every accepted step; a run that hits one ends at that step's end with
/// its files finished.
#[derive(Debug, Clone, Default)]
pub struct Limits {
    /// Accepted-step limit; the run ends as `max_steps` at it.
    pub max_steps: Option<u64>,
    /// Wall-clock budget in seconds; the run ends as `wall_limit` past it.
    pub max_wall: Option<f64>,
    /// Set (e.g. by a Ctrl-C handler) to end the run as `interrupted`.
    pub interrupt: Option<Arc<AtomicBool>>,
}

/// Solve `problem` with `integrator` under `limits`, reporting to `observer`.
pub fn simulate(
    problem: &Problem,
    integrator: &mut dyn Integrator,
    observer: &mut dyn Observer,
    limits: &Limits,
) -> Result<Summary, SimError> {
    let mut state = RunState::new(problem, limits, Hold::Law);
    let mut driver = Driver::new(problem, integrator, observer, &mut state);
    driver.begin()?;
    let mut flow = driver.start()?;
    let stop = loop {
        match flow {
            Flow::Stop(stop) => break stop,
            Flow::Continue => flow = driver.advance()?,
        }
    };
    driver.finish(stop)
}
