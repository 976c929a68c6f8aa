//! The `shepherd` command line: flags → validated experiment → one library call → exit code.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Args, Parser, Subcommand};

use shepherd::conditions::Conditions;
use shepherd::config::{ConfigError, Experiment};
use shepherd::observe::{unused_path, CsvRecorder, ObserveError, Observer, Sample};
use shepherd::{simulate, Summary};

/// Exit codes.
const EXIT_CONDITION_FAILS: u8 = 1;
const EXIT_BAD_INPUT: u8 = 2;
const EXIT_NUMERICAL: u8 = 3;

#[derive(Parser)]
#[command(
    name = "shepherd",
    version,
    about = "Simulate collision-free shepherding of a target sheep in a swarm (Deng, Li, Ogura, Wakamiya)",
    long_about = "Simulate one shepherd guiding a target sheep to the origin through a swarm, with the \
                  paper's model (Section II), its Lyapunov controller (eq. uy) or the farthest-agent \
                  baseline, and a choice of ODE integrators.\n\n\
                  Exit codes: 0 ok; 1 a checked condition fails (check); 2 bad input; 3 the run failed numerically."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run an experiment (the embedded Fig. 1a default if none is given) and print a summary.
    Run(RunArgs),
    /// Print the Theorem 1 and controllability verdicts; exit 1 if Theorem 1's condition fails.
    Check(ExperimentArgs),
    /// Print the fully resolved experiment as commented TOML, to start a new one from.
    Config(ExperimentArgs),
}

#[derive(Args)]
struct ExperimentArgs {
    /// Experiment file (TOML); the embedded default (Fig. 1a) if omitted.
    experiment: Option<PathBuf>,
    /// Override any setting: section.key=value, e.g. --set model.gamma1=2 (repeatable).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    set: Vec<String>,
    /// Number of sheep (scenario.n_sheep).
    #[arg(long)]
    sheep: Option<u64>,
    /// Placement seed (scenario.seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Controller: lyapunov | farthest (controller.law).
    #[arg(long)]
    controller: Option<String>,
    /// Integrator: euler | rk4 | dopri5 | dop853 (integrator.method).
    #[arg(long)]
    integrator: Option<String>,
    /// Fixed step for euler/rk4 (integrator.dt).
    #[arg(long, allow_hyphen_values = true)]
    dt: Option<f64>,
    /// Relative tolerance for dopri5/dop853 (integrator.rtol).
    #[arg(long, allow_hyphen_values = true)]
    rtol: Option<f64>,
    /// Absolute tolerance for dopri5/dop853 (integrator.atol).
    #[arg(long, allow_hyphen_values = true)]
    atol: Option<f64>,
    /// End time (run.t_max).
    #[arg(long = "t-max", allow_hyphen_values = true)]
    t_max: Option<f64>,
    /// Output folder (output.dir).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct RunArgs {
    #[command(flatten)]
    exp: ExperimentArgs,
    /// Print one JSON object (the summary) instead of the human summary.
    #[arg(long)]
    json: bool,
    /// Do not write the CSV time series.
    #[arg(long = "no-csv")]
    no_csv: bool,
    /// No progress line on stderr.
    #[arg(long, short)]
    quiet: bool,
}

impl ExperimentArgs {
    fn load(&self) -> Result<Experiment, ConfigError> {
        let mut sets = Vec::new();
        let mut flag = |key: &str, v: Option<String>| {
            if let Some(v) = v {
                sets.push(format!("{key}={v}"));
            }
        };
        flag("scenario.n_sheep", self.sheep.map(|v| v.to_string()));
        flag("scenario.seed", self.seed.map(|v| v.to_string()));
        flag(
            "controller.law",
            self.controller.as_ref().map(|v| format!("\"{v}\"")),
        );
        flag(
            "integrator.method",
            self.integrator.as_ref().map(|v| format!("\"{v}\"")),
        );
        flag("integrator.dt", self.dt.map(|v| format!("{v:?}")));
        flag("integrator.rtol", self.rtol.map(|v| format!("{v:?}")));
        flag("integrator.atol", self.atol.map(|v| format!("{v:?}")));
        flag("run.t_max", self.t_max.map(|v| format!("{v:?}")));
        flag(
            "output.dir",
            self.out
                .as_ref()
                .map(|v| toml::Value::String(v.display().to_string()).to_string()),
        );
        // Generic --set comes last so it wins over the named flags.
        sets.extend(self.set.iter().cloned());
        let exp = Experiment::load(self.experiment.as_deref(), &sets)?;
        for w in &exp.warnings {
            eprintln!("warning: {w}");
        }
        Ok(exp)
    }
}

/// A one-line progress report on stderr, at most every half second of wall time.
struct Progress {
    t_max: f64,
    last: Instant,
    shown: bool,
}

