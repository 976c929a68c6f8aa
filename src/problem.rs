//! The problem: model + controller + shepherd dynamics + targets + initial state + time span.
//!
//! A [`Problem`] is immutable and cheap to clone; [`crate::run::simulate`] solves it with any
//! integrator. It also owns the right-hand side ([`ShepherdingRhs`]) and the diagnostics the
//! driver needs at output times and events (V, e_y, sliding margins). Limits from outside the
//! problem (steps, wall time, interrupts) are [`crate::run::Limits`].
//!
//! A team is M shepherds and K targets (our extension of the paper's Section II): every sheep
//! feels the sum of the shepherds' repulsions, Σ_j f_y(x_i − y_j), and the task is done when
//! every target is within the stop radius of its goal. Each shepherd has its own sliding
//! surface, on the target it is assigned ([`crate::control::assigned`]: shepherd j on target
//! j mod K), and slides or not on its own. One shepherd and one target at the origin is the
//! paper's problem, computed the same way to the bit.

use std::cell::OnceCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use serde::Serialize;

use crate::control::{
    assigned, lyapunov_v, norm, ControlInput, Controller, SwarmView, Target, TeamInput,
};
use crate::integrate::{IntegratorSpec, Rhs};
use crate::model::{Layout, ModelParams, Swarm, Vec2};

/// How the shepherd's ẏ = u_y is integrated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "dynamics")]
pub enum ShepherdDynamics {
    /// ẏ = u_y as written, integrated as ODE state.
    Raw,
    /// The Filippov solution of a sliding-mode law: integrate `Raw` until the sliding surface
    /// e_y = 0 is reached (|e_y| ≤ `tol`, or e_y reverses within a step), then keep
    /// y = K1·x_T by the equivalent control ẏ = K1·ẋ_T while the sliding margin stays ≥ 0;
    /// in a team, each shepherd on its own surface.
    IdealSliding {
        /// Reaching tolerance on |e_y| (length units).
        tol: f64,
    },
}

impl ShepherdDynamics {
    /// Name used in configs and summaries.
    pub fn name(&self) -> &'static str {
        match self {
            ShepherdDynamics::Raw => "raw",
            ShepherdDynamics::IdealSliding { .. } => "ideal_sliding",
        }
    }
}

/// Which vector field is in force for a shepherd right now.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// ẏ = u_y from the controller.
    Raw,
    /// On the controller's sliding surface: ẏ = Dφ(x_T)·ẋ_T, its equivalent control
    /// (ẏ = K1·ẋ_T for eq. `uy`).
    Sliding,
}

/// What went wrong inside the control law during a run. A run keeps the first one
/// ([`LawFaults`]) and its stop reports it, so that a law's own failure is not taken for the
/// integrator's (a NaN velocity otherwise shows up as step-size underflow).
#[derive(Debug, Clone, PartialEq)]
pub enum LawFault {
    /// The law panicked at time `t` (the panic's message).
    Panicked {
        /// When.
        t: f64,
        /// The panic's message.
        message: String,
    },
    /// The law returned the non-finite velocity `u` at a finite state at time `t`.
    NonFinite {
        /// When.
        t: f64,
        /// What it returned.
        u: Vec2,
    },
}

impl LawFault {
    /// When it happened.
    pub fn t(&self) -> f64 {
        match self {
            LawFault::Panicked { t, .. } | LawFault::NonFinite { t, .. } => *t,
        }
    }
}

/// A velocity a law returned, for messages: `NaN` when both components are, else both
/// (`(NaN, 3)`).
pub(crate) fn velocity_text(u: Vec2) -> String {
    if u[0].is_nan() && u[1].is_nan() {
        "NaN".to_string()
    } else {
        format!("({}, {})", u[0], u[1])
    }
}

/// Where a run keeps the first [`LawFault`] (one per run, on the thread that integrates it).
pub type LawFaults = OnceCell<LawFault>;

/// The modes of a team's shepherds: all in one mode, or each in its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Modes<'a> {
    /// Every shepherd in this mode.
    All(Mode),
    /// Shepherd j in mode j.
    Each(&'a [Mode]),
}

