//! The swarm's right-hand side kernel (eq. `dot xi`): the hot loop of every run.
//!
//! State layout ([`Layout`]) is structure-of-arrays, `[x₁…x_N, y₁…y_N, shepherd_x, shepherd_y]`,
//! so the pair loop reads and writes unit-stride slices the compiler can vectorise.
//! Costs per evaluation: the attraction is O(N) through
//! Σ_{j≠i} −m_a(x_i − x_j) = −m_a(N·x_i − Σ_j x_j); the repulsion visits each pair once
//! (φ_b is odd, so f_ij = −f_ji); the shepherd term is O(N). Nothing allocates.

use super::forces::{f_y_scale, Vec2};
use super::team::{self, Team};
use super::ModelParams;

/// Lanes of the fixed-order sums; four f64 fill one AVX register or two SSE2 ones.
const LANES: usize = 4;
/// Pairs per block of the repulsion loop (two 512-byte stack buffers).
const BLOCK: usize = 64;

/// Swarms from this size on split the pair loop into a fixed list of chunks ([`chunks`]),
/// which a [`Team`] of threads may share; below it the loop runs whole. The split sums in
/// another order, so the size, never the number of threads, decides which loop a run gets:
/// its results are the same bits on one thread or many. Measured (benches/rhs.rs, two
/// threads against the whole loop): 1.05× at N = 200, 1.28× at 300, 1.39× at 512, 1.63× at
/// 1 024, 1.77× at 2 000; on one thread the split loop costs 6–10 % more below N = 2 000, which
/// a sweep (one thread per run) pays from here on.
pub const CHUNKED_FROM: usize = 512;

/// Chunks of the split pair loop for `n` sheep, a function of `n` only: 8, and 16 from 8 192
/// sheep on. Each chunk ends with a pass over the blocks it touched (about 1 % of its work at
/// N = 2 000), so fewer is faster on one thread; 8 keep up to 8 threads busy, and on two
/// threads 16 win at N = 10 000 (2.0× against the whole loop, 8: 1.76×).
pub fn chunks(n: usize) -> usize {
    if n < 8192 {
        8
    } else {
        16
    }
}

/// Boundaries of `k` chunks over `units` rows of a triangular loop (row u does `units − u`
/// units of work), so that the chunks do about equal work: chunk c is rows
/// `bounds[c]..bounds[c + 1]`.
fn plan(units: usize, k: usize, bounds: &mut Vec<usize>) {
    bounds.clear();
    bounds.push(0);
    let total = (units * (units + 1) / 2) as f64;
    let mut done = 0.0;
    let mut row = 0;
    for c in 1..k {
        let goal = total * c as f64 / k as f64;
        while row < units && done < goal {
            done += (units - row) as f64;
            row += 1;
        }
        bounds.push(row);
    }
    bounds.push(units);
}

/// Runs a job of k chunks (`chunk(i)` for i < k) on a team or on the calling thread.
type RunChunks<'a> = &'a dyn Fn(usize, &(dyn Fn(usize) + Sync));

/// A raw pointer a chunk may carry to another thread; each chunk writes only its own part.
#[derive(Clone, Copy)]
struct Shared<T>(*mut T);
// SAFETY: used only for buffers that outlive the job and whose parts are disjoint per chunk.
unsafe impl<T> Send for Shared<T> {}
unsafe impl<T> Sync for Shared<T> {}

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
    /// Threads one evaluation may use (from [`CHUNKED_FROM`] sheep on; 1: the caller's only).
    pub threads: usize,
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
            (kernel().pairs)(xs, ys, fx, fy, p.l_b, p.m_b);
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
        if let Some(row) = kernel().interaction_on {
            return row(xs, ys, i, p.l_b, p.m_b, p.m_a);
        }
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

