//! Shepherd controllers: the law u_y that sets ẏ (eq. `u_y`), and the registry of named laws.
//!
//! Two levels, as a user meets them:
//! - a [`Controller`] is a law with its constants fixed: it maps what the shepherd observes
//!   ([`ControlInput`]) to a velocity, and declares its sliding surface if it has one
//!   ([`SlidingSurface`]; the ideal-sliding dynamics follow the surface it declares);
//! - a [`ControlLaw`] is a named factory: its parameters ([`Param`], the `[controller]` keys
//!   besides `law`) and how to build a [`Controller`] from their values and the model.
//!
//! Laws are found by name in one process-wide registry ([`register`], [`lookup`]); the
//! built-in laws ([`builtin`]) are registered the same way a user's law is, so a
//! law defined outside this crate runs through `run`, the recorders, `compare`, `sweep` and
//! the figures exactly as they do. Integrators never see controllers; the problem's RHS calls
//! them.

mod arc;
mod farthest;
mod lyapunov;

use std::collections::BTreeMap;
use std::fmt::Debug;

use serde::{Deserialize, Serialize};
use std::sync::{Arc, OnceLock, RwLock};

pub use arc::{ArcFormation, LyapunovArc};
pub use farthest::{Farthest, FarthestAssigned, FarthestSectors};
pub use lyapunov::{lyapunov_v, Lyapunov, LyapunovSampled};

use crate::error::ConfigError;
use crate::model::{ModelParams, Vec2};

/// Read access to every sheep position at the instant of a control call: slices of the state
/// itself (x coordinates, then y coordinates, sheep order), so nothing is allocated or copied.
/// The slices hold the field's coordinates; [`SwarmView::position`] gives a sheep in the law's
/// frame, whose origin is the target's goal (the paper's goal at the origin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwarmView<'a> {
    /// x coordinates of the sheep (the field's).
    pub xs: &'a [f64],
    /// y coordinates of the sheep (the field's).
    pub ys: &'a [f64],
    /// Index of the target sheep T.
    pub target: usize,
    /// The target's goal: the origin of the law's frame (`[0, 0]` unless `scenario.goals`
    /// moves it).
    pub origin: Vec2,
}

impl SwarmView<'_> {
    /// Number of sheep N.
    pub fn len(&self) -> usize {
        self.xs.len()
    }

    /// Whether there are no sheep (never, in a valid problem).
    pub fn is_empty(&self) -> bool {
        self.xs.is_empty()
    }

    /// Position of sheep `i` in the law's frame (relative to the target's goal).
    pub fn position(&self, i: usize) -> Vec2 {
        [self.xs[i] - self.origin[0], self.ys[i] - self.origin[1]]
    }
}

/// One target of the task: a sheep that must reach its goal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// The sheep's index.
    pub index: usize,
    /// Where it must go (the paper's origin by default).
    pub goal: Vec2,
}

impl Target {
    /// The target at `x` relative to its goal (the paper's x_T, whose goal is the origin).
    pub fn from_goal(&self, x: Vec2) -> Vec2 {
        [x[0] - self.goal[0], x[1] - self.goal[1]]
    }

    /// Its distance to its goal at `x`: |x_T| for the paper's one target.
    pub fn distance(&self, x: Vec2) -> f64 {
        norm(self.from_goal(x))
    }
}

/// The target shepherd `j` works on when a law does not choose for itself, among `k` targets:
/// target j mod K (shepherd j on target j when M = K). The sliding surfaces, the tracking
/// error and V of a team are taken over this assignment.
pub fn assigned(j: usize, k: usize) -> usize {
    j % k
}

