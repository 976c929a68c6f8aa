//! The pair loop with AVX-512, tiled: sheep in blocks of eight, and a block pair (I, J) visited
//! as eight lane rotations of J against I, so that each instruction works on eight pairs and
//! both sides of every pair accumulate in full vectors. Row sums stay in registers for a
//! whole pass over J (no horizontal sums, no short per-row loops whose exits mispredict);
//! J's share goes to one scratch vector per rotation, unrotated once at the end.
//! There is no divider: with q ≈ 1/|x| from the hardware estimate (`vrsqrt14pd`, 14 bits)
//! refined by one fourth-order correction (full precision), 1/max(|x|², ℓ_b|x|) =
//! q·min(q, 1/ℓ_b), so φ_b/m_b needs two more multiplies; m_b is applied once per sheep.

use std::arch::x86_64::*;
use std::cell::RefCell;

/// Lanes per block.
const W: usize = 8;

/// One vector of scratch, cache-line aligned: a 64-byte load that straddles two lines
/// costs two, and a plain `Vec<f64>` is only 16-byte aligned.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Line([f64; W]);

/// Safe entry: only installed by `choose_kernel` after detecting AVX-512F. The whole loop
/// is the split loop's machinery with one chunk, run on the calling thread.
pub(super) fn pair_forces(
    xs: &[f64],
    ys: &[f64],
    fx: &mut [f64],
    fy: &mut [f64],
    l_b: f64,
    m_b: f64,
) {
    split(xs, ys, fx, fy, (l_b, m_b), 1, &|k, job| {
        (0..k).for_each(job)
    });
}

struct Consts {
    inv_l_b: __m512d,
    half: __m512d,
    one: __m512d,
    c2: __m512d,
    c3: __m512d,
    tiny: __m512d,
}

impl Consts {
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn new(l_b: f64) -> Self {
        Consts {
            inv_l_b: _mm512_set1_pd(1.0 / l_b),
            half: _mm512_set1_pd(0.5),
            one: _mm512_set1_pd(1.0),
            c2: _mm512_set1_pd(0.375),
            c3: _mm512_set1_pd(0.3125),
            tiny: _mm512_set1_pd(1e-300),
        }
    }
}

/// Lane `l` of rotation `r` of a block holds lane (l + r) mod 8.
#[inline]
#[target_feature(enable = "avx512f")]
fn rotation(r: usize) -> __m512i {
    let idx: [i64; W] = std::array::from_fn(|l| ((l + r) % W) as i64);
    // SAFETY: reads the eight indices of a local array.
    unsafe { _mm512_loadu_epi64(idx.as_ptr()) }
}

/// Bit `l` set where lane l of block `b` is a sheep (the last block may be padded).
fn valid_lanes(b: usize, n: usize) -> u8 {
    let have = (n - b * W).min(W);
    (0xffu16 >> (W - have)) as u8
}

/// Scratch values per block: x and y rotations, then the x and y sums per rotation.
const BLOCK_SCRATCH: usize = 4 * W * W;
const RY: usize = W * W;
const SX: usize = 2 * W * W;
const SY: usize = 3 * W * W;

thread_local! {
    /// The caller's chunk bounds and per-chunk results of the split loop.
    static SPLIT_BUF: RefCell<(Vec<usize>, Vec<Line>)> =
        const { RefCell::new((Vec::new(), Vec::new())) };
    /// A thread's own copy of the rotated positions (for the evaluation `.0`) with its
    /// working sums beside them, block by block (rotated x, rotated y, then the rotations' x and y sums); the sums are zero
    /// between chunks.
    static SPLIT_LOCAL: RefCell<(u64, Vec<Line>)> = const { RefCell::new((0, Vec::new())) };
}

/// J blocks per tile of the split loop: 256 blocks of scratch are 512 KiB, well inside a
/// core's L2 cache.
const TILE: usize = 256;

/// Numbers the split loop's evaluations, so that a thread rotates the positions of each
/// once, on its first chunk of it.
static EVALUATION: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// [`super::pair_forces_chunked`] on AVX-512: the tiled loop with its block rows split
/// into chunks. A thread keeps the rotated positions beside its own working sums (the loop
/// runs 7 % slower on two separate buffers); chunk c sums
/// its J sides there, then leaves one vector pair per block (unrotated) in its result
/// lines, which are added in chunk order.
pub(super) fn pair_forces_chunked(
    xs: &[f64],
    ys: &[f64],
    fx: &mut [f64],
    fy: &mut [f64],
    l_b: f64,
    m_b: f64,
    run: super::RunChunks<'_>,
) {
    split(xs, ys, fx, fy, (l_b, m_b), super::chunks(xs.len()), run);
}

