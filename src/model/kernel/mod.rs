//! The pair kernels: every loop over the pairs of sheep (the repulsion, the smallest pair
//! distance, one sheep's interaction force), in portable code and, where the CPU has them,
//! with AVX2 ([`avx2`]) or AVX-512 ([`avx512`]); one of them is chosen once per process
//! ([`kernel_name`]) so that a run's loops all come from the same kernel.

use super::forces::Vec2;
use super::team::Team;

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
pub(super) fn plan(units: usize, k: usize, bounds: &mut Vec<usize>) {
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

/// s(r²) with φ_b(x) = s·x (eq. `phi_b_bounded`), in one branch-free expression:
/// s = m_b / max(|x|², ℓ_b·|x|) is m_b/|x|² beyond ℓ_b and m_b/(ℓ_b·|x|) = M_b/|x| inside
/// (eq. `MB=`), so both cases, and continuity at ℓ_b, come from the same formula and the
/// pair loop vectorises. The floor on the denominator makes φ_b(0) = 0 (0·finite) instead of
/// NaN: coincident sheep have no direction to push; the collision event reports them.
#[inline(always)]
fn repulsion_scale(r2: f64, l_b: f64, m_b: f64) -> f64 {
    m_b / r2.max(l_b * r2.sqrt()).max(1e-300)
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

/// Which pair kernel this process runs: `avx512` where the CPU has AVX-512F, else `avx2`
/// where it has AVX2, else `portable`; [`KERNEL_VARIABLE`] (`SHEPHERD_KERNEL=avx2`) forces any
/// one the CPU runs.
/// `avx2` gives the portable loop's bits; `avx512` agrees with them to a few ulps; each is
/// deterministic.
pub fn kernel_name() -> &'static str {
    kernel().name
}

/// The environment variable that forces a kernel: `portable`, `avx2` or `avx512` (one this
/// CPU runs), or `auto` (the default: the fastest).
pub const KERNEL_VARIABLE: &str = "SHEPHERD_KERNEL";

/// The kernel [`KERNEL_VARIABLE`] asks for, or why it cannot be had: a name that is no
/// kernel, or one this CPU does not run. `Ok(None)`: none asked for (or `auto`).
fn requested() -> Result<Option<&'static Kernel>, String> {
    let Ok(name) = std::env::var(KERNEL_VARIABLE) else {
        return Ok(None);
    };
    if name.is_empty() || name == "auto" {
        return Ok(None);
    }
    let all = available_kernels();
    let names: Vec<&str> = all.iter().map(|k| k.name).collect();
    match all.iter().find(|k| k.name == name) {
        Some(k) => Ok(Some(*k)),
        None => Err(format!(
            "{KERNEL_VARIABLE}={name}: not a kernel this CPU runs (it runs {}; or auto)",
            names.join(", ")
        )),
    }
}

/// Refuses a [`KERNEL_VARIABLE`] that names no kernel this CPU runs (the command line checks
/// it before any work; a library that does not ask gets the fastest kernel instead).
pub fn check_kernel_request() -> Result<(), String> {
    requested().map(|_| ())
}

/// The kernel [`KERNEL_VARIABLE`] forces, else the last of those this CPU runs (the fastest).
fn choose_kernel() -> &'static Kernel {
    match requested() {
        Ok(Some(k)) => k,
        _ => available_kernels()
            .pop()
            .expect("the portable kernel runs everywhere"),
    }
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

/// w_i = f_ai + f_bi for one sheep i (eq. `wt` for i = T), in O(N): the kernel's own loop
/// where it has one, else the portable one.
pub(super) fn interaction_on(
    xs: &[f64],
    ys: &[f64],
    i: usize,
    l_b: f64,
    m_b: f64,
    m_a: f64,
) -> Vec2 {
    if let Some(row) = kernel().interaction_on {
        return row(xs, ys, i, l_b, m_b, m_a);
    }
    let (xi, yi) = (xs[i], ys[i]);
    let (mut wx, mut wy) = (0.0, 0.0);
    for (j, (&xj, &yj)) in xs.iter().zip(ys).enumerate() {
        if j == i {
            continue;
        }
        let (dx, dy) = (xi - xj, yi - yj);
        let s = repulsion_scale(dx * dx + dy * dy, l_b, m_b) - m_a;
        wx += s * dx;
        wy += s * dy;
    }
    [wx, wy]
}

/// The whole pair loop of this CPU's kernel ([`kernel_name`]): adds Σ_{j≠i} φ_b(x_i − x_j)
/// into (fx, fy), one thread, at any N (what [`Swarm::interactions`](crate::model::Swarm::interactions) runs below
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

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;

/// The smallest pairwise distance between sheep, min_{i≠j} |x_i − x_j| (∞ for one sheep).
/// Runs on the same kernel choice as the pair loop; the kernels agree to an ulp. A run takes
/// it through [`Swarm::min_pair_distance`](crate::model::Swarm::min_pair_distance), on its threads.
pub fn min_pair_distance(xs: &[f64], ys: &[f64]) -> f64 {
    min_r2_rows(xs, ys, 0..xs.len()).sqrt()
}

/// The smallest squared distance of the pairs (i, j > i) with i in `rows`.
pub(super) fn min_r2_rows(xs: &[f64], ys: &[f64], rows: std::ops::Range<usize>) -> f64 {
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
