//! Variable-order BDF (diffsol's NDF implementation, ode15s-style) with a dense LU of the
//! analytic Jacobian: the stiff method, whose steps are limited by accuracy and not by the
//! swarm's eigenvalue ≈ −m_a·N.
//!
//! diffsol's solver borrows its problem and calls closures, while our [`Integrator`] receives
//! the right-hand side anew at every `advance`. The adapter therefore owns the problem on the
//! heap next to the solver that borrows it ([`Live`]), and the closures reach the current
//! right-hand side through a slot that is filled only for the duration of a call. The solver,
//! its history and its Jacobian persist across output intervals; `reset` (after an event)
//! starts a new one.

use std::cell::Cell;
use std::rc::Rc;

use diffsol::{
    Closure, ConstantClosure, NalgebraLU, NalgebraMat, OdeBuilder, OdeEquations,
    OdeSolverEquations, OdeSolverMethod, OdeSolverProblem, Op, UnitCallable, Vector,
};

use super::spec::describe_adaptive;
use super::{
    AdaptiveOptions, IntegrateError, Integrator, Rhs, SolverStats, StepMonitor, StepState,
};

type M = NalgebraMat<f64>;
type Lu = NalgebraLU<f64>;
type RhsFn = Box<dyn Fn(&[f64], &[f64], f64, &mut [f64])>;
type JacFn = Box<dyn Fn(&[f64], &[f64], f64, &[f64], &mut [f64])>;
type InitFn = Box<dyn Fn(&[f64], f64, &mut [f64])>;
type Eqn = OdeSolverEquations<
    M,
    Closure<M, RhsFn, JacFn>,
    ConstantClosure<M, InitFn>,
    UnitCallable<M>,
    UnitCallable<M>,
    UnitCallable<M>,
    UnitCallable<M>,
>;
type Solver = diffsol::Bdf<'static, Eqn, Lu>;

/// The right-hand side of the call in progress, as a lifetime-erased pointer.
#[derive(Default)]
struct RhsSlot(Cell<Option<*const (dyn Rhs + 'static)>>);

impl RhsSlot {
    fn with<R>(&self, f: impl FnOnce(&dyn Rhs) -> R) -> R {
        let ptr = self
            .0
            .get()
            .expect("diffsol calls the right-hand side only inside advance/state_at");
        // SAFETY: the pointer is set by `Filled::new` from a reference that outlives the
        // guard, and the guard clears it on drop, before that reference can end.
        f(unsafe { &*ptr })
    }
}

/// Fills the slot for the lifetime of the guard.
struct Filled<'a>(&'a RhsSlot);

impl<'a> Filled<'a> {
    fn new(slot: &'a RhsSlot, rhs: &'a dyn Rhs) -> Self {
        // SAFETY: only the lifetime is erased; `Drop` empties the slot before `rhs` expires.
        let ptr: *const (dyn Rhs + 'static) = unsafe { std::mem::transmute(rhs as *const dyn Rhs) };
        slot.0.set(Some(ptr));
        Filled(slot)
    }
}

impl Drop for Filled<'_> {
    fn drop(&mut self) {
        self.0 .0.set(None);
    }
}

/// A solver and the problem it borrows. Field order matters: `solver` is dropped first.
struct Live {
    solver: Solver,
    problem: Box<OdeSolverProblem<Eqn>>,
}

impl Live {
    fn new(
        slot: &Rc<RhsSlot>,
        opts: &AdaptiveOptions,
        t0: f64,
        y0: &[f64],
    ) -> Result<Self, IntegrateError> {
        let fail = |e: diffsol::DiffsolError| IntegrateError::Solver {
            t: t0,
            message: e.to_string(),
        };
        let (s1, s2) = (slot.clone(), slot.clone());
        let rhs: RhsFn = Box::new(move |x, _p, t, y| s1.with(|r| r.eval(t, x, y)));
        let jac: JacFn = Box::new(move |x, _p, t, v, y| s2.with(|r| r.jac_vec(t, x, v, y)));
        let start = y0.to_vec();
        let init: InitFn = Box::new(move |_p, _t, y| y.copy_from_slice(&start));
        let mut problem = OdeBuilder::<M>::new()
            .t0(t0)
            .rtol(opts.rtol)
            .atol([opts.atol])
            .rhs_implicit(rhs, jac)
            .init(init, y0.len())
            .build()
            .map_err(fail)?;
        problem.ode_options.max_number_timesteps = usize::MAX;
        let problem = Box::new(problem);
        // SAFETY: the problem lives on the heap, is never moved out of its box nor mutated
        // while `solver` exists, and `solver` is dropped before it (field order).
        let borrowed: &'static OdeSolverProblem<Eqn> =
            unsafe { &*(problem.as_ref() as *const OdeSolverProblem<Eqn>) };
        let solver = borrowed.bdf::<Lu>().map_err(fail)?;
        Ok(Live { solver, problem })
    }

    /// Steps, error-test failures, Jacobian evaluations and LU factorisations so far.
    fn counts(&self) -> [u64; 4] {
        let s = self.solver.get_statistics();
        let jac = self.problem.eqn.rhs().statistics().number_of_matrix_evals;
        [
            s.number_of_steps as u64,
            s.number_of_error_test_failures as u64,
            jac as u64,
            s.number_of_linear_solver_setups as u64,
        ]
    }
}

fn copy_out(v: &<M as diffsol::MatrixCommon>::V, out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        *o = v.get_index(i);
    }
}

