//! Forward Euler, order 1: y_{n+1} = y_n + h·f(t_n, y_n).
//!
//! Stable on the swarm only for h < 2/(m_a·N) (the attraction's eigenvalue is −m_a·N).

use super::{FixedStepCore, IntegrateError, Integrator, Rhs, StepMonitor};

/// Forward Euler with a fixed step.
#[derive(Debug, Clone)]
pub struct Euler {
    core: FixedStepCore,
    k: Vec<f64>,
}

impl Euler {
    /// Euler with step `dt` for a system of dimension `dim`.
    pub fn new(dt: f64, dim: usize) -> Self {
        Euler {
            core: FixedStepCore::new(dt, dim),
            k: vec![0.0; dim],
        }
    }
}

fn step(rhs: &dyn Rhs, k: &mut [f64], t: f64, h: f64, y0: &[f64], y1: &mut [f64]) {
    rhs.eval(t, y0, k);
    for ((o, &a), &d) in y1.iter_mut().zip(y0).zip(k.iter()) {
        *o = a + h * d;
    }
}

impl Integrator for Euler {
    fn name(&self) -> &'static str {
        "euler"
    }

    fn reset(&mut self, t0: f64, y0: &[f64]) {
        self.core.reset(t0, y0);
    }

    fn advance(
        &mut self,
        rhs: &dyn Rhs,
        t_target: f64,
        monitor: &mut StepMonitor<'_>,
    ) -> Result<(), IntegrateError> {
        let k = &mut self.k;
        self.core
            .advance(t_target, monitor, |t, h, y0, y1| step(rhs, k, t, h, y0, y1));
        Ok(())
    }

    fn t(&self) -> f64 {
        self.core.t
    }

    fn state(&self) -> &[f64] {
        &self.core.y
    }

    fn step_start(&self) -> (f64, &[f64]) {
        (self.core.t_prev, &self.core.y_prev)
    }

    fn state_at(&mut self, rhs: &dyn Rhs, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        let t0 = self.core.t_prev;
        step(rhs, &mut self.k, t0, t - t0, &self.core.y_prev, out);
        Ok(())
    }

    fn steps(&self) -> (u64, u64) {
        (self.core.accepted, 0)
    }

    fn last_step_size(&self) -> f64 {
        self.core.h_last
    }
}
