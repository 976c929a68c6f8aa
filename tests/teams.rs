//! Teams: M shepherds and K targets. The summed force law against an independent evaluation,
//! the team's Lyapunov law (both targets in, each shepherd sliding on its own surface, V per
//! target falling off the surface), the located per-target entries, the team laws' choices,
//! one shepherd with one target as it always was, and where episodes start (random target
//! and shepherd starts, the settled start).

mod common;

use std::sync::Arc;

use shepherd::config::Experiment;
use shepherd::control::{
    ArcFormation, ControlInput, Controller, Farthest, FarthestAssigned, FarthestSectors, Lyapunov,
    LyapunovArc, Target, TeamInput,
};
use shepherd::model::forces::{f_y, phi_a, phi_b};
use shepherd::model::{ModelParams, Vec2};
use shepherd::observe::Trace;
use shepherd::run::{run_experiment, EventKind, Limits, RunRequest, StopReason};

/// Shepherds that move at fixed velocities, one each.
#[derive(Debug)]
struct Fixed(Vec<Vec2>);

impl Controller for Fixed {
    fn name(&self) -> &str {
        "fixed"
    }
    fn control(&self, _: &ControlInput<'_>) -> Vec2 {
        self.0[0]
    }
    fn control_team(&self, _: &TeamInput<'_>, out: &mut [Vec2]) {
        out.copy_from_slice(&self.0);
    }
}

/// The sheep's velocities with shepherds at `ys`, from the readable force laws alone
/// (eqs. `phia`, `phi_b_bounded`, `fyi`), summed pair by pair: independent of the kernel.
fn reference_rhs(p: &ModelParams, sheep: &[Vec2], ys: &[Vec2]) -> Vec<Vec2> {
    sheep
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let mut v = [0.0, 0.0];
            for (_, &z) in sheep.iter().enumerate().filter(|(j, _)| *j != i) {
                let d = [x[0] - z[0], x[1] - z[1]];
                let (a, b) = (phi_a(p, d), phi_b(p, d));
                v = [v[0] + a[0] + b[0], v[1] + a[1] + b[1]];
            }
            for y in ys {
                let f = f_y(p, [x[0] - y[0], x[1] - y[1]]);
                v = [v[0] + f[0], v[1] + f[1]];
            }
            v
        })
        .collect()
}

#[test]
fn three_shepherds_push_the_sheep_with_the_sum_of_their_force_laws() {
    let starts = [[3.0, 3.5], [0.5, 4.0], [4.5, 0.2]];
    let velocities = vec![[-0.4, -0.3], [0.2, -0.5], [-0.6, 0.1]];
    let exp = common::experiment(&[
        "scenario.n_sheep=6",
        "scenario.side=4.0",
        "scenario.target_start=[1.0, 1.5]",
        "scenario.n_shepherds=3",
        "scenario.shepherd_starts=[[3.0, 3.5], [0.5, 4.0], [4.5, 0.2]]",
        "controller.law=\"farthest\"",
        "integrator.method=\"dop853\"",
        "integrator.rtol=1e-11",
        "integrator.atol=1e-12",
        "run.t_max=2.0",
        "run.stop_radius=0.0",
    ]);
    let sheep0 = exp.sheep_positions().unwrap();
    let mut problem = exp.problem().unwrap();
    problem.controller = Arc::new(Fixed(velocities.clone()));
    let (summary, trace) = common::run_traced(&problem, &exp.integrator);
    assert_eq!(summary.stop_reason, StopReason::TMax);
    // The reference: RK4 on the sheep alone, the shepherds where their fixed velocities take
    // them (y_j(t) = y_j(0) + v_j t), steps of 1e-5.
    let p = exp.model;
    let ys = |t: f64| -> Vec<Vec2> {
        starts
            .iter()
            .zip(&velocities)
            .map(|(y, v)| [y[0] + v[0] * t, y[1] + v[1] * t])
            .collect()
    };
    let mut x = sheep0.clone();
    let h: f64 = 1e-5;
    let steps = (2.0 / h).round() as usize;
    let add = |x: &[Vec2], k: &[Vec2], s: f64| -> Vec<Vec2> {
        x.iter()
            .zip(k)
            .map(|(a, b)| [a[0] + s * b[0], a[1] + s * b[1]])
            .collect()
    };
    for i in 0..steps {
        let t = i as f64 * h;
        let k1 = reference_rhs(&p, &x, &ys(t));
        let k2 = reference_rhs(&p, &add(&x, &k1, h / 2.0), &ys(t + h / 2.0));
        let k3 = reference_rhs(&p, &add(&x, &k2, h / 2.0), &ys(t + h / 2.0));
        let k4 = reference_rhs(&p, &add(&x, &k3, h), &ys(t + h));
        for (j, xj) in x.iter_mut().enumerate() {
            for c in 0..2 {
                xj[c] += h / 6.0 * (k1[j][c] + 2.0 * k2[j][c] + 2.0 * k3[j][c] + k4[j][c]);
            }
        }
    }
    let end = trace.states.last().unwrap();
    let l = problem.layout();
    let worst = (0..6)
        .map(|i| {
            let s = l.sheep(end, i);
            (s[0] - x[i][0]).abs().max((s[1] - x[i][1]).abs())
        })
        .fold(0.0, f64::max);
    // 8e-11 here; the reference converges as h^2.5 (the force laws' kinks).
    assert!(worst < 1e-9, "sheep differ from the reference by {worst:e}");
    for (j, y) in ys(2.0).iter().enumerate() {
        let got = l.shepherd_at(end, j);
        assert!((got[0] - y[0]).abs() < 1e-12 && (got[1] - y[1]).abs() < 1e-12);
    }
    // The three pushes matter: with the shepherds far away the sheep end elsewhere.
    assert!((0..6).any(|i| {
        let s = l.sheep(end, i);
        (s[0] - sheep0[i][0]).hypot(s[1] - sheep0[i][1]) > 1e-3
    }));
}