impl Modes<'_> {
    /// Shepherd `j`'s mode.
    pub fn of(&self, j: usize) -> Mode {
        match self {
            Modes::All(m) => *m,
            Modes::Each(ms) => ms[j],
        }
    }

    /// Whether any shepherd is raw (its velocity is the law's).
    fn any_raw(&self, m: usize) -> bool {
        (0..m).any(|j| self.of(j) == Mode::Raw)
    }
}

/// Room for what a team's inputs hold per target (the swarm's force on it and its
/// velocity), reused: one per thread, so that the right-hand side of a team does not allocate.
#[derive(Debug, Default)]
pub struct TeamScratch {
    w: Vec<Vec2>,
    xdot: Vec<Vec2>,
}

thread_local! {
    /// The right-hand side's [`TeamScratch`] (a team's only; one per thread).
    static RHS_SCRATCH: std::cell::RefCell<TeamScratch> = std::cell::RefCell::default();
}

/// A shepherding problem, ready to solve.
#[derive(Debug, Clone)]
pub struct Problem {
    /// Experiment name (file stem or preset name), carried into the summary and recordings;
    /// the integration never reads it.
    pub name: String,
    /// The sheep model, with the number of shepherds in its layout.
    pub swarm: Swarm,
    /// The shepherds' control law.
    pub controller: Arc<dyn Controller>,
    /// How ẏ is integrated.
    pub dynamics: ShepherdDynamics,
    /// The targets T_1…T_K and their goals (the paper: one, its goal the origin).
    pub targets: Vec<Target>,
    /// Initial state in [`Layout`] order.
    pub initial: Vec<f64>,
    /// Seed of the random placement that made `initial`, if any (for the summary).
    pub seed: Option<u64>,
    /// End of the time span.
    pub t_max: f64,
    /// Stop when every target is within this radius of its goal.
    pub stop_radius: f64,
    /// Spacing of output samples in simulated time.
    pub output_interval: f64,
    /// A collision is a pairwise distance below this.
    pub collision_distance: f64,
    /// Sampled-data control: u is computed at t_k = k·T and held until t_{k+1} (zero-order
    /// hold); `None`: the law acts continuously, at every RHS call.
    pub sample_period: Option<f64>,
    /// Why the method was chosen, when `integrator.method = "auto"` chose it (`auto: rkc
    /// (stiff: …)`), for the summary and recordings; the integration never reads it.
    pub method_choice: Option<String>,
    /// SHA-256 of the experiment's canonical TOML ([`crate::config::Experiment::sha256`]),
    /// for the recordings' provenance: set by the runs that record (`run_experiment`, an
    /// episode with outputs), `None` in a problem as an experiment builds it.
    pub experiment_sha256: Option<String>,
    /// When the placed swarm's own transient is over, in the run's time: the model's
    /// [`ModelParams::transient`] less the settled start that came before t = 0 (0 once it
    /// covers it). The summary's `min_pair_distance_settled` is taken from then on.
    pub settled_from: f64,
}

impl Problem {
    /// State layout.
    pub fn layout(&self) -> Layout {
        self.swarm.layout
    }

    /// Model constants.
    pub fn params(&self) -> &ModelParams {
        &self.swarm.params
    }

    /// Number of shepherds M.
    pub fn n_shepherds(&self) -> usize {
        self.swarm.layout.m
    }

    /// Number of targets K.
    pub fn n_targets(&self) -> usize {
        self.targets.len()
    }

    /// The index of the first target sheep (the only one of a one-target run).
    pub fn target(&self) -> usize {
        self.targets[0].index
    }

    /// Whether this is the paper's problem: one shepherd, one target.
    pub fn is_single(&self) -> bool {
        self.n_shepherds() == 1 && self.targets.len() == 1
    }

    /// Target `k`'s position relative to its goal.
    fn relative_to_goal(&self, state: &[f64], k: usize) -> Vec2 {
        let t = self.targets[k];
        t.from_goal(self.layout().sheep(state, t.index))
    }

