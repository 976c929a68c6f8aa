//! The driver's loop, cut into its steps: [`Driver::begin`] (first sample, events at t = 0),
//! [`Driver::advance`] to the next output time, [`Driver::locate`] the first event inside a
//! step that fired, [`Driver::apply`] it, and [`Driver::finish`] with the summary. Every way a
//! run can end goes through [`Driver::stop`], which takes the final sample and logs the stop.

use std::cell::Cell;
use std::time::Instant;

mod events;

use super::{Event, EventKind, Limits, SimError, SolverStats, StopReason, Summary};
use crate::control::norm;
use crate::integrate::{IntegrateError, Integrator, Rhs};
use crate::model::conditions::Conditions;
use crate::model::{Layout, Vec2};
use crate::observe::{Observer, RunMeta, Sample, SampleKind};
use crate::problem::{
    velocity_text, LawFault, LawFaults, Mode, Modes, Problem, ShepherdDynamics, ShepherdingRhs,
};
use events::{locate, Fired, Located, PairMinima, Watch};

/// Counts evaluations so every method reports them the same way.
struct Counted<'a> {
    rhs: ShepherdingRhs<'a>,
    count: &'a Cell<u64>,
}

impl Rhs for Counted<'_> {
    fn dim(&self) -> usize {
        self.rhs.dim()
    }
    fn eval(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.count.set(self.count.get() + 1);
        self.rhs.eval(t, y, dy);
    }
    fn jac_vec(&self, t: f64, y: &[f64], v: &[f64], out: &mut [f64]) {
        self.rhs.jac_vec(t, y, v, out);
    }
    // Not an evaluation: not counted.
    fn refresh_held(&self, y: &[f64], dy: &mut [f64]) -> bool {
        self.rhs.refresh_held(y, dy)
    }
}

/// Whether the run goes on after a step.
pub(crate) enum Flow {
    Continue,
    Stop(Stop),
}

/// How a run ended: the reason and, for failures and outside limits, the message.
pub(crate) struct Stop {
    reason: StopReason,
    failure: Option<String>,
}

/// How a run ends: where ([`At`]), whether with a last sample, why, the message logged with
/// the stop, and the failure the summary carries (for a run that failed).
struct Ending {
    at: At,
    sample: bool,
    reason: StopReason,
    message: String,
    failure: Option<String>,
}

impl Ending {
    fn new(at: At, reason: StopReason, message: impl Into<String>) -> Self {
        Ending {
            at,
            sample: false,
            reason,
            message: message.into(),
            failure: None,
        }
    }

    /// With a last sample where the run ends.
    fn sampled(mut self) -> Self {
        self.sample = true;
        self
    }

    /// A failure, which the summary gives as the message.
    fn failed(mut self) -> Self {
        self.failure = Some(self.message.clone());
        self
    }

    /// A failure, which the summary gives as `failure`.
    fn failure(mut self, failure: String) -> Self {
        self.failure = Some(failure);
        self
    }
}

/// Where a stopping run ends.
enum At {
    /// At the integrator's current point.
    Current,
    /// At the start of its last step (the step itself is not to be trusted).
    StepStart,
    /// Where the driver already is (a grid time or a located event).
    Here,
}

/// Where the control between sample instants comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Hold {
    /// The problem's controller, evaluated at each sample instant.
    Law,
    /// The caller, who sets [`RunState::held`] before each period ([`super::Episode`]).
    Caller,
}

/// Everything a run carries from one step of the driver to the next. It is owned apart from
/// the [`Driver`] (which only borrows the problem, the integrator and the observer) so that a
/// run can be advanced a piece at a time by an owner that keeps all four ([`super::Episode`]).
pub(crate) struct RunState {
    watch: Watch,
    count: Cell<u64>,
    /// The first fault of the control law (a panic, a non-finite velocity), if any.
    faults: LawFaults,
    sliding_tol: Option<f64>,
    wall: Instant,
    /// Each shepherd's mode.
    modes: Vec<Mode>,
    pub t: f64,
    pub state: Vec<f64>,
    /// Smallest pair distances at t = 0 and at located events (the watch keeps the steps').
    min: PairMinima,
    v_initial: f64,
    samples: u64,
    pub events: Vec<Event>,
    /// Each shepherd's first sliding entry.
    sliding_entries: Vec<Option<f64>>,
    /// Each shepherd's sliding exits.
    sliding_exits: Vec<u32>,
    /// When each of several targets first came in (empty for one target).
    target_in: Vec<Option<f64>>,
    /// Every shepherd's velocity at the last sample (a buffer).
    velocities: Vec<Vec2>,
    /// Index k of the next output time k·Δt.
    next_output: u64,
    /// Events located without time advancing, in a row.
    repeats: u32,
    located: Vec<f64>,
    probe: Vec<f64>,
    /// Sampled-data control: every shepherd's velocity, held since the last sample instant.
    pub held: Option<Vec<Vec2>>,
    /// Index k of the next sample instant k·T.
    pub next_sample: u64,
    hold: Hold,
    /// (t, smallest pair distance) of the last sample taken, so that a caller asking for it at
    /// that point does not compute it again.
    pub sampled_pair: (f64, f64),
}

