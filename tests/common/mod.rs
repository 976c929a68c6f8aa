//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Output};
use std::sync::Arc;

use shepherd::config::Experiment;
use shepherd::control::{ControlInput, Controller};
use shepherd::integrate::IntegratorSpec;
use shepherd::model::{Layout, ModelParams, Swarm, Vec2};
use shepherd::observe::{Observer, Trace};
use shepherd::{simulate, Limits, Problem, ShepherdDynamics, Summary};

/// A damped rotation ẏ = A y, A = [[−a, w], [−w, −a]] (a = 0.3, w = 2): y(t) = e^{−at} R(wt) y0,
/// the smooth reference problem of the integrator tests.
pub struct DampedRotation;
const DAMPING_A: f64 = 0.3;
const ROTATION_W: f64 = 2.0;
impl shepherd::integrate::Rhs for DampedRotation {
    fn dim(&self) -> usize {
        2
    }
    fn eval(&self, _t: f64, y: &[f64], d: &mut [f64]) {
        d[0] = -DAMPING_A * y[0] + ROTATION_W * y[1];
        d[1] = -ROTATION_W * y[0] - DAMPING_A * y[1];
    }
}

/// The damped rotation's exact solution from y0 = (1, 0).
pub fn damped_rotation_exact(t: f64) -> [f64; 2] {
    let e = (-DAMPING_A * t).exp();
    [e * (ROTATION_W * t).cos(), -e * (ROTATION_W * t).sin()]
}

/// A shepherd that stands still: makes the sheep dynamics solvable by hand.
#[derive(Debug)]
pub struct StandStill;

impl Controller for StandStill {
    fn name(&self) -> &'static str {
        "stand_still"
    }
    fn control(&self, _s: &ControlInput) -> Vec2 {
        [0.0, 0.0]
    }
}

/// A problem built by hand: `sheep` with the target at index 0, a motionless shepherd at `y`.
pub fn still_problem(params: ModelParams, sheep: &[Vec2], y: Vec2, t_max: f64) -> Problem {
    let layout = Layout::new(sheep.len());
    Problem {
        name: "hand".into(),
        swarm: Swarm::new(params, sheep.len()),
        controller: Arc::new(StandStill),
        dynamics: ShepherdDynamics::Raw,
        targets: vec![shepherd::control::Target {
            index: 0,
            goal: [0.0, 0.0],
        }],
        initial: layout.pack(sheep, y),
        seed: None,
        t_max,
        stop_radius: 0.1,
        output_interval: 0.05,
        collision_distance: 1e-9,
        sample_period: None,
        method_choice: None,
        experiment_sha256: None,
        settled_from: 0.0,
        noise: None,
    }
}

/// One sheep at x = −1 on the axis, pushed by a motionless shepherd at y = −3 with the far
/// law ẋ = γ1/(x − y): (x − y)² = 4 + 2γ1·t, so |x_T| = 0.1 (x = −0.1, the stop radius) at
/// t* = (2.9² − 4)/2. The problem and t*.
pub fn pushed_sheep() -> (Problem, f64) {
    let p = still_problem(ModelParams::default(), &[[-1.0, 0.0]], [-3.0, 0.0], 10.0);
    (p, (2.9f64 * 2.9 - 4.0) / 2.0)
}

/// Two sheep 1 apart, no shepherd to speak of: u = d² obeys u̇ = 4(m_b − m_a u) beyond ℓ_b,
/// so u(t) = m_b/m_a + (1 − m_b/m_a)·e^{−4 m_a t}; with a collision distance of 0.8 the
/// collision is at t* = ln((1 − 0.5)/(0.64 − 0.5))/40. The problem and t*.
pub fn relaxing_pair() -> (Problem, f64) {
    let mut p = still_problem(
        ModelParams::default(),
        &[[10.0, 0.0], [11.0, 0.0]],
        [1e7, 1e7],
        1.0,
    );
    p.collision_distance = 0.8;
    (p, ((1.0f64 - 0.5) / (0.64 - 0.5)).ln() / 40.0)
}

