//! Experiments: a TOML file (or the embedded default) → [`ExperimentSpec`] (typed sections,
//! [`spec`]) → validated [`Experiment`] → [`Problem`], integrator and output settings.
//!
//! Overrides ([`Override`], from `--set` and the named flags) are applied to the file's table
//! before it is read, so a flag and a file line are the same thing. Every error is one line
//! that names the key and the offending value. `shepherd config` prints an experiment from the
//! one key table ([`keys`]).
//!
//! ```
//! use shepherd::config::Experiment;
//! // The embedded default (Fig. 1a) with two keys overridden, as `--set` does.
//! let exp = Experiment::load(None, &["scenario.n_sheep=20".into(), "model.K1=2.0".into()]).unwrap();
//! assert_eq!(exp.n_sheep(), 20);
//! assert_eq!(exp.problem().unwrap().layout().len(), 2 * 20 + 2);
//! // Bad input is one error naming the key.
//! let e = Experiment::load(None, &["model.m_a=nan".into()]).unwrap_err();
//! assert!(e.to_string().contains("model.m_a"));
//! ```

pub mod keys;
mod resolve;
mod set;
mod source;
pub mod spec;
pub mod team;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use toml::Table;

pub use crate::error::ConfigError;
pub use resolve::dynamics_for;
use resolve::{
    non_negative, positive, resolve_controller, resolve_integrator, resolve_noise,
    resolve_placement, stability_cost, Resolved, EXPENSIVE_STEPS,
};
pub use set::Override;
pub use source::{parse_table, spec_from_table, spec_values, Source};
pub use spec::{
    AdaptiveSpec, DynamicsChoice, ExperimentSpec, Law, PlacementKind, DEFAULT_DT,
    DEFAULT_MAX_STEPS_ADAPTIVE,
};

use crate::control::{Controller, LawContext, ParamValues};
use crate::error::Num;
use crate::integrate::{auto, IntegratorSpec, MethodChoice};
use crate::model::{
    min_pair_distance, place_random_fixing, Layout, ModelParams, ModelSpec, Noise, Swarm, Vec2,
};
use crate::problem::{Problem, ShepherdDynamics};

/// The embedded default experiment's file (Fig. 1a: N = 10, lyapunov), under
/// [`DEFAULT_METHOD`].
pub const DEFAULT_EXPERIMENT: &str = include_str!("../../experiments/fig1a.toml");

/// The embedded default's integrator: `auto`, over the preset's own dopri5 (which keeps the
/// preset's documented bytes), so that `shepherd run --sheep 200` runs the method a stiff
/// swarm needs. At N = 10 auto picks rkc; the run ends as the preset's does (`tests/auto.rs`).
pub const DEFAULT_METHOD: MethodChoice = MethodChoice::Auto;

/// Largest swarm accepted (the pair kernel is O(N²): 10⁵ sheep is ~15 s per RHS call here).
pub const MAX_SHEEP: usize = 100_000;
/// The counts of an experiment and the largest each may be (each at least 1): the one place
/// the ranges are written, for their validation and for the type error of a count given as a
/// negative or fractional number.
pub const COUNTS: [(&str, u64); 4] = [
    ("scenario.n_sheep", MAX_SHEEP as u64),
    ("sweep.n_sheep", MAX_SHEEP as u64),
    ("scenario.n_shepherds", team::MAX_TEAM),
    ("scenario.n_targets", team::MAX_TEAM),
];

/// The largest value of the count `key` ([`COUNTS`]), if it is one.
pub fn count_max(key: &str) -> Option<u64> {
    COUNTS.iter().find(|(k, _)| *k == key).map(|(_, m)| *m)
}

/// Most steps a fixed-step run may need to reach t_max unless a step limit is given.
pub const MAX_FIXED_STEPS: u64 = 1_000_000_000;

/// The longest settled start (`scenario.settle`, seconds): a swarm relaxes in well under a
/// second (its contraction rate is m_a·N), so more is a slip.
pub const MAX_SETTLE: f64 = 1000.0;

/// Default reaching tolerance of ideal sliding.
pub const DEFAULT_SLIDING_TOL: f64 = 1e-9;

