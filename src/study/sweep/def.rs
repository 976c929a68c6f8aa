//! A sweep's definition: the base experiment and its `[sweep]` section, the cells of
//! `[sweep.vary]` (the product of the varied keys' values), the tasks in their fixed order
//! (cell, size, controller, seed), and the manifest that folders of the same sweep share.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::{
    keys, parse_table, spec_from_table, AdaptiveSpec, ConfigError, DynamicsChoice, Experiment, Law,
    Override, Source, MAX_SHEEP,
};
use crate::control::{identity_mismatch, LawIdentity};
use crate::error::{Error, Num};
use crate::integrate::MethodChoice;
use crate::record::plain;
use crate::study::check_runs;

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
    pub methods: BTreeMap<Law, MethodChoice>,
    /// The varied keys and their values (`[sweep.vary]`), in the order written.
    pub vary: Vec<Varied>,
    /// The experiment every task starts from.
    pub base: Experiment,
    /// The base with each cell's values set, in cell order (the base alone without `vary`).
    cells: Vec<Experiment>,
    /// `[sweep.adaptive]`: seeds in batches until the answer is known (`seeds` is then the
    /// first `max_seeds` of the range).
    pub adaptive: Option<Adaptive>,
    /// What its experiments warn of, each once: their own warnings (a shared goal, a
    /// switching law in continuous time, …), with the cells and laws they concern, and the
    /// file's keys that no law of the sweep uses.
    notes: Vec<String>,
}

/// One key of `[sweep.vary]` and its values, each as TOML text (`1.5`, `"rkc"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Varied {
    /// The experiment key, `section.key`.
    pub key: String,
    /// Its values, as TOML.
    pub values: Vec<String>,
}

impl Varied {
    /// The key without its section (`K1` for `model.K1`), for labels.
    pub fn short(&self) -> &str {
        self.key.rsplit('.').next().unwrap_or(&self.key)
    }
}

/// Number of cells of `vary`: the product of the value counts (1 without `vary`).
pub fn cell_count(vary: &[Varied]) -> usize {
    // Saturating: a product past usize is refused as too many runs, not wrapped.
    vary.iter()
        .fold(1, |p: usize, v| p.saturating_mul(v.values.len()))
}

/// The value index of each varied key in cell `cell` (the last key varies fastest).
pub fn cell_indices(vary: &[Varied], cell: usize) -> Vec<usize> {
    let mut rest = cell;
    let mut idx = vec![0; vary.len()];
    for (i, v) in vary.iter().enumerate().rev() {
        idx[i] = rest % v.values.len();
        rest /= v.values.len();
    }
    idx
}

/// (key, TOML value) of each varied key in cell `cell`.
pub fn cell_values(vary: &[Varied], cell: usize) -> Vec<(&str, &str)> {
    cell_indices(vary, cell)
        .into_iter()
        .zip(vary)
        .map(|(i, v)| (v.key.as_str(), v.values[i].as_str()))
        .collect()
}