/// The pair loop in `k` chunks of block rows, run by `run`.
fn split(
    xs: &[f64],
    ys: &[f64],
    fx: &mut [f64],
    fy: &mut [f64],
    (l_b, m_b): (f64, f64),
    k: usize,
    run: super::RunChunks<'_>,
) {
    assert!(std::arch::is_x86_feature_detected!("avx512f"));
    let n = xs.len();
    assert!(ys.len() == n && fx.len() == n && fy.len() == n);
    if n < 2 {
        return;
    }
    let nb = n.div_ceil(W);
    let eval = EVALUATION.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    SPLIT_BUF.with_borrow_mut(|(bounds, out)| {
        super::plan(nb, k, bounds);
        out.resize(k * nb * 2, Line([0.0; W]));
        let out_at = super::Shared(out.as_mut_ptr().cast::<f64>());
        let bounds = &*bounds;
        run(k, &|c| {
            SPLIT_LOCAL.with_borrow_mut(|(seen, local)| {
                // The scratch, then two lines of row sums per block row.
                let lines = nb * BLOCK_SCRATCH / W;
                if local.len() < lines + 2 * nb {
                    // Afresh: the old row sums would land in the new working sums.
                    local.clear();
                    local.resize(lines + 2 * nb, Line([0.0; W]));
                    *seen = 0;
                }
                let base = local.as_mut_ptr().cast::<f64>();
                // SAFETY: `local` holds lines + 2·nb lines.
                let rowsum = unsafe { base.add(lines * W) };
                // SAFETY: AVX-512F is available; `local` holds nb blocks of scratch;
                // chunk c alone writes its result lines out[2·nb·c ..][..2·nb].
                unsafe {
                    if *seen != eval {
                        rotations(xs, ys, base);
                        *seen = eval;
                    }
                    let out = { out_at }.0.add(c * nb * 2 * W);
                    chunk_rows(n, (bounds[c], bounds[c + 1]), l_b, base, rowsum, out)
                }
            })
        });
        // SAFETY: AVX-512F is available; masked loads and stores touch only sheep.
        unsafe { reduce(n, k, bounds, out.as_ptr().cast(), m_b, fx, fy) };
    })
}

/// Rotations of every block's positions into the scratch at `base` (the sums untouched).
///
/// # Safety
/// AVX-512F must be available; `base` must hold ⌈n/8⌉·256 f64, 64-byte aligned.
#[target_feature(enable = "avx512f")]
unsafe fn rotations(xs: &[f64], ys: &[f64], base: *mut f64) {
    let n = xs.len();
    // SAFETY: as documented; masked loads touch only sheep.
    unsafe {
        for b in 0..n.div_ceil(W) {
            let m = valid_lanes(b, n);
            let x = _mm512_maskz_loadu_pd(m, xs.as_ptr().add(b * W));
            let y = _mm512_maskz_loadu_pd(m, ys.as_ptr().add(b * W));
            let p = base.add(b * BLOCK_SCRATCH);
            for r in 0..W {
                let idx = rotation(r);
                _mm512_store_pd(p.add(8 * r), _mm512_permutexvar_pd(idx, x));
                _mm512_store_pd(p.add(RY + 8 * r), _mm512_permutexvar_pd(idx, y));
            }
        }
    }
}

