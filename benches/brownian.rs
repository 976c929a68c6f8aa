//! Cost of the seeded Brownian path (#53) as an SDE method meets it: the increment of one
//! fixed step, queried in sequence (the path from the root to the last leaf kept), for the
//! state of N sheep and one shepherd (2N + 2 components), beside one RHS evaluation of the
//! same swarm; steps of 1e-3 over [0, 200], the tree's leaves 1e-6 (28 levels) or about the
//! step (18 levels).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use shepherd::config::Experiment;
use shepherd::integrate::brownian::BrownianPath;
use shepherd::integrate::Rhs;
use shepherd::Mode;

fn brownian(c: &mut Criterion) {
    let mut g = c.benchmark_group("brownian");
    for n in [10usize, 50, 200] {
        let dim = 2 * n + 2;
        let dt = 1e-3;
        // Leaves of 1e-6 (ten levels below each step), and leaves of about the step.
        for (name, tol) in [("increment", 1e-6), ("increment_leaf_dt", dt)] {
            let mut path = BrownianPath::new(1, dim, 0.0, 200.0, tol).expect("a path");
            let (mut dw, mut scratch) = (vec![0.0; dim], vec![0.0; dim]);
            let mut t = 0.0;
            g.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| {
                    if t + dt > 200.0 {
                        t = 0.0;
                    }
                    path.increment_into(t, t + dt, black_box(&mut dw), &mut scratch);
                    t += dt;
                })
            });
        }
        let exp = Experiment::load(None, &[format!("scenario.n_sheep={n}")]).expect("experiment");
        let problem = exp.problem().expect("problem");
        let f = problem.rhs(Mode::Raw);
        let y = problem.initial.clone();
        let mut dy = vec![0.0; y.len()];
        g.bench_with_input(BenchmarkId::new("rhs", n), &n, |b, _| {
            b.iter(|| f.eval(0.0, black_box(&y), black_box(&mut dy)))
        });
    }
    g.finish();
}

criterion_group!(benches, brownian);
criterion_main!(benches);
