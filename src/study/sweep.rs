//! Parameter sweeps (Fig. 2): many seeded runs per swarm size and controller, aggregated on a
//! common time grid.
//!
//! A sweep file is an experiment file with a `[sweep]` section:
//!
//! ```toml
//! [sweep]
//! n_sheep = [10, 20, 50, 100, 200]
//! controllers = ["lyapunov", "farthest"]
//! seeds = [1, 100]        # first and last, inclusive
//! grid = 0.5              # aggregation grid spacing (s)
//! ```
//!
//! Runs are independent tasks in a fixed order (size, controller, seed). Each finished run is
//! appended to `runs.jsonl` and flushed at once, so an interrupted sweep loses at most the runs
//! in flight and the same command resumes it. `--shard K/M` takes tasks i with i mod M = K−1;
//! `merge` combines shard folders. Every aggregate is computed from the sorted records alone,
//! so a whole, a resumed and a sharded-then-merged sweep give byte-identical `summary.csv`.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};
use toml::{Table, Value};

use super::stats::{mean, quantile, wilson95};
use super::write_atomic;
use crate::config::{apply_override, parse_table, ConfigError, Experiment};
use crate::observe::{ObserveError, Observer, Sample, SampleKind};
use crate::plot::{self, Curve, LinePlot, PALETTE};
use crate::simulate::{simulate_with, Limits, StopReason, Summary};

/// The embedded default campaign (`experiments/fig2.toml`).
pub const DEFAULT_SWEEP: &str = include_str!("../../experiments/fig2.toml");

/// A validated sweep definition.
#[derive(Debug, Clone)]
pub struct SweepDef {
    /// Name (output folder `recordings/<name>/` by default).
    pub name: String,
    /// Swarm sizes.
    pub sizes: Vec<usize>,
    /// Controller laws.
    pub controllers: Vec<String>,
    /// Placement seeds.
    pub seeds: Vec<u64>,
    /// Aggregation grid spacing.
    pub grid: f64,
    /// Integrator per controller law (`[sweep.methods]`); the base experiment's otherwise.
    pub methods: BTreeMap<String, String>,
    /// The experiment every task starts from.
    pub base: Experiment,
    base_table: Table,
    base_dir: PathBuf,
}

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, Hash)]
pub struct Task {
    /// Swarm size N.
    pub n_sheep: usize,
    /// Controller law.
    pub controller: String,
    /// Placement seed.
    pub seed: u64,
}

/// What the sweep keeps of one run (one line of `runs.jsonl`).
#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunRecord {
    /// Which run.
    #[serde(flatten)]
    pub task: Task,
    /// Its summary.
    pub summary: Summary,
    /// |x_T| on the grid k·grid up to the run's end.
    pub x_T: Vec<f64>,
}

/// The part of a sweep that must agree between folders to be resumed or merged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Sweep name.
    pub name: String,
    /// Swarm sizes.
    pub sizes: Vec<usize>,
    /// Controllers.
    pub controllers: Vec<String>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Grid spacing.
    pub grid: f64,
    /// Integrator per controller.
    #[serde(default)]
    pub methods: BTreeMap<String, String>,
    /// End time.
    pub t_max: f64,
    /// Stop radius.
    pub stop_radius: f64,
    /// The base experiment, as resolved TOML.
    pub experiment: String,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    n_sheep: Option<Vec<i64>>,
    controllers: Option<Vec<String>>,
    seeds: Option<Vec<i64>>,
    grid: Option<f64>,
    methods: Option<BTreeMap<String, String>>,
}

fn bad<T>(msg: impl Into<String>) -> Result<T, ConfigError> {
    Err(ConfigError(msg.into()))
}

