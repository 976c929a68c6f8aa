//! The stiff method and the comparison study: analytic Jacobian against finite differences,
//! agreement of the adaptive methods, and `compare`'s table.

mod common;

use shepherd::integrate::{AdaptiveOptions, IntegratorSpec, Method, Rhs};
use shepherd::observe::Trace;
use shepherd::study::compare::{compare, CompareOptions, GridPoint, Norm, Repeats, Slope, BANDS};
use shepherd::study::Ensemble;
use shepherd::Mode;

fn tight(tol: f64) -> AdaptiveOptions {
    AdaptiveOptions {
        rtol: tol,
        atol: tol * 1e-2,
        ..AdaptiveOptions::default()
    }
}

#[test]
fn analytic_jacobian_products_match_central_differences() {
    // Sheep close enough that both branches of φ_b and of f_y are exercised.
    for (sets, mode) in [
        (
            vec![
                "scenario.n_sheep=12",
                "scenario.min_separation=0.1",
                "scenario.side=3.0",
                "scenario.target_start=[1.0, 1.2]",
                "scenario.shepherd_start=[1.5, 1.4]",
            ],
            Mode::Sliding,
        ),
        (
            vec![
                "scenario.n_sheep=12",
                "scenario.min_separation=0.1",
                "scenario.side=3.0",
                "scenario.target_start=[1.0, 1.2]",
                "scenario.shepherd_start=[1.5, 1.4]",
                "controller.law=\"farthest\"",
            ],
            Mode::Raw,
        ),
    ] {
        let exp = common::experiment(&sets);
        let p = exp.problem().unwrap();
        let rhs = p.rhs(mode);
        let y = p.initial.clone();
        let n = y.len();
        let mut worst: f64 = 0.0;
        for k in 0..n {
            let mut e = vec![0.0; n];
            e[k] = 1.0;
            let mut jv = vec![0.0; n];
            rhs.jac_vec(0.0, &y, &e, &mut jv);
            let h = 1e-6;
            let (mut yp, mut ym) = (y.clone(), y.clone());
            yp[k] += h;
            ym[k] -= h;
            let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
            rhs.eval(0.0, &yp, &mut fp);
            rhs.eval(0.0, &ym, &mut fm);
            let scale = jv.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for i in 0..n {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                worst = worst.max((fd - jv[i]).abs() / scale);
            }
        }
        assert!(worst < 1e-6, "{mode:?}: relative error {worst:e}");
        // A dense vector takes the dense path; it must agree with the sum of columns.
        let v: Vec<f64> = (0..n).map(|i| ((i * 7 % 5) as f64 - 2.0) * 0.3).collect();
        let mut dense = vec![0.0; n];
        rhs.jac_vec(0.0, &y, &v, &mut dense);
        let mut summed = vec![0.0; n];
        for (k, vk) in v.iter().enumerate() {
            let mut e = vec![0.0; n];
            e[k] = *vk;
            let mut col = vec![0.0; n];
            rhs.jac_vec(0.0, &y, &e, &mut col);
            summed.iter_mut().zip(&col).for_each(|(s, c)| *s += c);
        }
        // Sheep rows are exact; the raw shepherd rows are a difference quotient.
        let scale = dense.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        let sheep = n - 2;
        let d = common::max_diff(&dense[..sheep], &summed[..sheep]);
        assert!(d < 1e-9 * scale, "{mode:?} sheep rows: {d:e}");
        let d = common::max_diff(&dense[sheep..], &summed[sheep..]);
        assert!(d < 1e-6 * scale, "{mode:?} shepherd rows: {d:e}");
    }
}

fn final_state(sets: &[&str], spec: &IntegratorSpec) -> (shepherd::Summary, Vec<f64>) {
    let exp = common::experiment(sets);
    let (s, trace) = common::run_traced(&exp.problem().unwrap(), spec);
    (s, trace.states.last().unwrap().clone())
}

