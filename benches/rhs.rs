//! Cost of one right-hand-side evaluation (eq. `dot xi` + eq. `uy`) and per sheep pair.
//!
//! Swarms are Section V's constants in two states: `placed`, the random non-overlapping
//! placement (sparse: few pairs inside ℓ_b), and `herded`, the state a Section V run with the
//! Lyapunov law reaches at t = 2 (the swarm contracted: nearly every pair inside ℓ_b), which
//! is what an integrator meets for most of a run. `eval_farthest_m1`/`_m4`: the baseline's RHS
//! with one shepherd and with a team of four.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use shepherd::config::Experiment;
use shepherd::integrate::{IntegratorSpec, Rhs};
use shepherd::model::{kernel_name, kernels, pair_forces, pair_forces_chunked, team, CHUNKED_FROM};
use shepherd::observe::{ObserveError, Observer, Sample};
use shepherd::{simulate, Limits, Mode};

/// Keeps the last observed state.
struct Last(Vec<f64>);

impl Observer for Last {
    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        self.0.clear();
        self.0.extend_from_slice(s.state);
        Ok(())
    }
}

/// Fraction of sheep pairs closer than `r`.
fn pairs_within(y: &[f64], n: usize, r: f64) -> f64 {
    let mut k = 0usize;
    for i in 0..n {
        for j in i + 1..n {
            k += usize::from((y[i] - y[j]).hypot(y[n + i] - y[n + j]) < r);
        }
    }
    k as f64 / (n * (n - 1) / 2) as f64
}

fn rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("rhs");
    for n in [10usize, 50, 200, 1000, 2000, 5000] {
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
        // A team's RHS: the baseline law (one target) with M = 1 and M = 4 shepherds, so that
        // the law's share is the same; M = 4 adds three shepherds' terms per sheep and the
        // team's law input.
        if n <= 200 {
            for m in [1usize, 4] {
                let team_exp = Experiment::load(
                    None,
                    &[
                        format!("scenario.n_sheep={n}"),
                        format!("scenario.side={side}"),
                        "scenario.min_separation=0.3".into(),
                        format!("scenario.n_shepherds={m}"),
                        "controller.law=\"farthest\"".into(),
                    ],
                )
                .and_then(|e| e.problem())
                .expect("team experiment");
                let ft = team_exp.rhs(Mode::Raw);
                let yt = team_exp.initial.clone();
                let mut dyt = vec![0.0; yt.len()];
                g.bench_with_input(
                    BenchmarkId::new(format!("eval_farthest_m{m}"), n),
                    &n,
                    |b, _| b.iter(|| ft.eval(0.0, black_box(&yt), black_box(&mut dyt))),
                );
            }
        }
        if n <= 200 {
            let herd = Experiment::load(
                Some(std::path::Path::new("experiments/section5.toml")),
                &[format!("scenario.n_sheep={n}"), "run.t_max=2.0".into()],
            )
            .and_then(|e| e.problem())
            .expect("herded experiment");
            let mut last = Last(Vec::new());
            let spec = IntegratorSpec::Bdf(Default::default());
            simulate(
                &herd,
                spec.build(herd.layout().len()).as_mut(),
                &mut last,
                &Limits::default(),
            )
            .expect("herded run");
            let h = last.0;
            eprintln!(
                "herded N = {n}: {:.0} % of pairs inside l_b, {:.0} % inside 2 l_b",
                100.0 * pairs_within(&h, n, herd.params().l_b),
                100.0 * pairs_within(&h, n, 2.0 * herd.params().l_b)
            );
            let fh = herd.rhs(Mode::Raw);
            g.bench_with_input(BenchmarkId::new("eval_herded", n), &n, |b, _| {
                b.iter(|| fh.eval(0.0, black_box(&h), black_box(&mut dy)))
            });
        }
        // The pair loop alone: the dispatched kernel (`shepherd::model::kernel_name()` says
        // which that is) inside `interactions`, then each kernel on its own.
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
        // Every kernel this CPU can run, the portable one first (`pairs_portable`,
        // `pairs_avx2`, `pairs_avx512`).
        for (name, kernel) in kernels() {
            let id = BenchmarkId::new(format!("pairs_{name}"), n);
            g.bench_with_input(id, &n, |b, _| {
                b.iter(|| kernel(black_box(xs), black_box(ys), &mut fx, &mut fy, l_b, m_b))
            });
        }
        // The whole loop on one thread, and from CHUNKED_FROM on the split loop a run gets,
        // on one thread (a sweep's run) and on two.
        g.bench_with_input(BenchmarkId::new("pairs_whole", n), &n, |b, _| {
            b.iter(|| pair_forces(black_box(xs), black_box(ys), &mut fx, &mut fy, l_b, m_b))
        });
        if n >= CHUNKED_FROM {
            for threads in [1usize, 2] {
                let id = BenchmarkId::new(format!("pairs_split_{threads}_threads"), n);
                g.bench_with_input(id, &n, |b, _| {
                    b.iter(|| {
                        pair_forces_chunked(
                            black_box(xs),
                            black_box(ys),
                            &mut fx,
                            &mut fy,
                            l_b,
                            m_b,
                            team::team(threads),
                        )
                    })
                });
            }
        }
    }
    g.finish();
    eprintln!("dispatched pair kernel: {}", kernel_name());
}

criterion_group!(benches, rhs);
criterion_main!(benches);
