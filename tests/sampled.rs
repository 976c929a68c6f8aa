//! Sampled-data (zero-order-hold) control, `controller.sample_period`: the held law against
//! an exact solution, located events inside a hold, every integrator, convergence to the
//! continuous run as the period shrinks, what is refused, and the soft restart of a new hold
//! (the shepherds' rows rewritten, not evaluated).

mod common;

use std::sync::Arc;

use shepherd::config::Experiment;
use shepherd::control::{ControlInput, Controller};
use shepherd::integrate::{AdaptiveOptions, Integrator, Rhs, Rkc};
use shepherd::model::Vec2;
use shepherd::problem::Modes;
use shepherd::run::{run_experiment, Keep, RunRequest};
use shepherd::Mode;

/// ẏ = −c·y, independent of the sheep: held for T, y(t_k) = (1 − cT)^k·y(0) exactly.
#[derive(Debug)]
struct Decay(f64);

impl Controller for Decay {
    fn name(&self) -> &str {
        "decay"
    }
    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        [-self.0 * s.y[0], -self.0 * s.y[1]]
    }
}

fn exp(sets: &[&str]) -> Experiment {
    Experiment::load(
        None,
        &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
    )
    .unwrap()
}

#[test]
fn a_held_law_follows_the_exact_sampled_solution_with_every_integrator() {
    let (c, period, steps) = (0.5, 0.1, 30u32);
    for method in ["euler", "rk4", "dopri5", "dop853", "bdf", "rkc"] {
        let e = exp(&[
            &format!("integrator.method=\"{method}\""),
            "integrator.dt=1e-3",
            "controller.sample_period=0.1",
            "run.t_max=3.0",
            "run.stop_radius=0",
        ]);
        let run = run_experiment(
            &e,
            RunRequest {
                controller: Some(Arc::new(Decay(c))),
                ..RunRequest::default()
            },
        )
        .unwrap();
        let s = &run.summary;
        assert_eq!(s.stop_reason.as_str(), "t_max", "{method}");
        assert_eq!(s.sample_period, Some(period));
        assert_eq!(s.shepherd_dynamics, "raw");
        let factor = (1.0 - c * period).powi(steps as i32);
        let exact = [17.0 * factor, 17.0 * factor];
        let err = (s.y_final[0] - exact[0]).hypot(s.y_final[1] - exact[1]);
        // ẏ is constant over each hold: every method integrates it exactly (the fixed-step
        // ones up to the sum of their steps).
        assert!(err < 1e-9, "{method}: y = {:?}, exact {exact:?}", s.y_final);
    }
}

#[test]
fn events_are_located_inside_a_hold() {
    let e = exp(&["controller.sample_period=1e-3", "run.t_max=80"]);
    let run = run_experiment(
        &e,
        RunRequest {
            keep: Keep::Scalars,
            ..RunRequest::default()
        },
    )
    .unwrap();
    let s = &run.summary;
    assert_eq!(s.stop_reason.as_str(), "target_reached");
    assert!(
        (s.x_T_norm_final - 0.1).abs() < 1e-9,
        "{}",
        s.x_T_norm_final
    );
    // The stop falls between two sample instants, not on one.
    let k = s.t_end / 1e-3;
    assert!((k - k.round()).abs() > 1e-6, "t_end = {}", s.t_end);
    // Held, the law never slides.
    assert!(s.sliding_entry_time.is_none());
}

#[test]
fn the_sampled_run_approaches_the_continuous_one_as_the_period_shrinks() {
    // The baseline is a continuous law, integrated raw: the hold's error is first order in T.
    let base = [
        "controller.law=\"farthest\"",
        "run.t_max=20",
        "integrator.rtol=1e-9",
        "integrator.atol=1e-11",
    ];
    let x_t = |sets: &[&str]| {
        let mut all: Vec<&str> = base.to_vec();
        all.extend_from_slice(sets);
        run_experiment(&exp(&all), RunRequest::default())
            .unwrap()
            .summary
            .x_T_final
    };
    let cont = x_t(&[]);
    let errs: Vec<f64> = ["1e-2", "1e-3", "1e-4"]
        .iter()
        .map(|t| {
            let sp = format!("controller.sample_period={t}");
            let x = x_t(&[sp.as_str()]);
            (x[0] - cont[0]).hypot(x[1] - cont[1])
        })
        .collect();
    assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (4.0..25.0).contains(&ratio),
            "not first order in T: {errs:?}"
        );
    }
}

