//! The `shepherd` command line: flags → validated experiment → one library call → exit code.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use clap::{Args, Parser, Subcommand};

use shepherd::conditions::Conditions;
use shepherd::config::{ConfigError, Experiment};
use shepherd::observe::{recorders, ObserveError, Observer, Outputs, RunFiles, Sample};
use shepherd::{simulate_with, study, Limits, StopReason, Summary};

/// Exit codes.
const EXIT_CONDITION_FAILS: u8 = 1;
const EXIT_BAD_INPUT: u8 = 2;
const EXIT_NUMERICAL: u8 = 3;
const EXIT_INTERRUPTED: u8 = 130;

const DEFAULT_VIEWER: &str = "rerun+http://127.0.0.1:9876/proxy";

/// The process-wide Ctrl-C flag: the first Ctrl-C asks runs to stop and finish their files;
/// a second one exits at once.
fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        let _ = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                std::process::exit(EXIT_INTERRUPTED as i32);
            }
        });
        flag
    })
    .clone()
}

#[derive(Parser)]
#[command(
    name = "shepherd",
    version,
    about = "Simulate collision-free shepherding of a target sheep in a swarm (Deng, Li, Ogura, Wakamiya)",
    long_about = "Simulate one shepherd guiding a target sheep to the origin through a swarm, with the \
                  paper's model (Section II), its Lyapunov controller (eq. uy) or the farthest-agent \
                  baseline, and a choice of ODE integrators.\n\n\
                  Exit codes: 0 ok; 1 a checked condition fails (check); 2 bad input; 3 the run failed numerically; 130 interrupted (Ctrl-C; files are finished)."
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
    /// Regenerate a figure of the paper (fig1: trajectories of the four panels, recorded).
    Figure(FigureArgs),
    /// Run a parameter sweep (the embedded Fig. 2 campaign if no file is given); resumable.
    Sweep(SweepArgs),
    /// Combine the folders of a sharded sweep into one summary and plot.
    Merge(MergeArgs),
    /// Check the paper's claims with fresh simulations and print a verdict for each.
    Claims(ClaimsArgs),
    /// Compare integrators on one experiment: error against a reference, cost, work-precision diagram.
    Compare(CompareArgs),
}

