//! One harness: every integration method, at three settings, on each reference problem whose
//! solution is known exactly — a smooth linear system (convergence as the setting tightens,
//! and the state located inside a step), a sheep pushed to the goal (the stop time and the
//! located state) and two sheep relaxing to a collision distance (the collision time).
//!
//! Each method is held to the accuracy its case in `METHODS` states for its settings (`smooth`,
//! `event_time`, and its order where it has a fixed one); a new method is added to `METHODS`
//! and is then checked on every problem.

mod common;

use shepherd::integrate::{IntegratorSpec, Method};
use shepherd::StopReason;

use common::{damped_rotation_exact as rotation_exact, DampedRotation};

/// A method at three settings (coarse to fine) and the error its finest setting must reach
/// on the smooth problem and in located event times.
struct Case {
    method: Method,
    settings: [f64; 3],
    /// Bound on the final-state error of the smooth problem at the finest setting.
    smooth: f64,
    /// Bound on event-time errors at the finest setting.
    event_time: f64,
    /// The order a fixed-step method shows on the smooth problem.
    order: Option<f64>,
}

const METHODS: &[Case] = &[
    Case {
        method: Method::Euler,
        settings: [4e-4, 2e-4, 1e-4],
        smooth: 5e-4,
        event_time: 1e-4,
        order: Some(1.0),
    },
    Case {
        method: Method::Rk4,
        settings: [4e-3, 2e-3, 1e-3],
        smooth: 1e-11,
        event_time: 1e-9,
        order: Some(4.0),
    },
    Case {
        method: Method::Dopri5,
        settings: [1e-6, 1e-8, 1e-11],
        smooth: 1e-10,
        event_time: 1e-10,
        order: None,
    },
    Case {
        method: Method::Dop853,
        settings: [1e-6, 1e-8, 1e-11],
        smooth: 1e-10,
        event_time: 1e-10,
        order: None,
    },
    Case {
        method: Method::Bdf,
        settings: [1e-6, 1e-8, 1e-11],
        smooth: 1e-9,
        event_time: 1e-8,
        order: None,
    },
    Case {
        method: Method::Rkc,
        settings: [1e-6, 1e-8, 1e-11],
        smooth: 1e-7,
        event_time: 1e-7,
        order: None,
    },
    // Without noise Euler–Maruyama is forward Euler (its noisy cases: tests/sde.rs and
    // tests/noise.rs).
    Case {
        method: Method::EulerMaruyama,
        settings: [4e-4, 2e-4, 1e-4],
        smooth: 5e-4,
        event_time: 1e-4,
        order: Some(1.0),
    },
];

fn spec(c: &Case, setting: f64) -> IntegratorSpec {
    c.method.at(setting, 1e-2)
}

/// Errors below this are rounding: they need not fall further.
const ROUNDING: f64 = 1e-10;

#[test]
fn every_method_converges_on_a_smooth_problem_with_a_known_solution() {
    let t_end = 5.0;
    for c in METHODS {
        let errs: Vec<f64> = c
            .settings
            .iter()
            .map(|&s| {
                let mut m = spec(c, s).build(2);
                m.reset(0.0, &[1.0, 0.0]);
                m.advance(&DampedRotation, t_end, &mut |_, _| false)
                    .unwrap();
                assert_eq!(m.t(), t_end, "{}: lands on the target time", c.method);
                common::max_diff(m.state(), &rotation_exact(t_end))
            })
            .collect();
        eprintln!("{}: smooth errors {errs:?}", c.method);
        assert!(
            errs[0] > errs[1] && (errs[1] > errs[2] || errs[2] < ROUNDING),
            "{}: errors fall as the setting tightens: {errs:?}",
            c.method
        );
        assert!(errs[2] < c.smooth, "{}: {errs:?}", c.method);
        if let Some(order) = c.order {
            let observed = (errs[0] / errs[2]).ln() / (c.settings[0] / c.settings[2]).ln();
            assert!(
                (observed - order).abs() < 0.1 * order,
                "{}: order {observed} against {order}",
                c.method
            );
        }
    }
}

#[test]
fn every_method_locates_a_state_inside_its_last_step() {
    for c in METHODS {
        let mut m = spec(c, c.settings[2]).build(2);
        m.reset(0.0, &[1.0, 0.0]);
        m.advance(&DampedRotation, 1.0, &mut |t, _| t > 0.5)
            .unwrap();
        let (ta, _) = m.step_start();
        let tb = m.t();
        assert!(
            ta < tb && tb < 1.0,
            "{}: stopped inside the interval",
            c.method
        );
        let tm = 0.5 * (ta + tb);
        let mut out = [0.0; 2];
        m.state_at(&DampedRotation, tm, &mut out).unwrap();
        let err = common::max_diff(&out, &rotation_exact(tm));
        eprintln!("{}: located state error {err:e}", c.method);
        assert!(err < c.smooth, "{}: located state error {err:e}", c.method);
    }
}

#[test]
fn every_method_locates_the_stop_time_of_a_pushed_sheep() {
    let (p, t_star) = common::pushed_sheep();
    for c in METHODS {
        let mut last = f64::INFINITY;
        for &s in &c.settings {
            let (sum, _) = common::run_traced(&p, &spec(c, s));
            assert_eq!(sum.stop_reason, StopReason::TargetReached, "{}", c.method);
            let err = (sum.t_end - t_star).abs();
            eprintln!("{} {s:e}: stop time error {err:e}", c.method);
            assert!(
                err <= last.max(ROUNDING),
                "{} at {s:e}: {err:e} after {last:e}",
                c.method
            );
            last = err;
            // The located state is on the stop circle, from inside.
            assert!(
                sum.x_T_norm_final <= 0.1 && sum.x_T_norm_final > 0.1 - 1e-8,
                "{}: |x_T| = {}",
                c.method,
                sum.x_T_norm_final
            );
        }
        assert!(
            last < c.event_time,
            "{}: stop time error {last:e}",
            c.method
        );
    }
}

#[test]
fn every_method_locates_the_collision_of_two_relaxing_sheep() {
    let (p, t_star) = common::relaxing_pair();
    for c in METHODS {
        let (sum, _) = common::run_traced(&p, &spec(c, c.settings[2]));
        assert_eq!(sum.stop_reason, StopReason::Collision, "{}", c.method);
        let err = (sum.t_end - t_star).abs();
        eprintln!("{}: collision time error {err:e}", c.method);
        assert!(
            err < c.event_time,
            "{}: collision time error {err:e}",
            c.method
        );
        assert!(sum.min_pair_distance <= 0.8 && sum.min_pair_distance > 0.8 - 1e-8);
    }
}

#[test]
fn the_harness_covers_every_method() {
    let covered: Vec<Method> = METHODS.iter().map(|c| c.method).collect();
    assert_eq!(covered, Method::ALL);
}
