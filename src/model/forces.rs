//! The pairwise force laws of Section II, one function per equation.
//!
//! These are the readable reference versions; the RHS kernel ([`super::Swarm`]) computes the
//! same laws in a vectorisable form, and the tests hold the two against each other.

use super::ModelParams;

/// A vector in the plane.
pub type Vec2 = [f64; 2];

/// eq. `phia`: φ_a(x) = −m_a·x.
pub fn phi_a(p: &ModelParams, x: Vec2) -> Vec2 {
    [-p.m_a * x[0], -p.m_a * x[1]]
}

/// eq. `phi_b_bounded`: m_b·x/|x|² beyond ℓ_b, M_b·x/|x| inside; φ_b(0) = 0 (no direction).
pub fn phi_b(p: &ModelParams, x: Vec2) -> Vec2 {
    let r2 = x[0] * x[0] + x[1] * x[1];
    let s = if r2 == 0.0 {
        0.0
    } else if r2 > p.l_b * p.l_b {
        p.m_b / r2
    } else {
        p.big_m_b / r2.sqrt()
    };
    [s * x[0], s * x[1]]
}

/// eq. `gaussian`: g(0) = 0, g(d) = exp(−1/d).
pub fn g(d: f64) -> f64 {
    if d == 0.0 {
        0.0
    } else {
        (-1.0 / d).exp()
    }
}

/// eq. `fyi`: the shepherd's repulsion on a sheep at relative position `x = x_i − y`.
///
/// γ1·x/|x|² beyond ℓ_y, γ2·x/|x|²·g(|x|) inside; zero at x = 0 since g(0) = 0.
pub fn f_y(p: &ModelParams, x: Vec2) -> Vec2 {
    let s = f_y_scale(p, x[0] * x[0] + x[1] * x[1]);
    [s * x[0], s * x[1]]
}

/// The scalar s(r²) with f_y = s·x; shared with the kernel so the law is written once.
#[inline]
pub(crate) fn f_y_scale(p: &ModelParams, r2: f64) -> f64 {
    if r2 > p.l_y * p.l_y {
        p.gamma1 / r2
    } else if r2 > 0.0 {
        p.gamma2 / r2 * (-1.0 / r2.sqrt()).exp()
    } else {
        0.0
    }
}

/// γ(x_T, y) of Theorem 2: γ1 when |x_T − y| > ℓ_y, γ2 otherwise.
pub fn gamma_of(p: &ModelParams, dist: f64) -> f64 {
    if dist > p.l_y {
        p.gamma1
    } else {
        p.gamma2
    }
}