/// Two sheep, both targets, their goals 0.7 apart (the pair's own spacing), two shepherds.
fn two_targets(extra: &[&str]) -> Experiment {
    let mut s = vec![
        "scenario.n_sheep=2",
        "scenario.n_shepherds=2",
        "scenario.n_targets=2",
        "scenario.goals=[[-0.35, 0.0], [0.35, 0.0]]",
        "scenario.seed=3",
        "run.stop_radius=0.15",
        "model.K1=3.0",
    ];
    s.extend_from_slice(extra);
    common::experiment(&s)
}

#[test]
fn the_team_lyapunov_law_brings_both_targets_in_each_shepherd_sliding_on_its_own() {
    let exp = two_targets(&[]);
    let (s, trace) = common::run_experiment(&exp);
    assert_eq!(s.stop_reason, StopReason::TargetReached, "{:?}", s.failure);
    assert_eq!((s.n_shepherds, s.n_targets), (2, 2));
    // Each target's entry is located: at its time the target is on its stop circle.
    let problem = exp.problem().unwrap();
    let ins: Vec<_> = trace
        .events
        .iter()
        .filter(|e| e.kind == EventKind::TargetIn)
        .collect();
    assert_eq!(
        ins.len(),
        1,
        "the first target in is logged, the second ends the run"
    );
    let k = ins[0].target.unwrap();
    assert_eq!(s.target_reached_times[k], Some(ins[0].t));
    let at = trace
        .samples
        .iter()
        .position(|p| p.t == ins[0].t)
        .expect("a sample at the event");
    let d = problem.target_distance_of(&trace.states[at], k);
    assert!((d - 0.15).abs() < 1e-6, "target {k} at {d} when it came in");
    assert_eq!(
        s.target_reached_times
            .iter()
            .flatten()
            .fold(0.0f64, |a, &b| a.max(b)),
        s.t_end
    );
    // Each shepherd reached its own surface, at its own located time, and stays on it.
    let mut entries: Vec<_> = trace
        .events
        .iter()
        .filter(|e| e.kind == EventKind::SlidingEntry)
        .collect();
    entries.sort_by_key(|e| e.shepherd);
    assert_eq!(
        entries.iter().map(|e| e.shepherd).collect::<Vec<_>>(),
        vec![Some(0), Some(1)]
    );
    for (j, e) in entries.iter().enumerate() {
        assert_eq!(s.sliding_entry_times[j], Some(e.t));
        for (pt, st) in trace.samples.iter().zip(&trace.states) {
            if pt.t > e.t && s.sliding_exits_each[j] == 0 {
                let err = problem.tracking_error_of(st, j);
                assert!(
                    err[0].hypot(err[1]) < 1e-9,
                    "shepherd {j} off its surface at {}",
                    pt.t
                );
            }
        }
    }
}

#[test]
fn each_targets_v_falls_while_its_shepherd_is_off_its_surface() {
    // Theorem 2's argument with w_T counting the other shepherds' pushes: for shepherd j raw
    // on target j, V_j = ½|x_j|² + |e_j| has V̇_j < 0 at every state where e_j ≠ 0 — the law
    // cancels everything that moves the target but its own push, wherever the others are.
    let exp = two_targets(&["scenario.n_sheep=6"]);
    let problem = exp.problem().unwrap();
    let l = problem.layout();
    let k1 = exp.model.k1;
    let rhs = problem.rhs(shepherd::Mode::Raw);
    let mut state = problem.initial.clone();
    let mut d = vec![0.0; state.len()];
    let mut seed = 11u64;
    let mut rand = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut checked = 0;
    while checked < 2000 {
        for v in state.iter_mut() {
            *v = 20.0 * rand() - 10.0;
        }
        shepherd::integrate::Rhs::eval(&rhs, 0.0, &state, &mut d);
        for j in 0..2 {
            let t = problem.targets[j];
            let (x, g) = (l.sheep(&state, t.index), t.goal);
            let x = [x[0] - g[0], x[1] - g[1]];
            let e = problem.tracking_error_of(&state, j);
            let ne = e[0].hypot(e[1]);
            let y = l.shepherd_at(&state, j);
            if ne < 1e-6 || (x[0] + g[0] - y[0]).hypot(x[1] + g[1] - y[1]) < 1e-3 {
                continue;
            }
            let xdot = [d[t.index], d[l.n + t.index]];
            let u = [d[2 * l.n + 2 * j], d[2 * l.n + 2 * j + 1]];
            let eh = [e[0] / ne, e[1] / ne];
            let vdot = x[0] * xdot[0]
                + x[1] * xdot[1]
                + eh[0] * (k1 * xdot[0] - u[0])
                + eh[1] * (k1 * xdot[1] - u[1]);
            assert!(vdot < 0.0, "V̇_{j} = {vdot} at {state:?}");
            checked += 1;
        }
    }
}

