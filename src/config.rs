//! Experiment files: TOML → validated [`Experiment`] → [`Problem`].
//!
//! Sections: `[model]`, `[controller]`, `[shepherd]` (dynamics), `[scenario]`, `[integrator]`,
//! `[run]`, `[output]`, and a top-level `name`. Unknown keys are errors. Overrides
//! (`--set section.key=value`) are applied to the parsed table before validation, so a flag
//! and a file line are the same thing. Every error is one line that names the problem.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::de::DeserializeOwned;
use serde::Deserialize;
use toml::{Table, Value};

use crate::control::{Controller, Farthest, Lyapunov};
use crate::integrate::{AdaptiveOptions, IntegratorSpec};
use crate::model::{min_pair_distance, Layout, ModelParams, ModelSpec, Swarm, Vec2};
use crate::problem::{Problem, ShepherdDynamics};

/// The embedded default experiment (Fig. 1a: N = 10, lyapunov, dopri5).
pub const DEFAULT_EXPERIMENT: &str = include_str!("../experiments/fig1a.toml");

/// A bad experiment, flag or file. Its message is one line.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError(pub String);

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ConfigError {}

fn err<T>(msg: impl Into<String>) -> Result<T, ConfigError> {
    Err(ConfigError(msg.into()))
}

const SECTIONS: [&str; 7] = [
    "model",
    "controller",
    "shepherd",
    "scenario",
    "integrator",
    "run",
    "output",
];

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawController {
    law: Option<String>,
    c1: Option<f64>,
    c2: Option<f64>,
    c3: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShepherd {
    dynamics: Option<String>,
    sliding_tol: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    placement: Option<String>,
    n_sheep: Option<i64>,
    seed: Option<i64>,
    side: Option<f64>,
    min_separation: Option<f64>,
    target: Option<i64>,
    target_start: Option<Vec2>,
    shepherd_start: Option<Vec2>,
    csv: Option<String>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIntegrator {
    method: Option<String>,
    dt: Option<f64>,
    rtol: Option<f64>,
    atol: Option<f64>,
    h_max: Option<f64>,
    stiffness_check: Option<bool>,
    max_steps: Option<i64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRun {
    t_max: Option<f64>,
    stop_radius: Option<f64>,
    output_interval: Option<f64>,
    collision_distance: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    dir: Option<String>,
    csv: Option<bool>,
    rrd: Option<bool>,
    mcap: Option<bool>,
}

/// Which shepherd law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// The proposed controller, eq. `uy`.
    Lyapunov,
    /// The farthest-agent baseline with its gains.
    Farthest(Farthest),
}

/// Where the sheep start.
#[derive(Debug, Clone, PartialEq)]
pub enum Placement {
    /// Uniform in [0, side]², rejection-sampled to keep `min_separation`; the target is put at
    /// `target_start`.
    Random {
        /// Number of sheep N.
        n_sheep: usize,
        /// PRNG seed (PCG64).
        seed: u64,
        /// Side of the square.
        side: f64,
        /// Smallest distance between any two sheep at t = 0.
        min_separation: f64,
        /// The target's start x_T(0).
        target_start: Vec2,
    },
    /// Positions read from a CSV file with header `x,y`.
    Csv {
        /// The file, as written in the experiment.
        path: String,
        /// Its rows.
        positions: Vec<Vec2>,
    },
}

/// A validated experiment: every value resolved, nothing left to default.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// Name used for output files.
    pub name: String,
    /// Model constants.
    pub model: ModelParams,
    /// Control law.
    pub law: Law,
    /// Shepherd dynamics.
    pub dynamics: ShepherdDynamics,
    /// Whether dynamics were chosen by the controller (`auto`).
    pub dynamics_auto: bool,
    /// Sliding reaching tolerance (used by `ideal_sliding`).
    pub sliding_tol: f64,
    /// Initial sheep positions.
    pub placement: Placement,
    /// Target index T.
    pub target: usize,
    /// Shepherd start y(0).
    pub shepherd_start: Vec2,
    /// Integration method.
    pub integrator: IntegratorSpec,
    /// Accepted-step limit.
    pub max_steps: Option<u64>,
    /// End of the time span.
    pub t_max: f64,
    /// Stop radius on |x_T|.
    pub stop_radius: f64,
    /// Output spacing.
    pub output_interval: f64,
    /// Collision threshold.
    pub collision_distance: f64,
    /// Output folder.
    pub out_dir: PathBuf,
    /// Write the CSV time series.
    pub write_csv: bool,
    /// Write the Rerun recording.
    pub write_rrd: bool,
    /// Write the MCAP recording.
    pub write_mcap: bool,
    /// Settings given that the chosen method or law does not use.
    pub warnings: Vec<String>,
}

/// Largest swarm accepted (the pair kernel is O(N²): 10⁵ sheep is ~15 s per RHS call here).
pub const MAX_SHEEP: usize = 100_000;
/// Default fixed step (both fixed-step methods).
pub const DEFAULT_DT: f64 = 1e-4;
/// Default step limit for adaptive methods.
pub const DEFAULT_MAX_STEPS_ADAPTIVE: u64 = 20_000_000;
/// Default reaching tolerance of ideal sliding.
pub const DEFAULT_SLIDING_TOL: f64 = 1e-9;

/// Parse TOML text into a table, with a one-line error.
pub fn parse_table(text: &str, origin: &str) -> Result<Table, ConfigError> {
    text.parse::<Table>().map_err(|e| {
        let line = e.span().map(|s| text[..s.start].matches('\n').count() + 1);
        let msg = e.message().trim().replace('\n', " ");
        match line {
            Some(l) => ConfigError(format!("{origin}:{l}: {msg}")),
            None => ConfigError(format!("{origin}: {msg}")),
        }
    })
}

/// Apply one `section.key=value` override. The value is read as TOML (numbers, booleans,
/// arrays, quoted strings) and otherwise taken as a bare string.
pub fn apply_override(table: &mut Table, assignment: &str) -> Result<(), ConfigError> {
    let Some((path, value)) = assignment.split_once('=') else {
        return err(format!("--set {assignment}: expected section.key=value"));
    };
    let (path, value) = (path.trim(), value.trim());
    let value = match format!("v = {value}").parse::<Table>() {
        Ok(mut t) => t.remove("v").expect("parsed key"),
        Err(_) => Value::String(value.to_string()),
    };
    if path == "name" {
        table.insert("name".into(), value);
        return Ok(());
    }
    let Some((section, key)) = path.split_once('.') else {
        return err(format!(
            "--set {assignment}: expected section.key=value (e.g. run.t_max=50)"
        ));
    };
    if !SECTIONS.contains(&section) {
        return err(format!(
            "--set {assignment}: unknown section [{section}] (sections: {})",
            SECTIONS.join(", ")
        ));
    }
    let entry = table
        .entry(section.to_string())
        .or_insert_with(|| Value::Table(Table::new()));
    match entry {
        Value::Table(t) => {
            t.insert(key.to_string(), value);
            Ok(())
        }
        _ => err(format!("[{section}] is not a table")),
    }
}

fn section<T: DeserializeOwned + Default>(table: &Table, name: &str) -> Result<T, ConfigError> {
    match table.get(name) {
        None => Ok(T::default()),
        Some(Value::Table(t)) => t.clone().try_into().map_err(|e: toml::de::Error| {
            ConfigError(format!(
                "[{name}]: {}",
                e.message().trim().replace('\n', " ")
            ))
        }),
        Some(_) => err(format!("{name} must be a table ([{name}])")),
    }
}

fn positive(what: &str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        err(format!("{what} must be a positive finite number, got {v}"))
    }
}

