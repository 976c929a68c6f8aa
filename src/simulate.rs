//! The driver: `simulate(problem, integrator, observer) → Summary`.
//!
//! It owns the output clock (samples at k·Δt, exactly, and at every event), the events and
//! the statistics. Events are watched at every accepted step through the integrator's step
//! monitor, then located inside the step by an Illinois (modified regula falsi) search on
//! the integrator's own solution ([`Integrator::state_at`]):
//!
//! | event | function that crosses zero | effect |
//! |---|---|---|
//! | target reached | \|x_T\| − r_stop | stop |
//! | collision | min_{i≠j} \|x_i − x_j\| − d_collision | stop |
//! | sliding entry | ê₀·e_y − tol (ê₀: direction of e_y at the step start) | y := K1·x_T, sliding |
//! | sliding exit | \|u_y\| − K1·\|ẋ_T\| | raw dynamics |
//!
//! A non-finite state, the step limit and integrator failures stop the run with a reason and a
//! message that says when. Stopping is data ([`StopReason`]); only observer failures are errors.

use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::conditions::Conditions;
use crate::control::norm;
use crate::integrate::{IntegrateError, Integrator, IntegratorSpec, Rhs};
use crate::model::{min_pair_distance, Vec2};
use crate::observe::{Event, EventKind, ObserveError, Observer, RunMeta, Sample, SampleKind};
use crate::problem::{Mode, Problem, ShepherdDynamics, ShepherdingRhs};

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// |x_T| fell below the stop radius.
    TargetReached,
    /// The time span ended.
    TMax,
    /// Two sheep met.
    Collision,
    /// The state became NaN or infinite.
    NonFinite,
    /// The accepted-step limit was reached.
    MaxSteps,
    /// The integrator could not continue (step-size underflow, stiffness abort).
    SolverFailure,
    /// The run was interrupted from outside (Ctrl-C).
    Interrupted,
    /// The wall-time budget ([`Limits::max_wall`]) ran out.
    WallLimit,
}

impl StopReason {
    /// Whether the run failed numerically (as opposed to ending for a physical reason).
    pub fn is_failure(&self) -> bool {
        matches!(
            self,
            StopReason::NonFinite | StopReason::MaxSteps | StopReason::SolverFailure
        )
    }

    /// snake_case name, as in the JSON summary.
    pub fn as_str(&self) -> &'static str {
        match self {
            StopReason::TargetReached => "target_reached",
            StopReason::TMax => "t_max",
            StopReason::Collision => "collision",
            StopReason::NonFinite => "non_finite",
            StopReason::MaxSteps => "max_steps",
            StopReason::SolverFailure => "solver_failure",
            StopReason::Interrupted => "interrupted",
            StopReason::WallLimit => "wall_limit",
        }
    }
}

/// What a run did, in numbers. Identical inputs give identical summaries except `wall_s`.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Experiment name.
    pub name: String,
    /// Integrator name.
    pub integrator: String,
    /// Integrator with settings.
    pub integrator_settings: String,
    /// Controller name.
    pub controller: String,
    /// Shepherd dynamics.
    pub shepherd_dynamics: String,
    /// Number of sheep.
    pub n_sheep: usize,
    /// Placement seed.
    pub seed: Option<u64>,
    /// Time the run ended.
    pub t_end: f64,
    /// Why it ended.
    pub stop_reason: StopReason,
    /// For numerical failures: when and why.
    pub failure: Option<String>,
    /// Target position at the end.
    pub x_T_final: Vec2,
    /// |x_T| at the end.
    pub x_T_norm_final: f64,
    /// Shepherd position at the end.
    pub y_final: Vec2,
    /// V at t = 0.
    pub V_initial: f64,
    /// V at the end.
    pub V_final: f64,
    /// Smallest pairwise distance over all accepted steps, samples and events.
    pub min_pair_distance: f64,
    /// First sliding entry, if any.
    pub sliding_entry_time: Option<f64>,
    /// Number of sliding exits.
    pub sliding_exits: u32,
    /// RHS evaluations (including event location).
    pub rhs_evals: u64,
    /// Accepted steps.
    pub steps_accepted: u64,
    /// Rejected steps.
    pub steps_rejected: u64,
    /// Output samples delivered.
    pub samples: u64,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// The located events, in time order.
    pub events: Vec<Event>,
}