/// BDF from diffsol behind the [`Integrator`] trait.
pub struct Bdf {
    opts: AdaptiveOptions,
    slot: Rc<RhsSlot>,
    live: Option<Live>,
    state: StepState,
    /// Steps, error-test failures, Jacobians and factorisations of solvers ended by `reset`.
    done: [u64; 4],
}

impl Bdf {
    /// A BDF integrator for a system of dimension `dim`.
    pub fn new(opts: AdaptiveOptions, dim: usize) -> Self {
        Bdf {
            opts,
            slot: Rc::new(RhsSlot::default()),
            live: None,
            state: StepState::new(dim),
            done: [0; 4],
        }
    }

    /// Counts of all solvers so far: those ended by `reset` and the live one.
    fn counts(&self) -> [u64; 4] {
        let live = self.live.as_ref().map_or([0; 4], Live::counts);
        std::array::from_fn(|i| self.done[i] + live[i])
    }

    /// Copy the step counts into the step state (the solver keeps its own).
    fn sync_counts(&mut self) {
        let [a, r, _, _] = self.counts();
        self.state.accepted = a;
        self.state.rejected = r;
    }

    fn advance_solver(
        &mut self,
        rhs: &dyn Rhs,
        t_target: f64,
        monitor: &mut StepMonitor<'_>,
    ) -> Result<(), IntegrateError> {
        if t_target <= self.state.t {
            return Ok(());
        }
        let slot = self.slot.clone();
        let _filled = Filled::new(&slot, rhs);
        if self.live.is_none() {
            self.live = Some(Live::new(
                &self.slot,
                &self.opts,
                self.state.t,
                &self.state.y,
            )?);
        }
        let live = self.live.as_mut().expect("just created");
        let s = &mut self.state;
        let interp = |live: &Live, t: f64, out: &mut [f64]| {
            live.solver
                .interpolate(t)
                .map(|y| copy_out(&y, out))
                .map_err(|e| IntegrateError::Solver {
                    t,
                    message: e.to_string(),
                })
        };
        // Output times are read off the dense output; the solver never shortens a step to hit
        // one, so its step size (and the factorised iteration matrix) survives the output grid.
        loop {
            let t_internal = live.solver.state().t;
            if t_internal >= t_target {
                s.begin_step();
                interp(live, t_target, &mut s.y)?;
                s.t = t_target;
                s.h_last = live.solver.state().h;
                monitor(s.t, &s.y);
                return Ok(());
            }
            s.begin_step();
            let before = s.t;
            live.solver.step().map_err(|e| {
                let msg = e.to_string();
                if msg.contains("step size") || msg.contains("timestep") {
                    IntegrateError::StepSizeUnderflow { t: before }
                } else {
                    IntegrateError::Solver {
                        t: before,
                        message: msg,
                    }
                }
            })?;
            let st = live.solver.state();
            s.h_last = st.h;
            if st.t <= t_target {
                s.t = st.t;
                copy_out(st.y, &mut s.y);
                if monitor(s.t, &s.y) || s.t == t_target {
                    return Ok(());
                }
            } else {
                interp(live, t_target, &mut s.y)?;
                s.t = t_target;
                monitor(s.t, &s.y);
                return Ok(());
            }
        }
    }
}

// SAFETY: what makes `Bdf` not `Send` by itself is shared ownership confined to the value:
// the `Rc` of `slot`, whose only other clones live in the closures of `live.problem`; the
// solver's `&'static` borrow of that problem, which lives in the same `Live`; and diffsol's
// `RefCell`s inside it. Nothing outside a `Bdf` holds any of them (the slot's pointer is set
// only for the duration of one `&mut self` call), so moving the whole value to another thread
// moves every owner together and no count or cell is ever touched from two threads.
unsafe impl Send for Bdf {}

impl Integrator for Bdf {
    fn name(&self) -> &'static str {
        "bdf"
    }

    fn describe(&self) -> String {
        describe_adaptive(self.name(), &self.opts)
    }

    fn reset(&mut self, t0: f64, y0: &[f64]) {
        self.done = self.counts();
        self.live = None;
        self.state.reset(t0, y0);
    }

    fn advance(
        &mut self,
        rhs: &dyn Rhs,
        t_target: f64,
        monitor: &mut StepMonitor<'_>,
    ) -> Result<(), IntegrateError> {
        let result = self.advance_solver(rhs, t_target, monitor);
        self.sync_counts();
        result
    }

    fn state_at(&mut self, rhs: &dyn Rhs, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        let slot = self.slot.clone();
        let _filled = Filled::new(&slot, rhs);
        let Some(live) = self.live.as_ref() else {
            out.copy_from_slice(&self.state.y);
            return Ok(());
        };
        let y = live
            .solver
            .interpolate(t)
            .map_err(|e| IntegrateError::Solver {
                t,
                message: e.to_string(),
            })?;
        copy_out(&y, out);
        Ok(())
    }

    fn step_state(&self) -> &StepState {
        &self.state
    }

    fn stats(&self) -> SolverStats {
        let [a, r, jac, lu] = self.counts();
        SolverStats {
            steps_accepted: a,
            steps_rejected: r,
            jacobian_evals: Some(jac),
            lu_factorisations: Some(lu),
            ..SolverStats::default()
        }
    }
}