fn err<T>(msg: impl Into<String>) -> Result<T, ConfigError> {
    Err(ConfigError::new(msg.into()))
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
    /// The experiment as written (after overrides), from which it was resolved.
    pub spec: ExperimentSpec,
    /// Name used for output files.
    pub name: String,
    /// Model constants.
    pub model: ModelParams,
    /// The model's noise, if it has any (`model.noise`, `model.shepherd_noise`).
    pub noise: Option<Noise>,
    /// Control law.
    pub law: Law,
    /// Its parameter values (`[controller]` keys besides `law`, defaults filled in).
    pub law_params: ParamValues,
    /// Shepherd dynamics of the experiment's own law.
    pub dynamics: ShepherdDynamics,
    /// Sliding reaching tolerance (used by `ideal_sliding`).
    pub sliding_tol: f64,
    /// Initial sheep positions.
    pub placement: Placement,
    /// The shepherds and targets: counts, starts, goals ([`team`]).
    pub team: team::Team,
    /// Integration method (the one `auto` chose, if it was asked for).
    pub integrator: IntegratorSpec,
    /// Why `integrator.method = "auto"` chose it (`None` for a method named in the file).
    pub method_choice: Option<auto::Choice>,
    /// Accepted-step limit.
    pub max_steps: Option<u64>,
    /// Wall-clock budget of a run.
    pub max_wall: Option<f64>,
    /// Threads of one run's RHS (`run.threads`; every core by default).
    pub threads: usize,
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
    /// The CSV holds every sheep's position (`output.csv_sheep`).
    pub csv_sheep: bool,
    /// Write the Rerun recording.
    pub write_rrd: bool,
    /// Write the MCAP recording.
    pub write_mcap: bool,
    /// Settings given that the chosen method or law does not use.
    pub warnings: Vec<String>,
    /// Folder that relative paths of the experiment (its CSV) are read from.
    pub base_dir: PathBuf,
    /// A controller given by a program in place of the law ([`Experiment::with_controller`]).
    pub given: Option<GivenController>,
}

/// A controller given by a program, in place of the experiment's law. Two are equal when they
/// are the same object.
#[derive(Debug, Clone)]
pub struct GivenController(pub Arc<dyn Controller>);

impl PartialEq for GivenController {
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(
            Arc::as_ptr(&self.0) as *const (),
            Arc::as_ptr(&other.0) as *const (),
        )
    }
}

fn is_file_name(s: &str) -> bool {
    !s.is_empty()
        && s != "."
        && s != ".."
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
}

impl Experiment {
    /// The embedded default experiment.
    pub fn default_experiment() -> Result<Self, ConfigError> {
        Experiment::load(None, &[])
    }

    /// The embedded Fig. 1a preset as its file is written (its own dopri5, not
    /// [`DEFAULT_METHOD`]): for studies whose documented numbers were made with it.
    pub fn fig1a_preset() -> Result<Self, ConfigError> {
        Experiment::from_source(Source::read(None)?, &[])
    }

    /// Read an experiment file (the embedded default if `None`), apply `--set` overrides,
    /// validate.
    pub fn load(path: Option<&Path>, sets: &[String]) -> Result<Self, ConfigError> {
        let overrides = sets
            .iter()
            .map(|s| Override::parse(s))
            .collect::<Result<Vec<_>, _>>()?;
        Experiment::load_with(path, &overrides)
    }

    /// For a sweep file loaded to run one experiment (its base): the warning that its
    /// `[sweep]` sizes, laws and seeds do not apply, and what runs instead.
    pub fn ignored_sweep(&self) -> Option<String> {
        let sw = self.spec.sweep.as_ref()?;
        let sizes = sw
            .n_sheep
            .as_ref()
            .map_or(String::new(), |n| format!(" (its sizes {n:?} among them)"));
        Some(format!(
            "[sweep] is ignored by a command that runs one experiment{sizes}: this is N = {}, {}, seed {}",
            self.n_sheep(),
            self.law.as_str(),
            self.seed().map_or("from the CSV".to_string(), |s| s.to_string()),
        ))
    }

