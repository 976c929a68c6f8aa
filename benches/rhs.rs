//! Cost of one right-hand-side evaluation (eq. `dot xi` + eq. `uy`) and per sheep pair.
//!
//! Swarms are Section V's constants with a random non-overlapping placement; the shepherd
//! sits near the swarm so the near-field law is exercised.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use shepherd::config::Experiment;
use shepherd::integrate::Rhs;
use shepherd::model::{kernel_name, pair_forces_portable};
use shepherd::Mode;

fn rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("rhs");
    for n in [10usize, 50, 200, 1000] {
        let side = 17.0 * (n as f64 / 200.0).sqrt().max(1.0);
        let exp = Experiment::load(
            None,
            &[
                format!("scenario.n_sheep={n}"),
                format!("scenario.side={side}"),
                "scenario.min_separation=0.3".into(),
            ],
        )
        .expect("bench experiment");
        let problem = exp.problem().expect("bench problem");
        let f = problem.rhs(Mode::Raw);
        let y = problem.initial.clone();
        let mut dy = vec![0.0; y.len()];
        let pairs = (n * (n - 1) / 2) as u64;
        g.throughput(Throughput::Elements(pairs));
        g.bench_with_input(BenchmarkId::new("eval", n), &n, |b, _| {
            b.iter(|| f.eval(0.0, black_box(&y), black_box(&mut dy)))
        });
        // The pair loop alone, with the portable kernel, for comparison with the dispatched
        // one (`shepherd::model::kernel_name()` says which that is).
        let (xs, ys) = (&y[..n], &y[n..2 * n]);
        let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
        let (l_b, m_b) = (problem.params().l_b, problem.params().m_b);
        g.bench_with_input(BenchmarkId::new("interactions", n), &n, |b, _| {
            b.iter(|| {
                problem
                    .swarm
                    .interactions(black_box(xs), black_box(ys), &mut fx, &mut fy)
            })
        });
        g.bench_with_input(BenchmarkId::new("pairs_portable", n), &n, |b, _| {
            b.iter(|| {
                pair_forces_portable(black_box(xs), black_box(ys), &mut fx, &mut fy, l_b, m_b)
            })
        });
    }
    g.finish();
    eprintln!("dispatched pair kernel: {}", kernel_name());
}

criterion_group!(benches, rhs);
criterion_main!(benches);
