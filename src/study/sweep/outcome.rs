//! What a sweep's records say per group (a cell of `[sweep.vary]`, a size, a controller): the
//! records of each, whether a run reached, the outcomes (success rates with Wilson intervals,
//! times, final |x_T|, collisions, failures) and how much of the sweep the records cover.
//! The tables and figures are made from these ([`super::aggregate`], [`super::figures`]).

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;

use super::adaptive::{GroupVerdict, Judged, Unit};
use super::def::{cell_values, Manifest};
use super::store::RunRecord;
use crate::config::Law;
use crate::record::Field;
use crate::run::StopReason;
use crate::stats::{mean, quantile, wilson95};

/// Aggregate statistics of one group: a cell of `[sweep.vary]`, a size and a controller.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// The cell (0 without `[sweep.vary]`).
    pub cell: usize,
    /// The cell's value of each varied key, as TOML.
    pub values: Vec<String>,
    /// Swarm size.
    pub n_sheep: usize,
    /// Controller.
    pub controller: Law,
    /// Runs in the group.
    pub runs: usize,
    /// Runs that reached |x_T| < r_stop before t_max.
    pub reached: usize,
    /// The interval of the success rate: Wilson 95 % in a fixed sweep, the confidence
    /// sequence at the sweep's level in an adaptive one (see `adaptive`).
    pub success_ci: (f64, f64),
    /// Mean time to reach, over the runs that reached.
    pub time_to_reach_mean: f64,
    /// Median time to reach.
    pub time_to_reach_median: f64,
    /// Final |x_T|: median, 10 % and 90 % quantiles over the runs.
    pub final_x_t: [f64; 3],
    /// Runs that ended in a collision.
    pub collisions: usize,
    /// Runs that failed numerically.
    pub failures: usize,
    /// Smallest pair distance over all runs.
    pub min_pair_distance: f64,
    /// Smallest pair distance once the placed swarm settled, over the runs that have one
    /// (`Summary::min_pair_distance_settled`): the figure that compares laws; NaN if none.
    pub min_pair_distance_settled: f64,
    /// Seeds that did not reach.
    pub not_reached_seeds: Vec<u64>,
    /// An adaptive sweep's verdict for the group (why its cell stopped, its pairing with the
    /// first law); `None` in a fixed sweep.
    pub adaptive: Option<GroupVerdict>,
}

/// How much of its sweep a folder's records cover. The tables and figures of a partial folder
/// (an interrupted sweep, a merge of some shards) say so: figure titles name the sweep as
/// `fig2 (partial: 56 of 120 runs)`, and `outcomes.csv` and `summary.csv` gain a last
/// column `complete` (whether the row's group has all its runs); a complete folder's tables
/// have no such column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Coverage {
    /// Runs recorded.
    pub runs: usize,
    /// Runs of the sweep (of an adaptive one: those its looks under way want).
    pub tasks: usize,
    /// Runs of each group (one per seed; an adaptive sweep's most).
    pub per_group: usize,
    /// An adaptive sweep's (cell, N) that have stopped.
    pub stopped: Option<BTreeSet<Unit>>,
}

impl Coverage {
    /// The coverage of a folder's records, as its sweep judges them.
    pub fn of(manifest: &Manifest, judged: &Judged) -> Self {
        let per_group = manifest.seeds.len();
        let groups = super::def::cell_count(&manifest.vary)
            * manifest.sizes.len()
            * manifest.controllers.len();
        match &judged.plan {
            None => Coverage {
                runs: judged.recorded,
                tasks: groups * per_group,
                per_group,
                stopped: None,
            },
            Some(plan) => Coverage {
                runs: judged.recorded,
                tasks: judged.wanted(manifest).map_or(0, |w| w.len()),
                per_group,
                stopped: Some(
                    plan.iter()
                        .filter(|(_, s)| s.stop.is_some())
                        .map(|(u, _)| *u)
                        .collect(),
                ),
            },
        }
    }

