//! Observers of a run: they receive samples and events from the driver, never the integrator.
//!
//! The driver calls [`Observer::begin`] once, then [`Observer::observe`] at every output time
//! and at every event's instant (in time order), [`Observer::event`] for each event, and
//! [`Observer::finish`] once with the summary, also when the run failed. A `Vec` of boxed
//! observers is itself an observer that fans out.

mod csv;
mod files;
mod mcap;
mod rrd;

pub use self::csv::{unused_path, unused_stem, CsvRecorder};
pub use self::files::{recorders, Outputs, RunFiles};
pub use self::mcap::McapRecorder;
pub use self::rrd::{
    open_stream, overlay_blueprint, run_blueprint, RrdRecorder, RrdSink, SHEEP_COLOR,
    SHEPHERD_COLOR, TARGET_COLOR,
};

use serde::{Deserialize, Serialize};

use crate::model::{Layout, Vec2};
use crate::problem::Mode;
use crate::simulate::Summary;

/// What a recorder may want to know before the first sample.
#[derive(Debug, Clone, Serialize)]
pub struct RunMeta {
    /// Experiment name.
    pub name: String,
    /// Number of sheep.
    pub n_sheep: usize,
    /// Target index.
    pub target: usize,
    /// Controller name.
    pub controller: String,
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
    /// Target index.
    pub target: usize,
    /// Vector field in force.
    pub mode: Mode,
    /// V = ½|x_T|² + |e_y|.
    pub v: f64,
    /// |x_T|.
    pub target_distance: f64,
    /// |e_y|.
    pub tracking_error: f64,
    /// Smallest pairwise sheep distance now.
    pub min_pair_distance: f64,
    /// Shepherd velocity ẏ.
    pub shepherd_velocity: Vec2,
    /// |u_y| − K1·|ẋ_T| while sliding, else `None`.
    pub sliding_margin: Option<f64>,
    /// Size of the last accepted step.
    pub step_size: f64,
    /// RHS evaluations so far.
    pub rhs_evals: u64,
}

/// Kinds of events the driver reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The run starts (with the condition verdicts in the message).
    Start,
    /// The shepherd reached the sliding surface e_y = 0.
    SlidingEntry,
    /// The sliding margin went negative; back to raw dynamics.
    SlidingExit,
    /// |x_T| fell below the stop radius.
    TargetReached,
    /// Two sheep came closer than the collision distance.
    Collision,
    /// The state stopped being finite.
    NonFinite,
    /// The step limit was reached.
    MaxSteps,
    /// The integrator could not go on.
    SolverFailure,
    /// The run ended at t_max.
    TMax,
    /// The run was interrupted (Ctrl-C).
    Interrupted,
    /// The wall-time budget ran out.
    WallLimit,
}

impl EventKind {
    /// snake_case name, as in the JSON summary.
    pub fn as_str(&self) -> &'static str {
        match self {
            EventKind::Start => "start",
            EventKind::SlidingEntry => "sliding_entry",
            EventKind::SlidingExit => "sliding_exit",
            EventKind::TargetReached => "target_reached",
            EventKind::Collision => "collision",
            EventKind::NonFinite => "non_finite",
            EventKind::MaxSteps => "max_steps",
            EventKind::SolverFailure => "solver_failure",
            EventKind::TMax => "t_max",
            EventKind::Interrupted => "interrupted",
            EventKind::WallLimit => "wall_limit",
        }
    }
}

/// One event, located in time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// When.
    pub t: f64,
    /// What.
    pub kind: EventKind,
    /// Human-readable detail.
    pub message: String,
}

/// An error an observer reports (e.g. a file that cannot be written).
#[derive(Debug, Clone, PartialEq)]
pub struct ObserveError(pub String);

impl std::fmt::Display for ObserveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ObserveError {}

/// Something that watches a run.
pub trait Observer {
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
impl Observer for () {}

impl Observer for Vec<Box<dyn Observer + '_>> {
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
