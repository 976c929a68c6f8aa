//! The classic fourth-order Runge–Kutta method (Kutta, 1901), order 4, fixed step.
//!
//! Stable on the swarm for h ≲ 2.785/(m_a·N), the method's reach on the negative real axis.

use super::spec::describe_fixed;
use super::{FixedStep, IntegrateError, Integrator, Rhs, StepMonitor, StepState};

/// Stage buffers, allocated once.
#[derive(Debug, Clone)]
struct Stages {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

/// Classic RK4 with a fixed step.
#[derive(Debug, Clone)]
pub struct Rk4 {
    fixed: FixedStep,
    st: Stages,
}

impl Rk4 {
    /// RK4 with step `dt` for a system of dimension `dim`.
    pub fn new(dt: f64, dim: usize) -> Self {
        let z = vec![0.0; dim];
        Rk4 {
            fixed: FixedStep::new(dt, dim),
            st: Stages {
                k1: z.clone(),
                k2: z.clone(),
                k3: z.clone(),
                k4: z.clone(),
                tmp: z,
            },
        }
    }
}

fn axpy(out: &mut [f64], y: &[f64], a: f64, k: &[f64]) {
    for ((o, &yi), &ki) in out.iter_mut().zip(y).zip(k) {
        *o = yi + a * ki;
    }
}

fn step(rhs: &dyn Rhs, s: &mut Stages, t: f64, h: f64, y0: &[f64], y1: &mut [f64]) {
    rhs.eval(t, y0, &mut s.k1);
    axpy(&mut s.tmp, y0, 0.5 * h, &s.k1);
    rhs.eval(t + 0.5 * h, &s.tmp, &mut s.k2);
    axpy(&mut s.tmp, y0, 0.5 * h, &s.k2);
    rhs.eval(t + 0.5 * h, &s.tmp, &mut s.k3);
    axpy(&mut s.tmp, y0, h, &s.k3);
    rhs.eval(t + h, &s.tmp, &mut s.k4);
    let h6 = h / 6.0;
    for i in 0..y1.len() {
        y1[i] = y0[i] + h6 * (s.k1[i] + 2.0 * (s.k2[i] + s.k3[i]) + s.k4[i]);
    }
}

impl Integrator for Rk4 {
    fn name(&self) -> &'static str {
        "rk4"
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
        let st = &mut self.st;
        self.fixed.advance(t_target, monitor, |t, h, y0, y1| {
            step(rhs, st, t, h, y0, y1)
        });
        Ok(())
    }

    fn state_at(&mut self, rhs: &dyn Rhs, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        let st = &mut self.st;
        self.fixed
            .state_at(t, out, |t0, h, y0, y1| step(rhs, st, t0, h, y0, y1));
        Ok(())
    }

    fn step_state(&self) -> &StepState {
        &self.fixed.state
    }
}
