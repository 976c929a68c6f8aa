//! The problem: model + controller + shepherd dynamics + initial state + time span.
//!
//! A [`Problem`] is immutable and cheap to clone; [`crate::run::simulate`] solves it with any
//! integrator. It also owns the right-hand side ([`ShepherdingRhs`]) and the O(N)
//! diagnostics the driver needs at output times and events (V, e_y, sliding margin). Limits
//! from outside the problem (steps, wall time, interrupts) are [`crate::run::Limits`].

use std::cell::OnceCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use serde::Serialize;

use crate::control::{lyapunov_v, norm, ControlInput, Controller, SwarmView};
use crate::integrate::Rhs;
use crate::model::{Layout, ModelParams, Swarm, Vec2};

/// How the shepherd's ẏ = u_y is integrated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "dynamics")]
pub enum ShepherdDynamics {
    /// ẏ = u_y as written, integrated as ODE state.
    Raw,
    /// The Filippov solution of a sliding-mode law: integrate `Raw` until the sliding surface
    /// e_y = 0 is reached (|e_y| ≤ `tol`, or e_y reverses within a step), then keep
    /// y = K1·x_T by the equivalent control ẏ = K1·ẋ_T while the sliding margin stays ≥ 0.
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

/// Which vector field is in force right now.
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

/// A shepherding problem, ready to solve.
#[derive(Debug, Clone)]
pub struct Problem {
    /// Experiment name (file stem or preset name), carried into the summary and recordings;
    /// the integration never reads it.
    pub name: String,
    /// The sheep model.
    pub swarm: Swarm,
    /// The shepherd's control law.
    pub controller: Arc<dyn Controller>,
    /// How ẏ is integrated.
    pub dynamics: ShepherdDynamics,
    /// Index of the target sheep T.
    pub target: usize,
    /// Initial state in [`Layout`] order.
    pub initial: Vec<f64>,
    /// Seed of the random placement that made `initial`, if any (for the summary).
    pub seed: Option<u64>,
    /// End of the time span.
    pub t_max: f64,
    /// Stop when |x_T| falls below this radius.
    pub stop_radius: f64,
    /// Spacing of output samples in simulated time.
    pub output_interval: f64,
    /// A collision is a pairwise distance below this.
    pub collision_distance: f64,
    /// Sampled-data control: u is computed at t_k = k·T and held until t_{k+1} (zero-order
    /// hold); `None`: the law acts continuously, at every RHS call.
    pub sample_period: Option<f64>,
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

    /// What the controller sees at `state`, in O(N) (only the target's forces are needed).
    pub fn control_input<'s>(&self, state: &'s [f64]) -> ControlInput<'s> {
        let l = self.layout();
        let (xs, ys) = (l.xs(state), l.ys(state));
        let x_t = l.sheep(state, self.target);
        let y = l.shepherd(state);
        let w_t = self.swarm.interaction_on(xs, ys, self.target);
        let f_yt = self.swarm.shepherd_force(x_t, y);
        ControlInput {
            x_t,
            y,
            w_t,
            xdot_t: [w_t[0] + f_yt[0], w_t[1] + f_yt[1]],
            swarm: SwarmView {
                xs,
                ys,
                target: self.target,
            },
        }
    }

    /// The error e = φ(x_T) − y from the controller's sliding surface, if it declares one
    /// (for the paper's law, e_y = K1·x_T − y).
    pub fn surface_error(&self, state: &[f64]) -> Option<Vec2> {
        let l = self.layout();
        self.controller
            .surface()
            .map(|s| s.error(l.sheep(state, self.target), l.shepherd(state)))
    }

    /// e_y = K1·x_T − y (eq. `ey`): the paper's tracking error, reported for every law.
    pub fn tracking_error(&self, state: &[f64]) -> Vec2 {
        let l = self.layout();
        let (x_t, y) = (l.sheep(state, self.target), l.shepherd(state));
        let k1 = self.params().k1;
        [k1 * x_t[0] - y[0], k1 * x_t[1] - y[1]]
    }

    /// V = ½|x_T|² + |e_y| (eq. `V>0`).
    pub fn lyapunov_v(&self, state: &[f64]) -> f64 {
        let l = self.layout();
        lyapunov_v(
            self.params().k1,
            l.sheep(state, self.target),
            l.shepherd(state),
        )
    }

    /// |x_T|.
    pub fn target_distance(&self, state: &[f64]) -> f64 {
        norm(self.layout().sheep(state, self.target))
    }

    /// The shepherd's velocity under `mode`.
    pub fn shepherd_velocity(&self, state: &[f64], mode: Mode) -> Vec2 {
        self.shepherd_velocity_at(0.0, state, mode, None)
    }

    /// [`Problem::shepherd_velocity`] at time `t`, the law's faults kept in `faults`.
    pub fn shepherd_velocity_at(
        &self,
        t: f64,
        state: &[f64],
        mode: Mode,
        faults: Option<&LawFaults>,
    ) -> Vec2 {
        let c = self.control_input(state);
        match (mode, self.controller.surface()) {
            (Mode::Sliding, Some(s)) => s.equivalent_control(c.x_t, c.xdot_t),
            _ => self.law(t, &c, faults),
        }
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
                let message = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "a panic without a message".into());
                let _ = faults.set(LawFault::Panicked { t, message });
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

    /// The sliding margin |u_y| − |Dφ·ẋ_T| for a sliding-mode controller (for the paper's
    /// law |u_y| − K1·|ẋ_T|), else `None`.
    pub fn sliding_margin(&self, state: &[f64]) -> Option<f64> {
        let c = self.control_input(state);
        let surface = self.controller.surface()?;
        self.controller
            .sliding_gain(&c)
            .map(|g| g - surface.equivalent_speed(c.x_t, c.xdot_t))
    }

    /// Put the shepherd on the controller's sliding surface, y := φ(x_T) (for the paper's law
    /// y := K1·x_T); nothing for a law without one.
    pub fn project_onto_surface(&self, state: &mut [f64]) {
        let l = self.layout();
        let x_t = l.sheep(state, self.target);
        if let Some(s) = self.controller.surface() {
            l.set_shepherd(state, s.point(x_t));
        }
    }

    /// The right-hand side in `mode`.
    pub fn rhs(&self, mode: Mode) -> ShepherdingRhs<'_> {
        self.rhs_held(mode, None)
    }

    /// The right-hand side with the shepherd's velocity held at `u` (sampled-data control),
    /// or in `mode` if `held` is `None`.
    pub fn rhs_held(&self, mode: Mode, held: Option<Vec2>) -> ShepherdingRhs<'_> {
        ShepherdingRhs {
            problem: self,
            mode,
            held,
            faults: None,
        }
    }
}

