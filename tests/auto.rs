//! `integrator.method = "auto"`: it picks what the committed measurements say, names its
//! reason wherever the method is reported, chooses again for each task of a sweep; an
//! explicit method that its stability limit says cannot finish is refused in one line
//! (`integrator.force` runs it), one that is merely expensive is warned of.

mod common;

use std::path::Path;
use std::process::Command;

use shepherd::config::Experiment;
use shepherd::integrate::auto::{choose, Facts};
use shepherd::integrate::Method;
use shepherd::model::conditions::stiffness;
use shepherd::study::sweep::{self, SweepDef};
use shepherd::study::Ensemble;

/// The embedded default with `sets` (its method: auto).
fn load(sets: &[&str]) -> Result<Experiment, String> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Experiment::load(None, &sets).map_err(|e| e.to_string())
}

/// The preset it is made from, experiments/fig1a.toml (its method: dopri5), with `sets`.
fn preset(sets: &[&str]) -> Result<Experiment, String> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/fig1a.toml");
    Experiment::load(Some(&path), &sets).map_err(|e| e.to_string())
}

/// One case of docs/auto-method.csv: its law, N, m_a·N, rtol, and every method's (error,
/// wall s).
struct Case {
    law: String,
    n: usize,
    stiffness: f64,
    rtol: f64,
    methods: Vec<(Method, f64, f64)>,
}

fn measured_cases() -> Vec<Case> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/auto-method.csv");
    let text = std::fs::read_to_string(path).expect("docs/auto-method.csv (scripts/auto-table.sh)");
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    lines
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            let num = |name: &str| f[col(name)].parse::<f64>().ok();
            let methods = [Method::Dopri5, Method::Bdf, Method::Rkc]
                .into_iter()
                .filter_map(|m| {
                    Some((m, num(&format!("{m}_error"))?, num(&format!("{m}_wall_s"))?))
                })
                .collect();
            Case {
                law: f[col("law")].to_string(),
                n: f[col("n_sheep")].parse().unwrap(),
                stiffness: num("m_a_N").unwrap(),
                rtol: num("rtol").unwrap(),
                methods,
            }
        })
        .collect()
}

/// Where auto's rule and the measurements part (numerics guide, "Choosing the method"):
/// (law, N, rtol). Five sheep at m_a·N = 50: at rtol 1e-4 rkc is 11× faster than dopri5 with
/// 30× its error; with the baseline at 1e-8 rkc's error is 12× bdf's at 1.7× its time.
const EXCEPTIONS: &[(&str, usize, f64)] = &[
    ("farthest", 5, 1e-4),
    ("lyapunov", 5, 1e-4),
    ("farthest", 5, 1e-8),
];