    /// What the paper's shepherd sees at `state`, in O(N) (only the target's forces are
    /// needed): the one-shepherd, one-target input. In a team, the first shepherd on its
    /// assigned target ([`Problem::input_of`] for the others).
    pub fn control_input<'s>(&self, state: &'s [f64]) -> ControlInput<'s> {
        if !self.is_single() {
            return self.input_of(state, 0);
        }
        let l = self.layout();
        let (xs, ys) = (l.xs(state), l.ys(state));
        let t = self.targets[0];
        let x_t = l.sheep(state, t.index);
        let y = l.shepherd(state);
        let w_t = self.swarm.interaction_on(xs, ys, t.index);
        let f_yt = self.swarm.shepherd_force(x_t, y);
        let g = t.goal;
        ControlInput {
            x_t: [x_t[0] - g[0], x_t[1] - g[1]],
            y: [y[0] - g[0], y[1] - g[1]],
            w_t,
            xdot_t: [w_t[0] + f_yt[0], w_t[1] + f_yt[1]],
            swarm: SwarmView {
                xs,
                ys,
                target: t.index,
                origin: g,
            },
        }
    }

    /// What shepherd `j` sees of its assigned target at `state` ([`TeamInput::input`]), in
    /// O(N + M).
    pub fn input_of<'s>(&self, state: &'s [f64], j: usize) -> ControlInput<'s> {
        if self.is_single() {
            return self.control_input(state);
        }
        let l = self.layout();
        let k = assigned(j, self.targets.len());
        let t = self.targets[k];
        let x = l.sheep(state, t.index);
        let (mut w, xdot) = self.target_forces(state, k);
        // The other shepherds' pushes, as TeamInput::input_on adds them.
        for i in (0..l.m).filter(|&i| i != j) {
            let f = self.swarm.shepherd_force(x, l.shepherd_at(state, i));
            w = [w[0] + f[0], w[1] + f[1]];
        }
        let (y, g) = (l.shepherd_at(state, j), t.goal);
        ControlInput {
            x_t: [x[0] - g[0], x[1] - g[1]],
            y: [y[0] - g[0], y[1] - g[1]],
            w_t: w,
            xdot_t: xdot,
            swarm: SwarmView {
                xs: l.xs(state),
                ys: l.ys(state),
                target: t.index,
                origin: g,
            },
        }
    }

    /// w_k and ẋ_k of target `k` at `state`: the swarm's force on it (eq. `wt`) and its
    /// velocity, every shepherd's push added in shepherd order (as the right-hand side adds
    /// them).
    fn target_forces(&self, state: &[f64], k: usize) -> (Vec2, Vec2) {
        let l = self.layout();
        let i = self.targets[k].index;
        let w = self.swarm.interaction_on(l.xs(state), l.ys(state), i);
        let x = l.sheep(state, i);
        let mut v = w;
        for j in 0..l.m {
            let f = self.swarm.shepherd_force(x, l.shepherd_at(state, j));
            v = [v[0] + f[0], v[1] + f[1]];
        }
        (w, v)
    }

    /// Everything a team's law sees at `state`, its per-target parts held in `scratch`
    /// (O(K·N)).
    pub fn team_input<'s>(
        &'s self,
        state: &'s [f64],
        scratch: &'s mut TeamScratch,
    ) -> TeamInput<'s> {
        let k = self.targets.len();
        scratch.w.clear();
        scratch.xdot.clear();
        for t in 0..k {
            let (w, v) = self.target_forces(state, t);
            scratch.w.push(w);
            scratch.xdot.push(v);
        }
        let l = self.layout();
        TeamInput {
            targets: &self.targets,
            w: &scratch.w,
            xdot: &scratch.xdot,
            shepherds: l.shepherds(state),
            xs: l.xs(state),
            ys: l.ys(state),
            model: self.params(),
        }
    }

    /// The error e = φ(x_T) − y of shepherd `j` from its sliding surface, if the controller
    /// declares one (for the paper's law, e_y = K1·x_T − y, relative to the target's goal).
    pub fn surface_error(&self, state: &[f64], j: usize) -> Option<Vec2> {
        let s = self.controller.surface()?;
        let (x, y) = self.frame_of(state, j);
        Some(s.error(x, y))
    }

    /// Shepherd `j`'s assigned target and its own position, relative to the target's goal.
    fn frame_of(&self, state: &[f64], j: usize) -> (Vec2, Vec2) {
        let k = assigned(j, self.targets.len());
        let g = self.targets[k].goal;
        let y = self.layout().shepherd_at(state, j);
        (self.relative_to_goal(state, k), [y[0] - g[0], y[1] - g[1]])
    }

    /// e_y = K1·x_T − y (eq. `ey`) of shepherd `j` on its assigned target: the paper's
    /// tracking error, reported for every law.
    pub fn tracking_error_of(&self, state: &[f64], j: usize) -> Vec2 {
        let (x_t, y) = self.frame_of(state, j);
        let k1 = self.params().k1;
        [k1 * x_t[0] - y[0], k1 * x_t[1] - y[1]]
    }

    /// |e_y| (eq. `ey`): the first shepherd's in a one-shepherd run, the largest over the
    /// shepherds of a team.
    pub fn tracking_error(&self, state: &[f64]) -> f64 {
        (0..self.n_shepherds())
            .map(|j| norm(self.tracking_error_of(state, j)))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// V = ½|x_T|² + |e_y| (eq. `V>0`); for a team, Σ_k ½|x_k − g_k|² + Σ_j |e_j| (each
    /// shepherd's error on its assigned target).
    pub fn lyapunov_v(&self, state: &[f64]) -> f64 {
        if self.is_single() {
            let (x_t, y) = self.frame_of(state, 0);
            return lyapunov_v(self.params().k1, x_t, y);
        }
        let half: f64 = (0..self.targets.len())
            .map(|k| {
                let x = self.relative_to_goal(state, k);
                0.5 * (x[0] * x[0] + x[1] * x[1])
            })
            .sum();
        let errors: f64 = (0..self.n_shepherds())
            .map(|j| norm(self.tracking_error_of(state, j)))
            .sum();
        half + errors
    }

    /// |x_T − g|, the target's distance to its goal; for several targets, the largest (the
    /// run stops when it falls below the stop radius: every target in).
    pub fn target_distance(&self, state: &[f64]) -> f64 {
        (0..self.targets.len())
            .map(|k| self.target_distance_of(state, k))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Target `k`'s distance to its goal.
    pub fn target_distance_of(&self, state: &[f64], k: usize) -> f64 {
        let t = self.targets[k];
        t.distance(self.layout().sheep(state, t.index))
    }

    /// The first shepherd's velocity under `mode` (every shepherd's: [`Problem::velocities`]).
    pub fn shepherd_velocity(&self, state: &[f64], mode: Mode) -> Vec2 {
        let mut u = vec![[0.0; 2]; self.n_shepherds()];
        self.velocities(0.0, state, Modes::All(mode), None, &mut u);
        u[0]
    }

    /// Every shepherd's velocity at `state`, time `t`, into `out`: a sliding shepherd's is its
    /// surface's equivalent control, a raw one's the law's (its faults kept in `faults`).
    pub fn velocities(
        &self,
        t: f64,
        state: &[f64],
        modes: Modes<'_>,
        faults: Option<&LawFaults>,
        out: &mut [Vec2],
    ) {
        if self.is_single() {
            let c = self.control_input(state);
            out[0] = match (modes.of(0), self.controller.surface()) {
                (Mode::Sliding, Some(s)) => s.equivalent_control(c.x_t, c.xdot_t),
                _ => self.law(t, &c, faults),
            };
            return;
        }
        let mut scratch = TeamScratch::default();
        let team = self.team_input(state, &mut scratch);
        self.team_velocities(t, &team, modes, faults, out);
    }

    /// What controller `c` (not the problem's own) commands every shepherd at `state`: the
    /// baselines a learned policy is scored against act through this.
    pub fn velocities_of(&self, c: &dyn Controller, state: &[f64]) -> Vec<Vec2> {
        if self.is_single() {
            return vec![c.control(&self.control_input(state))];
        }
        let mut scratch = TeamScratch::default();
        let team = self.team_input(state, &mut scratch);
        let mut out = vec![[0.0; 2]; self.n_shepherds()];
        c.control_team(&team, &mut out);
        out
    }

    /// A team's velocities from its input: the law's for the raw shepherds, then each
    /// sliding one's equivalent control on its assigned target.
    fn team_velocities(
        &self,
        t: f64,
        team: &TeamInput<'_>,
        modes: Modes<'_>,
        faults: Option<&LawFaults>,
        out: &mut [Vec2],
    ) {
        let m = self.n_shepherds();
        if modes.any_raw(m) {
            self.law_team(t, team, faults, out);
        }
        if let Some(s) = self.controller.surface() {
            for (j, u) in out.iter_mut().enumerate() {
                if modes.of(j) == Mode::Sliding {
                    let c = team.input(j);
                    *u = s.equivalent_control(c.x_t, c.xdot_t);
                }
            }
        }
    }

    /// The sliding margin |u_y| − |Dφ·ẋ_T| of shepherd `j` for a sliding-mode controller (for
    /// the paper's law |u_y| − K1·|ẋ_T|), else `None`.
    pub fn sliding_margin(&self, state: &[f64], j: usize) -> Option<f64> {
        let surface = self.controller.surface()?;
        let c = self.input_of(state, j);
        self.controller
            .sliding_gain(&c)
            .map(|g| g - surface.equivalent_speed(c.x_t, c.xdot_t))
    }

    /// Put shepherd `j` on its sliding surface, y := φ(x_T) (for the paper's law y := K1·x_T);
    /// nothing for a law without one.
    pub fn project_onto_surface(&self, state: &mut [f64], j: usize) {
        let Some(s) = self.controller.surface() else {
            return;
        };
        let k = assigned(j, self.targets.len());
        let g = self.targets[k].goal;
        let p = s.point(self.relative_to_goal(state, k));
        self.layout()
            .set_shepherd_at(state, j, [p[0] + g[0], p[1] + g[1]]);
    }

    /// The law's velocity for `c` at time `t`. With `faults`, a panic of the law is caught and
    /// kept there (the velocity is then NaN, so the run stops at once), as is a non-finite
    /// velocity; without, a panic goes on unwinding.
    pub fn law(&self, t: f64, c: &ControlInput<'_>, faults: Option<&LawFaults>) -> Vec2 {
        let Some(faults) = faults else {
            return self.controller.control(c);
        };
        let u = match catch_unwind(AssertUnwindSafe(|| self.controller.control(c))) {
            Ok(u) => u,
            Err(p) => {
                let _ = faults.set(LawFault::Panicked {
                    t,
                    message: panic_text(&p),
                });
                return [f64::NAN, f64::NAN];
            }
        };
        // A law fed a non-finite state (an overflowing step) is not at fault.
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&u)
            && finite(&[c.x_t, c.y, c.w_t, c.xdot_t].concat())
            && finite(c.swarm.xs)
            && finite(c.swarm.ys)
        {
            let _ = faults.set(LawFault::NonFinite { t, u });
        }
        u
    }

    /// A team law's velocities ([`Controller::control_team`]) at time `t` into `out`, its
    /// faults kept as [`Problem::law`] keeps them.
    fn law_team(&self, t: f64, team: &TeamInput<'_>, faults: Option<&LawFaults>, out: &mut [Vec2]) {
        let Some(faults) = faults else {
            return self.controller.control_team(team, out);
        };
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| self.controller.control_team(team, out))) {
            let _ = faults.set(LawFault::Panicked {
                t,
                message: panic_text(&p),
            });
            out.fill([f64::NAN, f64::NAN]);
            return;
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if let Some(u) = out.iter().find(|u| !finite(&u[..])) {
            let fed = finite(team.xs) && finite(team.ys) && finite(team.shepherds);
            if fed {
                let _ = faults.set(LawFault::NonFinite { t, u: *u });
            }
        }
    }

    /// The right-hand side with every shepherd in `mode`.
    pub fn rhs(&self, mode: Mode) -> ShepherdingRhs<'_> {
        self.rhs_in(Modes::All(mode), None)
    }

    /// The right-hand side with the shepherds' velocities held at `held` (sampled-data
    /// control, one per shepherd), or each shepherd in its mode if `held` is `None`.
    pub fn rhs_in<'a>(&'a self, modes: Modes<'a>, held: Option<&'a [Vec2]>) -> ShepherdingRhs<'a> {
        ShepherdingRhs {
            problem: self,
            modes,
            held,
            faults: None,
        }
    }
}

