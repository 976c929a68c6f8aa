//! The swarm's right-hand side kernel (eq. `dot xi`): the hot loop of every run.
//!
//! State layout ([`Layout`]) is structure-of-arrays, `[x₁…x_N, y₁…y_N, shepherd_x, shepherd_y]`,
//! so the pair loop reads and writes unit-stride slices the compiler can vectorise.
//! Costs per evaluation: the attraction is O(N) through
//! Σ_{j≠i} −m_a(x_i − x_j) = −m_a(N·x_i − Σ_j x_j); the repulsion visits each pair once
//! (φ_b is odd, so f_ij = −f_ji); the shepherd term is O(N). Nothing allocates.

use super::forces::{f_y_scale, Vec2};
use super::ModelParams;

/// Lanes of the fixed-order sums; four f64 fill one AVX register or two SSE2 ones.
const LANES: usize = 4;
/// Pairs per block of the repulsion loop (two 512-byte stack buffers).
const BLOCK: usize = 64;

/// Where each quantity lives in the flat state vector of a swarm of `n` sheep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Number of sheep N.
    pub n: usize,
}

impl Layout {
    /// Length of the state vector, 2N + 2.
    pub fn len(&self) -> usize {
        2 * self.n + 2
    }

    /// Always false: a swarm has a shepherd.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Sheep x-coordinates.
    pub fn xs<'a>(&self, s: &'a [f64]) -> &'a [f64] {
        &s[..self.n]
    }

    /// Sheep y-coordinates.
    pub fn ys<'a>(&self, s: &'a [f64]) -> &'a [f64] {
        &s[self.n..2 * self.n]
    }

    /// Position of sheep `i`.
    pub fn sheep(&self, s: &[f64], i: usize) -> Vec2 {
        [s[i], s[self.n + i]]
    }

    /// Position of the shepherd y.
    pub fn shepherd(&self, s: &[f64]) -> Vec2 {
        [s[2 * self.n], s[2 * self.n + 1]]
    }

    /// Overwrite the shepherd's position.
    pub fn set_shepherd(&self, s: &mut [f64], y: Vec2) {
        s[2 * self.n] = y[0];
        s[2 * self.n + 1] = y[1];
    }

    /// Pack sheep positions and the shepherd into a state vector.
    pub fn pack(&self, sheep: &[Vec2], shepherd: Vec2) -> Vec<f64> {
        assert_eq!(sheep.len(), self.n, "sheep count does not match the layout");
        let mut s = vec![0.0; self.len()];
        for (i, p) in sheep.iter().enumerate() {
            s[i] = p[0];
            s[self.n + i] = p[1];
        }
        self.set_shepherd(&mut s, shepherd);
        s
    }
}

/// The sheep dynamics of Section II for a fixed swarm size.
#[derive(Debug, Clone)]
pub struct Swarm {
    /// Model constants.
    pub params: ModelParams,
    /// State layout.
    pub layout: Layout,
}

/// s(r²) with φ_b(x) = s·x (eq. `phi_b_bounded`), in one branch-free expression:
/// s = m_b / max(|x|², ℓ_b·|x|) is m_b/|x|² beyond ℓ_b and m_b/(ℓ_b·|x|) = M_b/|x| inside
/// (eq. `MB=`), so both cases, and continuity at ℓ_b, come from the same formula and the
/// pair loop vectorises. The floor on the denominator makes φ_b(0) = 0 (0·finite) instead of
/// NaN: coincident sheep have no direction to push; the collision event reports them.
#[inline(always)]
fn repulsion_scale(r2: f64, l_b: f64, m_b: f64) -> f64 {
    m_b / r2.max(l_b * r2.sqrt()).max(1e-300)
}

impl Swarm {
    /// A swarm of `n` sheep with constants `params`.
    pub fn new(params: ModelParams, n: usize) -> Self {
        Swarm {
            params,
            layout: Layout { n },
        }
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
        kernel()(xs, ys, fx, fy, p.l_b, p.m_b);
    }