fn finite_point(what: &str, p: Vec2) -> Result<Vec2, ConfigError> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(p)
    } else {
        err(format!("{what} must be finite, got [{}, {}]", p[0], p[1]))
    }
}

fn count(what: &str, v: i64) -> Result<u64, ConfigError> {
    u64::try_from(v).map_err(|_| ConfigError(format!("{what} must be ≥ 0, got {v}")))
}

impl Experiment {
    /// The embedded default experiment.
    pub fn default_experiment() -> Result<Self, ConfigError> {
        let table = parse_table(DEFAULT_EXPERIMENT, "default experiment")?;
        Experiment::from_table(table, "fig1a", Path::new("."))
    }

    /// Read an experiment file, apply overrides, validate.
    pub fn load(path: Option<&Path>, overrides: &[String]) -> Result<Self, ConfigError> {
        let (text, origin, stem, base) = match path {
            None => (
                DEFAULT_EXPERIMENT.to_string(),
                "default experiment".to_string(),
                "fig1a".to_string(),
                PathBuf::from("."),
            ),
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| {
                    ConfigError(format!("cannot read experiment {}: {e}", p.display()))
                })?;
                let stem = p
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "experiment".into());
                let base = p.parent().map(Path::to_path_buf).unwrap_or_default();
                (text, p.display().to_string(), stem, base)
            }
        };
        let mut table = parse_table(&text, &origin)?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        Experiment::from_table(table, &stem, &base)
    }

    /// Validate a parsed table. `stem` names the experiment if it has no `name`; relative
    /// CSV paths are taken from `base`.
    pub fn from_table(table: Table, stem: &str, base: &Path) -> Result<Self, ConfigError> {
        for k in table.keys() {
            if k != "name" && !SECTIONS.contains(&k.as_str()) {
                return err(format!(
                    "unknown section or key `{k}` (sections: {}; top-level key: name)",
                    SECTIONS.join(", ")
                ));
            }
        }
        let name = match table.get("name") {
            None => stem.to_string(),
            Some(Value::String(s)) if is_file_name(s) => s.clone(),
            Some(v) => {
                return err(format!(
                    "name must be a plain file name (letters, digits, - _ .), got {v}"
                ))
            }
        };
        let mut warnings = Vec::new();
        let model_spec: ModelSpec = section(&table, "model")?;
        let model = ModelParams::resolve(&model_spec).map_err(ConfigError)?;

        let c: RawController = section(&table, "controller")?;
        let law = match c.law.as_deref().unwrap_or("lyapunov") {
            "lyapunov" => {
                if c.c1.is_some() || c.c2.is_some() || c.c3.is_some() {
                    warnings.push("controller.c1/c2/c3 are gains of the farthest baseline; lyapunov ignores them".into());
                }
                Law::Lyapunov
            }
            "farthest" => {
                let d = Farthest::default();
                Law::Farthest(Farthest {
                    c1: positive("controller.c1", c.c1.unwrap_or(d.c1))?,
                    c2: positive("controller.c2", c.c2.unwrap_or(d.c2))?,
                    c3: non_negative("controller.c3", c.c3.unwrap_or(d.c3))?,
                })
            }
            other => {
                return err(format!(
                    "controller.law = \"{other}\" is not a controller (lyapunov, farthest)"
                ))
            }
        };

        let sh: RawShepherd = section(&table, "shepherd")?;
        let sliding_tol = positive(
            "shepherd.sliding_tol",
            sh.sliding_tol.unwrap_or(DEFAULT_SLIDING_TOL),
        )?;
        let (dynamics, dynamics_auto) = match (sh.dynamics.as_deref().unwrap_or("auto"), law) {
            ("auto", Law::Lyapunov) => (ShepherdDynamics::IdealSliding { tol: sliding_tol }, true),
            ("auto", Law::Farthest(_)) => (ShepherdDynamics::Raw, true),
            ("raw", _) => (ShepherdDynamics::Raw, false),
            ("ideal_sliding", Law::Lyapunov) => (ShepherdDynamics::IdealSliding { tol: sliding_tol }, false),
            ("ideal_sliding", Law::Farthest(_)) => {
                return err("shepherd.dynamics = \"ideal_sliding\" needs a sliding-mode law (lyapunov); the farthest baseline is always raw")
            }
            (other, _) => return err(format!("shepherd.dynamics = \"{other}\" is not a dynamics (auto, raw, ideal_sliding)")),
        };

        let s: RawScenario = section(&table, "scenario")?;
        let target = count("scenario.target", s.target.unwrap_or(0))? as usize;
        let shepherd_start = finite_point(
            "scenario.shepherd_start",
            s.shepherd_start.unwrap_or([17.0, 17.0]),
        )?;
        let placement = match s.placement.as_deref().unwrap_or(if s.csv.is_some() {
            "csv"
        } else {
            "random"
        }) {
            "random" => {
                if s.csv.is_some() {
                    return err("scenario.csv is given but scenario.placement = \"random\"; use placement = \"csv\"");
                }
                let n_sheep = count("scenario.n_sheep", s.n_sheep.unwrap_or(10))? as usize;
                if n_sheep == 0 || n_sheep > MAX_SHEEP {
                    return err(format!(
                        "scenario.n_sheep must be between 1 and {MAX_SHEEP}, got {n_sheep}"
                    ));
                }
                Placement::Random {
                    n_sheep,
                    seed: count("scenario.seed", s.seed.unwrap_or(1))?,
                    side: positive("scenario.side", s.side.unwrap_or(17.0))?,
                    min_separation: non_negative(
                        "scenario.min_separation",
                        s.min_separation.unwrap_or(0.5),
                    )?,
                    target_start: finite_point(
                        "scenario.target_start",
                        s.target_start.unwrap_or([13.0, 14.0]),
                    )?,
                }
            }
            "csv" => {
                let Some(path) = s.csv else {
                    return err("scenario.placement = \"csv\" needs scenario.csv = \"file.csv\"");
                };
                for (given, key) in [
                    (s.n_sheep.is_some(), "n_sheep"),
                    (s.seed.is_some(), "seed"),
                    (s.target_start.is_some(), "target_start"),
                    (s.side.is_some(), "side"),
                    (s.min_separation.is_some(), "min_separation"),
                ] {
                    if given {
                        warnings.push(format!(
                            "scenario.{key} does not apply to a CSV placement and is ignored"
                        ));
                    }
                }
                let full = if Path::new(&path).is_absolute() {
                    PathBuf::from(&path)
                } else {
                    base.join(&path)
                };
                let positions = read_positions(&full)?;
                Placement::Csv { path, positions }
            }
            other => {
                return err(format!(
                    "scenario.placement = \"{other}\" is not a placement (random, csv)"
                ))
            }
        };
        let n = match &placement {
            Placement::Random { n_sheep, .. } => *n_sheep,
            Placement::Csv { positions, .. } => positions.len(),
        };
        if target >= n {
            return err(format!(
                "scenario.target = {target} is out of range for {n} sheep (0..{})",
                n - 1
            ));
        }

        let i: RawIntegrator = section(&table, "integrator")?;
        let method = i.method.as_deref().unwrap_or("dopri5");
        let adaptive = matches!(method, "dopri5" | "dop853" | "bdf" | "rkc");
        let given = |b: bool, k: &str, w: &mut Vec<String>| {
            if b {
                w.push(format!(
                    "integrator.{k} does not apply to {method} and is ignored"
                ));
            }
        };
        let integrator = match method {
            "euler" | "rk4" => {
                given(i.rtol.is_some(), "rtol", &mut warnings);
                given(i.atol.is_some(), "atol", &mut warnings);
                given(i.h_max.is_some(), "h_max", &mut warnings);
                given(
                    i.stiffness_check.is_some(),
                    "stiffness_check",
                    &mut warnings,
                );
                let dt = positive("integrator.dt", i.dt.unwrap_or(DEFAULT_DT))?;
                if method == "euler" {
                    IntegratorSpec::Euler { dt }
                } else {
                    IntegratorSpec::Rk4 { dt }
                }
            }
            "dopri5" | "dop853" | "bdf" | "rkc" => {
                given(i.dt.is_some(), "dt", &mut warnings);
                if method == "bdf" {
                    given(i.h_max.is_some(), "h_max", &mut warnings);
                }
                if method == "bdf" || method == "rkc" {
                    given(
                        i.stiffness_check.is_some(),
                        "stiffness_check",
                        &mut warnings,
                    );
                }
                let d = AdaptiveOptions::default();
                let o = AdaptiveOptions {
                    rtol: positive("integrator.rtol", i.rtol.unwrap_or(d.rtol))?,
                    atol: positive("integrator.atol", i.atol.unwrap_or(d.atol))?,
                    h_max: non_negative("integrator.h_max", i.h_max.unwrap_or(d.h_max))?,
                    stiffness_check: i.stiffness_check.unwrap_or(d.stiffness_check),
                };
                match method {
                    "dopri5" => IntegratorSpec::Dopri5(o),
                    "dop853" => IntegratorSpec::Dop853(o),
                    "rkc" => IntegratorSpec::Rkc(o),
                    _ => IntegratorSpec::Bdf(o),
                }
            }
            other => {
                return err(format!(
                    "integrator.method = \"{other}\" is not a method ({})",
                    IntegratorSpec::NAMES.join(", ")
                ))
            }
        };
        let max_steps = match i.max_steps {
            Some(m) => Some(count("integrator.max_steps", m)?).filter(|&m| m > 0),
            None if adaptive => Some(DEFAULT_MAX_STEPS_ADAPTIVE),
            None => None,
        };

        let r: RawRun = section(&table, "run")?;
        let t_max = positive("run.t_max", r.t_max.unwrap_or(200.0))?;
        let output_interval = positive("run.output_interval", r.output_interval.unwrap_or(0.05))?;
        let stop_radius = non_negative("run.stop_radius", r.stop_radius.unwrap_or(0.1))?;
        let collision_distance = non_negative(
            "run.collision_distance",
            r.collision_distance.unwrap_or(1e-9),
        )?;
        if t_max / output_interval > 1e8 {
            return err(format!("run.output_interval = {output_interval} gives more than 1e8 samples over t_max = {t_max}"));
        }

        let o: RawOutput = section(&table, "output")?;
        let out_dir = PathBuf::from(o.dir.unwrap_or_else(|| "recordings".into()));

        let e = Experiment {
            name,
            model,
            law,
            dynamics,
            dynamics_auto,
            sliding_tol,
            placement,
            target,
            shepherd_start,
            integrator,
            max_steps,
            t_max,
            stop_radius,
            output_interval,
            collision_distance,
            out_dir,
            write_csv: o.csv.unwrap_or(true),
            write_rrd: o.rrd.unwrap_or(true),
            write_mcap: o.mcap.unwrap_or(true),
            warnings,
        };
        // Build once so that placement errors surface at load time.
        e.problem()?;
        Ok(e)
    }

    /// Number of sheep.
    pub fn n_sheep(&self) -> usize {
        match &self.placement {
            Placement::Random { n_sheep, .. } => *n_sheep,
            Placement::Csv { positions, .. } => positions.len(),
        }
    }

    /// The placement seed, if random.
    pub fn seed(&self) -> Option<u64> {
        match self.placement {
            Placement::Random { seed, .. } => Some(seed),
            Placement::Csv { .. } => None,
        }
    }

    /// Initial sheep positions.
    pub fn sheep_positions(&self) -> Result<Vec<Vec2>, ConfigError> {
        match &self.placement {
            Placement::Csv { positions, .. } => Ok(positions.clone()),
            Placement::Random {
                n_sheep,
                seed,
                side,
                min_separation,
                target_start,
            } => place_random(
                *n_sheep,
                self.target,
                *seed,
                *side,
                *min_separation,
                *target_start,
            ),
        }
    }

    /// The problem this experiment describes.
    pub fn problem(&self) -> Result<Problem, ConfigError> {
        let sheep = self.sheep_positions()?;
        let layout = Layout { n: sheep.len() };
        let (xs, ys): (Vec<f64>, Vec<f64>) = sheep.iter().map(|p| (p[0], p[1])).unzip();
        let d0 = min_pair_distance(&xs, &ys);
        if d0 <= self.collision_distance {
            return err(format!(
                "two sheep start {d0:e} apart, not more than run.collision_distance = {} (Theorem 1 needs x_i(0) ≠ x_j(0))",
                self.collision_distance
            ));
        }
        let x_t = sheep[self.target];
        if x_t == self.shepherd_start {
            return err("the shepherd starts on the target, where the control laws are singular");
        }
        let controller: Arc<dyn Controller> = match self.law {
            Law::Lyapunov => Arc::new(Lyapunov { params: self.model }),
            Law::Farthest(f) => Arc::new(f),
        };
        Ok(Problem {
            name: self.name.clone(),
            swarm: Swarm::new(self.model, layout.n),
            controller,
            dynamics: self.dynamics,
            target: self.target,
            initial: layout.pack(&sheep, self.shepherd_start),
            seed: self.seed(),
            t_max: self.t_max,
            stop_radius: self.stop_radius,
            output_interval: self.output_interval,
            collision_distance: self.collision_distance,
            max_steps: self.max_steps,
        })
    }

    /// The experiment as a commented TOML file that loads back to the same experiment.
    pub fn to_commented_toml(&self) -> String {
        let m = &self.model;
        let mut s = String::new();
        let w = &mut s;
        use std::fmt::Write;
        let _ = writeln!(
            w,
            "# shepherd experiment (resolved). Equation labels refer to Deng, Li, Ogura, Wakamiya,"
        );
        let _ = writeln!(
            w,
            "# \"Collision-free shepherding\". Unknown keys are errors."
        );
        let _ = writeln!(w, "name = \"{}\"\n", self.name);
        let _ = writeln!(
            w,
            "[model]  # Section II; any two of m_b, M_b, l_b fix the third (eq. MB=)"
        );
        let _ = writeln!(
            w,
            "m_a = {:?}  # attraction gain, phi_a(x) = -m_a x (eq. phia)",
            m.m_a
        );
        let _ = writeln!(
            w,
            "m_b = {:?}  # far repulsion m_b x/|x|^2 (eq. phi_b_bounded)",
            m.m_b
        );
        let _ = writeln!(
            w,
            "M_b = {:?}  # near repulsion bound M_b x/|x| inside l_b",
            m.big_m_b
        );
        let _ = writeln!(w, "# l_b = {:?}  (derived: m_b / M_b)", m.l_b);
        let _ = writeln!(w, "gamma1 = {:?}  # shepherd far gain (eq. fyi)", m.gamma1);
        let _ = writeln!(w, "l_y = {:?}  # shepherd near-field radius", m.l_y);
        let _ = writeln!(
            w,
            "# gamma2 = {:?}  (derived: gamma1 e^(1/l_y), eq. gamma_epsilon)",
            m.gamma2
        );
        let _ = writeln!(
            w,
            "K1 = {:?}  # desired shepherd position y_d = K1 x_T\n",
            m.k1
        );
        let _ = writeln!(w, "[controller]");
        match self.law {
            Law::Lyapunov => {
                let _ = writeln!(
                    w,
                    "law = \"lyapunov\"  # lyapunov (eq. uy) | farthest (baseline)"
                );
                let d = Farthest::default();
                let _ = writeln!(w, "# c1 = {:?}, c2 = {:?}, c3 = {:?}  (farthest gains, ours: the paper gives none)\n", d.c1, d.c2, d.c3);
            }
            Law::Farthest(f) => {
                let _ = writeln!(
                    w,
                    "law = \"farthest\"  # lyapunov (eq. uy) | farthest (baseline)"
                );
                let _ = writeln!(w, "c1 = {:?}  # approach the target", f.c1);
                let _ = writeln!(w, "c2 = {:?}  # do not overrun it", f.c2);
                let _ = writeln!(w, "c3 = {:?}  # stay on the far side of the goal\n", f.c3);
            }
        }
        let _ = writeln!(w, "[shepherd]");
        let dyn_name = if self.dynamics_auto {
            "auto"
        } else {
            self.dynamics.name()
        };
        let _ = writeln!(
            w,
            "dynamics = \"{dyn_name}\"  # auto (= {}) | raw | ideal_sliding",
            self.dynamics.name()
        );
        let _ = writeln!(
            w,
            "sliding_tol = {:?}  # |e_y| at which ideal sliding starts\n",
            self.sliding_tol
        );
        let _ = writeln!(w, "[scenario]");
        match &self.placement {
            Placement::Random {
                n_sheep,
                seed,
                side,
                min_separation,
                target_start,
            } => {
                let _ = writeln!(w, "placement = \"random\"  # random | csv");
                let _ = writeln!(w, "n_sheep = {n_sheep}");
                let _ = writeln!(w, "seed = {seed}  # PCG64 seed of the placement");
                let _ = writeln!(w, "side = {side:?}  # sheep uniform in [0, side]^2");
                let _ = writeln!(
                    w,
                    "min_separation = {min_separation:?}  # no two sheep closer at t = 0"
                );
                let _ = writeln!(
                    w,
                    "target_start = [{:?}, {:?}]  # x_T(0)",
                    target_start[0], target_start[1]
                );
            }
            Placement::Csv { path, .. } => {
                let _ = writeln!(w, "placement = \"csv\"  # random | csv");
                let _ = writeln!(
                    w,
                    "csv = {}  # header x,y; one sheep per row",
                    Value::String(path.clone())
                );
            }
        }
        let _ = writeln!(w, "target = {}  # index of the target sheep T", self.target);
        let _ = writeln!(
            w,
            "shepherd_start = [{:?}, {:?}]  # y(0)\n",
            self.shepherd_start[0], self.shepherd_start[1]
        );
        let _ = writeln!(w, "[integrator]");
        let _ = writeln!(
            w,
            "method = \"{}\"  # {}",
            self.integrator.name(),
            IntegratorSpec::NAMES.join(" | ")
        );
        match &self.integrator {
            IntegratorSpec::Euler { dt } | IntegratorSpec::Rk4 { dt } => {
                let _ = writeln!(w, "dt = {dt:?}  # fixed step; stable below about 2/(m_a N)");
            }
            IntegratorSpec::Dopri5(o) | IntegratorSpec::Dop853(o) => {
                let _ = writeln!(w, "rtol = {:?}", o.rtol);
                let _ = writeln!(w, "atol = {:?}", o.atol);
                let _ = writeln!(
                    w,
                    "h_max = {:?}  # 0: bounded by the output interval only",
                    o.h_max
                );
                let _ = writeln!(
                    w,
                    "stiffness_check = {}  # true: abort when ode_solvers' stiffness test fires",
                    o.stiffness_check
                );
            }
            IntegratorSpec::Bdf(o) => {
                let _ = writeln!(w, "rtol = {:?}", o.rtol);
                let _ = writeln!(w, "atol = {:?}", o.atol);
            }
            IntegratorSpec::Rkc(o) => {
                let _ = writeln!(w, "rtol = {:?}", o.rtol);
                let _ = writeln!(w, "atol = {:?}", o.atol);
                let _ = writeln!(
                    w,
                    "h_max = {:?}  # 0: bounded by the output interval only",
                    o.h_max
                );
            }
        }
        let _ = writeln!(
            w,
            "max_steps = {}  # accepted-step limit, 0 = none\n",
            self.max_steps.unwrap_or(0)
        );
        let _ = writeln!(w, "[run]");
        let _ = writeln!(w, "t_max = {:?}", self.t_max);
        let _ = writeln!(
            w,
            "stop_radius = {:?}  # stop when |x_T| < stop_radius",
            self.stop_radius
        );
        let _ = writeln!(
            w,
            "output_interval = {:?}  # samples every this much simulated time",
            self.output_interval
        );
        let _ = writeln!(
            w,
            "collision_distance = {:?}  # a collision: two sheep closer than this\n",
            self.collision_distance
        );
        let _ = writeln!(w, "[output]");
        let _ = writeln!(
            w,
            "dir = {}",
            Value::String(self.out_dir.display().to_string())
        );
        let _ = writeln!(
            w,
            "csv = {}  # write <dir>/<name>.csv (one row per sample)",
            self.write_csv
        );
        let _ = writeln!(
            w,
            "rrd = {}  # write <dir>/<name>.rrd (Rerun)",
            self.write_rrd
        );
        let _ = writeln!(
            w,
            "mcap = {}  # write <dir>/<name>.mcap (Foxglove)",
            self.write_mcap
        );
        s
    }
}

