//! Why the shepherd's term is not split off the swarm: Strang splitting against unsplit RKC on
//! the circling baseline (Fig. 2's constants, N = 200, seed 3; the state at t0 from a tight RKC
//! run, then t ∈ [t0, t0 + 5] against a tighter one).
//!
//! `cargo run --release --example splitting` (about a minute)
//!
//! The split: A = the swarm (eqs. `phia`, `phi_b_bounded`; the shepherd still), O(N²) a call;
//! B = the shepherd's repulsion (eq. `fyi`, the term with the kink at ℓ_y) and ẏ = u of the
//! farthest-agent law, O(N) a call. A step of size h is B for h/2 (dopri5), A for h (RKC,
//! restarted softly), B for h/2. Both inner solves are tight, so the error printed is the
//! splitting's. Splitting would take the kink out of RKC's steps; what it does instead is
//! printed (docs/guide/performance.md, "Which kink costs what", gives the figures).

use shepherd::config::Experiment;
use shepherd::control::{ControlInput, SwarmView};
use shepherd::integrate::{AdaptiveOptions, IntegratorSpec, Rhs};
use shepherd::{Mode, Problem};
use std::cell::Cell;
use std::path::Path;

/// A vector field that counts its calls.
struct Counted<'a> {
    problem: &'a Problem,
    part: Part,
    calls: Cell<u64>,
}

#[derive(Clone, Copy)]
enum Part {
    /// The whole RHS.
    Whole,
    /// The swarm's own forces; ẏ = 0.
    Swarm,
    /// f_y on every sheep and ẏ = u (the baseline reads x_T and y only).
    Shepherd,
}

impl<'a> Counted<'a> {
    fn new(problem: &'a Problem, part: Part) -> Self {
        Counted {
            problem,
            part,
            calls: Cell::new(0),
        }
    }
}

impl Rhs for Counted<'_> {
    fn dim(&self) -> usize {
        self.problem.layout().len()
    }

    fn eval(&self, t: f64, s: &[f64], d: &mut [f64]) {
        self.calls.set(self.calls.get() + 1);
        let p = self.problem;
        if let Part::Whole = self.part {
            return p.rhs(Mode::Raw).eval(t, s, d);
        }
        let l = p.layout();
        let (xs, ys) = (l.xs(s), l.ys(s));
        let y = l.shepherd(s);
        let (dsheep, dy) = d.split_at_mut(2 * l.n);
        let (dxs, dys) = dsheep.split_at_mut(l.n);
        if let Part::Swarm = self.part {
            p.swarm.interactions(xs, ys, dxs, dys);
            dy.fill(0.0);
            return;
        }
        dxs.fill(0.0);
        dys.fill(0.0);
        p.swarm.add_shepherd(xs, ys, y, dxs, dys);
        let u = p.controller.control(&ControlInput {
            x_t: [xs[p.target()], ys[p.target()]],
            y,
            w_t: [0.0, 0.0],
            xdot_t: [dxs[p.target()], dys[p.target()]],
            swarm: SwarmView {
                xs,
                ys,
                target: p.target(),
                origin: [0.0, 0.0],
            },
        });
        dy.copy_from_slice(&u);
    }
}

fn tol(method: fn(AdaptiveOptions) -> IntegratorSpec, tol: f64) -> IntegratorSpec {
    method(AdaptiveOptions {
        rtol: tol,
        atol: tol,
        ..AdaptiveOptions::default()
    })
}

fn solve(spec: &IntegratorSpec, rhs: &dyn Rhs, t0: f64, t1: f64, y0: &[f64]) -> Vec<f64> {
    let mut i = spec.build(y0.len());
    i.reset(t0, y0);
    i.advance(rhs, t1, &mut |_, _| false).expect("solve");
    i.state().to_vec()
}

/// Max-norm error of the full state.
fn error(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn main() {
    let sets = [
        "scenario.n_sheep=200",
        "scenario.seed=3",
        "controller.law=\"farthest\"",
    ];
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/fig2.toml");
    let exp = Experiment::load(Some(&file), &sets.map(String::from)).expect("experiment");
    let p = exp.problem().expect("problem");
    let whole = Counted::new(&p, Part::Whole);
    let span = 5.0;
    let mut z0 = p.initial.clone();
    let mut t_prev = 0.0;
    for t0 in [25.0, 100.0] {
        z0 = solve(&tol(IntegratorSpec::Rkc, 1e-10), &whole, t_prev, t0, &z0);
        t_prev = t0;
        let t1 = t0 + span;
        let reference = solve(&tol(IntegratorSpec::Rkc, 1e-11), &whole, t0, t1, &z0);
        println!(
            "t in [{t0}, {t1}]: max-norm error of the state at {t1} against RKC at rtol 1e-11"
        );
        for rtol in [1e-5, 1e-6, 1e-7] {
            let f = Counted::new(&p, Part::Whole);
            let mut i = tol(IntegratorSpec::Rkc, rtol).build(z0.len());
            i.reset(t0, &z0);
            i.advance(&f, t1, &mut |_, _| false).expect("rkc");
            let st = i.stats();
            println!(
                "  unsplit rkc, rtol {rtol:.0e}:  {:>6} whole RHS calls, {} steps ({} rejected), error {:.2e}",
                f.calls.get(),
                st.steps_accepted + st.steps_rejected,
                st.steps_rejected,
                error(i.state(), &reference)
            );
        }
        for h in [0.02, 0.005, 0.00125] {
            let a = Counted::new(&p, Part::Swarm);
            let b = Counted::new(&p, Part::Shepherd);
            let mut ia = tol(IntegratorSpec::Rkc, 1e-7).build(z0.len());
            let mut ib = tol(IntegratorSpec::Dopri5, 1e-9).build(z0.len());
            let mut z = z0.clone();
            let steps = (span / h).round() as usize;
            for k in 0..steps {
                let t = t0 + k as f64 * h;
                ib.reset(t, &z);
                ib.advance(&b, t + 0.5 * h, &mut |_, _| false).expect("B");
                z.copy_from_slice(ib.state());
                // Softly, as a held control restarts it: keep the step size and ρ.
                if k == 0 {
                    ia.reset(t, &z);
                } else {
                    ia.restart(t, &z);
                }
                ia.advance(&a, t + h, &mut |_, _| false).expect("A");
                z.copy_from_slice(ia.state());
                ib.reset(t + 0.5 * h, &z);
                ib.advance(&b, t + h, &mut |_, _| false).expect("B");
                z.copy_from_slice(ib.state());
            }
            let sa = ia.stats();
            println!(
                "  Strang, h = {h:<7}     {:>6} swarm calls and {:>6} shepherd calls, {} swarm steps per split step, error {:.2e}",
                a.calls.get(),
                b.calls.get(),
                (sa.steps_accepted + sa.steps_rejected) / steps as u64,
                error(&z, &reference)
            );
        }
    }
}
