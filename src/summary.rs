//! What a run reports: why it stopped ([`StopReason`]) and what that means (a failure, how it
//! ends an episode), the located events ([`Event`]) and the [`Summary`]. Below the driver,
//! which builds them, and the observers, which read them.

use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::model::Vec2;
use crate::names::named_enum;

named_enum! {
    /// Why a run ended.
    pub enum StopReason("stop reason") {
        /// |x_T| fell below the stop radius.
        TargetReached = "target_reached",
        /// The time span ended.
        TMax = "t_max",
        /// Two sheep met.
        Collision = "collision",
        /// The state became NaN or infinite.
        NonFinite = "non_finite",
        /// The accepted-step limit was reached.
        MaxSteps = "max_steps",
        /// The integrator could not continue (step-size underflow, stiffness abort).
        SolverFailure = "solver_failure",
        /// The run was interrupted from outside (Ctrl-C).
        Interrupted = "interrupted",
        /// The wall-time budget ran out.
        WallLimit = "wall_limit",
        /// The control law failed: it raised (a Python exception) or panicked. A study stops
        /// at such a run instead of recording it.
        ControllerError = "controller_error",
        /// The control law returned a non-finite velocity at a finite state.
        ControllerNonFinite = "controller_non_finite",
    }
}

impl StopReason {
    /// Whether the run failed numerically (as opposed to ending for a physical reason or by a
    /// limit from outside).
    pub fn is_failure(&self) -> bool {
        matches!(
            self,
            StopReason::NonFinite
                | StopReason::MaxSteps
                | StopReason::SolverFailure
                | StopReason::ControllerError
                | StopReason::ControllerNonFinite
        )
    }

    /// Whether the run covered what it was asked to (the span, or up to a physical stop).
    pub fn is_complete(&self) -> bool {
        matches!(
            self,
            StopReason::TargetReached | StopReason::TMax | StopReason::Collision
        )
    }

    /// How an episode that stops for this reason ends, in Gymnasium's terms: `terminated` where
    /// the run reached a state it cannot go on from (the target in, a collision, a failure),
    /// `truncated` where a limit from outside the model cut it short (the time span, the wall
    /// budget, an interrupt). The environments read this; they keep no list of their own.
    pub fn ends_episode_as(&self) -> EpisodeEnd {
        match self {
            StopReason::TMax | StopReason::WallLimit | StopReason::Interrupted => {
                EpisodeEnd::Truncated
            }
            _ => EpisodeEnd::Terminated,
        }
    }
}

/// How a stop ends an episode ([`StopReason::ends_episode_as`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EpisodeEnd {
    /// A terminal state of the task (Gymnasium's `terminated`).
    Terminated,
    /// Cut short from outside (Gymnasium's `truncated`).
    Truncated,
}

/// What happened at an event: the run started, a shepherd entered or left its sliding
/// surface, one of a team's targets reached its goal, or the run stopped (for the reason
/// given).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// The run starts (with the condition verdicts in the message).
    Start,
    /// A shepherd reached its sliding surface e_y = 0.
    SlidingEntry,
    /// A shepherd's sliding margin went negative; back to raw dynamics.
    SlidingExit,
    /// One of several targets came within the stop radius of its goal (the run goes on until
    /// every target is in).
    TargetIn,
    /// The run stopped.
    Stop(StopReason),
}

impl EventKind {
    /// The names of the kinds that are not a stop (a stop is named by its reason): the one
    /// list both directions of the JSON read.
    const NAMED: [(EventKind, &'static str); 4] = [
        (EventKind::Start, "start"),
        (EventKind::SlidingEntry, "sliding_entry"),
        (EventKind::SlidingExit, "sliding_exit"),
        (EventKind::TargetIn, "target_in"),
    ];

    /// snake_case name, as in the JSON summary (a stop is named by its reason).
    pub fn as_str(&self) -> &'static str {
        match self {
            EventKind::Stop(r) => r.as_str(),
            other => EventKind::NAMED
                .iter()
                .find(|(k, _)| k == other)
                .map_or("?", |(_, n)| n),
        }
    }

    /// Severity for logs: 2 info, 3 warning, 4 error (the Foxglove `Log` levels).
    pub fn severity(&self) -> u8 {
        match self {
            EventKind::Stop(r) if r.is_failure() || *r == StopReason::Collision => 4,
            EventKind::SlidingExit
            | EventKind::Stop(StopReason::Interrupted | StopReason::WallLimit) => 3,
            _ => 2,
        }
    }
}