impl RunState {
    /// The state of a run of `problem` about to begin, with the control held by `hold`.
    pub fn new(problem: &Problem, limits: &Limits, hold: Hold) -> Self {
        let layout = problem.layout();
        // A zero-order-held law has no sliding mode: sampled runs are raw.
        let sliding_tol = match problem.dynamics {
            ShepherdDynamics::IdealSliding { tol } if problem.sample_period.is_none() => Some(tol),
            _ => None,
        };
        let faults = LawFaults::new();
        let m = problem.n_shepherds();
        let raw = vec![Mode::Raw; m];
        let held = match (problem.sample_period, hold) {
            (Some(_), Hold::Law) => {
                let mut u = vec![[0.0; 2]; m];
                let modes = Modes::Each(&raw);
                problem.velocities(0.0, &problem.initial, modes, Some(&faults), &mut u);
                Some(u)
            }
            // Until the caller's first velocities, the shepherds stand (what t = 0 records).
            (_, Hold::Caller) => Some(vec![[0.0; 2]; m]),
            (None, Hold::Law) => None,
        };
        let k = problem.n_targets();
        RunState {
            watch: Watch::new(problem, limits, sliding_tol),
            count: Cell::new(0),
            faults,
            sliding_tol,
            wall: Instant::now(),
            modes: raw,
            t: 0.0,
            state: problem.initial.clone(),
            min: PairMinima::new(problem.settled_from),
            v_initial: problem.lyapunov_v(&problem.initial),
            samples: 0,
            events: Vec::new(),
            sliding_entries: vec![None; m],
            sliding_exits: vec![0; m],
            target_in: vec![None; if k > 1 { k } else { 0 }],
            velocities: vec![[0.0; 2]; m],
            next_output: 1,
            repeats: 0,
            located: vec![0.0; layout.len()],
            probe: vec![0.0; layout.len()],
            held,
            next_sample: 1,
            hold,
            sampled_pair: (f64::NAN, f64::NAN),
        }
    }

    /// Smallest pair distance so far.
    pub fn min_pair_distance(&self) -> f64 {
        self.minima().all
    }

    /// Smallest pair distances so far: of the whole run, and once the swarm settled.
    pub(crate) fn minima(&self) -> PairMinima {
        self.min.with(self.watch.min)
    }
}

pub(crate) struct Driver<'a> {
    problem: &'a Problem,
    integ: &'a mut dyn Integrator,
    observer: &'a mut dyn Observer,
    s: &'a mut RunState,
}

impl<'a> Driver<'a> {
    /// The driver of the run whose state is `s`.
    pub fn new(
        problem: &'a Problem,
        integ: &'a mut dyn Integrator,
        observer: &'a mut dyn Observer,
        s: &'a mut RunState,
    ) -> Self {
        Driver {
            problem,
            integ,
            observer,
            s,
        }
    }

    /// The current time.
    pub fn time(&self) -> f64 {
        self.s.t
    }

    /// Index k of the next sample instant k·T.
    pub fn next_sample(&self) -> u64 {
        self.s.next_sample
    }

