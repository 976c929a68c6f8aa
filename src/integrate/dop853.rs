//! Dormand–Prince 8(5,3) (Prince & Dormand, 1981; Hairer's DOP853): order 8 with embedded
//! order-5 and order-3 error estimates, from `ode_solvers`. Step control with Hairer's
//! constants: safety 0.9, β = 0, step ratio in [0.333, 6].

use super::adaptive::{ode_solvers_method, Adaptive};

/// Marker for the DOP853 code.
pub struct Dop853Method;

/// Dormand–Prince 8(5,3) behind the [`super::Integrator`] trait.
pub type Dop853 = Adaptive<Dop853Method>;

ode_solvers_method!(
    Dop853Method,
    "dop853",
    ode_solvers::Dop853,
    0.9,
    0.0,
    0.333,
    6.0
);
