//! What recording costs: the Section V run (N = 200, default output interval 0.05) cut at
//! t = 3, with no observer and with the Rerun and MCAP recorders attached, for the default
//! explicit method and for BDF. The README quotes the ratio.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use shepherd::config::Experiment;
use shepherd::record::{recorders, Outputs};
use shepherd::{simulate, Limits};

fn recording(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut g = c.benchmark_group("recording");
    g.sample_size(10).measurement_time(Duration::from_secs(30));
    for method in ["dopri5", "bdf"] {
        let exp = Experiment::load(
            Some(std::path::Path::new("experiments/section5.toml")),
            &[
                "run.t_max=3.0".into(),
                format!("integrator.method=\"{method}\""),
            ],
        )
        .expect("bench experiment");
        let problem = exp.problem().expect("bench problem");
        let toml = exp.to_commented_toml();
        g.bench_with_input(BenchmarkId::new("none", method), &method, |b, _| {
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
        g.bench_with_input(BenchmarkId::new("rrd+mcap", method), &method, |b, _| {
            b.iter(|| {
                // As `shepherd run` records: partial files, then the final ones written again.
                let outputs = Outputs {
                    rrd: true,
                    mcap: true,
                    force: true,
                    ..Outputs::default()
                };
                let (mut obs, _) = recorders(dir.path(), "bench", &toml, &outputs).unwrap();
                simulate(
                    black_box(&problem),
                    exp.integrator.build(problem.layout().len()).as_mut(),
                    &mut obs,
                    &Limits::default(),
                )
                .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, recording);
criterion_main!(benches);