/// A run could not be carried out (not a numerical failure: those end in a [`Summary`]).
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// An observer failed, e.g. a file could not be written.
    Observer(ObserveError),
}

impl std::fmt::Display for SimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SimError::Observer(e) => write!(f, "recording failed: {e}"),
        }
    }
}

impl std::error::Error for SimError {}

impl From<ObserveError> for SimError {
    fn from(e: ObserveError) -> Self {
        SimError::Observer(e)
    }
}

/// Limits from outside the problem: an interrupt flag and a wall-time budget. Both are
/// checked at every accepted step; a run that hits one ends at that step's end with its
/// files finished.
#[derive(Debug, Clone, Default)]
pub struct Limits {
    /// Set (e.g. by a Ctrl-C handler) to end the run as `interrupted`.
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Wall-clock budget in seconds; the run ends as `wall_limit` past it.
    pub max_wall: Option<f64>,
}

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
}

/// Which watched conditions fired on the last step.
#[derive(Debug, Default, Clone, Copy)]
struct Fired {
    non_finite: bool,
    target: bool,
    collision: bool,
    entry: bool,
    exit: bool,
    max_steps: bool,
    halt: Option<StopReason>,
}

impl Fired {
    fn any(&self) -> bool {
        self.non_finite
            || self.target
            || self.collision
            || self.entry
            || self.exit
            || self.max_steps
            || self.halt.is_some()
    }
}

/// The step monitor's state: cheap checks at every accepted step.
struct Watch<'p> {
    problem: &'p Problem,
    mode: Mode,
    sliding_dynamics: Option<f64>,
    /// e_y at the start of the current step (for the entry test and its location).
    e_start: Vec2,
    min_dist: f64,
    steps: u64,
    fired: Fired,
    limits: &'p Limits,
    wall: Instant,
}

impl Watch<'_> {
    fn restart(&mut self, state: &[f64], mode: Mode) {
        self.mode = mode;
        self.e_start = self.problem.tracking_error(state);
        self.fired = Fired::default();
    }

    fn check(&mut self, y: &[f64]) -> bool {
        let p = self.problem;
        self.steps += 1;
        let mut f = Fired::default();
        if !y.iter().all(|v| v.is_finite()) {
            f.non_finite = true;
            self.fired = f;
            return true;
        }
        let l = p.layout();
        let d = min_pair_distance(l.xs(y), l.ys(y));
        f.collision = d < p.collision_distance;
        f.target = p.target_distance(y) < p.stop_radius;
        match (self.mode, self.sliding_dynamics) {
            (Mode::Raw, Some(tol)) => {
                let e = p.tracking_error(y);
                let reached = norm(e) <= tol || dot(e, self.e_start) <= 0.0;
                // Enter only where the surface is attractive; this is also the hysteresis
                // that keeps an exit from being followed at once by a re-entry.
                f.entry = reached && p.sliding_margin(y).is_some_and(|m| m > 0.0);
                if !f.entry {
                    self.e_start = e;
                }
            }
            (Mode::Sliding, _) => f.exit = p.sliding_margin(y).is_some_and(|m| m < 0.0),
            _ => {}
        }
        f.max_steps = p.max_steps.is_some_and(|m| self.steps >= m);
        if self
            .limits
            .interrupt
            .as_ref()
            .is_some_and(|i| i.load(Ordering::Relaxed))
        {
            f.halt = Some(StopReason::Interrupted);
        } else if let Some(w) = self.limits.max_wall {
            if self.steps.is_multiple_of(32) && self.wall.elapsed().as_secs_f64() > w {
                f.halt = Some(StopReason::WallLimit);
            }
        }
        self.fired = f;
        // A step that an event cuts short is not kept past the event: the driver accounts
        // for the located state instead.
        if !(f.collision || f.target || f.entry || f.exit) {
            self.min_dist = self.min_dist.min(d);
        }
        f.any()
    }
}

fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Illinois search for the first time in [a, b] where `g` is ≤ 0, given g(a) > 0 ≥ g(b).
/// Returns a time where g ≤ 0, within `tol` of the crossing.
fn locate(
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    tol: f64,
    mut g: impl FnMut(f64) -> Result<f64, IntegrateError>,
) -> Result<f64, IntegrateError> {
    let mut side = 0i8;
    for _ in 0..200 {
        if b - a <= tol || fb == 0.0 {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        // Keep clear of the ends so the bracket shrinks from both sides.
        let margin = 0.01 * (b - a);
        if !(c > a + margin && c < b - margin) {
            c = 0.5 * (a + b);
        }
        let fc = g(c)?;
        if fc <= 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    Ok(b)
}

/// The functions whose zero crossings are located (see the module table).
struct EventFunctions<'p> {
    problem: &'p Problem,
    e_start: Vec2,
    tol: Option<f64>,
}

impl EventFunctions<'_> {
    fn eval(&self, which: Located, s: &[f64]) -> f64 {
        let p = self.problem;
        let l = p.layout();
        match which {
            Located::Collision => min_pair_distance(l.xs(s), l.ys(s)) - p.collision_distance,
            Located::Target => p.target_distance(s) - p.stop_radius,
            Located::Entry => {
                let ne = norm(self.e_start);
                if ne == 0.0 {
                    return -1.0; // already on the surface at the step start
                }
                dot(p.tracking_error(s), self.e_start) / ne - self.tol.unwrap_or(0.0)
            }
            Located::Exit => p.sliding_margin(s).unwrap_or(0.0),
        }
    }
}

/// Event kinds in the order they win a tie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Located {
    Collision,
    Target,
    Entry,
    Exit,
}

struct Run<'p, 'o> {
    problem: &'p Problem,
    observer: &'o mut dyn Observer,
    integ: Box<dyn Integrator>,
    count: &'p Cell<u64>,
    mode: Mode,
    samples: u64,
    events: Vec<Event>,
    sliding_entry_time: Option<f64>,
    sliding_exits: u32,
}

impl Run<'_, '_> {
    fn sample(&mut self, t: f64, state: &[f64], kind: SampleKind) -> Result<f64, SimError> {
        let p = self.problem;
        let l = p.layout();
        let min_pair = min_pair_distance(l.xs(state), l.ys(state));
        let s = Sample {
            t,
            step: self.integ.steps().0,
            kind,
            state,
            layout: l,
            target: p.target,
            mode: self.mode,
            v: p.lyapunov_v(state),
            target_distance: p.target_distance(state),
            tracking_error: norm(p.tracking_error(state)),
            min_pair_distance: min_pair,
            shepherd_velocity: p.shepherd_velocity(state, self.mode),
            sliding_margin: if self.mode == Mode::Sliding {
                p.sliding_margin(state)
            } else {
                None
            },
            step_size: self.integ.last_step_size(),
            rhs_evals: self.count.get(),
        };
        self.observer.observe(&s)?;
        self.samples += 1;
        Ok(min_pair)
    }

    fn event(&mut self, t: f64, kind: EventKind, message: String) -> Result<(), SimError> {
        let e = Event { t, kind, message };
        self.observer.event(&e)?;
        self.events.push(e);
        Ok(())
    }
}

/// Solve `problem` with the method `spec`, reporting to `observer`.
pub fn simulate(
    problem: &Problem,
    spec: &IntegratorSpec,
    observer: &mut dyn Observer,
) -> Result<Summary, SimError> {
    simulate_with(problem, spec, observer, &Limits::default())
}

