//! The experiment as written: typed sections with their defaults, read from TOML by serde.
//!
//! Each section's `Default` is the one place its defaults live; a missing key takes it, an
//! unknown key is refused. What the sections mean together (derived constants, which keys
//! apply to which method) is decided by validation ([`super::Experiment::resolve`]); what each
//! key means is said once, in [`super::keys::KEYS`].

use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::control::{self, ControlLaw};
use crate::error::ConfigError;
use crate::integrate::{AdaptiveOptions, Method, MethodChoice};
use crate::model::{ModelSpec, Vec2};
use crate::names::named_enum;

/// A control law chosen by name (`[controller] law`, `--controller`, `sweep.controllers`),
/// found in the registry of [`crate::control`]. Laws compare and order by name.
#[derive(Clone)]
pub struct Law(Arc<dyn ControlLaw>);

impl Law {
    /// The registered law `name`.
    pub fn named(name: &str) -> Result<Self, ConfigError> {
        control::lookup(name).map(Law)
    }

    /// The proposed law of the paper (eq. `uy`).
    pub fn lyapunov() -> Self {
        Law::named("lyapunov").expect("the built-in laws are registered")
    }

    /// The farthest-agent baseline.
    pub fn farthest() -> Self {
        Law::named("farthest").expect("the built-in laws are registered")
    }

    /// Its registered name.
    pub fn as_str(&self) -> &str {
        self.0.name()
    }

    /// The law itself: parameters and how to build its controller.
    pub fn law(&self) -> &Arc<dyn ControlLaw> {
        &self.0
    }

    /// Whether this is the law registered as `name`.
    pub fn is(&self, name: &str) -> bool {
        self.as_str() == name
    }
}

impl fmt::Debug for Law {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Law({})", self.as_str())
    }
}

impl fmt::Display for Law {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl PartialEq for Law {
    fn eq(&self, other: &Self) -> bool {
        self.as_str() == other.as_str()
    }
}

impl Eq for Law {}

impl PartialOrd for Law {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Law {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.as_str().cmp(other.as_str())
    }
}

impl std::hash::Hash for Law {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        self.as_str().hash(h)
    }
}

impl std::str::FromStr for Law {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        Law::named(s)
    }
}

impl Serialize for Law {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for Law {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        Law::named(&s).map_err(serde::de::Error::custom)
    }
}

named_enum! {
    /// How the shepherd's ẏ is integrated, as chosen in a file.
    pub enum DynamicsChoice("dynamics") {
        /// `ideal_sliding` for a sliding-mode law (lyapunov), `raw` otherwise.
        Auto = "auto",
        /// ẏ = u_y as written.
        Raw = "raw",
        /// The Filippov solution: raw until the sliding surface, then ẏ = K1·ẋ_T.
        IdealSliding = "ideal_sliding",
    }
}

named_enum! {
    /// Where the sheep start.
    pub enum PlacementKind("placement") {
        /// Uniform in [0, side]², at least `min_separation` apart.
        Random = "random",
        /// Read from a CSV file.
        Csv = "csv",
    }
}

/// An experiment file: sections, each optional.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    /// Name of the output files (default: the file's stem).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Section II's constants.
    #[serde(default)]
    pub model: ModelSpec,
    /// The shepherd's law.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// How ẏ is integrated.
    #[serde(default)]
    pub shepherd: ShepherdSpec,
    /// The initial state.
    #[serde(default)]
    pub scenario: ScenarioSpec,
    /// The method.
    #[serde(default)]
    pub integrator: IntegratorSection,
    /// The time span and stopping rules.
    #[serde(default)]
    pub run: RunSpec,
    /// Which files a run writes, and where.
    #[serde(default)]
    pub output: OutputSpec,
    /// A campaign over this experiment (`shepherd sweep`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepSpec>,
}

/// `[controller]`: the law, and the values of parameters given in the file (every other key
/// of the section). Which keys a law takes, their defaults and domains are the law's own
/// ([`crate::control::ControlLaw::params`]); they are checked when the experiment is resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSpec {
    /// The law.
    pub law: Law,
    /// Sampled-data control: u computed at t_k = k·T and held (zero-order hold); `None`:
    /// continuous, as the paper's analysis assumes.
    pub sample_period: Option<f64>,
    /// Parameter values given, by key (the law's defaults fill the rest).
    pub params: BTreeMap<String, f64>,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        ControllerSpec {
            law: Law::lyapunov(),
            sample_period: None,
            params: BTreeMap::new(),
        }
    }
}