#[derive(Args)]
struct CompareArgs {
    #[command(flatten)]
    exp: ExperimentArgs,
    /// Methods to compare (comma-separated): euler, rk4, dopri5, dop853, bdf, rkc.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "euler,rk4,dopri5,dop853,bdf,rkc"
    )]
    integrators: Vec<String>,
    /// Step sizes of the fixed-step methods (comma-separated).
    #[arg(
        long = "dts",
        value_delimiter = ',',
        default_value = "1e-3,5e-4,2.5e-4,1.25e-4"
    )]
    dts: Vec<f64>,
    /// Tolerances of the adaptive methods: rtol = tol, atol = tol·atol-factor (comma-separated).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1e-4,1e-6,1e-8",
        allow_hyphen_values = true
    )]
    tol: Vec<f64>,
    /// atol = tol × this factor.
    #[arg(
        long = "atol-factor",
        default_value_t = 1e-2,
        allow_hyphen_values = true
    )]
    atol_factor: f64,
    /// Shepherd dynamics (comma-separated): raw, ideal_sliding; default: the experiment's.
    #[arg(long, value_delimiter = ',')]
    dynamics: Vec<String>,
    /// Reference run as method:setting, e.g. dop853:1e-12, with ideal_sliding dynamics when
    /// those are compared (default: the tightest adaptive run).
    #[arg(long)]
    reference: Option<String>,
    /// Stop any run after this many wall seconds (it becomes a row with reason wall_limit).
    #[arg(long = "max-wall", allow_hyphen_values = true)]
    max_wall: Option<f64>,
    /// Do not write compare.rrd.
    #[arg(long = "no-rrd")]
    no_rrd: bool,
    /// Worker threads (default: all cores).
    #[arg(long, short = 'j')]
    jobs: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct FigureArgs {
    /// Which figure: fig1.
    #[arg(value_parser = ["fig1"])]
    which: String,
    /// Override a setting of every panel: section.key=value (repeatable).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    set: Vec<String>,
    /// Output folder.
    #[arg(long, default_value = "recordings/fig1")]
    out: PathBuf,
    /// Do not record the panels' runs (.rrd, .mcap).
    #[arg(long = "no-record")]
    no_record: bool,
    /// Overwrite recordings of the same names.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct SweepArgs {
    /// Sweep file (an experiment file with a [sweep] section); the embedded Fig. 2 campaign if omitted.
    sweep: Option<PathBuf>,
    /// Override a setting: section.key=value, also sweep.n_sheep=[10,20], sweep.seeds=[1,10] (repeatable).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    set: Vec<String>,
    /// Output folder (default recordings/<name>); running again in the same folder resumes.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run only the K-th of M disjoint slices of the tasks (e.g. a Slurm array task).
    #[arg(long, value_name = "K/M")]
    shard: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long, short = 'j')]
    jobs: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct MergeArgs {
    /// Shard folders written by `shepherd sweep --shard`.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder for the merged runs, summary and plot.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args)]
struct ClaimsArgs {
    /// Seeds per configuration.
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Swarm sizes for the Fig. 2 claim (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "10,20,50,100,200")]
    sizes: Vec<usize>,
    /// Swarm sizes for the Theorem 1 and 2 runs (comma-separated).
    #[arg(long = "theorem-sizes", value_delimiter = ',', default_value = "10,50")]
    theorem_sizes: Vec<usize>,
    /// Take the Fig. 2 evidence from a finished sweep folder instead of running one.
    #[arg(long = "from-sweep")]
    from_sweep: Option<PathBuf>,
    /// Output folder (the report, and the claims' own sweep).
    #[arg(long, default_value = "recordings/claims")]
    out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long, short = 'j')]
    jobs: Option<usize>,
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
    /// Integrator: euler | rk4 | dopri5 | dop853 | bdf | rkc (integrator.method).
    #[arg(long)]
    integrator: Option<String>,
    /// Fixed step for euler/rk4 (integrator.dt).
    #[arg(long, allow_hyphen_values = true)]
    dt: Option<f64>,
    /// Relative tolerance of the adaptive methods (integrator.rtol).
    #[arg(long, allow_hyphen_values = true)]
    rtol: Option<f64>,
    /// Absolute tolerance of the adaptive methods (integrator.atol).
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
    /// Do not write the Rerun recording (<out>/<name>.rrd).
    #[arg(long = "no-rrd")]
    no_rrd: bool,
    /// Do not write the MCAP recording (<out>/<name>.mcap).
    #[arg(long = "no-mcap")]
    no_mcap: bool,
    /// Also stream live to a running Rerun viewer (default URL: the viewer's own default).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_VIEWER)]
    viewer: Option<String>,
    /// Overwrite existing recordings of the same name instead of choosing name-2, name-3, ….
    #[arg(long)]
    force: bool,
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

fn print_human(exp: &Experiment, s: &Summary, files: &RunFiles) {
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
    for p in files.iter() {
        println!("wrote:              {}", p.display());
    }
}

