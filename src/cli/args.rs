//! The command line's flags (clap), and how each becomes an experiment override or a
//! study's settings. The help texts are the flags' documentation.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::config::{ConfigError, DynamicsChoice, Law, Override};
use crate::integrate::{Method, MethodChoice};
use crate::observe::ProgressMode;
use crate::study::compare::{self, Norm};

/// A value parser from the choice enums' own `FromStr` (its refusal lists the choices).
fn named<T: std::str::FromStr<Err = ConfigError>>(s: &str) -> Result<T, ConfigError> {
    s.parse()
}

/// The methods' names from their one list, joined by `sep`.
fn method_names(sep: &str) -> String {
    let names: Vec<&str> = Method::ALL.iter().map(|m| m.as_str()).collect();
    names.join(sep)
}

/// The registered laws (the built-in ones: the command line registers no other).
fn law_names() -> String {
    crate::control::laws()
        .iter()
        .map(|l| l.name())
        .collect::<Vec<_>>()
        .join(" | ")
}

/// Every method, comma-separated (built once: clap keeps a default as a `&'static str`).
fn all_methods() -> &'static str {
    static ALL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    ALL.get_or_init(|| method_names(","))
}

/// A list of compare's default grid (`CompareGrid::default()`, the library's, which Python's
/// `compare` uses too), as the flag takes it.
fn grid_default(pick: fn(&compare::CompareGrid) -> &[f64]) -> String {
    let grid = compare::CompareGrid::default();
    pick(&grid)
        .iter()
        .map(|v| format!("{v:e}"))
        .collect::<Vec<_>>()
        .join(",")
}

fn default_dts() -> &'static str {
    static DTS: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    DTS.get_or_init(|| grid_default(|g| &g.dts))
}

fn default_tols() -> &'static str {
    static TOLS: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TOLS.get_or_init(|| grid_default(|g| &g.tols))
}

/// `--integrators`: a method or `auto`, refused as an unknown integrator.
fn integrator(s: &str) -> Result<MethodChoice, ConfigError> {
    s.parse().map_err(|_| {
        ConfigError::new(format!(
            "unknown integrator \"{s}\" ({})",
            MethodChoice::choices()
        ))
    })
}

#[derive(Parser)]
#[command(
    name = "shepherd",
    // The version and the git revision built (`shepherd provenance` says the rest).
    version = concat!(env!("CARGO_PKG_VERSION"), " (", env!("SHEPHERD_GIT_REVISION"), ")"),
    about = "Simulate collision-free shepherding of a target sheep in a swarm (Deng, Li, Ogura, Wakamiya)",
    long_about = "Simulate one shepherd guiding a target sheep to the origin through a swarm, with the \
                  paper's model (Section II), its Lyapunov controller (eq. uy) or the farthest-agent \
                  baseline, and a choice of ODE integrators.\n\n\
                  Exit codes: 0 ok; 1 a checked condition fails (check) or a study could not compute \
                  its result; 2 bad input, usage or output location (nothing written); 3 the run failed \
                  numerically; 4 an output could not be written (e.g. disk full); 130 interrupted \
                  (Ctrl-C; files are finished)."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// How a command that runs for long reports progress on stderr: a redrawn bar or line on a
/// terminal, a plain line every `--progress-every` seconds elsewhere, nothing with `-q`.
#[derive(Args, Debug, Clone)]
pub struct ProgressArgs {
    /// No progress report on stderr (neither the redrawn bar or line of a terminal nor the
    /// lines of a log).
    #[arg(long, short)]
    pub quiet: bool,
    /// When stderr is not a terminal (a Slurm job's output, nohup, a pipe), print a plain
    /// progress line this often instead of the redrawn one.
    #[arg(
        long = "progress-every",
        value_name = "SECONDS",
        default_value_t = crate::observe::PROGRESS_EVERY.as_secs_f64(),
        value_parser = seconds
    )]
    pub every: f64,
}

impl ProgressArgs {
    /// The report: none if quiet, else by what stderr is ([`ProgressMode::stderr`]).
    pub fn mode(&self) -> Option<ProgressMode> {
        ProgressMode::stderr(!self.quiet, std::time::Duration::from_secs_f64(self.every))
    }
}

