//! A seeded Brownian path W: [t0, t1] → ℝ^d that every query samples consistently, whatever
//! the times asked and their order: a virtual Brownian tree (the construction of diffrax's
//! `VirtualBrownianTree`, written from its description: bisection with Brownian bridges, each
//! node's variate drawn from its own seeded stream).
//!
//! The path is defined on the dyadic tree of [t0, t1]: W(t0) = 0, W(t1) = √(t1 − t0)·Z_0, and
//! for a node [a, b] with midpoint m, W(m) = (W(a) + W(b))/2 + √((b − a)/4)·Z_node — the
//! Brownian bridge between the ends — with Z_node ~ N(0, I_d) drawn from a generator seeded by
//! (seed, node) alone. Below the leaves (intervals shorter than the tolerance) W is linear
//! between the leaf's ends. So W(t) is a function of (seed, t) only: a run at dt and one at
//! dt/2, or an adaptive one that rejects steps, sample one and the same path, and its strong
//! errors can be measured.
//!
//! Cost: a query descends from the root to a leaf, drawing d normals per new node; the path
//! from the root to the last leaf is kept, so queries that move forward in small steps (an
//! integrator's) reuse all of it but the last levels — about two nodes per query, d normals
//! each, and no allocation after construction. Exact endpoints are returned exactly (W at a
//! node's time is the node's value, not an interpolation), so increments over adjacent steps
//! telescope.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// The deepest tree a path builds: a leaf at least 2⁻⁵² of the span, the resolution of the
/// times themselves.
const MAX_DEPTH: u32 = 52;

/// A Brownian path in ℝ^d on [t0, t1] (module doc).
#[derive(Debug, Clone)]
pub struct BrownianPath {
    seed: u64,
    dim: usize,
    t0: f64,
    t1: f64,
    depth: u32,
    /// The nodes from the root to the last leaf visited: (a, b, id) per level.
    nodes: Vec<(f64, f64, u64)>,
    /// W(a) and W(b) of each level's node, `2·dim` values a level.
    values: Vec<f64>,
    /// One node's normals.
    z: Vec<f64>,
}

impl BrownianPath {
    /// The path of `seed` in `dim` dimensions on [t0, t1], linear below intervals of `tol`.
    /// `None` unless t0 < t1 (finite), tol > 0 and dim ≥ 1.
    pub fn new(seed: u64, dim: usize, t0: f64, t1: f64, tol: f64) -> Option<Self> {
        if !(t0.is_finite() && t1.is_finite() && t0 < t1 && tol > 0.0 && dim > 0) {
            return None;
        }
        let depth = ((t1 - t0) / tol)
            .log2()
            .ceil()
            .clamp(0.0, f64::from(MAX_DEPTH)) as u32;
        let mut path = BrownianPath {
            seed,
            dim,
            t0,
            t1,
            depth,
            nodes: Vec::with_capacity(depth as usize + 1),
            values: vec![0.0; 2 * dim * (depth as usize + 1)],
            z: vec![0.0; dim],
        };
        // The root: W(t0) = 0, W(t1) = √(t1 − t0)·Z_0 (stream 0; the nodes' bridges take
        // streams 1, 2, … by their heap numbers, the root's bridge 1).
        path.normals(0);
        let s = (t1 - t0).sqrt();
        for k in 0..dim {
            path.values[k] = 0.0;
            path.values[dim + k] = s * path.z[k];
        }
        path.nodes.push((t0, t1, 1));
        Some(path)
    }

    /// The dimension d.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The span [t0, t1].
    pub fn span(&self) -> (f64, f64) {
        (self.t0, self.t1)
    }

    /// Levels below the root: the leaves are (t1 − t0)/2^depth long.
    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// The normals of node `id` into `self.z`: a generator seeded by (seed, id) alone
    /// (SplitMix64 of the pair), Marsaglia's polar method.
    fn normals(&mut self, id: u64) {
        let mut h = self.seed ^ id.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        h = (h ^ (h >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        h ^= h >> 31;
        let mut rng = Pcg64::seed_from_u64(h);
        let mut k = 0;
        while k < self.dim {
            let (u, v): (f64, f64) = (
                2.0 * rng.random::<f64>() - 1.0,
                2.0 * rng.random::<f64>() - 1.0,
            );
            let s = u * u + v * v;
            if s >= 1.0 || s == 0.0 {
                continue;
            }
            let f = (-2.0 * s.ln() / s).sqrt();
            self.z[k] = u * f;
            if k + 1 < self.dim {
                self.z[k + 1] = v * f;
            }
            k += 2;
        }
    }

    /// W(t) into `out` (d values), for t in [t0, t1] (clamped to it).
    pub fn value_into(&mut self, t: f64, out: &mut [f64]) {
        let t = t.clamp(self.t0, self.t1);
        let d = self.dim;
        // Up the kept path to the deepest node that holds t.
        while self.nodes.len() > 1 {
            let (a, b, _) = self.nodes[self.nodes.len() - 1];
            if a <= t && t <= b {
                break;
            }
            self.nodes.pop();
        }
        // Down to a leaf, drawing each new midpoint from its bridge.
        while (self.nodes.len() as u32) <= self.depth {
            let level = self.nodes.len() - 1;
            let (a, b, id) = self.nodes[level];
            let m = a + 0.5 * (b - a);
            if m <= a || m >= b {
                break; // the times cannot be split further
            }
            self.normals(id);
            let s = (0.25 * (b - a)).sqrt();
            let (lo, hi) = self.values.split_at_mut(2 * d * (level + 1));
            let (wa, wb) = lo[2 * d * level..].split_at(d);
            let (next_a, next_b) = hi[..2 * d].split_at_mut(d);
            let left = t < m;
            for k in 0..d {
                let wm = 0.5 * (wa[k] + wb[k]) + s * self.z[k];
                if left {
                    next_a[k] = wa[k];
                    next_b[k] = wm;
                } else {
                    next_a[k] = wm;
                    next_b[k] = wb[k];
                }
            }
            self.nodes.push(if left {
                (a, m, 2 * id)
            } else {
                (m, b, 2 * id + 1)
            });
        }
        let level = self.nodes.len() - 1;
        let (a, b, _) = self.nodes[level];
        let (wa, wb) = self.values[2 * d * level..2 * d * (level + 1)].split_at(d);
        if t == a {
            out.copy_from_slice(wa);
        } else if t == b {
            out.copy_from_slice(wb);
        } else {
            let f = (t - a) / (b - a);
            for k in 0..d {
                out[k] = wa[k] + f * (wb[k] - wa[k]);
            }
        }
    }

    /// W(t) − W(s) into `out`, with `scratch` (d values) for W(s).
    pub fn increment_into(&mut self, s: f64, t: f64, out: &mut [f64], scratch: &mut [f64]) {
        self.value_into(s, scratch);
        self.value_into(t, out);
        for (o, w) in out.iter_mut().zip(scratch.iter()) {
            *o -= w;
        }
    }
}

/// Additive noise on a system: σ per state component (0 where a component has none) and the
/// Brownian path that drives it, one path component per state component. What the noise
/// means for a model (which components, what σ) is the model's to say; an SDE method reads
/// only this.
#[derive(Debug, Clone)]
pub struct AdditiveNoise {
    /// σ_k of component k: dy_k = f_k dt + σ_k dW_k.
    pub sigma: Vec<f64>,
    /// W.
    pub path: BrownianPath,
}
