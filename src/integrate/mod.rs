//! Integrators: advance a state through an [`Rhs`]; they know nothing of files, metrics or
//! the model.
//!
//! Every method implements one small trait, [`Integrator`]: `reset`, `advance` to a target
//! time (watching each accepted step through a callback that may stop it there), `state_at`
//! inside the last step, and the [`StepState`] all methods keep alike, from which the trait
//! reads t, the state, the step start and the counts. [`IntegratorSpec`] names a method with
//! its settings and builds it; [`crate::run::simulate`] runs any `Integrator`, built-in or not.
//!
//! ```
//! use shepherd::integrate::{IntegratorSpec, Rhs};
//! struct Decay;
//! impl Rhs for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn eval(&self, _t: f64, y: &[f64], dy: &mut [f64]) { dy[0] = -y[0]; }
//! }
//! let mut rk4 = IntegratorSpec::Rk4 { dt: 1e-3 }.build(1);
//! rk4.reset(0.0, &[1.0]);
//! rk4.advance(&Decay, 1.0, &mut |_, _| false).unwrap();
//! assert!((rk4.state()[0] - (-1.0f64).exp()).abs() < 1e-12);
//! ```

mod adaptive;
pub mod auto;
mod bdf;
pub mod brownian;
mod dop853;
mod dopri5;
mod euler;
mod euler_maruyama;
mod rk4;
mod rkc;
mod spec;
mod state;

use serde::{Deserialize, Serialize};

pub use adaptive::{Adaptive, OdeSolversMethod};
pub use auto::MethodChoice;
pub use bdf::Bdf;
pub use brownian::{AdditiveNoise, BrownianPath};
pub use dop853::{Dop853, Dop853Method};
pub use dopri5::{Dopri5, Dopri5Method};
pub use euler::Euler;
pub use euler_maruyama::EulerMaruyama;
pub use rk4::Rk4;
pub use rkc::Rkc;
pub use spec::{AdaptiveOptions, IntegratorSpec, Method};
pub use state::StepState;

/// A first-order system ẏ = f(t, y). Implementations must be pure: adaptive methods evaluate
/// stages of steps they later reject.
pub trait Rhs {
    /// Dimension of y.
    fn dim(&self) -> usize;
    /// Write f(t, y) into `dy`.
    fn eval(&self, t: f64, y: &[f64], dy: &mut [f64]);

    /// Write the Jacobian product (∂f/∂y)(t, y)·v into `out`, for implicit methods. The
    /// default is a forward difference; systems with an analytic Jacobian override it.
    fn jac_vec(&self, t: f64, y: &[f64], v: &[f64], out: &mut [f64]) {
        let Some((eps, shifted)) = difference_step(y, v) else {
            out.fill(0.0);
            return;
        };
        let mut f0 = vec![0.0; y.len()];
        self.eval(t, y, &mut f0);
        self.eval(t, &shifted, out);
        for (o, f) in out.iter_mut().zip(&f0) {
            *o = (*o - f) / eps;
        }
    }

    /// `dy` holds f at `y` from before a held input changed (an
    /// [`Integrator::restart`]); make it f at `y` now by rewriting only the components the
    /// input enters, and say whether that was done. The default cannot (false): the caller
    /// evaluates f again. A system overrides it only where the result is the bits an
    /// evaluation would give.
    fn refresh_held(&self, _y: &[f64], _dy: &mut [f64]) -> bool {
        false
    }
}

/// The step of a forward difference along `v` at `y`: ε = √ε_mach·(1 + |y|∞)/|v|∞ and the
/// shifted point y + ε·v, or `None` for v = 0 (the product is then zero). [`Rhs::jac_vec`]'s
/// default and a system's own difference of a part of f take the same step.
pub fn difference_step(y: &[f64], v: &[f64]) -> Option<(f64, Vec<f64>)> {
    let norm_v = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if norm_v == 0.0 {
        return None;
    }
    let norm_y = y.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let eps = f64::EPSILON.sqrt() * (1.0 + norm_y) / norm_v;
    Some((eps, y.iter().zip(v).map(|(a, b)| a + eps * b).collect()))
}

/// Why an integrator could not continue, in the integrator's terms: what a failure means for a
/// model (its likely cause and remedy) is the model's to say ([`crate::problem::explain`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// The adaptive step size fell below what f64 can resolve at time `t`.
    #[error("step size underflow at t = {t}: the solution is not resolvable at this tolerance")]
    StepSizeUnderflow {
        /// Time of the failure.
        t: f64,
    },
    /// The stiffness test of the Dormand–Prince codes fired at time `t`.
    #[error("the stiffness test fired at t = {t}: the system is stiff")]
    Stiffness {
        /// Time of the failure.
        t: f64,
    },
    /// An implicit solver failed (Newton divergence, too many error-test failures, …).
    #[error("the implicit solver failed at t = {t}: {message}")]
    Solver {
        /// Time of the failure.
        t: f64,
        /// The solver's message.
        message: String,
    },
}

/// Called after each accepted step with (t, y); returning `true` stops the integration there.
pub type StepMonitor<'a> = dyn FnMut(f64, &[f64]) -> bool + 'a;