/// [`simulate`] under outside [`Limits`] (interrupt flag, wall-time budget).
pub fn simulate_with(
    problem: &Problem,
    spec: &IntegratorSpec,
    observer: &mut dyn Observer,
    limits: &Limits,
) -> Result<Summary, SimError> {
    let wall = Instant::now();
    let layout = problem.layout();
    let count = Cell::new(0u64);
    let sliding_dynamics = match problem.dynamics {
        ShepherdDynamics::IdealSliding { tol } => Some(tol),
        ShepherdDynamics::Raw => None,
    };
    let meta = RunMeta {
        name: problem.name.clone(),
        n_sheep: layout.n,
        target: problem.target,
        controller: problem.controller.name().to_string(),
        shepherd_dynamics: problem.dynamics.name().to_string(),
        integrator: spec.describe(),
        seed: problem.seed,
        stop_radius: problem.stop_radius,
        t_max: problem.t_max,
    };
    observer.begin(&meta)?;
    let mut run = Run {
        problem,
        observer,
        integ: spec.build(layout.len()),
        count: &count,
        mode: Mode::Raw,
        samples: 0,
        events: Vec::new(),
        sliding_entry_time: None,
        sliding_exits: 0,
    };
    let mut state = problem.initial.clone();
    let v_initial = problem.lyapunov_v(&state);
    let conditions = Conditions::of(problem.params(), layout.n);
    run.event(0.0, EventKind::Start, conditions.one_line())?;
    let mut min_dist = run.sample(0.0, &state, SampleKind::Grid)?;
    let mut t = 0.0;
    let mut watch = Watch {
        problem,
        mode: Mode::Raw,
        sliding_dynamics,
        e_start: problem.tracking_error(&state),
        min_dist,
        steps: 0,
        fired: Fired::default(),
        limits,
        wall,
    };

    let (stop_reason, failure) = 'run: {
        if problem.target_distance(&state) < problem.stop_radius {
            run.event(
                0.0,
                EventKind::TargetReached,
                "|x_T| < r_stop at t = 0".into(),
            )?;
            break 'run (StopReason::TargetReached, None);
        }
        if let Some(tol) = sliding_dynamics {
            if norm(problem.tracking_error(&state)) <= tol
                && problem.sliding_margin(&state).is_some_and(|m| m > 0.0)
            {
                problem.project_onto_surface(&mut state);
                run.mode = Mode::Sliding;
                run.sliding_entry_time = Some(0.0);
                run.event(
                    0.0,
                    EventKind::SlidingEntry,
                    "on the sliding surface at t = 0".into(),
                )?;
            }
        }
        run.integ.reset(0.0, &state);
        watch.restart(&state, run.mode);
        let mut k: u64 = 1;
        let mut located_buf = vec![0.0; layout.len()];
        let mut probe = vec![0.0; layout.len()];
        let mut repeats = 0u32;
        loop {
            let t_target = (k as f64 * problem.output_interval).min(problem.t_max);
            let rhs = Counted {
                rhs: problem.rhs(run.mode),
                count: &count,
            };
            let advanced = run
                .integ
                .advance(&rhs, t_target, &mut |_, y| watch.check(y));
            if let Err(e) = advanced {
                t = run.integ.t();
                state.copy_from_slice(run.integ.state());
                let msg = e.to_string();
                run.event(t, EventKind::SolverFailure, msg.clone())?;
                break 'run (
                    StopReason::SolverFailure,
                    Some(format!("{} failed: {msg}", spec.name())),
                );
            }
            let fired = watch.fired;
            if !fired.any() {
                t = t_target;
                state.copy_from_slice(run.integ.state());
                run.sample(t, &state, SampleKind::Grid)?;
                if t >= problem.t_max {
                    run.event(
                        t,
                        EventKind::TMax,
                        format!("t_max = {} reached", problem.t_max),
                    )?;
                    break 'run (StopReason::TMax, None);
                }
                k += 1;
                continue;
            }
            watch.fired = Fired::default();
            if let Some(reason) = fired.halt.filter(|_| {
                !(fired.non_finite || fired.target || fired.collision || fired.entry || fired.exit)
            }) {
                t = run.integ.t();
                state.copy_from_slice(run.integ.state());
                let (kind, msg) = match reason {
                    StopReason::Interrupted => {
                        (EventKind::Interrupted, format!("interrupted at t = {t}"))
                    }
                    _ => (
                        EventKind::WallLimit,
                        format!(
                            "wall-time limit of {} s reached at t = {t}",
                            limits.max_wall.unwrap_or(0.0)
                        ),
                    ),
                };
                run.sample(t, &state, SampleKind::Event)?;
                run.event(t, kind, msg.clone())?;
                break 'run (reason, Some(msg));
            }
            let (ta, ya) = run.integ.step_start();
            let ya = ya.to_vec();
            let tb = run.integ.t();
            let yb = run.integ.state().to_vec();
            if fired.non_finite {
                let bad = yb.iter().position(|v| !v.is_finite()).unwrap_or(0);
                state.copy_from_slice(&ya);
                t = ta;
                let what = describe_component(bad, layout.n, problem.target);
                let msg = format!(
                    "the state became non-finite ({what}) in the step from t = {ta} to t = {tb}{}",
                    singular_hint(problem, &state)
                );
                run.sample(t, &state, SampleKind::Event)?;
                run.event(t, EventKind::NonFinite, msg.clone())?;
                break 'run (StopReason::NonFinite, Some(msg));
            }
            let event_fn = EventFunctions {
                problem,
                e_start: watch.e_start,
                tol: sliding_dynamics,
            };
            let tol_t = 4.0 * f64::EPSILON * tb.abs().max(1.0);
            let rhs = Counted {
                rhs: problem.rhs(run.mode),
                count: &count,
            };
            let mut candidates: Vec<(f64, Located)> = Vec::new();
            let mut locate_error = None;
            for (on, which) in [
                (fired.collision, Located::Collision),
                (fired.target, Located::Target),
                (fired.entry, Located::Entry),
                (fired.exit, Located::Exit),
            ] {
                if !on {
                    continue;
                }
                let (ga, gb) = (event_fn.eval(which, &ya), event_fn.eval(which, &yb));
                let t_star = if ga <= 0.0 {
                    ta
                } else if gb > 0.0 {
                    // Entry by reversal of e_y without a clean crossing of the located
                    // function: take the step end.
                    tb
                } else {
                    let integ = &mut run.integ;
                    let found = locate((ta, ga), (tb, gb), tol_t, |tc| {
                        integ.state_at(&rhs, tc, &mut probe)?;
                        Ok(event_fn.eval(which, &probe))
                    });
                    match found {
                        Ok(ts) => ts,
                        Err(e) => {
                            locate_error = Some(e);
                            break;
                        }
                    }
                };
                candidates.push((t_star, which));
            }
            if let Some(e) = locate_error {
                let msg = e.to_string();
                t = ta;
                state.copy_from_slice(&ya);
                run.event(t, EventKind::SolverFailure, msg.clone())?;
                break 'run (
                    StopReason::SolverFailure,
                    Some(format!("{} failed locating an event: {msg}", spec.name())),
                );
            }
            let Some(&(t_star, which)) = candidates.iter().min_by(|a, b| a.0.total_cmp(&b.0))
            else {
                // Only the step limit fired.
                t = tb;
                state.copy_from_slice(run.integ.state());
                let msg = max_steps_message(problem, sliding_dynamics.is_some(), t, &state);
                run.sample(t, &state, SampleKind::Event)?;
                run.event(t, EventKind::MaxSteps, msg.clone())?;
                break 'run (StopReason::MaxSteps, Some(msg));
            };
            if t_star >= tb {
                located_buf.copy_from_slice(&yb);
            } else if t_star <= ta {
                located_buf.copy_from_slice(&ya);
            } else if let Err(e) = run.integ.state_at(&rhs, t_star, &mut located_buf) {
                let msg = e.to_string();
                run.event(ta, EventKind::SolverFailure, msg.clone())?;
                break 'run (StopReason::SolverFailure, Some(msg));
            }
            state.copy_from_slice(&located_buf);
            repeats = if t_star <= t { repeats + 1 } else { 0 };
            t = t_star;
            let l = layout;
            min_dist = min_dist.min(min_pair_distance(l.xs(&state), l.ys(&state)));
            match which {
                Located::Collision => {
                    let d = min_pair_distance(l.xs(&state), l.ys(&state));
                    run.sample(t, &state, SampleKind::Event)?;
                    run.event(
                        t,
                        EventKind::Collision,
                        format!("two sheep within {d:.3e} of each other at t = {t}"),
                    )?;
                    break 'run (StopReason::Collision, None);
                }
                Located::Target => {
                    run.sample(t, &state, SampleKind::Event)?;
                    run.event(
                        t,
                        EventKind::TargetReached,
                        format!("|x_T| = {} reached at t = {t}", problem.stop_radius),
                    )?;
                    break 'run (StopReason::TargetReached, None);
                }
                Located::Entry => {
                    problem.project_onto_surface(&mut state);
                    run.mode = Mode::Sliding;
                    run.sliding_entry_time.get_or_insert(t);
                    run.sample(t, &state, SampleKind::Event)?;
                    let m = problem.sliding_margin(&state).unwrap_or(f64::NAN);
                    run.event(
                        t,
                        EventKind::SlidingEntry,
                        format!("sliding surface e_y = 0 reached at t = {t} (margin {m:.4e})"),
                    )?;
                }
                Located::Exit => {
                    run.mode = Mode::Raw;
                    run.sliding_exits += 1;
                    run.sample(t, &state, SampleKind::Event)?;
                    run.event(
                        t,
                        EventKind::SlidingExit,
                        format!("sliding margin |u_y| − K1·|ẋ_T| < 0 at t = {t}; back to raw"),
                    )?;
                }
            }
            if repeats > 100 {
                let msg = format!("events repeat without time advancing at t = {t}");
                run.event(t, EventKind::SolverFailure, msg.clone())?;
                break 'run (StopReason::SolverFailure, Some(msg));
            }
            run.integ.reset(t, &state);
            watch.restart(&state, run.mode);
            if fired.max_steps {
                let msg = max_steps_message(problem, sliding_dynamics.is_some(), t, &state);
                run.event(t, EventKind::MaxSteps, msg.clone())?;
                break 'run (StopReason::MaxSteps, Some(msg));
            }
        }
    };

    let (accepted, rejected) = run.integ.steps();
    min_dist = min_dist.min(watch.min_dist);
    let x_t = layout.sheep(&state, problem.target);
    let summary = Summary {
        name: problem.name.clone(),
        integrator: spec.name().to_string(),
        integrator_settings: spec.describe(),
        controller: problem.controller.name().to_string(),
        shepherd_dynamics: problem.dynamics.name().to_string(),
        n_sheep: layout.n,
        seed: problem.seed,
        t_end: t,
        stop_reason,
        failure,
        x_T_final: x_t,
        x_T_norm_final: norm(x_t),
        y_final: layout.shepherd(&state),
        V_initial: v_initial,
        V_final: problem.lyapunov_v(&state),
        min_pair_distance: min_dist,
        sliding_entry_time: run.sliding_entry_time,
        sliding_exits: run.sliding_exits,
        rhs_evals: count.get(),
        steps_accepted: accepted,
        steps_rejected: rejected,
        samples: run.samples,
        wall_s: wall.elapsed().as_secs_f64(),
        events: run.events,
    };
    run.observer.finish(&summary)?;
    Ok(summary)
}

