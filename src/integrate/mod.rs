//! Integrators: advance a state through an [`Rhs`]; they know nothing of files, metrics or
//! the model.
//!
//! Every method implements one small trait, [`Integrator`]. The driver ([`crate::simulate`])
//! asks it to `advance` to the next output time, and watches each accepted step through a
//! callback that may stop the integration at that step. To locate an event inside the last
//! step, [`Integrator::state_at`] re-takes the step from its start to the requested time with
//! the method itself, so located states are as accurate as stepped ones.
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
mod bdf;
mod dop853;
mod dopri5;
mod euler;
mod rk4;
mod rkc;

use std::fmt;

use serde::Serialize;

pub use adaptive::{Adaptive, AdaptiveOptions, OdeSolversMethod};
pub use bdf::Bdf;
pub use dop853::{Dop853, Dop853Method};
pub use dopri5::{Dopri5, Dopri5Method};
pub use euler::Euler;
pub use rk4::Rk4;
pub use rkc::Rkc;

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
        let norm_v = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if norm_v == 0.0 {
            out.fill(0.0);
            return;
        }
        let norm_y = y.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let eps = f64::EPSILON.sqrt() * (1.0 + norm_y) / norm_v;
        let shifted: Vec<f64> = y.iter().zip(v).map(|(a, b)| a + eps * b).collect();
        let mut f0 = vec![0.0; y.len()];
        self.eval(t, y, &mut f0);
        self.eval(t, &shifted, out);
        for (o, f) in out.iter_mut().zip(&f0) {
            *o = (*o - f) / eps;
        }
    }
}

/// Why an integrator could not continue.
#[derive(Debug, Clone, PartialEq)]
pub enum IntegrateError {
    /// The adaptive step size fell below what f64 can resolve at time `t`.
    StepSizeUnderflow {
        /// Time of the failure.
        t: f64,
    },
    /// The stiffness test of the Dormand–Prince codes fired at time `t`.
    Stiffness {
        /// Time of the failure.
        t: f64,
    },
    /// An implicit solver failed (Newton divergence, too many error-test failures, …).
    Solver {
        /// Time of the failure.
        t: f64,
        /// The solver's message.
        message: String,
    },
}

impl fmt::Display for IntegrateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IntegrateError::StepSizeUnderflow { t } => write!(
                f,
                "step size underflow at t = {t}: the solution is not resolvable at this tolerance \
                 (a chattering sliding-mode law integrated raw does this; try \
                 shepherd.dynamics = \"ideal_sliding\" or a fixed-step method)"
            ),
            IntegrateError::Stiffness { t } => write!(
                f,
                "the stiffness test fired at t = {t}: the swarm's attraction makes the system \
                 stiff (eigenvalue ≈ −m_a·N); set integrator.stiffness_check = false to go on, \
                 or use a fixed-step method with dt below 2/(m_a·N)"
            ),
            IntegrateError::Solver { t, message } => {
                write!(f, "the implicit solver failed at t = {t}: {message}")
            }
        }
    }
}

impl std::error::Error for IntegrateError {}

/// Called after each accepted step with (t, y); returning `true` stops the integration there.
pub type StepMonitor<'a> = dyn FnMut(f64, &[f64]) -> bool + 'a;

/// One integration method.
pub trait Integrator {
    /// The method's name.
    fn name(&self) -> &'static str;

    /// Start (or restart, after an event) from `y0` at time `t0`.
    fn reset(&mut self, t0: f64, y0: &[f64]);

    /// Advance to exactly `t_target`, calling `monitor` after every accepted step. If the
    /// monitor returns `true`, stop at that step: then `t() < t_target` and the step just taken
    /// runs from [`Integrator::step_start`] to `t()`.
    fn advance(
        &mut self,
        rhs: &dyn Rhs,
        t_target: f64,
        monitor: &mut StepMonitor<'_>,
    ) -> Result<(), IntegrateError>;

    /// Current time.
    fn t(&self) -> f64;

    /// Current state.
    fn state(&self) -> &[f64];

    /// Start time and state of the last accepted step.
    fn step_start(&self) -> (f64, &[f64]);

    /// The method's solution at `t` inside the last accepted step, written into `out`.
    fn state_at(&mut self, rhs: &dyn Rhs, t: f64, out: &mut [f64]) -> Result<(), IntegrateError>;

    /// Accepted and rejected steps so far.
    fn steps(&self) -> (u64, u64);

    /// Size of the last accepted step.
    fn last_step_size(&self) -> f64;
}