impl Serialize for EventKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for EventKind {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        match EventKind::NAMED.iter().find(|(_, n)| *n == s) {
            Some((k, _)) => Ok(*k),
            None => Ok(EventKind::Stop(
                s.parse().map_err(serde::de::Error::custom)?,
            )),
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
    /// The shepherd it concerns, in a team (absent with one shepherd).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shepherd: Option<usize>,
    /// The target it concerns (its place among the targets), with several (absent with one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<usize>,
}

impl Event {
    /// An event of the whole run (no shepherd or target of its own).
    pub fn new(t: f64, kind: EventKind, message: String) -> Self {
        Event {
            t,
            kind,
            message,
            shepherd: None,
            target: None,
        }
    }
}

/// What a run did, in numbers. Identical inputs give identical summaries except `wall_s`.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Experiment name.
    pub name: String,
    /// Integrator name.
    pub integrator: String,
    /// Integrator with settings.
    pub integrator_settings: String,
    /// Why `integrator.method = "auto"` chose the integrator (`auto: rkc (stiff: m_a·N =
    /// 100 ≥ 20)`); absent from the JSON of a run whose method was named.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method_choice: Option<String>,
    /// Controller name.
    pub controller: String,
    /// Shepherd dynamics.
    pub shepherd_dynamics: String,
    /// Number of sheep.
    pub n_sheep: usize,
    /// Placement seed.
    pub seed: Option<u64>,
    /// Time the run ended.
    pub t_end: f64,
    /// Why it ended.
    pub stop_reason: StopReason,
    /// For numerical failures and outside limits: when and why.
    pub failure: Option<String>,
    /// Target position at the end (the first target's).
    pub x_T_final: Vec2,
    /// |x_T| at the end: the target's distance to its goal (the largest of several).
    pub x_T_norm_final: f64,
    /// Shepherd position at the end (the first shepherd's).
    pub y_final: Vec2,
    /// V at t = 0.
    pub V_initial: f64,
    /// V at the end.
    pub V_final: f64,
    /// Smallest pairwise distance over all accepted steps, samples and events; infinite (null
    /// in JSON) for a single sheep.
    #[serde(with = "infinite_as_null")]
    pub min_pair_distance: f64,
    /// The smallest pairwise distance once the placed swarm has settled: from t =
    /// max(0, 5/m_a − `scenario.settle`) on ([`crate::model::ModelParams::transient`]), so
    /// the placement's own contraction (which `min_pair_distance` holds, alike for every law)
    /// is left out and what remains is what the shepherds did; equal to `min_pair_distance`
    /// under a settled start of 5/m_a or more. Null when the run ended before (or has one
    /// sheep); absent from summaries written before it was kept.
    #[serde(default)]
    pub min_pair_distance_settled: Option<f64>,
    /// First sliding entry, if any.
    pub sliding_entry_time: Option<f64>,
    /// Number of sliding exits.
    pub sliding_exits: u32,
    /// The control's sample period (zero-order hold), if it was sampled; absent from the JSON
    /// of a continuous run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_period: Option<f64>,
    /// The model's noise (σ, σ_y, the Brownian path's seed and resolution); absent from the
    /// JSON of a deterministic run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<crate::model::Noise>,
    /// Shepherds M (absent from the JSON of a one-shepherd run, as are the team's other
    /// fields below of a run they do not concern).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub n_shepherds: usize,
    /// Targets K.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub n_targets: usize,
    /// Every target's position at the end, in target order (a team's; `x_T_final` is the
    /// first's).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub targets_final: Vec<Vec2>,
    /// Every shepherd's position at the end (a team's; `y_final` is the first's).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub shepherds_final: Vec<Vec2>,
    /// When each of several targets first came within the stop radius of its goal (null:
    /// never).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub target_reached_times: Vec<Option<f64>>,
    /// Each shepherd's first sliding entry, in a team (`sliding_entry_time` is the first of
    /// all).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sliding_entry_times: Vec<Option<f64>>,
    /// Each shepherd's sliding exits, in a team (`sliding_exits` is their sum).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sliding_exits_each: Vec<u32>,
    /// The integrator's work (written as top-level keys of the JSON summary).
    #[serde(flatten)]
    pub stats: SolverStats,
    /// Output samples delivered.
    pub samples: u64,
    /// Wall-clock seconds (left out of sweep records and recordings, which are the same bytes
    /// for the same run; read back as 0 where absent).
    #[serde(default)]
    pub wall_s: f64,
    /// The located events, in time order.
    pub events: Vec<Event>,
}

impl Summary {
    /// How a run that failed is reported as an error (`None` for a run that did not fail):
    /// its control law's failure ([`Error::Law`]), or a numerical one ([`Error::Numerical`]).
    /// The command line's exit code and the Python exception follow from it.
    pub fn failure_error(&self) -> Option<Error> {
        if !self.stop_reason.is_failure() {
            return None;
        }
        let (time, message) = (self.t_end, self.failure.clone().unwrap_or_default());
        Some(match self.stop_reason {
            StopReason::ControllerError | StopReason::ControllerNonFinite => {
                Error::Law { time, message }
            }
            _ => Error::Numerical { time, message },
        })
    }
}

fn one() -> usize {
    1
}

fn is_one(v: &usize) -> bool {
    *v == 1
}

/// What the integrator did (one type with the integrators' own report).
pub use crate::integrate::SolverStats;

/// An f64 that may be +∞ (no pair to measure), written as JSON `null` and read back as +∞.
mod infinite_as_null {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            v.serialize(s)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}
