//! Forward Euler, order 1: y_{n+1} = y_n + h·f(t_n, y_n).
//!
//! Stable on the swarm only for h < 2/(m_a·N) (the attraction's eigenvalue is −m_a·N).

use super::spec::describe_fixed;
use super::{FixedStep, IntegrateError, Integrator, Rhs, StepMonitor, StepState};

/// Forward Euler with a fixed step.
#[derive(Debug, Clone)]
pub struct Euler {
    fixed: FixedStep,
    k: Vec<f64>,
}

impl Euler {
    /// Euler with step `dt` for a system of dimension `dim`.
    pub fn new(dt: f64, dim: usize) -> Self {
        Euler {
            fixed: FixedStep::new(dt, dim),
            k: vec![0.0; dim],
        }
    }
}

/// One forward Euler step from `y0` at `t` to `y1` (`k` holds f(t, y0)): Euler–Maruyama's
/// drift step too, its whole step without noise.
pub(super) fn step(rhs: &dyn Rhs, k: &mut [f64], t: f64, h: f64, y0: &[f64], y1: &mut [f64]) {
    rhs.eval(t, y0, k);
    for ((o, &a), &d) in y1.iter_mut().zip(y0).zip(k.iter()) {
        *o = a + h * d;
    }
}

impl Integrator for Euler {
    fn name(&self) -> &'static str {
        "euler"
    }

    fn describe(&self) -> String {
        describe_fixed(self.name(), self.fixed.dt)
    }

    fn reset(&mut self, t0: f64, y0: &[f64]) {
        self.fixed.state.reset(t0, y0);
    }

    fn advance(
        &mut self,
        rhs: &dyn Rhs,
        t_target: f64,
        monitor: &mut StepMonitor<'_>,
    ) -> Result<(), IntegrateError> {
        let k = &mut self.k;
        self.fixed
            .advance(t_target, monitor, |t, h, y0, y1| step(rhs, k, t, h, y0, y1));
        Ok(())
    }

    fn state_at(&mut self, rhs: &dyn Rhs, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        let k = &mut self.k;
        self.fixed
            .state_at(t, out, |t0, h, y0, y1| step(rhs, k, t0, h, y0, y1));
        Ok(())
    }

    fn step_state(&self) -> &StepState {
        &self.fixed.state
    }
}