/// What a method did: the counts every method has, and those only some have (`None` where a
/// count does not apply; absent from the JSON of a run summary then, and read back as absent
/// from records written before they were kept).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SolverStats {
    /// RHS evaluations, event location included. The driver counts them (every method the
    /// same way); an integrator's own [`Integrator::stats`] leaves 0.
    pub rhs_evals: u64,
    /// Accepted steps.
    pub steps_accepted: u64,
    /// Rejected steps.
    pub steps_rejected: u64,
    /// Jacobian evaluations (bdf).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jacobian_evals: Option<u64>,
    /// LU factorisations of the iteration matrix (bdf).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lu_factorisations: Option<u64>,
    /// Stages, summed over accepted and rejected steps (rkc).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stages: Option<u64>,
    /// Spectral-radius estimates (rkc).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho_estimates: Option<u64>,
}

/// One integration method. `Send`, so that an episode can move between threads with it (the
/// vector environment steps a share of its episodes on the caller's thread).
pub trait Integrator: Send {
    /// The method's name.
    fn name(&self) -> &'static str;

    /// The method with its settings, e.g. `rk4 dt=1e-4`.
    fn describe(&self) -> String {
        self.name().to_string()
    }

    /// Start (or restart, after an event) from `y0` at time `t0`.
    fn reset(&mut self, t0: f64, y0: &[f64]);

    /// Restart from `y0` at `t0` where the vector field jumped by a term that does not
    /// change its Jacobian (a new zero-order-held control): the method may keep what it has
    /// learnt of the step size and the stiffness. The default is a full [`Integrator::reset`].
    fn restart(&mut self, t0: f64, y0: &[f64]) {
        self.reset(t0, y0);
    }

    /// Advance to exactly `t_target`, calling `monitor` after every accepted step. If the
    /// monitor returns `true`, stop at that step: then `t() < t_target` and the step just taken
    /// runs from [`Integrator::step_start`] to `t()`.
    fn advance(
        &mut self,
        rhs: &dyn Rhs,
        t_target: f64,
        monitor: &mut StepMonitor<'_>,
    ) -> Result<(), IntegrateError>;

    /// The method's solution at `t` inside the last accepted step, written into `out`: the
    /// one-step methods re-take the step from its start to `t`, so a located state is as
    /// accurate as a stepped one; BDF reads its dense output (the interpolant its own error
    /// control covers).
    fn state_at(&mut self, rhs: &dyn Rhs, t: f64, out: &mut [f64]) -> Result<(), IntegrateError>;

    /// A free interpolant of the last accepted step at `t` (no RHS call), for output samples
    /// only: a method that has one returns `true`, and the driver then reads the samples
    /// between steps from it instead of landing a step on every output time. Events are
    /// still located with [`Integrator::state_at`]. Default: none.
    fn interpolate(&self, _t: f64, _out: &mut [f64]) -> bool {
        false
    }

    /// Whether [`Integrator::interpolate`] is there.
    fn interpolates(&self) -> bool {
        false
    }

    /// The step state (t, y, step start, step size, counts).
    fn step_state(&self) -> &StepState;

    /// Counts beyond accepted and rejected steps (Jacobians, factorisations, stages).
    fn stats(&self) -> SolverStats {
        let s = self.step_state();
        SolverStats {
            steps_accepted: s.accepted,
            steps_rejected: s.rejected,
            ..SolverStats::default()
        }
    }

    /// Current time.
    fn t(&self) -> f64 {
        self.step_state().t
    }

    /// Current state.
    fn state(&self) -> &[f64] {
        &self.step_state().y
    }

    /// Start time and state of the last accepted step.
    fn step_start(&self) -> (f64, &[f64]) {
        let s = self.step_state();
        (s.t_prev, &s.y_prev)
    }

    /// Accepted and rejected steps so far.
    fn steps(&self) -> (u64, u64) {
        let s = self.step_state();
        (s.accepted, s.rejected)
    }

    /// Size of the last accepted step.
    fn last_step_size(&self) -> f64 {
        self.step_state().h_last
    }
}

/// The fixed-step methods' loop: steps of `dt` until the target time, the last one shortened
/// (or, within 1e-9·dt, stretched) to land exactly on it.
#[derive(Debug, Clone)]
pub(crate) struct FixedStep {
    pub dt: f64,
    pub state: StepState,
}

impl FixedStep {
    pub fn new(dt: f64, dim: usize) -> Self {
        FixedStep {
            dt,
            state: StepState::new(dim),
        }
    }

    /// Step with `step(t, h, y_in, y_out)` until `t_target`.
    pub fn advance(
        &mut self,
        t_target: f64,
        monitor: &mut StepMonitor<'_>,
        mut step: impl FnMut(f64, f64, &[f64], &mut [f64]),
    ) {
        let s = &mut self.state;
        while s.t < t_target {
            let remaining = t_target - s.t;
            let last = remaining <= self.dt * (1.0 + 1e-9);
            let h = if last { remaining } else { self.dt };
            std::mem::swap(&mut s.y, &mut s.y_prev);
            s.t_prev = s.t;
            step(s.t_prev, h, &s.y_prev, &mut s.y);
            s.t = if last { t_target } else { s.t_prev + h };
            s.h_last = h;
            s.accepted += 1;
            if monitor(s.t, &s.y) {
                return;
            }
        }
    }

    /// Re-take the last step from its start to `t` with `step`.
    pub fn state_at(
        &self,
        t: f64,
        out: &mut [f64],
        mut step: impl FnMut(f64, f64, &[f64], &mut [f64]),
    ) {
        let s = &self.state;
        step(s.t_prev, t - s.t_prev, &s.y_prev, out);
    }
}
