//! A sweep's definition: the base experiment and its `[sweep]` section, the tasks in their
//! fixed order (size, controller, seed), and the manifest that folders of the same sweep share.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, DynamicsChoice, Experiment, Law, Override, Source, MAX_SHEEP};
use crate::integrate::Method;

/// The embedded default campaign (`experiments/fig2.toml`).
pub const DEFAULT_SWEEP: &str = include_str!("../../../experiments/fig2.toml");

/// A validated sweep definition.
#[derive(Debug, Clone)]
pub struct SweepDef {
    /// Name (output folder `recordings/<name>/` by default).
    pub name: String,
    /// Swarm sizes.
    pub sizes: Vec<usize>,
    /// Controller laws.
    pub controllers: Vec<Law>,
    /// Placement seeds.
    pub seeds: Vec<u64>,
    /// Aggregation grid spacing.
    pub grid: f64,
    /// Integrator per controller law (`[sweep.methods]`); the base experiment's otherwise.
    pub methods: BTreeMap<Law, Method>,
    /// The experiment every task starts from.
    pub base: Experiment,
}

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, Hash)]
pub struct Task {
    /// Swarm size N.
    pub n_sheep: usize,
    /// Controller law.
    pub controller: Law,
    /// Placement seed.
    pub seed: u64,
}

/// The part of a sweep that must agree between folders to be resumed or merged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Sweep name.
    pub name: String,
    /// Swarm sizes.
    pub sizes: Vec<usize>,
    /// Controllers.
    pub controllers: Vec<Law>,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Grid spacing.
    pub grid: f64,
    /// Integrator per controller.
    #[serde(default)]
    pub methods: BTreeMap<Law, Method>,
    /// End time.
    pub t_max: f64,
    /// Stop radius.
    pub stop_radius: f64,
    /// The base experiment, as resolved TOML.
    pub experiment: String,
}

fn bad<T>(msg: impl Into<String>) -> Result<T, ConfigError> {
    Err(ConfigError(msg.into()))
}

impl SweepDef {
    /// Read a sweep file (the embedded Fig. 2 campaign if `None`) and apply `--set` overrides
    /// (`sweep.seeds=[1,10]` sets a key of `[sweep]`, as any other key).
    pub fn load(path: Option<&Path>, sets: &[String]) -> Result<Self, ConfigError> {
        let overrides = sets
            .iter()
            .map(|s| Override::parse(s))
            .collect::<Result<Vec<_>, _>>()?;
        let source = Source::read_or(path, DEFAULT_SWEEP, "fig2", "sweep")?;
        let (spec, _) = source.spec(&overrides)?;
        if spec.sweep.is_none() {
            return bad(format!(
                "{}: no [sweep] section; this is not a sweep file",
                source.origin
            ));
        }
        let base = Experiment::resolve(spec, &source.stem, &source.base_dir)?;
        SweepDef::new(base)
    }