/// What the law of a team may use at one instant: every target (its position, the swarm's
/// force on it and its velocity), every shepherd and every sheep. Building one is O(K·N); a
/// one-shepherd law acts on it through [`TeamInput::input`], what shepherd j knows of its
/// target as the paper's shepherd knows its one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeamInput<'a> {
    /// The targets, in order.
    pub targets: &'a [Target],
    /// w_k = f_aT + f_bT on each target (eq. `wt`, without any shepherd's push).
    pub w: &'a [Vec2],
    /// ẋ_k, each target's velocity (every shepherd's push included, eq. `dotxt`).
    pub xdot: &'a [Vec2],
    /// The shepherds' positions, (x, y) of each in order (the field's coordinates).
    pub shepherds: &'a [f64],
    /// x coordinates of every sheep (the field's).
    pub xs: &'a [f64],
    /// y coordinates of every sheep (the field's).
    pub ys: &'a [f64],
    /// The model's constants (for the shepherds' pushes, eq. `fyi`).
    pub model: &'a ModelParams,
}

impl<'a> TeamInput<'a> {
    /// Number of shepherds M.
    pub fn n_shepherds(&self) -> usize {
        self.shepherds.len() / 2
    }

    /// Number of targets K.
    pub fn n_targets(&self) -> usize {
        self.targets.len()
    }

    /// Position of shepherd `j` (the field's coordinates).
    pub fn shepherd(&self, j: usize) -> Vec2 {
        [self.shepherds[2 * j], self.shepherds[2 * j + 1]]
    }

    /// Position of target `k` (the field's coordinates).
    pub fn target_position(&self, k: usize) -> Vec2 {
        let i = self.targets[k].index;
        [self.xs[i], self.ys[i]]
    }

    /// The target shepherd `j` works on unless the law chooses ([`assigned`]).
    pub fn assigned(&self, j: usize) -> usize {
        assigned(j, self.targets.len())
    }

    /// What shepherd `j` knows of its assigned target ([`TeamInput::input_on`]).
    pub fn input(&self, j: usize) -> ControlInput<'a> {
        self.input_on(j, self.assigned(j))
    }

    /// What shepherd `j` knows of target `k`, in the frame of k's goal: x_T and y relative
    /// to it, w_T the swarm's force on the target plus the other shepherds' pushes (what is
    /// not shepherd j's own doing: eq. `wt` for a team, summed in shepherd order), and ẋ_T its
    /// velocity. With one shepherd and one target, exactly the paper's inputs.
    pub fn input_on(&self, j: usize, k: usize) -> ControlInput<'a> {
        let t = self.targets[k];
        let (x, g) = (self.target_position(k), t.goal);
        let mut w = self.w[k];
        for l in (0..self.n_shepherds()).filter(|&l| l != j) {
            let y = self.shepherd(l);
            let f = crate::model::forces::f_y(self.model, [x[0] - y[0], x[1] - y[1]]);
            w = [w[0] + f[0], w[1] + f[1]];
        }
        let y = self.shepherd(j);
        ControlInput {
            x_t: [x[0] - g[0], x[1] - g[1]],
            y: [y[0] - g[0], y[1] - g[1]],
            w_t: w,
            xdot_t: self.xdot[k],
            swarm: SwarmView {
                xs: self.xs,
                ys: self.ys,
                target: t.index,
                origin: g,
            },
        }
    }
}

/// What a controller may use. The first four fields are what the paper's shepherd knows
/// (target position, shepherd position, the target's interaction force w_T of eq. `wt` and its
/// velocity ẋ_T of eq. `dotxt`; computing them is O(N)), positions relative to the target's
/// goal (the paper's origin); `swarm` gives laws that need more (e.g. "collect the farthest
/// sheep") every position, at no extra cost. In a team, shepherd j's input on its target
/// ([`TeamInput::input`]) counts the other shepherds' pushes into w_T.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput<'a> {
    /// Target position x_T.
    pub x_t: Vec2,
    /// Shepherd position y.
    pub y: Vec2,
    /// w_T = f_aT + f_bT.
    pub w_t: Vec2,
    /// ẋ_T = w_T + f_yT.
    pub xdot_t: Vec2,
    /// All sheep positions.
    pub swarm: SwarmView<'a>,
}