    /// Tells the observer the run begins, logs the start, takes the first sample.
    pub fn begin(&mut self) -> Result<(), SimError> {
        let problem = self.problem;
        let layout = problem.layout();
        self.observer.begin(&RunMeta {
            name: problem.name.clone(),
            n_sheep: layout.n,
            target: problem.target(),
            targets: problem.targets.clone(),
            n_shepherds: layout.m,
            controller: problem.controller.name().to_string(),
            roles: (0..layout.m)
                .map(|j| problem.controller.role(j, layout.m, problem.n_targets()))
                .collect(),
            shepherd_dynamics: problem.dynamics.name().to_string(),
            integrator: self.integ.describe(),
            seed: problem.seed,
            stop_radius: problem.stop_radius,
            t_max: problem.t_max,
            experiment_sha256: problem.experiment_sha256.clone(),
            noise: problem.noise,
        })?;
        let conditions = Conditions::of_team(problem.params(), layout.n, layout.m);
        self.event(EventKind::Start, conditions.one_line())?;
        let d0 = self.sample(SampleKind::Grid)?;
        self.s.min.see(self.s.t, d0);
        Ok(())
    }

    /// The checks at t = 0: already at the goal (a team: which targets already are), or
    /// already on the sliding surface (each shepherd).
    pub fn start(&mut self) -> Result<Flow, SimError> {
        let p = self.problem;
        if p.target_distance(&self.s.state) < p.stop_radius {
            let msg = if p.n_targets() == 1 {
                "|x_T| < r_stop at t = 0".to_string()
            } else {
                format!("every target within {} of its goal at t = 0", p.stop_radius)
            };
            return self.stop(Ending::new(At::Here, StopReason::TargetReached, msg));
        }
        for k in 0..self.s.target_in.len() {
            if p.target_distance_of(&self.s.state, k) < p.stop_radius {
                self.target_in(k, "at t = 0")?;
            }
        }
        if let Some(tol) = self.s.sliding_tol {
            for j in 0..p.n_shepherds() {
                if p.surface_error(&self.s.state, j)
                    .is_some_and(|e| norm(e) <= tol)
                    && p.sliding_margin(&self.s.state, j).is_some_and(|m| m > 0.0)
                {
                    p.project_onto_surface(&mut self.s.state, j);
                    self.s.modes[j] = Mode::Sliding;
                    self.s.sliding_entries[j] = Some(0.0);
                    let msg = format!("{}on the sliding surface at t = 0", self.whose(j));
                    self.shepherd_event(EventKind::SlidingEntry, j, msg)?;
                }
            }
        }
        self.integ.reset(0.0, &self.s.state);
        self.s
            .watch
            .restart(self.problem, &self.s.state, &self.s.modes);
        Ok(Flow::Continue)
    }

    /// `shepherd 2: ` in a team, nothing with one shepherd (its messages are as they were).
    fn whose(&self, j: usize) -> String {
        if self.problem.n_shepherds() > 1 {
            format!("shepherd {j}: ")
        } else {
            String::new()
        }
    }

    /// Records that target `k` (of several) came in, `when` ("at t = 0"), and logs it.
    fn target_in(&mut self, k: usize, when: &str) -> Result<(), SimError> {
        let p = self.problem;
        self.s.target_in[k] = Some(self.s.t);
        self.s.watch.target_in[k] = true;
        let msg = format!(
            "target {k} (sheep {}) within {} of its goal {when}",
            p.targets[k].index, p.stop_radius
        );
        let e = Event {
            target: Some(k),
            ..Event::new(self.s.t, EventKind::TargetIn, msg)
        };
        self.observer.event(&e)?;
        self.s.events.push(e);
        Ok(())
    }

    /// Whether output samples come from the method's interpolant ([`Integrator::interpolate`])
    /// rather than from steps landed on the output times: for a method that has one, in a
    /// run whose law acts continuously (a sampled control lands on its sample instants).
    fn dense(&self) -> bool {
        self.s.hold == Hold::Law
            && self.problem.sample_period.is_none()
            && self.integ.interpolates()
    }

    /// The output time k·Δt of the next sample (the last one is t_max).
    fn t_output(&self) -> f64 {
        (self.s.next_output as f64 * self.problem.output_interval).min(self.problem.t_max)
    }

    /// With [`Driver::dense`] output: the samples of the output times inside the last step up
    /// to `upto` (below it if `strict`), from the interpolant; leaves the run's point at the
    /// last of them.
    fn samples_inside(&mut self, upto: f64, strict: bool) -> Result<(), SimError> {
        if !self.dense() {
            return Ok(());
        }
        let t_end = self.integ.t();
        loop {
            let tk = self.t_output();
            if tk > upto || (strict && tk >= upto) || tk >= self.problem.t_max {
                return Ok(());
            }
            if tk == t_end || !self.integ.interpolate(tk, &mut self.s.probe) {
                self.s.probe.copy_from_slice(self.integ.state());
            }
            self.s.t = tk;
            self.s.state.copy_from_slice(&self.s.probe);
            self.sample(SampleKind::Grid)?;
            self.s.next_output += 1;
        }
    }

