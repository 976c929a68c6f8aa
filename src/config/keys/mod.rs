//! Every key of an experiment file, once: its path, what it means, and when it applies. The
//! `shepherd config` listing is printed from this table (values from the experiment,
//! defaults from the sections' `Default`), the "does not apply" warnings come from it, and a
//! test checks it against the sections, so a key cannot be added without being documented.
//! The parameters of the control laws (`controller.<key>` besides `law`) are not in the table:
//! each law declares its own ([`crate::control::ControlLaw::params`]), and the functions
//! here list them from the registry beside the table's keys.

use toml::{Table, Value};

use super::spec::{ExperimentSpec, PlacementKind};
use super::Experiment;

mod render;

use crate::control;
use crate::error::ConfigError;
use crate::integrate::MethodChoice;
pub use render::{reference, render, starter};

/// When a key applies, and how to say so when it does not.
#[derive(Clone, Copy)]
pub struct Applies {
    /// Whether the key is used by this experiment.
    pub when: fn(&ExperimentSpec) -> bool,
    /// Who uses it, e.g. "the farthest baseline".
    pub by: &'static str,
}

/// One key of an experiment file.
#[derive(Clone, Copy)]
pub struct Key {
    /// `section.key` (or `name`).
    pub path: &'static str,
    /// What it means (equation labels are the paper's).
    pub doc: &'static str,
    /// `None`: always applies.
    pub applies: Option<Applies>,
    /// For keys whose value is derived when not given: the derived value and how.
    pub derived: Option<Derived>,
}

/// A value derived from others when not given, and how.
#[derive(Clone, Copy)]
pub struct Derived {
    /// The value in an experiment.
    pub value: fn(&Experiment) -> Value,
    /// How it is derived, e.g. "m_b / M_b".
    pub how: &'static str,
}

const fn key(path: &'static str, doc: &'static str) -> Key {
    Key {
        path,
        doc,
        applies: None,
        derived: None,
    }
}

const fn only(mut k: Key, when: fn(&ExperimentSpec) -> bool, by: &'static str) -> Key {
    k.applies = Some(Applies { when, by });
    k
}

const fn derived(mut k: Key, value: fn(&Experiment) -> Value, how: &'static str) -> Key {
    k.derived = Some(Derived { value, how });
    k
}

fn fixed_step(s: &ExperimentSpec) -> bool {
    // `auto` under noise is euler_maruyama, at integrator.dt.
    s.integrator.method.is_fixed_step() || (s.integrator.method == MethodChoice::Auto && noisy(s))
}
fn adaptive(s: &ExperimentSpec) -> bool {
    !fixed_step(s)
}
fn bounded_step(s: &ExperimentSpec) -> bool {
    s.integrator.method.takes_h_max()
}
fn dormand_prince(s: &ExperimentSpec) -> bool {
    s.integrator.method.has_stiffness_check()
}
/// The placement a scenario uses: csv if a file is given and none is named.
pub(crate) fn placement(s: &ExperimentSpec) -> PlacementKind {
    s.scenario.placement.unwrap_or(if s.scenario.csv.is_some() {
        PlacementKind::Csv
    } else {
        PlacementKind::Random
    })
}
/// Whether the model has noise (σ or σ_y above 0).
pub(crate) fn noisy(s: &ExperimentSpec) -> bool {
    crate::model::Noise::adds(
        s.model.noise.unwrap_or(0.0),
        s.model.shepherd_noise.unwrap_or(0.0),
    )
}
fn random(s: &ExperimentSpec) -> bool {
    placement(s) == PlacementKind::Random
}
fn csv(s: &ExperimentSpec) -> bool {
    placement(s) == PlacementKind::Csv
}

/// The sections, in file order, with what each holds.
pub const SECTIONS: &[(&str, &str)] = &[
    (
        "model",
        "Section II; any two of m_b, M_b, l_b fix the third (eq. MB=)",
    ),
    (
        "controller",
        "the law and its own parameters: lyapunov (eq. uy), lyapunov_sampled, farthest, farthest_assigned, arc, lyapunov_arc, farthest_sectors, or a registered one",
    ),
    ("shepherd", "how the shepherd's ẏ = u_y is integrated"),
    ("scenario", "the initial state"),
    ("integrator", "the method and its settings"),
    ("run", "the time span and the stopping rules"),
    ("output", "the files `shepherd run` writes"),
    (
        "sweep",
        "`shepherd sweep`: varied keys × N × controllers × seeds, each run to t_max",
    ),
];