/// The step-limit message, with a hint when a sliding-mode law is integrated raw (it chatters).
fn max_steps_message(problem: &Problem, ideal_sliding: bool, t: f64, state: &[f64]) -> String {
    let raw_sliding_law = !ideal_sliding && problem.sliding_margin(state).is_some();
    format!(
        "max_steps = {} reached at t = {t}{}",
        problem.max_steps.unwrap_or(0),
        if raw_sliding_law {
            " (a sliding-mode law integrated raw chatters and crawls; \
             try shepherd.dynamics = \"ideal_sliding\")"
        } else {
            ""
        }
    )
}

fn describe_component(i: usize, n: usize, target: usize) -> String {
    if i >= 2 * n {
        "shepherd position".to_string()
    } else {
        let sheep = i % n;
        let tag = if sheep == target { " (the target)" } else { "" };
        format!("sheep {sheep}{tag}")
    }
}

fn singular_hint(problem: &Problem, last_finite: &[f64]) -> String {
    let l = problem.layout();
    let (x_t, y) = (
        l.sheep(last_finite, problem.target),
        l.shepherd(last_finite),
    );
    let d = norm([x_t[0] - y[0], x_t[1] - y[1]]);
    if d < 1e-6 {
        format!("; the shepherd was {d:.2e} from the target, where the control law is singular")
    } else {
        String::new()
    }
}