    /// Integrate to the next output time or sample instant, whichever comes first (with
    /// dense output: to t_max, handing back after each step that passes an output time); a
    /// step where something fired is handled there.
    pub fn advance(&mut self) -> Result<Flow, SimError> {
        let p = self.problem;
        let dense = self.dense();
        let t_output = self.t_output();
        let t_sample = p.sample_period.map(|h| self.s.next_sample as f64 * h);
        let t_target = if dense {
            p.t_max
        } else {
            t_sample.map_or(t_output, |ts| ts.min(t_output))
        };
        let rhs = Counted {
            rhs: p
                .rhs_in(Modes::Each(&self.s.modes), self.s.held.as_deref())
                .watching(&self.s.faults),
            count: &self.s.count,
        };
        let (watch, faults) = (&mut self.s.watch, &self.s.faults);
        let advanced = self.integ.advance(&rhs, t_target, &mut |t, y| {
            // `|`, not `||`: the watch checks every step.
            watch.check(p, t, y) | law_failed(p, faults) | (dense && t >= t_output && t < t_target)
        });
        if advanced.is_ok() && law_failed(p, &self.s.faults) {
            // The step ran with a law that failed: it is not kept (the stop names the law).
            return self.stop(Ending::new(At::StepStart, StopReason::ControllerError, ""));
        }
        if let Err(e) = advanced {
            let msg = crate::problem::explain(&e);
            let failure = format!("{} failed: {msg}", self.integ.name());
            return self
                .stop(Ending::new(At::Current, StopReason::SolverFailure, msg).failure(failure));
        }
        let fired = std::mem::take(&mut self.s.watch.fired);
        if dense {
            // Samples inside the step first, up to where the run goes on: a located event
            // places its own (handle), a non-finite step has none worth taking.
            if !fired.any_located() && !fired.non_finite {
                self.samples_inside(self.integ.t(), false)?;
            }
            if !fired.any() {
                self.s.t = self.integ.t();
                self.s.state.copy_from_slice(self.integ.state());
                if self.s.t < p.t_max {
                    return Ok(Flow::Continue);
                }
                self.sample(SampleKind::Grid)?;
                let msg = format!("t_max = {} reached", p.t_max);
                return self.stop(Ending::new(At::Here, StopReason::TMax, msg));
            }
        }
        if fired.any() {
            return self.handle(fired);
        }
        self.s.t = t_target;
        self.s.state.copy_from_slice(self.integ.state());
        let at_sample = t_sample == Some(t_target) && t_target < p.t_max;
        if at_sample {
            // A new control value from here on (the law's, or the caller's before the next
            // advance): the RHS jumps, so the integrator restarts.
            if self.s.hold == Hold::Law {
                let held = self
                    .s
                    .held
                    .as_mut()
                    .expect("a sampled run holds its velocities");
                let modes = Modes::All(Mode::Raw);
                p.velocities(self.s.t, &self.s.state, modes, Some(&self.s.faults), held);
            }
            self.s.next_sample += 1;
        }
        if t_target == t_output {
            self.sample(SampleKind::Grid)?;
            if self.s.t >= p.t_max {
                let msg = format!("t_max = {} reached", p.t_max);
                return self.stop(Ending::new(At::Here, StopReason::TMax, msg));
            }
            self.s.next_output += 1;
        }
        if at_sample {
            // A new held control adds a constant to ẏ and leaves the Jacobian as it was: the
            // method restarts softly, keeping its step size and stiffness estimate, whoever
            // holds the control (a law's sampled run and an episode are then the same bits).
            self.integ.restart(self.s.t, &self.s.state);
            self.s
                .watch
                .restart(self.problem, &self.s.state, &self.s.modes);
        }
        Ok(Flow::Continue)
    }