/// The sheep alone, no shepherd: the swarm a settled start relaxes (eqs. `dot xi` without
/// the f_y terms), state `[xs, ys]`.
struct Unherded<'a>(&'a Swarm);

impl Rhs for Unherded<'_> {
    fn dim(&self) -> usize {
        2 * self.0.layout.n
    }

    fn eval(&self, _t: f64, state: &[f64], d: &mut [f64]) {
        let (dxs, dys) = d.split_at_mut(self.0.layout.n);
        self.0.sheep_velocity(state, dxs, dys);
    }

    fn jac_vec(&self, _t: f64, state: &[f64], v: &[f64], out: &mut [f64]) {
        self.0.jac_vec(state, v, out);
    }
}

/// Where the sheep at `sheep` are after relaxing for `duration` without a shepherd (attraction
/// and repulsion only), integrated by `integrator`: a settled start (`scenario.settle`). The
/// swarm placed uniformly at random first contracts fast, by a contraction rate of about
/// m_a·N; a settled start begins the task after that, near the swarm's own equilibrium.
/// Deterministic: the same sheep, duration and method give the same positions.
pub fn settle(
    params: ModelParams,
    sheep: &[Vec2],
    duration: f64,
    integrator: &IntegratorSpec,
) -> Result<Vec<Vec2>, String> {
    let n = sheep.len();
    let swarm = Swarm::herded(params, n, 0);
    let rhs = Unherded(&swarm);
    let mut y0: Vec<f64> = sheep.iter().map(|p| p[0]).collect();
    y0.extend(sheep.iter().map(|p| p[1]));
    let mut method = integrator.build(2 * n);
    method.reset(0.0, &y0);
    method
        .advance(&rhs, duration, &mut |_, _| false)
        .map_err(|e| e.to_string())?;
    let y = &method.step_state().y;
    Ok((0..n).map(|i| [y[i], y[n + i]]).collect())
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

/// ẋ_i = f_ai + f_bi + Σ_j f_yi(y_j) (eq. `dot xi`, summed over a team's shepherds) and
/// ẏ_j = u_j (eq. `u_y`) or its equivalent control.
#[derive(Debug, Clone, Copy)]
pub struct ShepherdingRhs<'a> {
    problem: &'a Problem,
    modes: Modes<'a>,
    /// Held controls (zero-order hold between sample instants), one per shepherd.
    held: Option<&'a [Vec2]>,
    /// Where the law's faults are kept (a run's), if anywhere.
    faults: Option<&'a LawFaults>,
}