/// Every key, in file order.
pub const KEYS: &[Key] = &[
    key(
        "name",
        "output files are named after it (default: the file's stem)",
    ),
    key("model.m_a", "attraction gain, φ_a(x) = −m_a·x (eq. phia)"),
    key("model.m_b", "far repulsion m_b·x/|x|² (eq. phi_b_bounded)"),
    key("model.M_b", "near repulsion bound M_b·x/|x| inside ℓ_b"),
    derived(
        key("model.l_b", "repulsion switching radius ℓ_b"),
        |e| Value::Float(e.model.l_b),
        "m_b / M_b",
    ),
    key("model.gamma1", "shepherd far gain γ1 (eq. fyi)"),
    key("model.l_y", "shepherd near-field radius ℓ_y (eq. fyi)"),
    derived(
        key("model.gamma2", "shepherd near gain γ2"),
        |e| Value::Float(e.model.gamma2),
        "γ1·e^(1/ℓ_y), eq. gamma_epsilon",
    ),
    key(
        "model.K1",
        "desired shepherd position y_d = K1·x_T (eq. ey)",
    ),
    key(
        "model.noise",
        "σ of additive noise on every sheep, dx_i = f_i dt + σ dW_i (D = σ²/2; default none: the paper's deterministic model); needs an SDE method (euler_maruyama, or auto)",
    ),
    key(
        "model.shepherd_noise",
        "σ_y of additive noise on every shepherd, dy_j = u_j dt + σ_y dB_j (default none)",
    ),
    key(
        "controller.law",
        "lyapunov (eq. uy) | farthest (Tsunoda et al. 2018) | farthest_assigned (the baseline, the targets shared out) | arc (a team on an arc behind each target, after Pierson & Schwager 2018) | lyapunov_arc (eq. uy for shepherd 0, the arc for the others) | farthest_sectors (the baseline, a sector behind the target each) | lyapunov_sampled (eq. uy for a sample period) | a law a program registered",
    ),
    key(
        "controller.sample_period",
        "sampled-data control: u computed at t_k = k·T and held (default none: continuous)",
    ),
    key(
        "shepherd.dynamics",
        "auto (ideal_sliding for a law with a sliding surface, e.g. lyapunov; raw otherwise) | raw | ideal_sliding",
    ),
    key(
        "shepherd.sliding_tol",
        "|e_y| at which ideal sliding starts",
    ),
    key("scenario.placement", "random | csv"),
    only(
        key("scenario.n_sheep", "number of sheep N"),
        random,
        "a random placement",
    ),
    only(
        key("scenario.seed", "PCG64 seed of the placement"),
        random,
        "a random placement",
    ),
    only(
        key("scenario.side", "sheep uniform in [0, side]²"),
        random,
        "a random placement",
    ),
    only(
        key("scenario.min_separation", "no two sheep closer at t = 0"),
        random,
        "a random placement",
    ),
    only(
        key("scenario.target_start", "x_T(0)"),
        random,
        "a random placement",
    ),
    only(
        key(
            "scenario.csv",
            "positions file: header x,y, one sheep per row",
        ),
        csv,
        "a CSV placement",
    ),
    key("scenario.target", "index of the target sheep T"),
    key("scenario.shepherd_start", "y(0)"),
    only(
        key(
            "scenario.random_target_start",
            "true: the targets start where the placement puts any sheep (seeded), not at target_start",
        ),
        random,
        "a random placement",
    ),
    key(
        "scenario.random_shepherd_start",
        "true: every shepherd starts on the square's far edges (x = side or y = side, seeded), not at shepherd_start",
    ),
    key(
        "scenario.settle",
        "seconds the placed swarm relaxes without the shepherds before t = 0 (0: none; the placed swarm contracts in the first 0.05 s)",
    ),
    key(
        "scenario.n_shepherds",
        "number of shepherds M; every sheep feels the sum of their repulsions (a team from 2)",
    ),
    key(
        "scenario.n_targets",
        "number of targets K; the run stops when every target is within stop_radius of its goal",
    ),
    key(
        "scenario.shepherd_starts",
        "every shepherd's start, M points (default: the first at shepherd_start, the others seeded on the square's far edges)",
    ),
    key(
        "scenario.targets",
        "the target sheep's indices, K distinct (default: target, target + 1, …)",
    ),
    only(
        key(
            "scenario.target_starts",
            "every target's start, K points (default: the first at target_start, the others placed as any sheep)",
        ),
        random,
        "a random placement",
    ),
    key(
        "scenario.goals",
        "every target's goal, K points (default: all at the origin)",
    ),
    key(
        "scenario.goal_circle",
        "the K goals evenly on the circle of this radius about the origin, the first at (r, 0): a layout for any K, in place of goals",
    ),
    key(
        "scenario.goal_line",
        "the K goals on the x axis this far apart, centred on the origin: a layout for any K, in place of goals",
    ),
    only(
        key(
            "scenario.noise_seed",
            "seed of the Brownian path (default: scenario.seed; its own stream, independent of the placement's)",
        ),
        noisy,
        "a noisy model (model.noise or model.shepherd_noise > 0)",
    ),
    only(
        key(
            "scenario.noise_resolution",
            "the Brownian path's finest interval: one path for every method and step, linear below it; a step spans at least ten (default 1e-5)",
        ),
        noisy,
        "a noisy model (model.noise or model.shepherd_noise > 0)",
    ),
    key("integrator.method", MethodChoice::NAMES),
    only(
        key("integrator.dt", "fixed step; stable below about 2/(m_a N)"),
        fixed_step,
        "euler, rk4 and euler_maruyama",
    ),
    only(
        key("integrator.rtol", "relative tolerance"),
        adaptive,
        "the adaptive methods",
    ),
    only(
        key("integrator.atol", "absolute tolerance"),
        adaptive,
        "the adaptive methods",
    ),
    only(
        key(
            "integrator.h_max",
            "largest step; 0: dopri5 and dop853 bounded by the output interval, rkc by its accuracy only (it samples from its interpolant)",
        ),
        bounded_step,
        "dopri5, dop853 and rkc",
    ),
    only(
        key(
            "integrator.stiffness_check",
            "true: abort when ode_solvers' stiffness test fires",
        ),
        dormand_prince,
        "dopri5 and dop853",
    ),
    key("integrator.max_steps", "accepted-step limit, 0 = none"),
    key(
        "integrator.force",
        "run an explicit method whose stability limit needs more steps than the default max_steps (refused otherwise)",
    ),
    key("run.t_max", "end of the time span"),
    key("run.stop_radius", "stop when |x_T| < stop_radius"),
    key(
        "run.output_interval",
        "samples every this much simulated time",
    ),
    key(
        "run.collision_distance",
        "a collision: two sheep closer than this",
    ),
    key(
        "run.max_wall",
        "wall-clock budget in seconds (default none); past it the run ends as wall_limit",
    ),
    key(
        "run.threads",
        "threads of one run's RHS from 512 sheep on (default: every core; at most 8 are used, 16 from 8 192 sheep; same results on any number); studies keep one per run",
    ),
    key("output.dir", "the output folder"),
    key("output.csv", "write <dir>/<name>.csv (one row per sample)"),
    key("output.rrd", "write <dir>/<name>.rrd (Rerun)"),
    key("output.mcap", "write <dir>/<name>.mcap (Foxglove)"),
    key(
        "output.csv_sheep",
        "the CSV holds every sheep's position too (sheep_i_x, sheep_i_y; default false)",
    ),
    key("sweep.n_sheep", "swarm sizes (default: scenario.n_sheep)"),
    key("sweep.controllers", "laws, each run on every size and seed"),
    key("sweep.seeds", "[first, last] placement seeds, inclusive"),
    key("sweep.grid", "aggregation grid spacing of |x_T(t)|"),
    key(
        "sweep.methods",
        "integrator per law, e.g. { farthest = \"rkc\" } (\"auto\": chosen for each size); others take integrator.method",
    ),
    key(
        "sweep.vary",
        "experiment keys to vary, e.g. { \"model.K1\" = [1.5, 2] }; cells are their product",
    ),
    key(
        "sweep.adaptive",
        "add seeds per cell in batches until the answer is known: { half_width = 0.1, confidence = 0.95, batch = 10, max_seeds = 1000, decide = 0.5 } (any of them; studies guide, \"Adaptive sweeps\")",
    ),
];