/// A sliding surface y = φ(x_T) of a sliding-mode law: the set where the tracking error
/// e = φ(x_T) − y vanishes. On it, the ideal-sliding (Filippov) dynamics replace the
/// switching law by the equivalent control ẏ = Dφ(x_T)·ẋ_T, which keeps e = 0.
pub trait SlidingSurface: Debug + Send + Sync {
    /// e = φ(x_T) − y.
    fn error(&self, x_t: Vec2, y: Vec2) -> Vec2;
    /// The point φ(x_T) of the surface (where the shepherd is put on reaching it).
    fn point(&self, x_t: Vec2) -> Vec2;
    /// The equivalent control Dφ(x_T)·v for a target velocity v = ẋ_T. The RHS's Jacobian
    /// products use it too (with v the target rows of J·v: exact for a linear φ, the
    /// linearisation in ẋ_T otherwise).
    fn equivalent_control(&self, x_t: Vec2, v: Vec2) -> Vec2;
    /// |Dφ(x_T)·ẋ_T|, the speed sliding needs (override to keep a law's own arithmetic).
    fn equivalent_speed(&self, x_t: Vec2, xdot_t: Vec2) -> f64 {
        norm(self.equivalent_control(x_t, xdot_t))
    }
}

/// The surface y = k·x_T (eq. `ey` with k = K1: e_y = K1·x_T − y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledTarget {
    /// The factor k.
    pub k: f64,
}

impl SlidingSurface for ScaledTarget {
    fn error(&self, x_t: Vec2, y: Vec2) -> Vec2 {
        [self.k * x_t[0] - y[0], self.k * x_t[1] - y[1]]
    }
    fn point(&self, x_t: Vec2) -> Vec2 {
        [self.k * x_t[0], self.k * x_t[1]]
    }
    fn equivalent_control(&self, _x_t: Vec2, v: Vec2) -> Vec2 {
        [self.k * v[0], self.k * v[1]]
    }
    fn equivalent_speed(&self, _x_t: Vec2, xdot_t: Vec2) -> f64 {
        self.k * norm(xdot_t)
    }
}

/// A shepherd control law with its constants fixed.
pub trait Controller: Debug + Send + Sync {
    /// The name used in summaries and recordings (the law's registered name).
    fn name(&self) -> &str;