impl SweepDef {
    /// Read a sweep file (the embedded Fig. 2 campaign if `None`) and apply overrides; those
    /// of the form `sweep.key=value` go to the `[sweep]` section.
    pub fn load(path: Option<&Path>, overrides: &[String]) -> Result<Self, ConfigError> {
        let (text, origin, stem, base_dir) = match path {
            None => (
                DEFAULT_SWEEP.to_string(),
                "default sweep".to_string(),
                "fig2".to_string(),
                PathBuf::from("."),
            ),
            Some(p) => (
                std::fs::read_to_string(p)
                    .map_err(|e| ConfigError(format!("cannot read sweep {}: {e}", p.display())))?,
                p.display().to_string(),
                p.file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "sweep".into()),
                p.parent().map(Path::to_path_buf).unwrap_or_default(),
            ),
        };
        let mut table = parse_table(&text, &origin)?;
        let mut sweep = match table.remove("sweep") {
            Some(Value::Table(t)) => t,
            Some(_) => return bad(format!("{origin}: [sweep] must be a table")),
            None => {
                return bad(format!(
                    "{origin}: no [sweep] section; this is not a sweep file"
                ))
            }
        };
        for o in overrides {
            match o.strip_prefix("sweep.") {
                Some(rest) => {
                    // Reuse the override parser on a stand-in section.
                    let mut t = Table::new();
                    t.insert("run".into(), Value::Table(std::mem::take(&mut sweep)));
                    apply_override(&mut t, &format!("run.{rest}"))
                        .map_err(|e| ConfigError(e.0.replace("run.", "sweep.")))?;
                    sweep = match t.remove("run") {
                        Some(Value::Table(s)) => s,
                        _ => Table::new(),
                    };
                }
                None => apply_override(&mut table, o)?,
            }
        }
        let raw: RawSweep = Value::Table(sweep)
            .try_into()
            .map_err(|e: toml::de::Error| {
                ConfigError(format!("[sweep]: {}", e.message().trim()))
            })?;
        let base = Experiment::from_table(table.clone(), &stem, &base_dir)?;
        let sizes: Vec<usize> = match raw.n_sheep {
            Some(v) if !v.is_empty() => v
                .into_iter()
                .map(|n| {
                    if n >= 1 && n as usize <= crate::config::MAX_SHEEP {
                        Ok(n as usize)
                    } else {
                        bad(format!("sweep.n_sheep: {n} is not a swarm size (1 …)"))
                    }
                })
                .collect::<Result<_, _>>()?,
            Some(_) => return bad("sweep.n_sheep is empty"),
            None => vec![base.n_sheep()],
        };
        let controllers = raw
            .controllers
            .unwrap_or_else(|| vec!["lyapunov".into(), "farthest".into()]);
        if controllers.is_empty() {
            return bad("sweep.controllers is empty");
        }
        for c in &controllers {
            if c != "lyapunov" && c != "farthest" {
                return bad(format!(
                    "sweep.controllers: \"{c}\" is not a controller (lyapunov, farthest)"
                ));
            }
        }
        let seeds = match raw.seeds.as_deref() {
            None => (1..=100).collect(),
            Some([a, b]) if *a >= 0 && b >= a => (*a as u64..=*b as u64).collect(),
            Some(other) => {
                return bad(format!(
                    "sweep.seeds must be [first, last] with 0 ≤ first ≤ last, got {other:?}"
                ))
            }
        };
        let grid = raw.grid.unwrap_or(0.5);
        if !(grid.is_finite() && grid > 0.0 && grid <= base.t_max) {
            return bad(format!(
                "sweep.grid must be in (0, run.t_max = {}], got {grid}",
                base.t_max
            ));
        }
        let methods = raw.methods.unwrap_or_default();
        for (law, m) in &methods {
            if !controllers.contains(law) {
                return bad(format!(
                    "sweep.methods.{law}: \"{law}\" is not one of the sweep's controllers"
                ));
            }
            if !crate::integrate::IntegratorSpec::NAMES.contains(&m.as_str()) {
                return bad(format!(
                    "sweep.methods.{law} = \"{m}\" is not a method ({})",
                    crate::integrate::IntegratorSpec::NAMES.join(", ")
                ));
            }
        }
        let def = SweepDef {
            name: base.name.clone(),
            sizes: dedup(sizes),
            controllers: dedup(controllers),
            seeds,
            grid,
            methods,
            base,
            base_table: table,
            base_dir,
        };
        // Every task must be a valid experiment; build the first of each (size, law) now.
        for n in &def.sizes {
            for c in &def.controllers {
                def.experiment(&Task {
                    n_sheep: *n,
                    controller: c.clone(),
                    seed: def.seeds[0],
                })?;
            }
        }
        Ok(def)
    }

    /// Every task, in the fixed order (size, controller, seed).
    pub fn tasks(&self) -> Vec<Task> {
        let mut out = Vec::new();
        for &n in &self.sizes {
            for c in &self.controllers {
                for &seed in &self.seeds {
                    out.push(Task {
                        n_sheep: n,
                        controller: c.clone(),
                        seed,
                    });
                }
            }
        }
        out
    }

    /// The experiment of one task: the base with N, seed and law set, the shepherd dynamics
    /// chosen for the law (`auto`), and samples on the aggregation grid.
    pub fn experiment(&self, task: &Task) -> Result<Experiment, ConfigError> {
        let mut t = self.base_table.clone();
        for o in [
            format!("scenario.n_sheep={}", task.n_sheep),
            format!("scenario.seed={}", task.seed),
            format!("controller.law=\"{}\"", task.controller),
            "shepherd.dynamics=\"auto\"".to_string(),
            format!(
                "integrator.method=\"{}\"",
                self.methods
                    .get(&task.controller)
                    .map_or(self.base.integrator.name(), String::as_str)
            ),
            format!("run.output_interval={:?}", self.grid),
            format!(
                "name=\"{}-N{}-{}-s{}\"",
                self.name, task.n_sheep, task.controller, task.seed
            ),
        ] {
            apply_override(&mut t, &o)?;
        }
        if task.controller == "lyapunov" {
            // Gains of the baseline do not apply to the proposed law.
            if let Some(Value::Table(c)) = t.get_mut("controller") {
                c.retain(|k, _| k == "law");
            }
        }
        Experiment::from_table(t, &self.name, &self.base_dir)
    }

    /// What must agree between folders of the same sweep.
    pub fn manifest(&self) -> Manifest {
        Manifest {
            name: self.name.clone(),
            sizes: self.sizes.clone(),
            controllers: self.controllers.clone(),
            seeds: self.seeds.clone(),
            grid: self.grid,
            methods: self.methods.clone(),
            t_max: self.base.t_max,
            stop_radius: self.base.stop_radius,
            experiment: self.base.to_commented_toml(),
        }
    }
}