/// A progress interval in seconds, checked by [`crate::observe::progress_interval`].
fn seconds(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .parse()
        .map_err(|_| "not a number of seconds".to_string())?;
    crate::observe::progress_interval(x).map(|_| x)
}

#[derive(Subcommand)]
pub enum Command {
    /// Run an experiment (the embedded Fig. 1a default if none is given) and print a summary.
    #[command(allow_negative_numbers = true)]
    Run(RunArgs),
    /// Print the Theorem 1 and controllability verdicts; exit 1 if Theorem 1's condition fails.
    #[command(allow_negative_numbers = true)]
    Check(ExperimentArgs),
    /// Print the fully resolved experiment (or sweep) as commented TOML: the full reference of
    /// every key and value (`shepherd new NAME` writes a short starter instead).
    #[command(allow_negative_numbers = true)]
    Config(ConfigArgs),
    /// Regenerate a figure of the paper (fig1: trajectories of the four panels, recorded).
    Figure(FigureArgs),
    /// Run a parameter sweep (the embedded Fig. 2 campaign if no file is given); resumable.
    Sweep(SweepArgs),
    /// Combine the folders of a sharded sweep into one summary and plot.
    Merge(MergeArgs),
    /// Finish recordings a killed run left as .<name>.partial (rrd, mcap, csv): write what
    /// reached the disk as complete files under their final names.
    Recover(RecoverArgs),
    /// Check the paper's claims with fresh simulations and print a verdict for each.
    #[command(allow_negative_numbers = true)]
    Claims(ClaimsArgs),
    /// Compare integrators on one experiment: error against a reference, cost, work-precision diagram.
    #[command(allow_negative_numbers = true)]
    Compare(CompareArgs),
    /// Find, per placement, the value of one parameter at which an outcome starts to hold
    /// (a coarse scan, then bisection of every flip); resumable.
    #[command(allow_negative_numbers = true)]
    Threshold(ThresholdArgs),
    /// Print what a study folder (sweep, threshold, compare, claims) or a run's CSV or MCAP
    /// holds, and whether it is complete, from the folder alone.
    Summary(SummaryArgs),
    /// Print what made an output: the build (version, git revision, compiler, target), the
    /// kernel, the command and the experiment's hash, of a run's summary JSON or .mcap, or of
    /// a study folder (and whether a sweep's records came from more than one build).
    Provenance(ProvenanceArgs),
    /// Write a short starter experiment NAME.toml: the keys one usually changes, every other
    /// key commented out at its default (`shepherd config` prints the full reference).
    New(NewArgs),
    /// Print a shell's completion script for shepherd (bash, zsh, fish, elvish, powershell):
    /// `shepherd completions bash > ~/.local/share/bash-completion/completions/shepherd`.
    Completions(CompletionsArgs),
    /// Print shepherd's man page (roff): `shepherd man > ~/.local/share/man/man1/shepherd.1`.
    Man,
}

#[derive(Args)]
pub struct SummaryArgs {
    /// A study folder, or a run's CSV or .mcap.
    pub path: std::path::PathBuf,
}

#[derive(Args)]
pub struct ProvenanceArgs {
    /// A run's summary JSON (`run --json > run.json`) or .mcap, or a study folder.
    pub path: std::path::PathBuf,
}