    /// The shepherd velocity u_y. A law that is not defined at a state returns NaN there: the
    /// run then stops as `controller_non_finite` at that time (a panic stops it as
    /// `controller_error`).
    fn control(&self, s: &ControlInput<'_>) -> Vec2;

    /// A sliding-mode law's surface; `None` (the default) for laws without one, which are
    /// always integrated raw.
    fn surface(&self) -> Option<&dyn SlidingSurface> {
        None
    }

    /// Shepherd `j`'s sliding surface: the law's [`Controller::surface`] for every shepherd by
    /// default. A law whose shepherds play different roles (one on eq. `uy`, the others in a
    /// formation) gives it to some only; the others are integrated raw.
    fn surface_of(&self, _j: usize) -> Option<&dyn SlidingSurface> {
        self.surface()
    }

    /// For a sliding-mode law on its surface: the magnitude |u_y| of the switching control at
    /// this state. The ideal-sliding dynamics stay on the surface while the sliding margin
    /// |u_y| − |Dφ·ẋ_T| ≥ 0. `None` for laws without a sliding surface.
    fn sliding_gain(&self, _s: &ControlInput<'_>) -> Option<f64> {
        None
    }

    /// The velocities of a team's shepherds, one per shepherd into `out` (as many as
    /// [`TeamInput::n_shepherds`]). The default runs [`Controller::control`] for each shepherd
    /// j on its assigned target ([`TeamInput::input`]): a one-shepherd law drives a team, each
    /// shepherd on its own target, and with one shepherd this is `control` itself. A law that
    /// coordinates its shepherds (which target each chases) overrides it.
    fn control_team(&self, s: &TeamInput<'_>, out: &mut [Vec2]) {
        for (j, u) in out.iter_mut().enumerate() {
            *u = self.control(&s.input(j));
        }
    }

    /// What the law switches, if its velocity jumps as the state crosses a surface of its own
    /// (which target a shepherd chases), for a team of `ctx`'s size; `None` (the default) for
    /// a law continuous away from its singularities and its sliding surface. Integrated in
    /// continuous time a switching rule can chatter: where the flow on both sides points at
    /// the switching surface the state stays on it and every step crosses it, so the steps
    /// collapse. The experiment warns of it unless `controller.sample_period` holds the
    /// velocity between samples, as a digital controller would.
    fn switching(&self, _ctx: &LawContext) -> Option<String> {
        None
    }

    /// A failure the law reports itself, once it has failed: a Python law keeps the exception
    /// it raised (`"ValueError: …"`) and returns NaN from then on. The run then stops as
    /// `controller_error` with this message instead of as the integrator's failure that the
    /// NaN would cause. `None` (the default) for laws that cannot fail so.
    fn failure(&self) -> Option<String> {
        None
    }

    /// The role shepherd `j` of `m` plays on `k` targets, when the law gives its shepherds
    /// different ones (`"eq. uy"`, `"arc +45°"`): the recordings label each shepherd with it.
    /// `None` (the default) for a law whose shepherds are alike.
    fn role(&self, _j: usize, _m: usize, _k: usize) -> Option<String> {
        None
    }
}

/// Where a parameter's values must lie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Domain {
    /// Any finite number.
    Finite,
    /// A finite number ≥ 0.
    NonNegative,
    /// A finite number > 0.
    Positive,
}

/// One parameter of a law: the key `controller.<key>` of an experiment file.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// The key within `[controller]`.
    pub key: String,
    /// The value a file that does not give the key gets.
    pub default: f64,
    /// What it means (one line, shown by `shepherd config`).
    pub doc: String,
    /// Its allowed values.
    pub domain: Domain,
}

impl Param {
    /// A parameter `key` with a default, a one-line meaning and a domain.
    pub fn new(key: &str, default: f64, doc: &str, domain: Domain) -> Self {
        Param {
            key: key.into(),
            default,
            doc: doc.into(),
            domain,
        }
    }

    /// `v` if it lies in the domain, else an error naming `controller.<key>`.
    pub fn check(&self, v: f64) -> Result<f64, ConfigError> {
        let (ok, what) = match self.domain {
            Domain::Finite => (v.is_finite(), "a finite number"),
            Domain::NonNegative => (v.is_finite() && v >= 0.0, "a finite number ≥ 0"),
            Domain::Positive => (v.is_finite() && v > 0.0, "a positive finite number"),
        };
        let key = format!("controller.{}", self.key);
        if ok {
            Ok(v)
        } else {
            Err(ConfigError::at(
                &key,
                format!("{key} must be {what}, got {}", crate::error::Num(v)),
            ))
        }
    }
}

/// A law's parameter values, every declared parameter present (given or defaulted), checked
/// against its domain.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParamValues(BTreeMap<String, f64>);

impl ParamValues {
    /// The value of parameter `key` (NaN if the law declares no such parameter).
    pub fn get(&self, key: &str) -> f64 {
        self.0.get(key).copied().unwrap_or(f64::NAN)
    }

    /// The values by key.
    pub fn iter(&self) -> impl Iterator<Item = (&str, f64)> {
        self.0.iter().map(|(k, v)| (k.as_str(), *v))
    }

    /// `given` values for `law`'s parameters, with defaults for the rest; a value outside its
    /// domain is refused. Keys that `law` does not declare are left to the caller.
    pub fn resolve(
        law: &dyn ControlLaw,
        given: &BTreeMap<String, f64>,
    ) -> Result<Self, ConfigError> {
        let mut values = BTreeMap::new();
        for p in law.params() {
            let v = given.get(&p.key).copied().unwrap_or(p.default);
            values.insert(p.key.clone(), p.check(v)?);
        }
        Ok(ParamValues(values))
    }
}