#[test]
fn adaptive_methods_agree_on_the_baseline_and_on_ideal_sliding() {
    for sets in [
        vec!["controller.law=\"farthest\"", "run.t_max=20.0"],
        vec!["shepherd.dynamics=\"ideal_sliding\"", "run.t_max=40.0"],
    ] {
        let (_, a) = final_state(&sets, &IntegratorSpec::Dop853(tight(1e-11)));
        for spec in [
            IntegratorSpec::Dopri5(tight(1e-10)),
            IntegratorSpec::Bdf(tight(1e-10)),
            IntegratorSpec::Rkc(tight(1e-10)),
        ] {
            let (s, b) = final_state(&sets, &spec);
            assert_eq!(s.stop_reason.as_str(), "t_max");
            let d = common::max_diff(&a, &b);
            assert!(d < 1e-6, "{sets:?} {}: {d:e}", spec.describe());
        }
    }
}

#[test]
fn every_adaptive_method_locates_the_same_stop_time() {
    let sets = ["shepherd.dynamics=\"ideal_sliding\"", "run.t_max=80.0"];
    let mut times = Vec::new();
    for spec in [
        IntegratorSpec::Dop853(tight(1e-10)),
        IntegratorSpec::Dopri5(tight(1e-10)),
        IntegratorSpec::Bdf(tight(1e-10)),
        // Second order: its global error at a given tolerance is the largest of the four.
        IntegratorSpec::Rkc(tight(1e-12)),
    ] {
        let (s, _) = final_state(&sets, &spec);
        assert_eq!(
            s.stop_reason.as_str(),
            "target_reached",
            "{}",
            spec.describe()
        );
        times.push(s.t_end);
    }
    let spread = times.iter().fold(f64::NEG_INFINITY, |m, t| m.max(*t))
        - times.iter().fold(f64::INFINITY, |m, t| m.min(*t));
    assert!(spread < 1e-6, "stop times {times:?}");
}

#[test]
fn the_fixed_step_methods_converge_towards_the_adaptive_solution() {
    let sets = ["controller.law=\"farthest\"", "run.t_max=20.0"];
    let (_, reference) = final_state(&sets, &IntegratorSpec::Dop853(tight(1e-11)));
    for method in ["euler", "rk4"] {
        let errs: Vec<f64> = [2e-3, 1e-3, 5e-4]
            .iter()
            .map(|&dt| {
                let spec = method.parse::<Method>().unwrap().at(dt, 1e-2);
                common::max_diff(&final_state(&sets, &spec).1, &reference)
            })
            .collect();
        assert!(errs[0] > errs[1] && errs[1] > errs[2], "{method}: {errs:?}");
    }
}