    /// A step where the watch fired: an outside limit, a non-finite state, located events, or
    /// the step limit.
    fn handle(&mut self, fired: Fired) -> Result<Flow, SimError> {
        if let Some(reason) = fired
            .halt
            .filter(|_| !fired.non_finite && !fired.any_located())
        {
            let t = self.integ.t();
            let msg = match reason {
                StopReason::Interrupted => format!("interrupted at t = {t}"),
                _ => format!(
                    "wall-time limit of {} s reached at t = {t}",
                    self.s.watch.max_wall().unwrap_or(0.0)
                ),
            };
            return self.stop(Ending::new(At::Current, reason, msg).failed().sampled());
        }
        if fired.non_finite {
            let (ta, _) = self.integ.step_start();
            let tb = self.integ.t();
            let bad = self.integ.state().iter().position(|v| !v.is_finite());
            let l = self.problem.layout();
            let what = describe_component(bad.unwrap_or(0), l, self.problem);
            let (_, ya) = self.integ.step_start();
            let hint = singular_hint(self.problem, ya);
            let msg = format!(
                "the state became non-finite ({what}) in the step from t = {ta} to t = {tb}{hint}"
            );
            return self.stop(
                Ending::new(At::StepStart, StopReason::NonFinite, msg)
                    .failed()
                    .sampled(),
            );
        }
        let first = match self.locate(&fired) {
            Ok(first) => first,
            Err(e) => {
                let msg = crate::problem::explain(&e);
                let failure = format!("{} failed locating an event: {msg}", self.integ.name());
                return self.stop(
                    Ending::new(At::StepStart, StopReason::SolverFailure, msg).failure(failure),
                );
            }
        };
        if let Some((t_star, _)) = first {
            self.samples_inside(t_star, true)?;
        }
        let Some((t_star, which)) = first else {
            // Only the step limit fired.
            let msg = self.max_steps_message(self.integ.t(), self.integ.state());
            return self.stop(
                Ending::new(At::Current, StopReason::MaxSteps, msg)
                    .failed()
                    .sampled(),
            );
        };
        if let Err(e) = self.move_to(t_star) {
            let msg = crate::problem::explain(&e);
            return self.stop(Ending::new(At::StepStart, StopReason::SolverFailure, msg).failed());
        }
        if let Flow::Stop(s) = self.apply(which)? {
            return Ok(Flow::Stop(s));
        }
        if self.s.repeats > 100 {
            let msg = format!("events repeat without time advancing at t = {}", self.s.t);
            return self.stop(Ending::new(At::Here, StopReason::SolverFailure, msg).failed());
        }
        self.integ.reset(self.s.t, &self.s.state);
        self.s
            .watch
            .restart(self.problem, &self.s.state, &self.s.modes);
        if fired.max_steps {
            let msg = self.max_steps_message(self.s.t, &self.s.state);
            return self.stop(Ending::new(At::Here, StopReason::MaxSteps, msg).failed());
        }
        Ok(Flow::Continue)
    }

    /// The earliest crossing among the located events that fired, on the integrator's own
    /// solution inside its last step; `None` if none fired.
    fn locate(&mut self, fired: &Fired) -> Result<Option<(f64, Located)>, IntegrateError> {
        let p = self.problem;
        let (ta, ya) = self.integ.step_start();
        let ya = ya.to_vec();
        let tb = self.integ.t();
        let yb = self.integ.state().to_vec();
        let e_start = self.s.watch.e_start.clone();
        let tol = self.s.sliding_tol.unwrap_or(0.0);
        let tol_t = 4.0 * f64::EPSILON * tb.abs().max(1.0);
        let rhs = Counted {
            rhs: p
                .rhs_in(Modes::Each(&self.s.modes), self.s.held.as_deref())
                .watching(&self.s.faults),
            count: &self.s.count,
        };
        let mut first: Option<(f64, Located)> = None;
        for which in &fired.located {
            let g = |s: &[f64]| which.g(p, s, &e_start, tol);
            let (ga, gb) = (g(&ya), g(&yb));
            let t_star = if ga <= 0.0 {
                ta
            } else if gb > 0.0 {
                // Entry by reversal of e_y without a clean crossing of the located function:
                // take the step end.
                tb
            } else {
                let (integ, probe) = (&mut *self.integ, &mut self.s.probe);
                locate((ta, ga), (tb, gb), tol_t, |tc| {
                    integ.state_at(&rhs, tc, probe)?;
                    Ok(g(probe))
                })?
            };
            if first.is_none_or(|(t, _)| t_star < t) {
                first = Some((t_star, *which));
            }
        }
        Ok(first)
    }