/// The version of the built-in laws: this crate's.
pub const BUILTIN_VERSION: &str = concat!("shepherd ", env!("CARGO_PKG_VERSION"));

/// What a law that declares no version gives ([`ControlLaw::version`]).
pub const UNVERSIONED: &str = "unversioned";

/// What a study records of a law, to tell whether the runs a folder holds are this law's: its
/// name, the version it declares ([`ControlLaw::version`]: the crate's for the built-in laws,
/// a fingerprint of the function for a Python law) and its parameter values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LawIdentity {
    /// The registered name.
    pub name: String,
    /// Its declared version or fingerprint.
    pub version: String,
    /// Its parameter values (`controller.<key>`, defaults filled in).
    pub params: BTreeMap<String, f64>,
}

impl LawIdentity {
    /// The identity of `law` with parameter values `values`.
    pub fn of(law: &dyn ControlLaw, values: &ParamValues) -> Self {
        LawIdentity {
            name: law.name().to_string(),
            version: law.version(),
            params: values.iter().map(|(k, v)| (k.to_string(), v)).collect(),
        }
    }
}

impl std::fmt::Display for LawIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}", self.name, self.version)?;
        for (k, v) in &self.params {
            write!(f, ", {k} = {v}")?;
        }
        f.write_str(")")
    }
}

/// Why records made with the laws `recorded` are not runs of the laws `now` (`None`: they
/// are): the first law of `now` whose identity differs, with both. Records that name no
/// identity at all (a folder written before studies recorded them) pass for the built-in laws
/// only, which were this crate's.
pub fn identity_mismatch(recorded: &[LawIdentity], now: &[LawIdentity]) -> Option<String> {
    for law in now {
        match recorded.iter().find(|r| r.name == law.name) {
            Some(r) if r == law => {}
            Some(r) => {
                return Some(format!(
                    "its runs of law {} were made by {r}, this one is {law}",
                    law.name
                ))
            }
            None if recorded.is_empty() && law.version == BUILTIN_VERSION => {}
            None => {
                return Some(format!(
                    "it does not record which {} made its runs (written before studies \
                     recorded their laws), this one is {law}",
                    law.name
                ))
            }
        }
    }
    None
}

/// A named law: what `[controller] law = "name"` selects. Register one with [`register`].
pub trait ControlLaw: Debug + Send + Sync {
    /// The name in experiment files, summaries and studies (letters, digits, `_`, `-`).
    fn name(&self) -> &str;
    /// One line on what the law is (shown by `shepherd config` and `--help`).
    fn describe(&self) -> &str;
    /// Its parameters, the `[controller]` keys besides `law`.
    fn params(&self) -> &[Param];
    /// The controller for these parameter values in this experiment (its model constants,
    /// its sample period); a combination the law cannot work with is refused with a message
    /// naming the key.
    fn build(
        &self,
        values: &ParamValues,
        ctx: &LawContext,
    ) -> Result<Arc<dyn Controller>, ConfigError>;

    /// Which version of the law this is: studies record it with the runs they keep, and a
    /// resumed or merged study whose law's version differs from its records' refuses them.
    /// Give one for a law of your own, and change it when its behaviour changes; the default
    /// is [`UNVERSIONED`] (the name and parameter values are then all a study can compare).
    /// The built-in laws give [`BUILTIN_VERSION`]; a Python law gives a fingerprint of its
    /// function, taken when asked (so a change to what it reads shows).
    fn version(&self) -> String {
        UNVERSIONED.to_string()
    }