/// A comparison on two placements with fixed repeats: the reference lies outside the grid and
/// is more accurate than any cell, each cell is reduced over both placements, and every file
/// has one row per cell (per placement, per band).
#[test]
fn compare_measures_every_cell_on_each_placement_against_an_independent_reference() {
    let exp = common::experiment(&[
        "scenario.n_sheep=6",
        "run.t_max=3.0",
        "shepherd.dynamics=\"ideal_sliding\"",
    ]);
    let dynamics = exp.dynamics;
    let mut grid = Vec::new();
    for (m, settings) in [
        ("euler", vec![2e-3, 1e-3, 5e-4]),
        ("rk4", vec![2e-3, 1e-3]),
        ("dopri5", vec![1e-4, 1e-6]),
        ("bdf", vec![1e-4, 1e-6, 1e-8]),
        ("rkc", vec![1e-4, 1e-6]),
    ] {
        for v in settings {
            grid.push(GridPoint {
                spec: m.parse::<Method>().unwrap().at(v, 1e-2),
                dynamics,
                setting: v,
            });
        }
    }
    let n = grid.len();
    let dir = tempfile::tempdir().unwrap();
    let opts = CompareOptions {
        grid,
        reference: None,
        seeds: vec![3, 4],
        repeats: Repeats::Fixed(2),
        norm: Norm::Max,
        max_wall: Some(120.0),
        out: dir.path().to_path_buf(),
        rrd: true,
    };
    let ensemble = Ensemble::new(None, Ensemble::no_interrupt());
    let c = compare(&exp, &opts, &ensemble).unwrap();
    // 1000× tighter than the grid's tightest tolerance (1e-8), outside the grid.
    assert!(
        c.reference.starts_with("dop853 rtol=1e-11"),
        "{}",
        c.reference
    );
    let info = &c.reference_info;
    assert!(
        info.check.starts_with("dop853 rtol=1e-12"),
        "{}",
        info.check
    );
    let most_accurate = c
        .cells
        .iter()
        .map(|x| x.errors.state_max)
        .fold(f64::INFINITY, f64::min);
    assert!(
        info.error.is_finite() && info.error < most_accurate,
        "the reference ({:e}) is more accurate than every cell ({most_accurate:e})",
        info.error
    );
    let lines = |f: &str| {
        std::fs::read_to_string(dir.path().join(f))
            .unwrap()
            .lines()
            .count()
    };
    assert_eq!(lines("results.csv"), 1 + n, "header + one row per cell");
    assert_eq!(
        lines("results-by-seed.csv"),
        1 + 2 * n,
        "one row per cell and placement"
    );
    assert_eq!(lines("recommendation.csv"), 1 + BANDS.len());
    for cell in &c.cells {
        assert_eq!(cell.seeds, 2);
        let seeds: Vec<_> = cell.rows.iter().map(|r| r.seed).collect();
        assert_eq!(seeds, [Some(3), Some(4)]);
        assert_eq!(cell.repeats, 2, "{}", cell.point.label());
        assert!(cell.rows.iter().all(|r| r.walls.len() == 2));
        let e = cell.errors.state_max;
        assert!(
            cell.spread.0 <= e && e <= cell.spread.1,
            "{}: the median lies in the spread",
            cell.point.label()
        );
        assert!(cell.wall_spread.0 <= cell.wall_min && cell.wall_min <= cell.wall_spread.1);
        assert!(cell.errors.state_rms <= cell.errors.state_max);
        assert!(cell.errors.state_end <= cell.errors.state_max);
        let m = cell.point.spec.method();
        let [jac, lu, stages, rho] = cell.counts;
        assert_eq!(jac.is_some() && lu.is_some(), m == Method::Bdf, "{m}");
        assert_eq!(stages.is_some() && rho.is_some(), m == Method::Rkc, "{m}");
    }
    // The two placements differ, so the errors of at least one cell do.
    assert!(c.cells.iter().any(|x| x.spread.0 < x.spread.1));
    for m in ["euler", "bdf"] {
        let errs: Vec<f64> = c
            .cells
            .iter()
            .filter(|x| x.point.spec.name() == m)
            .map(|x| x.errors.state_max)
            .collect();
        assert!(
            errs.windows(2).all(|w| w[1] < w[0]),
            "{m}: errors fall with the setting: {errs:?}"
        );
    }
    for sl in &c.slopes {
        for s in &sl.slopes {
            match s {
                Slope::Order(p) => {
                    assert!(sl.method.is_fixed_step());
                    if sl.method == Method::Euler {
                        assert!((0.8..1.2).contains(p), "Euler's order: {p}");
                    }
                }
                Slope::Tolerance(_) | Slope::Work(_) | Slope::StabilityLimited(_) => {
                    assert!(!sl.method.is_fixed_step())
                }
            }
        }
    }
    for r in &c.recommendations {
        if let Some(i) = r.cell {
            let cell = &c.cells[i];
            assert!(cell.spread.1 <= r.band && cell.failures == 0);
            assert!(!r.beyond_reference);
            let cheaper = c
                .cells
                .iter()
                .any(|x| x.failures == 0 && x.spread.1 <= r.band && x.wall_min < cell.wall_min);
            assert!(
                !cheaper,
                "{}: no cheaper cell reaches {:e}",
                cell.point.label(),
                r.band
            );
        } else if !r.beyond_reference {
            assert!(c.cells.iter().all(|x| x.spread.1 > r.band));
        }
    }
    let table = shepherd::study::compare::table(&c);
    assert!(table.contains("its own error"), "{table}");
    for f in ["work-precision.png", "work-precision.svg", "compare.rrd"] {
        assert!(
            std::fs::metadata(dir.path().join(f)).unwrap().len() > 0,
            "{f}"
        );
    }
}

