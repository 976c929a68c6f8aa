//! The pair loop with AVX2 (every x86-64 CPU of the last decade without AVX-512): the portable
//! loop four pairs per instruction, with the same operations in the same order, so its results
//! are the portable loop's bits (tested). Row i meets j > i four at a time, the j sides are
//! subtracted from f_j as i ascends, and lane l of row i's sum takes the pairs j = i + 1 + l +
//! 4c, c ascending, as the portable loop's four-lane sums do. φ_b needs a square root and a
//! division per pair, which bound the loop (divider throughput); a reciprocal-square-root
//! estimate with a correction, as AVX-512 does, is slower here because its chain of dependent
//! operations is longer than the cores can overlap, and it would give other bits.

use std::arch::x86_64::*;

/// Lanes per instruction.
const W: usize = 4;

/// Whether this CPU runs the kernel.
pub(super) fn available() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

/// [`super::portable_rows`] with AVX2: the pairs (i, j > i) for i in `rows`, added into
/// `fx, fy` (full length).
pub(super) fn rows(
    xs: &[f64],
    ys: &[f64],
    fx: &mut [f64],
    fy: &mut [f64],
    rows: std::ops::Range<usize>,
    l_b: f64,
    m_b: f64,
) {
    let n = xs.len();
    assert!(available());
    assert!(ys.len() == n && fx.len() == n && fy.len() == n && rows.end <= n);
    // SAFETY: the CPU has AVX2 (checked above); the slices have length n.
    unsafe { rows_avx2(xs, ys, fx, fy, rows, l_b, m_b) }
}

/// The whole pair loop (what the dispatcher installs).
pub(super) fn pair_forces(
    xs: &[f64],
    ys: &[f64],
    fx: &mut [f64],
    fy: &mut [f64],
    l_b: f64,
    m_b: f64,
) {
    rows(xs, ys, fx, fy, 0..xs.len(), l_b, m_b)
}

/// Lane masks for a tail of 0 to 3 sheep (index = how many).
const TAIL: [[i64; W]; W] = [[0, 0, 0, 0], [-1, 0, 0, 0], [-1, -1, 0, 0], [-1, -1, -1, 0]];

#[target_feature(enable = "avx2")]
unsafe fn rows_avx2(
    xs: &[f64],
    ys: &[f64],
    fx: &mut [f64],
    fy: &mut [f64],
    rows: std::ops::Range<usize>,
    l_b: f64,
    m_b: f64,
) {
    let n = xs.len();
    let c = Consts {
        l_b: _mm256_set1_pd(l_b),
        m_b: _mm256_set1_pd(m_b),
        tiny: _mm256_set1_pd(1e-300),
    };
    let (px, py) = (xs.as_ptr(), ys.as_ptr());
    let (qx, qy) = (fx.as_mut_ptr(), fy.as_mut_ptr());
    // SAFETY: every load and store below is of indices j..j + 4 ≤ n, or masked to j..n.
    unsafe {
        for i in rows {
            let (xi, yi) = (_mm256_set1_pd(xs[i]), _mm256_set1_pd(ys[i]));
            let (mut ax, mut ay) = (_mm256_setzero_pd(), _mm256_setzero_pd());
            let mut j = i + 1;
            while j + W <= n {
                let (xj, yj) = (_mm256_loadu_pd(px.add(j)), _mm256_loadu_pd(py.add(j)));
                let (tx, ty) = force(&c, xi, yi, xj, yj);
                ax = _mm256_add_pd(ax, tx);
                ay = _mm256_add_pd(ay, ty);
                let (gx, gy) = (qx.add(j), qy.add(j));
                _mm256_storeu_pd(gx, _mm256_sub_pd(_mm256_loadu_pd(gx), tx));
                _mm256_storeu_pd(gy, _mm256_sub_pd(_mm256_loadu_pd(gy), ty));
                j += W;
            }
            if j < n {
                let m = _mm256_loadu_si256(TAIL[n - j].as_ptr().cast());
                let xj = _mm256_maskload_pd(px.add(j), m);
                let yj = _mm256_maskload_pd(py.add(j), m);
                let (tx, ty) = force(&c, xi, yi, xj, yj);
                // Lanes past the last sheep held zeros; their terms become +0, as the
                // portable loop's padding.
                let keep = _mm256_castsi256_pd(m);
                let (tx, ty) = (_mm256_and_pd(tx, keep), _mm256_and_pd(ty, keep));
                ax = _mm256_add_pd(ax, tx);
                ay = _mm256_add_pd(ay, ty);
                let (gx, gy) = (qx.add(j), qy.add(j));
                _mm256_maskstore_pd(gx, m, _mm256_sub_pd(_mm256_maskload_pd(gx, m), tx));
                _mm256_maskstore_pd(gy, m, _mm256_sub_pd(_mm256_maskload_pd(gy, m), ty));
            }
            // The portable loop's lane order: (l0 + l1) + (l2 + l3).
            let (lx, ly) = (lanes(ax), lanes(ay));
            fx[i] += (lx[0] + lx[1]) + (lx[2] + lx[3]);
            fy[i] += (ly[0] + ly[1]) + (ly[2] + ly[3]);
        }
    }
}