    /// Whether the law steers by the desired position y_d = K1·x_T of eq. `ey`: then
    /// `model.K1`, the conditions' line on it and V of eq. `V` (that law's Lyapunov function)
    /// are the law's own, and are reported with its runs. The baselines do not (K1 is then
    /// ignored, with a warning, and V is left out of the human summary). A law of your own
    /// may read K1 from its context: the default is true.
    fn uses_k1(&self) -> bool {
        true
    }
}

/// What a law is built for, besides its own parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawContext {
    /// The model's constants (Section II, and K1 of eq. `ey`).
    pub model: ModelParams,
    /// The sample period of a sampled-data run (`controller.sample_period`), if any.
    pub sample_period: Option<f64>,
    /// Shepherds M of the team (1: the paper's one shepherd).
    pub n_shepherds: usize,
    /// Targets K (1: the paper's one target).
    pub n_targets: usize,
}

impl LawContext {
    /// The context of a one-shepherd, one-target run.
    pub fn single(model: ModelParams, sample_period: Option<f64>) -> Self {
        LawContext {
            model,
            sample_period,
            n_shepherds: 1,
            n_targets: 1,
        }
    }
}

/// How a [`FnLaw`] builds its controller.
pub type BuildFn =
    dyn Fn(&ParamValues, &LawContext) -> Result<Arc<dyn Controller>, ConfigError> + Send + Sync;

/// How a [`FnLaw`] tells its version ([`ControlLaw::version`]).
pub type VersionFn = dyn Fn() -> String + Send + Sync;

/// A law given by its name, description, parameters and a function that builds its
/// controller: the built-in laws are these, and it is the shortest way to write one.
pub struct FnLaw {
    name: String,
    describe: String,
    params: Vec<Param>,
    build: Box<BuildFn>,
    version: Box<VersionFn>,
    uses_k1: bool,
}

impl FnLaw {
    /// The law `name` (one line `describe`), taking `params`, built by `build`.
    pub fn new(
        name: &str,
        describe: &str,
        params: Vec<Param>,
        build: impl Fn(&ParamValues, &LawContext) -> Result<Arc<dyn Controller>, ConfigError>
            + Send
            + Sync
            + 'static,
    ) -> Self {
        FnLaw {
            name: name.into(),
            describe: describe.into(),
            params,
            build: Box::new(build),
            version: Box::new(|| UNVERSIONED.to_string()),
            uses_k1: true,
        }
    }

    /// The same law, declaring that it does not steer by y_d = K1·x_T
    /// ([`ControlLaw::uses_k1`]).
    pub fn without_k1(mut self) -> Self {
        self.uses_k1 = false;
        self
    }

    /// The same law, declaring `version` ([`ControlLaw::version`]).
    pub fn with_version(self, version: &str) -> Self {
        let v = version.to_string();
        self.with_version_fn(move || v.clone())
    }

    /// The same law, telling its version by calling `version` each time it is asked (a
    /// fingerprint of something that may change, such as a Python function).
    pub fn with_version_fn(mut self, version: impl Fn() -> String + Send + Sync + 'static) -> Self {
        self.version = Box::new(version);
        self
    }
}

impl Debug for FnLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FnLaw({})", self.name)
    }
}

impl ControlLaw for FnLaw {
    fn name(&self) -> &str {
        &self.name
    }
    fn describe(&self) -> &str {
        &self.describe
    }
    fn params(&self) -> &[Param] {
        &self.params
    }
    fn build(
        &self,
        values: &ParamValues,
        ctx: &LawContext,
    ) -> Result<Arc<dyn Controller>, ConfigError> {
        (self.build)(values, ctx)
    }
    fn version(&self) -> String {
        (self.version)()
    }
    fn uses_k1(&self) -> bool {
        self.uses_k1
    }
}

type Registry = RwLock<Vec<Arc<dyn ControlLaw>>>;

fn registry() -> &'static Registry {
    static REGISTRY: OnceLock<Registry> = OnceLock::new();
    REGISTRY.get_or_init(|| RwLock::new(builtin()))
}