/// The pair loop: adds Σ_{j≠i} φ_b(x_i − x_j) to (fx, fy), each pair visited once; arguments
/// `(xs, ys, fx, fy, l_b, m_b)`.
pub type PairKernel = fn(&[f64], &[f64], &mut [f64], &mut [f64], f64, f64);

/// The split pair loop of one kernel: [`pair_forces_chunked`]'s arguments, the chunks run by
/// the given runner.
type SplitKernel = fn(&[f64], &[f64], &mut [f64], &mut [f64], f64, f64, RunChunks<'_>);

/// The smallest squared distance of the pairs (i, j > i) with i in the given rows.
type MinR2Rows = fn(&[f64], &[f64], std::ops::Range<usize>) -> f64;

/// w_i of one sheep ([`Swarm::interaction_on`]): `(xs, ys, i, l_b, m_b, m_a)`.
type InteractionOn = fn(&[f64], &[f64], usize, f64, f64, f64) -> [f64; 2];

/// One pair kernel: every loop over the pairs that a CPU feature speeds up, chosen together
/// so that a run's whole loop, split loop and smallest distance come from the same kernel.
struct Kernel {
    name: &'static str,
    /// The whole pair loop.
    pairs: PairKernel,
    /// The split pair loop (from [`CHUNKED_FROM`]).
    split: SplitKernel,
    /// The smallest pair distance, squared, over some rows.
    min_r2: MinR2Rows,
    /// w_i of one sheep, where the kernel has its own loop for it.
    interaction_on: Option<InteractionOn>,
}

static PORTABLE: Kernel = Kernel {
    name: "portable",
    pairs: pair_forces_portable,
    split: |xs, ys, fx, fy, l_b, m_b, run| {
        split_by_rows(portable_rows, xs, ys, fx, fy, (l_b, m_b), run)
    },
    min_r2: min_r2_rows_portable,
    interaction_on: None,
};

/// The AVX2 kernel: the portable loops four pairs per instruction, so its split loop is the
/// portable split over its own rows.
#[cfg(target_arch = "x86_64")]
static AVX2: Kernel = Kernel {
    name: "avx2",
    pairs: avx2::pair_forces,
    split: |xs, ys, fx, fy, l_b, m_b, run| {
        split_by_rows(avx2::rows, xs, ys, fx, fy, (l_b, m_b), run)
    },
    min_r2: avx2::min_r2_rows,
    interaction_on: None,
};

#[cfg(target_arch = "x86_64")]
static AVX512: Kernel = Kernel {
    name: "avx512",
    pairs: avx512::pair_forces,
    split: avx512::pair_forces_chunked,
    min_r2: avx512::min_r2_rows,
    interaction_on: Some(avx512::interaction_on),
};

static KERNEL: std::sync::OnceLock<&'static Kernel> = std::sync::OnceLock::new();

/// Which pair kernel this CPU runs: `avx512` where the CPU has AVX-512F, else `avx2` where it
/// has AVX2, else `portable` (`SHEPHERD_KERNEL=portable` forces the portable one).
/// `avx2` gives the portable loop's bits; `avx512` agrees with them to a few ulps; each is
/// deterministic.
pub fn kernel_name() -> &'static str {
    kernel().name
}

/// The last of the kernels this CPU runs (the fastest), or the portable one when
/// `SHEPHERD_KERNEL=portable` asks for it.
fn choose_kernel() -> &'static Kernel {
    let mut all = available_kernels();
    if std::env::var("SHEPHERD_KERNEL").is_ok_and(|v| v == "portable") {
        all.truncate(1);
    }
    all.pop().expect("the portable kernel runs everywhere")
}

/// The kernels this CPU can run, slowest first.
fn available_kernels() -> Vec<&'static Kernel> {
    let mut all = vec![&PORTABLE];
    #[cfg(target_arch = "x86_64")]
    {
        if avx2::available() {
            all.push(&AVX2);
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            all.push(&AVX512);
        }
    }
    all
}

