//! The noisy model (`model.noise`, #53) through the experiment layer: σ = 0 is the
//! deterministic model to the bit; a noisy run is a function of its seeds alone (the same
//! on any thread count, another path under another noise seed); one step is the drift's step
//! plus σ times the path's increment, component by component, built apart from the method;
//! Euler–Maruyama converges
//! strongly at order 1 on the swarm, each step size sampling one Brownian path; bad noise
//! input is one line naming its key, exit 2, nothing written.

mod common;

use std::process::Command;

use shepherd::config::Experiment;
use shepherd::integrate::{BrownianPath, Rhs};
use shepherd::problem::Mode;
use shepherd::{Limits, Summary};

fn load(sets: &[&str]) -> Result<Experiment, String> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Experiment::load(None, &sets).map_err(|e| e.to_string())
}

/// A run's summary as JSON, its wall time left out (the one field that is not the run's).
fn json(mut s: Summary) -> String {
    s.wall_s = 0.0;
    serde_json::to_string(&s).unwrap()
}

fn summary(sets: &[&str]) -> Summary {
    load(sets)
        .unwrap()
        .run(&mut (), &Limits::default())
        .unwrap()
}

/// N = 10, σ = 0.3 for two seconds on Euler–Maruyama's step of 1e-3.
const NOISY: [&str; 4] = [
    "model.noise=0.3",
    "integrator.method=euler_maruyama",
    "integrator.dt=1e-3",
    "run.t_max=2",
];

#[test]
fn zero_noise_is_the_deterministic_model_to_the_bit() {
    let base = ["run.t_max=2", "integrator.method=rk4", "integrator.dt=1e-3"];
    let plain = json(summary(&base));
    let zero = json(summary(
        &[&base[..], &["model.noise=0", "model.shepherd_noise=0"]].concat(),
    ));
    assert_eq!(plain, zero);
    assert!(!plain.contains("noise"), "{plain}");
    // An ODE method is fine at σ = 0, and Euler–Maruyama without noise is forward Euler.
    let euler = json(summary(&[
        "run.t_max=2",
        "integrator.method=euler",
        "integrator.dt=1e-3",
    ]));
    let em = json(summary(&[
        "run.t_max=2",
        "integrator.method=euler_maruyama",
        "integrator.dt=1e-3",
        "model.noise=0",
    ]));
    assert_eq!(em.replace("euler_maruyama", "euler"), euler);
}

#[test]
fn a_noisy_run_is_a_function_of_its_seeds_on_any_thread_count() {
    let a = summary(&NOISY);
    let noise = a.noise.expect("a noisy run's summary names its noise");
    assert_eq!(
        (noise.sigma, noise.sigma_shepherd, noise.seed),
        (0.3, 0.0, 1)
    );
    assert_eq!(a.shepherd_dynamics, "raw", "no sliding mode under noise");
    let a = json(a);
    assert!(a.contains("\"noise\":{\"sigma\":0.3"), "{a}");
    assert_eq!(a, json(summary(&NOISY)), "the same seeds, the same run");
    let threads = [&NOISY[..], &["run.threads=2"]].concat();
    assert_eq!(a, json(summary(&threads)));
    // The noise seed defaults to the placement's, and names the path alone.
    let same = [&NOISY[..], &["scenario.noise_seed=1"]].concat();
    assert_eq!(a, json(summary(&same)));
    let other = json(summary(&[&NOISY[..], &["scenario.noise_seed=2"]].concat()));
    assert_ne!(a, other);
    // The deterministic run of the same experiment differs from both.
    let still = json(summary(&[&NOISY[..], &["model.noise=0"]].concat()));
    assert_ne!(a, still);
}

#[test]
fn one_step_is_the_drift_step_plus_sigma_times_the_paths_increment_per_component() {
    // Built apart from the method: the raw drift's Euler step, and σ (sheep) or σ_y
    // (shepherds) times W(h) − W(0) of the path the noise keys name, queried on its own.
    let exp = load(&[
        "model.noise=0.3",
        "model.shepherd_noise=0.2",
        "scenario.n_shepherds=2",
        "controller.law=arc",
        "integrator.method=euler_maruyama",
        "integrator.dt=1e-3",
        "scenario.seed=4",
        "run.t_max=2",
    ])
    .unwrap();
    let p = exp.problem().unwrap();
    let (h, dim, n) = (1e-3, p.layout().len(), p.layout().n);
    let rhs = p.rhs(Mode::Raw);
    let mut integ = p.integrator(&exp.integrator).unwrap();
    integ.reset(0.0, &p.initial);
    integ.advance(&rhs, h, &mut |_, _| false).unwrap();
    let mut f = vec![0.0; dim];
    rhs.eval(0.0, &p.initial, &mut f);
    // The noise seed is the placement's (4) by default; the path spans [0, t_max].
    let mut path = BrownianPath::new(4, dim, 0.0, 2.0, 1e-5).unwrap();
    let (mut w, mut w0) = (vec![0.0; dim], vec![0.0; dim]);
    path.value_into(h, &mut w);
    path.value_into(0.0, &mut w0);
    for k in 0..dim {
        let sigma = if k < 2 * n { 0.3 } else { 0.2 };
        let want = p.initial[k] + h * f[k] + sigma * (w[k] - w0[k]);
        assert!(
            (integ.state()[k] - want).abs() <= 1e-15 * want.abs().max(1.0),
            "component {k}: {} against {want}",
            integ.state()[k]
        );
    }
}