/// Block rows `rows.0..rows.1` against every later block, the J sides into the sums of
/// the scratch at `base` (zero on entry and on exit), then each touched block's sums
/// unrotated into `out` (x then y, one vector each per block).
///
/// # Safety
/// AVX-512F must be available; `base` must hold ⌈n/8⌉·256 f64 (positions rotated),
/// `rowsum` 16 per row of the chunk and `out` ⌈n/8⌉·16, all 64-byte aligned.
#[target_feature(enable = "avx512f")]
unsafe fn chunk_rows(
    n: usize,
    rows: (usize, usize),
    l_b: f64,
    base: *mut f64,
    rowsum: *mut f64,
    out: *mut f64,
) {
    let nb = n.div_ceil(W);
    let c = Consts::new(l_b);
    let last_valid = valid_lanes(nb - 1, n);
    // SAFETY: as documented; every pointer is a whole vector inside its buffer.
    unsafe {
        // J blocks in tiles of TILE, each swept by every row of the chunk before the next:
        // a tile's scratch stays in the core's cache, where a whole row's (2 KiB per
        // block) would not from N ≈ 8 000. Row bi's sums go to `rowsum` between tiles.
        // Every sum still receives its terms in the untiled order (row bi: its own block,
        // then bj ascending; block bj: rows ascending), so tiling changes no bit.
        let mut t0 = rows.0;
        while t0 < nb {
            let t1 = (t0 + TILE).min(nb);
            for bi in rows.0..rows.1.min(t1) {
                let pi = base.add(bi * BLOCK_SCRATCH);
                let (xi, yi) = (_mm512_load_pd(pi), _mm512_load_pd(pi.add(RY)));
                let acc = rowsum.add(2 * W * (bi - rows.0));
                let first = bi >= t0;
                let (mut ax, mut ay) = if first {
                    (_mm512_setzero_pd(), _mm512_setzero_pd())
                } else {
                    (_mm512_load_pd(acc), _mm512_load_pd(acc.add(W)))
                };
                if first {
                    let vi = valid_lanes(bi, n);
                    for r in 1..=W / 2 {
                        let half = if r == W / 2 { 0x0f } else { 0xff };
                        let mask = vi & vi.rotate_right(r as u32) & half;
                        let q = pi.add(8 * r);
                        meet(&c, q, q.add(SX), mask, xi, yi, &mut ax, &mut ay);
                    }
                }
                for bj in (bi + 1).max(t0)..t1 {
                    let vj = if bj + 1 == nb { last_valid } else { 0xff };
                    let p = base.add(bj * BLOCK_SCRATCH);
                    for r in 0..W {
                        let mask = vj.rotate_right(r as u32);
                        let q = p.add(8 * r);
                        meet(&c, q, q.add(SX), mask, xi, yi, &mut ax, &mut ay);
                    }
                }
                _mm512_store_pd(acc, ax);
                _mm512_store_pd(acc.add(W), ay);
            }
            t0 = t1;
        }
        for bi in rows.0..rows.1 {
            let pi = base.add(bi * BLOCK_SCRATCH);
            let acc = rowsum.add(2 * W * (bi - rows.0));
            let (ax, ay) = (_mm512_load_pd(acc), _mm512_load_pd(acc.add(W)));
            let (qx, qy) = (pi.add(SX), pi.add(SY));
            _mm512_store_pd(qx, _mm512_add_pd(_mm512_load_pd(qx), ax));
            _mm512_store_pd(qy, _mm512_add_pd(_mm512_load_pd(qy), ay));
        }
        let zero = _mm512_setzero_pd();
        for b in rows.0..nb {
            let p = base.add(b * BLOCK_SCRATCH);
            let (mut tx, mut ty) = (zero, zero);
            for r in 0..W {
                let back = rotation((W - r) % W);
                let (qx, qy) = (p.add(SX + 8 * r), p.add(SY + 8 * r));
                tx = _mm512_add_pd(tx, _mm512_permutexvar_pd(back, _mm512_load_pd(qx)));
                ty = _mm512_add_pd(ty, _mm512_permutexvar_pd(back, _mm512_load_pd(qy)));
                _mm512_store_pd(qx, zero);
                _mm512_store_pd(qy, zero);
            }
            _mm512_store_pd(out.add(b * 2 * W), tx);
            _mm512_store_pd(out.add(b * 2 * W + W), ty);
        }
    }
}