fn dedup<T: Ord + Clone>(v: Vec<T>) -> Vec<T> {
    let mut seen = BTreeSet::new();
    v.into_iter().filter(|x| seen.insert(x.clone())).collect()
}

/// `K/M` with 1 ≤ K ≤ M.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let parsed = s
        .split_once('/')
        .and_then(|(k, m)| Some((k.trim().parse().ok()?, m.trim().parse().ok()?)));
    match parsed {
        Some((k, m)) if k >= 1 && k <= m => Ok((k, m)),
        _ => Err(format!(
            "--shard {s}: expected K/M with 1 ≤ K ≤ M, e.g. 3/8"
        )),
    }
}

/// Collects |x_T| at grid samples.
#[derive(Default)]
struct GridCurve {
    values: Vec<f64>,
}

impl Observer for GridCurve {
    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        if s.kind == SampleKind::Grid {
            self.values.push(s.target_distance);
        }
        Ok(())
    }
}

/// Reads `runs.jsonl`, ignoring (and reporting) a torn last line left by a kill. Returns the
/// records and the byte length of the intact part.
pub fn read_runs(path: &Path) -> Result<(Vec<RunRecord>, u64), String> {
    let f = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), 0)),
        Err(e) => return Err(format!("cannot read {}: {e}", path.display())),
    };
    let mut out = Vec::new();
    let mut good = 0u64;
    let mut reader = BufReader::new(f);
    let mut line = String::new();
    let mut lineno = 0;
    loop {
        line.clear();
        let n = reader
            .read_line(&mut line)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        if n == 0 {
            break;
        }
        lineno += 1;
        if !line.ends_with('\n') {
            break; // torn last line: dropped, and truncated before appending
        }
        let rec: RunRecord = serde_json::from_str(&line)
            .map_err(|e| format!("{}:{lineno}: not a run record: {e}", path.display()))?;
        out.push(rec);
        good += n as u64;
    }
    Ok((out, good))
}

/// The outcome of [`run_sweep`].
#[derive(Debug)]
pub struct SweepReport {
    /// Tasks of this shard.
    pub total: usize,
    /// Done before this invocation.
    pub already_done: usize,
    /// Done now.
    pub ran: usize,
    /// Whether Ctrl-C stopped it.
    pub interrupted: bool,
    /// Files written by the aggregation.
    pub files: Vec<PathBuf>,
}