/// A team's input with its targets at rest (`zero` as both w and ẋ): what the laws that
/// place their shepherds by positions alone are tested on.
fn at_rest<'a>(
    targets: &'a [Target],
    zero: &'a [Vec2],
    shepherds: &'a [f64],
    xs: &'a [f64],
    ys: &'a [f64],
    p: &'a ModelParams,
) -> TeamInput<'a> {
    TeamInput {
        targets,
        w: zero,
        xdot: zero,
        shepherds,
        xs,
        ys,
        model: p,
    }
}

#[test]
fn farthest_assigned_shares_the_targets_out_and_farthest_chases_one() {
    let xs = [0.0, 5.0, 1.0, 9.0];
    let ys = [0.0, 0.0, 1.0, 0.0];
    let targets = [
        Target {
            index: 1,
            goal: [0.0, 0.0],
        },
        Target {
            index: 3,
            goal: [0.0, 0.0],
        },
        Target {
            index: 2,
            goal: [0.0, 0.0],
        },
    ];
    let zero = [[0.0; 2]; 3];
    let p = ModelParams::default();
    let team = |shepherds| at_rest(&targets, &zero, shepherds, &xs, &ys, &p);
    // Ranked farthest first: target 1 (sheep 3, 9 away), target 0 (5), target 2 (√2). The
    // shepherd nearest sheep 3 takes it, then the nearest free one sheep 1.
    let s = [8.0, 1.0, 6.0, 1.0];
    assert_eq!(FarthestAssigned::assignment(&team(&s[..])), vec![1, 0]);
    let s = [4.0, 0.0, 9.0, 2.0, 0.0, 3.0];
    assert_eq!(FarthestAssigned::assignment(&team(&s[..])), vec![0, 1, 2]);
    // With more shepherds than targets, a second round.
    let s = [9.0, 1.0, 5.0, 1.0, 9.0, 5.0, 1.0, 3.0];
    let a = FarthestAssigned::assignment(&team(&s[..8]));
    assert_eq!(a.len(), 4);
    assert!([0, 1, 2].iter().all(|k| a.contains(k)), "{a:?}");
    // `farthest` puts every shepherd on the farthest target (1), `farthest_assigned` each on
    // its assignment: their velocities are the one-target law's on those targets.
    let s = [8.0, 1.0, 6.0, 1.0];
    let t = team(&s[..]);
    let law = Farthest {
        c1: 2.0,
        c2: 0.5,
        c3: 1.0,
    };
    let mut out = [[0.0; 2]; 2];
    law.control_team(&t, &mut out);
    for (j, u) in out.iter().enumerate() {
        assert_eq!(*u, law.control(&t.input_on(j, 1)), "farthest, shepherd {j}");
    }
    FarthestAssigned(law).control_team(&t, &mut out);
    for (j, (u, k)) in out.iter().zip([1, 0]).enumerate() {
        assert_eq!(
            *u,
            law.control(&t.input_on(j, k)),
            "farthest_assigned, shepherd {j}"
        );
    }
}

#[test]
fn the_arc_formation_spreads_each_targets_shepherds_behind_it_facing_its_goal() {
    // Target 0 (sheep 1) at (4, 5) with its goal at (1, 1): 5 from it, "behind" is the
    // direction (0.6, 0.8). Target 1 (sheep 2) at (−2, 0) with its goal at (0, 0).
    let xs = [0.0, 4.0, -2.0];
    let ys = [0.0, 5.0, 0.0];
    let targets = [
        Target {
            index: 1,
            goal: [1.0, 1.0],
        },
        Target {
            index: 2,
            goal: [0.0, 0.0],
        },
    ];
    let zero = [[0.0; 2]; 2];
    let p = ModelParams::default();
    let law = ArcFormation {
        standoff: 2.0,
        spread: std::f64::consts::FRAC_PI_2,
        gain: 3.0,
    };
    // The arc's points, by angle from the target's away-from-goal direction: shepherds
    // 0, 2, 4 on target 0 at −π/4, 0, π/4; shepherds 1, 3 on target 1 at −π/4, π/4.
    let point = |target: Vec2, goal: Vec2, phi: f64| {
        let theta = (target[1] - goal[1]).atan2(target[0] - goal[0]) + phi;
        [target[0] + 2.0 * theta.cos(), target[1] + 2.0 * theta.sin()]
    };
    let q = std::f64::consts::FRAC_PI_4;
    let points = [
        point([4.0, 5.0], [1.0, 1.0], -q),
        point([-2.0, 0.0], [0.0, 0.0], -q),
        point([4.0, 5.0], [1.0, 1.0], 0.0),
        point([-2.0, 0.0], [0.0, 0.0], q),
        point([4.0, 5.0], [1.0, 1.0], q),
    ];
    let team = |shepherds: &[f64], out: &mut [Vec2]| {
        law.control_team(&at_rest(&targets, &zero, shepherds, &xs, &ys, &p), out);
    };
    // Shepherds on their points stay there.
    let on: Vec<f64> = points.iter().flatten().copied().collect();
    let mut out = [[1.0; 2]; 5];
    team(&on, &mut out);
    for (j, u) in out.iter().enumerate() {
        assert!(
            u[0].abs() < 1e-12 && u[1].abs() < 1e-12,
            "shepherd {j}: {u:?}"
        );
    }
    // Elsewhere each closes on its point with the gain.
    let off: Vec<f64> = (0..10).map(|i| i as f64 - 3.0).collect();
    team(&off, &mut out);
    for (j, u) in out.iter().enumerate() {
        let y = [off[2 * j], off[2 * j + 1]];
        let want = [3.0 * (points[j][0] - y[0]), 3.0 * (points[j][1] - y[1])];
        assert!(
            (u[0] - want[0]).abs() < 1e-12 && (u[1] - want[1]).abs() < 1e-12,
            "shepherd {j}: {u:?} against {want:?}"
        );
    }
    // Every point is the standoff from its target and farther from the goal than the target.
    for (j, pt) in points.iter().enumerate() {
        let (x, g) = if j % 2 == 0 {
            ([4.0, 5.0], [1.0, 1.0])
        } else {
            ([-2.0, 0.0], [0.0, 0.0])
        };
        let d = |a: Vec2, b: Vec2| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert!((d(*pt, x) - 2.0).abs() < 1e-12);
        assert!(
            d(*pt, g) > d(x, g),
            "shepherd {j}'s point is not behind its target"
        );
    }
    // A lone shepherd drives from straight behind: `control` is the team law for M = K = 1.
    let one = [Target {
        index: 1,
        goal: [1.0, 1.0],
    }];
    let y = [9.0, 9.0];
    let t = at_rest(&one, &zero[..1], &y, &xs, &ys, &p);
    let mut u = [[0.0; 2]; 1];
    law.control_team(&t, &mut u);
    assert_eq!(u[0], law.control(&t.input(0)));
    let behind = point([4.0, 5.0], [1.0, 1.0], 0.0);
    assert!((u[0][0] - 3.0 * (behind[0] - 9.0)).abs() < 1e-12);
}

