//! Dormand–Prince 5(4) (Dormand & Prince, 1980): order 5 with an embedded order-4 error
//! estimate, from `ode_solvers`. PI step control with Hairer's constants: safety 0.9,
//! β = 0.04, step ratio in [0.2, 10].

use super::adaptive::{ode_solvers_method, Adaptive};

/// Marker for the Dopri5 code.
pub struct Dopri5Method;

/// Dormand–Prince 5(4) behind the [`super::Integrator`] trait.
pub type Dopri5 = Adaptive<Dopri5Method>;

ode_solvers_method!(
    Dopri5Method,
    "dopri5",
    ode_solvers::Dopri5,
    0.9,
    0.04,
    0.2,
    10.0
);