#[derive(Args)]
pub struct NewArgs {
    /// The experiment's name: the file NAME.toml and its outputs NAME.* (`mine`,
    /// `mine.toml` and `folder/mine` all name the file they say).
    pub name: String,
    /// The folder to write NAME.toml into.
    #[arg(long, default_value = ".")]
    pub dir: std::path::PathBuf,
    /// Overwrite NAME.toml if it exists.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

#[derive(Args)]
pub struct ThresholdArgs {
    #[command(flatten)]
    pub exp: ExperimentArgs,
    /// The experiment key varied, e.g. model.gamma1.
    #[arg(long)]
    pub key: String,
    /// The range searched: LO,HI.
    #[arg(long, value_name = "LO,HI", allow_hyphen_values = true)]
    pub range: String,
    /// Scan log-spaced points and bisect geometrically (LO > 0).
    #[arg(long)]
    pub log: bool,
    /// The outcome: collision, reached, not_reached, or a bound on a summary value such as
    /// 'min_pair_distance<0.05' (also t_end, x_T_norm_final, V_final; < or >).
    #[arg(long)]
    pub until: String,
    /// Placements: A..B (inclusive) or a comma-separated list.
    #[arg(long, default_value = "1..10")]
    pub seeds: String,
    /// Relative tolerance of each threshold (a key that takes whole numbers, such as
    /// scenario.n_shepherds, is searched over integers to a bracket of neighbours).
    #[arg(long = "tol", default_value_t = 1e-2)]
    pub rel_tol: f64,
    /// Swarm sizes (comma-separated; default: the experiment's).
    #[arg(long, value_delimiter = ',')]
    pub sizes: Option<Vec<usize>>,
    /// Points of the coarse scan, ends included.
    #[arg(long, default_value_t = 5)]
    pub scan: usize,
    /// The smallest team: for a key of whole numbers, also report per size the smallest value
    /// at which the outcome holds on at least this share of the placements (0 < P < 1), with
    /// its 95 % confidence sequence there and one below (smallest.csv). Every value of the
    /// range is run.
    #[arg(long, value_name = "P")]
    pub rate: Option<f64>,
    /// Record the runs at both ends of each found bracket (.rrd, .mcap) in <out>/brackets/.
    #[arg(long = "record-brackets")]
    pub record_brackets: bool,
    /// Start over: remove the records a study left in the output folder (threshold.json,
    /// thresholds.jsonl, brackets/) instead of resuming them.
    #[arg(long)]
    pub fresh: bool,
    /// Worker threads (default: all cores).
    #[arg(long, short = 'j')]
    pub jobs: Option<usize>,
    #[command(flatten)]
    pub progress: ProgressArgs,
}

#[derive(Args)]
pub struct ExperimentArgs {
    /// Experiment file (TOML); the embedded default (Fig. 1a) if omitted.
    pub experiment: Option<PathBuf>,
    /// Override any setting: section.key=value, e.g. --set model.gamma1=2 (repeatable; wins
    /// over the named flags).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub set: Vec<String>,
    #[arg(long, value_name = "N", allow_hyphen_values = true, help = flag_help("--sheep"))]
    pub sheep: Option<i64>,
    #[arg(long, allow_hyphen_values = true, help = flag_help("--seed"))]
    pub seed: Option<i64>,
    #[arg(long, value_parser = named::<Law>, value_name = "LAW", help = flag_help("--controller"))]
    pub controller: Option<Law>,
    #[arg(long, value_parser = named::<MethodChoice>, value_name = "METHOD", help = flag_help("--integrator"))]
    pub integrator: Option<MethodChoice>,
    #[arg(long, allow_hyphen_values = true, help = flag_help("--dt"))]
    pub dt: Option<f64>,
    #[arg(long, allow_hyphen_values = true, help = flag_help("--rtol"))]
    pub rtol: Option<f64>,
    #[arg(long, allow_hyphen_values = true, help = flag_help("--atol"))]
    pub atol: Option<f64>,
    #[arg(long = "t-max", allow_hyphen_values = true, help = flag_help("--t-max"))]
    pub t_max: Option<f64>,
    #[arg(long, help = flag_help("--out"))]
    pub out: Option<PathBuf>,
}

/// A named flag of an experiment: the key it sets, and what it is (its help is this, with the
/// key, and the laws' or methods' names where it takes one).
pub struct FlagKey {
    /// The flag, `--sheep`.
    pub flag: &'static str,
    /// The experiment key it sets.
    pub key: &'static str,
    /// What it is.
    pub what: &'static str,
}

/// Every named flag of an experiment, once: the overrides they make, their help, and the
/// messages that name a flag's key are all read from here.
pub const FLAG_KEYS: &[FlagKey] = &[
    FlagKey {
        flag: "--sheep",
        key: "scenario.n_sheep",
        what: "Number of sheep",
    },
    FlagKey {
        flag: "--seed",
        key: "scenario.seed",
        what: "Placement seed",
    },
    FlagKey {
        flag: "--controller",
        key: "controller.law",
        what: "Controller",
    },
    FlagKey {
        flag: "--integrator",
        key: "integrator.method",
        what: "Integrator",
    },
    FlagKey {
        flag: "--dt",
        key: "integrator.dt",
        what: "Fixed step for euler/rk4",
    },
    FlagKey {
        flag: "--rtol",
        key: "integrator.rtol",
        what: "Relative tolerance of the adaptive methods",
    },
    FlagKey {
        flag: "--atol",
        key: "integrator.atol",
        what: "Absolute tolerance of the adaptive methods",
    },
    FlagKey {
        flag: "--t-max",
        key: "run.t_max",
        what: "End time",
    },
    FlagKey {
        flag: "--out",
        key: "output.dir",
        what: "Output folder",
    },
];

/// The key a named flag sets ([`FLAG_KEYS`]).
fn key_of(flag: &str) -> &'static str {
    FLAG_KEYS
        .iter()
        .find(|f| f.flag == flag)
        .map_or("", |f| f.key)
}

