//! Observers of a run: they receive samples and events from the driver, never the integrator.
//!
//! The driver calls [`Observer::begin`] once, then [`Observer::observe`] at every output time
//! and at every event's instant (in time order), [`Observer::event`] for each event, and
//! [`Observer::finish`] once with the summary, also when the run failed. A `Vec` of boxed
//! observers is itself an observer that fans out. The recorders that write files are in
//! [`crate::record`]; [`Trace`] keeps a run in memory.

use serde::Serialize;

pub use crate::error::ObserveError;
pub use crate::summary::{Event, EventKind, Summary};

use crate::model::{Layout, Vec2};
use crate::problem::Mode;

/// What a recorder may want to know before the first sample.
#[derive(Debug, Clone, Serialize)]
pub struct RunMeta {
    /// Experiment name.
    pub name: String,
    /// Number of sheep.
    pub n_sheep: usize,
    /// Target index (the first target's).
    pub target: usize,
    /// Every target: its sheep and its goal.
    pub targets: Vec<crate::control::Target>,
    /// Number of shepherds M.
    pub n_shepherds: usize,
    /// Controller name.
    pub controller: String,
    /// The role each shepherd plays in the law, in shepherd order, where the law gives its
    /// shepherds different ones ([`crate::control::Controller::role`]; `None` otherwise).
    pub roles: Vec<Option<String>>,
    /// Shepherd dynamics name.
    pub shepherd_dynamics: String,
    /// Integrator description.
    pub integrator: String,
    /// Random seed, if the placement was random.
    pub seed: Option<u64>,
    /// Stop radius.
    pub stop_radius: f64,
    /// End of the time span.
    pub t_max: f64,
    /// SHA-256 of the experiment's canonical TOML, if the run came from an experiment.
    pub experiment_sha256: Option<String>,
    /// The model's noise, if it has any.
    pub noise: Option<crate::model::Noise>,
}

impl RunMeta {
    /// What the run is, as (key, value) pairs: every recording stores these (the `.rrd` as its
    /// properties, the MCAP file as its metadata): the run's keys (a team's size and roles
    /// too, a noisy run's σ and path), then the build's provenance ([`crate::provenance::Provenance::to_properties`]).
    pub fn properties(&self) -> Vec<(&'static str, String)> {
        let mut props = vec![
            ("name", self.name.clone()),
            ("seed", self.seed.map_or("none".into(), |s| s.to_string())),
            ("controller", self.controller.clone()),
            ("shepherd_dynamics", self.shepherd_dynamics.clone()),
            ("integrator", self.integrator.clone()),
            ("n_sheep", self.n_sheep.to_string()),
        ];
        // A team's size and its shepherds' roles (the paper's one shepherd and one target
        // keep the properties they always had).
        if self.n_shepherds > 1 || self.targets.len() > 1 {
            props.push(("n_shepherds", self.n_shepherds.to_string()));
            props.push(("n_targets", self.targets.len().to_string()));
            let roles: Vec<String> = self
                .roles
                .iter()
                .enumerate()
                .filter_map(|(j, r)| r.as_ref().map(|r| format!("S{j} {r}")))
                .collect();
            if !roles.is_empty() {
                props.push(("roles", roles.join("; ")));
            }
        }
        // A noisy run's σ and its path (a deterministic one keeps the properties it had).
        if let Some(n) = &self.noise {
            props.push(("noise_sigma", n.sigma.to_string()));
            props.push(("noise_sigma_shepherd", n.sigma_shepherd.to_string()));
            props.push(("noise_seed", n.seed.to_string()));
            props.push(("noise_resolution", n.resolution.to_string()));
        }
        props.extend(
            crate::provenance::Provenance::process()
                .to_properties(self.experiment_sha256.as_deref()),
        );
        props
    }
}

/// Why a sample was taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleKind {
    /// On the output grid (including t = 0 and the end).
    Grid,
    /// At a located event.
    Event,
}

/// The state of the run at one instant, with the derived quantities recorders plot.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Simulated time.
    pub t: f64,
    /// Accepted steps so far.
    pub step: u64,
    /// Why this sample was taken.
    pub kind: SampleKind,
    /// The full state, in `layout` order.
    pub state: &'a [f64],
    /// State layout.
    pub layout: Layout,
    /// Target index (the first target's).
    pub target: usize,
    /// Every target: its sheep and its goal.
    pub targets: &'a [crate::control::Target],
    /// Vector field in force (the first shepherd's).
    pub mode: Mode,
    /// Each shepherd's.
    pub modes: &'a [Mode],
    /// V = ½|x_T|² + |e_y| (a team's: summed over targets and shepherds).
    pub v: f64,
    /// |x_T|, the target's distance to its goal (the largest of several).
    pub target_distance: f64,
    /// |e_y| (the largest of a team's shepherds).
    pub tracking_error: f64,
    /// Smallest pairwise sheep distance now.
    pub min_pair_distance: f64,
    /// Shepherd velocity ẏ (the first shepherd's).
    pub shepherd_velocity: Vec2,
    /// Every shepherd's.
    pub shepherd_velocities: &'a [Vec2],
    /// |u_y| − K1·|ẋ_T| while sliding (the smallest of a team's sliding shepherds), else
    /// `None`.
    pub sliding_margin: Option<f64>,
    /// Size of the last accepted step.
    pub step_size: f64,
    /// RHS evaluations so far.
    pub rhs_evals: u64,
}

