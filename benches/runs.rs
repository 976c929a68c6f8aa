//! Whole runs: the explicit dopri5, the implicit BDF and the Chebyshev RKC on the Lyapunov
//! controller with ideal sliding, N = 10, 50, 200 (Section V constants), so the crossovers
//! are measured.
//! N = 200 runs are cut at t = 5 to keep the benchmark short; the others run to t = 20.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use shepherd::config::Experiment;
use shepherd::{simulate, Limits};

fn runs(c: &mut Criterion) {
    let mut g = c.benchmark_group("run");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    for n in [10usize, 50, 200] {
        let t_max = if n >= 200 { 5.0 } else { 20.0 };
        for method in ["dopri5", "bdf", "rkc"] {
            let exp = Experiment::load(
                Some(std::path::Path::new("experiments/section5.toml")),
                &[
                    format!("scenario.n_sheep={n}"),
                    format!("run.t_max={t_max:?}"),
                    format!("integrator.method=\"{method}\""),
                ],
            )
            .expect("bench experiment");
            let problem = exp.problem().expect("bench problem");
            g.bench_with_input(BenchmarkId::new(method, n), &n, |b, _| {
                b.iter(|| {
                    simulate(
                        black_box(&problem),
                        exp.integrator.build(problem.layout().len()).as_mut(),
                        &mut (),
                        &Limits::default(),
                    )
                    .unwrap()
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, runs);
criterion_main!(benches);