impl Serialize for ControllerSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let len = 1 + usize::from(self.sample_period.is_some()) + self.params.len();
        let mut m = s.serialize_map(Some(len))?;
        m.serialize_entry("law", &self.law)?;
        if let Some(t) = self.sample_period {
            m.serialize_entry("sample_period", &t)?;
        }
        for (k, v) in &self.params {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for ControllerSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        let table = BTreeMap::<String, toml::Value>::deserialize(d)?;
        let mut spec = ControllerSpec::default();
        for (k, v) in table {
            if k == "law" {
                let name = v.as_str().ok_or_else(|| {
                    D::Error::custom(format!("law must be a controller's name, got {v}"))
                })?;
                spec.law = Law::named(name).map_err(D::Error::custom)?;
                continue;
            }
            let x = match v {
                toml::Value::Float(f) => f,
                toml::Value::Integer(i) => i as f64,
                other => {
                    return Err(D::Error::custom(format!(
                        "{k} must be a number, got {other}"
                    )))
                }
            };
            if k == "sample_period" {
                spec.sample_period = Some(x);
            } else {
                spec.params.insert(k, x);
            }
        }
        Ok(spec)
    }
}

/// `[shepherd]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShepherdSpec {
    /// Raw or ideal-sliding dynamics.
    pub dynamics: DynamicsChoice,
    /// |e_y| at which ideal sliding starts.
    pub sliding_tol: f64,
}

impl Default for ShepherdSpec {
    fn default() -> Self {
        ShepherdSpec {
            dynamics: DynamicsChoice::Auto,
            sliding_tol: 1e-9,
        }
    }
}

/// `[scenario]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioSpec {
    /// Random or CSV (default: csv if `csv` is given, else random).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub placement: Option<PlacementKind>,
    /// Number of sheep N (random placement).
    pub n_sheep: u64,
    /// PCG64 seed of the placement.
    pub seed: u64,
    /// Sheep are uniform in [0, side]².
    pub side: f64,
    /// No two sheep closer at t = 0.
    pub min_separation: f64,
    /// Index of the target sheep T (the first target of several).
    pub target: u64,
    /// x_T(0) (random placement; the first target's).
    pub target_start: Vec2,
    /// y(0) (the first shepherd's).
    pub shepherd_start: Vec2,
    /// Positions file, header `x,y`, relative to the experiment file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub csv: Option<String>,
    /// Number of shepherds M (a team from 2).
    pub n_shepherds: u64,
    /// Number of targets K.
    pub n_targets: u64,
    /// Every shepherd's start (M points; default: the first at `shepherd_start`, the others
    /// seeded on the far edges of the square).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shepherd_starts: Option<Vec<Vec2>>,
    /// The target sheep's indices (K distinct; default `target`, `target + 1`, …).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub targets: Option<Vec<u64>>,
    /// Every target's start (K points, random placement; default: the first at
    /// `target_start`, the others placed as any sheep).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_starts: Option<Vec<Vec2>>,
    /// Every target's goal (K points; default: all the origin).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goals: Option<Vec<Vec2>>,
    /// The K goals evenly on the circle of this radius about the origin, the first at (r, 0)
    /// (a layout for any K, in place of `goals`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_circle: Option<f64>,
    /// The K goals on the x axis this far apart, centred on the origin (a layout for any K,
    /// in place of `goals`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_line: Option<f64>,
    /// Seed of the Brownian path of a noisy model (default: `seed`; the path's own stream).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_seed: Option<u64>,
    /// The Brownian path's finest interval (default
    /// [`crate::model::noise::DEFAULT_RESOLUTION`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_resolution: Option<f64>,
    /// The targets start where the placement puts any sheep (seeded), not at `target_start`.
    pub random_target_start: bool,
    /// Every shepherd starts on the square's far edges, seeded, not at `shepherd_start`.
    pub random_shepherd_start: bool,
    /// Seconds the placed swarm relaxes without the shepherds before t = 0.
    pub settle: f64,
}

impl Default for ScenarioSpec {
    fn default() -> Self {
        ScenarioSpec {
            placement: None,
            n_sheep: 10,
            seed: 1,
            side: 17.0,
            min_separation: 0.5,
            target: 0,
            target_start: [13.0, 14.0],
            shepherd_start: [17.0, 17.0],
            csv: None,
            n_shepherds: 1,
            n_targets: 1,
            shepherd_starts: None,
            targets: None,
            target_starts: None,
            goals: None,
            goal_circle: None,
            goal_line: None,
            noise_seed: None,
            noise_resolution: None,
            random_target_start: false,
            random_shepherd_start: false,
            settle: 0.0,
        }
    }
}

