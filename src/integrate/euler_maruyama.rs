//! Euler–Maruyama for additive noise, dy = f(t, y) dt + diag(σ) dW:
//! y_{n+1} = y_n + h·f(t_n, y_n) + σ ⊙ (W(t_n + h) − W(t_n)).
//!
//! The increments come from one [`BrownianPath`] (a function of its seed and the time alone),
//! so runs at dt and dt/2 — and a step re-taken to a located event, which uses W(t) − W(t_n)
//! of the same path — sample one and the same Brownian motion, and strong errors can be
//! measured against a finer run. With additive noise the method's strong order is 1 (the
//! Milstein correction vanishes), its weak order 1. Its stability limit is forward Euler's
//! (h < 2/(m_a·N) on the swarm). Without noise it is forward Euler, to the bit: the noise
//! term is not added at all (not added as zero).

use super::brownian::{AdditiveNoise, BrownianPath};
use super::spec::describe_fixed;
use super::{FixedStep, IntegrateError, Integrator, Rhs, StepMonitor, StepState};

/// Euler–Maruyama with a fixed step on one Brownian path (module doc).
#[derive(Debug, Clone)]
pub struct EulerMaruyama {
    fixed: FixedStep,
    noise: Option<AdditiveNoise>,
    k: Vec<f64>,
    dw: Vec<f64>,
    scratch: Vec<f64>,
}

impl EulerMaruyama {
    /// The method with step `dt` for a system of dimension `dim`, driven by `noise` (σ per
    /// component, 0 where a component has none, and the path; as many dimensions as the
    /// system), or by none.
    pub fn new(dt: f64, dim: usize, noise: Option<AdditiveNoise>) -> Self {
        if let Some(n) = &noise {
            assert!(
                n.sigma.len() == dim && n.path.dim() == dim,
                "one σ and one Brownian component per state component"
            );
        }
        let room = if noise.is_some() { dim } else { 0 };
        EulerMaruyama {
            fixed: FixedStep::new(dt, dim),
            noise,
            k: vec![0.0; dim],
            dw: vec![0.0; room],
            scratch: vec![0.0; room],
        }
    }

    /// The step loop and what one step needs, borrowed apart.
    fn parts<'a>(&'a mut self, rhs: &'a dyn Rhs) -> (&'a mut FixedStep, Stepper<'a>) {
        (
            &mut self.fixed,
            Stepper {
                rhs,
                noise: self.noise.as_mut().map(|n| (&n.sigma[..], &mut n.path)),
                k: &mut self.k,
                dw: &mut self.dw,
                scratch: &mut self.scratch,
            },
        )
    }
}

/// Bundles what one step needs, so `advance` and `state_at` take it the same way.
struct Stepper<'a> {
    rhs: &'a dyn Rhs,
    noise: Option<(&'a [f64], &'a mut BrownianPath)>,
    k: &'a mut [f64],
    dw: &'a mut [f64],
    scratch: &'a mut [f64],
}

impl Stepper<'_> {
    fn step(&mut self, t: f64, h: f64, y0: &[f64], y1: &mut [f64]) {
        let Some((sigma, path)) = self.noise.as_mut() else {
            super::euler::step(self.rhs, self.k, t, h, y0, y1);
            return;
        };
        self.rhs.eval(t, y0, self.k);
        path.increment_into(t, t + h, self.dw, self.scratch);
        for (((o, &a), &d), (&s, &w)) in y1
            .iter_mut()
            .zip(y0)
            .zip(self.k.iter())
            .zip(sigma.iter().zip(self.dw.iter()))
        {
            *o = a + h * d + s * w;
        }
    }
}

impl Integrator for EulerMaruyama {
    fn name(&self) -> &'static str {
        "euler_maruyama"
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
        let (fixed, mut s) = self.parts(rhs);
        fixed.advance(t_target, monitor, |t, h, y0, y1| s.step(t, h, y0, y1));
        Ok(())
    }

    fn state_at(&mut self, rhs: &dyn Rhs, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        let (fixed, mut s) = self.parts(rhs);
        fixed.state_at(t, out, |t0, h, y0, y1| s.step(t0, h, y0, y1));
        Ok(())
    }

    fn step_state(&self) -> &StepState {
        &self.fixed.state
    }
}