    /// [`Experiment::load`] with parsed overrides.
    pub fn load_with(path: Option<&Path>, overrides: &[Override]) -> Result<Self, ConfigError> {
        let source = Source::read(path)?;
        let mut all = Vec::with_capacity(overrides.len() + 1);
        if path.is_none() {
            all.push(Override::new("integrator.method", DEFAULT_METHOD.as_str()));
        }
        all.extend_from_slice(overrides);
        Experiment::from_source(source, &all)
    }

    /// An experiment from its text and overrides, with its load-time warnings.
    fn from_source(source: Source, all: &[Override]) -> Result<Self, ConfigError> {
        let (spec, table) = source.spec(all)?;
        let mut exp = Experiment::resolve(spec, &source.stem, &source.base_dir)?;
        exp.warnings = keys::unused(&table, &exp.spec);
        exp.warnings.extend(exp.run_warnings()?);
        Ok(exp)
    }

    /// What to warn of in running this experiment, whatever file it came from: targets that
    /// share a goal, a switching law in continuous time, an explicit method's cost at its
    /// stability limit. (A file's keys that the law or method ignores are its load's own
    /// warnings.) Every command that runs experiments tells these: `run` and `sweep` alike.
    pub fn run_warnings(&self) -> Result<Vec<String>, ConfigError> {
        let mut w = team::warnings(&self.team, self.stop_radius);
        w.extend(self.switching_warning()?);
        w.extend(self.stability_warning());
        Ok(w)
    }

    /// Validate a spec. `stem` names the experiment if it has no `name`; relative CSV paths
    /// are taken from `base_dir`.
    pub fn resolve(spec: ExperimentSpec, stem: &str, base_dir: &Path) -> Result<Self, ConfigError> {
        let name = match &spec.name {
            None => stem.to_string(),
            Some(s) if is_file_name(s) => s.clone(),
            Some(v) => {
                return err(format!(
                    "name must be a plain file name (letters, digits, - _ .), got {v:?}"
                ))
            }
        };
        let model = ModelParams::resolve(&spec.model)?;
        // The span first: the noise's path is laid over it.
        let t_max = positive("run.t_max", spec.run.t_max)?;
        let noise = resolve_noise(&spec, t_max)?;
        let (law_params, dynamics, chatters) = resolve_controller(&spec, &model, noise.is_some())?;
        let placement = resolve_placement(&spec, base_dir)?;
        let n = match &placement {
            Placement::Random { n_sheep, .. } => *n_sheep,
            Placement::Csv { positions, .. } => positions.len(),
        };
        let team = team::resolve(&spec, n, matches!(placement, Placement::Random { .. }))?;
        let r = &spec.run;
        let Resolved {
            integrator,
            choice,
            max_steps,
        } = resolve_integrator(&spec, n, &model, t_max, chatters, noise.as_ref())?;
        let output_interval = positive("run.output_interval", r.output_interval)?;
        if t_max / output_interval > 1e8 {
            return err(format!(
                "run.output_interval = {} gives more than 1e8 samples over t_max = {}",
                Num(output_interval),
                Num(t_max)
            ));
        }
        if let IntegratorSpec::Euler { dt } | IntegratorSpec::Rk4 { dt } = integrator {
            // A step limit given explicitly says the user means it.
            if t_max / dt > MAX_FIXED_STEPS as f64 && spec.integrator.max_steps.is_none() {
                return err(format!(
                    "integrator.dt = {dt:e} takes {:.1e} steps to run.t_max = {t_max}, more than \
                     {MAX_FIXED_STEPS:.0e}; raise dt, or set integrator.max_steps to allow it",
                    t_max / dt
                ));
            }
        }
        let max_wall = match r.max_wall {
            Some(w) => Some(positive("run.max_wall", w)?),
            None => None,
        };
        let threads = match r.threads {
            Some(t) if t >= 1 => t as usize,
            Some(t) => return err(format!("run.threads = {t}: need at least 1")),
            None => std::thread::available_parallelism().map_or(1, |c| c.get()),
        };
        let settle = non_negative("scenario.settle", spec.scenario.settle)?;
        if settle > MAX_SETTLE {
            return Err(ConfigError::at(
                "scenario.settle",
                format!(
                    "scenario.settle = {} is more than {MAX_SETTLE} s; the swarm is at rest long before",
                    Num(settle)
                ),
            ));
        }
        let e = Experiment {
            name,
            model,
            noise,
            law: spec.controller.law.clone(),
            law_params,
            dynamics,
            sliding_tol: positive("shepherd.sliding_tol", spec.shepherd.sliding_tol)?,
            placement,
            team,
            integrator,
            method_choice: choice,
            max_steps,
            max_wall,
            threads,
            t_max,
            stop_radius: non_negative("run.stop_radius", r.stop_radius)?,
            output_interval,
            collision_distance: non_negative("run.collision_distance", r.collision_distance)?,
            out_dir: spec.output.dir.clone(),
            write_csv: spec.output.csv,
            csv_sheep: spec.output.csv_sheep,
            write_rrd: spec.output.rrd,
            write_mcap: spec.output.mcap,
            warnings: Vec::new(),
            base_dir: base_dir.to_path_buf(),
            given: None,
            spec,
        };
        // Build once so that placement errors surface at load time.
        e.problem()?;
        Ok(e)
    }

