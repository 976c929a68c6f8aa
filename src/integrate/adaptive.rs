//! The bridge from this crate's [`Integrator`] to the Dormand–Prince codes of `ode_solvers`.
//!
//! `ode_solvers` integrates a whole interval per call and reports accepted steps through
//! `solout`, which may stop it on a step boundary. The adapter calls it once per output
//! interval (so every output lands on an exact solver endpoint, with no interpolation error)
//! and turns `solout` into the step monitor. It carries the step size over from one call to the
//! next, disables the crate's stiffness abort unless asked (this system is stiff by nature,
//! see docs/guide/numerics.md), and uses sparse output so nothing is stored but the interval's steps.

use nalgebra::DVector;
use ode_solvers::dop_shared::{IntegrationError, Stats, System};

use super::spec::describe_adaptive;
use super::{AdaptiveOptions, IntegrateError, Integrator, Rhs, StepMonitor, StepState};

/// The parts of a Dormand–Prince code of `ode_solvers` the adapter needs.
pub trait OdeSolversMethod: Send {
    /// Method name.
    const NAME: &'static str;

    /// Integrate `f` from `(t0, y0)` to `t1` with sparse output; `h0 = 0` lets the code choose.
    fn integrate<F: System<f64, DVector<f64>>>(
        f: F,
        t0: f64,
        t1: f64,
        y0: DVector<f64>,
        o: &AdaptiveOptions,
        h0: f64,
        n_max: u32,
    ) -> Result<Stats, IntegrationError>;
}

/// Step attempts per `ode_solvers` call. Its sparse output keeps every accepted step of a
/// call in memory, so a chattering interval of millions of steps would hold gigabytes; the
/// adapter continues in chunks instead (one extra RHS evaluation per chunk).
const CHUNK: u32 = 2_000;

/// Check for stiffness at every step when asked (the adapter's calls are short, so the
/// crate's default of every 1000th step would never test); never otherwise.
pub(crate) fn n_stiff(o: &AdaptiveOptions) -> u32 {
    if o.stiffness_check {
        1
    } else {
        u32::MAX
    }
}

/// What the `solout` hook sees of the run: it moves the step state along with each accepted
/// step and asks the monitor whether to stop.
struct Bridge<'a, 'm> {
    rhs: &'a dyn Rhs,
    monitor: Option<&'a mut StepMonitor<'m>>,
    state: &'a mut StepState,
    h_full: f64,
    stopped: bool,
    accepted: u64,
}

impl System<f64, DVector<f64>> for &mut Bridge<'_, '_> {
    fn system(&self, t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        self.rhs.eval(t, y.as_slice(), dy.as_mut_slice());
    }

    fn solout(&mut self, t: f64, y: &DVector<f64>, _dy: &DVector<f64>) -> bool {
        let s = &mut *self.state;
        std::mem::swap(&mut s.y, &mut s.y_prev);
        s.t_prev = s.t;
        s.y.copy_from_slice(y.as_slice());
        s.t = t;
        self.h_full = self.h_full.max(s.h_last);
        s.h_last = t - s.t_prev;
        self.accepted += 1;
        let stop = self.monitor.as_mut().is_some_and(|m| m(t, y.as_slice()));
        self.stopped = stop;
        stop
    }
}

/// An `ode_solvers` method behind the [`Integrator`] trait.
pub struct Adaptive<M: OdeSolversMethod> {
    opts: AdaptiveOptions,
    state: StepState,
    /// The step state of a re-taken step (`state_at`), kept to avoid allocating.
    probe: StepState,
    h_next: f64,
    _method: std::marker::PhantomData<M>,
}

impl<M: OdeSolversMethod> Adaptive<M> {
    /// The method with options `opts` for a system of dimension `dim`.
    pub fn new(opts: AdaptiveOptions, dim: usize) -> Self {
        Adaptive {
            opts,
            state: StepState::new(dim),
            probe: StepState::new(dim),
            h_next: 0.0,
            _method: std::marker::PhantomData,
        }
    }
}

fn convert(e: IntegrationError, t: f64) -> IntegrateError {
    match e {
        IntegrationError::StiffnessDetected { x } => IntegrateError::Stiffness { t: x },
        IntegrationError::StepSizeUnderflow { x } => IntegrateError::StepSizeUnderflow { t: x },
        // Only the adapter's chunking sets a step limit, and it handles that error itself.
        IntegrationError::MaxNumStepReached { x, .. } => IntegrateError::StepSizeUnderflow {
            t: if x.is_finite() { x } else { t },
        },
    }
}

/// Gaps shorter than this (relative to t) are closed without a solver call, which would
/// otherwise report a step-size underflow.
fn negligible(gap: f64, t: f64) -> bool {
    gap <= 1e-13 * t.abs().max(1.0)
}