/// Runs the tasks of `shard` (K, M) that `out/runs.jsonl` does not hold yet, in parallel, then
/// aggregates what the folder holds.
pub fn run_sweep(
    def: &SweepDef,
    out: &Path,
    shard: (usize, usize),
    interrupt: Arc<AtomicBool>,
    progress: bool,
) -> Result<SweepReport, String> {
    std::fs::create_dir_all(out)
        .map_err(|e| format!("cannot create output folder {}: {e}", out.display()))?;
    let manifest = def.manifest();
    let manifest_path = out.join("sweep.json");
    match std::fs::read_to_string(&manifest_path) {
        Ok(text) => {
            let old: Manifest = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not a sweep manifest: {e}", manifest_path.display()))?;
            if old != manifest {
                return Err(format!(
                    "{} holds a different sweep (its sweep.json differs); use another --out",
                    out.display()
                ));
            }
        }
        Err(_) => {
            let text = serde_json::to_string_pretty(&manifest).expect("manifest serialises");
            write_atomic(&manifest_path, text.as_bytes())?;
        }
    }
    let runs_path = out.join("runs.jsonl");
    let (done, good_len) = read_runs(&runs_path)?;
    let done_keys: BTreeSet<Task> = done.iter().map(|r| r.task.clone()).collect();
    let (k, m) = shard;
    let mine: Vec<Task> = def
        .tasks()
        .into_iter()
        .enumerate()
        .filter(|(i, _)| i % m == k - 1)
        .map(|(_, t)| t)
        .collect();
    let todo: Vec<Task> = mine
        .iter()
        .filter(|t| !done_keys.contains(t))
        .cloned()
        .collect();
    let file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&runs_path)
        .map_err(|e| format!("cannot write {}: {e}", runs_path.display()))?;
    // Drop a torn last line so appended records start on a line of their own.
    file.set_len(good_len)
        .map_err(|e| format!("cannot write {}: {e}", runs_path.display()))?;
    let sink = Mutex::new(file);
    let bar = indicatif::ProgressBar::new(todo.len() as u64);
    if progress {
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} runs  {elapsed_precise} elapsed, ETA {eta_precise}  {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_prefix(def.name.clone());
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let limits = Limits {
        interrupt: Some(interrupt.clone()),
        max_wall: None,
    };
    let failures: Mutex<Vec<String>> = Mutex::new(Vec::new());
    // One shared queue, costliest tasks first (cost grows as N², and the baseline rarely
    // stops early): each worker takes the next task when it finishes one, so the long runs
    // start at once and no core idles while another works through a tail of them. (A
    // parallel iterator would split the list into per-thread halves instead.)
    let mut todo = todo;
    todo.sort_by(|a, b| {
        let key = |t: &Task| (t.n_sheep, t.controller != "lyapunov");
        key(b).cmp(&key(a)).then(a.cmp(b))
    });
    let next = std::sync::atomic::AtomicUsize::new(0);
    let run_one = |task: &Task| {
        if interrupt.load(Ordering::Relaxed) {
            return;
        }
        let result = run_task(def, task, &limits);
        match result {
            Ok(Some(rec)) => {
                let mut line = serde_json::to_string(&rec).expect("record serialises");
                line.push('\n');
                let mut f = sink.lock().expect("sink lock");
                if let Err(e) = f.write_all(line.as_bytes()).and_then(|_| f.flush()) {
                    failures
                        .lock()
                        .expect("lock")
                        .push(format!("cannot append to {}: {e}", runs_path.display()));
                    interrupt.store(true, Ordering::Relaxed);
                }
                bar.set_message(format!(
                    "last: N={} {} seed {} → {}",
                    task.n_sheep,
                    task.controller,
                    task.seed,
                    rec.summary.stop_reason.as_str()
                ));
                bar.inc(1);
            }
            Ok(None) => {}
            Err(e) => {
                failures.lock().expect("lock").push(e);
                interrupt.store(true, Ordering::Relaxed);
            }
        }
    };
    rayon::scope(|scope| {
        for _ in 0..rayon::current_num_threads() {
            scope.spawn(|_| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                match todo.get(i) {
                    Some(task) => run_one(task),
                    None => break,
                }
            });
        }
    });
    bar.finish_and_clear();
    if let Some(e) = failures.into_inner().expect("lock").into_iter().next() {
        return Err(e);
    }
    let (all, _) = read_runs(&runs_path)?;
    let ran = all.len() - done.len();
    let interrupted = interrupt.load(Ordering::Relaxed);
    let files = aggregate(&manifest, &all, out)?;
    Ok(SweepReport {
        total: mine.len(),
        already_done: mine.iter().filter(|t| done_keys.contains(t)).count(),
        ran,
        interrupted,
        files,
    })
}