#[test]
fn a_switching_team_law_is_warned_of_unless_it_is_sampled() {
    // farthest_assigned with three shepherds on two targets switches a shepherd between the
    // targets as their distances cross; in continuous time it chatters there.
    let base = [
        "scenario.n_sheep=20",
        "scenario.n_shepherds=3",
        "scenario.n_targets=2",
        "scenario.goals=[[-0.35, 0.0], [0.35, 0.0]]",
        "controller.law=\"farthest_assigned\"",
        "integrator.method=\"rkc\"",
        "run.t_max=60.0",
        "run.stop_radius=0.15",
    ];
    let switching = |w: &[String]| w.iter().any(|w| w.contains("controller.sample_period"));
    let raw = common::experiment(&[&base[..], &["integrator.max_steps=200000"]].concat());
    assert!(switching(&raw.warnings), "{:?}", raw.warnings);
    // It names the law and suggests the run's own output interval as the period.
    let w = raw
        .warnings
        .iter()
        .find(|w| switching(&[w.to_string()]))
        .unwrap();
    assert!(w.contains("law farthest_assigned switches"), "{w}");
    assert!(w.contains("controller.sample_period = 0.05"), "{w}");
    let slow = common::experiment(&[&base[..], &["run.output_interval=0.2"]].concat());
    assert!(
        slow.warnings
            .iter()
            .any(|w| w.contains("controller.sample_period = 0.2")),
        "{:?}",
        slow.warnings
    );
    // The warning is true: the steps collapse and the run ends at its step limit early.
    let s = raw
        .run(&mut Trace::default(), &Limits::default())
        .expect("a run that ends at its step limit has a summary");
    assert_eq!(s.stop_reason, StopReason::MaxSteps, "{:?}", s.failure);
    assert!(s.t_end < 60.0);
    // Sampled, no warning, and the run goes to its end in far fewer steps.
    let sampled = common::experiment(&[&base[..], &["controller.sample_period=0.05"]].concat());
    assert!(!switching(&sampled.warnings), "{:?}", sampled.warnings);
    let (s, _) = common::run_experiment(&sampled);
    assert_ne!(s.stop_reason, StopReason::MaxSteps, "{:?}", s.failure);
    assert!(
        s.stats.steps_accepted < 100_000,
        "{}",
        s.stats.steps_accepted
    );
    // One target: farthest_assigned is farthest, which does not switch.
    let one = common::experiment(&[base[0], base[1], base[4], base[5]]);
    assert!(!switching(&one.warnings), "{:?}", one.warnings);
}

#[test]
fn one_shepherd_and_one_target_are_the_papers_problem_with_its_summary_and_columns() {
    // Given explicitly or not, one shepherd and one target at the origin: the same run, its
    // summary without a team's fields, its CSV with the columns it always had.
    let plain = common::experiment(&["run.t_max=5"]);
    let explicit = common::experiment(&[
        "run.t_max=5",
        "scenario.n_shepherds=1",
        "scenario.n_targets=1",
        "scenario.goals=[[0.0, 0.0]]",
        "scenario.targets=[0]",
    ]);
    let (a, _) = common::run_experiment(&plain);
    let (b, _) = common::run_experiment(&explicit);
    let strip = |s: &shepherd::Summary| {
        let mut v = serde_json::to_value(s).unwrap();
        v.as_object_mut().unwrap().remove("wall_s");
        v
    };
    assert_eq!(strip(&a), strip(&b));
    let keys: Vec<String> = strip(&a).as_object().unwrap().keys().cloned().collect();
    for team_key in [
        "n_shepherds",
        "n_targets",
        "targets_final",
        "shepherds_final",
        "target_reached_times",
        "sliding_entry_times",
        "sliding_exits_each",
    ] {
        assert!(
            !keys.contains(&team_key.to_string()),
            "{team_key} in a one-shepherd summary"
        );
    }
    assert!(a
        .events
        .iter()
        .all(|e| e.shepherd.is_none() && e.target.is_none()));
    assert_eq!(
        csv_of(&plain).lines().next().unwrap(),
        "t,kind,mode,step,target_x,target_y,shepherd_x,shepherd_y,V,target_distance,\
         tracking_error,min_pair_distance,shepherd_speed,sliding_margin,step_size,rhs_evals"
    );
}

