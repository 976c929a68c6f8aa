//! Observed convergence orders of the fixed-step methods on the swarm itself (the baseline
//! case N = 10, t ∈ [0, 20]) against a tight DOP853 reference.
//!
//! `cargo run --release --example orders`
//!
//! The force laws are only C⁰ (their slopes jump at |x| = ℓ_b and |x − y| = ℓ_y), so the
//! textbook orders need not appear; this prints what does.

use shepherd::config::Experiment;
use shepherd::integrate::{AdaptiveOptions, IntegratorSpec};
use shepherd::observe::Trace;
use shepherd::{simulate, Limits};

fn final_state(exp: &Experiment, spec: &IntegratorSpec) -> Vec<f64> {
    let mut trace = Trace::with_states();
    let problem = exp.problem().expect("problem");
    let mut integrator = spec.build(problem.layout().len());
    simulate(
        &problem,
        integrator.as_mut(),
        &mut trace,
        &Limits::default(),
    )
    .expect("run");
    trace.states.pop().expect("a sample")
}

fn main() {
    let sets = [
        "controller.law=\"farthest\"",
        "run.t_max=20",
        "run.output_interval=1",
    ];
    let exp = Experiment::load(None, &sets.map(String::from)).expect("experiment");
    let reference = final_state(
        &exp,
        &IntegratorSpec::Dop853(AdaptiveOptions {
            rtol: 1e-12,
            atol: 1e-14,
            ..Default::default()
        }),
    );
    for (name, dts) in [
        ("rk4", [8e-3, 4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4]),
        ("euler", [8e-4, 4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5]),
    ] {
        println!("{name}: dt, max-norm error of the full state at t = 20, local order log2(e(2dt)/e(dt))");
        let mut prev: Option<f64> = None;
        for dt in dts {
            let spec = if name == "rk4" {
                IntegratorSpec::Rk4 { dt }
            } else {
                IntegratorSpec::Euler { dt }
            };
            let s = final_state(&exp, &spec);
            let err = s
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            match prev {
                Some(p) => println!("  {dt:9.2e}  {err:10.3e}  {:5.2}", (p / err).log2()),
                None => println!("  {dt:9.2e}  {err:10.3e}"),
            }
            prev = Some(err);
        }
    }
}