impl<M: OdeSolversMethod> Integrator for Adaptive<M> {
    fn name(&self) -> &'static str {
        M::NAME
    }

    fn describe(&self) -> String {
        describe_adaptive(M::NAME, &self.opts)
    }

    fn reset(&mut self, t0: f64, y0: &[f64]) {
        self.state.reset(t0, y0);
        // After an event the dynamics change (e.g. sliding entry): let the code pick h again.
        self.h_next = 0.0;
    }

    fn restart(&mut self, t0: f64, y0: &[f64]) {
        // The last proposed step stays the first guess: the field's scales are unchanged.
        self.state.reset(t0, y0);
    }

    fn advance(
        &mut self,
        rhs: &dyn Rhs,
        t_target: f64,
        monitor: &mut StepMonitor<'_>,
    ) -> Result<(), IntegrateError> {
        if negligible(t_target - self.state.t, t_target) {
            self.state.t = t_target;
            return Ok(());
        }
        loop {
            let y0 = DVector::from_column_slice(&self.state.y);
            let (t0, h0) = (self.state.t, self.h_next.min(t_target - self.state.t));
            let mut bridge = Bridge {
                rhs,
                monitor: Some(&mut *monitor),
                state: &mut self.state,
                h_full: 0.0,
                stopped: false,
                accepted: 0,
            };
            let result = M::integrate(&mut bridge, t0, t_target, y0, &self.opts, h0, CHUNK);
            let (h_full, stopped, accepted) = (bridge.h_full, bridge.stopped, bridge.accepted);
            let s = &mut self.state;
            // The last step of a call is cut to land on t_target; carry the last full one.
            self.h_next = h_full.max(s.h_last);
            match result {
                Ok(stats) => {
                    s.accepted += u64::from(stats.accepted_steps);
                    s.rejected += u64::from(stats.rejected_steps);
                    if !stopped {
                        s.t = t_target;
                    }
                    return Ok(());
                }
                Err(IntegrationError::MaxNumStepReached { n_step, .. }) => {
                    s.accepted += accepted;
                    s.rejected += u64::from(n_step).saturating_sub(accepted);
                    if stopped || negligible(t_target - s.t, t_target) {
                        if !stopped {
                            s.t = t_target;
                        }
                        return Ok(());
                    }
                }
                Err(e) => return Err(convert(e, s.t)),
            }
        }
    }

    fn state_at(&mut self, rhs: &dyn Rhs, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        let (t_prev, y_prev) = (self.state.t_prev, &self.state.y_prev);
        if negligible(t - t_prev, t) {
            out.copy_from_slice(y_prev);
            return Ok(());
        }
        self.probe.reset(t_prev, y_prev);
        let mut bridge = Bridge {
            rhs,
            monitor: None,
            state: &mut self.probe,
            h_full: 0.0,
            stopped: false,
            accepted: 0,
        };
        let y0 = DVector::from_column_slice(y_prev);
        M::integrate(&mut bridge, t_prev, t, y0, &self.opts, t - t_prev, u32::MAX)
            .map_err(|e| convert(e, t))?;
        out.copy_from_slice(&self.probe.y);
        Ok(())
    }

    fn step_state(&self) -> &StepState {
        &self.state
    }
}

/// Implement [`OdeSolversMethod`] for a marker type from one `ode_solvers` code and its
/// step-control constants (safety factor, β, smallest and largest step ratio).
macro_rules! ode_solvers_method {
    ($marker:ident, $name:literal, $code:path, $safety:expr, $beta:expr, $fac_min:expr, $fac_max:expr) => {
        impl $crate::integrate::adaptive::OdeSolversMethod for $marker {
            const NAME: &'static str = $name;

            fn integrate<F: ode_solvers::dop_shared::System<f64, nalgebra::DVector<f64>>>(
                f: F,
                t0: f64,
                t1: f64,
                y0: nalgebra::DVector<f64>,
                o: &$crate::integrate::AdaptiveOptions,
                h0: f64,
                n_max: u32,
            ) -> Result<ode_solvers::dop_shared::Stats, ode_solvers::dop_shared::IntegrationError>
            {
                use $code as Code;
                let h_max = if o.h_max > 0.0 { o.h_max } else { t1 - t0 };
                let mut s = Code::from_param(
                    f,
                    t0,
                    t1,
                    t1 - t0,
                    y0,
                    o.rtol,
                    o.atol,
                    $safety,
                    $beta,
                    $fac_min,
                    $fac_max,
                    h_max,
                    h0.min(h_max),
                    n_max,
                    $crate::integrate::adaptive::n_stiff(o),
                    ode_solvers::dop_shared::OutputType::Sparse,
                );
                s.integrate()
            }
        }
    };
}
pub(crate) use ode_solvers_method;