impl<'a> ShepherdingRhs<'a> {
    /// The same right-hand side, keeping the law's faults in `faults` ([`Problem::law`]).
    pub fn watching(mut self, faults: &'a LawFaults) -> Self {
        self.faults = Some(faults);
        self
    }

    /// The paper's right-hand side: one shepherd, one target (the hot path, as it always was).
    fn eval_single(&self, t: f64, state: &[f64], d: &mut [f64]) {
        let p = self.problem;
        let l = p.layout();
        let n = l.n;
        let (xs, ys) = (l.xs(state), l.ys(state));
        let y = l.shepherd(state);
        let target = p.targets[0];
        let (dsheep, dshepherd) = d.split_at_mut(2 * n);
        let (dxs, dys) = dsheep.split_at_mut(n);
        p.swarm.interactions(xs, ys, dxs, dys);
        let w_t = [dxs[target.index], dys[target.index]];
        p.swarm.add_shepherd(xs, ys, y, dxs, dys);
        let xdot_t = [dxs[target.index], dys[target.index]];
        let g = target.goal;
        let x_t = [xs[target.index] - g[0], ys[target.index] - g[1]];
        let u = match (self.held, self.modes.of(0), p.controller.surface()) {
            (Some(u), _, _) => u[0],
            (None, Mode::Sliding, Some(s)) => s.equivalent_control(x_t, xdot_t),
            _ => p.law(
                t,
                &ControlInput {
                    x_t,
                    y: [y[0] - g[0], y[1] - g[1]],
                    w_t,
                    xdot_t,
                    swarm: SwarmView {
                        xs,
                        ys,
                        target: target.index,
                        origin: g,
                    },
                },
                self.faults,
            ),
        };
        dshepherd[0] = u[0];
        dshepherd[1] = u[1];
    }

