//! A saved run read back: what its CSV or MCAP holds, sample by sample ([`Recorded`]), and
//! what that tells of the run's summary ([`Recorded::summary`]), for `shepherd summary` and
//! `shepherd.read` alike. [`read_run`] reads either file by its extension.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::error::ConfigError;
use crate::model::Vec2;
use crate::summary::StopReason;

/// A located event as the file logs it: `[kind] t = {t}: {message}`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordedEvent {
    /// When.
    pub t: f64,
    /// Its kind (`start`, `sliding_entry`, …, the stop reason last).
    pub kind: String,
    /// What it says.
    pub message: String,
}

/// What a run's CSV or MCAP holds, sample by sample (what only an MCAP keeps is empty for a
/// CSV).
#[derive(Debug, Clone, Default)]
pub struct Recorded {
    /// The MCAP's metadata record `shepherd`: name, controller, integrator, n_sheep, seed,
    /// shepherd_dynamics, experiment_toml, shepherd_version and the build's provenance.
    pub meta: BTreeMap<String, String>,
    /// The MCAP's metadata record `shepherd.summary` a finished run writes last
    /// (`mcap::SUMMARY_RECORD`): its summary's values, the smallest pair distances
    /// located in time among them; empty for a CSV, a killed run's file, or one from before.
    pub summary_record: BTreeMap<String, String>,
    /// Sample times.
    pub t: Vec<f64>,
    /// V (eq. `V`) per sample.
    pub v: Vec<f64>,
    /// |x_T| (a team's largest target distance) per sample.
    pub target_distance: Vec<f64>,
    /// |e_y| per sample.
    pub tracking_error: Vec<f64>,
    /// The smallest pair distance at each sample.
    pub min_pair_distance: Vec<f64>,
    /// Accepted steps by each sample.
    pub steps: Vec<u64>,
    /// RHS evaluations by each sample.
    pub rhs_evals: Vec<u64>,
    /// Whether the first shepherd slides at each sample.
    pub sliding: Vec<bool>,
    /// Every sheep (index order) at each sample: an MCAP's float32 as kept; a CSV's only
    /// with `output.csv_sheep` (else empty).
    pub sheep: Vec<Vec<Vec2>>,
    /// Every target at each sample.
    pub targets: Vec<Vec<Vec2>>,
    /// Every shepherd at each sample.
    pub shepherds: Vec<Vec<Vec2>>,
    /// The located events, in order (an MCAP's).
    pub events: Vec<RecordedEvent>,
}

/// What a saved run's file tells of its summary: from its samples, and from an MCAP what the
/// run recorded besides ([`SavedRun`]). The keys are the run summary's where they mean the
/// same.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize)]
pub struct SavedSummary {
    /// The last sample's time.
    pub t_end: f64,
    /// Samples in the file.
    pub samples: usize,
    /// Accepted steps by the last sample.
    pub steps_accepted: u64,
    /// RHS evaluations by the last sample.
    pub rhs_evals: u64,
    /// The run's own smallest pair distance (over every step and event) where the file
    /// keeps it (a finished run's MCAP); the samples' otherwise.
    pub min_pair_distance: f64,
    /// The smallest pair distance over the samples.
    pub min_pair_distance_sampled: f64,
    /// |x_T| at the last sample.
    pub x_T_norm_final: f64,
    /// What only an MCAP tells.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub run: Option<SavedRun>,
}

/// What an MCAP tells of its run besides its samples: the metadata, the events, and a
/// finished run's own record.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize)]
pub struct SavedRun {
    /// Experiment name.
    pub name: Option<String>,
    /// Controller name.
    pub controller: Option<String>,
    /// Integrator name (the first word of its settings).
    pub integrator: Option<String>,
    /// Integrator with settings.
    pub integrator_settings: Option<String>,
    /// Shepherd dynamics.
    pub shepherd_dynamics: Option<String>,
    /// Number of sheep.
    pub n_sheep: Option<usize>,
    /// Placement seed (none for a CSV placement).
    pub seed: Option<u64>,
    /// Why it ended: the last stop event's kind (none if the run did not finish).
    pub stop_reason: Option<String>,
    /// The located events, in order.
    pub events: Vec<RecordedEvent>,
    /// V at the first sample.
    pub V_initial: f64,
    /// V at the last sample.
    pub V_final: f64,
    /// The first sliding entry's time.
    pub sliding_entry_time: Option<f64>,
    /// Sliding exits.
    pub sliding_exits: usize,
    /// The resolved experiment.
    pub experiment_toml: Option<String>,
    /// The run's smallest pair distance once the placed swarm settled, where the file keeps
    /// it (absent otherwise; null where the run had none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_pair_distance_settled: Option<Option<f64>>,
}

impl Recorded {
    /// What the file tells of the run's summary (see [`SavedSummary`]).
    pub fn summary(&self) -> SavedSummary {
        let last = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
        let sampled = if self.t.is_empty() {
            f64::NAN
        } else {
            self.min_pair_distance
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min)
        };
        // A value of the run's own record: a number, or none where it wrote none.
        let kept = |k: &str| {
            self.summary_record
                .get(k)
                .map(|v| v.parse::<f64>().ok().filter(|_| !v.is_empty()))
        };
        let run = (!self.meta.is_empty()).then(|| {
            let meta = |k: &str| self.meta.get(k).cloned();
            SavedRun {
                name: meta("name"),
                controller: meta("controller"),
                integrator: meta("integrator")
                    .and_then(|s| s.split(' ').next().map(str::to_string))
                    .filter(|s| !s.is_empty()),
                integrator_settings: meta("integrator"),
                shepherd_dynamics: meta("shepherd_dynamics"),
                n_sheep: meta("n_sheep").and_then(|s| s.parse().ok()),
                seed: meta("seed").and_then(|s| s.parse().ok()),
                stop_reason: self.stop().map(|e| e.kind.clone()),
                events: self.events.clone(),
                V_initial: self.v.first().copied().unwrap_or(f64::NAN),
                V_final: last(&self.v),
                sliding_entry_time: self
                    .events
                    .iter()
                    .find(|e| e.kind == "sliding_entry")
                    .map(|e| e.t),
                sliding_exits: self
                    .events
                    .iter()
                    .filter(|e| e.kind == "sliding_exit")
                    .count(),
                experiment_toml: meta("experiment_toml"),
                min_pair_distance_settled: kept("min_pair_distance_settled"),
            }
        });
        SavedSummary {
            t_end: self.t.last().copied().unwrap_or(0.0),
            samples: self.t.len(),
            steps_accepted: self.steps.last().copied().unwrap_or(0),
            rhs_evals: self.rhs_evals.last().copied().unwrap_or(0),
            min_pair_distance: kept("min_pair_distance")
                .map_or(sampled, |d| d.unwrap_or(f64::INFINITY)),
            min_pair_distance_sampled: sampled,
            x_T_norm_final: last(&self.target_distance),
            run,
        }
    }

    /// The stop event: the last whose kind is a stop reason (none if the run did not finish).
    pub fn stop(&self) -> Option<&RecordedEvent> {
        self.events
            .iter()
            .rev()
            .find(|e| e.kind.parse::<StopReason>().is_ok())
    }
}

/// A run's CSV or MCAP read back, by its extension (a `.rrd` is refused: Rerun reads it).
pub fn read_run(path: &Path) -> Result<Recorded, ConfigError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("mcap") => super::read_mcap(path),
        Some("csv") => super::csv::read_csv(path),
        _ => Err(ConfigError::new(format!(
            "{}: a run's .csv or .mcap is read back; open a .rrd in Rerun",
            path.display()
        ))),
    }
}