/// A named flag's help: what it is, its choices where it has some, and its key.
fn flag_help(flag: &str) -> String {
    let f = FLAG_KEYS
        .iter()
        .find(|f| f.flag == flag)
        .expect("every named flag is in FLAG_KEYS");
    let (choices, note) = match flag {
        "--controller" => (format!(": {}", law_names()), ""),
        "--integrator" => (
            format!(": {}", MethodChoice::NAMES),
            "; auto chooses from the problem",
        ),
        _ => (String::new(), ""),
    };
    format!("{}{choices} ({}{note})", f.what, f.key)
}

impl ExperimentArgs {
    /// The named flags as overrides, then `--set` (which wins).
    pub fn overrides(&self, out_is_output_dir: bool) -> Result<Vec<Override>, ConfigError> {
        let mut o = Vec::new();
        let mut set = |flag: &str, v: Option<toml::Value>| {
            if let Some(v) = v {
                o.push(Override::new(key_of(flag), v));
            }
        };
        set("--sheep", self.sheep.map(toml::Value::from));
        set("--seed", self.seed.map(toml::Value::from));
        set(
            "--controller",
            self.controller.as_ref().map(|l| l.as_str().into()),
        );
        set("--integrator", self.integrator.map(|m| m.as_str().into()));
        set("--dt", self.dt.map(toml::Value::from));
        set("--rtol", self.rtol.map(toml::Value::from));
        set("--atol", self.atol.map(toml::Value::from));
        set("--t-max", self.t_max.map(toml::Value::from));
        if out_is_output_dir {
            set(
                "--out",
                self.out.as_ref().map(|d| d.display().to_string().into()),
            );
        }
        for s in &self.set {
            o.push(Override::parse(s)?);
        }
        Ok(o)
    }
}

#[derive(Args)]
pub struct ConfigArgs {
    #[command(flatten)]
    pub exp: ExperimentArgs,
    /// Print the reference of every experiment key (Markdown: default, meaning, when it
    /// applies; docs/guide/keys.md) instead of an experiment.
    #[arg(long)]
    pub reference: bool,
}

#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub exp: ExperimentArgs,
    /// Print one JSON object (the summary) instead of the human summary.
    #[arg(long)]
    pub json: bool,
    /// Do not write the CSV time series.
    #[arg(long = "no-csv")]
    pub no_csv: bool,
    /// Do not write the Rerun recording (<out>/<name>.rrd).
    #[arg(long = "no-rrd")]
    pub no_rrd: bool,
    /// Do not write the MCAP recording (<out>/<name>.mcap).
    #[arg(long = "no-mcap")]
    pub no_mcap: bool,
    /// Also stream live to a running Rerun viewer (default URL: the viewer's own default).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_VIEWER)]
    pub viewer: Option<String>,
    /// Overwrite existing recordings of the same name instead of choosing name-2, name-3, ….
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub progress: ProgressArgs,
    /// Threads for the run's right-hand side (run.threads; default: every core). Used from
    /// 512 sheep on, at most 8 (16 from 8 192 sheep); the results are the same on any number.
    #[arg(
        long = "threads",
        short = 'j',
        value_name = "K",
        allow_hyphen_values = true
    )]
    pub threads: Option<i64>,
}