/// Every pair kernel this CPU can run, by name, slowest first: the portable one, then AVX2,
/// then AVX-512. The dispatched one ([`kernel_name`]) is the last; tests and benchmarks hold
/// them side by side.
pub fn kernels() -> Vec<(&'static str, PairKernel)> {
    available_kernels()
        .into_iter()
        .map(|k| (k.name, k.pairs))
        .collect()
}

#[inline]
fn kernel() -> &'static Kernel {
    KERNEL.get_or_init(choose_kernel)
}

/// The whole pair loop of this CPU's kernel ([`kernel_name`]): adds Σ_{j≠i} φ_b(x_i − x_j)
/// into (fx, fy), one thread, at any N (what [`Swarm::interactions`] runs below
/// [`CHUNKED_FROM`]).
pub fn pair_forces(xs: &[f64], ys: &[f64], fx: &mut [f64], fy: &mut [f64], l_b: f64, m_b: f64) {
    (kernel().pairs)(xs, ys, fx, fy, l_b, m_b)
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
    portable_rows(xs, ys, fx, fy, 0..xs.len(), l_b, m_b);
}

/// The portable loop over the pairs (i, j > i) for i in `rows`, adding into `fx, fy` (full
/// length; only indices from `rows.start` on are touched).
fn portable_rows(
    xs: &[f64],
    ys: &[f64],
    fx: &mut [f64],
    fy: &mut [f64],
    rows: std::ops::Range<usize>,
    l_b: f64,
    m_b: f64,
) {
    // Per sheep i, the pairs (i, j > i) in blocks: a map that the compiler vectorises
    // (forces, scattered into f_j) writes f_ij to stack buffers, then a fixed 4-lane sum
    // adds them into f_i. A running sum inside the map would serialise it.
    let mut px = [0.0f64; BLOCK];
    let mut py = [0.0f64; BLOCK];
    for i in rows {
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

/// The split pair loop ([`CHUNKED_FROM`]): the same sums as the whole loop, grouped by chunk
/// of rows; each chunk adds into its own buffer, on whichever thread of `team` takes it, and
/// the buffers are added into (fx, fy) in chunk order.
pub fn pair_forces_chunked(
    xs: &[f64],
    ys: &[f64],
    fx: &mut [f64],
    fy: &mut [f64],
    l_b: f64,
    m_b: f64,
    team: Option<&Team>,
) {
    let n = xs.len();
    assert!(ys.len() == n && fx.len() == n && fy.len() == n);
    let run = |k: usize, job: &(dyn Fn(usize) + Sync)| match team {
        Some(t) => t.run(k, job),
        None => (0..k).for_each(job),
    };
    (kernel().split)(xs, ys, fx, fy, l_b, m_b, &run);
}

/// The pair loop over the pairs (i, j > i) for i in some rows, adding into full-length
/// `(fx, fy)`: [`portable_rows`]' signature.
type RowsKernel = fn(&[f64], &[f64], &mut [f64], &mut [f64], std::ops::Range<usize>, f64, f64);

/// The split loop of a kernel that has a row loop (portable, AVX2): the chunks of
/// [`chunks`] rows, each summed by `rows` into a buffer of its own, added in chunk order.
fn split_by_rows(
    rows: RowsKernel,
    xs: &[f64],
    ys: &[f64],
    fx: &mut [f64],
    fy: &mut [f64],
    (l_b, m_b): (f64, f64),
    run: RunChunks<'_>,
) {
    let n = xs.len();
    PORTABLE_CHUNKS.with_borrow_mut(|buf| {
        let k = chunks(n);
        let (bounds, out) = (&mut buf.0, &mut buf.1);
        plan(n, k, bounds);
        out.resize(2 * k * n, 0.0);
        let base = Shared(out.as_mut_ptr());
        let bounds = &*bounds;
        run(k, &|c| {
            let (r0, r1) = (bounds[c], bounds[c + 1]);
            // SAFETY: chunk c alone uses out[2cn .. 2(c + 1)n], which `out` holds.
            let (ox, oy) = unsafe {
                let p = { base }.0.add(2 * c * n);
                (
                    std::slice::from_raw_parts_mut(p, n),
                    std::slice::from_raw_parts_mut(p.add(n), n),
                )
            };
            ox[r0..].fill(0.0);
            oy[r0..].fill(0.0);
            rows(xs, ys, ox, oy, r0..r1, l_b, m_b);
        });
        for i in 0..n {
            let (mut sx, mut sy) = (0.0, 0.0);
            for c in (0..k).take_while(|&c| bounds[c] <= i) {
                sx += out[2 * c * n + i];
                sy += out[(2 * c + 1) * n + i];
            }
            fx[i] += sx;
            fy[i] += sy;
        }
    });
}

thread_local! {
    /// The row kernels' split loop: chunk bounds and per-chunk sums.
    static PORTABLE_CHUNKS: std::cell::RefCell<(Vec<usize>, Vec<f64>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// The pair loop with AVX-512, tiled: sheep in blocks of eight, and a block pair (I, J) visited
/// as eight lane rotations of J against I, so that each instruction works on eight pairs and
/// both sides of every pair accumulate in full vectors. Row sums stay in registers for a
/// whole pass over J (no horizontal sums, no short per-row loops whose exits mispredict);
/// J's share goes to one scratch vector per rotation, unrotated once at the end.
/// There is no divider: with q ≈ 1/|x| from the hardware estimate (`vrsqrt14pd`, 14 bits)
/// refined by one fourth-order correction (full precision), 1/max(|x|², ℓ_b|x|) =
/// q·min(q, 1/ℓ_b), so φ_b/m_b needs two more multiplies; m_b is applied once per sheep.
#[cfg(target_arch = "x86_64")]
mod avx512 {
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
}

/// The pair loop with AVX2 (every x86-64 CPU of the last decade without AVX-512): the portable
/// loop four pairs per instruction, with the same operations in the same order, so its results
/// are the portable loop's bits (tested). Row i meets j > i four at a time, the j sides are
/// subtracted from f_j as i ascends, and lane l of row i's sum takes the pairs j = i + 1 + l +
/// 4c, c ascending, as the portable loop's four-lane sums do. φ_b needs a square root and a
/// division per pair, which bound the loop (divider throughput); a reciprocal-square-root
/// estimate with a correction, as AVX-512 does, is slower here because its chain of dependent
/// operations is longer than the cores can overlap, and it would give other bits.
#[cfg(target_arch = "x86_64")]
mod avx2 {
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
}

/// The smallest pairwise distance between sheep, min_{i≠j} |x_i − x_j| (∞ for one sheep).
/// Runs on the same kernel choice as the pair loop; the kernels agree to an ulp. A run takes
/// it through [`Swarm::min_pair_distance`], on its threads.
pub fn min_pair_distance(xs: &[f64], ys: &[f64]) -> f64 {
    min_r2_rows(xs, ys, 0..xs.len()).sqrt()
}

/// The smallest squared distance of the pairs (i, j > i) with i in `rows`.
fn min_r2_rows(xs: &[f64], ys: &[f64], rows: std::ops::Range<usize>) -> f64 {
    (kernel().min_r2)(xs, ys, rows)
}

/// [`min_pair_distance`] in portable code.
pub fn min_pair_distance_portable(xs: &[f64], ys: &[f64]) -> f64 {
    min_r2_rows_portable(xs, ys, 0..xs.len()).sqrt()
}

fn min_r2_rows_portable(xs: &[f64], ys: &[f64], rows: std::ops::Range<usize>) -> f64 {
    let mut best = [f64::INFINITY; LANES];
    let mut rest = f64::INFINITY;
    for i in rows {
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
    best.iter().fold(rest, |a, &b| a.min(b))
}