/// Something that watches a run. `Send`, as [`crate::integrate::Integrator`]: an episode moves
/// between threads with its recorders.
pub trait Observer: Send {
    /// Whether [`Observer::observe`] reads its samples: the driver builds a sample (V, the
    /// distances, the shepherds' velocities) only for an observer that does.
    fn observes_samples(&self) -> bool {
        true
    }
    /// Before the first sample.
    fn begin(&mut self, _meta: &RunMeta) -> Result<(), ObserveError> {
        Ok(())
    }
    /// At every output time and event instant.
    fn observe(&mut self, _sample: &Sample<'_>) -> Result<(), ObserveError> {
        Ok(())
    }
    /// At every event, right after its sample.
    fn event(&mut self, _event: &Event) -> Result<(), ObserveError> {
        Ok(())
    }
    /// Once at the end, whatever the outcome.
    fn finish(&mut self, _summary: &Summary) -> Result<(), ObserveError> {
        Ok(())
    }
}

/// Observes nothing.
impl Observer for () {
    fn observes_samples(&self) -> bool {
        false
    }
}

impl<O: Observer + ?Sized> Observer for Vec<Box<O>> {
    fn observes_samples(&self) -> bool {
        self.iter().any(|o| o.observes_samples())
    }
    fn begin(&mut self, meta: &RunMeta) -> Result<(), ObserveError> {
        self.iter_mut().try_for_each(|o| o.begin(meta))
    }
    fn observe(&mut self, sample: &Sample<'_>) -> Result<(), ObserveError> {
        self.iter_mut().try_for_each(|o| o.observe(sample))
    }
    fn event(&mut self, event: &Event) -> Result<(), ObserveError> {
        self.iter_mut().try_for_each(|o| o.event(event))
    }
    fn finish(&mut self, summary: &Summary) -> Result<(), ObserveError> {
        // Every observer gets to finish its files even if one fails; report the first error.
        let mut first = Ok(());
        for o in self.iter_mut() {
            let r = o.finish(summary);
            if first.is_ok() {
                first = r;
            }
        }
        first
    }
}

/// Keeps every sample's scalars and every event in memory (for tests and studies).
#[derive(Debug, Clone, Default)]
pub struct Trace {
    /// (t, kind, V, |x_T|, |e_y|, min pair distance, mode) per sample.
    pub samples: Vec<TracePoint>,
    /// Every event.
    pub events: Vec<Event>,
    /// Full states per sample, if `keep_states` was set.
    pub states: Vec<Vec<f64>>,
    /// Whether to keep full states.
    pub keep_states: bool,
}

/// One sample's scalars.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TracePoint {
    /// Time.
    pub t: f64,
    /// Why it was taken.
    pub kind: SampleKind,
    /// V.
    pub v: f64,
    /// |x_T|.
    pub target_distance: f64,
    /// |e_y|.
    pub tracking_error: f64,
    /// Min pair distance.
    pub min_pair_distance: f64,
    /// Mode in force.
    pub mode: Mode,
    /// Sliding margin, when sliding.
    pub sliding_margin: Option<f64>,
}

impl Trace {
    /// A trace that also keeps full states.
    pub fn with_states() -> Self {
        Trace {
            keep_states: true,
            ..Trace::default()
        }
    }
}

impl Observer for Trace {
    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        self.samples.push(TracePoint {
            t: s.t,
            kind: s.kind,
            v: s.v,
            target_distance: s.target_distance,
            tracking_error: s.tracking_error,
            min_pair_distance: s.min_pair_distance,
            mode: s.mode,
            sliding_margin: s.sliding_margin,
        });
        if self.keep_states {
            self.states.push(s.state.to_vec());
        }
        Ok(())
    }
    fn event(&mut self, e: &Event) -> Result<(), ObserveError> {
        self.events.push(e.clone());
        Ok(())
    }
}

/// A borrowed observer observes, so callers can keep ownership (e.g. of a [`Trace`]).
impl<O: Observer + ?Sized> Observer for &mut O {
    fn observes_samples(&self) -> bool {
        (**self).observes_samples()
    }
    fn begin(&mut self, meta: &RunMeta) -> Result<(), ObserveError> {
        (**self).begin(meta)
    }
    fn observe(&mut self, sample: &Sample<'_>) -> Result<(), ObserveError> {
        (**self).observe(sample)
    }
    fn event(&mut self, event: &Event) -> Result<(), ObserveError> {
        (**self).event(event)
    }
    fn finish(&mut self, summary: &Summary) -> Result<(), ObserveError> {
        (**self).finish(summary)
    }
}