/// One task; `None` if it was interrupted (it is then not recorded).
fn run_task(def: &SweepDef, task: &Task, limits: &Limits) -> Result<Option<RunRecord>, String> {
    let exp = def.experiment(task).map_err(|e| e.to_string())?;
    let problem = exp.problem().map_err(|e| e.to_string())?;
    let mut curve = GridCurve::default();
    let summary =
        simulate_with(&problem, &exp.integrator, &mut curve, limits).map_err(|e| e.to_string())?;
    if summary.stop_reason == StopReason::Interrupted {
        return Ok(None);
    }
    Ok(Some(RunRecord {
        task: task.clone(),
        summary,
        x_T: curve.values,
    }))
}

/// Merges shard folders: their manifests must agree; records are combined (a task found in
/// several folders must have the same outcome) and aggregated into `out`.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(usize, Vec<PathBuf>), String> {
    let mut manifest: Option<Manifest> = None;
    let mut records: BTreeMap<Task, RunRecord> = BTreeMap::new();
    for d in dirs {
        let mp = d.join("sweep.json");
        let text = std::fs::read_to_string(&mp)
            .map_err(|e| format!("{}: not a sweep folder ({e})", d.display()))?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a sweep manifest: {e}", mp.display()))?;
        match &manifest {
            Some(first) if *first != m => {
                return Err(format!(
                    "{} is a different sweep from {} (sweep.json differs)",
                    d.display(),
                    dirs[0].display()
                ))
            }
            _ => manifest = Some(m),
        }
        let (runs, _) = read_runs(&d.join("runs.jsonl"))?;
        for r in runs {
            if let Some(prev) = records.get(&r.task) {
                if prev.x_T != r.x_T || prev.summary.t_end != r.summary.t_end {
                    return Err(format!(
                        "N={} {} seed {} has different results in two folders",
                        r.task.n_sheep, r.task.controller, r.task.seed
                    ));
                }
            }
            records.insert(r.task.clone(), r);
        }
    }
    let manifest = manifest.ok_or("merge needs at least one folder")?;
    std::fs::create_dir_all(out)
        .map_err(|e| format!("cannot create output folder {}: {e}", out.display()))?;
    let all: Vec<RunRecord> = records.into_values().collect();
    let mut lines = String::new();
    for r in &all {
        lines.push_str(&serde_json::to_string(r).expect("record serialises"));
        lines.push('\n');
    }
    write_atomic(&out.join("runs.jsonl"), lines.as_bytes())?;
    write_atomic(
        &out.join("sweep.json"),
        serde_json::to_string_pretty(&manifest)
            .expect("manifest serialises")
            .as_bytes(),
    )?;
    let files = aggregate(&manifest, &all, out)?;
    Ok((all.len(), files))
}

/// Aggregate statistics of one (N, controller) group.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// Swarm size.
    pub n_sheep: usize,
    /// Controller.
    pub controller: String,
    /// Runs in the group.
    pub runs: usize,
    /// Runs that reached |x_T| < r_stop before t_max.
    pub reached: usize,
    /// Wilson 95 % interval of the success rate.
    pub success_ci95: (f64, f64),
    /// Mean time to reach, over the runs that reached.
    pub time_to_reach_mean: f64,
    /// Median time to reach.
    pub time_to_reach_median: f64,
    /// Runs that ended in a collision.
    pub collisions: usize,
    /// Runs that failed numerically.
    pub failures: usize,
    /// Smallest pair distance over all runs.
    pub min_pair_distance: f64,
    /// Seeds that did not reach.
    pub not_reached_seeds: Vec<u64>,
}

/// |x_T| of each run on the full grid 0..=t_max, holding each run's last value after it
/// stopped (as the paper's curves do).
pub fn held_curves(records: &[&RunRecord], grid: f64, t_max: f64) -> Vec<Vec<f64>> {
    let k = (t_max / grid).round() as usize + 1;
    records
        .iter()
        .map(|r| {
            let mut c = r.x_T.clone();
            c.truncate(k);
            let last = r.summary.x_T_norm_final;
            c.resize(k, last);
            c
        })
        .collect()
}