    /// w_i = f_ai + f_bi for one sheep (eq. `wt` for i = T), in O(N).
    pub fn interaction_on(&self, xs: &[f64], ys: &[f64], i: usize) -> Vec2 {
        let p = &self.params;
        let (xi, yi) = (xs[i], ys[i]);
        let (mut wx, mut wy) = (0.0, 0.0);
        for (j, (&xj, &yj)) in xs.iter().zip(ys).enumerate() {
            if j == i {
                continue;
            }
            let (dx, dy) = (xi - xj, yi - yj);
            let s = repulsion_scale(dx * dx + dy * dy, p.l_b, p.m_b) - p.m_a;
            wx += s * dx;
            wy += s * dy;
        }
        [wx, wy]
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

    /// The sheep velocities ẋ_i (eq. `dot xi`) for shepherd position `y`, into `dxs, dys`.
    pub fn sheep_velocity(&self, state: &[f64], y: Vec2, dxs: &mut [f64], dys: &mut [f64]) {
        let (xs, ys) = (self.layout.xs(state), self.layout.ys(state));
        self.interactions(xs, ys, dxs, dys);
        self.add_shepherd(xs, ys, y, dxs, dys);
    }
}

/// The pair loop: adds Σ_{j≠i} φ_b(x_i − x_j) to (fx, fy), each pair visited once.
type PairKernel = fn(&[f64], &[f64], &mut [f64], &mut [f64], f64, f64);

static KERNEL: std::sync::OnceLock<(&'static str, PairKernel)> = std::sync::OnceLock::new();

/// Which pair kernel this CPU runs: `avx512` where the CPU has AVX-512F, else `portable`
/// (`SHEPHERD_KERNEL=portable` forces the portable one). They agree to a few ulps; each is
/// deterministic.
pub fn kernel_name() -> &'static str {
    KERNEL.get_or_init(choose_kernel).0
}

fn choose_kernel() -> (&'static str, PairKernel) {
    let forced_portable = std::env::var("SHEPHERD_KERNEL").is_ok_and(|v| v == "portable");
    #[cfg(target_arch = "x86_64")]
    if !forced_portable && std::arch::is_x86_feature_detected!("avx512f") {
        return ("avx512", avx512::pair_forces);
    }
    let _ = forced_portable;
    ("portable", pair_forces_portable)
}

#[inline]
fn kernel() -> PairKernel {
    KERNEL.get_or_init(choose_kernel).1
}

/// The portable pair loop, written so that the compiler vectorises it for any target.
pub fn pair_forces_portable(
    xs: &[f64],
    ys: &[f64],
    fx: &mut [f64],
    fy: &mut [f64],
    l_b: f64,
    m_b: f64,
) {
    let n = xs.len();
    // Per sheep i, the pairs (i, j > i) in blocks: a map that the compiler vectorises
    // (forces, scattered into f_j) writes f_ij to stack buffers, then a fixed 4-lane sum
    // adds them into f_i. A running sum inside the map would serialise it.
    let mut px = [0.0f64; BLOCK];
    let mut py = [0.0f64; BLOCK];
    for i in 0..n {
        let (xi, yi) = (xs[i], ys[i]);
        let (fx_head, fx_tail) = fx.split_at_mut(i + 1);
        let (fy_head, fy_tail) = fy.split_at_mut(i + 1);
        let mut acc = [0.0f64; 2 * LANES];
        for (((xc, yc), fxc), fyc) in xs[i + 1..]
            .chunks(BLOCK)
            .zip(ys[i + 1..].chunks(BLOCK))
            .zip(fx_tail.chunks_mut(BLOCK))
            .zip(fy_tail.chunks_mut(BLOCK))
        {
            let m = xc.len().min(yc.len()).min(fxc.len()).min(fyc.len());
            for k in 0..m {
                let dx = xi - xc[k];
                let dy = yi - yc[k];
                let s = repulsion_scale(dx * dx + dy * dy, l_b, m_b);
                px[k] = s * dx;
                py[k] = s * dy;
                fxc[k] -= s * dx;
                fyc[k] -= s * dy;
            }
            let used = m.div_ceil(LANES) * LANES;
            px[m..used].fill(0.0);
            py[m..used].fill(0.0);
            for c in 0..used / LANES {
                for l in 0..LANES {
                    acc[l] += px[LANES * c + l];
                    acc[LANES + l] += py[LANES * c + l];
                }
            }
        }
        fx_head[i] += (acc[0] + acc[1]) + (acc[2] + acc[3]);
        fy_head[i] += (acc[4] + acc[5]) + (acc[6] + acc[7]);
    }
}

/// The pair loop with AVX-512: eight pairs per instruction, two rows at a time, and no
/// divider. With q ≈ 1/|x| from the hardware estimate (`vrsqrt14pd`, 14 bits) refined by one
/// fourth-order correction (full precision), 1/max(|x|², ℓ_b|x|) = min(q², q/ℓ_b), so
/// s = q·min(m_b·q, M_b) is [`repulsion_scale`] without its division and square root.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    /// Safe entry: only installed by `choose_kernel` after detecting AVX-512F.
    pub(super) fn pair_forces(
        xs: &[f64],
        ys: &[f64],
        fx: &mut [f64],
        fy: &mut [f64],
        l_b: f64,
        m_b: f64,
    ) {
        assert!(std::arch::is_x86_feature_detected!("avx512f"));
        // SAFETY: the CPU has AVX-512F (checked above and at selection).
        unsafe { pair_forces_avx512(xs, ys, fx, fy, l_b, m_b) }
    }