/// The CSV a run of `exp` writes.
fn csv_of(exp: &Experiment) -> String {
    let dir = tempfile::tempdir().unwrap();
    let r = run_experiment(
        exp,
        RunRequest {
            outputs: shepherd::record::Outputs {
                csv: true,
                ..Default::default()
            },
            dir: Some(dir.path().into()),
            ..RunRequest::default()
        },
    )
    .unwrap();
    std::fs::read_to_string(r.files.csv.unwrap()).unwrap()
}

#[test]
fn a_teams_csv_has_a_column_pair_per_target_and_shepherd() {
    let exp = two_targets(&[
        "run.t_max=1",
        "scenario.n_sheep=5",
        "scenario.n_shepherds=3",
        "scenario.n_targets=3",
        "scenario.goals=[[0.0,0.0],[1.0,0.0],[2.0,0.0]]",
        "controller.law=\"farthest_assigned\"",
    ]);
    let csv = csv_of(&exp);
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with(
            "t,kind,step,target_0_x,target_0_y,target_1_x,target_1_y,target_2_x,target_2_y,\
         shepherd_0_x,shepherd_0_y,shepherd_0_mode,shepherd_1_x"
        ),
        "{header}"
    );
    let cols = header.split(',').count();
    assert!(csv.lines().all(|l| l.split(',').count() == cols));
    // The first row: the targets and shepherds where the experiment puts them.
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let sheep = exp.sheep_positions().unwrap();
    for (k, t) in exp.team.targets.iter().enumerate() {
        let x: f64 = row[3 + 2 * k].parse().unwrap();
        assert_eq!(x, sheep[t.index][0]);
    }
    let y0: f64 = row[9].parse().unwrap();
    assert_eq!(y0, exp.team.shepherd_starts[0][0]);
}

#[test]
fn a_team_is_placed_as_documented_and_adding_shepherds_moves_no_sheep() {
    let one = common::experiment(&["scenario.n_sheep=20"]);
    let team = common::experiment(&[
        "scenario.n_sheep=20",
        "scenario.n_shepherds=4",
        "scenario.n_targets=3",
        "controller.law=\"farthest\"",
    ]);
    assert_eq!(
        one.sheep_positions().unwrap(),
        team.sheep_positions().unwrap()
    );
    let ids: Vec<usize> = team.team.targets.iter().map(|t| t.index).collect();
    assert_eq!(ids, [0, 1, 2]);
    let starts = &team.team.shepherd_starts;
    assert_eq!(starts[0], [17.0, 17.0]);
    for y in &starts[1..] {
        // On a far edge of the square, its far half.
        let on_edge = (y[0] == 17.0 && y[1] >= 8.5) || (y[1] == 17.0 && y[0] >= 8.5);
        assert!(on_edge, "{y:?}");
    }
    // Seeded: another seed, other starts.
    let other = common::experiment(&[
        "scenario.n_sheep=20",
        "scenario.n_shepherds=4",
        "scenario.seed=2",
        "controller.law=\"farthest\"",
    ]);
    assert_ne!(other.team.shepherd_starts[1], starts[1]);
    // Target starts given: each target there.
    let given = common::experiment(&[
        "scenario.n_targets=2",
        "scenario.target_starts=[[2.0, 3.0], [12.0, 1.0]]",
        "controller.law=\"farthest\"",
    ]);
    let sheep = given.sheep_positions().unwrap();
    assert_eq!((sheep[0], sheep[1]), ([2.0, 3.0], [12.0, 1.0]));
}

