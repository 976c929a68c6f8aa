//! Controllers from outside the crate: registered by name with their own parameters, given as
//! an object in place of the experiment's law, declaring their sliding surface, reading the
//! swarm; and the example that shows a user how (`examples/custom_controller.rs`).

mod common;

use std::sync::{Arc, Mutex};

use shepherd::config::{ConfigError, Experiment};
use shepherd::control::{
    self, ControlInput, ControlLaw, Controller, Domain, Farthest, LawContext, Lyapunov, Param,
    ParamValues, ScaledTarget, SlidingSurface,
};
use shepherd::model::Vec2;
use shepherd::observe::Trace;
use shepherd::run::{run_experiment, Keep, RunRequest};
use shepherd::study::{sweep, Ensemble};

/// The farthest baseline, written again outside the crate.
#[derive(Debug)]
struct MyFarthest(Farthest);

impl Controller for MyFarthest {
    fn name(&self) -> &str {
        "my_farthest"
    }
    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        self.0.control(s)
    }
}

/// A law with one parameter `g`: push the shepherd towards the target at speed g.
#[derive(Debug)]
struct Towards(f64);

impl Controller for Towards {
    fn name(&self) -> &str {
        "towards"
    }
    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        [self.0 * (s.x_t[0] - s.y[0]), self.0 * (s.x_t[1] - s.y[1])]
    }
}

#[derive(Debug)]
struct TowardsLaw(Vec<Param>);

impl ControlLaw for TowardsLaw {
    fn name(&self) -> &str {
        "towards"
    }
    fn describe(&self) -> &str {
        "a test law"
    }
    fn params(&self) -> &[Param] {
        &self.0
    }
    fn build(&self, v: &ParamValues, _: &LawContext) -> Result<Arc<dyn Controller>, ConfigError> {
        Ok(Arc::new(Towards(v.get("g"))))
    }
}

fn register_towards() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        control::register(Arc::new(TowardsLaw(vec![Param::new(
            "g",
            0.5,
            "speed gain",
            Domain::Positive,
        )])))
        .unwrap();
    });
}

fn sets(s: &[&str]) -> Vec<String> {
    s.iter().map(|x| x.to_string()).collect()
}

#[test]
fn a_given_controller_reproduces_the_built_in_law_it_reimplements() {
    let exp = Experiment::load(
        None,
        &sets(&["controller.law=\"farthest\"", "run.t_max=20"]),
    )
    .unwrap();
    let builtin = run_experiment(&exp, RunRequest::default()).unwrap().summary;
    let mine = run_experiment(
        &exp,
        RunRequest {
            controller: Some(Arc::new(MyFarthest(Farthest::default()))),
            ..RunRequest::default()
        },
    )
    .unwrap()
    .summary;
    assert_eq!(mine.controller, "my_farthest");
    assert_eq!(mine.shepherd_dynamics, "raw");
    let strip = |mut s: shepherd::Summary| {
        s.wall_s = 0.0;
        s.controller.clear();
        s
    };
    assert_eq!(strip(mine), strip(builtin));
}

#[test]
fn a_registered_law_is_chosen_by_name_with_its_own_keys_checked_and_shown() {
    register_towards();
    let exp = Experiment::load(
        None,
        &sets(&["controller.law=\"towards\"", "controller.g=2"]),
    )
    .unwrap();
    assert_eq!(exp.law.as_str(), "towards");
    assert_eq!(exp.law_params.get("g"), 2.0);
    let toml = exp.to_commented_toml();
    assert!(toml.contains("law = \"towards\""), "{toml}");
    assert!(toml.contains("g = 2.0  # speed gain"), "{toml}");
    // The other laws' parameters are listed, commented out, with who takes them.
    assert!(toml.contains("# c1 = 2.0"), "{toml}");
    // The printed file loads back to the same experiment.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("towards.toml");
    std::fs::write(&path, &toml).unwrap();
    let back = Experiment::load(Some(&path), &[]).unwrap();
    assert_eq!(back.law_params, exp.law_params);

    let e = Experiment::load(
        None,
        &sets(&["controller.law=\"towards\"", "controller.g=-1"]),
    )
    .unwrap_err();
    assert_eq!(e.key.as_deref(), Some("controller.g"));
    assert!(
        e.message
            .contains("controller.g must be a positive finite number"),
        "{e}"
    );
    let e = Experiment::load(None, &sets(&["controller.gg=1"])).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("controller.gg"));
    assert!(e.message.contains("no controller takes it"), "{e}");
    // A key of another law is ignored with a warning, as before.
    let exp = Experiment::load(None, &sets(&["controller.c1=3"])).unwrap();
    assert_eq!(
        exp.warnings,
        ["controller.c1 applies only to the farthest, farthest_assigned, farthest_sectors laws and is ignored"]
    );
    assert!(control::register(Arc::new(TowardsLaw(Vec::new())))
        .unwrap_err()
        .message
        .contains("already registered"));
}

