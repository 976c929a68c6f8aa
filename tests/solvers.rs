//! The stiff method and the comparison study: analytic Jacobian against finite differences,
//! agreement of the adaptive methods, and `compare`'s table.

mod common;

use shepherd::integrate::{AdaptiveOptions, IntegratorSpec, Method, Rhs};
use shepherd::study::compare::{compare, CompareOptions, GridPoint};
use shepherd::study::Ensemble;
use shepherd::{Mode, ShepherdDynamics};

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

#[test]
fn compare_writes_one_row_per_grid_point_with_a_zero_error_reference() {
    let exp = common::experiment(&[
        "scenario.n_sheep=6",
        "run.t_max=3.0",
        "shepherd.dynamics=\"ideal_sliding\"",
    ]);
    let dynamics = exp.dynamics;
    let mut grid = Vec::new();
    for (m, settings) in [
        ("euler", vec![2e-3, 1e-3]),
        ("rk4", vec![2e-3, 1e-3]),
        ("dopri5", vec![1e-4, 1e-6, 1e-8]),
        ("bdf", vec![1e-4, 1e-6, 1e-8]),
        ("dop853", vec![1e-10]),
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
        max_wall: Some(120.0),
        out: dir.path().to_path_buf(),
        rrd: true,
        progress: false,
    };
    let ensemble = Ensemble::new(None, Ensemble::no_interrupt());
    let c = compare(&exp, &opts, &ensemble).unwrap();
    assert!(
        c.reference.starts_with("dop853 rtol=1e-10"),
        "{}",
        c.reference
    );
    let csv = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + n,
        "header + one row per grid point"
    );
    let reference: Vec<_> = c.rows.iter().filter(|r| r.is_reference).collect();
    assert_eq!(reference.len(), 1);
    assert_eq!(reference[0].state_error_max, 0.0);
    assert_eq!(reference[0].t_end_error, 0.0);
    for m in ["dopri5", "bdf"] {
        let errs: Vec<f64> = c
            .rows
            .iter()
            .filter(|r| r.method.as_str() == m)
            .map(|r| r.state_error_max)
            .collect();
        assert!(
            errs.windows(2).all(|w| w[1] < w[0]),
            "{m}: errors fall with the tolerance: {errs:?}"
        );
    }
    for f in ["work-precision.png", "work-precision.svg", "compare.rrd"] {
        assert!(
            std::fs::metadata(dir.path().join(f)).unwrap().len() > 0,
            "{f}"
        );
    }
    let _ = ShepherdDynamics::Raw;
}
