//! Threshold studies: where, in one parameter, does a run's outcome change? Per placement
//! (swarm size N, seed), a coarse scan over [LO, HI] (log-spaced with `log`), then a bisection
//! of every bracket where the outcome flips, to a relative tolerance. The threshold is the
//! smallest value found where the outcome holds; because outcomes need not be monotone in a
//! parameter, every flip the scan found is refined and reported.
//!
//! Placements are the ensemble's tasks (each one's runs are sequential: a bisection needs
//! the previous answer). Each finished placement is appended to `thresholds.jsonl` at once, so
//! a killed study loses only the placements in flight and the same command resumes it; the
//! tables and the plot are made from the sorted records alone, so a resumed study writes the
//! same files as a whole one.

use std::collections::BTreeSet;
use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::ensemble::Ensemble;
use crate::config::{keys, ConfigError, Experiment};
use crate::control::{identity_mismatch, LawIdentity};
use crate::error::Num;
use crate::error::{Error, FileError};
use crate::model::conditions::gamma1_bound;
use crate::plot::{self, Curve, Dash, LinePlot};
use crate::record::{create_dir, write_atomic, Field as Cell, Outputs, Table, Values};
use crate::run::{run_experiment, Limits, RunRequest, StopReason, Summary};
use crate::stats::{censored_quantile, sequential, Censored};

mod report;
mod search;
mod store;

use report::*;
pub use report::{
    by_size, quantile_values, reference, smallest, SizeSummary, Smallest, SCREEN_COLUMNS,
};
pub use search::{find, Flip, Placement, ThresholdRecord, Verdict};
pub use store::{read_study, run_threshold, ThresholdReport};

/// What a run must show for the outcome to hold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Until {
    /// Two sheep met (`stop_reason = collision`).
    Collision,
    /// The target reached the stop radius.
    Reached,
    /// The target did not reach it (by t_max, or a collision first).
    NotReached,
    /// A summary value against a bound, e.g. `min_pair_distance<0.05`.
    Value {
        /// The summary field.
        field: Field,
        /// `<` (true) or `>` (false).
        below: bool,
        /// The bound.
        bound: f64,
    },
}

/// Summary values an outcome can test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Field {
    /// Smallest distance between two sheep over the run.
    MinPairDistance,
    /// The same once the placed swarm settled (`Summary::min_pair_distance_settled`; +∞ for
    /// a run that ended before).
    MinPairDistanceSettled,
    /// Time the run ended.
    TEnd,
    /// |x_T| at the end.
    TargetDistance,
    /// V at the end.
    VFinal,
}

impl Field {
    const ALL: [(Field, &'static str); 5] = [
        (Field::MinPairDistance, "min_pair_distance"),
        (Field::MinPairDistanceSettled, "min_pair_distance_settled"),
        (Field::TEnd, "t_end"),
        (Field::TargetDistance, "x_T_norm_final"),
        (Field::VFinal, "V_final"),
    ];

    fn name(self) -> &'static str {
        Field::ALL
            .iter()
            .find(|(f, _)| *f == self)
            .map_or("?", |(_, n)| n)
    }

    fn of(self, s: &Summary) -> f64 {
        match self {
            Field::MinPairDistance => s.min_pair_distance,
            Field::MinPairDistanceSettled => s.min_pair_distance_settled.unwrap_or(f64::INFINITY),
            Field::TEnd => s.t_end,
            Field::TargetDistance => s.x_T_norm_final,
            Field::VFinal => s.V_final,
        }
    }
}