#[test]
fn a_sampled_law_cannot_slide_and_the_period_must_be_positive() {
    let sets = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let e = Experiment::load(
        None,
        &sets(&[
            "controller.sample_period=0.01",
            "shepherd.dynamics=\"ideal_sliding\"",
        ]),
    )
    .unwrap_err();
    assert_eq!(e.key.as_deref(), Some("shepherd.dynamics"));
    assert!(e.message.contains("no sliding mode"), "{e}");
    let e = Experiment::load(None, &sets(&["controller.sample_period=0"])).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("controller.sample_period"));
    // `auto` integrates the held law raw; the file prints and loads back with its period.
    let e = exp(&["controller.sample_period=0.01"]);
    assert_eq!(e.dynamics.name(), "raw");
    let toml = e.to_commented_toml();
    assert!(toml.contains("sample_period = 0.01"), "{toml}");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("x.toml"), &toml).unwrap();
    let back = Experiment::load(Some(&dir.path().join("x.toml")), &[]).unwrap();
    assert_eq!(back.spec.controller.sample_period, Some(0.01));
    // A continuous run's JSON has no sample_period key (old records read the same).
    let s = run_experiment(&exp(&["run.t_max=1"]), RunRequest::default())
        .unwrap()
        .summary;
    assert!(!serde_json::to_string(&s).unwrap().contains("sample_period"));
    let _ = common::experiment(&[]);
}

#[test]
fn a_comparison_of_a_sampled_law_is_raw_throughout_and_cannot_ask_for_sliding() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "compare",
        "--set",
        "controller.sample_period=0.01",
        "--integrators",
        "dopri5,rk4",
        "--tol",
        "1e-4,1e-6",
        "--dts",
        "1e-3",
        "--t-max",
        "2",
        "--no-rrd",
        "-q",
        "--out",
    ];
    let bin = env!("CARGO_BIN_EXE_shepherd");
    let out = std::process::Command::new(bin)
        .args(args)
        .arg(dir.path().join("c"))
        .args(["--dynamics", "ideal_sliding"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no controller.sample_period"));
    common::succeed(
        std::process::Command::new(bin)
            .args(args)
            .arg(dir.path().join("c")),
    );
    let results = std::fs::read_to_string(dir.path().join("c/results.csv")).unwrap();
    let rows: Vec<&str> = results.lines().skip(1).collect();
    assert_eq!(rows.len(), 3);
    for r in rows {
        assert!(r.contains(",raw,") && r.contains("(raw)\""), "{r}");
    }
}

#[test]
fn the_sampled_data_form_of_the_law_keeps_the_continuous_outcome_where_the_literal_one_fails() {
    let reached = |sets: &[&str]| {
        let s = run_experiment(&exp(sets), RunRequest::default())
            .unwrap()
            .summary;
        (s.stop_reason.as_str() == "target_reached").then_some(s.t_end)
    };
    // Fig. 1a: the continuous law (ideal sliding) brings the target home at t ≈ 47.13.
    let continuous = reached(&[]).expect("the continuous law reaches");
    let sampled = reached(&[
        "controller.law=\"lyapunov_sampled\"",
        "controller.sample_period=0.01",
    ])
    .expect("the sampled-data form reaches");
    assert!(
        (sampled - continuous).abs() < 0.05,
        "{sampled} vs {continuous}"
    );
    // The literal law held for the same period chatters around its surface and stalls.
    assert_eq!(
        reached(&["controller.sample_period=0.01", "run.t_max=100"]),
        None
    );
    // The form needs its period.
    let e =
        Experiment::load(None, &["controller.law=\"lyapunov_sampled\"".to_string()]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("controller.sample_period"));
}

/// Forwards a system, counting its evaluations, and forwards `refresh_held` or not.
struct Forward<'a, R: Rhs> {
    rhs: R,
    evals: &'a std::cell::Cell<u64>,
    refresh: bool,
}

impl<R: Rhs> Rhs for Forward<'_, R> {
    fn dim(&self) -> usize {
        self.rhs.dim()
    }
    fn eval(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.evals.set(self.evals.get() + 1);
        self.rhs.eval(t, y, dy)
    }
    fn refresh_held(&self, y: &[f64], dy: &mut [f64]) -> bool {
        self.refresh && self.rhs.refresh_held(y, dy)
    }
}