/// Adds m_b times the chunks' results, in chunk order, into (fx, fy).
///
/// # Safety
/// AVX-512F must be available; `out` must hold the k chunks' result lines, as written by
/// [`chunk_rows`] for blocks from each chunk's first row on.
#[target_feature(enable = "avx512f")]
unsafe fn reduce(
    n: usize,
    k: usize,
    bounds: &[usize],
    out: *const f64,
    m_b: f64,
    fx: &mut [f64],
    fy: &mut [f64],
) {
    let nb = n.div_ceil(W);
    let mb = _mm512_set1_pd(m_b);
    // SAFETY: as documented; masked loads and stores touch only sheep.
    unsafe {
        for b in 0..nb {
            // From the first chunk's sums (not 0 + them: a −0 would turn +0).
            let o = out.add(b * 2 * W);
            let (mut tx, mut ty) = (_mm512_load_pd(o), _mm512_load_pd(o.add(W)));
            for c in (1..k).take_while(|&c| bounds[c] <= b) {
                let o = out.add(c * nb * 2 * W + b * 2 * W);
                tx = _mm512_add_pd(tx, _mm512_load_pd(o));
                ty = _mm512_add_pd(ty, _mm512_load_pd(o.add(W)));
            }
            let m = valid_lanes(b, n);
            let (px, py) = (fx.as_mut_ptr().add(b * W), fy.as_mut_ptr().add(b * W));
            let gx = _mm512_fmadd_pd(mb, tx, _mm512_maskz_loadu_pd(m, px));
            let gy = _mm512_fmadd_pd(mb, ty, _mm512_maskz_loadu_pd(m, py));
            _mm512_mask_storeu_pd(px, m, gx);
            _mm512_mask_storeu_pd(py, m, gy);
        }
    }
}

/// w_i = Σ_{j≠i} (φ_b − m_a)(x_i − x_j) for one sheep, eight j per instruction.
pub(super) fn interaction_on(
    xs: &[f64],
    ys: &[f64],
    i: usize,
    l_b: f64,
    m_b: f64,
    m_a: f64,
) -> [f64; 2] {
    assert!(std::arch::is_x86_feature_detected!("avx512f"));
    assert!(ys.len() == xs.len() && i < xs.len());
    // SAFETY: the CPU has AVX-512F (checked above and at selection).
    unsafe { row(xs, ys, i, l_b, m_b, m_a) }
}

#[target_feature(enable = "avx512f")]
unsafe fn row(xs: &[f64], ys: &[f64], i: usize, l_b: f64, m_b: f64, m_a: f64) -> [f64; 2] {
    let n = xs.len();
    let c = Consts::new(l_b);
    let (xi, yi) = (_mm512_set1_pd(xs[i]), _mm512_set1_pd(ys[i]));
    let (mut sx, mut sy) = (_mm512_setzero_pd(), _mm512_setzero_pd());
    let (mut dxs, mut dys) = (_mm512_setzero_pd(), _mm512_setzero_pd());
    let mut j = 0;
    while j < n {
        let rem = n - j;
        let mut mask: __mmask8 = if rem >= W { 0xff } else { (1u8 << rem) - 1 };
        if (j..j + W).contains(&i) {
            mask &= !(1u8 << (i - j));
        }
        // SAFETY: masked loads touch only indices j..min(j + 8, n).
        let (xj, yj) = unsafe {
            (
                _mm512_maskz_loadu_pd(mask, xs.as_ptr().add(j)),
                _mm512_maskz_loadu_pd(mask, ys.as_ptr().add(j)),
            )
        };
        let (s, dx, dy) = scale(&c, mask, xi, yi, xj, yj);
        sx = _mm512_fmadd_pd(s, dx, sx);
        sy = _mm512_fmadd_pd(s, dy, sy);
        dxs = _mm512_mask_add_pd(dxs, mask, dxs, dx);
        dys = _mm512_mask_add_pd(dys, mask, dys, dy);
        j += W;
    }
    let (sx, sy) = (_mm512_reduce_add_pd(sx), _mm512_reduce_add_pd(sy));
    let (dx, dy) = (_mm512_reduce_add_pd(dxs), _mm512_reduce_add_pd(dys));
    [m_b * sx - m_a * dx, m_b * sy - m_a * dy]
}

/// The smallest squared distance of the pairs (i, j > i) with i in `rows`, eight pairs
/// per instruction.
pub(super) fn min_r2_rows(xs: &[f64], ys: &[f64], rows: std::ops::Range<usize>) -> f64 {
    assert!(std::arch::is_x86_feature_detected!("avx512f"));
    assert!(xs.len() == ys.len() && rows.end <= xs.len());
    // SAFETY: the CPU has AVX-512F (checked above and at selection).
    unsafe { min_r2(xs, ys, rows) }
}

