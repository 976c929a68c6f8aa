//! Theorem 2 (V̇ < 0 off the sliding surface), the behaviour of eq. `uy` at its singular
//! points, and the baseline law.

mod common;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use shepherd::control::{ControlInput, Controller, Farthest, Lyapunov, SwarmView};
use shepherd::integrate::Rhs;
use shepherd::Mode;

#[test]
fn lyapunov_derivative_is_negative_at_random_states_off_the_surface() {
    let exp = common::experiment(&["scenario.n_sheep=10"]);
    let problem = exp.problem().unwrap();
    let l = problem.layout();
    let rhs = problem.rhs(Mode::Raw);
    let mut rng = Pcg64::seed_from_u64(2024);
    let mut state = problem.initial.clone();
    let mut d = vec![0.0; state.len()];
    let k1 = problem.params().k1;
    let mut checked = 0;
    while checked < 2000 {
        for v in state.iter_mut() {
            *v = rng.random_range(-20.0..20.0);
        }
        // Half the shepherds near the target, to exercise the γ2 branch.
        if checked % 2 == 0 {
            let x_t = l.sheep(&state, problem.target());
            let r = rng.random_range(0.01..0.5);
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            l.set_shepherd(&mut state, [x_t[0] + r * a.cos(), x_t[1] + r * a.sin()]);
        }
        let e = problem.tracking_error_of(&state, 0);
        let ne = e[0].hypot(e[1]);
        if ne < 1e-9 {
            continue;
        }
        rhs.eval(0.0, &state, &mut d);
        let x_t = l.sheep(&state, problem.target());
        let xdot = [d[problem.target()], d[l.n + problem.target()]];
        let ydot = [d[2 * l.n], d[2 * l.n + 1]];
        let eh = [e[0] / ne, e[1] / ne];
        // V̇ = ∇V·f with ∇_{x_T}V = x_T + K1·ê_y, ∇_y V = −ê_y (eq. dotv<0).
        let vdot = (x_t[0] + k1 * eh[0]) * xdot[0] + (x_t[1] + k1 * eh[1]) * xdot[1]
            - (eh[0] * ydot[0] + eh[1] * ydot[1]);
        assert!(vdot < 0.0, "V̇ = {vdot} ≥ 0 at state {state:?}");
        checked += 1;
    }
}

/// The laws under test read no sheep positions.
const NO_SWARM: SwarmView<'static> = SwarmView {
    xs: &[],
    ys: &[],
    target: 0,
    origin: [0.0, 0.0],
};

#[test]
fn lyapunov_law_uses_the_equivalent_control_on_the_surface_and_is_nan_at_the_target() {
    let lyap = Lyapunov::new(Default::default());
    let k1 = lyap.params.k1;
    let on = ControlInput {
        x_t: [2.0, 1.0],
        y: [2.0 * k1, k1],
        w_t: [0.3, -0.2],
        xdot_t: [0.5, 0.25],
        swarm: NO_SWARM,
    };
    assert_eq!(lyap.control(&on), [k1 * 0.5, k1 * 0.25]);
    let off = ControlInput {
        y: [0.0, 0.0],
        ..on
    };
    let u = lyap.control(&off);
    let gain = lyap.sliding_gain(&off).unwrap();
    assert!(
        ((u[0].hypot(u[1])) - gain).abs() < 1e-12 * gain,
        "|u_y| is the switching gain"
    );
    // Points along e_y = K1 x_T − y = (3, 1.5).
    assert!((u[0] / u[1] - 2.0).abs() < 1e-12 && u[0] > 0.0);
    let at = ControlInput { y: on.x_t, ..on };
    assert!(lyap.control(&at).iter().all(|v| v.is_nan()));
}

#[test]
fn farthest_baseline_approaches_from_afar_backs_off_when_close_and_pushes_away_from_the_goal() {
    let f = Farthest {
        c1: 2.0,
        c2: 0.5,
        c3: 0.0,
    };
    let s = |y: [f64; 2]| ControlInput {
        x_t: [10.0, 0.0],
        y,
        w_t: [0.0; 2],
        xdot_t: [0.0; 2],
        swarm: NO_SWARM,
    };
    assert!(
        f.control(&s([14.0, 0.0]))[0] < 0.0,
        "far: towards the target"
    );
    assert!(f.control(&s([10.2, 0.0]))[0] > 0.0, "close: backs off");
    // Equilibrium distance sqrt(C2/C1) = 0.5.
    assert!(f.control(&s([10.5, 0.0]))[0].abs() < 1e-12);
    let g = Farthest {
        c1: 1e-9,
        c2: 1e-9,
        c3: 1.0,
    };
    let u = g.control(&s([12.0, 5.0]));
    assert!((u[0] - 12.0 / 13.0).abs() < 1e-6 && (u[1] - 5.0 / 13.0).abs() < 1e-6);
    assert!(Farthest::default()
        .control(&s([10.0, 0.0]))
        .iter()
        .all(|v| v.is_nan()));
}