impl Until {
    /// Parses `collision`, `reached`, `not_reached` or `FIELD<VALUE` / `FIELD>VALUE`.
    pub fn parse(s: &str) -> Result<Until, ConfigError> {
        let bad = |why: String| ConfigError::new(format!("--until {s}: {why}"));
        match s.trim() {
            "collision" => return Ok(Until::Collision),
            "reached" | "target_reached" => return Ok(Until::Reached),
            "not_reached" => return Ok(Until::NotReached),
            _ => {}
        }
        let Some(at) = s.find(['<', '>']) else {
            return Err(bad(format!(
                "not an outcome; use collision, reached, not_reached, or a bound on {} (e.g. min_pair_distance<0.05)",
                Field::ALL.map(|(_, n)| n).join(", ")
            )));
        };
        let (name, rest) = s.split_at(at);
        let below = rest.starts_with('<');
        let field = Field::ALL
            .iter()
            .find(|(_, n)| *n == name.trim())
            .map(|(f, _)| *f)
            .ok_or_else(|| {
                bad(format!(
                    "{} is not a summary value a bound can test ({})",
                    name.trim(),
                    Field::ALL.map(|(_, n)| n).join(", ")
                ))
            })?;
        let bound: f64 = rest[1..]
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| bad(format!("{} is not a finite number", rest[1..].trim())))?;
        let never = match field {
            Field::MinPairDistance
            | Field::MinPairDistanceSettled
            | Field::TargetDistance
            | Field::TEnd
            | Field::VFinal => below && bound <= 0.0,
        };
        if never {
            return Err(bad(format!(
                "no run can report {} below {bound}: it is never negative",
                field.name()
            )));
        }
        Ok(Until::Value {
            field,
            below,
            bound,
        })
    }

    /// Whether the outcome holds for a run's summary; `None` when the run failed numerically
    /// or was cut short (its outcome is unknown).
    pub fn holds(&self, s: &Summary) -> Option<bool> {
        if !s.stop_reason.is_complete() {
            return None;
        }
        Some(match self {
            Until::Collision => s.stop_reason == StopReason::Collision,
            Until::Reached => s.stop_reason == StopReason::TargetReached,
            Until::NotReached => s.stop_reason != StopReason::TargetReached,
            Until::Value {
                field,
                below,
                bound,
            } => {
                let v = field.of(s);
                if *below {
                    v < *bound
                } else {
                    v > *bound
                }
            }
        })
    }
}

impl std::fmt::Display for Until {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Until::Collision => f.write_str("collision"),
            Until::Reached => f.write_str("reached"),
            Until::NotReached => f.write_str("not_reached"),
            Until::Value {
                field,
                below,
                bound,
            } => write!(
                f,
                "{}{}{bound:?}",
                field.name(),
                if *below { "<" } else { ">" }
            ),
        }
    }
}

impl From<Until> for String {
    fn from(u: Until) -> String {
        u.to_string()
    }
}

impl TryFrom<String> for Until {
    type Error = ConfigError;
    fn try_from(s: String) -> Result<Until, ConfigError> {
        Until::parse(&s)
    }
}

/// A threshold study: what it varies, over which range, until which outcome, on which
/// placements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThresholdDef {
    /// The experiment key varied, e.g. `model.gamma1`.
    pub key: String,
    /// The range [LO, HI].
    pub range: (f64, f64),
    /// Log-spaced scan and geometric bisection.
    pub log: bool,
    /// The key takes whole numbers (`scenario.n_shepherds`, `scenario.n_targets`): the scan
    /// and the bisection visit integers only, and a threshold is exact (a bracket of
    /// neighbours). Absent, false, from folders of real keys.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub integer: bool,
    /// The outcome whose onset is sought.
    pub until: Until,
    /// The success rate whose smallest value is sought (`--rate P`, a key of whole numbers):
    /// per N, the smallest M at which the outcome holds on at least a share P of the
    /// placements, with its confidence. Every integer of the range is run. Absent from other
    /// studies.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate: Option<f64>,
    /// Placement seeds.
    pub seeds: Vec<u64>,
    /// Swarm sizes.
    pub sizes: Vec<usize>,
    /// Relative tolerance of a threshold (bracket width over its upper end).
    pub tol: f64,
    /// Points of the coarse scan (ends included).
    pub scan: usize,
    /// The base experiment, as resolved TOML.
    pub experiment: String,
    /// The identity of its law: a folder's records are resumed only with the law that made
    /// them. Absent from folders written before studies recorded it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<LawIdentity>,
    #[serde(skip)]
    base: Option<Experiment>,
}

/// `p` if it is a success rate a `--rate` study can seek: in (0, 1).
pub fn check_rate(p: f64) -> Result<f64, ConfigError> {
    if p.is_finite() && p > 0.0 && p < 1.0 {
        return Ok(p);
    }
    Err(ConfigError::new(format!(
        "--rate {}: a success rate in (0, 1)",
        Num(p)
    )))
}

