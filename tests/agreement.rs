//! Solver agreement on the swarm itself: the adaptive codes agree with each other, the
//! fixed-step ones converge towards them, and raw and ideal-sliding dynamics agree.

mod common;

use shepherd::integrate::{AdaptiveOptions, IntegratorSpec};
use shepherd::observe::SampleKind;
use shepherd::Problem;

fn final_state(p: &Problem, spec: &IntegratorSpec) -> Vec<f64> {
    let (_, trace) = common::run_traced(p, spec);
    trace.states.last().unwrap().clone()
}

/// Assert that the final-state error against `reference` falls at every dt; return the last.
fn converging_error(
    p: &Problem,
    reference: &[f64],
    dts: &[f64],
    method: impl Fn(f64) -> IntegratorSpec,
) -> f64 {
    let mut last = f64::INFINITY;
    for &dt in dts {
        let spec = method(dt);
        let e = common::max_diff(&final_state(p, &spec), reference);
        assert!(
            e < last,
            "{} dt {dt}: error {e} did not fall (previous {last})",
            spec.name()
        );
        last = e;
    }
    last
}

fn tight(rtol: f64) -> AdaptiveOptions {
    AdaptiveOptions {
        rtol,
        atol: rtol * 1e-2,
        ..Default::default()
    }
}

#[test]
fn baseline_n10_adaptive_codes_agree_and_fixed_step_methods_converge_towards_them() {
    let exp = common::experiment(&[
        "controller.law=\"farthest\"",
        "run.t_max=20",
        "run.output_interval=0.5",
    ]);
    let p = exp.problem().unwrap();
    let d5 = final_state(&p, &IntegratorSpec::Dopri5(tight(1e-10)));
    let d8 = final_state(&p, &IntegratorSpec::Dop853(tight(1e-10)));
    let gap = common::max_diff(&d5, &d8);
    assert!(gap < 1e-7, "dopri5 vs dop853 at rtol 1e-10: {gap}");

    let rk4 = converging_error(&p, &d8, &[4e-4, 2e-4, 1e-4], |dt| IntegratorSpec::Rk4 {
        dt,
    });
    assert!(rk4 < 1e-6, "rk4 dt 1e-4 error {rk4}");
    let euler = converging_error(&p, &d8, &[4e-5, 2e-5, 1e-5], |dt| IntegratorSpec::Euler {
        dt,
    });
    assert!(euler < 1e-2, "euler dt 1e-5 error {euler}");
}

#[test]
fn raw_rk4_and_ideal_sliding_dopri5_agree_on_the_target_distance() {
    let raw = common::experiment(&[
        "run.t_max=30",
        "shepherd.dynamics=\"raw\"",
        "integrator.method=\"rk4\"",
        "integrator.dt=1e-4",
    ]);
    let ideal = common::experiment(&["run.t_max=30"]);
    let (_, a) = common::run_traced(&raw.problem().unwrap(), &raw.integrator);
    let (_, b) = common::run_traced(&ideal.problem().unwrap(), &ideal.integrator);
    let grid = |t: &shepherd::observe::Trace| -> Vec<(f64, f64)> {
        t.samples
            .iter()
            .filter(|s| s.kind == SampleKind::Grid)
            .map(|s| (s.t, s.target_distance))
            .collect()
    };
    let (ga, gb) = (grid(&a), grid(&b));
    assert_eq!(ga.len(), gb.len());
    assert_eq!(ga.len(), 601);
    let worst = ga.iter().zip(&gb).map(|(x, y)| {
        assert_eq!(x.0, y.0);
        (x.1 - y.1).abs()
    });
    let worst = worst.fold(0.0, f64::max);
    assert!(worst < 1e-2, "max | |x_T|raw − |x_T|ideal | = {worst}");
}

#[test]
fn every_adaptive_method_locates_the_same_stop_time() {
    let exp = common::experiment(&[]);
    let p = exp.problem().unwrap();
    let t5 = common::run_traced(&p, &IntegratorSpec::Dopri5(tight(1e-10)))
        .0
        .t_end;
    let t8 = common::run_traced(&p, &IntegratorSpec::Dop853(tight(1e-10)))
        .0
        .t_end;
    assert!((t5 - t8).abs() < 1e-6, "stop times {t5} vs {t8}");
}