/// `K1=1.5 l_y=0.5`: a cell's values, short keys.
pub fn cell_label(vary: &[Varied], cell: usize) -> String {
    cell_values(vary, cell)
        .iter()
        .zip(vary)
        .map(|((_, v), k)| format!("{}={}", k.short(), plain(v)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Keys a sweep sets itself, or that are not parameters of a run, with what to use instead.
const NOT_VARIABLE: &[(&str, &str)] = &[
    ("name", "it names the sweep"),
    ("scenario.n_sheep", "give the sizes in sweep.n_sheep"),
    ("scenario.seed", "give the seeds in sweep.seeds"),
    ("controller.law", "give the laws in sweep.controllers"),
    (
        "shepherd.dynamics",
        "a sweep integrates each law with its own (auto)",
    ),
    ("run.output_interval", "a sweep samples on sweep.grid"),
];

/// When a (cell, N) has run enough seeds: `[sweep.adaptive]` checked (its looks:
/// [`super::adaptive`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Adaptive {
    /// A law's rate is known once its sequence is at most this far from it on each side.
    pub half_width: Option<f64>,
    /// The level of the sequences and of the paired test.
    pub confidence: f64,
    /// Seeds added per look.
    pub batch: u64,
    /// The most seeds a (cell, N) runs.
    pub max_seeds: u64,
    /// A law's rate is known once its sequence lies above or below this rate.
    pub decide: Option<f64>,
}

impl Adaptive {
    /// `[sweep.adaptive]` checked against the sweep's `seeds` (how many the range holds) and
    /// its number of `laws`.
    pub fn new(spec: &AdaptiveSpec, seeds: u64, laws: usize) -> Result<Self, ConfigError> {
        let bad = |m: String| Err(ConfigError::new(format!("sweep.adaptive: {m}")));
        if let Some(h) = spec.half_width {
            if !(h > 0.0 && h < 0.5) {
                return bad(format!("half_width must be in (0, 0.5), got {}", Num(h)));
            }
        }
        if !(spec.confidence > 0.0 && spec.confidence < 1.0) {
            return bad(format!(
                "confidence must be in (0, 1), got {}",
                Num(spec.confidence)
            ));
        }
        if spec.batch == 0 {
            return bad("batch must be at least 1 seed".into());
        }
        let max_seeds = spec.max_seeds.unwrap_or(seeds);
        if max_seeds < spec.batch {
            return bad(format!(
                "max_seeds ({max_seeds}) is smaller than batch ({})",
                spec.batch
            ));
        }
        if max_seeds > seeds {
            return bad(format!(
                "max_seeds ({max_seeds}) is more than the {seeds} seeds of sweep.seeds; widen \
                 sweep.seeds"
            ));
        }
        if let Some(p) = spec.decide {
            if !(p > 0.0 && p < 1.0) {
                return bad(format!("decide must be a rate in (0, 1), got {}", Num(p)));
            }
        }
        if spec.half_width.is_none() && spec.decide.is_none() && laws < 2 {
            return bad(
                "give half_width or decide (with two or more laws, the paired test alone can \
                 stop a cell)"
                    .into(),
            );
        }
        Ok(Adaptive {
            half_width: spec.half_width,
            confidence: spec.confidence,
            batch: spec.batch,
            max_seeds,
            decide: spec.decide,
        })
    }
}

/// A group of runs: (cell, N, controller).
pub type Group = (usize, usize, Law);

/// One run of a sweep.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, Hash)]
pub struct Task {
    /// The cell of `[sweep.vary]` (0 without it; then not written, so records of sweeps
    /// without `vary` read as before).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub cell: usize,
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
    pub methods: BTreeMap<Law, MethodChoice>,
    /// The varied keys (none: not written).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub vary: Vec<Varied>,
    /// End time.
    pub t_max: f64,
    /// Stop radius.
    pub stop_radius: f64,
    /// The base experiment, as resolved TOML.
    pub experiment: String,
    /// Each law's identity (name, version, parameter values), in the order of `controllers`:
    /// records are resumed or merged only with the laws that made them. Absent from folders
    /// written before sweeps recorded it.
    #[serde(default)]
    pub laws: Vec<LawIdentity>,
    /// `[sweep.adaptive]` (a fixed sweep: not written).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub adaptive: Option<Adaptive>,
}

fn bad<T>(msg: impl Into<String>) -> Result<T, ConfigError> {
    Err(ConfigError::new(msg.into()))
}

fn is_zero(v: &usize) -> bool {
    *v == 0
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
        let (mut spec, mut table) = source.spec(&overrides)?;
        let Some(sweep) = &spec.sweep else {
            return bad(format!(
                "{}: no [sweep] section; this is not a sweep file",
                source.origin
            ));
        };
        varied(&sweep.vary, !sweep.methods.is_empty())?;
        // A key varied from the command line over a file that sets it: the command line wins,
        // as any --set does (`--set 'sweep.vary={"model.K1"=[2,3]}'` on the Fig. 2 campaign).
        let file = parse_table(&source.text, &source.origin)?;
        let in_file_vary = |key: &str| {
            keys::lookup(&file, "sweep.vary")
                .and_then(|v| v.as_table())
                .is_some_and(|t| t.contains_key(key))
        };
        let mut dropped = false;
        let set_here = |key: &str| {
            let parts: Vec<&str> = key.split('.').collect();
            overrides
                .iter()
                .any(|o| parts.starts_with(&o.path.iter().map(String::as_str).collect::<Vec<_>>()))
        };
        for key in sweep.vary.keys() {
            let set_by_file = keys::lookup(&file, key).is_some() && !set_here(key);
            if !in_file_vary(key) && set_by_file {
                keys::remove(&mut table, key);
                dropped = true;
            }
        }
        if dropped {
            spec = spec_from_table(table.clone(), &source.origin)?;
        }
        let sweep = spec.sweep.as_ref().expect("checked above");
        // A key both varied and set elsewhere in the same place would be ambiguous: which
        // value is the base?
        for key in sweep.vary.keys() {
            if let Some(v) = keys::lookup(&table, key) {
                let (section, name) = key.split_once('.').unwrap_or(("", key));
                return bad(format!(
                    "sweep.vary: {key} is also set in [{section}] ({name} = {v}); a varied key \
                     takes its values from [sweep.vary] only"
                ));
            }
        }
        // The base is resolved with its own law; where that law refuses it and the sweep does
        // not run it (a team of M ≠ K under the default lyapunov, swept with the baseline),
        // with the sweep's first law, which its tasks run.
        let first = sweep
            .controllers
            .first()
            .filter(|_| !sweep.controllers.contains(&spec.controller.law))
            .cloned();
        let base = match Experiment::resolve(spec.clone(), &source.stem, &source.base_dir) {
            Ok(base) => base,
            Err(e) => {
                let Some(law) = first else { return Err(e) };
                spec.controller.law = law;
                Experiment::resolve(spec, &source.stem, &source.base_dir).map_err(|_| e)?
            }
        };
        Ok(SweepDef::new(base)?.with_key_notes(&table))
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
        // The range, expanded once the number of runs is known to be within the limit.
        let (first, last) = match sweep.seeds.as_slice() {
            [a, b] if b >= a => (*a, *b),
            other => {
                return bad(format!(
                    "sweep.seeds must be [first, last] with 0 ≤ first ≤ last, got {other:?}"
                ))
            }
        };
        let grid = sweep.grid;
        if !(grid.is_finite() && grid > 0.0 && grid <= base.t_max) {
            return bad(format!(
                "sweep.grid must be in (0, run.t_max = {}], got {}",
                Num(base.t_max),
                Num(grid)
            ));
        }
        // A law the sweep does not run may keep its method entry (a preset narrowed by
        // --set sweep.controllers): it is not used.
        let controllers = dedup(sweep.controllers);
        let methods: BTreeMap<Law, MethodChoice> = sweep
            .methods
            .into_iter()
            .filter(|(law, _)| controllers.contains(law))
            .collect();
        let vary = varied(&sweep.vary, !methods.is_empty())?;
        let sizes = dedup(sizes);
        let adaptive = sweep
            .adaptive
            .as_ref()
            .map(|a| Adaptive::new(a, (last - first).saturating_add(1), controllers.len()))
            .transpose()?;
        // An adaptive sweep runs at most max_seeds of the range per cell.
        let last = adaptive.map_or(last, |a| first + a.max_seeds - 1);
        let runs = [cell_count(&vary), sizes.len(), controllers.len()]
            .iter()
            .fold((last - first).saturating_add(1), |p, &k| {
                p.saturating_mul(k as u64)
            });
        check_runs("the sweep (cells × sizes × laws × seeds)", runs)?;
        let seeds: Vec<u64> = (first..=last).collect();
        let cells = if vary.is_empty() {
            vec![base.clone()]
        } else {
            let law = (!controllers.contains(&base.law)).then(|| &controllers[0]);
            cell_experiments(&base, &vary, law)?
        };
        let def = SweepDef {
            name: base.name.clone(),
            sizes,
            controllers,
            seeds,
            grid,
            methods,
            vary,
            base,
            cells,
            adaptive,
            notes: Vec::new(),
        };
        let notes = def.task_notes()?;
        Ok(SweepDef { notes, ..def })
    }

    /// Every task checked as an experiment (the first seed of each cell, size and law) and
    /// what they warn of, once per warning, with where it holds unless it holds everywhere.
    fn task_notes(&self) -> Result<Vec<String>, ConfigError> {
        let mut notes: Vec<(String, Vec<String>)> = Vec::new();
        let kinds = self.cells.len() * self.sizes.len() * self.controllers.len();
        for cell in 0..self.cells.len() {
            for &n_sheep in &self.sizes {
                for controller in &self.controllers {
                    let e = self
                        .experiment(&Task {
                            cell,
                            n_sheep,
                            controller: controller.clone(),
                            seed: self.seeds[0],
                        })
                        .map_err(|e| self.in_cell(cell, e))?;
                    let place = self.place(cell, n_sheep, controller);
                    for w in e.run_warnings().map_err(|e| self.in_cell(cell, e))? {
                        match notes.iter_mut().find(|(m, _)| *m == w) {
                            Some((_, at)) => at.push(place.clone()),
                            None => notes.push((w, vec![place.clone()])),
                        }
                    }
                }
            }
        }
        Ok(notes
            .into_iter()
            .map(|(w, at)| {
                if at.len() == kinds {
                    return w;
                }
                let shown: Vec<&str> = at.iter().take(3).map(String::as_str).collect();
                let more = at.len().saturating_sub(shown.len());
                format!(
                    "{w} (in {}{})",
                    shown.join("; "),
                    if more > 0 {
                        format!("; and {more} more")
                    } else {
                        String::new()
                    }
                )
            })
            .collect())
    }

    /// Where a warning of one (cell, size, law) holds, for a reader: `scenario.n_targets = 2,
    /// N = 20, farthest` (the parts the sweep varies).
    fn place(&self, cell: usize, n_sheep: usize, law: &Law) -> String {
        let mut parts: Vec<String> = Vec::new();
        if !self.vary.is_empty() {
            parts.push(cell_label(&self.vary, cell));
        }
        if self.sizes.len() > 1 {
            parts.push(format!("N = {n_sheep}"));
        }
        if self.controllers.len() > 1 {
            parts.push(law.to_string());
        }
        parts.join(", ")
    }

    /// The warnings of its experiments ([`SweepDef::new`]) and, given the file's table, of
    /// the keys it sets that no law of the sweep uses.
    fn with_key_notes(mut self, table: &toml::Table) -> Self {
        let mut unused: Option<Vec<String>> = None;
        for law in &self.controllers {
            let mut spec = self.base.spec.clone();
            spec.controller.law = law.clone();
            let mine = crate::config::keys::unused(table, &spec);
            unused = Some(match unused {
                None => mine,
                Some(before) => before.into_iter().filter(|w| mine.contains(w)).collect(),
            });
        }
        self.notes.extend(unused.unwrap_or_default());
        self
    }

    /// What its experiments warn of (see the field).
    pub(super) fn notes(&self) -> &[String] {
        &self.notes
    }

    /// An error of a cell's experiment, prefixed with the cell's values.
    fn in_cell(&self, cell: usize, e: ConfigError) -> ConfigError {
        if self.vary.is_empty() {
            return e;
        }
        let values: Vec<String> = cell_values(&self.vary, cell)
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        ConfigError::new(format!(
            "sweep.vary cell {}: {}",
            values.join(", "),
            e.message
        ))
    }

    /// Number of cells (1 without `[sweep.vary]`).
    pub fn cell_count(&self) -> usize {
        self.cells.len()
    }

    /// Every task, in the fixed order (cell, size, controller, seed).
    pub fn tasks(&self) -> Vec<Task> {
        tasks(
            self.cells.len(),
            &self.sizes,
            &self.controllers,
            &self.seeds,
        )
    }

    /// The method a law runs with: its `[sweep.methods]` entry, else the base's
    /// `integrator.method` (`auto` chooses again for each task's N).
    pub fn method(&self, law: &Law) -> MethodChoice {
        self.methods
            .get(law)
            .copied()
            .unwrap_or(self.base.spec.integrator.method)
    }

    /// The experiment of one task: the base with N, seed and law set, the shepherd dynamics
    /// chosen for the law (`auto`), and samples on the aggregation grid.
    pub fn experiment(&self, task: &Task) -> Result<Experiment, ConfigError> {
        let method = self.method(&task.controller);
        let base = self
            .cells
            .get(task.cell)
            .ok_or_else(|| ConfigError::new(format!("the sweep has no cell {}", task.cell)))?;
        base.with(|s| {
            s.name = Some(if self.vary.is_empty() {
                format!(
                    "{}-N{}-{}-s{}",
                    self.name, task.n_sheep, task.controller, task.seed
                )
            } else {
                format!(
                    "{}-c{}-N{}-{}-s{}",
                    self.name, task.cell, task.n_sheep, task.controller, task.seed
                )
            });
            s.scenario.n_sheep = task.n_sheep as u64;
            s.scenario.seed = task.seed;
            s.controller.law = task.controller.clone();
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
            vary: self.vary.clone(),
            t_max: self.base.t_max,
            stop_radius: self.base.stop_radius,
            experiment: self.base.to_commented_toml(),
            laws: self
                .controllers
                .iter()
                .map(|law| {
                    // The law's parameter values as this sweep's runs of it get them.
                    let values = self
                        .base
                        .with(|s| s.controller.law = law.clone())
                        .map(|e| e.law_params)
                        .unwrap_or_default();
                    LawIdentity::of(law.law().as_ref(), &values)
                })
                .collect(),
            adaptive: self.adaptive,
        }
    }
}

impl Manifest {
    /// Every task of the sweep, in the fixed order (cell, size, controller, seed).
    pub fn tasks(&self) -> Vec<Task> {
        tasks(
            cell_count(&self.vary),
            &self.sizes,
            &self.controllers,
            &self.seeds,
        )
    }

    /// Whether `other` describes the same sweep: every field equal, the experiment compared by
    /// its values ([`crate::config::spec_values`]: its comments, which say what each key
    /// means, may be worded differently by another version of this program, and keys added
    /// since take their defaults, so a folder written by it stays resumable).
    pub fn same_sweep(&self, other: &Manifest) -> bool {
        // Compared by the values the text stands for (a key added since at its default).
        let values = crate::config::spec_values;
        // The laws' identities are compared apart (`law_mismatch`), to say which law differs.
        let strip = |m: &Manifest| Manifest {
            experiment: String::new(),
            laws: Vec::new(),
            ..m.clone()
        };
        strip(self) == strip(other)
            && (self.experiment == other.experiment
                || values(&self.experiment).is_some_and(|a| Some(a) == values(&other.experiment)))
    }

    /// Why this folder's records are not runs of the laws of `now` (the same sweep otherwise):
    /// the law whose identity differs, with both ([`identity_mismatch`]); `None` if they are.
    pub fn law_mismatch(&self, now: &Manifest) -> Option<String> {
        identity_mismatch(&self.laws, &now.laws)
    }

    /// The name of the success rates' interval, as tables and figures say it: `Wilson 95 %`
    /// (fixed n), or an adaptive sweep's `confidence sequence 95 %` (valid at every look).
    pub fn interval_name(&self) -> String {
        match &self.adaptive {
            None => "Wilson 95 %".into(),
            Some(a) => format!("confidence sequence {} %", Num(100.0 * a.confidence)),
        }
    }

    /// Where `law` stands in the sweep's list of controllers (0 for the first): figures draw
    /// the first law solid and the others dashed and lighter.
    pub fn law_rank(&self, law: &Law) -> usize {
        self.controllers.iter().position(|l| l == law).unwrap_or(0)
    }
}

fn tasks(cells: usize, sizes: &[usize], controllers: &[Law], seeds: &[u64]) -> Vec<Task> {
    let mut out = Vec::new();
    for cell in 0..cells {
        for &n_sheep in sizes {
            for controller in controllers {
                for &seed in seeds {
                    out.push(Task {
                        cell,
                        n_sheep,
                        controller: controller.clone(),
                        seed,
                    });
                }
            }
        }
    }
    out
}

/// `[sweep.vary]` checked: known keys that a run takes as parameters, each with a non-empty
/// list of distinct values.
fn varied(table: &toml::Table, per_law_methods: bool) -> Result<Vec<Varied>, ConfigError> {
    let mut out = Vec::new();
    for (key, values) in table {
        if !keys::is_key(key) {
            return Err(keys::unknown_key("sweep.vary", key));
        }
        if let Some((_, why)) = NOT_VARIABLE.iter().find(|(k, _)| k == key) {
            return bad(format!("sweep.vary: {key} cannot be varied: {why}"));
        }
        if key.starts_with("sweep.") || key.starts_with("output.") {
            return bad(format!(
                "sweep.vary: {key} cannot be varied: it is not a parameter of a run"
            ));
        }
        if key == "integrator.method" && per_law_methods {
            return bad(
                "sweep.vary: integrator.method cannot be varied while [sweep.methods] sets it \
                 per law",
            );
        }
        let Some(list) = values.as_array() else {
            return bad(format!(
                "sweep.vary: {key} must be a list of values, e.g. [1.5, 2], got {values}"
            ));
        };
        if list.is_empty() {
            return bad(format!("sweep.vary: {key} has no values"));
        }
        let text: Vec<String> = list.iter().map(toml_text).collect();
        if let Some(d) = text
            .iter()
            .enumerate()
            .find(|(i, v)| text[..*i].contains(v))
        {
            return bad(format!("sweep.vary: {key} lists {} twice", d.1));
        }
        out.push(Varied {
            key: key.clone(),
            values: text,
        });
    }
    Ok(out)
}

/// A value as TOML text (floats in their shortest exact form).
fn toml_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => format!("{f:?}"),
        other => other.to_string(),
    }
}

