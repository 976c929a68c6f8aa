//! The analytic Jacobian of the sheep dynamics (eq. `dot xi`), as products J·v.
//!
//! With d = x_i − x_j and r = |d|, every pairwise law here is f(d) = s(r)·d, whose derivative
//! is the symmetric 2×2 block D = s·I + (s′(r)/r)·d dᵀ:
//!
//! | law | s(r) | s′(r)/r |
//! |---|---|---|
//! | φ_a (eq. `phia`) | −m_a | 0 |
//! | φ_b, r > ℓ_b (eq. `phi_b_bounded`) | m_b/r² | −2m_b/r⁴ |
//! | φ_b, r ≤ ℓ_b | M_b/r | −M_b/r³ |
//! | f_y, r > ℓ_y (eq. `fyi`) | γ1/r² | −2γ1/r⁴ |
//! | f_y, r ≤ ℓ_y | γ2·e^{−1/r}/r² | γ2·e^{−1/r}(1/r⁵ − 2/r⁴) |
//!
//! (J·v)_i = Σ_{j≠i} D_b(x_i − x_j)(v_i − v_j) − m_a(N·v_i − Σ_j v_j) + Σ_k D_y(x_i − y_k)(v_i − v_yk),
//! the last sum over the shepherds.
//! A dense product costs one pass over the pairs, like the RHS; a product with a vector of few
//! non-zeros (a Jacobian column, as implicit solvers request) costs O(N) per non-zero.

use super::swarm::Swarm;
use super::{ModelParams, Vec2};

/// (s, s′/r) of φ_b at squared distance r2.
#[inline]
fn repulsion_terms(p: &ModelParams, r2: f64) -> (f64, f64) {
    if r2 == 0.0 {
        (0.0, 0.0)
    } else if r2 > p.l_b * p.l_b {
        (p.m_b / r2, -2.0 * p.m_b / (r2 * r2))
    } else {
        let r = r2.sqrt();
        (p.big_m_b / r, -p.big_m_b / (r2 * r))
    }
}

/// (s, s′/r) of f_y at squared distance r2.
#[inline]
fn shepherd_terms(p: &ModelParams, r2: f64) -> (f64, f64) {
    if r2 > p.l_y * p.l_y {
        (p.gamma1 / r2, -2.0 * p.gamma1 / (r2 * r2))
    } else if r2 > 0.0 {
        let r = r2.sqrt();
        let e = (-1.0 / r).exp();
        (
            p.gamma2 * e / r2,
            p.gamma2 * e * (1.0 / (r2 * r2 * r) - 2.0 / (r2 * r2)),
        )
    } else {
        (0.0, 0.0)
    }
}

/// D·w for D = s·I + c·d dᵀ.
#[inline]
fn block_times(s: f64, c: f64, d: [f64; 2], w: [f64; 2]) -> [f64; 2] {
    let dw = d[0] * w[0] + d[1] * w[1];
    [s * w[0] + c * d[0] * dw, s * w[1] + c * d[1] * dw]
}

impl Swarm {
    /// The sheep rows of J·v at `state` (layout `[xs, ys, shepherds]`): writes `out[..2N]`.
    pub fn jac_vec(&self, state: &[f64], v: &[f64], out: &mut [f64]) {
        let (n, m) = (self.layout.n, self.layout.m);
        let p = &self.params;
        let (xs, ys) = (&state[..n], &state[n..2 * n]);
        let nonzero = v.iter().filter(|x| **x != 0.0).count();
        let (vsum_x, vsum_y) = (v[..n].iter().sum::<f64>(), v[n..2 * n].iter().sum::<f64>());
        let nf = n as f64;
        // The block D_y(x_i − y_j)(v_i − v_yj) of shepherd j on sheep i.
        let push = |i: usize, j: usize, vi: Vec2| {
            let (y, vy) = (
                [state[2 * n + 2 * j], state[2 * n + 2 * j + 1]],
                [v[2 * n + 2 * j], v[2 * n + 2 * j + 1]],
            );
            let d = [xs[i] - y[0], ys[i] - y[1]];
            let (s, c) = shepherd_terms(p, d[0] * d[0] + d[1] * d[1]);
            block_times(s, c, d, [vi[0] - vy[0], vi[1] - vy[1]])
        };
        // Attraction and shepherd blocks: O(N·M).
        for i in 0..n {
            let vi = [v[i], v[n + i]];
            let mut fy = push(i, 0, vi);
            for j in 1..m {
                let f = push(i, j, vi);
                fy = [fy[0] + f[0], fy[1] + f[1]];
            }
            out[i] = -p.m_a * (nf * vi[0] - vsum_x) + fy[0];
            out[n + i] = -p.m_a * (nf * vi[1] - vsum_y) + fy[1];
        }
        if nonzero <= 8 {
            // Sparse v: only pairs that touch a non-zero sheep component contribute.
            for k in 0..n {
                let vk = [v[k], v[n + k]];
                if vk == [0.0, 0.0] {
                    continue;
                }
                for i in 0..n {
                    if i == k {
                        continue;
                    }
                    let d = [xs[i] - xs[k], ys[i] - ys[k]];
                    let (s, c) = repulsion_terms(p, d[0] * d[0] + d[1] * d[1]);
                    // D(x_i − x_k)(v_i − v_k) splits into D·v_i (counted when v_i ≠ 0, as
                    // its own k) and −D·v_k: row i gets −D·v_k, row k gets +D·v_k.
                    let w = block_times(s, c, d, vk);
                    out[i] -= w[0];
                    out[n + i] -= w[1];
                    out[k] += w[0];
                    out[n + k] += w[1];
                }
            }
        } else {
            for i in 0..n {
                let (mut ax, mut ay) = (0.0, 0.0);
                for j in 0..n {
                    if j == i {
                        continue;
                    }
                    let d = [xs[i] - xs[j], ys[i] - ys[j]];
                    let (s, c) = repulsion_terms(p, d[0] * d[0] + d[1] * d[1]);
                    let w = block_times(s, c, d, [v[i] - v[j], v[n + i] - v[n + j]]);
                    ax += w[0];
                    ay += w[1];
                }
                out[i] += ax;
                out[n + i] += ay;
            }
        }
    }
}
