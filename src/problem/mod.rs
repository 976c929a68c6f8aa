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

use std::sync::Arc;

use serde::Serialize;

use crate::control::{
    assigned, lyapunov_v, norm, ControlInput, Controller, SwarmView, Target, TeamInput,
};
use crate::error::ConfigError;
use crate::integrate::{AdditiveNoise, BrownianPath, IntegrateError, Integrator, IntegratorSpec};
use crate::model::{Layout, ModelParams, Noise, Swarm, Vec2};

mod law;
mod rhs;
mod settle;

pub(crate) use law::velocity_text;
pub use law::{LawFault, LawFaults};
pub use rhs::ShepherdingRhs;
pub use settle::settle;

/// An integrator's failure on the swarm, told with its likely cause here and the remedy: the
/// integrators report what happened in their own terms ([`IntegrateError`]); the shepherding
/// model knows why (a raw sliding-mode law chatters; the attraction's eigenvalue is −m_a·N).
pub fn explain(e: &IntegrateError) -> String {
    match e {
        IntegrateError::StepSizeUnderflow { .. } => format!(
            "{e} (a chattering sliding-mode law integrated raw does this; try \
             shepherd.dynamics = \"ideal_sliding\" or a fixed-step method)"
        ),
        IntegrateError::Stiffness { t } => format!(
            "the stiffness test fired at t = {t}: the swarm's attraction makes the system \
             stiff (eigenvalue ≈ −m_a·N); set integrator.stiffness_check = false to go on, \
             or use a fixed-step method with dt below 2/(m_a·N)"
        ),
        IntegrateError::Solver { .. } => e.to_string(),
    }
}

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
    /// The model's additive noise, if any ([`crate::model::noise`]); `None`: the paper's
    /// deterministic model.
    pub noise: Option<Noise>,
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

    /// `spec`'s integrator for this problem, driven by the model's noise if it has any; an
    /// ODE method cannot take noise and is refused (one line naming the key).
    pub fn integrator(&self, spec: &IntegratorSpec) -> Result<Box<dyn Integrator>, ConfigError> {
        let dim = self.layout().len();
        spec.build_with(dim, self.additive_noise()).ok_or_else(|| {
            ConfigError::at(
                "integrator.method",
                format!(
                    "integrator.method = \"{}\" integrates ODEs only and this model has noise (model.noise): use an SDE method ({})",
                    spec.name(),
                    crate::integrate::Method::stochastic_names()
                ),
            )
        })
    }

    /// The noise an SDE method integrates, σ per state component and the Brownian path over
    /// [0, t_max] at the noise's resolution; `None` for the deterministic model.
    pub fn additive_noise(&self) -> Option<AdditiveNoise> {
        let noise = self.noise?;
        let layout = self.layout();
        let path = BrownianPath::new(noise.seed, layout.len(), 0.0, self.t_max, noise.resolution)
            .expect("t_max > resolution > 0 and a state, as the experiment checked");
        Some(AdditiveNoise {
            sigma: noise.per_component(layout),
            path,
        })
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
        let s = self.controller.surface_of(j)?;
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
            out[0] = match (modes.of(0), self.controller.surface_of(0)) {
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
        for (j, u) in out.iter_mut().enumerate() {
            if let (Mode::Sliding, Some(s)) = (modes.of(j), self.controller.surface_of(j)) {
                let c = team.input(j);
                *u = s.equivalent_control(c.x_t, c.xdot_t);
            }
        }
    }

    /// The sliding margin |u_y| − |Dφ·ẋ_T| of shepherd `j` for a sliding-mode controller (for
    /// the paper's law |u_y| − K1·|ẋ_T|), else `None`.
    pub fn sliding_margin(&self, state: &[f64], j: usize) -> Option<f64> {
        let surface = self.controller.surface_of(j)?;
        let c = self.input_of(state, j);
        self.controller
            .sliding_gain(&c)
            .map(|g| g - surface.equivalent_speed(c.x_t, c.xdot_t))
    }

    /// Put shepherd `j` on its sliding surface, y := φ(x_T) (for the paper's law y := K1·x_T);
    /// nothing for a law without one.
    pub fn project_onto_surface(&self, state: &mut [f64], j: usize) {
        let Some(s) = self.controller.surface_of(j) else {
            return;
        };
        let k = assigned(j, self.targets.len());
        let g = self.targets[k].goal;
        let p = s.point(self.relative_to_goal(state, k));
        self.layout()
            .set_shepherd_at(state, j, [p[0] + g[0], p[1] + g[1]]);
    }
}