    /// The sweep of an experiment with a `[sweep]` section; every task is checked.
    pub fn new(base: Experiment) -> Result<Self, ConfigError> {
        let sweep = base.spec.sweep.clone().unwrap_or_default();
        let sizes: Vec<usize> = match sweep.n_sheep {
            Some(v) if v.is_empty() => return bad("sweep.n_sheep is empty"),
            Some(v) => v
                .into_iter()
                .map(|n| match usize::try_from(n) {
                    Ok(n) if (1..=MAX_SHEEP).contains(&n) => Ok(n),
                    _ => bad(format!(
                        "sweep.n_sheep: {n} is not a swarm size (1 … {MAX_SHEEP})"
                    )),
                })
                .collect::<Result<_, _>>()?,
            None => vec![base.n_sheep()],
        };
        if sweep.controllers.is_empty() {
            return bad("sweep.controllers is empty");
        }
        let seeds = match sweep.seeds.as_slice() {
            [a, b] if b >= a => (*a..=*b).collect(),
            other => {
                return bad(format!(
                    "sweep.seeds must be [first, last] with 0 ≤ first ≤ last, got {other:?}"
                ))
            }
        };
        let grid = sweep.grid;
        if !(grid.is_finite() && grid > 0.0 && grid <= base.t_max) {
            return bad(format!(
                "sweep.grid must be in (0, run.t_max = {}], got {grid}",
                base.t_max
            ));
        }
        // A law the sweep does not run may keep its method entry (a preset narrowed by
        // --set sweep.controllers): it is not used.
        let controllers = dedup(sweep.controllers);
        let methods = sweep
            .methods
            .into_iter()
            .filter(|(law, _)| controllers.contains(law))
            .collect();
        let def = SweepDef {
            name: base.name.clone(),
            sizes: dedup(sizes),
            controllers,
            seeds,
            grid,
            methods,
            base,
        };
        // Every task must be a valid experiment; build the first of each (size, law) now.
        for &n_sheep in &def.sizes {
            for &controller in &def.controllers {
                def.experiment(&Task {
                    n_sheep,
                    controller,
                    seed: def.seeds[0],
                })?;
            }
        }
        Ok(def)
    }

    /// Every task, in the fixed order (size, controller, seed).
    pub fn tasks(&self) -> Vec<Task> {
        tasks(&self.sizes, &self.controllers, &self.seeds)
    }

    /// The method a law runs with.
    pub fn method(&self, law: Law) -> Method {
        self.methods
            .get(&law)
            .copied()
            .unwrap_or(self.base.integrator.method())
    }

    /// The experiment of one task: the base with N, seed and law set, the shepherd dynamics
    /// chosen for the law (`auto`), and samples on the aggregation grid.
    pub fn experiment(&self, task: &Task) -> Result<Experiment, ConfigError> {
        let method = self.method(task.controller);
        self.base.with(|s| {
            s.name = Some(format!(
                "{}-N{}-{}-s{}",
                self.name, task.n_sheep, task.controller, task.seed
            ));
            s.scenario.n_sheep = task.n_sheep as u64;
            s.scenario.seed = task.seed;
            s.controller.law = task.controller;
            s.shepherd.dynamics = DynamicsChoice::Auto;
            s.integrator.method = method;
            s.run.output_interval = self.grid;
            s.sweep = None;
        })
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

impl Manifest {
    /// Every task of the sweep, in the fixed order (size, controller, seed).
    pub fn tasks(&self) -> Vec<Task> {
        tasks(&self.sizes, &self.controllers, &self.seeds)
    }
}

fn tasks(sizes: &[usize], controllers: &[Law], seeds: &[u64]) -> Vec<Task> {
    let mut out = Vec::new();
    for &n_sheep in sizes {
        for &controller in controllers {
            for &seed in seeds {
                out.push(Task {
                    n_sheep,
                    controller,
                    seed,
                });
            }
        }
    }
    out
}

/// How far a folder's share of a sweep has come (`status.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Status {
    /// The slice of the tasks this folder runs, K of M (1 of 1: all).
    pub shard: (usize, usize),
    /// Tasks of the slice.
    pub tasks: usize,
    /// Tasks of the slice with a record.
    pub done: usize,
    /// Whether every task of the slice has its record.
    pub complete: bool,
}

fn dedup<T: Ord + Clone>(v: Vec<T>) -> Vec<T> {
    let mut seen = BTreeSet::new();
    v.into_iter().filter(|x| seen.insert(x.clone())).collect()
}

/// `K/M` with 1 ≤ K ≤ M.
pub fn parse_shard(s: &str) -> Result<(usize, usize), ConfigError> {
    let parsed = s
        .split_once('/')
        .and_then(|(k, m)| Some((k.trim().parse().ok()?, m.trim().parse().ok()?)));
    match parsed {
        Some((k, m)) if k >= 1 && k <= m => Ok((k, m)),
        _ => bad(format!(
            "--shard {s}: expected K/M with 1 ≤ K ≤ M, e.g. 3/8"
        )),
    }
}