/// A sweep of six short runs (N = 5, both laws, seeds 1 to 3, to t = 2): the command line's
/// arguments without `--out`.
pub const TINY_SWEEP: &[&str] = &[
    "sweep",
    "--set",
    "sweep.n_sheep=[5]",
    "--set",
    "sweep.seeds=[1,3]",
    "--set",
    "run.t_max=2.0",
];

/// Files in `dir`, sorted (none if it does not exist).
pub fn listing(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Whether the tests run in CI (`CI` set to anything but empty, `0` or `false`, as CI services
/// set it): tests that skip on a machine without a capability refuse to skip there.
pub fn on_ci() -> bool {
    std::env::var("CI")
        .is_ok_and(|v| !matches!(v.trim().to_ascii_lowercase().as_str(), "" | "0" | "false"))
}

/// The default experiment with overrides.
pub fn experiment(sets: &[&str]) -> Experiment {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Experiment::load(None, &sets).expect("valid test experiment")
}

/// Solve `p` with the method `spec` (no outside limits), reporting to `observer`.
pub fn solve(p: &Problem, spec: &IntegratorSpec, observer: &mut dyn Observer) -> Summary {
    let mut integrator = spec.build(p.layout().len());
    simulate(p, integrator.as_mut(), observer, &Limits::default()).expect("simulation runs")
}

/// Run with a trace that keeps states.
pub fn run_traced(p: &Problem, spec: &IntegratorSpec) -> (Summary, Trace) {
    let mut trace = Trace::with_states();
    let s = solve(p, spec, &mut trace);
    (s, trace)
}

/// Max-norm distance between two states.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Least-squares slope of log(err) against log(h).
pub fn log_slope(h: &[f64], err: &[f64]) -> f64 {
    let xs: Vec<f64> = h.iter().map(|v| v.ln()).collect();
    let ys: Vec<f64> = err.iter().map(|v| v.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let num: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let den: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    num / den
}

/// Run an experiment as `shepherd run` does (its own step limit), with a trace that keeps states.
pub fn run_experiment(exp: &Experiment) -> (Summary, Trace) {
    let mut trace = Trace::with_states();
    let s = exp
        .run(&mut trace, &Limits::default())
        .expect("simulation runs");
    (s, trace)
}

/// `shepherd run` arguments that print the summary as JSON and write no file (after the
/// experiment and its own flags).
pub const JSON_ONLY: [&str; 4] = ["--json", "--no-csv", "--no-rrd", "--no-mcap"];

/// Runs `cmd` and asserts that it exits 0, showing its stderr if not; returns its output.
pub fn succeed(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A child process started in a process group of its own, which is killed whole when the
/// guard is dropped (on success and when a test panics), so that no test leaves a process
/// behind. (`rerun` from PyPI is a Python entry point that starts the viewer as its child:
/// killing the Python process alone would orphan the viewer.)
pub struct Reaped(Option<Child>);

impl Reaped {
    /// Starts `cmd` in a new process group.
    pub fn spawn(cmd: &mut Command) -> std::io::Result<Reaped> {
        cmd.process_group(0).spawn().map(|c| Reaped(Some(c)))
    }

    /// The process id (also the group's id).
    pub fn id(&self) -> u32 {
        self.0.as_ref().map_or(0, Child::id)
    }

    /// Waits for the child to exit by itself and returns its output; the group is still
    /// killed afterwards (a grandchild that outlived it goes with it).
    pub fn wait_with_output(mut self) -> std::io::Result<Output> {
        let child = self.0.take().expect("not waited yet");
        let pgid = child.id();
        let out = child.wait_with_output();
        kill_group(pgid);
        out
    }
}

fn kill_group(pgid: u32) {
    // Signals every process of the group; a group that is gone already is no error.
    let _ = Command::new("kill")
        .args(["-KILL", "--", &format!("-{pgid}")])
        .stderr(std::process::Stdio::null())
        .status();
}

impl Drop for Reaped {
    fn drop(&mut self) {
        if let Some(mut child) = self.0.take() {
            kill_group(child.id());
            let _ = child.wait();
        }
    }
}
