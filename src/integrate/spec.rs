//! What a method is and how it is set: [`Method`] (a name, shared by experiment files and the
//! command line) and [`IntegratorSpec`] (a method with its settings; serde both ways), which
//! builds the integrator.

use serde::{Deserialize, Serialize};

use super::{AdditiveNoise, Bdf, Dop853, Dopri5, Euler, EulerMaruyama, Integrator, Rk4, Rkc};
use crate::names::named_enum;

named_enum! {
    /// An integration method.
    pub enum Method("method") {
        /// Forward Euler, fixed step.
        Euler = "euler",
        /// Classic fourth-order Runge–Kutta, fixed step.
        Rk4 = "rk4",
        /// Dormand–Prince 5(4), adaptive (`ode_solvers`).
        Dopri5 = "dopri5",
        /// Dormand–Prince 8(5,3), adaptive (`ode_solvers`).
        Dop853 = "dop853",
        /// Variable-order BDF with the analytic Jacobian, adaptive (`diffsol`).
        Bdf = "bdf",
        /// Second-order Runge–Kutta–Chebyshev, adaptive, explicit.
        Rkc = "rkc",
        /// Euler–Maruyama, fixed step: the SDE method for additive noise (`model.noise`).
        EulerMaruyama = "euler_maruyama",
    }
}

impl Method {
    // Each rule below matches every method by name (no `_` arm): a new method does not compile
    // until it says how each applies to it.

    /// Whether the method takes a fixed step `dt` (else it chooses its steps to tolerances).
    pub fn is_fixed_step(&self) -> bool {
        match self {
            Method::Euler | Method::Rk4 | Method::EulerMaruyama => true,
            Method::Dopri5 | Method::Dop853 | Method::Bdf | Method::Rkc => false,
        }
    }

    /// Whether the method integrates a stochastic differential equation (it reads a
    /// Brownian path; an ODE method cannot take noise). Without noise an SDE method is its
    /// deterministic counterpart (Euler–Maruyama is forward Euler, to the bit).
    pub fn is_stochastic(&self) -> bool {
        match self {
            Method::EulerMaruyama => true,
            Method::Euler
            | Method::Rk4
            | Method::Dopri5
            | Method::Dop853
            | Method::Bdf
            | Method::Rkc => false,
        }
    }

    /// The SDE methods' names, comma-separated (what a refusal of noise offers instead).
    pub fn stochastic_names() -> String {
        Method::ALL
            .iter()
            .filter(|m| m.is_stochastic())
            .map(|m| m.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Whether `integrator.h_max` bounds the method's steps.
    pub fn takes_h_max(&self) -> bool {
        match self {
            Method::Dopri5 | Method::Dop853 | Method::Rkc => true,
            Method::Euler | Method::Rk4 | Method::Bdf | Method::EulerMaruyama => false,
        }
    }

    /// Whether the method has `integrator.stiffness_check` (ode_solvers' stiffness test).
    pub fn has_stiffness_check(&self) -> bool {
        match self {
            Method::Dopri5 | Method::Dop853 => true,
            Method::Euler | Method::Rk4 | Method::Bdf | Method::Rkc | Method::EulerMaruyama => {
                false
            }
        }
    }

    /// How far the method's stability region reaches along the negative real axis (β: steps
    /// are stable for h·|λ| ≤ β), for an explicit method of bounded reach; `None` for bdf
    /// (implicit) and rkc (its stages grow with the stiffness).
    pub fn real_stability(&self) -> Option<f64> {
        match self {
            // Euler–Maruyama's drift step is forward Euler's (mean-square stability of additive
            // noise is the drift's).
            Method::Euler | Method::EulerMaruyama => Some(2.0),
            Method::Rk4 => Some(2.785),
            Method::Dopri5 => Some(3.3),
            Method::Dop853 => Some(6.0),
            Method::Bdf | Method::Rkc => None,
        }
    }

    /// The method at one setting: the step `dt` of a fixed-step method, or the tolerance of an
    /// adaptive one (rtol = setting, atol = setting·`atol_factor`).
    pub fn at(&self, setting: f64, atol_factor: f64) -> IntegratorSpec {
        let o = AdaptiveOptions {
            rtol: setting,
            // Twelve digits: 1e-11·1e-2 is 1e-13, not 9.999999999999999e-14 in every table.
            atol: format!("{:.11e}", setting * atol_factor)
                .parse()
                .unwrap_or(setting * atol_factor),
            ..AdaptiveOptions::default()
        };
        match self {
            Method::Euler => IntegratorSpec::Euler { dt: setting },
            Method::Rk4 => IntegratorSpec::Rk4 { dt: setting },
            Method::EulerMaruyama => IntegratorSpec::EulerMaruyama { dt: setting },
            Method::Dopri5 | Method::Dop853 | Method::Bdf | Method::Rkc => {
                self.adaptive(o).expect("an adaptive method")
            }
        }
    }

    /// The adaptive method with options `o`; `None` for a fixed-step one. Every method is
    /// named here, so a new one must be placed (no catch-all).
    pub fn adaptive(&self, o: AdaptiveOptions) -> Option<IntegratorSpec> {
        match self {
            Method::Euler | Method::Rk4 | Method::EulerMaruyama => None,
            Method::Dopri5 => Some(IntegratorSpec::Dopri5(o)),
            Method::Dop853 => Some(IntegratorSpec::Dop853(o)),
            Method::Bdf => Some(IntegratorSpec::Bdf(o)),
            Method::Rkc => Some(IntegratorSpec::Rkc(o)),
        }
    }
}

/// Settings shared by the adaptive methods.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptiveOptions {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step allowed; 0 means only the output interval bounds it.
    pub h_max: f64,
    /// Keep `ode_solvers`' stiffness test, which aborts with an error when it fires.
    pub stiffness_check: bool,
}

impl Default for AdaptiveOptions {
    fn default() -> Self {
        AdaptiveOptions {
            rtol: 1e-6,
            atol: 1e-9,
            h_max: 0.0,
            stiffness_check: false,
        }
    }
}

/// A fully specified method with its settings; [`IntegratorSpec::build`] makes the integrator.
/// Serialised with the method as a tag: `{ method = "rk4", dt = 1e-4 }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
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
    /// Euler–Maruyama, fixed step `dt`, for additive noise on one Brownian path.
    EulerMaruyama {
        /// Step size.
        dt: f64,
    },
}