    /// A `complete` cell: whether the group of (cell, N) `unit` with `runs` has all its runs
    /// (in an adaptive sweep: whether its cell has stopped).
    pub(crate) fn complete(&self, unit: Unit, runs: usize) -> Field {
        Field::Bool(match &self.stopped {
            Some(s) => s.contains(&unit),
            None => runs == self.per_group,
        })
    }

    /// Whether runs are missing.
    pub fn is_partial(&self) -> bool {
        self.runs < self.tasks
    }

    /// The sweep's name as a figure title gives it.
    pub fn title(&self, name: &str) -> String {
        if self.is_partial() {
            format!("{name} (partial: {} of {} runs)", self.runs, self.tasks)
        } else {
            name.to_string()
        }
    }

    /// `20 placements`, or `16–20 placements` where the groups `runs` differ (partial).
    pub fn placements(&self, runs: impl Iterator<Item = usize>) -> String {
        let (lo, hi) = runs.fold((usize::MAX, 0), |(lo, hi), r| (lo.min(r), hi.max(r)));
        if lo >= hi || lo == usize::MAX {
            format!("{} placements", if hi == 0 { self.per_group } else { hi })
        } else {
            format!("{lo}–{hi} placements")
        }
    }
}

pub use super::def::Group;

/// The records of each group, in seed order.
pub fn by_group(records: &[RunRecord]) -> BTreeMap<Group, Vec<&RunRecord>> {
    let mut groups: BTreeMap<Group, Vec<&RunRecord>> = BTreeMap::new();
    for r in records {
        groups
            .entry((r.task.cell, r.task.n_sheep, r.task.controller.clone()))
            .or_default()
            .push(r);
    }
    for rs in groups.values_mut() {
        rs.sort_by_key(|r| r.task.seed);
    }
    groups
}

/// Whether a run reached the stop radius.
pub fn reached(r: &RunRecord) -> bool {
    r.reached()
}

/// Per-group outcomes, in (cell, N, controller) order. Of an adaptive sweep, from the seeds
/// each (cell, N) has been judged on ([`super::adaptive::judge`]).
pub fn outcomes(manifest: &Manifest, judged: &Judged) -> Vec<Outcome> {
    by_group(&judged.records)
        .into_iter()
        .map(|((cell, n_sheep, controller), rs)| {
            let finals: Vec<f64> = rs.iter().map(|r| r.summary.x_T_norm_final).collect();
            let times: Vec<f64> = rs
                .iter()
                .filter(|r| reached(r))
                .map(|r| r.summary.t_end)
                .collect();
            let count = |reason: StopReason| {
                rs.iter()
                    .filter(|r| r.summary.stop_reason == reason)
                    .count()
            };
            let adaptive = judged
                .verdicts
                .get(&(cell, n_sheep, controller.clone()))
                .cloned();
            Outcome {
                cell,
                values: cell_values(&manifest.vary, cell)
                    .into_iter()
                    .map(|(_, v)| v.to_string())
                    .collect(),
                n_sheep,
                controller,
                runs: rs.len(),
                reached: times.len(),
                success_ci: adaptive
                    .as_ref()
                    .map_or_else(|| wilson95(times.len(), rs.len()), |v| v.interval),
                time_to_reach_mean: mean(&times),
                time_to_reach_median: quantile(&times, 0.5),
                final_x_t: [
                    quantile(&finals, 0.5),
                    quantile(&finals, 0.1),
                    quantile(&finals, 0.9),
                ],
                collisions: count(StopReason::Collision),
                failures: rs
                    .iter()
                    .filter(|r| r.summary.stop_reason.is_failure())
                    .count(),
                min_pair_distance: rs
                    .iter()
                    .map(|r| r.summary.min_pair_distance)
                    .fold(f64::INFINITY, f64::min),
                min_pair_distance_settled: rs
                    .iter()
                    .filter_map(|r| r.summary.min_pair_distance_settled)
                    .reduce(f64::min)
                    .unwrap_or(f64::NAN),
                not_reached_seeds: rs
                    .iter()
                    .filter(|r| !reached(r))
                    .map(|r| r.task.seed)
                    .collect(),
                adaptive,
            }
        })
        .collect()
}