#[test]
fn a_registered_law_runs_in_a_sweep_over_its_own_parameter() {
    register_towards();
    let dir = tempfile::tempdir().unwrap();
    let def = sweep::SweepDef::load(
        None,
        &sets(&[
            "sweep.controllers=[\"towards\"]",
            "sweep.n_sheep=[10]",
            "sweep.seeds=[1, 2]",
            "sweep.vary={\"controller.g\" = [0.5, 2.0]}",
            "run.t_max=5",
        ]),
    )
    .unwrap();
    assert_eq!(def.cell_count(), 2);
    let gains: Vec<f64> = def
        .tasks()
        .iter()
        .map(|t| def.experiment(t).unwrap().law_params.get("g"))
        .collect();
    assert_eq!(gains, [0.5, 0.5, 2.0, 2.0]);
    let ensemble = Ensemble::new(Some(2), Ensemble::no_interrupt());
    let report = sweep::run_sweep(&def, dir.path(), (1, 1), &ensemble).unwrap();
    assert_eq!(report.ran, 4);
    let runs = std::fs::read_to_string(dir.path().join("runs.jsonl")).unwrap();
    // Each record names its law twice: in the task and in the summary.
    assert_eq!(runs.lines().count(), 4);
    assert_eq!(runs.matches("\"controller\":\"towards\"").count(), 8);
    // The two gains give two different runs of the same placement.
    let finals: Vec<serde_json::Value> = runs
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|r| r["seed"] == 1)
        .map(|r| r["summary"]["x_T_final"].clone())
        .collect();
    assert_eq!(finals.len(), 2);
    assert_ne!(finals[0], finals[1]);
}

/// The paper's law on another surface: y = k·x_T with k ≠ K1.
#[derive(Debug)]
struct OtherSurface {
    law: Lyapunov,
    surface: ScaledTarget,
}

impl Controller for OtherSurface {
    fn name(&self) -> &str {
        "other_surface"
    }
    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        self.law.control(s)
    }
    fn surface(&self) -> Option<&dyn SlidingSurface> {
        Some(&self.surface)
    }
    fn sliding_gain(&self, s: &ControlInput<'_>) -> Option<f64> {
        self.law.sliding_gain(s)
    }
}

#[test]
fn ideal_sliding_follows_the_surface_the_law_declares() {
    let exp = common::experiment(&["run.t_max=30"]);
    let k = 2.0;
    let mut model = exp.model;
    model.k1 = k;
    let given = OtherSurface {
        law: Lyapunov::new(model),
        surface: ScaledTarget { k },
    };
    let run = run_experiment(
        &exp,
        RunRequest {
            controller: Some(Arc::new(given)),
            keep: Keep::States,
            ..RunRequest::default()
        },
    )
    .unwrap();
    assert_eq!(run.summary.shepherd_dynamics, "ideal_sliding");
    let entry = run.summary.sliding_entry_time.expect("reaches its surface");
    let trace: Trace = run.trace.unwrap();
    let l = exp.problem().unwrap().layout();
    let mut checked = 0;
    for (p, s) in trace.samples.iter().zip(&trace.states) {
        if p.t > entry && p.mode == shepherd::Mode::Sliding {
            let (x, y) = (l.sheep(s, exp.target()), l.shepherd(s));
            let e = (k * x[0] - y[0]).hypot(k * x[1] - y[1]);
            assert!(e < 1e-6, "|2 x_T − y| = {e} at t = {}", p.t);
            // Not the experiment's own surface K1 = 1.5.
            assert!((1.5 * x[0] - y[0]).hypot(1.5 * x[1] - y[1]) > 1e-3);
            checked += 1;
        }
    }
    assert!(checked > 10, "{checked} sliding samples");
    // A law without a surface cannot slide.
    let e = exp
        .with(|s| s.shepherd.dynamics = shepherd::config::DynamicsChoice::IdealSliding)
        .unwrap()
        .with_controller(Arc::new(MyFarthest(Farthest::default())))
        .unwrap_err();
    assert_eq!(e.key.as_deref(), Some("shepherd.dynamics"));
    assert!(e.message.contains("my_farthest has none"), "{e}");
}

