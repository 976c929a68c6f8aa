//! Observers of a run: they receive samples and events from the driver, never the integrator.
//!
//! The driver calls [`Observer::begin`] once, then [`Observer::observe`] at every output time
//! and at every event's instant (in time order), [`Observer::event`] for each event, and
//! [`Observer::finish`] once with the summary, also when the run failed. A `Vec` of boxed
//! observers is itself an observer that fans out. The recorders that write files are in
//! [`crate::record`]; [`Trace`] keeps a run in memory.

use serde::Serialize;

pub use crate::error::ObserveError;
pub use crate::run::{Event, EventKind, Summary};

use crate::model::{Layout, Vec2};
use crate::problem::Mode;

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

impl RunMeta {
    /// What the run is, as (key, value) pairs: every recording stores these (the `.rrd` as its
    /// properties, the MCAP file as its metadata).
    pub fn properties(&self) -> Vec<(&'static str, String)> {
        vec![
            ("name", self.name.clone()),
            ("seed", self.seed.map_or("none".into(), |s| s.to_string())),
            ("controller", self.controller.clone()),
            ("shepherd_dynamics", self.shepherd_dynamics.clone()),
            ("integrator", self.integrator.clone()),
            ("n_sheep", self.n_sheep.to_string()),
            ("shepherd_version", env!("CARGO_PKG_VERSION").into()),
        ]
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

impl<O: Observer + ?Sized> Observer for Vec<Box<O>> {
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

/// A one-line progress report on stderr (simulated time, |x_T|, steps, RHS calls), redrawn at
/// most every half second of wall time and cleared at the end.
#[derive(Debug)]
pub struct Progress {
    t_max: f64,
    last: std::time::Instant,
    shown: bool,
}

impl Progress {
    /// Progress towards `t_max`.
    pub fn new(t_max: f64) -> Self {
        Progress {
            t_max,
            last: std::time::Instant::now(),
            shown: false,
        }
    }
}

impl Observer for Progress {
    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        if self.last.elapsed() >= std::time::Duration::from_millis(500) {
            self.last = std::time::Instant::now();
            self.shown = true;
            eprint!(
                "\r  t = {:>9.3} / {} ({:>3.0}%)  |x_T| = {:<10.4}  steps {:<9}  RHS {}   ",
                s.t,
                self.t_max,
                100.0 * s.t / self.t_max,
                s.target_distance,
                s.step,
                s.rhs_evals
            );
        }
        Ok(())
    }
    fn finish(&mut self, _: &Summary) -> Result<(), ObserveError> {
        if self.shown {
            eprint!("\r{:<100}\r", "");
        }
        Ok(())
    }
}