    /// A team's right-hand side: the shepherds' pushes summed, each target's w and ẋ read off
    /// the sheep rows, the law called once for every raw shepherd.
    fn eval_team(&self, t: f64, state: &[f64], d: &mut [f64]) {
        let p = self.problem;
        let l = p.layout();
        let n = l.n;
        let (xs, ys) = (l.xs(state), l.ys(state));
        let (dsheep, dshepherds) = d.split_at_mut(2 * n);
        let (dxs, dys) = dsheep.split_at_mut(n);
        let u: &mut [Vec2] = dshepherds.as_chunks_mut::<2>().0;
        if let Some(h) = self.held {
            p.swarm.sheep_velocity(state, dxs, dys);
            u.copy_from_slice(h);
            return;
        }
        RHS_SCRATCH.with_borrow_mut(|scratch| {
            p.swarm.interactions(xs, ys, dxs, dys);
            scratch.w.clear();
            scratch
                .w
                .extend(p.targets.iter().map(|t| [dxs[t.index], dys[t.index]]));
            p.swarm.add_shepherds(xs, ys, l.shepherds(state), dxs, dys);
            scratch.xdot.clear();
            scratch
                .xdot
                .extend(p.targets.iter().map(|t| [dxs[t.index], dys[t.index]]));
            let team = TeamInput {
                targets: &p.targets,
                w: &scratch.w,
                xdot: &scratch.xdot,
                shepherds: l.shepherds(state),
                xs,
                ys,
                model: p.params(),
            };
            p.team_velocities(t, &team, self.modes, self.faults, u);
        });
    }
}