/// The held velocities of period k, one per shepherd: they change every period.
fn held(k: usize, m: usize) -> Vec<Vec2> {
    (0..m)
        .map(|j| {
            let a = 0.7 * k as f64 + j as f64;
            [2.0 * a.cos(), 2.0 * a.sin()]
        })
        .collect()
}

#[test]
fn a_new_hold_rewrites_the_shepherds_rows_with_the_bits_an_evaluation_gives() {
    for m in [1usize, 3] {
        let e = exp(&[
            &format!("scenario.n_shepherds={m}"),
            "scenario.n_sheep=12",
            "controller.law=\"farthest\"",
        ]);
        let p = e.problem().unwrap();
        let y = p.initial.clone();
        let (h0, h1) = (held(0, m), held(1, m));
        let mut refreshed = vec![0.0; y.len()];
        p.rhs_in(Modes::All(Mode::Raw), Some(&h0))
            .eval(0.0, &y, &mut refreshed);
        let new = p.rhs_in(Modes::All(Mode::Raw), Some(&h1));
        assert!(new.refresh_held(&y, &mut refreshed), "M = {m}");
        let mut evaluated = vec![0.0; y.len()];
        new.eval(0.0, &y, &mut evaluated);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&refreshed), bits(&evaluated), "M = {m}");
        // Without a hold the shepherds' rows are the law's, of the state: no rewrite.
        assert!(!p
            .rhs_in(Modes::All(Mode::Raw), None)
            .refresh_held(&y, &mut refreshed));
    }
}

#[test]
fn rkc_restarts_a_new_hold_without_evaluating_and_takes_the_same_steps() {
    // Twenty periods of a held control, restarting softly at each: once with the rows
    // rewritten, once evaluating f again. The same states to the bit; one evaluation fewer a
    // restart.
    let e = exp(&[
        "scenario.n_sheep=20",
        "scenario.n_shepherds=2",
        "controller.law=\"farthest\"",
    ]);
    let p = e.problem().unwrap();
    let (period, periods) = (0.05, 20usize);
    let run = |refresh: bool| {
        let evals = std::cell::Cell::new(0u64);
        let mut integ = Rkc::new(AdaptiveOptions::default(), p.initial.len());
        integ.reset(0.0, &p.initial);
        let mut states = Vec::new();
        for k in 0..periods {
            let h = held(k, 2);
            let rhs = Forward {
                rhs: p.rhs_in(Modes::All(Mode::Raw), Some(&h)),
                evals: &evals,
                refresh,
            };
            integ
                .advance(&rhs, (k + 1) as f64 * period, &mut |_, _| false)
                .unwrap();
            states.push(
                integ
                    .state()
                    .iter()
                    .map(|x| x.to_bits())
                    .collect::<Vec<_>>(),
            );
            let (t, y) = (integ.t(), integ.state().to_vec());
            integ.restart(t, &y);
        }
        (states, evals.get())
    };
    let (rewritten, fewer) = run(true);
    let (evaluated, more) = run(false);
    assert_eq!(rewritten, evaluated);
    assert_eq!(more - fewer, periods as u64 - 1);
}

/// The driver builds a sample (V, the distances, the shepherds' velocities) only for an
/// observer that reads it: a run observed by none (an environment's episode, a sweep's run)
/// is the same run, to the bit, as one whose every sample is kept.
#[test]
fn a_run_nobody_samples_is_the_run_whose_samples_are_kept() {
    for sets in [
        &["controller.sample_period=0.05", "run.t_max=30"][..],
        &["controller.law=\"farthest\"", "run.t_max=30"][..],
        &[
            "scenario.n_shepherds=2",
            "scenario.n_targets=2",
            "run.t_max=30",
        ][..],
    ] {
        let e = exp(sets);
        let run = |keep| {
            let mut r = run_experiment(
                &e,
                RunRequest {
                    keep,
                    ..RunRequest::default()
                },
            )
            .unwrap();
            r.summary.wall_s = 0.0;
            r
        };
        let (unobserved, kept) = (run(Keep::Nothing), run(Keep::Scalars));
        assert!(kept.trace.as_ref().is_some_and(|t| !t.samples.is_empty()));
        assert_eq!(unobserved.summary, kept.summary, "{sets:?}");
    }
}