/// The most values a `--rate` study runs on each placement.
pub const MAX_RATE_VALUES: usize = 100;

/// Whether `key` takes whole numbers in `base` (its value in the resolved experiment is an
/// integer, as `scenario.n_shepherds` is).
fn takes_integer(base: &Experiment, key: &str) -> bool {
    toml::Table::try_from(base.canonical_spec())
        .ok()
        .and_then(|t| keys::lookup(&t, key).cloned())
        .is_some_and(|v| v.is_integer())
}

/// Keys a threshold study sets itself or that are not numbers of a run.
const NOT_THRESHOLD: &[(&str, &str)] = &[
    ("scenario.n_sheep", "give the sizes with --sizes"),
    ("scenario.seed", "give the placements with --seeds"),
    ("scenario.target", "it is an index, not a parameter"),
];

impl ThresholdDef {
    /// The number of shepherds of the study's experiment (1 where a folder does not say).
    pub fn n_shepherds(&self) -> usize {
        self.base.as_ref().map_or(1, |b| b.n_shepherds())
    }

    /// A study of `key` over `range` on `base`, checked: the key exists and takes a number,
    /// the range is not empty (LO < HI) and positive for `log`, the tolerance and scan are sane,
    /// and a run can be built at both ends.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        base: &Experiment,
        key: &str,
        range: (f64, f64),
        log: bool,
        until: Until,
        seeds: Vec<u64>,
        sizes: Option<Vec<usize>>,
        tol: f64,
        scan: usize,
    ) -> Result<ThresholdDef, ConfigError> {
        if !keys::is_key(key) {
            return Err(keys::unknown_key("--key", key));
        }
        if let Some((_, why)) = NOT_THRESHOLD.iter().find(|(k, _)| *k == key) {
            return Err(ConfigError::new(format!(
                "--key: {key} cannot be a threshold's parameter: {why}"
            )));
        }
        if key.starts_with("output.") || key.starts_with("sweep.") || key == "name" {
            return Err(ConfigError::new(format!(
                "--key: {key} is not a parameter of a run"
            )));
        }
        let (lo, hi) = range;
        if !(lo.is_finite() && hi.is_finite()) || lo >= hi {
            return Err(ConfigError::new(format!(
                "--range {lo},{hi}: the range is empty or reversed (LO,HI needs LO < HI)"
            )));
        }
        if log && lo <= 0.0 {
            return Err(ConfigError::new(format!(
                "--range {lo},{hi} with --log: LO must be > 0"
            )));
        }
        if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
            return Err(ConfigError::new(format!(
                "--tol {tol}: a relative tolerance in (0, 1)"
            )));
        }
        if scan < 2 {
            return Err(ConfigError::new(format!(
                "--scan {scan}: a scan needs at least its two ends"
            )));
        }
        if seeds.is_empty() {
            return Err(ConfigError::new("--seeds: no placements"));
        }
        let sizes = sizes.unwrap_or_else(|| vec![base.n_sheep()]);
        if sizes.is_empty() || sizes.contains(&0) {
            return Err(ConfigError::new("--sizes: swarm sizes are at least 1"));
        }
        let integer = takes_integer(base, key);
        if integer && (lo.fract() != 0.0 || hi.fract() != 0.0) {
            return Err(ConfigError::new(format!(
                "--range {lo},{hi}: {key} takes whole numbers; give whole ends"
            )));
        }
        let def = ThresholdDef {
            key: key.to_string(),
            range,
            log,
            integer,
            until,
            rate: None,
            seeds,
            sizes,
            tol,
            scan,
            experiment: base.to_commented_toml(),
            law: Some(LawIdentity::of(base.law.law().as_ref(), &base.law_params)),
            base: Some(base.clone()),
        };
        // The key must take a number: build both ends of the first placement now.
        for v in [lo, hi] {
            def.experiment_at(def.sizes[0], def.seeds[0], v)
                .map_err(|e| {
                    ConfigError::new(format!(
                        "--key {key} = {}: {}",
                        def.show(v),
                        e.message.trim_start_matches("threshold: ")
                    ))
                })?;
        }
        Ok(def)
    }

    /// The same study asking for the smallest value whose success rate over the placements
    /// is at least `p` (`--rate`): for a key of whole numbers, over a range of at most
    /// [`MAX_RATE_VALUES`] values, each of which is then run (the scan covers them all, so
    /// every placement's outcome is known at every value).
    pub fn with_rate(mut self, p: f64) -> Result<Self, ConfigError> {
        check_rate(p)?;
        if !self.integer {
            return Err(ConfigError::new(format!(
                "--rate: the smallest value reaching a rate needs a key of whole numbers \
                 (scenario.n_shepherds, scenario.n_targets), not {}",
                self.key
            )));
        }
        let values = (self.range.1 - self.range.0) as usize + 1;
        if values > MAX_RATE_VALUES {
            return Err(ConfigError::new(format!(
                "--rate: the range {}..{} has {values} values; at most {MAX_RATE_VALUES} \
                 (each is run on every placement)",
                self.show(self.range.0),
                self.show(self.range.1)
            )));
        }
        self.rate = Some(p);
        self.scan = values;
        self.log = false;
        Ok(self)
    }

    /// The experiment of placement (N, seed) with the key at `value`.
    pub fn experiment_at(
        &self,
        n: usize,
        seed: u64,
        value: f64,
    ) -> Result<Experiment, ConfigError> {
        let base = self
            .base
            .as_ref()
            .expect("a study made by new() has its base");
        base.with_sets(
            &[
                format!("{}={}", self.key, self.show(value)),
                format!("scenario.n_sheep={n}"),
                format!("scenario.seed={seed}"),
            ],
            "threshold",
        )
    }

    /// The placements, in order: size, then seed.
    pub fn placements(&self) -> Vec<Placement> {
        self.sizes
            .iter()
            .flat_map(|&n| {
                self.seeds
                    .iter()
                    .map(move |&seed| Placement { n_sheep: n, seed })
            })
            .collect()
    }

    /// The coarse scan's values (for an integer key, rounded to whole numbers, each once).
    pub fn scan_values(&self) -> Vec<f64> {
        let (lo, hi) = self.range;
        let k = self.scan - 1;
        let mut values: Vec<f64> = (0..=k)
            .map(|i| {
                let f = i as f64 / k as f64;
                let v = if i == k {
                    hi
                } else if self.log {
                    lo * (hi / lo).powf(f)
                } else {
                    lo + f * (hi - lo)
                };
                if self.integer {
                    v.round()
                } else {
                    v
                }
            })
            .collect();
        values.dedup();
        values
    }

    /// A value strictly inside (a, b) that halves the bracket (for an integer key, a whole
    /// number; a bracket of neighbours has none and is [`ThresholdDef::narrow_enough`]).
    fn middle(&self, a: f64, b: f64) -> f64 {
        let m = if self.log {
            (a * b).sqrt()
        } else {
            0.5 * (a + b)
        };
        if self.integer {
            m.floor().max(a + 1.0)
        } else {
            m
        }
    }

    fn narrow_enough(&self, a: f64, b: f64) -> bool {
        if self.integer {
            return b - a <= 1.0;
        }
        (b - a) <= self.tol * b.abs().max(a.abs())
    }

    /// A value of the key as an experiment file writes it: whole for an integer key.
    pub fn show(&self, v: f64) -> String {
        if self.integer {
            format!("{}", v as i64)
        } else {
            format!("{v:?}")
        }
    }

    /// Whether a folder's study is this one (same key, range, outcome, placements, tolerance
    /// and experiment; the law's identity is compared apart, by [`identity_mismatch`]).
    fn same_as(&self, other: &ThresholdDef) -> bool {
        // The experiment is compared by its values, as a sweep's manifest is.
        let strip = |d: &ThresholdDef| {
            let mut d = d.clone();
            d.base = None;
            d.law = None;
            d.experiment = String::new();
            d
        };
        let values = crate::config::spec_values;
        strip(self) == strip(other)
            && (self.experiment == other.experiment
                || values(&self.experiment).is_some_and(|a| Some(a) == values(&other.experiment)))
    }
}
