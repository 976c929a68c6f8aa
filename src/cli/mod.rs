//! The `shepherd` command line: flags → validated settings → one library call → exit code.
//! [`main`] is the whole of it: the `shepherd` binary calls it, and so does the Python
//! module's `shepherd` command (`python -m shepherd`), so both are the same program.

#[macro_use]
mod report;
mod args;

use std::ffi::OsString;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use clap::Parser;

use crate::config::{ConfigError, Experiment, Override};
use crate::error::{Error, EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED};
use crate::model::conditions::Conditions;
use crate::record::Outputs;
use crate::run::{run_experiment, RunRequest, RunResult, StopReason};
use crate::study::{self, compare, sweep, threshold, Ensemble};
use args::{Cli, Command};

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

fn ensemble(jobs: Option<usize>) -> Result<Ensemble, Error> {
    crate::study::check_jobs(jobs, "--jobs")?;
    Ok(Ensemble::new(jobs, interrupt_flag()))
}

/// Loads the experiment and prints its warnings.
fn load(a: &args::ExperimentArgs, out_is_output_dir: bool) -> Result<Experiment, Error> {
    let exp = Experiment::load_with(a.experiment.as_deref(), &a.overrides(out_is_output_dir)?)?;
    for w in &exp.warnings {
        eprintln!("warning: {w}");
    }
    Ok(exp)
}

/// [`load`] for a command that runs the experiment itself: a sweep file's `[sweep]` does not
/// apply, and it says so.
fn load_one(a: &args::ExperimentArgs, out_is_output_dir: bool) -> Result<Experiment, Error> {
    let exp = load(a, out_is_output_dir)?;
    if let Some(w) = exp.ignored_sweep() {
        eprintln!("warning: {w}");
    }
    Ok(exp)
}

fn run(a: &args::RunArgs) -> Result<u8, Error> {
    let mut exp = load_one(&a.exp, true)?;
    if let Some(t) = a.threads {
        if t < 1 {
            return Err(ConfigError::new(format!("--threads {t}: need at least 1")).into());
        }
        exp.threads = t as usize;
    }
    let conditions = Conditions::of_team(&exp.model, exp.n_sheep(), exp.n_shepherds());
    let outputs = Outputs {
        csv: exp.write_csv && !a.no_csv,
        rrd: exp.write_rrd && !a.no_rrd,
        mcap: exp.write_mcap && !a.no_mcap,
        viewer: a.viewer.clone(),
        force: a.force,
        csv_sheep: exp.csv_sheep,
    };
    // Bad input is refused before the header is printed.
    outputs.check(&exp.out_dir)?;
    if !a.json {
        report::run_header(&exp, &conditions);
    }
    if !conditions.theorem1 {
        let m = if exp.n_shepherds() > 1 { "M·" } else { "" };
        eprintln!(
            "warning: Theorem 1's condition {m}f_y^max < M_b fails ({} ≥ {}): collisions are not ruled out",
            conditions.team_force(), conditions.big_m_b
        );
    }
    let request = RunRequest {
        outputs,
        limits: crate::Limits {
            interrupt: Some(interrupt_flag()),
            ..crate::Limits::default()
        },
        progress: a.progress.mode(),
        ..RunRequest::default()
    };
    let result = run_experiment(&exp, request)?;
    if a.json {
        out!(
            "{}",
            serde_json::to_string(&result.reported()).expect("a summary serialises")
        );
    }
    let RunResult { summary, files, .. } = result;
    if !a.json {
        report::human(&exp, &summary, &files);
    }
    if summary.stop_reason == StopReason::Interrupted {
        return Err(Error::Interrupted(format!(
            "interrupted at t = {}; the recordings are finished",
            summary.t_end
        )));
    }
    match summary.failure_error() {
        Some(e) => Err(e),
        None => Ok(0),
    }
}

fn check(a: &args::ExperimentArgs) -> Result<u8, Error> {
    let exp = load_one(a, true)?;
    let c = Conditions::of_team(&exp.model, exp.n_sheep(), exp.n_shepherds());
    out!("{}: N = {}", exp.name, exp.n_sheep());
    out!("{}", c.report(exp.uses_k1()).trim_end());
    Ok(if c.theorem1 { 0 } else { EXIT_FAILED })
}

fn config(a: &args::ConfigArgs) -> Result<u8, Error> {
    if a.reference {
        out!("{}", crate::config::keys::reference().trim_end());
        return Ok(0);
    }
    // The full reference, and it says so: a user who wants a short file is pointed to `new`.
    out!(
        "# The full reference: every key with its value. `shepherd new NAME` writes a short \
         starter instead.\n{}",
        load(&a.exp, true)?.to_commented_toml().trim_end()
    );
    Ok(0)
}