/// The state at t = 1 of the swarm herded by the arc law (a continuous law: the switching
/// ones turn a step's error into a different decision) with σ = 0.5, at step `dt`, on the
/// path of `seed`.
fn final_state(dt: f64, seed: u64) -> Vec<f64> {
    let exp = load(&[
        "model.noise=0.5",
        "integrator.method=euler_maruyama",
        &format!("integrator.dt={dt}"),
        "scenario.noise_resolution=1e-6",
        &format!("scenario.noise_seed={seed}"),
        "scenario.settle=0.5",
        "controller.law=arc",
        "run.t_max=1",
        "run.stop_radius=0",
    ])
    .unwrap();
    let (s, trace) = common::run_experiment(&exp);
    assert_eq!(s.stop_reason.as_str(), "t_max", "{s:?}");
    trace.states.last().unwrap().clone()
}

#[test]
fn euler_maruyama_converges_strongly_at_order_one_on_the_swarm() {
    let dts = [2e-3, 1e-3, 5e-4, 2.5e-4];
    let seeds = 12u64;
    let mut err = vec![0.0; dts.len()];
    for seed in 1..=seeds {
        // The reference: 1/16 of the finest step, on the same path.
        let reference = final_state(2.5e-4 / 16.0, seed);
        for (e, &dt) in err.iter_mut().zip(&dts) {
            *e += common::max_diff(&final_state(dt, seed), &reference) / seeds as f64;
        }
    }
    let slope = common::log_slope(&dts, &err);
    eprintln!("strong errors {err:?}, order {slope}");
    assert!((0.85..=1.15).contains(&slope), "order {slope}: {err:?}");
}

#[test]
fn a_noisy_runs_recording_names_its_noise() {
    let dir = tempfile::tempdir().unwrap();
    let shepherd = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .current_dir(dir.path())
            .args(args)
            .output()
            .unwrap()
    };
    let mut args = vec!["run", "--no-rrd", "--set", "output.dir=\"out\""];
    for s in NOISY {
        args.extend(["--set", s]);
    }
    args.extend(["--set", "scenario.noise_seed=7"]);
    assert!(shepherd(&args).status.success());
    let out = shepherd(&["summary", "out/fig1a.mcap"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(
            "noise: σ = 0.3, σ_y = 0, on the Brownian path of seed 7 (resolution 0.00001)"
        ),
        "{text}"
    );
    // A deterministic run's says nothing of noise.
    assert!(shepherd(&[
        "run",
        "--no-rrd",
        "--set",
        "output.dir=\"plain\"",
        "--t-max",
        "1"
    ])
    .status
    .success());
    let out = shepherd(&["summary", "plain/fig1a.mcap"]);
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stdout).contains("noise"));
}

#[test]
fn auto_picks_the_sde_method_for_a_noisy_model() {
    let e = load(&["model.noise=0.3", "integrator.dt=1e-3"]).unwrap();
    assert_eq!(e.integrator.name(), "euler_maruyama");
    assert!(
        e.integrator_description().contains("noise"),
        "{}",
        e.integrator_description()
    );
    // Its step is integrator.dt, which applies: no warning that it is ignored, and the
    // recorded experiment holds it.
    assert!(e.warnings.is_empty(), "{:?}", e.warnings);
    assert_eq!(e.integrator.setting(), 1e-3);
    assert!(e.to_commented_toml().contains("\ndt = 0.001  #"));
}

#[test]
fn bad_noise_input_is_one_line_naming_the_key() {
    let cases: &[(&[&str], &str)] = &[
        (&["model.noise=-1"], "model.noise"),
        (&["model.noise=nan"], "model.noise"),
        (&["model.shepherd_noise=inf"], "model.shepherd_noise"),
        (
            &["model.noise=0.3", "integrator.method=dopri5"],
            "use an SDE method (euler_maruyama)",
        ),
        (
            &["model.shepherd_noise=0.3", "integrator.method=rkc"],
            "model.shepherd_noise = 0.3",
        ),
        (
            &["model.noise=0.3", "shepherd.dynamics=ideal_sliding"],
            "shepherd.dynamics",
        ),
        (
            &[
                "model.noise=0.3",
                "integrator.method=euler_maruyama",
                "integrator.dt=0.05",
            ],
            "stability limit 2/(m_a·N) = 0.02",
        ),
        (
            &[
                "model.noise=0.3",
                "integrator.method=euler_maruyama",
                "integrator.dt=1e-6",
            ],
            "scenario.noise_resolution",
        ),
        (
            &["model.noise=0.3", "scenario.noise_resolution=0"],
            "scenario.noise_resolution",
        ),
        (
            &["model.noise=0.3", "scenario.noise_resolution=500"],
            "not below run.t_max",
        ),
        (&["model.noise=0.3", "scenario.noise_seed=-1"], "noise_seed"),
        // The span is checked first, noise or not.
        (&["model.noise=0.3", "run.t_max=-1"], "run.t_max must be"),
        (&["run.t_max=-1"], "run.t_max must be"),
    ];
    for (sets, want) in cases {
        let e = load(sets).expect_err(&format!("{sets:?} is refused"));
        assert!(e.contains(want), "{sets:?}: {e}");
        assert!(!e.contains('\n'), "{sets:?}: one line: {e}");
    }
    // The command line: exit 2, the one line, nothing written.
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .current_dir(dir.path())
        .args([
            "run",
            "--set",
            "model.noise=0.3",
            "--set",
            "integrator.method=dopri5",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("integrator.method") && err.trim().lines().count() == 1,
        "{err}"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