/// ẋ_i = f_ai + f_bi + f_yi (eq. `dot xi`) and ẏ = u_y (eq. `u_y`) or its equivalent control.
#[derive(Debug, Clone, Copy)]
pub struct ShepherdingRhs<'a> {
    problem: &'a Problem,
    mode: Mode,
    /// A held control (zero-order hold between sample instants).
    held: Option<Vec2>,
    /// Where the law's faults are kept (a run's), if anywhere.
    faults: Option<&'a LawFaults>,
}

impl<'a> ShepherdingRhs<'a> {
    /// The same right-hand side, keeping the law's faults in `faults` ([`Problem::law`]).
    pub fn watching(mut self, faults: &'a LawFaults) -> Self {
        self.faults = Some(faults);
        self
    }
}

impl Rhs for ShepherdingRhs<'_> {
    fn dim(&self) -> usize {
        self.problem.layout().len()
    }

    fn eval(&self, t: f64, state: &[f64], d: &mut [f64]) {
        let p = self.problem;
        let l = p.layout();
        let n = l.n;
        let (xs, ys) = (l.xs(state), l.ys(state));
        let y = l.shepherd(state);
        let (dsheep, dshepherd) = d.split_at_mut(2 * n);
        let (dxs, dys) = dsheep.split_at_mut(n);
        p.swarm.interactions(xs, ys, dxs, dys);
        let w_t = [dxs[p.target], dys[p.target]];
        p.swarm.add_shepherd(xs, ys, y, dxs, dys);
        let xdot_t = [dxs[p.target], dys[p.target]];
        let x_t = [xs[p.target], ys[p.target]];
        let u = match (self.held, self.mode, p.controller.surface()) {
            (Some(u), _, _) => u,
            (None, Mode::Sliding, Some(s)) => s.equivalent_control(x_t, xdot_t),
            _ => p.law(
                t,
                &ControlInput {
                    x_t,
                    y,
                    w_t,
                    xdot_t,
                    swarm: SwarmView {
                        xs,
                        ys,
                        target: p.target,
                    },
                },
                self.faults,
            ),
        };
        dshepherd[0] = u[0];
        dshepherd[1] = u[1];
    }

    /// Sheep rows analytic ([`crate::model::Swarm::jac_vec`]). Shepherd rows: sliding, the
    /// surface's equivalent control of the target's rows (K1 times them for ẏ = K1·ẋ_T); raw, a forward difference of the control law
    /// along v (the law's own derivative is long and is not where the stiffness is).
    fn jac_vec(&self, _t: f64, state: &[f64], v: &[f64], out: &mut [f64]) {
        let p = self.problem;
        let n = p.layout().n;
        p.swarm.jac_vec(state, v, out);
        if self.held.is_some() {
            // ẏ = u is constant over the hold.
            out[2 * n] = 0.0;
            out[2 * n + 1] = 0.0;
            return;
        }
        match (self.mode, p.controller.surface()) {
            (Mode::Sliding, Some(s)) => {
                let l = p.layout();
                let jv = s.equivalent_control(
                    l.sheep(state, p.target),
                    [out[p.target], out[n + p.target]],
                );
                out[2 * n] = jv[0];
                out[2 * n + 1] = jv[1];
            }
            _ => {
                let norm_v = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                if norm_v == 0.0 {
                    out[2 * n] = 0.0;
                    out[2 * n + 1] = 0.0;
                    return;
                }
                let norm_y = state.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let eps = f64::EPSILON.sqrt() * (1.0 + norm_y) / norm_v;
                let shifted: Vec<f64> = state.iter().zip(v).map(|(a, b)| a + eps * b).collect();
                let u0 = p.controller.control(&p.control_input(state));
                let u1 = p.controller.control(&p.control_input(&shifted));
                out[2 * n] = (u1[0] - u0[0]) / eps;
                out[2 * n + 1] = (u1[1] - u0[1]) / eps;
            }
        }
    }
}