    /// Move the run to the located time `t_star` inside the last step.
    fn move_to(&mut self, t_star: f64) -> Result<(), IntegrateError> {
        let (ta, ya) = self.integ.step_start();
        let tb = self.integ.t();
        if t_star >= tb {
            self.s.located.copy_from_slice(self.integ.state());
        } else if t_star <= ta {
            self.s.located.copy_from_slice(ya);
        } else {
            let rhs = Counted {
                rhs: self
                    .problem
                    .rhs_in(Modes::Each(&self.s.modes), self.s.held.as_deref())
                    .watching(&self.s.faults),
                count: &self.s.count,
            };
            self.integ.state_at(&rhs, t_star, &mut self.s.located)?;
        }
        self.s.state.copy_from_slice(&self.s.located);
        self.s.repeats = if t_star <= self.s.t {
            self.s.repeats + 1
        } else {
            0
        };
        self.s.t = t_star;
        let l = self.problem.layout();
        let d = self
            .problem
            .swarm
            .min_pair_distance(l.xs(&self.s.state), l.ys(&self.s.state));
        self.s.min.see(t_star, d);
        Ok(())
    }

    /// Apply a located event at the current point: stop, log a target, or switch a shepherd's
    /// dynamics.
    fn apply(&mut self, which: Located) -> Result<Flow, SimError> {
        let p = self.problem;
        let t = self.s.t;
        match which {
            Located::Collision => {
                let l = p.layout();
                let d = p
                    .swarm
                    .min_pair_distance(l.xs(&self.s.state), l.ys(&self.s.state));
                let msg = format!("two sheep within {d:.3e} of each other at t = {t}");
                self.stop(Ending::new(At::Here, StopReason::Collision, msg).sampled())
            }
            Located::Target => {
                let msg = if p.n_targets() == 1 {
                    format!("|x_T| = {} reached at t = {t}", p.stop_radius)
                } else {
                    // The last targets in come in now.
                    for k in 0..self.s.target_in.len() {
                        if self.s.target_in[k].is_none() {
                            self.s.target_in[k] = Some(t);
                        }
                    }
                    format!(
                        "every target within {} of its goal at t = {t}",
                        p.stop_radius
                    )
                };
                self.stop(Ending::new(At::Here, StopReason::TargetReached, msg).sampled())
            }
            Located::TargetIn(k) => {
                self.sample(SampleKind::Event)?;
                self.target_in(k, &format!("at t = {t}"))?;
                Ok(Flow::Continue)
            }
            Located::Entry(j) => {
                p.project_onto_surface(&mut self.s.state, j);
                self.s.modes[j] = Mode::Sliding;
                self.s.sliding_entries[j].get_or_insert(t);
                self.sample(SampleKind::Event)?;
                let m = p.sliding_margin(&self.s.state, j).unwrap_or(f64::NAN);
                let msg = format!(
                    "{}sliding surface e_y = 0 reached at t = {t} (margin {m:.4e})",
                    self.whose(j)
                );
                self.shepherd_event(EventKind::SlidingEntry, j, msg)?;
                Ok(Flow::Continue)
            }
            Located::Exit(j) => {
                self.s.modes[j] = Mode::Raw;
                self.s.sliding_exits[j] += 1;
                self.sample(SampleKind::Event)?;
                let msg = format!(
                    "{}sliding margin |u_y| − K1·|ẋ_T| < 0 at t = {t}; back to raw",
                    self.whose(j)
                );
                self.shepherd_event(EventKind::SlidingExit, j, msg)?;
                Ok(Flow::Continue)
            }
        }
    }

    /// End the run where it is, for a reason from outside (an episode its caller ends).
    pub fn end_here(&mut self, reason: StopReason, message: String) -> Result<Flow, SimError> {
        self.stop(Ending::new(At::Here, reason, message).sampled())
    }

    /// End the run as `e` says: move to where it ends, take the last sample (if asked), log
    /// the stop.
    fn stop(&mut self, e: Ending) -> Result<Flow, SimError> {
        let Ending {
            at,
            sample,
            reason,
            message,
            failure,
        } = self.blame_law(e);
        match at {
            At::Current => {
                self.s.t = self.integ.t();
                self.s.state.copy_from_slice(self.integ.state());
            }
            At::StepStart => {
                let (ta, ya) = self.integ.step_start();
                self.s.t = ta;
                self.s.state.copy_from_slice(ya);
            }
            At::Here => {}
        }
        if sample {
            self.sample(SampleKind::Event)?;
        }
        self.event(EventKind::Stop(reason), message)?;
        Ok(Flow::Stop(Stop { reason, failure }))
    }

