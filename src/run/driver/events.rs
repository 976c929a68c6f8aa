//! The events of a run: cheap checks at every accepted step ([`Watch`], the integrator's step
//! monitor) and, for the ones that fired, the functions whose zero crossing is located inside
//! the step ([`Located::g`]) with an Illinois (modified regula falsi) search ([`locate`]).
//!
//! | event | g, crossing zero from above | effect |
//! |---|---|---|
//! | collision | min_{i≠j} \|x_i − x_j\| − d_collision | stop |
//! | target reached | max_k \|x_k − g_k\| − r_stop (every target in; \|x_T\| − r_stop for one) | stop |
//! | target k in (several targets) | \|x_k − g_k\| − r_stop, the first time | log it |
//! | sliding entry of shepherd j | ê₀·e_j − tol (e_j = φ(x_T) − y_j of the law's surface on j's target, e_y = K1·x_T − y for eq. `uy`; ê₀: direction of e_j at the step start) | y_j := φ(x_T), j slides |
//! | sliding exit of shepherd j | \|u_j\| − \|Dφ·ẋ_T\| (K1·\|ẋ_T\| for eq. `uy`) | j raw |
//!
//! When several fire in one step, the earliest crossing wins; at equal times, the table's order
//! (targets and shepherds by index).

use std::sync::atomic::Ordering;
use std::time::Instant;

use crate::control::norm;
use crate::integrate::IntegrateError;
use crate::model::Vec2;
use crate::problem::{Mode, Problem};
use crate::run::{Limits, StopReason};

/// A located event, in the order that wins a tie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Located {
    Collision,
    /// Every target in: the stop.
    Target,
    /// Target k in (one of several).
    TargetIn(usize),
    /// Shepherd j reaches its surface.
    Entry(usize),
    /// Shepherd j leaves it.
    Exit(usize),
}

impl Located {
    /// The event function g at state `s` (see the module table); `e_start` is shepherd j's
    /// e at the step start, `tol` the sliding reaching tolerance.
    pub fn g(self, p: &Problem, s: &[f64], e_start: &[Vec2], tol: f64) -> f64 {
        let l = p.layout();
        match self {
            Located::Collision => {
                p.swarm.min_pair_distance(l.xs(s), l.ys(s)) - p.collision_distance
            }
            Located::Target => p.target_distance(s) - p.stop_radius,
            Located::TargetIn(k) => p.target_distance_of(s, k) - p.stop_radius,
            Located::Entry(j) => {
                let e0 = e_start[j];
                let ne = norm(e0);
                if ne == 0.0 {
                    return -1.0; // already on the surface at the step start
                }
                dot(p.surface_error(s, j).unwrap_or_default(), e0) / ne - tol
            }
            Located::Exit(j) => p.sliding_margin(s, j).unwrap_or(0.0),
        }
    }
}

/// Which watched conditions fired on the last step.
#[derive(Debug, Default, Clone)]
pub(crate) struct Fired {
    pub non_finite: bool,
    /// Located events that fired, in tie order.
    pub located: Vec<Located>,
    pub max_steps: bool,
    /// An outside limit (interrupt, wall time).
    pub halt: Option<StopReason>,
}

impl Fired {
    pub fn any(&self) -> bool {
        self.non_finite || self.any_located() || self.max_steps || self.halt.is_some()
    }

    pub fn any_located(&self) -> bool {
        !self.located.is_empty()
    }
}

/// The smallest pair distance of a run at the points it looks at (t = 0, accepted steps,
/// located events): over the whole run, and from `settled_from` on, once the placed swarm's
/// own contraction is over ([`Problem::settled_from`]). The second is what a shepherd did to
/// the swarm; the first also holds the placement's transient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PairMinima {
    /// Over the whole run (+∞ until a point is seen).
    pub all: f64,
    /// Over the points at or after `from` (+∞ until one is seen).
    pub settled: f64,
    from: f64,
}

impl PairMinima {
    pub fn new(from: f64) -> Self {
        PairMinima {
            all: f64::INFINITY,
            settled: f64::INFINITY,
            from,
        }
    }

    /// The distance `d` at time `t`.
    pub fn see(&mut self, t: f64, d: f64) {
        self.all = self.all.min(d);
        if t >= self.from {
            self.settled = self.settled.min(d);
        }
    }