/// `[integrator]`: the method and every setting any method takes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegratorSection {
    /// The method, or `auto` (chosen from the problem, [`crate::integrate::auto`]). A file
    /// that names none runs dopri5, as it always has.
    pub method: MethodChoice,
    /// Fixed step (euler, rk4).
    pub dt: f64,
    /// Relative tolerance (adaptive methods).
    pub rtol: f64,
    /// Absolute tolerance (adaptive methods).
    pub atol: f64,
    /// Largest step, 0 = the output interval (dopri5, dop853, rkc).
    pub h_max: f64,
    /// Abort when ode_solvers' stiffness test fires (dopri5, dop853).
    pub stiffness_check: bool,
    /// Accepted-step limit, 0 = none (default: 2·10⁷ for adaptive methods, none otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u64>,
    /// Run an explicit method that its stability limit says cannot finish within
    /// `max_steps` (refused otherwise).
    #[serde(skip_serializing_if = "is_false")]
    pub force: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Default fixed step (both fixed-step methods).
pub const DEFAULT_DT: f64 = 1e-4;
/// Default step limit of the adaptive methods.
pub const DEFAULT_MAX_STEPS_ADAPTIVE: u64 = 20_000_000;

impl Default for IntegratorSection {
    fn default() -> Self {
        let a = AdaptiveOptions::default();
        IntegratorSection {
            method: MethodChoice::Given(Method::Dopri5),
            dt: DEFAULT_DT,
            rtol: a.rtol,
            atol: a.atol,
            h_max: a.h_max,
            stiffness_check: a.stiffness_check,
            max_steps: None,
            force: false,
        }
    }
}

/// `[run]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSpec {
    /// End of the time span.
    pub t_max: f64,
    /// Stop when |x_T| < stop_radius.
    pub stop_radius: f64,
    /// Samples every this much simulated time.
    pub output_interval: f64,
    /// A collision: two sheep closer than this.
    pub collision_distance: f64,
    /// Wall-clock budget of a run in seconds; the run ends as `wall_limit` past it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_wall: Option<f64>,
    /// Threads one run's right-hand side may use (default: every core); results do not
    /// depend on it. Studies run one thread per run whatever it says.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub threads: Option<i64>,
}

impl Default for RunSpec {
    fn default() -> Self {
        RunSpec {
            t_max: 200.0,
            stop_radius: 0.1,
            output_interval: 0.05,
            collision_distance: 1e-9,
            max_wall: None,
            threads: None,
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// The output folder.
    pub dir: PathBuf,
    /// Write `<dir>/<name>.csv`.
    pub csv: bool,
    /// Write `<dir>/<name>.rrd`.
    pub rrd: bool,
    /// Write `<dir>/<name>.mcap`.
    pub mcap: bool,
    /// The CSV holds every sheep's position too (`sheep_i_x`, `sheep_i_y`); off: not written,
    /// so that files of experiments without it keep their bytes.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub csv_sheep: bool,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            dir: PathBuf::from("recordings"),
            csv: true,
            rrd: true,
            mcap: true,
            csv_sheep: false,
        }
    }
}

/// `[sweep]`: the campaign's grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepSpec {
    /// Swarm sizes (default: the experiment's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub n_sheep: Option<Vec<u64>>,
    /// Control laws.
    pub controllers: Vec<Law>,
    /// First and last placement seed, inclusive.
    pub seeds: Vec<u64>,
    /// Aggregation grid spacing (simulated time).
    pub grid: f64,
    /// Integrator per law; a law without an entry takes the experiment's method.
    pub methods: BTreeMap<Law, MethodChoice>,
    /// Experiment keys to vary, in the order written: `"model.K1" = [1.5, 2]`; the cells of
    /// the sweep are the product of their values (× sizes × controllers).
    #[serde(skip_serializing_if = "toml::Table::is_empty")]
    pub vary: toml::Table,
    /// `[sweep.adaptive]`: seeds added per cell in batches until the answer is known (none:
    /// every seed of `seeds`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adaptive: Option<AdaptiveSpec>,
}

/// `[sweep.adaptive]`: when a cell has run enough seeds. Checked by the sweep
/// (`study::sweep::Adaptive`), where what each key means is said once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSpec {
    /// Stop a law's cell when its confidence sequence reaches at most this far from the rate
    /// on each side.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_width: Option<f64>,
    /// The sequences' and the paired test's level.
    #[serde(default = "AdaptiveSpec::default_confidence")]
    pub confidence: f64,
    /// Seeds added per look.
    #[serde(default = "AdaptiveSpec::default_batch")]
    pub batch: u64,
    /// The most seeds a cell runs (default: all of `sweep.seeds`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_seeds: Option<u64>,
    /// Stop a law's cell as soon as its sequence lies above or below this rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decide: Option<f64>,
}

impl AdaptiveSpec {
    fn default_confidence() -> f64 {
        0.95
    }

    fn default_batch() -> u64 {
        10
    }
}

impl Default for SweepSpec {
    fn default() -> Self {
        SweepSpec {
            n_sheep: None,
            controllers: vec![Law::lyapunov(), Law::farthest()],
            seeds: vec![1, 100],
            grid: 0.5,
            methods: BTreeMap::new(),
            vary: toml::Table::new(),
            adaptive: None,
        }
    }
}
