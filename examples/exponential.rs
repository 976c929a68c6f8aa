//! Why the linear attraction is not taken exactly: the exponential time-differencing method
//! ETD2RK (Cox and Matthews 2002) against RKC, the default, on the episode an environment runs
//! (N = 50, side 30, the sampled Lyapunov law held for each period T = 0.05).
//!
//! `cargo run --release --example exponential` (a second)
//!
//! The attraction Σ_j −m_a(x_i − x_j) (eq. `phia`) is linear, L x = −m_a(N·x − Σ_j x_j) in
//! each coordinate, with the eigenvalue −m_a·N on every sheep's offset from the centroid and 0
//! on the centroid, so any φ(hL) is two numbers. ETD2RK integrates ẋ = Lx + g(x) (g: the
//! repulsions, eqs. `phi_b_bounded` and `fyi`, and ẏ = u) with a = e^{hL}x + hφ₁(hL)g(x),
//! x' = a + hφ₂(hL)(g(a) − g(x)): two calls of g a step and no stability bound from L; RKC's
//! stages grow with the whole spectral radius, L's included. The commands are the same for
//! every method (those of a tight closed-loop run, held open loop), so the differences are the
//! methods'; the errors are the largest over the period ends of t ∈ [1, 11] against dop853 at
//! rtol 10⁻¹², max norm. What it shows: ETD2RK is stable at one step a period, but at 8–16
//! calls a period (RKC at rtol 10⁻⁶ takes 11.5) its error is 200–300 times RKC's, and it needs
//! about 45 times RKC's calls for RKC's accuracy. The spectral radii it prints say why: g alone
//! is as stiff as the attraction (the compact swarm's repulsions balance it sheep by sheep), and
//! ETD2RK takes g explicitly. docs/guide/performance.md ("Taking the attraction exactly") gives
//! the figures.

use shepherd::config::Experiment;
use shepherd::integrate::{AdaptiveOptions, IntegratorSpec, Rhs};
use shepherd::model::Vec2;
use shepherd::problem::Modes;
use shepherd::Problem;
use std::cell::Cell;

const T: f64 = 0.05;
/// Periods before the comparison starts (the placed swarm's first contraction) and compared.
const SKIP: usize = 20;
const PERIODS: usize = 200;

/// The RHS with the shepherds' velocities held, counting its calls; `split`: only g, the
/// whole RHS less the attraction L x.
struct Held<'a> {
    problem: &'a Problem,
    held: Vec<Vec2>,
    split: bool,
    calls: Cell<u64>,
}

impl<'a> Held<'a> {
    fn new(problem: &'a Problem, held: &[Vec2], split: bool) -> Self {
        Held {
            problem,
            held: held.to_vec(),
            split,
            calls: Cell::new(0),
        }
    }
}

impl Rhs for Held<'_> {
    fn dim(&self) -> usize {
        self.problem.layout().len()
    }

    fn eval(&self, t: f64, s: &[f64], d: &mut [f64]) {
        self.calls.set(self.calls.get() + 1);
        let p = self.problem;
        p.rhs_in(Modes::All(shepherd::Mode::Raw), Some(&self.held))
            .eval(t, s, d);
        if self.split {
            let n = p.layout().n;
            let m_a = p.params().m_a;
            for c in 0..2 {
                let (x, dx) = (&s[c * n..(c + 1) * n], &mut d[c * n..(c + 1) * n]);
                let sum: f64 = x.iter().sum();
                for (xi, di) in x.iter().zip(dx) {
                    *di -= -m_a * (n as f64 * xi - sum);
                }
            }
        }
    }
}