/// Where `rerun` listens by default.
pub const DEFAULT_VIEWER: &str = "rerun+http://127.0.0.1:9876/proxy";

#[derive(Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub exp: ExperimentArgs,
    /// Methods to compare (comma-separated; default: all); `auto` is the one
    /// integrator.method = "auto" picks for the experiment.
    #[arg(
        long,
        value_delimiter = ',',
        value_parser = integrator,
        default_value = all_methods()
    )]
    pub integrators: Vec<MethodChoice>,
    /// Step sizes of the fixed-step methods (comma-separated).
    #[arg(
        long = "dts",
        value_delimiter = ',',
        default_value = default_dts(),
        allow_hyphen_values = true
    )]
    pub dts: Vec<f64>,
    /// Tolerances of the adaptive methods: rtol = tol, atol = tol·atol-factor (comma-separated).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = default_tols(),
        allow_hyphen_values = true
    )]
    pub tol: Vec<f64>,
    /// atol = tol × this factor.
    #[arg(
        long = "atol-factor",
        default_value_t = compare::CompareGrid::default().atol_factor,
        allow_hyphen_values = true
    )]
    pub atol_factor: f64,
    /// Shepherd dynamics (comma-separated): raw, ideal_sliding; default: the experiment's.
    #[arg(long, value_delimiter = ',', value_parser = named::<DynamicsChoice>)]
    pub dynamics: Vec<DynamicsChoice>,
    /// Reference run as method:setting, e.g. dop853:1e-12, with ideal_sliding dynamics when
    /// those are compared (default: dop853 at 1/1000 of the tightest --tol, outside the grid).
    #[arg(long)]
    pub reference: Option<String>,
    /// Placements to compare on: A..B (inclusive) or a list, e.g. 1..10 or 3,7,11; each cell
    /// is reduced to its median and spread (default: the experiment's own placement).
    #[arg(long, value_name = "SEEDS")]
    pub seeds: Option<String>,
    /// Timed repeats after each cell's warm-up run (default: until 0.2 s or 5 repeats).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub repeats: Option<i64>,
    /// Error norm drawn, fitted and recommended on: end (state at the last common output
    /// time), max (over the output grid), rms (over the grid and the components).
    #[arg(long, value_parser = named::<Norm>, default_value = compare::DEFAULT_NORM.as_str(), value_name = "NORM")]
    pub norm: Norm,
    /// Stop any run after this many wall seconds (it becomes a row with reason wall_limit).
    #[arg(long = "max-wall", allow_hyphen_values = true)]
    pub max_wall: Option<f64>,
    /// Do not write compare.rrd.
    #[arg(long = "no-rrd")]
    pub no_rrd: bool,
    /// Worker threads (default: all cores).
    #[arg(long, short = 'j')]
    pub jobs: Option<usize>,
    #[command(flatten)]
    pub progress: ProgressArgs,
}

#[derive(Args)]
pub struct FigureArgs {
    /// Which figure: fig1.
    #[arg(value_parser = ["fig1"])]
    pub which: String,
    /// Override a setting of every panel: section.key=value (repeatable).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub set: Vec<String>,
    /// Output folder.
    #[arg(long, default_value = "recordings/fig1")]
    pub out: PathBuf,
    /// Do not record the panels' runs (.rrd, .mcap).
    #[arg(long = "no-record")]
    pub no_record: bool,
    /// Overwrite recordings of the same names.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub struct SweepArgs {
    /// Sweep file (an experiment file with a [sweep] section); the embedded Fig. 2 campaign if omitted.
    pub sweep: Option<PathBuf>,
    /// Override a setting: section.key=value, also sweep.n_sheep=[10,20], sweep.seeds=[1,10],
    /// sweep.methods.farthest=rkc, or a parameter study: 'sweep.vary={"model.K1"=[1.5,2,3]}'
    /// (repeatable).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub set: Vec<String>,
    /// Output folder (default recordings/<name>); running again in the same folder resumes.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only the K-th of M disjoint slices of the tasks (e.g. a Slurm array task).
    #[arg(long, value_name = "K/M")]
    pub shard: Option<String>,
    /// Also record the first K unsuccessful runs of each group (cell, N, controller) as
    /// .rrd/.mcap in <out>/failures/, with the command that reproduces each in outcomes.csv.
    #[arg(long = "record-failures", value_name = "K", default_value_t = 0)]
    pub record_failures: usize,
    /// Start over: remove the records a sweep left in the output folder (sweep.json,
    /// runs.jsonl, status.json, failures/) instead of resuming them.
    #[arg(long)]
    pub fresh: bool,
    /// Print a Slurm job-array script for M shards (and the merge job that waits for them)
    /// instead of running.
    #[arg(long = "slurm-script", value_name = "M")]
    pub slurm_script: Option<usize>,
    /// Worker threads (default: all cores).
    #[arg(long, short = 'j')]
    pub jobs: Option<usize>,
    #[command(flatten)]
    pub progress: ProgressArgs,
}

