//! The environments' observations, in the library (`run::Observation`), against a version
//! written here from the layouts' definitions alone: positions read off the state, the
//! forces of eqs. `wt` and `fyi` from the readable force laws (`model::forces`), sorting by
//! plain comparison. The Python environments hand out exactly these rows.

mod common;

use shepherd::model::forces::{f_y, phi_a, phi_b};
use shepherd::model::{Layout, ModelParams, Vec2};
use shepherd::run::{Episode, EpisodeSpec, Observation};

fn episode(sets: &[&str]) -> Episode {
    let exp = common::experiment(sets);
    let m = exp.n_shepherds();
    let spec = EpisodeSpec {
        experiment: std::sync::Arc::new(exp),
        control_period: 0.05,
        outputs: Default::default(),
        dir: None,
    };
    let mut e = Episode::start(&spec).expect("an episode starts");
    // Wander a little, each shepherd its own way, so nothing is where it was placed.
    for step in 0..12 {
        let u: Vec<Vec2> = (0..m)
            .map(|j| {
                let a = 0.7 * (step + 3 * j) as f64;
                [4.0 * a.cos(), 4.0 * a.sin()]
            })
            .collect();
        e.step_team(&u).expect("a step");
    }
    e
}

fn f32_rows(v: &[Vec2]) -> Vec<f32> {
    v.iter().flat_map(|p| [p[0] as f32, p[1] as f32]).collect()
}

fn close(a: &[f32], b: &[f32], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-5 * (1.0 + y.abs()),
            "{what}: entry {i}: {x} against {y}"
        );
    }
}

/// The swarm's force on sheep `t` (eq. `wt`): attraction and bounded repulsion of every other.
fn w_t(p: &ModelParams, sheep: &[Vec2], t: usize) -> Vec2 {
    let mut w = [0.0, 0.0];
    for (_, x) in sheep.iter().enumerate().filter(|(i, _)| *i != t) {
        let d = [sheep[t][0] - x[0], sheep[t][1] - x[1]];
        let (a, b) = (phi_a(p, d), phi_b(p, d));
        w = [w[0] + a[0] + b[0], w[1] + a[1] + b[1]];
    }
    w
}

fn positions(e: &Episode) -> (Vec<Vec2>, Vec<Vec2>) {
    let l: Layout = e.problem().layout();
    let s = e.state();
    (
        (0..l.n).map(|i| l.sheep(s, i)).collect(),
        (0..l.m).map(|j| l.shepherd_at(s, j)).collect(),
    )
}

#[test]
fn the_full_and_paper_observations_are_the_field_and_what_the_papers_shepherd_knows() {
    let e = episode(&["scenario.n_sheep=8"]);
    let p = *e.problem().params();
    let (sheep, ys) = positions(&e);
    let t = e.problem().target();
    // full: the target, the shepherd, then every sheep.
    let mut want = vec![sheep[t], ys[0]];
    want.extend(&sheep);
    assert_eq!(Observation::Full.of(&e), f32_rows(&want));
    // paper: x_T, y, w_T and ẋ_T = w_T + f_y (the goal the origin).
    let w = w_t(&p, &sheep, t);
    let f = f_y(&p, [sheep[t][0] - ys[0][0], sheep[t][1] - ys[0][1]]);
    let want = [sheep[t], ys[0], w, [w[0] + f[0], w[1] + f[1]]];
    close(&Observation::Paper.of(&e), &f32_rows(&want), "paper");
    assert_eq!(Observation::Paper.rows(8, 1, 1), 4);
    assert_eq!(Observation::Full.rows(8, 1, 1), 10);
}