    /// The distance at or above which a point at time `t` changes neither minimum.
    pub fn floor(&self, t: f64) -> f64 {
        if t >= self.from {
            // settled ≥ all: a point below it may lower it, whatever `all` says.
            self.settled
        } else {
            self.all
        }
    }

    /// Both minima over the points of `self` and `other`.
    pub fn with(self, other: PairMinima) -> PairMinima {
        PairMinima {
            all: self.all.min(other.all),
            settled: self.settled.min(other.settled),
            from: self.from,
        }
    }
}

/// The step monitor's state: cheap checks at every accepted step.
pub(crate) struct Watch {
    limits: Limits,
    /// Each shepherd's mode.
    modes: Vec<Mode>,
    /// The sliding reaching tolerance, with ideal-sliding dynamics.
    sliding_tol: Option<f64>,
    /// Each shepherd's e at the start of the current step (for the entry test and its
    /// location).
    pub e_start: Vec<Vec2>,
    /// Which of several targets have been in (their entries are logged once).
    pub target_in: Vec<bool>,
    /// Smallest pair distances over accepted steps not cut short by an event.
    pub min: PairMinima,
    steps: u64,
    pub fired: Fired,
    wall: Instant,
    pairs: PairBound,
}

/// A lower bound on the smallest pair distance that lets [`Watch::check`] skip its O(N²)
/// computation at a step where the distance cannot matter. If every sheep moved by at most δ
/// relative to a common shift c since a step where the distance was d₀, then every pair
/// distance is at least d₀ − 2δ (|(x_i − x_j) − (x_i⁰ − x_j⁰)| = |(Δx_i − c) − (Δx_j − c)|);
/// c is the mean displacement, so a herd moving as one keeps δ small. While the bound stays
/// above both the collision distance and the smallest distances seen so far
/// ([`PairMinima::floor`]), the distance at this step is known to change neither the
/// collision test nor the run's minima, so the skipped steps leave every result the same, bit
/// for bit.
#[derive(Debug)]
struct PairBound {
    /// The distance at the reference step (+∞: none yet).
    d0: f64,
    /// Sheep positions at the reference step, x then y.
    at: Vec<f64>,
}

impl PairBound {
    /// Whether the smallest pair distance of `xs, ys` is certainly above `floor`.
    fn certainly_above(&self, xs: &[f64], ys: &[f64], floor: f64) -> bool {
        let n = xs.len();
        if !self.d0.is_finite() || self.at.len() != 2 * n || n == 0 {
            return false;
        }
        let (x0, y0) = self.at.split_at(n);
        let (mut cx, mut cy) = (0.0, 0.0);
        for i in 0..n {
            cx += xs[i] - x0[i];
            cy += ys[i] - y0[i];
        }
        let (cx, cy) = (cx / n as f64, cy / n as f64);
        let mut m2 = 0.0f64;
        for i in 0..n {
            let (dx, dy) = (xs[i] - x0[i] - cx, ys[i] - y0[i] - cy);
            m2 = m2.max(dx * dx + dy * dy);
        }
        // The margin covers the rounding of d₀, δ and the distance the skipped step would
        // have computed, all far below 1e-9 of the positions' scale.
        let margin = 1e-9 * (1.0 + self.d0);
        self.d0 - 2.0 * m2.sqrt() - margin > floor
    }

    fn reset(&mut self, d: f64, xs: &[f64], ys: &[f64]) {
        self.d0 = d;
        self.at.clear();
        self.at.extend_from_slice(xs);
        self.at.extend_from_slice(ys);
    }
}

impl Watch {
    pub fn new(problem: &Problem, limits: &Limits, sliding_tol: Option<f64>) -> Self {
        let m = problem.n_shepherds();
        let k = problem.n_targets();
        Watch {
            limits: limits.clone(),
            modes: vec![Mode::Raw; m],
            sliding_tol,
            e_start: (0..m)
                .map(|j| {
                    problem
                        .surface_error(&problem.initial, j)
                        .unwrap_or_default()
                })
                .collect(),
            target_in: vec![false; if k > 1 { k } else { 0 }],
            min: PairMinima::new(problem.settled_from),
            steps: 0,
            fired: Fired::default(),
            wall: Instant::now(),
            pairs: PairBound {
                d0: f64::INFINITY,
                at: Vec::new(),
            },
        }
    }