fn new_experiment(a: &args::NewArgs) -> Result<u8, Error> {
    // `new mine.toml` and `new experiments/mine` mean the file they name: NAME is what is
    // left of it without its folder and `.toml` (a folder given both ways is the path's).
    let given = std::path::Path::new(&a.name);
    let name = given
        .file_name()
        .and_then(|n| n.to_str())
        .map(|n| n.strip_suffix(".toml").unwrap_or(n))
        .unwrap_or(&a.name);
    let dir = match given.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(p) => a.dir.join(p),
        None => a.dir.clone(),
    };
    let text = crate::config::keys::starter(name)?;
    crate::record::check_dir(&dir)?;
    let path = dir.join(format!("{name}.toml"));
    if path.exists() && !a.force {
        return Err(ConfigError::new(format!(
            "{} exists; give another name, or --force to overwrite it",
            path.display()
        ))
        .into());
    }
    crate::record::write_atomic(&path, text.as_bytes())?;
    out!(
        "wrote {}: run it with `shepherd run {}`",
        path.display(),
        path.display()
    );
    Ok(0)
}

fn parse_sets(sets: &[String]) -> Result<Vec<Override>, Error> {
    Ok(sets
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<_, _>>()?)
}

fn figure(a: &args::FigureArgs) -> Result<u8, Error> {
    let exps = study::figures::fig1_experiments(&parse_sets(&a.set)?)?;
    let outputs = Outputs {
        csv: false,
        rrd: !a.no_record,
        mcap: !a.no_record,
        viewer: None,
        force: a.force,
        csv_sheep: false,
    };
    crate::record::check_dir(&a.out)?;
    eprintln!("shepherd figure fig1: running 4 panels …");
    let (runs, images) = study::figures::fig1(&exps, &a.out, &outputs, &ensemble(None)?)?;
    report::panels(&runs);
    for f in images {
        out!("wrote {}", f.display());
    }
    Ok(0)
}

fn sweep(a: &args::SweepArgs) -> Result<u8, Error> {
    let def = sweep::SweepDef::load(a.sweep.as_deref(), &a.set)?;
    let shard = match &a.shard {
        Some(s) => sweep::parse_shard(s)?,
        None => (1, 1),
    };
    let ensemble = ensemble(a.jobs)?.with_progress(def.name.clone(), a.progress.mode());
    let out = a.out.clone().unwrap_or_else(|| def.default_out());
    if let Some(m) = a.slurm_script {
        return slurm_script(a, &def, &out, m);
    }
    let opened = sweep::open_as(&def, &out, shard, a.fresh)?;
    for w in opened.warnings() {
        eprintln!("warning: {w}");
    }
    eprintln!("{}", def.banner(shard, opened.todo(), ensemble.jobs, &out));
    let r = opened.run(&ensemble, a.record_failures)?;
    let what = if shard.1 > 1 {
        format!("runs of shard {}/{}", shard.0, shard.1)
    } else {
        "runs".to_string()
    };
    let code = resumable_done(
        &what,
        (r.already_done, r.ran, r.total),
        &r.files,
        r.interrupted,
    )?;
    // The result on screen, as `run` prints its summary: each cell's success with its
    // interval (the varied keys first), and an adaptive sweep's stops and verdicts.
    out!("\n{}", sweep::screen_table(&r.outcomes));
    Ok(code)
}

/// What a resumable study says when it stops: how much is done, the files it wrote, and an
/// interrupt as an error that says how to resume.
fn resumable_done(
    what: &str,
    (before, now, total): (usize, usize, usize),
    files: &[std::path::PathBuf],
    interrupted: bool,
) -> Result<u8, Error> {
    out!(
        "{} of {total} {what} done ({now} now, {before} before)",
        before + now
    );
    for f in files {
        out!("wrote {}", f.display());
    }
    if before + now < total && !files.is_empty() {
        out!(
            "partial: the tables and figures cover {} of the {total} {what} (their titles and a \
             `complete` column say so)",
            before + now
        );
    }
    if interrupted {
        return Err(Error::Interrupted(
            "interrupted; run the same command again to resume".into(),
        ));
    }
    Ok(0)
}