    /// An ending that the law caused, told as the law's: a failure it reported or a panic
    /// (`controller_error`), or a non-finite velocity (`controller_non_finite`), in place of
    /// the integrator's failure that followed from it (a NaN velocity shows as step-size
    /// underflow, or a non-finite state).
    fn blame_law(&self, e: Ending) -> Ending {
        let caused = matches!(
            e.reason,
            StopReason::NonFinite | StopReason::SolverFailure | StopReason::ControllerError
        );
        if !caused {
            return e;
        }
        let p = self.problem;
        let name = p.controller.name();
        let fault = self.s.faults.get();
        let (reason, message) = match (p.controller.failure(), fault) {
            (Some(f), fault) => {
                let t = fault.map_or(self.s.t, LawFault::t);
                (
                    StopReason::ControllerError,
                    format!("law {name} raised {f} at t = {t}"),
                )
            }
            (None, Some(LawFault::Panicked { t, message })) => (
                StopReason::ControllerError,
                format!("law {name} panicked at t = {t}: {message}"),
            ),
            (None, Some(LawFault::NonFinite { t, u })) => {
                let (_, last_finite) = self.integ.step_start();
                (
                    StopReason::ControllerNonFinite,
                    format!(
                        "law {name} returned {} at t = {t}{}",
                        velocity_text(*u),
                        singular_hint(p, last_finite)
                    ),
                )
            }
            (None, None) => return e,
        };
        Ending {
            reason,
            failure: Some(message.clone()),
            message,
            ..e
        }
    }

    /// The summary; the observer finishes its files with it.
    pub fn finish(self, stop: Stop) -> Result<Summary, SimError> {
        let p = self.problem;
        let layout = p.layout();
        let state = &self.s.state;
        let team = !p.is_single();
        let m = layout.m;
        let summary = Summary {
            name: p.name.clone(),
            integrator: self.integ.name().to_string(),
            integrator_settings: self.integ.describe(),
            method_choice: p.method_choice.clone(),
            controller: p.controller.name().to_string(),
            shepherd_dynamics: p.dynamics.name().to_string(),
            n_sheep: layout.n,
            seed: p.seed,
            t_end: self.s.t,
            stop_reason: stop.reason,
            failure: stop.failure,
            x_T_final: layout.sheep(state, p.target()),
            x_T_norm_final: p.target_distance(state),
            y_final: layout.shepherd(state),
            V_initial: self.s.v_initial,
            V_final: p.lyapunov_v(state),
            min_pair_distance: self.s.minima().all,
            min_pair_distance_settled: Some(self.s.minima().settled).filter(|d| d.is_finite()),
            sliding_entry_time: self
                .s
                .sliding_entries
                .iter()
                .flatten()
                .copied()
                .reduce(f64::min),
            sliding_exits: self.s.sliding_exits.iter().sum(),
            sample_period: p.sample_period,
            noise: p.noise,
            n_shepherds: m,
            n_targets: p.n_targets(),
            targets_final: match team {
                true => p
                    .targets
                    .iter()
                    .map(|t| layout.sheep(state, t.index))
                    .collect(),
                false => Vec::new(),
            },
            shepherds_final: match team {
                true => (0..m).map(|j| layout.shepherd_at(state, j)).collect(),
                false => Vec::new(),
            },
            target_reached_times: self.s.target_in.clone(),
            sliding_entry_times: match m > 1 {
                true => self.s.sliding_entries.clone(),
                false => Vec::new(),
            },
            sliding_exits_each: match m > 1 {
                true => self.s.sliding_exits.clone(),
                false => Vec::new(),
            },
            stats: SolverStats {
                rhs_evals: self.s.count.get(),
                ..self.integ.stats()
            },
            samples: self.s.samples,
            wall_s: self.s.wall.elapsed().as_secs_f64(),
            events: std::mem::take(&mut self.s.events),
        };
        self.observer.finish(&summary)?;
        Ok(summary)
    }

    /// A sample of the current point; returns its smallest pair distance.
    fn sample(&mut self, kind: SampleKind) -> Result<f64, SimError> {
        let p = self.problem;
        let l = p.layout();
        let state = &self.s.state;
        let min_pair = p.swarm.min_pair_distance(l.xs(state), l.ys(state));
        if self.observer.observes_samples() {
            self.observe(kind, min_pair)?;
        }
        self.s.samples += 1;
        self.s.sampled_pair = (self.s.t, min_pair);
        Ok(min_pair)
    }