/// The base experiment with each cell's values set, each value checked on its own first
/// (so a value of the wrong type is named with its key). A cell is resolved with the base's
/// law if the sweep runs it, else with the sweep's first law (`law`): the tasks run the
/// sweep's laws, so a base law that refuses a cell (lyapunov, a team of M ≠ K) must not.
fn cell_experiments(
    base: &Experiment,
    vary: &[Varied],
    law: Option<&Law>,
) -> Result<Vec<Experiment>, ConfigError> {
    let build = |values: &[(&str, &str)]| -> Result<Experiment, ConfigError> {
        let mut sets: Vec<String> = law
            .map(|l| format!("controller.law={:?}", l.as_str()))
            .into_iter()
            .collect();
        sets.extend(values.iter().map(|(k, v)| format!("{k}={v}")));
        base.with_sets(&sets, "sweep.vary")
    };
    for v in vary {
        for value in &v.values {
            build(&[(&v.key, value)]).map_err(|e| {
                ConfigError::new(format!(
                    "sweep.vary: {} = {value}: {}",
                    v.key,
                    e.message.trim_start_matches("sweep.vary: ")
                ))
            })?;
        }
    }
    (0..cell_count(vary))
        .map(|c| build(&cell_values(vary, c)))
        .collect()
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
    /// Why the last invocation stopped early, when a run's law failed (it raised or
    /// panicked): the run and the failure, with the exception's type and message. That run
    /// has no record; running the sweep again runs it again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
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

/// `N=50 lyapunov seed 7`, with the cell's values first when the sweep varies keys.
pub fn describe_task(manifest: &Manifest, t: &Task) -> String {
    describe_in(&manifest.vary, t)
}

fn describe_in(vary: &[Varied], t: &Task) -> String {
    let cell = if vary.is_empty() {
        String::new()
    } else {
        format!("{} ", cell_label(vary, t.cell))
    };
    format!("{cell}N={} {} seed {}", t.n_sheep, t.controller, t.seed)
}

impl SweepDef {
    /// What to warn of before running: varied keys that a controller of the sweep ignores
    /// (its cells would repeat the same runs), and what its experiments warn of, each once
    /// with the cells it concerns ([`SweepDef::new`]).
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        for v in &self.vary {
            for law in &self.controllers {
                let mut spec = self.base.spec.clone();
                spec.controller.law = law.clone();
                if let Some(by) = crate::config::keys::applies_only_to(&spec, &v.key) {
                    w.push(format!(
                        "sweep.vary: {} applies only to {by}; the {law} cells repeat the same runs",
                        v.key
                    ));
                }
            }
        }
        w.extend(self.notes().iter().cloned());
        w
    }

    /// The folder a sweep writes into unless given one: `<output.dir>/<name>`.
    pub fn default_out(&self) -> PathBuf {
        self.base.out_dir.join(&self.name)
    }

    /// The line a sweep starts with: what it runs, how much of it is left, where it goes.
    pub fn banner(&self, shard: (usize, usize), todo: usize, jobs: usize, out: &Path) -> String {
        // The threads that will work: no more than runs to do.
        let jobs = jobs.min(todo).max(1);
        let laws: Vec<&str> = self.controllers.iter().map(|l| l.as_str()).collect();
        let cells = if self.vary.is_empty() {
            String::new()
        } else {
            let keys: Vec<String> = self
                .vary
                .iter()
                .map(|v| format!("{} ({})", v.key, v.values.len()))
                .collect();
            format!("{} cells of {} × ", self.cell_count(), keys.join(" × "))
        };
        format!(
            "shepherd sweep {}: {cells}N ∈ {:?}, {:?}, seeds {}–{}: {} runs{}, {todo} to do{}, \
             {jobs} thread{}, into {}",
            self.name,
            self.sizes,
            laws,
            self.seeds[0],
            self.seeds[self.seeds.len() - 1],
            self.tasks().len(),
            match (&self.adaptive, shard.1 > 1) {
                (Some(a), _) => format!(" at most (adaptive, {} seeds a look)", a.batch),
                (None, true) => format!(" (shard {}/{})", shard.0, shard.1),
                (None, false) => String::new(),
            },
            if self.adaptive.is_some() {
                " in the first round"
            } else {
                ""
            },
            if jobs == 1 { "" } else { "s" },
            out.display()
        )
    }

    /// One task for messages ([`describe_task`]).
    pub fn describe(&self, t: &Task) -> String {
        describe_in(&self.vary, t)
    }

    /// The sweep a manifest was written by (its experiment is stored in it), for re-running
    /// its tasks after a merge.
    pub fn from_manifest(m: &Manifest) -> Result<SweepDef, Error> {
        let source = Source {
            text: m.experiment.clone(),
            origin: "the sweep's manifest".into(),
            stem: m.name.clone(),
            base_dir: PathBuf::from("."),
        };
        let (spec, _) = source.spec(&[])?;
        let def = SweepDef::new(Experiment::resolve(spec, &m.name, &source.base_dir)?)?;
        if !def.manifest().same_sweep(m) {
            return Err(Error::study(
                "the sweep cannot be rebuilt from its manifest (written by another version?)",
            ));
        }
        Ok(def)
    }
}