impl Observer for Progress {
    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        if self.last.elapsed() >= Duration::from_millis(500) {
            self.last = Instant::now();
            self.shown = true;
            eprint!(
                "\r  t = {:>9.3} / {} ({:>3.0}%)  |x_T| = {:<10.4}  steps {:<9}  RHS {}   ",
                s.t,
                self.t_max,
                100.0 * s.t / self.t_max,
                s.target_distance,
                s.step,
                s.rhs_evals
            );
        }
        Ok(())
    }
    fn finish(&mut self, _: &Summary) -> Result<(), ObserveError> {
        if self.shown {
            eprint!("\r{:<100}\r", "");
        }
        Ok(())
    }
}

fn print_human(exp: &Experiment, s: &Summary, csv: Option<&PathBuf>) {
    println!(
        "stop:               {} at t = {}",
        s.stop_reason.as_str(),
        s.t_end
    );
    if let Some(f) = &s.failure {
        println!("failure:            {f}");
    }
    println!(
        "target x_T:         ({:.6}, {:.6}), |x_T| = {:.6} (stop radius {})",
        s.x_T_final[0], s.x_T_final[1], s.x_T_norm_final, exp.stop_radius
    );
    println!("Lyapunov V:         {:.6} → {:.6}", s.V_initial, s.V_final);
    println!("min pair distance:  {:.6}", s.min_pair_distance);
    match s.sliding_entry_time {
        Some(t) => println!(
            "sliding:            entered at t = {t:.6e}, {} exits",
            s.sliding_exits
        ),
        None if exp.dynamics.name() == "ideal_sliding" => {
            println!("sliding:            never reached")
        }
        None => {}
    }
    println!(
        "solver:             {} RHS evaluations, {} accepted / {} rejected steps, {:.3} s wall",
        s.rhs_evals, s.steps_accepted, s.steps_rejected, s.wall_s
    );
    if let Some(p) = csv {
        println!("time series:        {}", p.display());
    }
}

fn run(args: &RunArgs) -> Result<u8, (u8, String)> {
    let bad = |e: ConfigError| (EXIT_BAD_INPUT, e.to_string());
    let exp = args.exp.load().map_err(bad)?;
    let problem = exp.problem().map_err(bad)?;
    let conditions = Conditions::of(&exp.model, exp.n_sheep());
    let mut observers: Vec<Box<dyn Observer>> = Vec::new();
    let mut csv_path = None;
    if exp.write_csv && !args.no_csv {
        std::fs::create_dir_all(&exp.out_dir).map_err(|e| {
            (
                EXIT_BAD_INPUT,
                format!("cannot create output folder {}: {e}", exp.out_dir.display()),
            )
        })?;
        let path = unused_path(&exp.out_dir, &exp.name, "csv");
        observers.push(Box::new(CsvRecorder::new(&path)));
        csv_path = Some(path);
    }
    if !args.quiet && std::io::stderr().is_terminal() {
        observers.push(Box::new(Progress {
            t_max: exp.t_max,
            last: Instant::now(),
            shown: false,
        }));
    }
    if !args.json {
        println!(
            "shepherd run: {} — {} ({}), {}, N = {}{}",
            exp.name,
            problem.controller.name(),
            problem.dynamics.name(),
            exp.integrator.describe(),
            exp.n_sheep(),
            exp.seed()
                .map(|s| format!(", seed {s}"))
                .unwrap_or_default()
        );
        print!("{}", conditions.report());
    }
    if !conditions.theorem1 {
        eprintln!(
            "warning: Theorem 1's condition f_y^max < M_b fails ({} ≥ {}): collisions are not ruled out",
            conditions.f_y_max, conditions.big_m_b
        );
    }
    let summary =
        simulate(&problem, &exp.integrator, &mut observers).map_err(|e| (1, e.to_string()))?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&summary).expect("summary serialises")
        );
    } else {
        print_human(&exp, &summary, csv_path.as_ref());
    }
    if summary.stop_reason.is_failure() {
        let why = summary.failure.clone().unwrap_or_default();
        return Err((EXIT_NUMERICAL, format!("the run failed numerically: {why}")));
    }
    Ok(0)
}

fn check(args: &ExperimentArgs) -> Result<u8, (u8, String)> {
    let exp = args.load().map_err(|e| (EXIT_BAD_INPUT, e.to_string()))?;
    let c = Conditions::of(&exp.model, exp.n_sheep());
    println!("{}: N = {}", exp.name, exp.n_sheep());
    print!("{}", c.report());
    Ok(if c.theorem1 { 0 } else { EXIT_CONDITION_FAILS })
}

fn config(args: &ExperimentArgs) -> Result<u8, (u8, String)> {
    let exp = args.load().map_err(|e| (EXIT_BAD_INPUT, e.to_string()))?;
    print!("{}", exp.to_commented_toml());
    Ok(0)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run(a) => run(a),
        Command::Check(a) => check(a),
        Command::Config(a) => config(a),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err((code, msg)) => {
            eprintln!("shepherd: error: {msg}");
            ExitCode::from(code)
        }
    }
}