#[test]
fn a_sweep_varies_the_team_size_under_a_law_other_than_the_files() {
    // The file's law is the default (lyapunov, which refuses M ≠ K); the sweep runs the
    // baseline, so its cells of two and three shepherds are valid, and each task has its team.
    let sets: Vec<String> = [
        "sweep.n_sheep=[6]",
        "sweep.seeds=[1, 2]",
        "sweep.controllers=[\"farthest\"]",
        "sweep.vary={\"scenario.n_shepherds\"=[1, 2, 3]}",
        "run.t_max=2.0",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let def = shepherd::study::sweep::SweepDef::load(None, &sets).expect("valid sweep");
    let teams: Vec<usize> = def
        .tasks()
        .iter()
        .map(|t| def.experiment(t).unwrap().n_shepherds())
        .collect();
    assert_eq!(teams, [1, 1, 2, 2, 3, 3]);
    // A law of the sweep that refuses a cell is still named.
    let mut bad = sets.clone();
    bad[2] = "sweep.controllers=[\"farthest\", \"lyapunov\"]".into();
    let e = shepherd::study::sweep::SweepDef::load(None, &bad).unwrap_err();
    assert!(
        e.message.contains("scenario.n_shepherds = 2"),
        "{}",
        e.message
    );
}

#[test]
fn a_goal_layout_places_the_goals_for_any_number_of_targets() {
    // Under a law that takes any team (lyapunov needs M = K).
    let arc = |sets: &[&str]| {
        let mut all = vec!["controller.law=\"arc\""];
        all.extend_from_slice(sets);
        load(&all)
    };
    let goals = |sets: &[&str]| -> Vec<Vec2> {
        arc(sets)
            .unwrap()
            .team
            .targets
            .iter()
            .map(|t| t.goal)
            .collect()
    };
    let near = |a: Vec2, b: Vec2| (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12;
    // Three goals on the circle of radius 2, 120° apart from (2, 0).
    let c = goals(&["scenario.n_targets=3", "scenario.goal_circle=2.0"]);
    let h = 3f64.sqrt();
    for (g, want) in c.iter().zip([[2.0, 0.0], [-1.0, h], [-1.0, -h]]) {
        assert!(near(*g, want), "{c:?}");
    }
    // Three on a line 1.5 apart, centred on the origin; one target's goal is the origin.
    let l = goals(&["scenario.n_targets=3", "scenario.goal_line=1.5"]);
    for (g, want) in l.iter().zip([[-1.5, 0.0], [0.0, 0.0], [1.5, 0.0]]) {
        assert!(near(*g, want), "{l:?}");
    }
    assert!(near(goals(&["scenario.goal_line=1.5"])[0], [0.0, 0.0]));
    // So a sweep varies the number of targets alone, each cell with goals of its own.
    let sets = [
        "sweep.n_sheep=[8]",
        "sweep.seeds=[1, 1]",
        "sweep.controllers=[\"farthest_assigned\"]",
        "sweep.vary={\"scenario.n_targets\"=[1, 2, 4]}",
        "scenario.goal_circle=1.5",
        "scenario.n_shepherds=2",
        "run.t_max=1.0",
    ]
    .map(String::from);
    let def = shepherd::study::sweep::SweepDef::load(None, &sets).expect("valid sweep");
    let mut ks = Vec::new();
    for t in def.tasks() {
        let g: Vec<Vec2> = def
            .experiment(&t)
            .unwrap()
            .team
            .targets
            .iter()
            .map(|t| t.goal)
            .collect();
        for (a, b) in (0..g.len()).flat_map(|a| (a + 1..g.len()).map(move |b| (a, b))) {
            let d = (g[a][0] - g[b][0]).hypot(g[a][1] - g[b][1]);
            assert!(d > 0.2, "goals {a} and {b} of {g:?} are {d} apart");
        }
        ks.push(g.len());
    }
    assert_eq!(ks, [1, 2, 4]);
    // Refused, naming the key: two layouts, a layout whose goals crowd within 2·stop_radius,
    // a size that is not positive.
    for (sets, key, says) in [
        (
            &["scenario.goal_line=1.0", "scenario.goals=[[0.0, 0.0]]"][..],
            "scenario.goal_line",
            "both place the goals",
        ),
        (
            &["scenario.n_targets=2", "scenario.goal_circle=0.05"][..],
            "scenario.goal_circle",
            "within 2·run.stop_radius",
        ),
        (
            &["scenario.n_targets=3", "scenario.goal_line=0.1"][..],
            "scenario.goal_line",
            "within 2·run.stop_radius",
        ),
        (
            &["scenario.goal_line=-1"][..],
            "scenario.goal_line",
            "positive",
        ),
    ] {
        let e = arc(sets).unwrap_err();
        assert!(
            e.message.contains(key) && e.message.contains(says),
            "{sets:?}: {}",
            e.message
        );
    }
}

#[test]
fn the_proposed_law_in_a_team_slides_shepherd_zero_and_puts_the_others_on_the_arc() {
    // With one shepherd it is the paper's law: the same run to the bit.
    let summary = |sets: &[&str]| {
        load(sets)
            .unwrap()
            .run(&mut Trace::default(), &Limits::default())
            .unwrap()
    };
    let paper = summary(&["run.t_max=20"]);
    let alone = summary(&["run.t_max=20", "controller.law=\"lyapunov_arc\""]);
    assert_eq!(alone.controller, "lyapunov_arc");
    assert_eq!(
        (
            alone.t_end,
            alone.x_T_final,
            alone.y_final,
            alone.stats.rhs_evals
        ),
        (
            paper.t_end,
            paper.x_T_final,
            paper.y_final,
            paper.stats.rhs_evals
        )
    );
    assert_eq!(alone.sliding_entry_time, paper.sliding_entry_time);
    // With three, shepherd 0 enters its sliding surface and the others, which have none, never.
    let team = summary(&[
        "run.t_max=20",
        "controller.law=\"lyapunov_arc\"",
        "scenario.n_shepherds=3",
    ]);
    let entries = &team.sliding_entry_times;
    assert_eq!(entries.len(), 3, "{entries:?}");
    assert!(entries[0].is_some() && entries[1].is_none() && entries[2].is_none());
    // Its velocities: eq. uy for shepherd 0 on its input (the others' pushes in w_T), and for
    // shepherds 1 and 2 the arc of a team of two on the same target.
    let p = ModelParams::default();
    let (xs, ys) = ([0.0, 4.0, 1.0], [0.0, 5.0, 2.0]);
    let targets = [Target {
        index: 1,
        goal: [0.0, 0.0],
    }];
    let (w, xdot) = ([[0.3, -0.2]], [[0.1, 0.4]]);
    let shepherds = [7.0, 8.0, 6.0, 9.0, 9.0, 4.0];
    let t = TeamInput {
        targets: &targets,
        w: &w,
        xdot: &xdot,
        shepherds: &shepherds,
        xs: &xs,
        ys: &ys,
        model: &p,
    };
    let arc = ArcFormation::default();
    let law = LyapunovArc {
        lyapunov: Lyapunov::new(p),
        arc,
    };
    let mut out = [[0.0; 2]; 3];
    law.control_team(&t, &mut out);
    assert_eq!(out[0], Lyapunov::new(p).control(&t.input(0)));
    let rest = TeamInput {
        shepherds: &shepherds[2..],
        ..t
    };
    let mut want = [[0.0; 2]; 2];
    arc.control_team(&rest, &mut want);
    assert_eq!(&out[1..], &want[..]);
    assert!(law.surface_of(0).is_some() && law.surface_of(1).is_none());
    // Refused: several targets; K1 ≤ 1 (as for the paper's law).
    let e = load(&[
        "controller.law=\"lyapunov_arc\"",
        "scenario.n_shepherds=2",
        "scenario.n_targets=2",
        "scenario.goals=[[-1.0, 0.0], [1.0, 0.0]]",
    ])
    .unwrap_err();
    assert_eq!(
        e.key.as_deref(),
        Some("scenario.n_targets"),
        "{}",
        e.message
    );
    let e = load(&["controller.law=\"lyapunov_arc\"", "model.K1=0.9"]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("model.K1"), "{}", e.message);
}

fn load(sets: &[&str]) -> Result<Experiment, shepherd::error::ConfigError> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Experiment::load(None, &sets)
}

#[test]
fn random_starts_vary_the_target_and_shepherds_with_the_seed_and_leave_the_default_alone() {
    let side = 17.0;
    let mut targets = Vec::new();
    let mut shepherds = Vec::new();
    for seed in 1..=6 {
        let fixed = load(&[
            "scenario.placement=\"random\"",
            &format!("scenario.seed={seed}"),
        ])
        .unwrap();
        let sheep = fixed.sheep_positions().unwrap();
        assert_eq!(sheep[fixed.target()], fixed.spec.scenario.target_start);
        assert_eq!(
            fixed.team.shepherd_starts,
            vec![fixed.spec.scenario.shepherd_start]
        );
        // Every agent placed by the seed: the target and the two shepherds.
        let placed = || {
            load(&[
                "scenario.placement=\"random\"",
                &format!("scenario.seed={seed}"),
                "scenario.random_target_start=true",
                "scenario.random_shepherd_start=true",
                "scenario.n_shepherds=2",
                "controller.law=\"farthest\"",
            ])
            .unwrap()
        };
        let random = placed();
        let x = random.sheep_positions().unwrap();
        let t = x[random.target()];
        assert!(
            (0.0..=side).contains(&t[0]) && (0.0..=side).contains(&t[1]),
            "{t:?}"
        );
        // Every shepherd on a far edge (x = side or y = side, in its far half).
        for y in &random.team.shepherd_starts {
            let on_edge =
                (y[0] == side && y[1] >= side / 2.0) || (y[1] == side && y[0] >= side / 2.0);
            assert!(on_edge, "{y:?}");
        }
        // The same seed gives the same starts.
        let again = placed();
        assert_eq!(again.sheep_positions().unwrap(), x);
        assert_eq!(again.team.shepherd_starts, random.team.shepherd_starts);
        targets.push(t);
        shepherds.push(random.team.shepherd_starts[0]);
    }
    targets.dedup();
    shepherds.dedup();
    assert_eq!(targets.len(), 6, "{targets:?}");
    assert_eq!(shepherds.len(), 6, "{shepherds:?}");
    // Two ways to place the same agents are refused, naming the key.
    for (sets, key) in [
        (
            &[
                "scenario.random_shepherd_start=true",
                "scenario.shepherd_starts=[[1.0, 20.0]]",
            ][..],
            "scenario.random_shepherd_start",
        ),
        (
            &[
                "scenario.placement=\"random\"",
                "scenario.random_target_start=true",
                "scenario.target_starts=[[1.0, 2.0]]",
            ][..],
            "scenario.random_target_start",
        ),
    ] {
        let e = load(sets).unwrap_err();
        assert_eq!(e.key.as_deref(), Some(key), "{e}");
    }
}

#[test]
fn a_settled_start_is_the_swarm_at_rest_without_the_shepherd() {
    let p = ModelParams::default();
    let speed = |x: &[Vec2]| {
        reference_rhs(&p, x, &[])
            .iter()
            .map(|v| v[0].hypot(v[1]))
            .fold(0.0, f64::max)
    };
    for sets in [
        &["scenario.placement=\"random\"", "scenario.seed=3"][..],
        &[
            "scenario.placement=\"random\"",
            "scenario.n_sheep=50",
            "integrator.method=\"rkc\"",
        ][..],
    ] {
        let placed = load(sets).unwrap();
        let settled = load(&[sets, &["scenario.settle=0.5"]].concat()).unwrap();
        let (x0, x1) = (
            placed.sheep_positions().unwrap(),
            settled.sheep_positions().unwrap(),
        );
        // The placed swarm moves fast (it contracts); the settled one barely moves.
        assert!(speed(&x0) > 1.0, "{}", speed(&x0));
        assert!(
            speed(&x1) < 1e-2 * speed(&x0),
            "{} vs {}",
            speed(&x1),
            speed(&x0)
        );
        // Its sheep stay apart, and the same settle gives the same bits.
        let d = x1
            .iter()
            .enumerate()
            .flat_map(|(i, a)| {
                x1[i + 1..]
                    .iter()
                    .map(move |b| (a[0] - b[0]).hypot(a[1] - b[1]))
            })
            .fold(f64::INFINITY, f64::min);
        assert!(d > 0.1, "{d}");
        assert_eq!(
            load(&[sets, &["scenario.settle=0.5"]].concat())
                .unwrap()
                .sheep_positions()
                .unwrap(),
            x1
        );
        // The run starts there.
        let initial = &settled.problem().unwrap().initial;
        let n = x1.len();
        for (i, x) in x1.iter().enumerate() {
            assert_eq!([initial[i], initial[n + i]], *x);
        }
    }
    for (v, says) in [("-1", "finite number ≥ 0"), ("1e4", "more than 1000 s")] {
        let e = load(&[&format!("scenario.settle={v}")]).unwrap_err();
        assert_eq!(e.key.as_deref(), Some("scenario.settle"));
        assert!(e.to_string().contains(says), "{e}");
    }
}

#[test]
fn the_sector_law_puts_each_shepherd_on_its_own_side_of_its_target() {
    // Target 0 (sheep 1) at (4, 5), its goal at (1, 1): "behind" is the angle θ of (0.6, 0.8).
    let (xs, ys) = ([0.0, 4.0], [0.0, 5.0]);
    let targets = [Target {
        index: 1,
        goal: [1.0, 1.0],
    }];
    let zero = [[0.0; 2]; 1];
    let p = ModelParams::default();
    let law = FarthestSectors {
        gains: Farthest {
            c1: 8.0,
            c2: 2.0,
            c3: 4.0,
        },
        spread: std::f64::consts::FRAC_PI_2,
    };
    let theta = 0.8f64.atan2(0.6);
    let q = std::f64::consts::FRAC_PI_4;
    // The law, written out: C1·r/|r| − C2·r/|r|³ + C3·(cos, sin)(θ + φ_j), r = x_T − y.
    let want = |y: Vec2, phi: f64| {
        let r = [4.0 - y[0], 5.0 - y[1]];
        let d = (r[0] * r[0] + r[1] * r[1]).sqrt();
        let a = 8.0 / d - 2.0 / d.powi(3);
        let (s, c) = (theta + phi).sin_cos();
        [a * r[0] + 4.0 * c, a * r[1] + 4.0 * s]
    };
    let shepherds = [9.0, 2.0, 6.0, 9.0, -1.0, 7.0];
    let mut out = [[0.0; 2]; 3];
    law.control_team(
        &at_rest(&targets, &zero, &shepherds, &xs, &ys, &p),
        &mut out,
    );
    for (j, phi) in [-q, 0.0, q].into_iter().enumerate() {
        let w = want([shepherds[2 * j], shepherds[2 * j + 1]], phi);
        assert!(
            (out[j][0] - w[0]).abs() < 1e-12 && (out[j][1] - w[1]).abs() < 1e-12,
            "shepherd {j}: {:?} against {w:?}",
            out[j]
        );
    }
    // Each rests √(C2/(C1 − C3)) from the resting target in its own direction: three points,
    // not one (copies of the baseline would all rest on the same one).
    let rho = (2.0f64 / (8.0 - 4.0)).sqrt();
    let rest: Vec<f64> = [-q, 0.0, q]
        .iter()
        .flat_map(|phi| {
            let (s, c) = (theta + phi).sin_cos();
            [4.0 + rho * c, 5.0 + rho * s]
        })
        .collect();
    law.control_team(&at_rest(&targets, &zero, &rest, &xs, &ys, &p), &mut out);
    for (j, u) in out.iter().enumerate() {
        assert!(
            u[0].abs() < 1e-12 && u[1].abs() < 1e-12,
            "shepherd {j}: {u:?}"
        );
    }
    // The roles the recordings label them with.
    let roles: Vec<_> = (0..3).map(|j| law.role(j, 3, 1)).collect();
    assert_eq!(
        roles,
        [
            Some("sector -45°".to_string()),
            Some("sector 0°".to_string()),
            Some("sector +45°".to_string())
        ]
    );
    // Through a run: three shepherds bring Fig. 1a's target home, none merging onto another.
    let run = load(&[
        "controller.law=\"farthest_sectors\"",
        "scenario.n_shepherds=3",
        "run.t_max=60",
    ])
    .unwrap()
    .run(&mut Trace::default(), &Limits::default())
    .unwrap();
    assert_eq!(run.stop_reason, StopReason::TargetReached, "{run:?}");
    let y = &run.shepherds_final;
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        let d = ((y[a][0] - y[b][0]).powi(2) + (y[a][1] - y[b][1]).powi(2)).sqrt();
        assert!(d > 0.3, "shepherds {a} and {b} end {d} apart");
    }
    // A spread wider than a half circle is refused, naming the key.
    let e = load(&[
        "controller.law=\"farthest_sectors\"",
        "controller.spread=3.5",
    ])
    .unwrap_err();
    assert_eq!(e.key.as_deref(), Some("controller.spread"), "{}", e.message);
    // So is a push that outweighs the approach (no resting point behind the target).
    let e = load(&[
        "controller.law=\"farthest_sectors\"",
        "controller.c1=2",
        "controller.c3=4",
    ])
    .unwrap_err();
    assert_eq!(e.key.as_deref(), Some("controller.c1"), "{}", e.message);
    // Given by its standoff: a shepherd rests there behind a resting target.
    let law = FarthestSectors::new(8.0, 4.0, 1.5, 0.0);
    let (s, c) = theta.sin_cos();
    let rest = [4.0 + 1.5 * c, 5.0 + 1.5 * s];
    let mut u = [[1.0; 2]; 1];
    law.control_team(&at_rest(&targets, &zero, &rest, &xs, &ys, &p), &mut u);
    assert!(u[0][0].abs() < 1e-12 && u[0][1].abs() < 1e-12, "{u:?}");
}
