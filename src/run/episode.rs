//! A run advanced one control period at a time by its caller: [`Episode`], the core of the
//! Gymnasium environment. The caller chooses the shepherd's velocity u at each sample instant
//! t_k = k·T and the driver integrates the swarm with u held (zero-order hold) to t_{k+1},
//! with the experiment's integrator and tolerances, locating the stop radius and collisions
//! inside the period as in any run. Recorders attached to an episode see it as one run.
//!
//! [`EpisodeBatch`] keeps many episodes on the caller's thread and worker threads and steps
//! them all in one call.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use super::driver::{Driver, Flow, Hold, RunState};
use super::experiment::experiment_recorders;
use super::{Event, Limits, StopReason, Summary};
use crate::config::Experiment;
use crate::control::{lookup, Controller, LawContext, ParamValues};
use crate::error::{ConfigError, Error};
use crate::integrate::Integrator;
use crate::model::{min_pair_distance, Vec2};
use crate::observe::Observer;
use crate::problem::{velocity_text, Problem, ShepherdDynamics};
use crate::record::{Outputs, RunFiles};

/// How an episode is made: the experiment (its placement already chosen), the control
/// period and what to record.
#[derive(Debug, Clone)]
pub struct EpisodeSpec {
    /// The experiment: model, placement, integrator, tolerances, t_max, stop radius.
    pub experiment: Arc<Experiment>,
    /// The control period T (the action is held for T).
    pub control_period: f64,
    /// Recordings of the episode.
    pub outputs: Outputs,
    /// Their folder (default: the experiment's `output.dir`).
    pub dir: Option<PathBuf>,
}

/// Where an episode stands after a step: the paper's shepherd's information (eq. `dotxt`:
/// x_T, y, w_T = f_aT + f_bT, ẋ_T) and the quantities a reward is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    /// Time.
    pub t: f64,
    /// Target position x_T.
    pub x_t: Vec2,
    /// Shepherd position y.
    pub y: Vec2,
    /// w_T, the swarm's force on the target.
    pub w_t: Vec2,
    /// ẋ_T, the target's velocity.
    pub xdot_t: Vec2,
    /// |x_T|.
    pub target_distance: f64,
    /// Smallest distance between two sheep now.
    pub pair_distance: f64,
    /// Smallest distance between two sheep over the episode so far.
    pub min_pair_distance: f64,
    /// The Lyapunov function V of eq. `V` (of the experiment's law).
    pub v: f64,
    /// Why the episode ended, once it has.
    pub stop: Option<StopReason>,
}

/// A registered law built for an episode: its name, its parameters, the controller.
type BuiltLaw = (String, BTreeMap<String, f64>, Arc<dyn Controller>);

/// One run stepped by its caller, a control period at a time.
pub struct Episode {
    problem: Problem,
    integ: Box<dyn Integrator>,
    observer: Vec<Box<dyn Observer>>,
    s: RunState,
    summary: Option<Summary>,
    files: RunFiles,
    /// Events already handed out by [`Episode::take_events`].
    events_seen: usize,
    /// Laws built for this episode's model and period, with their parameters (for baseline
    /// policies, which ask for the same law at every step).
    laws: Vec<BuiltLaw>,
}

impl Episode {
    /// Begins an episode of `spec`: the first sample is taken and, if the target already
    /// starts inside the stop radius, the episode is over at once.
    pub fn start(spec: &EpisodeSpec) -> Result<Episode, Error> {
        let exp = &spec.experiment;
        let t = spec.control_period;
        if !(t.is_finite() && t > 0.0) {
            return Err(ConfigError::new(format!(
                "the control period must be a positive number, not {t}"
            ))
            .into());
        }
        let mut problem = exp.problem()?;
        // The caller's velocity is held for T: there is no sliding mode to follow.
        problem.sample_period = Some(t);
        problem.dynamics = ShepherdDynamics::Raw;
        let (observer, files) =
            experiment_recorders(exp, &mut problem, &spec.outputs, spec.dir.as_deref())?;
        // The step limit, not the wall budget: an episode's wall time is mostly its caller's.
        let limits = Limits {
            max_steps: exp.max_steps,
            ..Limits::default()
        };
        let mut integ = problem.integrator(&exp.integrator)?;
        let mut s = RunState::new(&problem, &limits, Hold::Caller);
        let mut observer = observer;
        let summary = {
            let mut d = Driver::new(&problem, integ.as_mut(), &mut observer, &mut s);
            d.begin()?;
            match d.start()? {
                Flow::Stop(stop) => Some(d.finish(stop)?),
                Flow::Continue => None,
            }
        };
        Ok(Episode {
            problem,
            integ,
            observer,
            s,
            summary,
            files,
            events_seen: 0,
            laws: Vec::new(),
        })
    }

    /// Holds the shepherd velocity `u` for one control period (or until the episode ends
    /// inside it). Returns the stop reason once the episode is over; a step on an episode that
    /// is over does nothing. One shepherd's: a team's is [`Episode::step_team`].
    pub fn step(&mut self, u: Vec2) -> Result<Option<StopReason>, Error> {
        self.step_team(&[u])
    }