/// A fully specified method with its settings; `build` makes the integrator.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum IntegratorSpec {
    /// Forward Euler, fixed step `dt`.
    Euler {
        /// Step size.
        dt: f64,
    },
    /// Classic fourth-order Runge–Kutta, fixed step `dt`.
    Rk4 {
        /// Step size.
        dt: f64,
    },
    /// Dormand–Prince 5(4) from `ode_solvers`.
    Dopri5(AdaptiveOptions),
    /// Dormand–Prince 8(5,3) from `ode_solvers`.
    Dop853(AdaptiveOptions),
    /// Variable-order BDF (NDF) from `diffsol`, with the analytic Jacobian; for stiff swarms.
    Bdf(AdaptiveOptions),
    /// Runge–Kutta–Chebyshev, second order, explicit with as many stages as the spectral
    /// radius asks; for stiff swarms.
    Rkc(AdaptiveOptions),
}

impl IntegratorSpec {
    /// Names accepted in configs and on the command line.
    pub const NAMES: [&'static str; 6] = ["euler", "rk4", "dopri5", "dop853", "bdf", "rkc"];

    /// The method's name.
    pub fn name(&self) -> &'static str {
        match self {
            IntegratorSpec::Euler { .. } => "euler",
            IntegratorSpec::Rk4 { .. } => "rk4",
            IntegratorSpec::Dopri5(_) => "dopri5",
            IntegratorSpec::Dop853(_) => "dop853",
            IntegratorSpec::Bdf(_) => "bdf",
            IntegratorSpec::Rkc(_) => "rkc",
        }
    }

    /// Whether the method chooses its own steps.
    pub fn is_adaptive(&self) -> bool {
        matches!(
            self,
            IntegratorSpec::Dopri5(_)
                | IntegratorSpec::Dop853(_)
                | IntegratorSpec::Bdf(_)
                | IntegratorSpec::Rkc(_)
        )
    }

    /// A short human description, e.g. `rk4 dt=1e-4` or `dopri5 rtol=1e-6 atol=1e-9`.
    pub fn describe(&self) -> String {
        match self {
            IntegratorSpec::Euler { dt } | IntegratorSpec::Rk4 { dt } => {
                format!("{} dt={dt:e}", self.name())
            }
            IntegratorSpec::Dopri5(o)
            | IntegratorSpec::Dop853(o)
            | IntegratorSpec::Bdf(o)
            | IntegratorSpec::Rkc(o) => {
                format!("{} rtol={:e} atol={:e}", self.name(), o.rtol, o.atol)
            }
        }
    }

    /// Make the integrator for a system of dimension `dim`.
    pub fn build(&self, dim: usize) -> Box<dyn Integrator> {
        match self {
            IntegratorSpec::Euler { dt } => Box::new(Euler::new(*dt, dim)),
            IntegratorSpec::Rk4 { dt } => Box::new(Rk4::new(*dt, dim)),
            IntegratorSpec::Dopri5(o) => Box::new(Dopri5::new(o.clone(), dim)),
            IntegratorSpec::Dop853(o) => Box::new(Dop853::new(o.clone(), dim)),
            IntegratorSpec::Bdf(o) => Box::new(Bdf::new(o.clone(), dim)),
            IntegratorSpec::Rkc(o) => Box::new(Rkc::new(o.clone(), dim)),
        }
    }
}

/// Shared state of the fixed-step methods: current and step-start (t, y), step counter, and
/// the rule that shortens the last step onto the target time.
#[derive(Debug, Clone)]
pub(crate) struct FixedStepCore {
    pub dt: f64,
    pub t: f64,
    pub y: Vec<f64>,
    pub t_prev: f64,
    pub y_prev: Vec<f64>,
    pub h_last: f64,
    pub accepted: u64,
}

impl FixedStepCore {
    pub fn new(dt: f64, dim: usize) -> Self {
        FixedStepCore {
            dt,
            t: 0.0,
            y: vec![0.0; dim],
            t_prev: 0.0,
            y_prev: vec![0.0; dim],
            h_last: 0.0,
            accepted: 0,
        }
    }

    pub fn reset(&mut self, t0: f64, y0: &[f64]) {
        self.t = t0;
        self.t_prev = t0;
        self.y.copy_from_slice(y0);
        self.y_prev.copy_from_slice(y0);
    }

    /// Step with `step(t, h, y_in, y_out)` until `t_target`, the last step shortened (or, within
    /// 1e-9·dt, stretched) to land exactly on it.
    pub fn advance(
        &mut self,
        t_target: f64,
        monitor: &mut StepMonitor<'_>,
        mut step: impl FnMut(f64, f64, &[f64], &mut [f64]),
    ) {
        while self.t < t_target {
            let remaining = t_target - self.t;
            let last = remaining <= self.dt * (1.0 + 1e-9);
            let h = if last { remaining } else { self.dt };
            std::mem::swap(&mut self.y, &mut self.y_prev);
            self.t_prev = self.t;
            step(self.t_prev, h, &self.y_prev, &mut self.y);
            self.t = if last { t_target } else { self.t_prev + h };
            self.h_last = h;
            self.accepted += 1;
            if monitor(self.t, &self.y) {
                return;
            }
        }
    }
}