    /// Start watching from `state` in `modes` (at the start, and after every event).
    pub fn restart(&mut self, p: &Problem, state: &[f64], modes: &[Mode]) {
        self.modes.copy_from_slice(modes);
        for (j, e) in self.e_start.iter_mut().enumerate() {
            *e = p.surface_error(state, j).unwrap_or_default();
        }
        self.fired = Fired::default();
    }

    /// Checks the state `y` at `t` after an accepted step; true if anything fired (the
    /// integrator then stops at this step).
    pub fn check(&mut self, p: &Problem, t: f64, y: &[f64]) -> bool {
        self.steps += 1;
        let mut f = Fired::default();
        if !y.iter().all(|v| v.is_finite()) {
            f.non_finite = true;
            self.fired = f;
            return true;
        }
        let l = p.layout();
        let (xs, ys) = (l.xs(y), l.ys(y));
        let d = if self
            .pairs
            .certainly_above(xs, ys, self.min.floor(t).max(p.collision_distance))
        {
            f64::INFINITY
        } else {
            let d = p.swarm.min_pair_distance(xs, ys);
            self.pairs.reset(d, xs, ys);
            d
        };
        if d < p.collision_distance {
            f.located.push(Located::Collision);
        }
        if p.target_distance(y) < p.stop_radius {
            f.located.push(Located::Target);
        }
        for (k, _) in self.target_in.iter().enumerate().filter(|(_, inn)| !**inn) {
            if p.target_distance_of(y, k) < p.stop_radius {
                f.located.push(Located::TargetIn(k));
            }
        }
        let mut exits = Vec::new();
        for j in 0..self.modes.len() {
            match (self.modes[j], self.sliding_tol) {
                (Mode::Raw, Some(tol)) => {
                    let e = p.surface_error(y, j).unwrap_or_default();
                    let reached = norm(e) <= tol || dot(e, self.e_start[j]) <= 0.0;
                    // Enter only where the surface is attractive; this is also the hysteresis
                    // that keeps an exit from being followed at once by a re-entry.
                    let entry = reached && p.sliding_margin(y, j).is_some_and(|m| m > 0.0);
                    if entry {
                        f.located.push(Located::Entry(j));
                    } else {
                        self.e_start[j] = e;
                    }
                }
                (Mode::Sliding, _) if p.sliding_margin(y, j).is_some_and(|m| m < 0.0) => {
                    exits.push(Located::Exit(j));
                }
                _ => {}
            }
        }
        // Entries before exits, each by shepherd (the tie order).
        f.located.extend(exits);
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
        // A step that an event cuts short is not kept past the event: the driver accounts
        // for the located state instead.
        if !f.any_located() {
            self.min.see(t, d);
        }
        let any = f.any();
        self.fired = f;
        any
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::min_pair_distance;

    /// A small deterministic generator (no dependency for one test).
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn the_pair_bound_never_skips_a_distance_that_matters() {
        let mut r = 7u64;
        let n = 40;
        let mut xs: Vec<f64> = (0..n).map(|_| 10.0 * lcg(&mut r)).collect();
        let mut ys: Vec<f64> = (0..n).map(|_| 10.0 * lcg(&mut r)).collect();
        let mut b = PairBound {
            d0: f64::INFINITY,
            at: Vec::new(),
        };
        let (mut skipped, mut tested) = (0, 0);
        for step in 0..4000 {
            // A herd drifting as one, with small relative motions (larger now and then).
            let jitter = if step % 97 == 0 { 0.05 } else { 0.002 };
            let (sx, sy) = (0.3 * lcg(&mut r), -0.2 * lcg(&mut r));
            for i in 0..n {
                xs[i] += sx + jitter * (lcg(&mut r) - 0.5);
                ys[i] += sy + jitter * (lcg(&mut r) - 0.5);
            }
            let d = min_pair_distance(&xs, &ys);
            // Floors near the true distance, above and below it.
            let floor = d * (0.9 + 0.2 * lcg(&mut r));
            if b.certainly_above(&xs, &ys, floor) {
                assert!(d > floor, "step {step}: skipped d = {d} ≤ floor {floor}");
                skipped += 1;
            } else {
                b.reset(d, &xs, &ys);
            }
            tested += 1;
        }
        // The common shift is taken out: a drifting herd is mostly skipped.
        assert!(skipped > tested / 4, "{skipped} of {tested} skipped");
    }
}