/// φ(hL) applied to a state's sheep coordinates in place: `at(z)` is φ(z), z = −m_a·N·h on
/// the offsets from the centroid, `at(0)` on the centroid; the shepherds' rows take φ(0).
fn apply(p: &Problem, h: f64, at: impl Fn(f64) -> f64, v: &mut [f64]) {
    let n = p.layout().n;
    let (far, zero) = (at(-p.params().m_a * n as f64 * h), at(0.0));
    for c in 0..2 {
        let x = &mut v[c * n..(c + 1) * n];
        let mean = x.iter().sum::<f64>() / n as f64;
        for xi in x.iter_mut() {
            *xi = zero * mean + far * (*xi - mean);
        }
    }
    for yi in &mut v[2 * n..] {
        *yi *= zero;
    }
}

fn phi1(z: f64) -> f64 {
    if z.abs() < 1e-5 {
        1.0 + z / 2.0 + z * z / 6.0
    } else {
        z.exp_m1() / z
    }
}

fn phi2(z: f64) -> f64 {
    if z.abs() < 1e-3 {
        0.5 + z / 6.0 + z * z / 24.0
    } else {
        (z.exp_m1() - z) / (z * z)
    }
}

/// One ETD2RK step of size h from x (g(x) in `gx`) into x.
fn etd2rk(p: &Problem, g: &Held<'_>, t: f64, h: f64, x: &mut [f64], gx: &mut [f64]) {
    let mut a = x.to_vec();
    apply(p, h, f64::exp, &mut a);
    let mut k = gx.to_vec();
    apply(p, h, phi1, &mut k);
    for (ai, ki) in a.iter_mut().zip(&k) {
        *ai += h * ki;
    }
    let mut ga = vec![0.0; x.len()];
    g.eval(t + h, &a, &mut ga);
    let mut diff: Vec<f64> = ga.iter().zip(gx.iter()).map(|(a, b)| a - b).collect();
    apply(p, h, phi2, &mut diff);
    for ((xi, ai), di) in x.iter_mut().zip(&a).zip(&diff) {
        *xi = ai + h * di;
    }
    g.eval(t + h, x, gx);
}

/// The state at the end of every period from `x0` under the held `commands`, with an
/// integrator built from `spec` (restarted at each period, as an episode does), and the RHS
/// calls it made.
fn by_method(
    p: &Problem,
    spec: &IntegratorSpec,
    x0: &[f64],
    commands: &[Vec<Vec2>],
) -> (Vec<Vec<f64>>, u64) {
    let mut it = spec.build(x0.len());
    let mut x = x0.to_vec();
    let (mut ends, mut calls) = (Vec::new(), 0);
    it.reset(SKIP as f64 * T, &x);
    for (k, u) in commands.iter().enumerate() {
        let rhs = Held::new(p, u, false);
        let t0 = (SKIP + k) as f64 * T;
        it.restart(t0, &x);
        it.advance(&rhs, t0 + T, &mut |_, _| false)
            .expect("the run integrates");
        x.copy_from_slice(it.state());
        ends.push(x.clone());
        calls += rhs.calls.get();
    }
    (ends, calls)
}

/// The same with ETD2RK, `steps` equal steps a period.
fn by_etd(p: &Problem, steps: usize, x0: &[f64], commands: &[Vec<Vec2>]) -> (Vec<Vec<f64>>, u64) {
    let mut x = x0.to_vec();
    let (mut ends, mut calls) = (Vec::new(), 0);
    let h = T / steps as f64;
    for (k, u) in commands.iter().enumerate() {
        let g = Held::new(p, u, true);
        let mut gx = vec![0.0; x.len()];
        let t0 = (SKIP + k) as f64 * T;
        g.eval(t0, &x, &mut gx);
        for s in 0..steps {
            etd2rk(p, &g, t0 + s as f64 * h, h, &mut x, &mut gx);
        }
        ends.push(x.clone());
        // The call at each period's end is the next period's first (a held velocity changes
        // only the shepherds' rows, which an episode rewrites without a call).
        calls += g.calls.get() - 1;
    }
    (ends, calls)
}