/// Prints the job-array script of `sweep --slurm-script M`; nothing is run or written.
fn slurm_script(
    a: &args::SweepArgs,
    def: &sweep::SweepDef,
    out: &std::path::Path,
    shards: usize,
) -> Result<u8, Error> {
    if a.shard.is_some() {
        return Err(ConfigError::new("--slurm-script makes its own shards; drop --shard").into());
    }
    if a.fresh {
        return Err(ConfigError::new(format!(
            "--slurm-script's shards resume when resubmitted; drop --fresh (to start over, remove {} first)",
            out.display()
        ))
        .into());
    }
    let script = sweep::slurm::script_for(
        def,
        a.sweep.as_deref(),
        &a.set,
        out,
        sweep::slurm::ScriptOptions {
            shards,
            cpus: a.jobs.unwrap_or(4),
            record_failures: a.record_failures,
            progress_every: (!a.progress.quiet).then_some(a.progress.every),
        },
    )?;
    print!("{script}");
    Ok(0)
}

fn merge(a: &args::MergeArgs) -> Result<u8, Error> {
    let ensemble = ensemble(a.jobs)?;
    let (n, files) = sweep::merge(
        &a.dirs,
        &a.out,
        a.partial,
        Some((a.record_failures, &ensemble)),
    )?;
    out!("merged {n} runs from {} folders", a.dirs.len());
    for f in &files {
        out!("wrote {}", f.display());
    }
    Ok(0)
}

fn recover(a: &args::RecoverArgs) -> Result<u8, Error> {
    for f in &a.files {
        let r = crate::record::recover(f)?;
        out!(
            "recovered {} messages of {} into {}",
            r.messages,
            f.display(),
            r.path.display()
        );
    }
    Ok(0)
}

fn claims(a: &args::ClaimsArgs) -> Result<u8, Error> {
    let opts = study::claims::ClaimsOptions {
        seeds: a.seeds,
        sizes: a.sizes.clone(),
        theorem_sizes: a.theorem_sizes.clone(),
        sweep_dir: a.from_sweep.clone(),
        out: a.out.clone(),
        vdot_samples: 20_000,
        threshold_dirs: a.from_threshold.clone(),
    };
    let ensemble = ensemble(a.jobs)?.with_progress("claims", a.progress.mode());
    let (claims, path) = study::claims::claims(&opts, &ensemble)?;
    out!("{}", study::claims::to_markdown(&claims).trim_end());
    out!("wrote {}", path.display());
    Ok(0)
}

fn threshold(a: &args::ThresholdArgs) -> Result<u8, Error> {
    // Checked before the experiment loads (and warns): bad input is one line.
    if let Some(p) = a.rate {
        threshold::check_rate(p)?;
    }
    let exp = Experiment::load_with(a.exp.experiment.as_deref(), &a.exp.overrides(false)?)?;
    // The base's warnings, but those of its goals (the rule that made them, team::warnings)
    // when the key places them: the base's goals are never run with (two targets without
    // goals would share the origin).
    let goal_warnings = if crate::config::team::GOAL_KEYS.contains(&a.key.as_str()) {
        crate::config::team::warnings(&exp.team, exp.stop_radius)
    } else {
        Vec::new()
    };
    for w in exp.warnings.iter().filter(|w| !goal_warnings.contains(w)) {
        eprintln!("warning: {w}");
    }
    // A sweep file's sizes do not apply; that matters only when --sizes does not replace them.
    if let Some(w) = exp.ignored_sweep().filter(|_| a.sizes.is_none()) {
        eprintln!("warning: {w}");
    }
    let range = a
        .range
        .split_once(',')
        .and_then(|(lo, hi)| {
            Some((
                lo.trim().parse::<f64>().ok()?,
                hi.trim().parse::<f64>().ok()?,
            ))
        })
        .ok_or_else(|| ConfigError::new(format!("--range {}: give LO,HI, two numbers", a.range)))?;
    let def = threshold::ThresholdDef::new(
        &exp,
        &a.key,
        range,
        a.log,
        threshold::Until::parse(&a.until)?,
        compare::parse_seeds(&a.seeds)?,
        a.sizes.clone(),
        a.rel_tol,
        a.scan,
    )?;
    let def = match a.rate {
        Some(p) => def.with_rate(p)?,
        None => def,
    };
    let ensemble = ensemble(a.jobs)?.with_progress("threshold", a.progress.mode());
    let out = a.exp.out.clone().unwrap_or_else(|| {
        exp.out_dir.join(format!(
            "threshold-{}-{}",
            exp.name,
            a.key.replace('.', "-")
        ))
    });
    let r = threshold::run_threshold(&def, &out, &ensemble, a.record_brackets, a.fresh)?;
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    let code = resumable_done(
        "placements",
        (r.already_done, r.ran, r.total),
        &r.files,
        r.interrupted,
    )?;
    // The thresholds on screen: per size, how many placements have one, and its quantiles.
    out!(
        "\n{} threshold per size (< or > : beyond the range):\n{}",
        a.key,
        r.quantiles.text(&threshold::SCREEN_COLUMNS)
    );
    if !r.interrupted {
        for size in threshold::smallest(&def, &r.records) {
            out!("{}", size.line(&def));
        }
    }
    Ok(code)
}