#[test]
fn each_agents_observation_is_the_field_or_its_target_as_the_laws_see_it() {
    let sets = [
        "scenario.n_sheep=9",
        "scenario.n_shepherds=3",
        "scenario.n_targets=2",
        "scenario.goals=[[1.0, -2.0], [4.0, 3.0]]",
        "controller.law=\"farthest\"",
    ];
    let e = episode(&sets);
    let pr = e.problem();
    let p = *pr.params();
    let (sheep, ys) = positions(&e);
    let targets: Vec<(usize, Vec2)> = pr.targets.iter().map(|t| (t.index, t.goal)).collect();
    let (n, m, k) = (9, 3, 2);
    // Agent full: its own position, then every target, every shepherd, every sheep.
    let mut want = Vec::new();
    for y in &ys {
        want.push(*y);
        want.extend(targets.iter().map(|(i, _)| sheep[*i]));
        want.extend(&ys);
        want.extend(&sheep);
    }
    assert_eq!(Observation::AgentFull.of(&e), f32_rows(&want));
    assert_eq!(Observation::AgentFull.agent_rows(n, m, k), 1 + k + m + n);
    // Agent paper: its target (j mod K) in the frame of that target's goal, w_T counting
    // the other shepherds' pushes, ẋ_T every shepherd's; then the other shepherds.
    let mut want = Vec::new();
    for (j, y) in ys.iter().enumerate() {
        let (i, g) = targets[j % k];
        let rel = |q: Vec2| [q[0] - g[0], q[1] - g[1]];
        let mut w = w_t(&p, &sheep, i);
        let mut xdot = w;
        for (o, yo) in ys.iter().enumerate() {
            let f = f_y(&p, [sheep[i][0] - yo[0], sheep[i][1] - yo[1]]);
            xdot = [xdot[0] + f[0], xdot[1] + f[1]];
            if o != j {
                w = [w[0] + f[0], w[1] + f[1]];
            }
        }
        want.extend([rel(sheep[i]), rel(*y), w, xdot]);
        want.extend(
            ys.iter()
                .enumerate()
                .filter(|(o, _)| *o != j)
                .map(|(_, q)| rel(*q)),
        );
    }
    close(
        &Observation::AgentPaper.of(&e),
        &f32_rows(&want),
        "agent paper",
    );
    assert_eq!(Observation::AgentPaper.agent_rows(n, m, k), 4 + m - 1);
}

#[test]
fn a_local_observation_is_what_lies_within_the_sensing_radius_nearest_first() {
    let (r, n, m) = (3.0, 14, 3);
    let e = episode(&[
        "scenario.n_sheep=14",
        "scenario.n_shepherds=3",
        "scenario.shepherd_starts=[[10.0, 11.0], [6.0, 12.0], [12.0, 6.0]]",
        "controller.law=\"farthest\"",
    ]);
    let (sheep, ys) = positions(&e);
    let t = e.problem().target();
    let mut want: Vec<Vec2> = Vec::new();
    let mut partial = false;
    for (j, y) in ys.iter().enumerate() {
        let off = |q: &Vec2| [q[0] - y[0], q[1] - y[1]];
        let dist = |q: &Vec2| off(q)[0].hypot(off(q)[1]);
        // Nearest first, ties by index: a stable sort on the distance.
        let mut near: Vec<usize> = (0..n).filter(|&i| dist(&sheep[i]) <= r).collect();
        near.sort_by(|a, b| dist(&sheep[*a]).total_cmp(&dist(&sheep[*b])));
        let mut others: Vec<usize> = (0..m).filter(|&o| o != j && dist(&ys[o]) <= r).collect();
        others.sort_by(|a, b| dist(&ys[*a]).total_cmp(&dist(&ys[*b])));
        partial |= !near.is_empty() && near.len() < n;
        let seen_t = dist(&sheep[t]) <= r;
        want.push(*y);
        want.push([0.0, 0.0]); // the goal
        want.push([near.len() as f64, others.len() as f64]);
        want.push([if seen_t { 1.0 } else { 0.0 }, 0.0]);
        want.push(if seen_t { off(&sheep[t]) } else { [0.0, 0.0] });
        want.extend(near.iter().map(|&i| off(&sheep[i])));
        want.extend(std::iter::repeat_n([0.0, 0.0], n - near.len()));
        want.extend(others.iter().map(|&o| off(&ys[o])));
        want.extend(std::iter::repeat_n([0.0, 0.0], m - 1 - others.len()));
    }
    assert!(
        partial,
        "no agent saw some but not all of the sheep: move them"
    );
    close(
        &Observation::AgentLocal(r).of(&e),
        &f32_rows(&want),
        "local",
    );
    assert_eq!(Observation::AgentLocal(r).agent_rows(n, m, 1), 4 + n + m);
}

#[test]
fn a_layout_is_named_as_the_environments_name_it_and_a_wrong_name_is_refused() {
    assert_eq!(
        Observation::parse("full", false, None).unwrap(),
        Observation::Full
    );
    assert_eq!(
        Observation::parse("local", true, Some(2.0)).unwrap(),
        Observation::AgentLocal(2.0)
    );
    for (name, agents, r, needle) in [
        ("pixels", false, None, "obs must be \"full\" or \"paper\""),
        ("local", false, None, "per agent"),
        ("local", true, None, "needs sensing_radius"),
        (
            "paper",
            true,
            Some(1.0),
            "sensing_radius is for obs=\"local\"",
        ),
        ("local", true, Some(-1.0), "positive"),
    ] {
        let e = Observation::parse(name, agents, r).unwrap_err();
        assert!(e.message.contains(needle), "{name}: {}", e.message);
    }
}