impl IntegratorSpec {
    /// The method.
    pub fn method(&self) -> Method {
        match self {
            IntegratorSpec::Euler { .. } => Method::Euler,
            IntegratorSpec::Rk4 { .. } => Method::Rk4,
            IntegratorSpec::Dopri5(_) => Method::Dopri5,
            IntegratorSpec::Dop853(_) => Method::Dop853,
            IntegratorSpec::Bdf(_) => Method::Bdf,
            IntegratorSpec::Rkc(_) => Method::Rkc,
            IntegratorSpec::EulerMaruyama { .. } => Method::EulerMaruyama,
        }
    }

    /// The method's name.
    pub fn name(&self) -> &'static str {
        self.method().as_str()
    }

    /// Whether the method chooses its own steps.
    pub fn is_adaptive(&self) -> bool {
        !self.method().is_fixed_step()
    }

    /// The adaptive options, if adaptive.
    pub fn adaptive(&self) -> Option<&AdaptiveOptions> {
        match self {
            IntegratorSpec::Euler { .. }
            | IntegratorSpec::Rk4 { .. }
            | IntegratorSpec::EulerMaruyama { .. } => None,
            IntegratorSpec::Dopri5(o)
            | IntegratorSpec::Dop853(o)
            | IntegratorSpec::Bdf(o)
            | IntegratorSpec::Rkc(o) => Some(o),
        }
    }

    /// The setting a study varies: dt for fixed-step methods, rtol for adaptive ones.
    pub fn setting(&self) -> f64 {
        match self {
            IntegratorSpec::Euler { dt }
            | IntegratorSpec::Rk4 { dt }
            | IntegratorSpec::EulerMaruyama { dt } => *dt,
            IntegratorSpec::Dopri5(o)
            | IntegratorSpec::Dop853(o)
            | IntegratorSpec::Bdf(o)
            | IntegratorSpec::Rkc(o) => o.rtol,
        }
    }

    /// A short human description, e.g. `rk4 dt=1e-4` or `dopri5 rtol=1e-6 atol=1e-9`.
    pub fn describe(&self) -> String {
        match self.adaptive() {
            None => describe_fixed(self.name(), self.setting()),
            Some(o) => describe_adaptive(self.name(), o),
        }
    }

    /// Make the integrator for a system of dimension `dim` without noise (an SDE method is
    /// then its deterministic counterpart).
    pub fn build(&self, dim: usize) -> Box<dyn Integrator> {
        self.build_with(dim, None)
            .expect("an integrator without noise is built for any method")
    }

    /// Make the integrator for a system of dimension `dim` driven by `noise` (additive, on
    /// one Brownian path), if any; `None` for an ODE method given noise (it cannot take it).
    pub fn build_with(
        &self,
        dim: usize,
        noise: Option<AdditiveNoise>,
    ) -> Option<Box<dyn Integrator>> {
        if let Some(n) = &noise {
            if !self.method().is_stochastic() || n.sigma.len() != dim || n.path.dim() != dim {
                return None;
            }
        }
        Some(match self {
            IntegratorSpec::EulerMaruyama { dt } => Box::new(EulerMaruyama::new(*dt, dim, noise)),
            IntegratorSpec::Euler { dt } => Box::new(Euler::new(*dt, dim)),
            IntegratorSpec::Rk4 { dt } => Box::new(Rk4::new(*dt, dim)),
            IntegratorSpec::Dopri5(o) => Box::new(Dopri5::new(o.clone(), dim)),
            IntegratorSpec::Dop853(o) => Box::new(Dop853::new(o.clone(), dim)),
            IntegratorSpec::Bdf(o) => Box::new(Bdf::new(o.clone(), dim)),
            IntegratorSpec::Rkc(o) => Box::new(Rkc::new(o.clone(), dim)),
        })
    }
}

/// `name dt=…`, the description of a fixed-step method.
pub(crate) fn describe_fixed(name: &str, dt: f64) -> String {
    format!("{name} dt={dt:e}")
}

/// `name rtol=… atol=…`, the description of an adaptive method.
pub(crate) fn describe_adaptive(name: &str, o: &AdaptiveOptions) -> String {
    format!("{name} rtol={:e} atol={:e}", o.rtol, o.atol)
}
