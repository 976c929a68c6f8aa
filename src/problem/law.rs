//! A control law's faults in a run: a panic or a non-finite velocity, kept apart from the
//! integrator's failures ([`LawFault`]), and the law's call that catches them
//! ([`Problem::law`]).

use std::cell::OnceCell;
use std::panic::{catch_unwind, AssertUnwindSafe};

use super::Problem;
use crate::control::{ControlInput, TeamInput};
use crate::model::Vec2;

/// What went wrong inside the control law during a run. A run keeps the first one
/// ([`LawFaults`]) and its stop reports it, so that a law's own failure is not taken for the
/// integrator's (a NaN velocity otherwise shows up as step-size underflow).
#[derive(Debug, Clone, PartialEq)]
pub enum LawFault {
    /// The law panicked at time `t` (the panic's message).
    Panicked {
        /// When.
        t: f64,
        /// The panic's message.
        message: String,
    },
    /// The law returned the non-finite velocity `u` at a finite state at time `t`.
    NonFinite {
        /// When.
        t: f64,
        /// What it returned.
        u: Vec2,
    },
}

impl LawFault {
    /// When it happened.
    pub fn t(&self) -> f64 {
        match self {
            LawFault::Panicked { t, .. } | LawFault::NonFinite { t, .. } => *t,
        }
    }
}

/// A velocity a law returned, for messages: `NaN` when both components are, else both
/// (`(NaN, 3)`).
pub(crate) fn velocity_text(u: Vec2) -> String {
    if u[0].is_nan() && u[1].is_nan() {
        "NaN".to_string()
    } else {
        format!("({}, {})", u[0], u[1])
    }
}

/// Where a run keeps the first [`LawFault`] (one per run, on the thread that integrates it).
pub type LawFaults = OnceCell<LawFault>;

impl Problem {
    /// The law's velocity for `c` at time `t`. With `faults`, a panic of the law is caught and
    /// kept there (the velocity is then NaN, so the run stops at once), as is a non-finite
    /// velocity; without, a panic goes on unwinding.
    pub fn law(&self, t: f64, c: &ControlInput<'_>, faults: Option<&LawFaults>) -> Vec2 {
        let Some(faults) = faults else {
            return self.controller.control(c);
        };
        let u = match catch_unwind(AssertUnwindSafe(|| self.controller.control(c))) {
            Ok(u) => u,
            Err(p) => {
                let _ = faults.set(LawFault::Panicked {
                    t,
                    message: panic_text(&p),
                });
                return [f64::NAN, f64::NAN];
            }
        };
        // A law fed a non-finite state (an overflowing step) is not at fault.
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&u)
            && finite(&[c.x_t, c.y, c.w_t, c.xdot_t].concat())
            && finite(c.swarm.xs)
            && finite(c.swarm.ys)
        {
            let _ = faults.set(LawFault::NonFinite { t, u });
        }
        u
    }

    /// A team law's velocities ([`Controller::control_team`]) at time `t` into `out`, its
    /// faults kept as [`Problem::law`] keeps them.
    pub(super) fn law_team(
        &self,
        t: f64,
        team: &TeamInput<'_>,
        faults: Option<&LawFaults>,
        out: &mut [Vec2],
    ) {
        let Some(faults) = faults else {
            return self.controller.control_team(team, out);
        };
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| self.controller.control_team(team, out))) {
            let _ = faults.set(LawFault::Panicked {
                t,
                message: panic_text(&p),
            });
            out.fill([f64::NAN, f64::NAN]);
            return;
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if let Some(u) = out.iter().find(|u| !finite(&u[..])) {
            let fed = finite(team.xs) && finite(team.ys) && finite(team.shepherds);
            if fed {
                let _ = faults.set(LawFault::NonFinite { t, u: *u });
            }
        }
    }
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}