#[target_feature(enable = "avx512f")]
unsafe fn min_r2(xs: &[f64], ys: &[f64], rows: std::ops::Range<usize>) -> f64 {
    let n = xs.len();
    let mut best = _mm512_set1_pd(f64::INFINITY);
    for i in rows {
        let (xi, yi) = (_mm512_set1_pd(xs[i]), _mm512_set1_pd(ys[i]));
        let mut j = i + 1;
        while j < n {
            let rem = n - j;
            let mask: __mmask8 = if rem >= W { 0xff } else { (1u8 << rem) - 1 };
            // SAFETY: masked loads touch only indices j..min(j + 8, n).
            let (xj, yj) = unsafe {
                (
                    _mm512_maskz_loadu_pd(mask, xs.as_ptr().add(j)),
                    _mm512_maskz_loadu_pd(mask, ys.as_ptr().add(j)),
                )
            };
            let (dx, dy) = (_mm512_sub_pd(xi, xj), _mm512_sub_pd(yi, yj));
            let r2 = _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy));
            best = _mm512_mask_min_pd(best, mask, best, r2);
            j += W;
        }
    }
    _mm512_reduce_min_pd(best)
}

/// One rotation of a block pair: the eight pairs of the I lanes (xi, yi) with the J
/// rotation whose positions sit at `p` (x at p, y at p + 64) and whose sums sit at `q`
/// (x at q, y at q + 64); the I side adds into (ax, ay), the J side into those sums.
///
/// # Safety
/// AVX-512F must be enabled, and `p`, `q` must be rotation r of a block's positions and
/// sums, as in [`chunk_rows`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn meet(
    c: &Consts,
    p: *const f64,
    q: *mut f64,
    mask: __mmask8,
    xi: __m512d,
    yi: __m512d,
    ax: &mut __m512d,
    ay: &mut __m512d,
) {
    // SAFETY: as documented; every access is one aligned vector of that share.
    unsafe {
        let (xj, yj) = (_mm512_load_pd(p), _mm512_load_pd(p.add(RY)));
        let (s, dx, dy) = scale(c, mask, xi, yi, xj, yj);
        *ax = _mm512_fmadd_pd(s, dx, *ax);
        *ay = _mm512_fmadd_pd(s, dy, *ay);
        let (qx, qy) = (q, q.add(RY));
        _mm512_store_pd(qx, _mm512_fnmadd_pd(s, dx, _mm512_load_pd(qx)));
        _mm512_store_pd(qy, _mm512_fnmadd_pd(s, dy, _mm512_load_pd(qy)));
    }
}

/// φ_b(x_i − x_j)/m_b = s·(dx, dy) for eight pairs; s is zero outside `mask`. The tiny
/// floor makes coincident sheep give s·0 = 0 instead of NaN.
#[inline(always)]
fn scale(
    c: &Consts,
    mask: __mmask8,
    xi: __m512d,
    yi: __m512d,
    xj: __m512d,
    yj: __m512d,
) -> (__m512d, __m512d, __m512d) {
    // SAFETY: only reached from `chunk_rows` and `row`, which run with AVX-512F enabled.
    unsafe {
        let dx = _mm512_sub_pd(xi, xj);
        let dy = _mm512_sub_pd(yi, yj);
        let r2 = _mm512_fmadd_pd(dx, dx, _mm512_fmadd_pd(dy, dy, c.tiny));
        // One fourth-order correction of the 14-bit estimate q₀: with e = 1 − r²q₀²,
        // 1/r = q₀(1 − e)^{−1/2} = q₀(1 + e/2 + 3e²/8 + 5e³/16 + O(e⁴)), |e⁴| < 2⁻⁵².
        let q0 = _mm512_rsqrt14_pd(r2);
        let e = _mm512_fnmadd_pd(_mm512_mul_pd(r2, q0), q0, c.one);
        // Evaluated as q₀ + (q₀e)·(1/2 + e·(3/8 + 5e/16)): q₀e and the inner factor in
        // parallel, so the dependency chain is one multiply shorter than Horner's.
        let q0e = _mm512_mul_pd(q0, e);
        let w = _mm512_fmadd_pd(e, _mm512_fmadd_pd(c.c3, e, c.c2), c.half);
        let q = _mm512_fmadd_pd(q0e, w, q0);
        let s = _mm512_maskz_mul_pd(mask, q, _mm512_min_pd(q, c.inv_l_b));
        (s, dx, dy)
    }
}