/// The laws this crate defines, in the order they are registered before any other.
pub fn builtin() -> Vec<Arc<dyn ControlLaw>> {
    [
        lyapunov::law(),
        farthest::law(),
        lyapunov::sampled_law(),
        farthest::assigned_law(),
        arc::law(),
        arc::lyapunov_arc_law(),
        farthest::sectors_law(),
    ]
    .map(|l| Arc::new(l.with_version(BUILTIN_VERSION)) as Arc<dyn ControlLaw>)
    .into()
}

/// Whether `name` is one of the crate's own laws ([`builtin`]): they cannot be replaced, and
/// each is a function of the state alone (no memory between calls, no outside input).
pub fn is_builtin(name: &str) -> bool {
    builtin().iter().any(|b| b.name() == name)
}

fn is_law_name(s: &str) -> bool {
    !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// Makes `law` available by its name to experiment files, `--controller`, sweeps and the rest.
/// A name already registered is refused (a law cannot be replaced while experiments may hold
/// it), as is a name that is not letters, digits, `_` and `-`, or a parameter named `law`.
pub fn register(law: Arc<dyn ControlLaw>) -> Result<(), ConfigError> {
    register_as(law, false)
}

/// [`register`], replacing a law of the same name that a program registered (a notebook cell
/// run again); the crate's own laws cannot be replaced. Experiments already loaded keep the
/// law they were loaded with; a study started afterwards records the new law's version.
pub fn register_replacing(law: Arc<dyn ControlLaw>) -> Result<(), ConfigError> {
    register_as(law, true)
}

fn register_as(law: Arc<dyn ControlLaw>, replace: bool) -> Result<(), ConfigError> {
    let name = law.name().to_string();
    if !is_law_name(&name) {
        return Err(ConfigError::new(format!(
            "a controller's name must be letters, digits, _ and -, got \"{name}\""
        )));
    }
    let mut seen = std::collections::BTreeSet::new();
    for p in law.params() {
        let reserved = p.key == "law" || p.key == "sample_period";
        if reserved || !is_law_name(&p.key) || !seen.insert(p.key.as_str()) {
            return Err(ConfigError::new(format!(
                "controller {name}: parameter \"{}\" is reserved, repeated or not a plain key",
                p.key
            )));
        }
        p.check(p.default)?;
    }
    let mut laws = registry().write().unwrap_or_else(|e| e.into_inner());
    match laws.iter().position(|l| l.name() == name) {
        Some(_) if replace && is_builtin(&name) => Err(ConfigError::new(format!(
            "\"{name}\" is a built-in controller and cannot be replaced; register yours \
                 under another name"
        ))),
        Some(at) if replace => {
            laws[at] = law;
            Ok(())
        }
        Some(_) => Err(ConfigError::new(format!(
            "a controller named \"{name}\" is already registered (to replace it: replace=True \
             in Python, register_replacing in Rust)"
        ))),
        None => {
            laws.push(law);
            Ok(())
        }
    }
}

/// The law registered as `name`.
pub fn lookup(name: &str) -> Result<Arc<dyn ControlLaw>, ConfigError> {
    let laws = registry().read().unwrap_or_else(|e| e.into_inner());
    laws.iter()
        .find(|l| l.name() == name)
        .cloned()
        .ok_or_else(|| {
            ConfigError::at(
                "controller.law",
                format!("\"{name}\" is not a controller ({})", names(&laws)),
            )
        })
}

/// Every registered law, built-in ones first, then in order of registration.
pub fn laws() -> Vec<Arc<dyn ControlLaw>> {
    registry().read().unwrap_or_else(|e| e.into_inner()).clone()
}

fn names(laws: &[Arc<dyn ControlLaw>]) -> String {
    laws.iter().map(|l| l.name()).collect::<Vec<_>>().join(", ")
}

pub(crate) fn norm(v: Vec2) -> f64 {
    v[0].hypot(v[1])
}
