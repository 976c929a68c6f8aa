//! Events are located in time (not snapped to step ends), on cases with known crossing times.

mod common;

use shepherd::integrate::{AdaptiveOptions, IntegratorSpec};
use shepherd::model::ModelParams;
use shepherd::observe::{EventKind, SampleKind};
use shepherd::{Mode, ShepherdDynamics, StopReason};

fn methods() -> Vec<IntegratorSpec> {
    let tight = AdaptiveOptions {
        rtol: 1e-12,
        atol: 1e-14,
        ..Default::default()
    };
    vec![
        IntegratorSpec::Rk4 { dt: 1e-3 },
        IntegratorSpec::Dopri5(tight.clone()),
        IntegratorSpec::Dop853(tight),
    ]
}

#[test]
fn stop_event_is_located_to_1e_9_in_time_and_ends_the_output_grid() {
    // The stop time per method and setting is the harness's (every method locates the collision
    // of the relaxing pair there too); here: what the run's samples look like around it.
    let (p, t_star) = common::pushed_sheep();
    for spec in methods() {
        let (s, trace) = common::run_traced(&p, &spec);
        assert_eq!(s.stop_reason, StopReason::TargetReached, "{}", spec.name());
        assert!(
            (s.t_end - t_star).abs() < 1e-9,
            "{}: t_end {} vs {t_star}",
            spec.name(),
            s.t_end
        );
        assert!(s.x_T_norm_final <= 0.1 && s.x_T_norm_final > 0.1 - 1e-8);
        let last = trace.samples.last().unwrap();
        assert_eq!(last.kind, SampleKind::Event);
        assert_eq!(
            trace.events.last().unwrap().kind,
            EventKind::Stop(StopReason::TargetReached)
        );
        // The output grid before the event is intact: samples at k·0.05.
        let grid: Vec<f64> = trace
            .samples
            .iter()
            .filter(|p| p.kind == SampleKind::Grid)
            .map(|p| p.t)
            .collect();
        assert_eq!(grid.len(), (t_star / 0.05).floor() as usize + 1);
        assert!(grid
            .iter()
            .enumerate()
            .all(|(k, &t)| (t - k as f64 * 0.05).abs() < 1e-12));
    }
}

#[test]
fn ideal_sliding_enters_once_and_then_keeps_the_shepherd_on_y_d() {
    let exp = common::experiment(&["run.t_max=5"]);
    let p = exp.problem().unwrap();
    assert!(matches!(p.dynamics, ShepherdDynamics::IdealSliding { .. }));
    let (s, trace) = common::run_traced(&p, &exp.integrator);
    let entry = s
        .sliding_entry_time
        .expect("the shepherd reaches the surface");
    assert!(entry > 0.0 && entry < 0.01, "reaching is fast: {entry}");
    let entries = trace
        .events
        .iter()
        .filter(|e| e.kind == EventKind::SlidingEntry)
        .count();
    assert_eq!(entries, 1);
    for (pt, state) in trace.samples.iter().zip(&trace.states) {
        if pt.t > entry {
            assert_eq!(pt.mode, Mode::Sliding);
            // RK stages preserve the linear invariant y − K1·x_T exactly, up to rounding.
            assert!(
                pt.tracking_error < 1e-10,
                "|e_y| = {} at t = {}",
                pt.tracking_error,
                pt.t
            );
            assert!(pt.sliding_margin.unwrap() >= 0.0);
            assert!((pt.v - 0.5 * p.target_distance(state).powi(2)).abs() < 1e-9);
        }
    }
}

#[test]
fn an_overflowing_state_stops_the_run_as_non_finite_and_says_when() {
    // A shepherd law that asks for the largest finite speed overflows the RK4 update.
    #[derive(Debug)]
    struct Runaway;
    impl shepherd::control::Controller for Runaway {
        fn name(&self) -> &'static str {
            "runaway"
        }
        fn control(&self, _: &shepherd::control::ControlInput) -> [f64; 2] {
            [f64::MAX, 0.0]
        }
    }
    let mut p = common::still_problem(
        ModelParams::default(),
        &[[1.0, 0.0], [3.0, 0.0]],
        [5.0, 5.0],
        1.0,
    );
    p.controller = std::sync::Arc::new(Runaway);
    let (s, trace) = common::run_traced(&p, &IntegratorSpec::Rk4 { dt: 1e-3 });
    assert_eq!(s.stop_reason, StopReason::NonFinite);
    let msg = s.failure.unwrap();
    assert!(
        msg.contains("non-finite") && msg.contains("in the step from t = "),
        "{msg}"
    );
    assert!(msg.contains("shepherd position"), "{msg}");
    assert_eq!(s.t_end, 0.0, "the last finite state is the initial one");
    assert!(
        s.x_T_final.iter().all(|v| v.is_finite()),
        "the summary keeps the last finite state"
    );
    assert_eq!(
        trace.events.last().unwrap().kind,
        EventKind::Stop(StopReason::NonFinite)
    );
}

#[test]
fn the_step_limit_stops_the_run_with_max_steps() {
    let exp = common::experiment(&["integrator.max_steps=50"]);
    let (s, _) = common::run_experiment(&exp);
    assert_eq!(s.stop_reason, StopReason::MaxSteps);
    assert_eq!(s.stats.steps_accepted, 50);
    assert!(s.failure.unwrap().contains("max_steps = 50"));
}