    /// The same experiment with the sheep starting at `positions` (row T is the target), in
    /// place of its placement; the positions are checked as a CSV placement's are.
    pub fn with_positions(&self, positions: Vec<Vec2>, origin: &str) -> Result<Self, ConfigError> {
        if positions.len() < 2 {
            return err(format!(
                "{origin}: {} sheep given; a swarm needs at least 2",
                positions.len()
            ));
        }
        if let Some(i) = positions
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return err(format!("{origin}: sheep {i} has a non-finite position"));
        }
        if let Some(t) = self
            .team
            .targets
            .iter()
            .find(|t| t.index >= positions.len())
        {
            return err(format!(
                "{origin}: the target sheep {} needs more than {} sheep",
                t.index,
                positions.len()
            ));
        }
        let mut e = self.clone();
        e.placement = Placement::Csv {
            path: origin.to_string(),
            positions,
        };
        e.problem()?;
        Ok(e)
    }

    /// The same experiment with `sets` (`section.key=value`, as `--set` writes them) applied
    /// to its spec and validated again, as its file would be with those overrides; `origin`
    /// names where they came from in errors (e.g. `sweep.vary`).
    pub fn with_sets(&self, sets: &[String], origin: &str) -> Result<Self, ConfigError> {
        let mut t = Table::try_from(&self.spec).expect("an experiment serialises to TOML");
        for o in sets {
            Override::parse(o)?.apply(&mut t)?;
        }
        let mut spec = spec_from_table(t, origin)?;
        spec.sweep = self.spec.sweep.clone();
        Experiment::resolve(spec, &self.name, &self.base_dir)
    }

    /// The same experiment with its spec changed by `edit`, validated again.
    pub fn with(&self, edit: impl FnOnce(&mut ExperimentSpec)) -> Result<Self, ConfigError> {
        let mut spec = self.spec.clone();
        edit(&mut spec);
        if spec.name.is_none() {
            spec.name = Some(self.name.clone());
        }
        let e = Experiment::resolve(spec, &self.name, &self.base_dir)?;
        match &self.given {
            Some(GivenController(c)) => e.with_controller(c.clone()),
            None => Ok(e),
        }
    }

    /// The spec that `shepherd config` prints: every value explicit, except the constants
    /// derived from others (ℓ_b, γ2).
    pub fn canonical_spec(&self) -> ExperimentSpec {
        let m = &self.model;
        let mut s = self.spec.clone();
        s.name = Some(self.name.clone());
        s.model = ModelSpec {
            m_a: Some(m.m_a),
            m_b: Some(m.m_b),
            big_m_b: Some(m.big_m_b),
            l_b: None,
            gamma1: Some(m.gamma1),
            gamma2: None,
            l_y: Some(m.l_y),
            k1: Some(m.k1),
            noise: self.spec.model.noise,
            shepherd_noise: self.spec.model.shepherd_noise,
        };
        s.scenario.placement = Some(keys::placement(&s));
        s.integrator.max_steps = Some(self.max_steps.unwrap_or(0));
        s.controller.params = self
            .law_params
            .iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        s
    }

    /// The experiment as a commented TOML file that loads back to the same experiment.
    pub fn to_commented_toml(&self) -> String {
        keys::render(self)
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

    /// SHA-256 of the experiment's canonical TOML: the values of its resolved text, as a
    /// sweep's manifest compares them ([`spec_values`]), serialised in a fixed order — so the
    /// comments, layout and key order of the file it came from do not count, and an
    /// experiment read back from a manifest hashes as the file did; and only the values that
    /// decide the run's results: `[output]` (where and what it writes) and `run.threads`
    /// (which gives the same bits on any count) are left out.
    pub fn sha256(&self) -> String {
        let mut values = spec_values(&self.to_commented_toml()).unwrap_or_default();
        values.remove("output");
        if let Some(toml::Value::Table(run)) = values.get_mut("run") {
            run.remove("threads");
        }
        crate::provenance::sha256_hex(&toml::to_string(&values).unwrap_or_default())
    }

    /// What made a run of this experiment: the process's build and the experiment's hash
    /// and seed.
    pub fn provenance(&self) -> crate::provenance::Provenance {
        crate::provenance::Provenance::of_run(self.sha256(), self.seed())
    }

    /// Whether the experiment's law steers by y_d = K1·x_T ([`Controller`]s a program gives
    /// are taken to, as a law of one's own is): what reports K1's line and V.
    pub fn uses_k1(&self) -> bool {
        self.given.is_some() || self.law.law().uses_k1()
    }

    /// The experiment's controller: the one a program gave ([`Experiment::with_controller`]),
    /// else its law built with its parameters and the model's constants.
    pub fn controller(&self) -> Result<Arc<dyn Controller>, ConfigError> {
        match &self.given {
            Some(GivenController(c)) => Ok(c.clone()),
            None => self.law.law().build(&self.law_params, &self.law_context()),
        }
    }

    /// The integrator with its settings, and why `auto` chose it if it did: `rkc rtol=1e-6
    /// atol=1e-9 (auto: stiff: m_a·N = 100 ≥ 20)`.
    pub fn integrator_description(&self) -> String {
        match &self.method_choice {
            None => self.integrator.describe(),
            Some(c) => format!("{} (auto: {})", self.integrator.describe(), c.reason),
        }
    }

    /// The warning that an explicit method's stability limit makes the run expensive (more
    /// than 10⁶ steps, the step limit not reached): `None` otherwise.
    pub fn stability_warning(&self) -> Option<String> {
        let stiffness = crate::model::conditions::stiffness(&self.model, self.n_sheep());
        let (what, steps) = stability_cost(&self.integrator, stiffness, self.t_max)?;
        (steps > EXPENSIVE_STEPS).then(|| {
            format!("{what}: rkc or bdf take far fewer (integrator.method = \"auto\" chooses)")
        })
    }

    /// The warning that the law switches ([`Controller::switching`]) and is applied in
    /// continuous time (no `controller.sample_period`).
    pub fn switching_warning(&self) -> Result<Option<String>, ConfigError> {
        // An SDE method's fixed step holds the law over each step: its steps cannot collapse.
        if self.spec.controller.sample_period.is_some() || self.integrator.method().is_stochastic()
        {
            return Ok(None);
        }
        let c = self.controller()?;
        Ok(c.switching(&self.law_context()).map(|what| {
            format!(
                "law {} switches {what} as distances cross; applied in continuous time it can \
                 chatter on the switching surface (the steps collapse and the run ends at \
                 integrator.max_steps): set controller.sample_period to hold it between \
                 samples as a digital controller does, e.g. to this run's output interval \
                 (controller.sample_period = {}: the law then acts at the pace the run is \
                 recorded)",
                c.name(),
                crate::error::Num(self.output_interval)
            )
        }))
    }

    /// What the experiment's law is built for: the model, the sample period, the team's
    /// sizes.
    pub fn law_context(&self) -> LawContext {
        LawContext {
            model: self.model,
            sample_period: self.spec.controller.sample_period,
            n_shepherds: self.n_shepherds(),
            n_targets: self.n_targets(),
        }
    }

    /// Number of shepherds M.
    pub fn n_shepherds(&self) -> usize {
        self.team.shepherd_starts.len()
    }

    /// Number of target sheep K.
    pub fn n_targets(&self) -> usize {
        self.team.targets.len()
    }

    /// The index of the first target sheep (the only one of a one-target run).
    pub fn target(&self) -> usize {
        self.team.targets[0].index
    }

    /// The same experiment run by `controller` in place of its law: `run`, the recorders,
    /// `compare` and the figures then use it as they use a built-in law. The shepherd
    /// dynamics follow what it declares (`shepherd.dynamics = "auto"` slides on its surface
    /// if it has one; `"ideal_sliding"` is refused for a law without one).
    pub fn with_controller(&self, controller: Arc<dyn Controller>) -> Result<Self, ConfigError> {
        let mut e = self.clone();
        e.dynamics = dynamics_for(
            self.spec.shepherd.dynamics,
            self.sliding_tol,
            controller.as_ref(),
            self.spec.controller.sample_period,
            self.noise.is_some(),
        )?;
        e.given = Some(GivenController(controller));
        e.problem()?;
        Ok(e)
    }

    /// Whether the experiment can be integrated with ideal sliding: its controller declares a
    /// sliding surface and acts continuously (a held law has no sliding mode), on a
    /// deterministic model ([`dynamics_for`]).
    pub fn can_slide(&self) -> bool {
        self.noise.is_none()
            && self.spec.controller.sample_period.is_none()
            && self.controller().is_ok_and(|c| c.surface().is_some())
    }

    /// Initial sheep positions: the placement's, relaxed for `scenario.settle` seconds
    /// without the shepherds if that is set ([`crate::problem::settle`], by the experiment's
    /// own integrator).
    pub fn sheep_positions(&self) -> Result<Vec<Vec2>, ConfigError> {
        let placed = self.placed_positions()?;
        let settle = self.spec.scenario.settle;
        if settle == 0.0 {
            return Ok(placed);
        }
        crate::problem::settle(self.model, &placed, settle, &self.integrator).map_err(|e| {
            ConfigError::at(
                "scenario.settle",
                format!(
                    "the swarm could not be settled for scenario.settle = {}: {e}",
                    Num(settle)
                ),
            )
        })
    }

    /// The placement's sheep positions, as placed.
    fn placed_positions(&self) -> Result<Vec<Vec2>, ConfigError> {
        match &self.placement {
            Placement::Csv { positions, .. } => Ok(positions.clone()),
            Placement::Random {
                n_sheep,
                seed,
                side,
                min_separation,
                ..
            } => place_random_fixing(
                *n_sheep,
                &self.team.target_starts,
                *seed,
                *side,
                *min_separation,
            ),
        }
    }

    /// The problem this experiment describes.
    pub fn problem(&self) -> Result<Problem, ConfigError> {
        let controller = self.controller()?;
        let dynamics = self.dynamics;
        let sheep = self.sheep_positions()?;
        let layout = Layout::team(sheep.len(), self.n_shepherds());
        let (xs, ys): (Vec<f64>, Vec<f64>) = sheep.iter().map(|p| (p[0], p[1])).unzip();
        let d0 = min_pair_distance(&xs, &ys);
        if d0 <= self.collision_distance {
            return err(format!(
                "two sheep start {} apart, not more than run.collision_distance = {} (Theorem 1 needs x_i(0) ≠ x_j(0))",
                Num(d0),
                Num(self.collision_distance)
            ));
        }
        team::check_starts(&sheep, &self.team, self.collision_distance)?;
        Ok(Problem {
            name: self.name.clone(),
            swarm: Swarm::herded(self.model, layout.n, layout.m).with_threads(self.threads),
            controller,
            dynamics,
            targets: self.team.targets.clone(),
            initial: layout.pack_team(&sheep, &self.team.shepherd_starts),
            seed: self.seed(),
            t_max: self.t_max,
            stop_radius: self.stop_radius,
            output_interval: self.output_interval,
            collision_distance: self.collision_distance,
            sample_period: self.spec.controller.sample_period,
            method_choice: self.method_choice.as_ref().map(auto::Choice::describe),
            // Hashing renders the whole experiment: left to the runs that record it.
            experiment_sha256: None,
            settled_from: (self.model.transient() - self.spec.scenario.settle).max(0.0),
            noise: self.noise,
        })
    }
}