    #[target_feature(enable = "avx512f")]
    unsafe fn pair_forces_avx512(
        xs: &[f64],
        ys: &[f64],
        fx: &mut [f64],
        fy: &mut [f64],
        l_b: f64,
        m_b: f64,
    ) {
        let n = xs.len();
        assert!(ys.len() == n && fx.len() == n && fy.len() == n);
        let c = Consts {
            m_b: _mm512_set1_pd(m_b),
            big_m_b: _mm512_set1_pd(m_b / l_b),
            half: _mm512_set1_pd(0.5),
            one: _mm512_set1_pd(1.0),
            c2: _mm512_set1_pd(0.375),
            c3: _mm512_set1_pd(0.3125),
            tiny: _mm512_set1_pd(1e-300),
        };
        // Two rows i, i+1 at a time share the loads of x_j and the update of f_j.
        let mut i = 0;
        while i + 1 < n {
            let (x0, y0, x1, y1) = (xs[i], ys[i], xs[i + 1], ys[i + 1]);
            let (dx, dy) = (x0 - x1, y0 - y1);
            let s01 = super::repulsion_scale(dx * dx + dy * dy, l_b, m_b);
            fx[i] += s01 * dx;
            fy[i] += s01 * dy;
            fx[i + 1] -= s01 * dx;
            fy[i + 1] -= s01 * dy;
            let (xi0, yi0) = (_mm512_set1_pd(x0), _mm512_set1_pd(y0));
            let (xi1, yi1) = (_mm512_set1_pd(x1), _mm512_set1_pd(y1));
            let (mut ax0, mut ay0) = (_mm512_setzero_pd(), _mm512_setzero_pd());
            let (mut ax1, mut ay1) = (_mm512_setzero_pd(), _mm512_setzero_pd());
            let mut j = i + 2;
            while j < n {
                let rem = n - j;
                let mask: __mmask8 = if rem >= 8 { 0xff } else { (1u8 << rem) - 1 };
                // SAFETY: masked loads and stores touch only indices j..min(j + 8, n).
                unsafe {
                    let xj = _mm512_maskz_loadu_pd(mask, xs.as_ptr().add(j));
                    let yj = _mm512_maskz_loadu_pd(mask, ys.as_ptr().add(j));
                    let (sx0, sy0) = pair(&c, mask, xi0, yi0, xj, yj);
                    let (sx1, sy1) = pair(&c, mask, xi1, yi1, xj, yj);
                    ax0 = _mm512_add_pd(ax0, sx0);
                    ay0 = _mm512_add_pd(ay0, sy0);
                    ax1 = _mm512_add_pd(ax1, sx1);
                    ay1 = _mm512_add_pd(ay1, sy1);
                    let fxj = _mm512_maskz_loadu_pd(mask, fx.as_ptr().add(j));
                    let fyj = _mm512_maskz_loadu_pd(mask, fy.as_ptr().add(j));
                    let fxj = _mm512_sub_pd(_mm512_sub_pd(fxj, sx0), sx1);
                    let fyj = _mm512_sub_pd(_mm512_sub_pd(fyj, sy0), sy1);
                    _mm512_mask_storeu_pd(fx.as_mut_ptr().add(j), mask, fxj);
                    _mm512_mask_storeu_pd(fy.as_mut_ptr().add(j), mask, fyj);
                }
                j += 8;
            }
            fx[i] += _mm512_reduce_add_pd(ax0);
            fy[i] += _mm512_reduce_add_pd(ay0);
            fx[i + 1] += _mm512_reduce_add_pd(ax1);
            fy[i + 1] += _mm512_reduce_add_pd(ay1);
            i += 2;
        }
    }