/// On a team, compare's errors are over everything the run integrates: the state's over every
/// sheep and shepherd, |Δx_T| over every target; each equals the largest of the per-agent
/// errors computed here from the runs' own trajectories.
#[test]
fn compare_on_a_team_measures_every_target_and_shepherd() {
    let exp = common::experiment(&[
        "scenario.n_sheep=6",
        "scenario.n_shepherds=3",
        "scenario.n_targets=2",
        "scenario.goal_line=1.0",
        "controller.law=\"arc\"",
        "run.t_max=2.0",
    ]);
    let grid: Vec<GridPoint> = [("euler", 1e-2), ("rk4", 2e-2)]
        .iter()
        .map(|&(m, dt)| GridPoint {
            spec: m.parse::<Method>().unwrap().at(dt, 1e-2),
            dynamics: exp.dynamics,
            setting: dt,
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let opts = CompareOptions {
        grid: grid.clone(),
        reference: None,
        seeds: vec![],
        repeats: Repeats::Fixed(1),
        norm: Norm::Max,
        max_wall: Some(120.0),
        out: dir.path().to_path_buf(),
        rrd: false,
    };
    let c = compare(&exp, &opts, &Ensemble::new(None, Ensemble::no_interrupt())).unwrap();
    assert_eq!(
        (c.task.n_sheep, c.task.n_shepherds, c.task.n_targets),
        (6, 3, 2)
    );
    let table = shepherd::study::compare::table(&c);
    assert!(
        table.contains("task: 6 sheep, 3 shepherds, 2 targets"),
        "{table}"
    );
    // An independent reference, far tighter than the cells' errors.
    let problem = exp.problem().unwrap();
    let reference = "dop853".parse::<Method>().unwrap().at(1e-12, 1e-2);
    let (_, rt) = common::run_traced(&problem, &reference);
    let n = exp.n_sheep();
    let targets: Vec<usize> = exp.team.targets.iter().map(|t| t.index).collect();
    let grid_states = |t: &Trace| -> Vec<(f64, Vec<f64>)> {
        t.samples
            .iter()
            .zip(&t.states)
            .filter(|(s, _)| s.kind == shepherd::observe::SampleKind::Grid)
            .map(|(s, x)| (s.t, x.clone()))
            .collect()
    };
    let want = grid_states(&rt);
    for (cell, g) in c.cells.iter().zip(&grid) {
        let (_, tr) = common::run_traced(&problem, &g.spec);
        let got = grid_states(&tr);
        assert_eq!(got.len(), want.len(), "{}", g.spec.describe());
        let (mut per_target, mut state) = (vec![0.0f64; targets.len()], 0.0f64);
        for ((ta, a), (tb, b)) in got.iter().zip(&want) {
            assert_eq!(ta, tb);
            for (e, &k) in per_target.iter_mut().zip(&targets) {
                *e = e.max((a[k] - b[k]).hypot(a[n + k] - b[n + k]));
            }
            state = state.max(common::max_diff(a, b));
        }
        let x_t = per_target.iter().copied().fold(0.0, f64::max);
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-6 * y.abs().max(1e-12);
        assert!(
            close(cell.errors.x_t_max, x_t),
            "{}: |Δx_T|max {:e} against the per-target largest {x_t:e} ({per_target:?})",
            g.spec.describe(),
            cell.errors.x_t_max
        );
        assert!(
            close(cell.errors.state_max, state),
            "{}: state {:e} against {state:e}",
            g.spec.describe(),
            cell.errors.state_max
        );
        // The state is longer than the sheep: the shepherds' positions are in it.
        assert_eq!(got[0].1.len(), 2 * n + 2 * exp.n_shepherds());
    }
}