/// The records of each (N, controller) group, in seed order.
fn by_group(records: &[RunRecord]) -> BTreeMap<(usize, String), Vec<&RunRecord>> {
    let mut groups: BTreeMap<(usize, String), Vec<&RunRecord>> = BTreeMap::new();
    for r in records {
        groups
            .entry((r.task.n_sheep, r.task.controller.clone()))
            .or_default()
            .push(r);
    }
    for rs in groups.values_mut() {
        rs.sort_by_key(|r| r.task.seed);
    }
    groups
}

/// Per-group outcomes, in (N, controller) order.
pub fn outcomes(records: &[RunRecord]) -> Vec<Outcome> {
    by_group(records)
        .into_iter()
        .map(|((n, c), rs)| {
            let reached: Vec<&&RunRecord> = rs
                .iter()
                .filter(|r| r.summary.stop_reason == StopReason::TargetReached)
                .collect();
            let times: Vec<f64> = reached.iter().map(|r| r.summary.t_end).collect();
            Outcome {
                n_sheep: n,
                controller: c,
                runs: rs.len(),
                reached: reached.len(),
                success_ci95: wilson95(reached.len(), rs.len()),
                time_to_reach_mean: mean(&times),
                time_to_reach_median: quantile(&times, 0.5),
                collisions: rs
                    .iter()
                    .filter(|r| r.summary.stop_reason == StopReason::Collision)
                    .count(),
                failures: rs
                    .iter()
                    .filter(|r| r.summary.stop_reason.is_failure())
                    .count(),
                min_pair_distance: rs
                    .iter()
                    .map(|r| r.summary.min_pair_distance)
                    .fold(f64::INFINITY, f64::min),
                not_reached_seeds: rs
                    .iter()
                    .filter(|r| r.summary.stop_reason != StopReason::TargetReached)
                    .map(|r| r.task.seed)
                    .collect(),
            }
        })
        .collect()
}

/// Mean |x_T(t)| curves per (N, controller).
pub fn mean_curves(manifest: &Manifest, records: &[RunRecord]) -> Vec<(usize, String, Vec<f64>)> {
    by_group(records)
        .into_iter()
        .map(|((n, c), rs)| {
            let curves = held_curves(&rs, manifest.grid, manifest.t_max);
            let k = curves.first().map_or(0, Vec::len);
            let m = (0..k)
                .map(|i| mean(&curves.iter().map(|c| c[i]).collect::<Vec<_>>()))
                .collect();
            (n, c, m)
        })
        .collect()
}