    struct Consts {
        m_b: __m512d,
        big_m_b: __m512d,
        half: __m512d,
        one: __m512d,
        c2: __m512d,
        c3: __m512d,
        tiny: __m512d,
    }

    /// φ_b(x_i − x_j) for eight j (zero outside `mask`).
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn pair(
        c: &Consts,
        mask: __mmask8,
        xi: __m512d,
        yi: __m512d,
        xj: __m512d,
        yj: __m512d,
    ) -> (__m512d, __m512d) {
        let dx = _mm512_sub_pd(xi, xj);
        let dy = _mm512_sub_pd(yi, yj);
        let r2 = _mm512_max_pd(_mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy)), c.tiny);
        // One fourth-order correction of the 14-bit estimate q₀: with e = 1 − r²q₀²,
        // 1/r = q₀(1 − e)^{−1/2} = q₀(1 + e/2 + 3e²/8 + 5e³/16 + O(e⁴)), |e⁴| < 2⁻⁵⁶.
        let q0 = _mm512_rsqrt14_pd(r2);
        let e = _mm512_fnmadd_pd(_mm512_mul_pd(r2, q0), q0, c.one);
        let poly = _mm512_fmadd_pd(_mm512_fmadd_pd(c.c3, e, c.c2), e, c.half);
        let q = _mm512_fmadd_pd(_mm512_mul_pd(q0, poly), e, q0);
        // s = min(m_b·q², M_b·q) = q·min(m_b·q, M_b).
        let s = _mm512_mul_pd(q, _mm512_min_pd(_mm512_mul_pd(c.m_b, q), c.big_m_b));
        (
            _mm512_maskz_mul_pd(mask, s, dx),
            _mm512_maskz_mul_pd(mask, s, dy),
        )
    }
}

/// The smallest pairwise distance between sheep, min_{i≠j} |x_i − x_j| (∞ for one sheep).
pub fn min_pair_distance(xs: &[f64], ys: &[f64]) -> f64 {
    let n = xs.len();
    let mut best = [f64::INFINITY; LANES];
    let mut rest = f64::INFINITY;
    for i in 0..n {
        let (xi, yi) = (xs[i], ys[i]);
        let (xj, yj) = (&xs[i + 1..], &ys[i + 1..]);
        let body = xj.len() / LANES * LANES;
        for (xc, yc) in xj[..body]
            .chunks_exact(LANES)
            .zip(yj[..body].chunks_exact(LANES))
        {
            for l in 0..LANES {
                let (dx, dy) = (xi - xc[l], yi - yc[l]);
                best[l] = best[l].min(dx * dx + dy * dy);
            }
        }
        for k in body..xj.len() {
            let (dx, dy) = (xi - xj[k], yi - yj[k]);
            rest = rest.min(dx * dx + dy * dy);
        }
    }
    best.iter().fold(rest, |a, &b| a.min(b)).sqrt()
}