/// The spectral radius of f's Jacobian at x, by power iteration on difference quotients
/// (as RKC estimates it, without its safety factor).
fn spectral_radius(f: &Held<'_>, x: &[f64]) -> f64 {
    let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
    let mut fx = vec![0.0; x.len()];
    f.eval(0.0, x, &mut fx);
    let mut v: Vec<f64> = (0..x.len())
        .map(|i| 1.0 + 0.5 * (i as f64 * 0.618).sin())
        .collect();
    let (mut rho, delta) = (0.0, f64::EPSILON.sqrt() * norm(x).max(1.0));
    let (mut xp, mut fp) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    for _ in 0..500 {
        let scale = delta / norm(&v);
        for ((p, xi), vi) in xp.iter_mut().zip(x).zip(&v) {
            *p = xi + scale * vi;
        }
        f.eval(0.0, &xp, &mut fp);
        for ((vi, a), b) in v.iter_mut().zip(&fp).zip(&fx) {
            *vi = a - b;
        }
        rho = norm(&v) / delta;
    }
    rho
}

fn error(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
        .fold(0.0, f64::max)
}

fn main() {
    let exp = Experiment::load(
        None,
        &[
            "scenario.n_sheep=50".into(),
            "scenario.side=30.0".into(),
            "controller.law=\"lyapunov_sampled\"".into(),
            "controller.sample_period=0.05".into(),
        ],
    )
    .expect("the environment's experiment");
    let p = exp.problem().expect("its problem");
    let tight = |rtol: f64| {
        IntegratorSpec::Dop853(AdaptiveOptions {
            rtol,
            atol: rtol * 1e-2,
            ..AdaptiveOptions::default()
        })
    };
    // The commands of a tight closed-loop run, from the start: the law at each period's start.
    let mut it = tight(1e-12).build(p.initial.len());
    let mut x = p.initial.clone();
    it.reset(0.0, &x);
    let (mut x0, mut commands) = (Vec::new(), Vec::new());
    for k in 0..SKIP + PERIODS {
        let u = p.velocities_of(p.controller.as_ref(), &x);
        if k == SKIP {
            x0 = x.clone();
        }
        if k >= SKIP {
            commands.push(u.clone());
        }
        let rhs = Held::new(&p, &u, false);
        it.restart(k as f64 * T, &x);
        it.advance(&rhs, (k + 1) as f64 * T, &mut |_, _| false)
            .expect("the reference integrates");
        x.copy_from_slice(it.state());
    }
    let (reference, _) = by_method(&p, &tight(1e-12), &x0, &commands);
    println!("N = 50, T = {T}, periods {SKIP}..{}, errors against dop853 rtol 1e-12 (max norm, every period end)\n", SKIP + PERIODS);
    let whole = Held::new(&p, &commands[0], false);
    let g = Held::new(&p, &commands[0], true);
    println!(
        "spectral radius at t = {}: the whole RHS {:.0}, g (without the attraction) {:.0}, m_a·N = {:.0}\n",
        SKIP as f64 * T,
        spectral_radius(&whole, &x0),
        spectral_radius(&g, &x0),
        p.params().m_a * p.layout().n as f64
    );
    println!("| method | RHS calls per period | error |");
    println!("|---|---|---|");
    for rtol in [1e-4, 1e-6, 1e-8] {
        let spec = IntegratorSpec::Rkc(AdaptiveOptions {
            rtol,
            atol: rtol * 1e-3,
            ..AdaptiveOptions::default()
        });
        let (ends, calls) = by_method(&p, &spec, &x0, &commands);
        println!(
            "| rkc rtol {rtol:e} | {:.2} | {:.1e} |",
            calls as f64 / PERIODS as f64,
            error(&ends, &reference)
        );
    }
    for steps in [1, 2, 4, 8, 16, 64, 256] {
        let (ends, calls) = by_etd(&p, steps, &x0, &commands);
        println!(
            "| ETD2RK, h = T/{steps} | {:.2} | {:.1e} |",
            calls as f64 / PERIODS as f64,
            error(&ends, &reference)
        );
    }
}