#[test]
fn auto_picks_a_method_the_measurements_back_in_every_measured_case() {
    // For every (law, N, m_a, rtol) measured, auto's method is accurate (within 10× of the
    // most accurate method there) and no more than 3× slower than the fastest accurate one,
    // but for the cases named in EXCEPTIONS (which must be exceptions).
    let cases = measured_cases();
    assert!(cases.len() >= 60, "only {} cases", cases.len());
    let mut bad = Vec::new();
    for c in &cases {
        let pick = choose(&Facts {
            stiffness: c.stiffness,
            stiffness_name: "m_a·N",
            rtol: c.rtol,
            chattering: false,
            noisy: false,
        })
        .method;
        let best = c.methods.iter().map(|m| m.1).fold(f64::INFINITY, f64::min);
        let fine: Vec<_> = c.methods.iter().filter(|m| m.1 <= 10.0 * best).collect();
        let fastest = fine.iter().map(|m| m.2).fold(f64::INFINITY, f64::min);
        let backed = fine.iter().any(|m| m.0 == pick && m.2 <= 3.0 * fastest);
        let excepted = EXCEPTIONS.contains(&(c.law.as_str(), c.n, c.rtol));
        if backed == excepted {
            bad.push(format!(
                "{} N = {} (m_a·N = {}), rtol {}: auto picks {pick}, {}; accurate: {fine:?}",
                c.law,
                c.n,
                c.stiffness,
                c.rtol,
                if excepted {
                    "listed as an exception but backed"
                } else {
                    "not backed"
                }
            ));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn auto_chooses_on_the_stiffness_and_says_why() {
    // The embedded default is the Fig. 1a preset under auto.
    let e = load(&[]).unwrap();
    assert_eq!(
        e.spec.integrator.method,
        shepherd::integrate::MethodChoice::Auto
    );
    assert_eq!(e.integrator.method(), Method::Rkc);
    assert_eq!(stiffness(&e.model, e.n_sheep()), 100.0);
    let why = e.method_choice.as_ref().unwrap().describe();
    assert_eq!(why, "auto: rkc (stiff: m_a·N = 100 ≥ 20)");
    assert!(e
        .integrator_description()
        .ends_with("(auto: stiff: m_a·N = 100 ≥ 20)"));
    let soft = load(&[
        "integrator.method=\"auto\"",
        "model.m_a=1",
        "scenario.n_sheep=10",
    ])
    .unwrap();
    assert_eq!(soft.integrator.method(), Method::Dopri5);
    assert!(soft
        .method_choice
        .unwrap()
        .reason
        .starts_with("not stiff: m_a·N = 10"));
    // A sliding-mode law integrated raw chatters: dopri5, whose steps are the chattering's.
    let raw = load(&["shepherd.dynamics=\"raw\""]).unwrap();
    assert_eq!(raw.integrator.method(), Method::Dopri5);
    assert!(raw.method_choice.unwrap().reason.contains("chatters"));
    // A named method is the file's, with no reason to give.
    let named = preset(&[]).unwrap();
    assert_eq!(named.integrator.method(), Method::Dopri5);
    assert!(named.method_choice.is_none());
}

#[test]
fn an_auto_runs_summary_names_the_choice_and_keeps_the_outcome() {
    let (auto, _) = common::run_experiment(&load(&[]).unwrap());
    let (named, _) = common::run_experiment(&preset(&[]).unwrap());
    assert_eq!(auto.integrator, "rkc");
    assert_eq!(
        auto.method_choice.as_deref(),
        Some("auto: rkc (stiff: m_a·N = 100 ≥ 20)")
    );
    let json = serde_json::to_value(&auto).unwrap();
    assert_eq!(json["method_choice"], "auto: rkc (stiff: m_a·N = 100 ≥ 20)");
    // The embedded default and its preset (Fig. 1a, seed 1): the same ending, at the same
    // time within tolerance.
    assert_eq!(auto.stop_reason, named.stop_reason);
    assert!(
        (auto.t_end - named.t_end).abs() < 1e-3 * named.t_end,
        "{} vs {}",
        auto.t_end,
        named.t_end
    );
    // A run of a named method says nothing of a choice (its JSON is as before).
    assert!(serde_json::to_value(&named)
        .unwrap()
        .get("method_choice")
        .is_none());
}

#[test]
fn an_explicit_method_its_stability_cannot_finish_is_refused_unless_forced() {
    let stiff = ["model.m_a=1e6", "scenario.n_sheep=10"];
    let e = preset(&stiff).unwrap_err();
    assert!(
        e.contains("dopri5 needs at least 6.1e8 steps to run.t_max = 200")
            && e.contains("more than integrator.max_steps = 20000000")
            && e.contains("integrator.force = true"),
        "{e}"
    );
    assert!(!e.contains('\n'), "one line: {e}");
    let forced = preset(&[stiff[0], stiff[1], "integrator.force=true"]).unwrap();
    assert_eq!(forced.integrator.method(), Method::Dopri5);
    // rkc and bdf have no such limit; auto picks one of them.
    for m in ["rkc", "bdf", "auto"] {
        preset(&[stiff[0], stiff[1], &format!("integrator.method=\"{m}\"")]).unwrap();
    }
    // Merely expensive (10⁶ to 2·10⁷ steps): a warning, with what to use instead.
    let slow = preset(&["model.m_a=3000", "scenario.n_sheep=10"]).unwrap();
    assert!(
        slow.warnings
            .iter()
            .any(|w| w.contains("dopri5 needs at least 1.8e6 steps") && w.contains("rkc or bdf")),
        "{:?}",
        slow.warnings
    );
    assert!(!load(&[])
        .unwrap()
        .warnings
        .iter()
        .any(|w| w.contains("needs at least")));
}

#[test]
fn the_command_line_refuses_it_with_exit_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args([
            "run",
            "--integrator",
            "dopri5",
            "--set",
            "model.m_a=1e6",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("integrator.force"), "{err}");
    assert!(common::listing(dir.path()).is_empty());
    // `--integrator auto` is taken as the key is.
    let out = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args([
            "run",
            "--integrator",
            "auto",
            "--t-max",
            "1",
            "--json",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["integrator"], "rkc");
    assert_eq!(v["method_choice"], "auto: rkc (stiff: m_a·N = 100 ≥ 20)");
}

/// Writes `toml` as `name.toml` in `dir`, opens its sweep in `dir/out` and runs it on two
/// threads.
fn run_sweep(dir: &std::path::Path, name: &str, toml: &str) -> sweep::SweepReport {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, toml).unwrap();
    let def = SweepDef::load(Some(&file), &[]).unwrap();
    sweep::open(&def, &dir.join("out"), (1, 1))
        .unwrap()
        .run(&Ensemble::new(Some(2), Ensemble::no_interrupt()), 0)
        .unwrap()
}

#[test]
fn a_sweep_with_auto_chooses_again_for_each_size() {
    // m_a = 1: N = 10 is not stiff (dopri5), N = 30 is (rkc).
    let dir = tempfile::tempdir().unwrap();
    let report = run_sweep(
        dir.path(),
        "auto-sweep",
        "name = \"auto-sweep\"\n\
         [sweep]\nn_sheep = [10, 30]\ncontrollers = [\"lyapunov\"]\nseeds = [1, 1]\ngrid = 0.5\n\
         [model]\nm_a = 1.0\n[integrator]\nmethod = \"auto\"\n[run]\nt_max = 2.0\n",
    );
    let by_n: Vec<(usize, String, Option<String>)> = report
        .runs
        .iter()
        .map(|r| {
            (
                r.summary.n_sheep,
                r.summary.integrator.clone(),
                r.summary.method_choice.clone(),
            )
        })
        .collect();
    assert_eq!(by_n.len(), 2);
    assert_eq!((by_n[0].0, by_n[0].1.as_str()), (10, "dopri5"));
    assert_eq!((by_n[1].0, by_n[1].1.as_str()), (30, "rkc"));
    assert!(by_n
        .iter()
        .all(|r| r.2.as_deref().is_some_and(|w| w.starts_with("auto: "))));
}

#[test]
fn a_sweeps_law_may_take_auto_and_chooses_for_each_size() {
    // The file's method is dopri5; `[sweep.methods]` gives the proposed law auto and the
    // baseline bdf. m_a = 1: N = 10 is not stiff (auto: dopri5), N = 30 is (auto: rkc).
    let dir = tempfile::tempdir().unwrap();
    let report = run_sweep(
        dir.path(),
        "per-law",
        "name = \"per-law\"\n\
         [sweep]\nn_sheep = [10, 30]\ncontrollers = [\"lyapunov\", \"farthest\"]\nseeds = [1, 1]\n\
         grid = 0.5\n[sweep.methods]\nlyapunov = \"auto\"\nfarthest = \"bdf\"\n\
         [model]\nm_a = 1.0\n[integrator]\nmethod = \"dopri5\"\n[run]\nt_max = 2.0\n",
    );
    let mut ran: Vec<(String, usize, String, bool)> = report
        .runs
        .iter()
        .map(|r| {
            (
                r.summary.controller.clone(),
                r.summary.n_sheep,
                r.summary.integrator.clone(),
                r.summary.method_choice.is_some(),
            )
        })
        .collect();
    ran.sort();
    let want = [
        ("farthest", 10, "bdf", false),
        ("farthest", 30, "bdf", false),
        ("lyapunov", 10, "dopri5", true),
        ("lyapunov", 30, "rkc", true),
    ];
    assert_eq!(ran.len(), want.len());
    for (got, want) in ran.iter().zip(want) {
        assert_eq!(
            (got.0.as_str(), got.1, got.2.as_str(), got.3),
            want,
            "{ran:?}"
        );
    }
    // The manifest keeps the word, so the folder resumes with the same rule.
    let manifest = std::fs::read_to_string(dir.path().join("out/sweep.json")).unwrap();
    assert!(manifest.contains("\"lyapunov\": \"auto\""), "{manifest}");
}

#[test]
fn a_comparison_takes_auto_as_the_method_it_picks() {
    use shepherd::integrate::MethodChoice;
    use shepherd::study::compare::CompareGrid;
    for (m_a, picked) in [(1.0, Method::Dopri5), (10.0, Method::Rkc)] {
        let exp = preset(&[&format!("model.m_a={m_a}")]).unwrap();
        let grid = CompareGrid {
            methods: vec![
                MethodChoice::Auto,
                MethodChoice::Given(Method::Rkc),
                MethodChoice::Given(Method::Dopri5),
            ],
            ..CompareGrid::default()
        };
        let (methods, choice) = grid.methods(&exp).unwrap();
        // auto first, as the method it picks, and each method once.
        assert_eq!(methods[0], picked);
        assert_eq!(methods.len(), 2, "{methods:?}");
        let choice = choice.unwrap();
        assert_eq!(choice.method, picked);
        assert!(choice.describe().starts_with(&format!("auto: {picked} (")));
        let points = grid.points(&exp).unwrap();
        assert_eq!(points.grid.len(), 2 * grid.tols.len());
        assert_eq!(points.grid[0].spec.method(), picked);
        assert_eq!(points.auto.map(|c| c.method), Some(picked));
    }
}