/// Writes `summary.csv`, `outcomes.csv`, the Fig. 2 plot and `<name>.rrd` from the records.
pub fn aggregate(
    manifest: &Manifest,
    records: &[RunRecord],
    out: &Path,
) -> Result<Vec<PathBuf>, String> {
    let groups = by_group(records);
    let mut csv = String::from("n_sheep,controller,t,runs,mean,median,p10,p90,reached_fraction\n");
    let mut series: Vec<Series> = Vec::new();
    for ((n, c), rs) in &groups {
        let curves = held_curves(rs, manifest.grid, manifest.t_max);
        let reach: Vec<Option<f64>> = rs
            .iter()
            .map(|r| {
                (r.summary.stop_reason == StopReason::TargetReached).then_some(r.summary.t_end)
            })
            .collect();
        let k = curves.first().map_or(0, Vec::len);
        let mut cols: [Vec<f64>; 4] = Default::default();
        let mut ts = Vec::with_capacity(k);
        for i in 0..k {
            let t = i as f64 * manifest.grid;
            let at: Vec<f64> = curves.iter().map(|c| c[i]).collect();
            let stats = [
                mean(&at),
                quantile(&at, 0.5),
                quantile(&at, 0.1),
                quantile(&at, 0.9),
            ];
            let reached =
                reach.iter().filter(|r| r.is_some_and(|x| x <= t)).count() as f64 / rs.len() as f64;
            csv.push_str(&format!(
                "{n},{c},{t},{},{},{},{},{},{reached}\n",
                rs.len(),
                stats[0],
                stats[1],
                stats[2],
                stats[3]
            ));
            for (col, v) in cols.iter_mut().zip(stats) {
                col.push(v);
            }
            ts.push(t);
        }
        series.push((*n, c.clone(), ts, cols));
    }
    let mut files = Vec::new();
    let summary_path = out.join("summary.csv");
    write_atomic(&summary_path, csv.as_bytes())?;
    files.push(summary_path);

    let outs = outcomes(records);
    let mut oc = String::from(
        "n_sheep,controller,runs,reached,success_rate,success_lo95,success_hi95,\
         time_to_reach_mean,time_to_reach_median,collisions,failures,min_pair_distance,not_reached_seeds\n",
    );
    for o in &outs {
        oc.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            o.n_sheep,
            o.controller,
            o.runs,
            o.reached,
            o.reached as f64 / o.runs as f64,
            o.success_ci95.0,
            o.success_ci95.1,
            o.time_to_reach_mean,
            o.time_to_reach_median,
            o.collisions,
            o.failures,
            o.min_pair_distance,
            o.not_reached_seeds
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(" ")
        ));
    }
    let oc_path = out.join("outcomes.csv");
    write_atomic(&oc_path, oc.as_bytes())?;
    files.push(oc_path);

    let sizes: Vec<usize> = dedup(series.iter().map(|s| s.0).collect());
    let curves: Vec<Curve> = series
        .iter()
        .map(|(n, c, ts, cols)| {
            let color = PALETTE[sizes.iter().position(|s| s == n).unwrap_or(0) % PALETTE.len()];
            Curve {
                label: format!("N = {n}, {c}"),
                color,
                dashed: c != "lyapunov",
                markers: false,
                points: ts.iter().copied().zip(cols[0].iter().copied()).collect(),
            }
        })
        .collect();
    let plot = LinePlot {
        title: format!(
            "{}: mean |x_T(t)| over {} placements (solid: proposed, dashed: baseline)",
            manifest.name,
            manifest.seeds.len()
        ),
        x_label: "t".into(),
        y_label: "mean |x_T|".into(),
        log_x: false,
        log_y: false,
        curves,
    };
    files.extend(plot::lines(&out.join(&manifest.name), &plot)?);
    files.push(write_curves_rrd(manifest, &series, out)?);
    Ok(files)
}

type Series = (usize, String, Vec<f64>, [Vec<f64>; 4]);

fn write_curves_rrd(manifest: &Manifest, series: &[Series], out: &Path) -> Result<PathBuf, String> {
    use rerun::blueprint::{Blueprint, TimeSeriesView, Vertical};
    let path = out.join(format!("{}.rrd", manifest.name));
    let tmp = out.join(format!(".{}.rrd.partial", manifest.name));
    let sink = crate::observe::RrdSink {
        file: Some(tmp.clone()),
        viewer: None,
    };
    let blueprint = Blueprint::new(Vertical::new([
        TimeSeriesView::new("mean |x_T|")
            .with_contents(["/sweep/*/*/mean"])
            .into(),
        TimeSeriesView::new("median and 10–90 % band")
            .with_contents(["/sweep/**"])
            .into(),
    ]))
    .with_auto_views(false);
    let rec = crate::observe::open_stream(&sink, &manifest.name, &manifest.name, blueprint)
        .map_err(|e| e.to_string())?;
    let err = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", path.display());
    for (n, c, ts, cols) in series {
        for (stat, col) in ["mean", "median", "p10", "p90"].iter().zip(cols) {
            let entity = format!("sweep/{c}/N{n}/{stat}");
            rec.log_static(
                entity.as_str(),
                &rerun::SeriesLines::new().with_names([format!("N={n} {c} {stat}")]),
            )
            .map_err(|e| err(&e))?;
            let scalars = rerun::Scalars::new(col.iter().copied())
                .columns_of_unit_batches()
                .map_err(|e| err(&e))?;
            rec.send_columns(
                entity.as_str(),
                [rerun::TimeColumn::new_duration_secs(
                    "sim_time",
                    ts.iter().copied(),
                )],
                scalars,
            )
            .map_err(|e| err(&e))?;
        }
    }
    rec.flush_blocking().map_err(|e| err(&e))?;
    rec.disconnect(); // drops the file sink, which writes the footer
    drop(rec);
    std::fs::rename(&tmp, &path).map_err(|e| err(&e))?;
    Ok(path)
}