/// The smallest squared distance of the pairs (i, j > i) with i in `rows` (a minimum is
/// exact in any order: the portable loop's value).
pub(super) fn min_r2_rows(xs: &[f64], ys: &[f64], rows: std::ops::Range<usize>) -> f64 {
    assert!(available());
    assert!(xs.len() == ys.len() && rows.end <= xs.len());
    // SAFETY: the CPU has AVX2 (checked above).
    unsafe { min_r2(xs, ys, rows) }
}

#[target_feature(enable = "avx2")]
unsafe fn min_r2(xs: &[f64], ys: &[f64], rows: std::ops::Range<usize>) -> f64 {
    let n = xs.len();
    let mut best = _mm256_set1_pd(f64::INFINITY);
    let mut rest = f64::INFINITY;
    for i in rows {
        let (xi, yi) = (_mm256_set1_pd(xs[i]), _mm256_set1_pd(ys[i]));
        let mut j = i + 1;
        while j + W <= n {
            // SAFETY: indices j..j + 4 ≤ n.
            let (xj, yj) = unsafe {
                (
                    _mm256_loadu_pd(xs.as_ptr().add(j)),
                    _mm256_loadu_pd(ys.as_ptr().add(j)),
                )
            };
            let (dx, dy) = (_mm256_sub_pd(xi, xj), _mm256_sub_pd(yi, yj));
            let r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
            // r2 first: a NaN distance is passed over, as f64::min does.
            best = _mm256_min_pd(r2, best);
            j += W;
        }
        for k in j..n {
            let (dx, dy) = (xs[i] - xs[k], ys[i] - ys[k]);
            rest = rest.min(dx * dx + dy * dy);
        }
    }
    lanes(best).iter().fold(rest, |a, &b| a.min(b))
}

#[inline(always)]
fn lanes(v: __m256d) -> [f64; W] {
    let mut out = [0.0; W];
    // SAFETY: an unaligned store of four f64 into a local array; only reached from
    // `rows_avx2` and `min_r2`, which run with AVX2 enabled.
    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
    out
}

struct Consts {
    l_b: __m256d,
    m_b: __m256d,
    tiny: __m256d,
}

/// φ_b(x_i − x_j) for four pairs, as [`super::repulsion_scale`] computes it:
/// s = m_b / max(max(|x|², ℓ_b·|x|), 10⁻³⁰⁰), then (s·dx, s·dy). No fused multiply-add: the
/// portable loop rounds every product.
#[inline(always)]
fn force(c: &Consts, xi: __m256d, yi: __m256d, xj: __m256d, yj: __m256d) -> (__m256d, __m256d) {
    // SAFETY: only reached from `rows_avx2`, which runs with AVX2 enabled.
    unsafe {
        let dx = _mm256_sub_pd(xi, xj);
        let dy = _mm256_sub_pd(yi, yj);
        let r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
        let near = _mm256_mul_pd(c.l_b, _mm256_sqrt_pd(r2));
        let d = _mm256_max_pd(_mm256_max_pd(near, r2), c.tiny);
        let s = _mm256_div_pd(c.m_b, d);
        (_mm256_mul_pd(s, dx), _mm256_mul_pd(s, dy))
    }
}
