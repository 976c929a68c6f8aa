//! The events of a run: cheap checks at every accepted step ([`Watch`], the integrator's step
//! monitor) and, for the ones that fired, the functions whose zero crossing is located inside
//! the step ([`Located::g`]) with an Illinois (modified regula falsi) search ([`locate`]).
//!
//! | event | g, crossing zero from above | effect |
//! |---|---|---|
//! | collision | min_{i≠j} \|x_i − x_j\| − d_collision | stop |
//! | target reached | \|x_T\| − r_stop | stop |
//! | sliding entry | ê₀·e − tol (e = φ(x_T) − y of the law's surface, e_y = K1·x_T − y for eq. `uy`; ê₀: direction of e at the step start) | y := φ(x_T), sliding |
//! | sliding exit | \|u_y\| − \|Dφ·ẋ_T\| (K1·\|ẋ_T\| for eq. `uy`) | raw dynamics |
//!
//! When several fire in one step, the earliest crossing wins; at equal times, the table's order.

use std::sync::atomic::Ordering;
use std::time::Instant;

use super::{Limits, StopReason};
use crate::control::norm;
use crate::integrate::IntegrateError;
use crate::model::{min_pair_distance, Vec2};
use crate::problem::{Mode, Problem};

/// A located event, in the order that wins a tie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Located {
    Collision,
    Target,
    Entry,
    Exit,
}

impl Located {
    /// Every located event, in tie order.
    pub const ALL: [Located; 4] = [
        Located::Collision,
        Located::Target,
        Located::Entry,
        Located::Exit,
    ];

    /// The event function g at state `s` (see the module table); `e_start` is e_y at the step
    /// start, `tol` the sliding reaching tolerance.
    pub fn g(self, p: &Problem, s: &[f64], e_start: Vec2, tol: f64) -> f64 {
        let l = p.layout();
        match self {
            Located::Collision => min_pair_distance(l.xs(s), l.ys(s)) - p.collision_distance,
            Located::Target => p.target_distance(s) - p.stop_radius,
            Located::Entry => {
                let ne = norm(e_start);
                if ne == 0.0 {
                    return -1.0; // already on the surface at the step start
                }
                dot(p.surface_error(s).unwrap_or_default(), e_start) / ne - tol
            }
            Located::Exit => p.sliding_margin(s).unwrap_or(0.0),
        }
    }
}

/// Which watched conditions fired on the last step.
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct Fired {
    pub non_finite: bool,
    /// Located events that fired, indexed as [`Located::ALL`].
    pub located: [bool; 4],
    pub max_steps: bool,
    /// An outside limit (interrupt, wall time).
    pub halt: Option<StopReason>,
}

impl Fired {
    pub fn any(&self) -> bool {
        self.non_finite || self.any_located() || self.max_steps || self.halt.is_some()
    }

    pub fn any_located(&self) -> bool {
        self.located.iter().any(|&f| f)
    }
}

/// The step monitor's state: cheap checks at every accepted step.
pub(crate) struct Watch {
    limits: Limits,
    mode: Mode,
    /// The sliding reaching tolerance, with ideal-sliding dynamics.
    sliding_tol: Option<f64>,
    /// e_y at the start of the current step (for the entry test and its location).
    pub e_start: Vec2,
    /// Smallest pair distance over accepted steps not cut short by an event.
    pub min_dist: f64,
    steps: u64,
    pub fired: Fired,
    wall: Instant,
}

impl Watch {
    pub fn new(problem: &Problem, limits: &Limits, sliding_tol: Option<f64>) -> Self {
        Watch {
            limits: limits.clone(),
            mode: Mode::Raw,
            sliding_tol,
            e_start: problem.surface_error(&problem.initial).unwrap_or_default(),
            min_dist: f64::INFINITY,
            steps: 0,
            fired: Fired::default(),
            wall: Instant::now(),
        }
    }

    /// Start watching from `state` in `mode` (at the start, and after every event).
    pub fn restart(&mut self, p: &Problem, state: &[f64], mode: Mode) {
        self.mode = mode;
        self.e_start = p.surface_error(state).unwrap_or_default();
        self.fired = Fired::default();
    }

    /// Checks the state after an accepted step; true if anything fired (the integrator then
    /// stops at this step).
    pub fn check(&mut self, p: &Problem, y: &[f64]) -> bool {
        self.steps += 1;
        let mut f = Fired::default();
        if !y.iter().all(|v| v.is_finite()) {
            f.non_finite = true;
            self.fired = f;
            return true;
        }
        let l = p.layout();
        let d = min_pair_distance(l.xs(y), l.ys(y));
        let [collision, target, entry, exit] = &mut f.located;
        *collision = d < p.collision_distance;
        *target = p.target_distance(y) < p.stop_radius;
        match (self.mode, self.sliding_tol) {
            (Mode::Raw, Some(tol)) => {
                let e = p.surface_error(y).unwrap_or_default();
                let reached = norm(e) <= tol || dot(e, self.e_start) <= 0.0;
                // Enter only where the surface is attractive; this is also the hysteresis
                // that keeps an exit from being followed at once by a re-entry.
                *entry = reached && p.sliding_margin(y).is_some_and(|m| m > 0.0);
                if !*entry {
                    self.e_start = e;
                }
            }
            (Mode::Sliding, _) => *exit = p.sliding_margin(y).is_some_and(|m| m < 0.0),
            _ => {}
        }
        f.max_steps = self.limits.max_steps.is_some_and(|m| self.steps >= m);
        if self
            .limits
            .interrupt
            .as_ref()
            .is_some_and(|i| i.load(Ordering::Relaxed))
        {
            f.halt = Some(StopReason::Interrupted);
        } else if let Some(w) = self.limits.max_wall {
            if self.steps.is_multiple_of(32) && self.wall.elapsed().as_secs_f64() > w {
                f.halt = Some(StopReason::WallLimit);
            }
        }
        self.fired = f;
        // A step that an event cuts short is not kept past the event: the driver accounts
        // for the located state instead.
        if !f.any_located() {
            self.min_dist = self.min_dist.min(d);
        }
        f.any()
    }
}

pub(crate) fn dot(a: Vec2, b: Vec2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Illinois search for the first time in [a, b] where `g` is ≤ 0, given g(a) > 0 ≥ g(b).
/// Returns a time where g ≤ 0, within `tol` of the crossing.
pub(crate) fn locate(
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    tol: f64,
    mut g: impl FnMut(f64) -> Result<f64, IntegrateError>,
) -> Result<f64, IntegrateError> {
    let mut side = 0i8;
    for _ in 0..200 {
        if b - a <= tol || fb == 0.0 {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        // Keep clear of the ends so the bracket shrinks from both sides.
        let margin = 0.01 * (b - a);
        if !(c > a + margin && c < b - margin) {
            c = 0.5 * (a + b);
        }
        let fc = g(c)?;
        if fc <= 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    Ok(b)
}

impl Watch {
    /// The wall-time budget being watched.
    pub fn max_wall(&self) -> Option<f64> {
        self.limits.max_wall
    }

    /// The step limit being watched.
    pub fn max_steps(&self) -> Option<u64> {
        self.limits.max_steps
    }
}