fn non_negative(what: &str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        err(format!("{what} must be a finite number ≥ 0, got {v}"))
    }
}

fn is_file_name(s: &str) -> bool {
    !s.is_empty()
        && s != "."
        && s != ".."
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
}

/// Read sheep positions from a CSV file with header `x,y`.
pub fn read_positions(path: &Path) -> Result<Vec<Vec2>, ConfigError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ConfigError(format!("cannot read scenario CSV {}: {e}", path.display())))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, h)) if h.split(',').map(str::trim).eq(["x", "y"]) => {}
        Some((_, h)) => {
            return err(format!(
                "{}: header must be `x,y`, got `{h}`",
                path.display()
            ))
        }
        None => return err(format!("{}: empty scenario CSV", path.display())),
    }
    let mut out = Vec::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let parse = |f: &str| f.parse::<f64>().ok().filter(|v| v.is_finite());
        match fields.as_slice() {
            [x, y] => match (parse(x), parse(y)) {
                (Some(x), Some(y)) => out.push([x, y]),
                _ => {
                    return err(format!(
                        "{}:{}: expected two finite numbers, got `{line}`",
                        path.display(),
                        i + 1
                    ))
                }
            },
            _ => {
                return err(format!(
                    "{}:{}: expected `x,y`, got `{line}`",
                    path.display(),
                    i + 1
                ))
            }
        }
    }
    if out.is_empty() {
        return err(format!(
            "{}: no sheep (rows after the header)",
            path.display()
        ));
    }
    Ok(out)
}

/// N sheep uniform in [0, side]², no two closer than `min_sep`, sheep `target` at `target_start`.
pub fn place_random(
    n: usize,
    target: usize,
    seed: u64,
    side: f64,
    min_sep: f64,
    target_start: Vec2,
) -> Result<Vec<Vec2>, ConfigError> {
    const ATTEMPTS_PER_SHEEP: usize = 100_000;
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut placed: Vec<Vec2> = Vec::with_capacity(n);
    placed.push(target_start);
    let min2 = min_sep * min_sep;
    while placed.len() < n {
        let mut ok = false;
        for _ in 0..ATTEMPTS_PER_SHEEP {
            let p = [rng.random::<f64>() * side, rng.random::<f64>() * side];
            if placed
                .iter()
                .all(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) >= min2)
            {
                placed.push(p);
                ok = true;
                break;
            }
        }
        if !ok {
            return err(format!(
                "cannot place {n} sheep at least {min_sep} apart in [0, {side}]² (placed {}); \
                 lower scenario.min_separation or n_sheep",
                placed.len()
            ));
        }
    }
    // The target was placed first; move it to its index.
    let t = placed.remove(0);
    placed.insert(target, t);
    Ok(placed)
}