/// The key with this path, if any.
pub fn find(path: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.path == path)
}

/// The laws that declare parameter `key` (`controller.<key>`), by name.
/// The key of eq. `ey`'s K1, which only the laws that steer to y_d = K1·x_T use
/// ([`control::ControlLaw::uses_k1`]).
const K1: &str = "model.K1";

/// The registered laws that steer to y_d = K1·x_T.
fn k1_laws() -> Vec<String> {
    control::laws()
        .iter()
        .filter(|l| l.uses_k1())
        .map(|l| l.name().to_string())
        .collect()
}

fn laws_with_param(key: &str) -> Vec<String> {
    control::laws()
        .iter()
        .filter(|l| l.params().iter().any(|p| p.key == key))
        .map(|l| l.name().to_string())
        .collect()
}

/// Whether `path` is a key of an experiment file: one of the table's, or a parameter of a
/// registered law.
pub fn is_key(path: &str) -> bool {
    find(path).is_some()
        || path
            .strip_prefix("controller.")
            .is_some_and(|k| !laws_with_param(k).is_empty())
}

/// `{context}: unknown key {key}`, with the keys of its section (or the form of a key) to
/// choose from.
pub fn unknown_key(context: &str, key: &str) -> ConfigError {
    let section = key.split('.').next().unwrap_or("");
    let all = paths();
    let near: Vec<&String> = all
        .iter()
        .filter(|p| p.split('.').next() == Some(section) && !p.starts_with("sweep."))
        .collect();
    let guess = super::source::nearest(key, all.iter().map(String::as_str))
        .map_or(String::new(), |n| format!(" (did you mean {n}?)"));
    ConfigError::at(
        key,
        format!(
            "{context}: unknown key {key}{guess}{}",
            if near.is_empty() {
                " (keys are section.key, e.g. \"model.K1\")".to_string()
            } else {
                format!(
                    " (keys of [{section}]: {})",
                    near.iter()
                        .map(|s| s.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        ),
    )
}

/// Every key path: the table's, then the registered laws' parameters.
pub fn paths() -> Vec<String> {
    let mut out: Vec<String> = KEYS.iter().map(|k| k.path.to_string()).collect();
    for l in control::laws() {
        for p in l.params() {
            let path = format!("controller.{}", p.key);
            if !out.contains(&path) {
                out.push(path);
            }
        }
    }
    out
}

/// The value at a dotted `path` of a table.
pub fn lookup<'t>(table: &'t Table, path: &str) -> Option<&'t Value> {
    let mut parts = path.split('.');
    let mut v = table.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
}

/// Removes the value at the dotted `path` from `table`, if there is one.
pub fn remove(table: &mut Table, path: &str) -> Option<Value> {
    let (parents, last) = match path.rsplit_once('.') {
        Some((p, l)) => (Some(p), l),
        None => (None, path),
    };
    let mut t = table;
    for p in parents.into_iter().flat_map(|p| p.split('.')) {
        t = t.get_mut(p)?.as_table_mut()?;
    }
    t.remove(last)
}

/// A value as TOML, floats in their shortest exact form (`1e-9`, not `0.000000001`).
fn show(v: &Value) -> String {
    match v {
        Value::Float(f) if f.is_nan() => "nan".into(),
        Value::Float(f) if f.is_infinite() => if *f > 0.0 { "inf" } else { "-inf" }.into(),
        Value::Float(f) => format!("{f:?}"),
        Value::Array(a) => format!("[{}]", a.iter().map(show).collect::<Vec<_>>().join(", ")),
        Value::Table(t) => format!(
            "{{ {} }}",
            t.iter()
                .map(|(k, v)| {
                    // A key with a dot (`"model.K1"` in [sweep.vary]) must stay quoted, or it
                    // would read back as a nested table.
                    let bare = !k.is_empty()
                        && k.chars()
                            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                    let k = if bare {
                        k.clone()
                    } else {
                        Value::String(k.clone()).to_string()
                    };
                    format!("{k} = {}", show(v))
                })
                .collect::<Vec<_>>()
                .join(", ")
        ),
        other => other.to_string(),
    }
}

/// Warnings for keys given in `table` that `spec` does not use.
pub fn unused(table: &Table, spec: &ExperimentSpec) -> Vec<String> {
    let params = spec
        .controller
        .params
        .keys()
        .map(|k| format!("controller.{k}"));
    KEYS.iter()
        .map(|k| k.path.to_string())
        .filter(|path| lookup(table, path).is_some())
        .chain(params)
        .filter_map(|path| {
            let by = applies_only_to(spec, &path)?;
            Some(format!("{path} applies only to {by} and is ignored"))
        })
        .collect()
}

/// Who uses key `path` if `spec` does not ("euler and rk4", "the farthest law"); `None` if
/// the key applies to `spec` (or is not a key). One answer for the table's keys and the laws'
/// parameters, for the load-time warnings and the sweep's.
pub fn applies_only_to(spec: &ExperimentSpec, path: &str) -> Option<String> {
    if path == K1 && !spec.controller.law.law().uses_k1() {
        // Not the table's `applies`: a key that does not apply is rendered at its default,
        // which would change what a baseline's experiment hashes to.
        return Some(format!(
            "the laws that steer to y_d = K1·x_T ({})",
            k1_laws().join(", ")
        ));
    }
    if let Some(k) = find(path) {
        let a = k.applies?;
        return (!(a.when)(spec)).then(|| a.by.to_string());
    }
    let key = path.strip_prefix("controller.")?;
    let own = spec
        .controller
        .law
        .law()
        .params()
        .iter()
        .any(|p| p.key == key);
    let by = laws_with_param(key);
    let laws = if by.len() > 1 { "laws" } else { "law" };
    (!own && !by.is_empty()).then(|| format!("the {} {laws}", by.join(", ")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::spec::SweepSpec;
    use crate::model::ModelSpec;

    /// A spec with every optional key given, so that it serialises every key.
    fn full() -> ExperimentSpec {
        let mut s = ExperimentSpec {
            name: Some("x".into()),
            model: ModelSpec {
                m_a: Some(1.0),
                m_b: Some(1.0),
                big_m_b: Some(1.0),
                l_b: Some(1.0),
                gamma1: Some(1.0),
                gamma2: Some(1.0),
                l_y: Some(1.0),
                k1: Some(1.0),
                noise: Some(1.0),
                shepherd_noise: Some(1.0),
            },
            sweep: Some(SweepSpec {
                n_sheep: Some(vec![1]),
                vary: "\"model.K1\" = [1.5]".parse().unwrap(),
                adaptive: Some(crate::config::spec::AdaptiveSpec {
                    half_width: Some(0.1),
                    confidence: 0.95,
                    batch: 10,
                    max_seeds: Some(100),
                    decide: Some(0.5),
                }),
                ..SweepSpec::default()
            }),
            ..ExperimentSpec::default()
        };
        s.scenario.placement = Some(PlacementKind::Random);
        s.scenario.csv = Some("x.csv".into());
        s.scenario.shepherd_starts = Some(vec![[1.0, 1.0]]);
        s.scenario.targets = Some(vec![0]);
        s.scenario.target_starts = Some(vec![[1.0, 1.0]]);
        s.scenario.goals = Some(vec![[0.0, 0.0]]);
        s.scenario.goal_circle = Some(1.0);
        s.scenario.goal_line = Some(1.0);
        s.scenario.noise_seed = Some(1);
        s.scenario.noise_resolution = Some(1.0);
        s.output.csv_sheep = true;
        s.integrator.max_steps = Some(1);
        s.integrator.force = true;
        s.run.max_wall = Some(1.0);
        s.run.threads = Some(2);
        s.controller.sample_period = Some(1.0);
        s
    }

    #[test]
    fn the_key_table_lists_exactly_the_keys_of_the_sections() {
        let table = Table::try_from(full()).unwrap();
        let mut serialised = Vec::new();
        for (k, v) in &table {
            match v {
                Value::Table(t) => serialised.extend(t.keys().map(|key| format!("{k}.{key}"))),
                _ => serialised.push(k.clone()),
            }
        }
        serialised.sort();
        let mut listed: Vec<String> = KEYS.iter().map(|k| k.path.to_string()).collect();
        listed.sort();
        assert_eq!(serialised, listed);
        for k in KEYS {
            let section = k.path.split('.').next().unwrap();
            assert!(
                !k.path.contains('.') || SECTIONS.iter().any(|(s, _)| *s == section),
                "{} has no section",
                k.path
            );
        }
    }

    #[test]
    fn unused_keys_are_named_with_who_uses_them() {
        let table: Table = "[controller]\nc1 = 3.0\n[integrator]\ndt = 1e-3\n"
            .parse()
            .unwrap();
        let spec: ExperimentSpec = table.clone().try_into().unwrap();
        let w = unused(&table, &spec);
        assert_eq!(
            w,
            [
                "integrator.dt applies only to euler, rk4 and euler_maruyama and is ignored",
                "controller.c1 applies only to the farthest, farthest_assigned, farthest_sectors laws and is ignored",
            ]
        );
    }
}
