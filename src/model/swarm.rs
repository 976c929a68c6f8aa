//! The swarm's right-hand side (eq. `dot xi`): the hot loop of every run, on the pair kernel
//! this CPU runs ([`super::kernel`]).
//!
//! Costs per evaluation: the attraction is O(N) through
//! Σ_{j≠i} −m_a(x_i − x_j) = −m_a(N·x_i − Σ_j x_j); the repulsion visits each pair once
//! (φ_b is odd, so f_ij = −f_ji); the shepherd term is O(N). Nothing allocates.

use super::forces::{f_y_scale, Vec2};
use super::kernel::{
    chunks, interaction_on, min_pair_distance, min_r2_rows, pair_forces, pair_forces_chunked, plan,
    CHUNKED_FROM,
};
use super::layout::Layout;
use super::team;
use super::ModelParams;

/// The sheep dynamics of Section II for a fixed swarm size.
#[derive(Debug, Clone)]
pub struct Swarm {
    /// Model constants.
    pub params: ModelParams,
    /// State layout.
    pub layout: Layout,
    /// Threads one evaluation may use (from [`CHUNKED_FROM`] sheep on; 1: the caller's only).
    pub threads: usize,
}

impl Swarm {
    /// A swarm of `n` sheep with constants `params`, herded by one shepherd.
    pub fn new(params: ModelParams, n: usize) -> Self {
        Swarm::herded(params, n, 1)
    }

    /// A swarm of `n` sheep with constants `params`, herded by `m` shepherds.
    pub fn herded(params: ModelParams, n: usize, m: usize) -> Self {
        Swarm {
            params,
            layout: Layout::team(n, m),
            threads: 1,
        }
    }

    /// The same swarm, evaluated on up to `threads` threads (see [`CHUNKED_FROM`]).
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads.max(1);
        self
    }

    /// The team a split loop over `n` sheep runs on: none below [`CHUNKED_FROM`] sheep or on a
    /// study's worker ([`team::serial_here`]), and never more threads than the pair loop has
    /// chunks ([`chunks`]), since more would only idle (or, asked for by the billion, fail to
    /// start).
    fn team(&self, n: usize) -> Option<&'static team::Team> {
        if n < CHUNKED_FROM || team::is_serial_here() {
            return None;
        }
        team::team(self.threads.min(chunks(n)))
    }

    /// f_ai + f_bi (eqs. `fai`, `fbi_bounded`) for every sheep, written into `(fx, fy)`.
    pub fn interactions(&self, xs: &[f64], ys: &[f64], fx: &mut [f64], fy: &mut [f64]) {
        let n = self.layout.n;
        debug_assert!(xs.len() == n && ys.len() == n && fx.len() == n && fy.len() == n);
        let p = &self.params;
        let (sx, sy) = (xs.iter().sum::<f64>(), ys.iter().sum::<f64>());
        let nf = n as f64;
        for i in 0..n {
            fx[i] = -p.m_a * (nf * xs[i] - sx);
            fy[i] = -p.m_a * (nf * ys[i] - sy);
        }
        if n >= CHUNKED_FROM {
            pair_forces_chunked(xs, ys, fx, fy, p.l_b, p.m_b, self.team(n));
        } else {
            pair_forces(xs, ys, fx, fy, p.l_b, p.m_b);
        }
    }

    /// min_{i≠j} |x_i − x_j| ([`min_pair_distance`]) on this swarm's threads from
    /// [`CHUNKED_FROM`] sheep on, as the pair loop: the rows are split into chunks of equal
    /// work. A minimum is exact in any order, so for finite positions the result is the same
    /// bits on any number of threads.
    pub fn min_pair_distance(&self, xs: &[f64], ys: &[f64]) -> f64 {
        let n = xs.len();
        let Some(team) = self.team(n) else {
            return min_pair_distance(xs, ys);
        };
        thread_local! {
            /// The caller's row bounds (kept: a run asks at every sample).
            static ROWS: std::cell::RefCell<Vec<usize>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        // Squared distances are ≥ 0 (or +∞), whose bits order as the numbers do.
        let best = std::sync::atomic::AtomicU64::new(f64::INFINITY.to_bits());
        ROWS.with_borrow_mut(|bounds| {
            plan(n, 4 * team.threads(), bounds);
            let bounds = &*bounds;
            team.run(bounds.len() - 1, &|c| {
                let r2 = min_r2_rows(xs, ys, bounds[c]..bounds[c + 1]);
                best.fetch_min(r2.to_bits(), std::sync::atomic::Ordering::Relaxed);
            });
        });
        f64::from_bits(best.into_inner()).sqrt()
    }

    /// w_i = f_ai + f_bi for one sheep (eq. `wt` for i = T), in O(N).
    pub fn interaction_on(&self, xs: &[f64], ys: &[f64], i: usize) -> Vec2 {
        let p = &self.params;
        interaction_on(xs, ys, i, p.l_b, p.m_b, p.m_a)
    }

    /// Add the shepherd's repulsion f_yi (eq. `fyi`) from a shepherd at `y` to every sheep.
    pub fn add_shepherd(&self, xs: &[f64], ys: &[f64], y: Vec2, fx: &mut [f64], fy: &mut [f64]) {
        for i in 0..self.layout.n {
            let (dx, dy) = (xs[i] - y[0], ys[i] - y[1]);
            let s = f_y_scale(&self.params, dx * dx + dy * dy);
            fx[i] += s * dx;
            fy[i] += s * dy;
        }
    }

    /// The shepherd's repulsion on one sheep at `x` from a shepherd at `y`.
    pub fn shepherd_force(&self, x: Vec2, y: Vec2) -> Vec2 {
        let (dx, dy) = (x[0] - y[0], x[1] - y[1]);
        let s = f_y_scale(&self.params, dx * dx + dy * dy);
        [s * dx, s * dy]
    }

    /// Add every shepherd's repulsion (`shepherds`: the (x, y) of each, in order) to every
    /// sheep: Σ_j f_y(x_i − y_j), each shepherd's term added in turn (one shepherd: exactly
    /// [`Swarm::add_shepherd`]).
    pub fn add_shepherds(
        &self,
        xs: &[f64],
        ys: &[f64],
        shepherds: &[f64],
        fx: &mut [f64],
        fy: &mut [f64],
    ) {
        for y in shepherds.chunks_exact(2) {
            self.add_shepherd(xs, ys, [y[0], y[1]], fx, fy);
        }
    }

    /// The sheep velocities ẋ_i (eq. `dot xi`) at `state`, with its shepherds, into
    /// `dxs, dys`.
    pub fn sheep_velocity(&self, state: &[f64], dxs: &mut [f64], dys: &mut [f64]) {
        let l = self.layout;
        let (xs, ys) = (l.xs(state), l.ys(state));
        self.interactions(xs, ys, dxs, dys);
        self.add_shepherds(xs, ys, l.shepherds(state), dxs, dys);
    }
}