#[derive(Args)]
pub struct MergeArgs {
    /// Shard folders written by `shepherd sweep --shard`.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output folder for the merged runs, summary and plot.
    #[arg(long)]
    pub out: PathBuf,
    /// Merge even if runs of the sweep are missing (the merged status.json says so).
    #[arg(long)]
    pub partial: bool,
    /// Record the first K unsuccessful runs of each group in <out>/failures/ (as `sweep
    /// --record-failures`).
    #[arg(long = "record-failures", value_name = "K", default_value_t = 0)]
    pub record_failures: usize,
    /// Worker threads for recording failures (default: all cores).
    #[arg(long, short = 'j')]
    pub jobs: Option<usize>,
}

#[derive(Args)]
pub struct RecoverArgs {
    /// Partial files, e.g. recordings/.fig1a.rrd.partial.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

#[derive(Args)]
pub struct ClaimsArgs {
    /// Seeds per configuration.
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Swarm sizes for the Fig. 2 claim (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "10,20,50,100,200")]
    pub sizes: Vec<usize>,
    /// Swarm sizes for the Theorem 1 and 2 runs (comma-separated).
    #[arg(long = "theorem-sizes", value_delimiter = ',', default_value = "10,50")]
    pub theorem_sizes: Vec<usize>,
    /// Take the Fig. 2 evidence from a finished sweep folder instead of running one.
    #[arg(long = "from-sweep")]
    pub from_sweep: Option<PathBuf>,
    /// Report the measured margin of Theorem 1 from finished `shepherd threshold --key
    /// model.gamma1` folders (repeatable).
    #[arg(long = "from-threshold")]
    pub from_threshold: Vec<PathBuf>,
    /// Output folder (the report, and the claims' own sweep).
    #[arg(long, default_value = "recordings/claims")]
    pub out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long, short = 'j')]
    pub jobs: Option<usize>,
    #[command(flatten)]
    pub progress: ProgressArgs,
}

/// A parser error on one line: the message, then the hint, without the usage block.
pub fn one_line(e: &clap::Error) -> String {
    // A study's seeds are a key of its file, not a flag: say how it takes them, not clap's
    // "use '-- --seeds'" tip.
    if e.kind() == clap::error::ErrorKind::UnknownArgument {
        if let Some(clap::error::ContextValue::String(arg)) =
            e.get(clap::error::ContextKind::InvalidArg)
        {
            if arg.starts_with("--seeds") && std::env::args().nth(1).as_deref() == Some("sweep") {
                return "a sweep takes its seeds from its file: --set 'sweep.seeds=[1, 100]' \
                        (the first and last seed, inclusive); see --help"
                    .into();
            }
        }
    }
    let rendered = e.render().to_string();
    let mut parts: Vec<String> = rendered
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more information")
        })
        .map(|l| l.strip_prefix("error: ").unwrap_or(l).to_string())
        .collect();
    if let Some(first) = parts.first_mut() {
        for FlagKey { flag, key, .. } in FLAG_KEYS {
            let at = format!("'{flag} ");
            if first.contains(&at) || first.contains(&format!("'{flag}'")) {
                *first = format!("{first} [{flag} sets {key}]");
                break;
            }
        }
    }
    parts.push("see --help".into());
    // A line that ends in a colon introduces the next ("not provided: --until <UNTIL>").
    parts.join("; ").replace(":; ", ": ")
}