    /// Builds the sample of the current point (V, the distances, the velocities) and hands it
    /// to the observer.
    fn observe(&mut self, kind: SampleKind, min_pair: f64) -> Result<(), SimError> {
        let p = self.problem;
        let l = p.layout();
        let state = &self.s.state;
        match &self.s.held {
            Some(h) => self.s.velocities.copy_from_slice(h),
            None => p.velocities(
                self.s.t,
                state,
                Modes::Each(&self.s.modes),
                Some(&self.s.faults),
                &mut self.s.velocities,
            ),
        }
        // The smallest margin of the sliding shepherds (the one's, with one).
        let sliding_margin = (0..l.m)
            .filter(|&j| self.s.modes[j] == Mode::Sliding)
            .filter_map(|j| p.sliding_margin(state, j))
            .reduce(f64::min);
        self.observer.observe(&Sample {
            t: self.s.t,
            step: self.integ.steps().0,
            kind,
            state,
            layout: l,
            target: p.target(),
            targets: &p.targets,
            mode: self.s.modes[0],
            modes: &self.s.modes,
            v: p.lyapunov_v(state),
            target_distance: p.target_distance(state),
            tracking_error: p.tracking_error(state),
            min_pair_distance: min_pair,
            shepherd_velocity: self.s.velocities[0],
            shepherd_velocities: &self.s.velocities,
            sliding_margin,
            step_size: self.integ.last_step_size(),
            rhs_evals: self.s.count.get(),
        })?;
        Ok(())
    }

    fn event(&mut self, kind: EventKind, message: String) -> Result<(), SimError> {
        let e = Event::new(self.s.t, kind, message);
        self.observer.event(&e)?;
        self.s.events.push(e);
        Ok(())
    }

    /// An event of shepherd `j` (named in a team).
    fn shepherd_event(
        &mut self,
        kind: EventKind,
        j: usize,
        message: String,
    ) -> Result<(), SimError> {
        let e = Event {
            shepherd: (self.problem.n_shepherds() > 1).then_some(j),
            ..Event::new(self.s.t, kind, message)
        };
        self.observer.event(&e)?;
        self.s.events.push(e);
        Ok(())
    }

    /// The step-limit message, with a hint when a sliding-mode law is integrated raw (it
    /// chatters).
    fn max_steps_message(&self, t: f64, state: &[f64]) -> String {
        let raw_sliding_law =
            self.s.sliding_tol.is_none() && self.problem.sliding_margin(state, 0).is_some();
        format!(
            "max_steps = {} reached at t = {t}{}",
            self.s.watch.max_steps().unwrap_or(0),
            if raw_sliding_law {
                " (a sliding-mode law integrated raw chatters and crawls; \
                 try shepherd.dynamics = \"ideal_sliding\")"
            } else {
                ""
            }
        )
    }
}

/// Whether the law has failed in a way that ends the run however its steps go: it panicked,
/// or it reports a failure of its own (a Python exception).
fn law_failed(p: &Problem, faults: &LawFaults) -> bool {
    matches!(faults.get(), Some(LawFault::Panicked { .. })) || p.controller.failure().is_some()
}

fn describe_component(i: usize, l: Layout, p: &Problem) -> String {
    if i >= 2 * l.n {
        if l.m == 1 {
            "shepherd position".to_string()
        } else {
            format!("shepherd {} position", (i - 2 * l.n) / 2)
        }
    } else {
        let sheep = i % l.n;
        let tag = match p.targets.iter().position(|t| t.index == sheep) {
            Some(_) if p.n_targets() == 1 => " (the target)".to_string(),
            Some(k) => format!(" (target {k})"),
            None => String::new(),
        };
        format!("sheep {sheep}{tag}")
    }
}

/// Why a law went singular, where a shepherd stood on its target: the laws divide by their
/// distance.
fn singular_hint(problem: &Problem, last_finite: &[f64]) -> String {
    let l = problem.layout();
    for j in 0..l.m {
        let k = crate::control::assigned(j, problem.n_targets());
        let x_t = l.sheep(last_finite, problem.targets[k].index);
        let y = l.shepherd_at(last_finite, j);
        let d = norm([x_t[0] - y[0], x_t[1] - y[1]]);
        if d < 1e-6 {
            let who = if l.m == 1 {
                "the shepherd".to_string()
            } else {
                format!("shepherd {j}")
            };
            return format!(
                "; {who} was {d:.2e} from the target, where the control law is singular"
            );
        }
    }
    String::new()
}