/// Records what it saw of the swarm; steers like the baseline.
#[derive(Debug, Default)]
struct Watcher {
    seen: Mutex<Vec<(Vec<f64>, Vec2)>>,
}

impl Controller for Watcher {
    fn name(&self) -> &str {
        "watcher"
    }
    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        let mut seen = self.seen.lock().unwrap();
        if seen.len() < 50 {
            let mut xy: Vec<f64> = s.swarm.xs.to_vec();
            xy.extend_from_slice(s.swarm.ys);
            seen.push((xy, s.x_t));
        }
        Farthest::default().control(s)
    }
}

#[test]
fn a_law_reads_every_sheep_position_from_the_state_itself() {
    let exp = common::experiment(&["run.t_max=1"]);
    let watcher = Arc::new(Watcher::default());
    run_experiment(
        &exp,
        RunRequest {
            controller: Some(watcher.clone()),
            ..RunRequest::default()
        },
    )
    .unwrap();
    let seen = watcher.seen.lock().unwrap();
    let n = exp.n_sheep();
    // The first call is the RHS at the initial state.
    let initial = exp.problem().unwrap().initial;
    assert_eq!(seen[0].0, initial[..2 * n]);
    for (xy, x_t) in seen.iter() {
        assert_eq!(xy.len(), 2 * n);
        assert_eq!([xy[exp.target()], xy[n + exp.target()]], *x_t);
    }
}

#[test]
fn the_custom_controller_example_records_a_run_and_sweeps_it_beside_the_paper_law() {
    let exe = std::env::current_exe().unwrap();
    let example = exe
        .parent()
        .and_then(|d| d.parent())
        .unwrap()
        .join("examples")
        .join("custom_controller");
    let dir = tempfile::tempdir().unwrap();
    let out = common::succeed(std::process::Command::new(&example).arg(dir.path()));
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        stdout.starts_with("run: controller behind (raw), target_reached at t = "),
        "{stdout}"
    );
    for ext in ["csv", "rrd", "mcap"] {
        let f = dir.path().join(format!("behind.{ext}"));
        assert!(std::fs::metadata(&f).unwrap().len() > 0, "{}", f.display());
    }
    let csv = std::fs::read_to_string(dir.path().join("behind.csv")).unwrap();
    let last = csv.lines().last().unwrap();
    let target_distance: f64 = last.split(',').nth(9).unwrap().parse().unwrap();
    assert!((target_distance - 0.1).abs() < 1e-9, "{last}");
    let outcomes = std::fs::read_to_string(dir.path().join("custom-sweep/outcomes.csv")).unwrap();
    let rows: Vec<Vec<&str>> = outcomes
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let laws: Vec<(&str, &str)> = rows.iter().map(|r| (r[1], r[2])).collect();
    assert_eq!(laws, [("behind", "4"), ("lyapunov", "4")]);
    assert!(stdout.contains("sweep: 8 runs"), "{stdout}");
}

#[test]
fn a_registered_law_and_a_given_controller_draw_a_fig1_style_figure() {
    register_towards();
    let dir = tempfile::tempdir().unwrap();
    let mut exps = shepherd::study::figures::fig1_experiments(&[
        shepherd::config::Override::new("run.t_max", 2.0),
        shepherd::config::Override::new("controller.law", "towards"),
    ])
    .unwrap();
    // One panel by name, one with a controller object in place of its law.
    exps[1] = exps[1]
        .with_controller(Arc::new(MyFarthest(Farthest::default())))
        .unwrap();
    let outputs = shepherd::record::Outputs {
        rrd: true,
        ..Default::default()
    };
    let (runs, images) = shepherd::study::figures::fig1(
        &exps,
        dir.path(),
        &outputs,
        &Ensemble::new(Some(2), Ensemble::no_interrupt()),
    )
    .unwrap();
    let laws: Vec<&str> = runs.iter().map(|r| r.summary.controller.as_str()).collect();
    assert_eq!(laws, ["towards", "my_farthest", "towards", "towards"]);
    for r in &runs {
        assert!(r.files.rrd.as_ref().is_some_and(|p| p.exists()));
    }
    assert!(images
        .iter()
        .any(|p| p.extension().is_some_and(|e| e == "png")));
}