    /// Holds every shepherd's velocity (`u[j]` for shepherd j; one per shepherd) for one
    /// control period, as [`Episode::step`] holds one.
    pub fn step_team(&mut self, u: &[Vec2]) -> Result<Option<StopReason>, Error> {
        if let Some(s) = &self.summary {
            return Ok(Some(s.stop_reason));
        }
        let m = self.problem.n_shepherds();
        if u.len() != m {
            return Err(ConfigError::new(format!(
                "a step holds one velocity per shepherd: {m} expected, {} given",
                u.len()
            ))
            .into());
        }
        match self.s.held.as_mut() {
            Some(h) => h.copy_from_slice(u),
            None => self.s.held = Some(u.to_vec()),
        }
        let k = self.s.next_sample;
        let mut d = Driver::new(
            &self.problem,
            self.integ.as_mut(),
            &mut self.observer,
            &mut self.s,
        );
        loop {
            match d.advance()? {
                Flow::Stop(stop) => {
                    let summary = d.finish(stop)?;
                    let reason = summary.stop_reason;
                    self.summary = Some(summary);
                    return Ok(Some(reason));
                }
                Flow::Continue if d.next_sample() > k => return Ok(None),
                Flow::Continue => {}
            }
        }
    }

    /// Ends an episode that is not over (its caller moves on): the run stops here as
    /// `interrupted` and its recordings are finished. Returns the summary either way.
    pub fn end(&mut self) -> Result<&Summary, Error> {
        if self.summary.is_none() {
            let mut d = Driver::new(
                &self.problem,
                self.integ.as_mut(),
                &mut self.observer,
                &mut self.s,
            );
            let t = d.time();
            let msg = format!("episode ended by its caller at t = {t}");
            let Flow::Stop(stop) = d.end_here(StopReason::Interrupted, msg)? else {
                unreachable!("end_here always stops")
            };
            self.summary = Some(d.finish(stop)?);
        }
        Ok(self.summary.as_ref().expect("set above"))
    }

    /// The problem being run.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The current time.
    pub fn t(&self) -> f64 {
        self.s.t
    }

    /// The current state (sheep x coordinates, then y coordinates, then the shepherd).
    pub fn state(&self) -> &[f64] {
        &self.s.state
    }

    /// The smallest distance between two sheep now.
    pub fn pair_distance(&self) -> f64 {
        // A period that ends on an output time was just sampled there, distance and all.
        let (t, d) = self.s.sampled_pair;
        if t == self.s.t {
            return d;
        }
        let l = self.problem.layout();
        min_pair_distance(l.xs(&self.s.state), l.ys(&self.s.state))
    }

    /// The smallest distance between two sheep over the episode so far (at accepted steps,
    /// located events and samples).
    pub fn min_pair_distance(&self) -> f64 {
        self.s.min_pair_distance()
    }

    /// The run's summary, once the episode is over.
    pub fn summary(&self) -> Option<&Summary> {
        self.summary.as_ref()
    }

    /// The files the episode writes.
    pub fn files(&self) -> &RunFiles {
        &self.files
    }

    /// What the shepherd can see now, and where the episode stands.
    pub fn snapshot(&self) -> Snapshot {
        let p = &self.problem;
        let input = p.control_input(&self.s.state);
        Snapshot {
            t: self.s.t,
            x_t: input.x_t,
            y: input.y,
            w_t: input.w_t,
            xdot_t: input.xdot_t,
            target_distance: p.target_distance(&self.s.state),
            pair_distance: self.pair_distance(),
            min_pair_distance: self.min_pair_distance(),
            v: p.lyapunov_v(&self.s.state),
            stop: self.summary.as_ref().map(|s| s.stop_reason),
        }
    }

    /// The events logged since the last call.
    pub fn take_events(&mut self) -> &[Event] {
        let all: &[Event] = match &self.summary {
            Some(s) => &s.events,
            None => &self.s.events,
        };
        let new = &all[self.events_seen.min(all.len())..];
        self.events_seen = all.len();
        new
    }

    /// The velocities the registered law `name` (with `params`, defaults for the rest) would
    /// command every shepherd now, built for this episode's model, team and control period:
    /// the baselines a learned policy is scored against act through this.
    /// A law that returns a non-finite velocity is an error ([`Error::Law`]) that says so,
    /// not a number the episode would go on with.
    pub fn law_velocities(
        &mut self,
        name: &str,
        params: &BTreeMap<String, f64>,
    ) -> Result<Vec<Vec2>, Error> {
        let c = match self.laws.iter().find(|(n, p, _)| n == name && p == params) {
            Some((_, _, c)) => c.clone(),
            None => {
                let law = lookup(name)?;
                let values = ParamValues::resolve(law.as_ref(), params)?;
                let c = law.build(
                    &values,
                    &LawContext {
                        model: *self.problem.params(),
                        sample_period: self.problem.sample_period,
                        n_shepherds: self.problem.n_shepherds(),
                        n_targets: self.problem.n_targets(),
                    },
                )?;
                self.laws
                    .push((name.to_string(), params.clone(), c.clone()));
                c
            }
        };
        let all = self.problem.velocities_of(c.as_ref(), &self.s.state);
        let Some(&u) = all.iter().find(|u| !u.iter().all(|v| v.is_finite())) else {
            return Ok(all);
        };
        Err(Error::Law {
            time: self.s.t,
            message: format!(
                "law {name} returned {} at t = {}",
                velocity_text(u),
                self.s.t
            ),
        })
    }
}