/// How often a progress report reaches a log by default: a line a minute.
pub const PROGRESS_EVERY: std::time::Duration = std::time::Duration::from_secs(60);

/// The interval of [`ProgressMode::Lines`] given in seconds: above 0, and at most 10⁹ (a
/// duration's range), else why not (the command line and the Python module both check here).
pub fn progress_interval(seconds: f64) -> Result<std::time::Duration, String> {
    if seconds > 0.0 && seconds <= 1e9 {
        Ok(std::time::Duration::from_secs_f64(seconds))
    } else {
        Err("need a number of seconds above 0".into())
    }
}

/// How a progress report reaches stderr: redrawn in place on a terminal, or as plain lines in a
/// log (a Slurm job's output, `nohup`, a notebook), where a redrawn line would be either
/// invisible until the end or a wall of carriage returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProgressMode {
    /// One line redrawn in place, at most twice a second, cleared at the end.
    Live,
    /// A plain line at most this often (by wall time), and none after the end.
    Lines(std::time::Duration),
}

impl ProgressMode {
    /// The mode for this process's stderr: `Live` on a terminal, else lines `every` apart;
    /// `None` if `show` is false.
    pub fn stderr(show: bool, every: std::time::Duration) -> Option<ProgressMode> {
        use std::io::IsTerminal;
        show.then(|| {
            if std::io::stderr().is_terminal() {
                ProgressMode::Live
            } else {
                ProgressMode::Lines(every)
            }
        })
    }

    /// How long to wait between two reports.
    pub fn interval(self) -> std::time::Duration {
        match self {
            ProgressMode::Live => std::time::Duration::from_millis(500),
            ProgressMode::Lines(every) => every,
        }
    }
}

/// Where plain progress lines go, if not to stderr ([`route_progress_lines`]).
type LineSink = Box<dyn Fn(&str) + Send + Sync>;
static LINE_SINK: std::sync::OnceLock<LineSink> = std::sync::OnceLock::new();

/// Sends the plain progress lines of [`ProgressMode::Lines`] to `sink` instead of stderr, for
/// this process's lifetime (the Python module routes them to `sys.stderr`, which a notebook
/// shows under the cell; the process's own stderr goes to the notebook server's console).
/// Returns false, and changes nothing, if they were routed before.
pub fn route_progress_lines(sink: impl Fn(&str) + Send + Sync + 'static) -> bool {
    LINE_SINK.set(Box::new(sink)).is_ok()
}

/// Writes one plain progress line (no newline in `line`) where [`route_progress_lines`] sent
/// them, else to stderr.
pub fn progress_line(line: &str) {
    match LINE_SINK.get() {
        Some(sink) => sink(line),
        None => eprintln!("{line}"),
    }
}

/// Wall time as `h:mm:ss`.
pub fn clock(d: std::time::Duration) -> String {
    let s = d.as_secs();
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// A progress report of one run on stderr (simulated time, |x_T|, steps, RHS calls), in the
/// given [`ProgressMode`].
#[derive(Debug)]
pub struct Progress {
    t_max: f64,
    mode: ProgressMode,
    start: std::time::Instant,
    last: std::time::Instant,
    shown: bool,
}

impl Progress {
    /// Progress towards `t_max`, reported in `mode`.
    pub fn new(t_max: f64, mode: ProgressMode) -> Self {
        let now = std::time::Instant::now();
        Progress {
            t_max,
            mode,
            start: now,
            last: now,
            shown: false,
        }
    }
}

impl Observer for Progress {
    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        if self.last.elapsed() < self.mode.interval() {
            return Ok(());
        }
        self.last = std::time::Instant::now();
        self.shown = true;
        let pct = 100.0 * s.t / self.t_max;
        match self.mode {
            ProgressMode::Live => eprint!(
                "\r  t = {:>9.3} / {} ({pct:>3.0}%)  |x_T| = {:<10.4}  steps {:<9}  RHS {}   ",
                s.t, self.t_max, s.target_distance, s.step, s.rhs_evals
            ),
            ProgressMode::Lines(_) => progress_line(&format!(
                "progress: t = {:.3} / {} ({pct:.0}%), |x_T| = {:.4}, {} steps, {} RHS calls, {} elapsed",
                s.t,
                self.t_max,
                s.target_distance,
                s.step,
                s.rhs_evals,
                clock(self.start.elapsed())
            )),
        }
        Ok(())
    }
    fn finish(&mut self, _: &Summary) -> Result<(), ObserveError> {
        if self.shown && self.mode == ProgressMode::Live {
            eprint!("\r{:<100}\r", "");
        }
        Ok(())
    }
}