fn compare(a: &args::CompareArgs) -> Result<u8, Error> {
    let exp = load_one(&a.exp, false)?;
    let settings = compare::CompareSettings {
        grid: compare::CompareGrid {
            methods: a.integrators.clone(),
            dts: a.dts.clone(),
            tols: a.tol.clone(),
            atol_factor: a.atol_factor,
            dynamics: a.dynamics.clone(),
            reference: a.reference.clone(),
        },
        seeds: a.seeds.clone(),
        repeats: a.repeats,
        norm: a.norm,
        max_wall: a.max_wall,
        // --out names the comparison's own folder here.
        out: a.exp.out.clone(),
        rrd: !a.no_rrd,
    };
    let compare::Prepared {
        options: opts,
        notes,
    } = settings.prepare(&exp)?;
    for n in notes {
        eprintln!("{n}");
    }
    let ensemble = ensemble(a.jobs)?.with_progress("compare", a.progress.mode());
    eprintln!("{}", opts.banner(&exp, ensemble.jobs)?);
    let c = compare::compare(&exp, &opts, &ensemble)?;
    out!("{}", compare::table(&c).trim_end());
    // A window cut short (--t-max) is compared, and recommended for, only as far as it goes.
    if let Ok(own) = crate::config::Experiment::load(a.exp.experiment.as_deref(), &[]) {
        if exp.t_max < own.t_max {
            out!(
                "note: compared over t ∈ [0, {}], shorter than the experiment's own span (t_max = \
                 {}): the errors and the recommendation are for that window; a longer run can \
                 favour another cell",
                crate::error::Num(exp.t_max),
                crate::error::Num(own.t_max)
            );
        }
    }
    for f in &c.files {
        out!("wrote {}", f.display());
    }
    Ok(0)
}

/// Writes `bytes` to stdout; a reader that stops early (`| head`) is not an error.
fn print_bytes(bytes: &[u8], what: &str) -> Result<u8, Error> {
    use std::io::Write as _;
    match std::io::stdout().write_all(bytes) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(ConfigError::new(format!("cannot write {what}: {e}")).into())
        }
        _ => Ok(0),
    }
}

/// The command line as clap describes it (every command and flag, their help): what the
/// completions, the man page and the docs test read.
pub fn command() -> clap::Command {
    use clap::CommandFactory as _;
    args::Cli::command()
}

/// Runs the command line `argv` (the program's name first) and returns its exit code.
pub fn main(argv: impl IntoIterator<Item = impl Into<OsString> + Clone>) -> u8 {
    let cli = match Cli::try_parse_from(argv) {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help, --version
            let _ = e.print();
            return 0;
        }
        Err(e) => {
            eprintln!("shepherd: error: {}", args::one_line(&e));
            return EXIT_BAD_INPUT;
        }
    };
    if let Err(why) = crate::model::check_kernel_request() {
        eprintln!("shepherd: error: {why}");
        return EXIT_BAD_INPUT;
    }
    let result = match &cli.command {
        Command::Run(a) => run(a),
        Command::Check(a) => check(a),
        Command::Config(a) => config(a),
        Command::Figure(a) => figure(a),
        Command::Sweep(a) => sweep(a),
        Command::Merge(a) => merge(a),
        Command::Recover(a) => recover(a),
        Command::Claims(a) => claims(a),
        Command::Compare(a) => compare(a),
        Command::Threshold(a) => threshold(a),
        Command::New(a) => new_experiment(a),
        Command::Provenance(a) => study::origin::provenance_of(&a.path).map(|s| {
            out!("{s}");
            0
        }),
        Command::Summary(a) => study::contents::summary(&a.path).map(|s| {
            out!("{}", s.trim_end());
            0
        }),
        Command::Completions(a) => {
            // Made in memory first: clap_complete panics on a closed pipe (`| head`).
            let mut text = Vec::new();
            clap_complete::generate(a.shell, &mut command(), "shepherd", &mut text);
            print_bytes(&text, "the completion script")
        }
        Command::Man => {
            let mut text = Vec::new();
            clap_mangen::Man::new(command())
                .render(&mut text)
                .map_err(|e| Error::from(ConfigError::new(format!("the man page: {e}"))))
                .and_then(|_| print_bytes(&text, "the man page"))
        }
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("shepherd: error: {}", one_line(&e.to_string()));
            e.exit_code()
        }
    }
}

/// An error message as one line, whatever a user's string in it holds: a newline or another
/// control character is shown escaped (`\n`), as a file name with one is.
fn one_line(msg: &str) -> String {
    msg.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}