impl Rhs for ShepherdingRhs<'_> {
    fn dim(&self) -> usize {
        self.problem.layout().len()
    }

    fn eval(&self, t: f64, state: &[f64], d: &mut [f64]) {
        if self.problem.is_single() {
            self.eval_single(t, state, d)
        } else {
            self.eval_team(t, state, d)
        }
    }

    /// Sheep rows analytic ([`crate::model::Swarm::jac_vec`]). Shepherd rows: held, zero;
    /// sliding, the surface's equivalent control of the assigned target's rows (K1 times them
    /// for ẏ = K1·ẋ_T); raw, a forward difference of the control law along v (the law's own
    /// derivative is long and is not where the stiffness is).
    fn jac_vec(&self, t: f64, state: &[f64], v: &[f64], out: &mut [f64]) {
        let p = self.problem;
        let l = p.layout();
        let (n, m) = (l.n, l.m);
        p.swarm.jac_vec(state, v, out);
        if self.held.is_some() {
            // ẏ = u is constant over the hold.
            out[2 * n..].fill(0.0);
            return;
        }
        let surface = p.controller.surface();
        let mut raw = false;
        for j in 0..m {
            match (self.modes.of(j), surface) {
                (Mode::Sliding, Some(s)) => {
                    let k = assigned(j, p.targets.len());
                    let i = p.targets[k].index;
                    let jv =
                        s.equivalent_control(p.relative_to_goal(state, k), [out[i], out[n + i]]);
                    out[2 * n + 2 * j] = jv[0];
                    out[2 * n + 2 * j + 1] = jv[1];
                }
                _ => raw = true,
            }
        }
        if !raw {
            return;
        }
        let Some((eps, shifted)) = crate::integrate::difference_step(state, v) else {
            for j in (0..m).filter(|&j| self.modes.of(j) == Mode::Raw || surface.is_none()) {
                out[2 * n + 2 * j] = 0.0;
                out[2 * n + 2 * j + 1] = 0.0;
            }
            return;
        };
        let (mut u0, mut u1) = (vec![[0.0; 2]; m], vec![[0.0; 2]; m]);
        p.velocities(t, state, Modes::All(Mode::Raw), None, &mut u0);
        p.velocities(t, &shifted, Modes::All(Mode::Raw), None, &mut u1);
        for j in (0..m).filter(|&j| self.modes.of(j) == Mode::Raw || surface.is_none()) {
            out[2 * n + 2 * j] = (u1[j][0] - u0[j][0]) / eps;
            out[2 * n + 2 * j + 1] = (u1[j][1] - u0[j][1]) / eps;
        }
    }

    /// With held velocities the shepherds' rows of f are the held values and the sheep's
    /// rows depend on positions alone: a new hold rewrites the shepherds' rows, with the bits
    /// an evaluation would write.
    fn refresh_held(&self, _state: &[f64], d: &mut [f64]) -> bool {
        let Some(h) = self.held else {
            return false;
        };
        let n = self.problem.layout().n;
        for (row, u) in d[2 * n..].chunks_exact_mut(2).zip(h) {
            row.copy_from_slice(u);
        }
        true
    }
}