fn run(args: &RunArgs) -> Result<u8, (u8, String)> {
    let bad = |e: ConfigError| (EXIT_BAD_INPUT, e.to_string());
    let exp = args.exp.load().map_err(bad)?;
    let problem = exp.problem().map_err(bad)?;
    let conditions = Conditions::of(&exp.model, exp.n_sheep());
    let outputs = Outputs {
        csv: exp.write_csv && !args.no_csv,
        rrd: exp.write_rrd && !args.no_rrd,
        mcap: exp.write_mcap && !args.no_mcap,
        viewer: args.viewer.clone(),
        force: args.force,
    };
    let limits = Limits {
        interrupt: Some(interrupt_flag()),
        max_wall: None,
    };
    let (mut observers, files) =
        recorders(&exp.out_dir, &exp.name, &exp.to_commented_toml(), &outputs)
            .map_err(|e| (EXIT_BAD_INPUT, e.to_string()))?;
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
    let summary = simulate_with(&problem, &exp.integrator, &mut observers, &limits)
        .map_err(|e| (1, e.to_string()))?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&summary).expect("summary serialises")
        );
    } else {
        print_human(&exp, &summary, &files);
    }
    if summary.stop_reason == StopReason::Interrupted {
        return Err((
            EXIT_INTERRUPTED,
            format!(
                "interrupted at t = {}; the recordings are finished",
                summary.t_end
            ),
        ));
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

fn threads(jobs: Option<usize>) -> Result<(), (u8, String)> {
    if let Some(j) = jobs {
        if j == 0 {
            return Err((EXIT_BAD_INPUT, "--jobs must be at least 1".into()));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(j)
            .build_global()
            .map_err(|e| (EXIT_BAD_INPUT, format!("--jobs {j}: {e}")))?;
    }
    Ok(())
}

fn figure(args: &FigureArgs) -> Result<u8, (u8, String)> {
    let exps =
        study::figures::fig1_experiments(&args.set).map_err(|e| (EXIT_BAD_INPUT, e.to_string()))?;
    let outputs = Outputs {
        csv: false,
        rrd: !args.no_record,
        mcap: !args.no_record,
        viewer: None,
        force: args.force,
    };
    eprintln!("shepherd figure fig1: running 4 panels …");
    let (runs, images) =
        study::figures::fig1(&exps, &args.out, &outputs, interrupt_flag()).map_err(|e| (1, e))?;
    for r in &runs {
        println!(
            "{:<6} {:<9} N = {:<3} {:<15} t = {:<9.3} |x_T| = {:.4}  min pair distance {:.4}",
            r.experiment.name,
            r.summary.controller,
            r.summary.n_sheep,
            r.summary.stop_reason.as_str(),
            r.summary.t_end,
            r.summary.x_T_norm_final,
            r.summary.min_pair_distance
        );
        for f in r.files.iter() {
            println!("       wrote {}", f.display());
        }
    }
    for f in images {
        println!("wrote {}", f.display());
    }
    Ok(0)
}

fn sweep(args: &SweepArgs) -> Result<u8, (u8, String)> {
    let bad = |e: String| (EXIT_BAD_INPUT, e);
    let def = study::sweep::SweepDef::load(args.sweep.as_deref(), &args.set)
        .map_err(|e| bad(e.to_string()))?;
    let shard = match &args.shard {
        Some(s) => study::sweep::parse_shard(s).map_err(bad)?,
        None => (1, 1),
    };
    threads(args.jobs)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| def.base.out_dir.join(&def.name));
    let tasks = def.tasks().len();
    eprintln!(
        "shepherd sweep {}: N ∈ {:?}, {:?}, seeds {}–{}: {tasks} runs{}, {} threads, into {}",
        def.name,
        def.sizes,
        def.controllers,
        def.seeds[0],
        def.seeds[def.seeds.len() - 1],
        if shard.1 > 1 {
            format!(" (shard {}/{})", shard.0, shard.1)
        } else {
            String::new()
        },
        rayon::current_num_threads(),
        out.display()
    );
    let progress = !args.quiet && std::io::stderr().is_terminal();
    let report = study::sweep::run_sweep(&def, &out, shard, interrupt_flag(), progress)
        .map_err(|e| (1, e))?;
    println!(
        "{} of {} runs of this shard done ({} now, {} before)",
        report.already_done + report.ran,
        report.total,
        report.ran,
        report.already_done
    );
    for f in &report.files {
        println!("wrote {}", f.display());
    }
    if report.interrupted {
        return Err((
            EXIT_INTERRUPTED,
            "interrupted; run the same command again to resume".into(),
        ));
    }
    Ok(0)
}

fn merge(args: &MergeArgs) -> Result<u8, (u8, String)> {
    let (n, files) = study::sweep::merge(&args.dirs, &args.out).map_err(|e| (EXIT_BAD_INPUT, e))?;
    println!("merged {n} runs from {} folders", args.dirs.len());
    for f in &files {
        println!("wrote {}", f.display());
    }
    Ok(0)
}

fn claims(args: &ClaimsArgs) -> Result<u8, (u8, String)> {
    if args.seeds == 0 {
        return Err((EXIT_BAD_INPUT, "--seeds must be at least 1".into()));
    }
    let max = shepherd::config::MAX_SHEEP;
    for (flag, sizes) in [
        ("--sizes", &args.sizes),
        ("--theorem-sizes", &args.theorem_sizes),
    ] {
        if let Some(n) = sizes.iter().find(|&&n| n == 0 || n > max) {
            return Err((
                EXIT_BAD_INPUT,
                format!("{flag}: {n} is not a swarm size (1 … {max})"),
            ));
        }
    }
    if let Some(d) = &args.from_sweep {
        if !d.join("sweep.json").is_file() {
            return Err((
                EXIT_BAD_INPUT,
                format!(
                    "--from-sweep {}: not a sweep folder (no sweep.json)",
                    d.display()
                ),
            ));
        }
    }
    threads(args.jobs)?;
    let opts = study::claims::ClaimsOptions {
        seeds: args.seeds,
        sizes: args.sizes.clone(),
        theorem_sizes: args.theorem_sizes.clone(),
        sweep_dir: args.from_sweep.clone(),
        out: args.out.clone(),
        vdot_samples: 20_000,
    };
    std::fs::create_dir_all(&args.out).map_err(|e| {
        (
            EXIT_BAD_INPUT,
            format!("cannot create output folder {}: {e}", args.out.display()),
        )
    })?;
    let claims = study::claims::claims(&opts, interrupt_flag()).map_err(|e| (1, e))?;
    let md = study::claims::to_markdown(&claims);
    print!("{md}");
    let path = args.out.join("claims.md");
    study::claims::write_report(&path, &claims).map_err(|e| (1, e))?;
    println!("wrote {}", path.display());
    Ok(0)
}

fn compare(args: &CompareArgs) -> Result<u8, (u8, String)> {
    use shepherd::ShepherdDynamics;
    use study::compare::{spec_for, CompareOptions, GridPoint};
    let bad = |e: String| (EXIT_BAD_INPUT, e);
    let exp = args.exp.load().map_err(|e| bad(e.to_string()))?;
    let positive = |name: &str, v: &[f64]| -> Result<(), (u8, String)> {
        match v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            Some(x) => Err(bad(format!("--{name}: {x} is not a positive number"))),
            None => Ok(()),
        }
    };
    positive("dts", &args.dts)?;
    positive("tol", &args.tol)?;
    positive("atol-factor", &[args.atol_factor])?;
    if let Some(w) = args.max_wall {
        positive("max-wall", &[w])?;
    }
    let tol = match exp.dynamics {
        ShepherdDynamics::IdealSliding { tol } => tol,
        ShepherdDynamics::Raw => shepherd::config::DEFAULT_SLIDING_TOL,
    };
    let dynamics: Vec<ShepherdDynamics> = if args.dynamics.is_empty() {
        vec![exp.dynamics]
    } else {
        args.dynamics
            .iter()
            .map(|d| match d.as_str() {
                "raw" => Ok(ShepherdDynamics::Raw),
                "ideal_sliding" if exp.law == shepherd::config::Law::Lyapunov => {
                    Ok(ShepherdDynamics::IdealSliding { tol })
                }
                "ideal_sliding" => Err(bad(
                    "--dynamics ideal_sliding needs the lyapunov controller".into(),
                )),
                other => Err(bad(format!(
                    "--dynamics: \"{other}\" is not a dynamics (raw, ideal_sliding)"
                ))),
            })
            .collect::<Result<_, _>>()?
    };
    let mut grid = Vec::new();
    for d in &dynamics {
        for m in &args.integrators {
            let settings = if m == "euler" || m == "rk4" {
                &args.dts
            } else {
                &args.tol
            };
            for &v in settings {
                grid.push(GridPoint {
                    spec: spec_for(m, v, args.atol_factor).map_err(bad)?,
                    dynamics: *d,
                    setting: v,
                });
            }
        }
    }
    let reference = match &args.reference {
        Some(r) => Some((
            study::compare::parse_reference(r, args.atol_factor).map_err(bad)?,
            // The exact (Filippov) solution where it is compared: raw runs converge to it.
            *dynamics
                .iter()
                .find(|d| d.name() == "ideal_sliding")
                .unwrap_or(&dynamics[0]),
        )),
        None => None,
    };
    threads(args.jobs)?;
    // --out names the comparison's own folder here.
    let out = args
        .exp
        .out
        .clone()
        .unwrap_or_else(|| exp.out_dir.join(format!("compare-{}", exp.name)));
    let opts = CompareOptions {
        grid,
        reference,
        max_wall: args.max_wall,
        out,
        rrd: !args.no_rrd,
        progress: !args.quiet && std::io::stderr().is_terminal(),
    };
    eprintln!(
        "shepherd compare {}: N = {}, {} runs, {} threads",
        exp.name,
        exp.n_sheep(),
        opts.grid.len() + usize::from(opts.reference.is_some()),
        rayon::current_num_threads()
    );
    let c = study::compare::compare(&exp, &opts, interrupt_flag()).map_err(|e| (1, e))?;
    print!("{}", study::compare::table(&c));
    for f in &c.files {
        println!("wrote {}", f.display());
    }
    Ok(0)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run(a) => run(a),
        Command::Check(a) => check(a),
        Command::Config(a) => config(a),
        Command::Figure(a) => figure(a),
        Command::Sweep(a) => sweep(a),
        Command::Merge(a) => merge(a),
        Command::Claims(a) => claims(a),
        Command::Compare(a) => compare(a),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err((code, msg)) => {
            eprintln!("shepherd: error: {msg}");
            ExitCode::from(code)
        }
    }
}
