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
use crate::conditions::gamma1_bound;
use crate::config::{keys, ConfigError, Experiment};
use crate::control::{identity_mismatch, LawIdentity};
use crate::error::{Error, FileError};
use crate::plot::{self, Curve, Dash, LinePlot};
use crate::record::{create_dir, write_atomic, Field as Cell, FolderLock, Outputs, Table};
use crate::run::{run_experiment, Limits, RunRequest, StopReason, Summary};
use crate::stats::{censored_quantile, Censored};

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
    /// Time the run ended.
    TEnd,
    /// |x_T| at the end.
    TargetDistance,
    /// V at the end.
    VFinal,
}

impl Field {
    const ALL: [(Field, &'static str); 4] = [
        (Field::MinPairDistance, "min_pair_distance"),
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
            Field::MinPairDistance | Field::TargetDistance | Field::TEnd | Field::VFinal => {
                below && bound <= 0.0
            }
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
    /// The outcome whose onset is sought.
    pub until: Until,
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
        let def = ThresholdDef {
            key: key.to_string(),
            range,
            log,
            until,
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
                        "--key {key} = {v:?}: {}",
                        e.message.trim_start_matches("threshold: ")
                    ))
                })?;
        }
        Ok(def)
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
                format!("{}={value:?}", self.key),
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

    /// The coarse scan's values.
    pub fn scan_values(&self) -> Vec<f64> {
        let (lo, hi) = self.range;
        let k = self.scan - 1;
        (0..=k)
            .map(|i| {
                let f = i as f64 / k as f64;
                if i == k {
                    hi
                } else if self.log {
                    lo * (hi / lo).powf(f)
                } else {
                    lo + f * (hi - lo)
                }
            })
            .collect()
    }

    fn middle(&self, a: f64, b: f64) -> f64 {
        if self.log {
            (a * b).sqrt()
        } else {
            0.5 * (a + b)
        }
    }

    fn narrow_enough(&self, a: f64, b: f64) -> bool {
        (b - a) <= self.tol * b.abs().max(a.abs())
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

/// One placement of a study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, Hash)]
pub struct Placement {
    /// Swarm size N.
    pub n_sheep: usize,
    /// Placement seed.
    pub seed: u64,
}

/// Where a placement's outcome starts to hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// It holds at the smallest value found, within the tolerance.
    Found,
    /// It already holds at LO.
    BelowRange,
    /// It holds nowhere in the range.
    AboveRange,
    /// A run failed numerically (the outcome at that value is unknown).
    Failed,
}

impl Verdict {
    fn as_str(self) -> &'static str {
        match self {
            Verdict::Found => "found",
            Verdict::BelowRange => "below-range",
            Verdict::AboveRange => "above-range",
            Verdict::Failed => "failed",
        }
    }
}

/// A refined flip of the outcome: it does not hold at `a` and holds at `b` (`rising`), or the
/// other way round.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Flip {
    /// Lower end of the bracket.
    pub a: f64,
    /// Upper end.
    pub b: f64,
    /// Whether the outcome starts to hold going up.
    pub rising: bool,
}

/// The result for one placement (a line of `thresholds.jsonl`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThresholdRecord {
    /// Which placement.
    #[serde(flatten)]
    pub placement: Placement,
    /// What was found.
    pub verdict: Verdict,
    /// The smallest value where the outcome holds (upper end of the first rising bracket; LO
    /// below range; none above range).
    pub threshold: Option<f64>,
    /// The first rising bracket.
    pub bracket: Option<(f64, f64)>,
    /// Every flip found, refined, in increasing order.
    pub flips: Vec<Flip>,
    /// Runs it took.
    pub runs: usize,
    /// For a failed placement, the value and the run's failure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
}

/// The record of a placement whose run failed numerically (its outcome there is unknown).
fn failed(p: Placement, flips: Vec<Flip>, runs: usize, failure: Option<String>) -> ThresholdRecord {
    ThresholdRecord {
        placement: p,
        verdict: Verdict::Failed,
        threshold: None,
        bracket: None,
        flips,
        runs,
        failure,
    }
}

/// Finds the threshold of one placement: the coarse scan, then each flip bisected.
pub fn find(
    def: &ThresholdDef,
    p: Placement,
    limits: &Limits,
) -> Result<Option<ThresholdRecord>, Error> {
    let mut runs = 0usize;
    let mut failure: Option<String> = None;
    let mut eval = |v: f64| -> Result<Option<Option<bool>>, Error> {
        let exp = def.experiment_at(p.n_sheep, p.seed, v)?;
        let r = run_experiment(
            &exp,
            RunRequest {
                limits: limits.clone(),
                ..RunRequest::default()
            },
        )?;
        runs += 1;
        let Some(summary) = super::settle(r.summary)? else {
            return Ok(None);
        };
        let h = def.until.holds(&summary);
        if h.is_none() && failure.is_none() {
            failure = Some(format!(
                "{} = {v:?}: {}",
                def.key,
                summary
                    .failure
                    .clone()
                    .unwrap_or_else(|| summary.stop_reason.as_str().to_string())
            ));
        }
        Ok(Some(h))
    };
    let values = def.scan_values();
    let mut holds = Vec::with_capacity(values.len());
    for &v in &values {
        match eval(v)? {
            None => return Ok(None),
            Some(None) => return Ok(Some(failed(p, Vec::new(), runs, failure.take()))),
            Some(Some(h)) => holds.push(h),
        }
    }
    let mut flips = Vec::new();
    for i in 0..values.len() - 1 {
        if holds[i] == holds[i + 1] {
            continue;
        }
        let (mut a, mut b) = (values[i], values[i + 1]);
        let rising = holds[i + 1];
        while !def.narrow_enough(a, b) {
            let m = def.middle(a, b);
            if !(m > a && m < b) {
                break; // the floating-point grid is finer than this bracket's values
            }
            match eval(m)? {
                None => return Ok(None),
                Some(None) => return Ok(Some(failed(p, flips, runs, failure.take()))),
                // Keep the flip between the ends: the end with the same outcome moves.
                Some(Some(h)) if h == rising => b = m,
                Some(Some(_)) => a = m,
            }
        }
        flips.push(Flip { a, b, rising });
    }
    let first_rise = flips.iter().find(|f| f.rising).copied();
    let (verdict, threshold, bracket) = if holds[0] {
        (Verdict::BelowRange, Some(def.range.0), None)
    } else if let Some(f) = first_rise {
        (Verdict::Found, Some(f.b), Some((f.a, f.b)))
    } else {
        (Verdict::AboveRange, None, None)
    };
    Ok(Some(ThresholdRecord {
        placement: p,
        verdict,
        threshold,
        bracket,
        flips,
        runs,
        failure: None,
    }))
}

/// What [`run_threshold`] did.
#[derive(Debug)]
pub struct ThresholdReport {
    /// Placements of the study.
    pub total: usize,
    /// Done before this invocation.
    pub already_done: usize,
    /// Done now.
    pub ran: usize,
    /// Whether Ctrl-C stopped it.
    pub interrupted: bool,
    /// The records, sorted.
    pub records: Vec<ThresholdRecord>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

fn read_records(path: &Path) -> Result<(Vec<ThresholdRecord>, u64), ConfigError> {
    super::sweep::read_jsonl(path, "threshold record", |r: &ThresholdRecord| r.placement)
}

/// A finished study folder: its definition (without the base experiment object: the
/// resolved TOML is in `experiment`) and its records, sorted.
pub fn read_study(dir: &Path) -> Result<(ThresholdDef, Vec<ThresholdRecord>), ConfigError> {
    let path = dir.join("threshold.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        ConfigError::new(format!(
            "{}: not a threshold study folder ({}: {e})",
            dir.display(),
            path.display()
        ))
    })?;
    let def: ThresholdDef = serde_json::from_str(&text).map_err(|e| {
        ConfigError::new(format!("{}: not a threshold manifest: {e}", path.display()))
    })?;
    let (mut records, _) = read_records(&dir.join("thresholds.jsonl"))?;
    records.sort_by_key(|r| r.placement);
    Ok((def, records))
}

/// A threshold study's placements of one swarm size, summarised.
pub struct SizeSummary {
    /// N.
    pub n_sheep: usize,
    /// Placements of this size.
    pub placements: usize,
    /// Placements per verdict: found, below the range, above it, failed.
    pub verdicts: [usize; 4],
    /// Placements whose outcome flipped more than once over the scan.
    pub non_monotone: usize,
    /// The thresholds found, in placement order.
    pub found: Vec<f64>,
    /// Every placement's threshold but the failed ones', censored at the range's ends (a
    /// placement below the range is [`Censored::Below`], above it [`Censored::Above`]): what
    /// the quantiles are taken over.
    pub censored: Vec<Censored>,
    /// Runs per placement, on average.
    pub runs_mean: f64,
}

impl SizeSummary {
    /// The q-quantile of the thresholds of every placement (but the failed), the censored
    /// counted at their ends ([`censored_quantile`]).
    pub fn quantile(&self, q: f64) -> Option<Censored> {
        censored_quantile(&self.censored, q)
    }
}

impl ThresholdRecord {
    /// The placement's threshold, censored at the range's ends; `None` for a failed one.
    pub fn censored(&self) -> Option<Censored> {
        match self.verdict {
            Verdict::Found => self.threshold.map(Censored::Value),
            Verdict::BelowRange => Some(Censored::Below),
            Verdict::AboveRange => Some(Censored::Above),
            Verdict::Failed => None,
        }
    }

    /// The intervals of the parameter where the outcome holds, from the scan's flips: from LO
    /// if it holds there, from each rising flip's upper end to the next falling flip's lower
    /// end, the last one up to HI.
    pub fn windows(&self, range: (f64, f64)) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        let mut from = (self.verdict == Verdict::BelowRange).then_some(range.0);
        for f in &self.flips {
            match (f.rising, from) {
                (true, None) => from = Some(f.b),
                (false, Some(start)) => {
                    out.push((start, f.a));
                    from = None;
                }
                _ => {}
            }
        }
        if let Some(start) = from {
            out.push((start, range.1));
        }
        out
    }
}

/// The study's placements summarised per swarm size, in the definition's order.
pub fn by_size(def: &ThresholdDef, records: &[ThresholdRecord]) -> Vec<SizeSummary> {
    def.sizes
        .iter()
        .map(|&n| {
            let rs: Vec<&ThresholdRecord> = records
                .iter()
                .filter(|r| r.placement.n_sheep == n)
                .collect();
            let count = |v: Verdict| rs.iter().filter(|r| r.verdict == v).count();
            SizeSummary {
                n_sheep: n,
                placements: rs.len(),
                verdicts: [
                    Verdict::Found,
                    Verdict::BelowRange,
                    Verdict::AboveRange,
                    Verdict::Failed,
                ]
                .map(count),
                non_monotone: rs.iter().filter(|r| r.flips.len() > 1).count(),
                found: rs
                    .iter()
                    .filter(|r| r.verdict == Verdict::Found)
                    .filter_map(|r| r.threshold)
                    .collect(),
                censored: rs.iter().filter_map(|r| r.censored()).collect(),
                runs_mean: rs.iter().map(|r| r.runs as f64).sum::<f64>() / rs.len().max(1) as f64,
            }
        })
        .collect()
}

fn record_line(rec: &ThresholdRecord) -> String {
    let mut s = serde_json::to_string(rec).expect("a record serialises");
    s.push('\n');
    s
}

/// Runs the placements of `def` that `out/thresholds.jsonl` does not hold yet, then writes
/// `thresholds.csv`, `quantiles.csv` and `thresholds.png`/`.svg` from all the records; with
/// `record_brackets`, each found threshold's two bracket ends are recorded in `brackets/`.
/// With `fresh`, what a study left in `out` (its manifest and records, the recorded bracket
/// ends) is removed first, whatever study that was.
pub fn run_threshold(
    def: &ThresholdDef,
    out: &Path,
    ensemble: &Ensemble,
    record_brackets: bool,
    fresh: bool,
) -> Result<ThresholdReport, Error> {
    let _lock = FolderLock::create(out, "threshold study")?;
    if fresh {
        super::sweep::remove_records(out, &["threshold.json", "thresholds.jsonl", "brackets"])?;
    }
    open_manifest(def, out)?;
    let log_path = out.join("thresholds.jsonl");
    let (done, intact) = read_records(&log_path)?;
    let done_keys: BTreeSet<Placement> = done.iter().map(|r| r.placement).collect();
    let all = def.placements();
    let todo: Vec<Placement> = all
        .iter()
        .copied()
        .filter(|p| !done_keys.contains(p))
        .collect();
    let io = |e| FileError::new("write", &log_path, e);
    let mut log = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(io)?;
    log.set_len(intact).map_err(io)?;
    let ran = ensemble.run(
        &todo,
        |p| (p.n_sheep * p.n_sheep) as f64,
        |p, limits| find(def, *p, limits),
        |_, rec| {
            let rec = rec?;
            log.write_all(record_line(&rec).as_bytes())
                .and_then(|_| log.flush())
                .map_err(|e| FileError::new("write", &log_path, e))?;
            Ok(format!(
                "N = {} seed {}: {}",
                rec.placement.n_sheep,
                rec.placement.seed,
                rec.threshold
                    .map_or(rec.verdict.as_str().to_string(), |t| format!("{t:.6e}"))
            ))
        },
    )?;
    let (mut records, _) = read_records(&log_path)?;
    records.sort_by_key(|r| r.placement);
    let mut files = Vec::new();
    if !ran.interrupted {
        let canonical: String = records.iter().map(record_line).collect();
        write_atomic(&log_path, canonical.as_bytes())?;
        files.extend(write_tables(def, &records, out)?);
        if record_brackets {
            files.extend(record_bracket_ends(def, &records, out)?);
        }
    }
    Ok(ThresholdReport {
        total: all.len(),
        already_done: all.len() - todo.len(),
        ran: ran.done,
        interrupted: ran.interrupted,
        records,
        files,
    })
}

/// Writes the study's manifest `threshold.json` in `out`, or checks that the one there is this
/// study's (the same definition and law identity): a folder answers one question.
fn open_manifest(def: &ThresholdDef, out: &Path) -> Result<(), Error> {
    let manifest_path = out.join("threshold.json");
    match std::fs::read_to_string(&manifest_path) {
        Ok(text) => {
            let old: ThresholdDef = serde_json::from_str(&text).map_err(|e| {
                ConfigError::new(format!(
                    "{}: not a threshold manifest: {e}",
                    manifest_path.display()
                ))
            })?;
            if !old.same_as(def) {
                return Err(Error::output(
                    out,
                    format!(
                        "{} holds a different threshold study (its threshold.json differs); use another --out, or --fresh to start over there",
                        out.display()
                    ),
                ));
            }
            let (was, now) = (old.law.as_slice(), def.law.as_slice());
            if let Some(why) = identity_mismatch(was, now) {
                return Err(Error::output(
                    out,
                    format!(
                        "{}: {why}; run with --fresh to start over, or use another --out",
                        out.display()
                    ),
                ));
            }
            if old.law.is_none() {
                // A folder from before laws were recorded, whose built-in law passes: it now
                // records it.
                let text = serde_json::to_string_pretty(def).expect("a study serialises");
                write_atomic(&manifest_path, text.as_bytes())?;
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let text = serde_json::to_string_pretty(def).expect("a study serialises");
            write_atomic(&manifest_path, text.as_bytes())?;
        }
        Err(e) => return Err(FileError::new("read", &manifest_path, e).into()),
    }
    Ok(())
}

/// `thresholds.csv`, `quantiles.csv` and the plot.
fn write_tables(
    def: &ThresholdDef,
    records: &[ThresholdRecord],
    out: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let bracket =
        |k: usize| move |r: &ThresholdRecord| Cell::sci_or_empty(r.bracket.map(|b| [b.0, b.1][k]));
    let csv = Table::new()
        .column("n_sheep", |r: &ThresholdRecord| {
            Cell::Int(r.placement.n_sheep as u64)
        })
        .column("seed", |r: &ThresholdRecord| Cell::Int(r.placement.seed))
        .column("verdict", |r: &ThresholdRecord| r.verdict.as_str().into())
        .column("threshold", |r: &ThresholdRecord| {
            Cell::sci_or_empty(r.threshold)
        })
        .column("bracket_lo", bracket(0))
        .column("bracket_hi", bracket(1))
        .column("flips", |r: &ThresholdRecord| {
            let flips: Vec<String> = r
                .flips
                .iter()
                .map(|f| format!("{}[{:e};{:e}]", if f.rising { "+" } else { "-" }, f.a, f.b))
                .collect();
            flips.join(" ").into()
        })
        .column("runs", |r: &ThresholdRecord| Cell::Int(r.runs as u64))
        .column("failure", |r: &ThresholdRecord| {
            Cell::quoted(r.failure.as_deref().unwrap_or(""))
        })
        .render(records);
    let t_csv = out.join("thresholds.csv");
    write_atomic(&t_csv, csv.as_bytes())?;
    let rows = by_size(def, records);
    let verdicts = |k: usize| move |r: &SizeSummary| Cell::Int(r.verdicts[k] as u64);
    let (lo, hi) = def.range;
    let q = |p: f64| {
        move |r: &SizeSummary| match r.quantile(p) {
            None => Cell::Empty,
            Some(Censored::Value(v)) => Cell::Sci(v),
            Some(Censored::Below) => Cell::text(&format!("<{lo:e}")),
            Some(Censored::Above) => Cell::text(&format!(">{hi:e}")),
        }
    };
    let q = Table::new()
        .column("n_sheep", |r: &SizeSummary| Cell::Int(r.n_sheep as u64))
        .column("placements", |r: &SizeSummary| {
            Cell::Int(r.placements as u64)
        })
        .column("found", verdicts(0))
        .column("below_range", verdicts(1))
        .column("above_range", verdicts(2))
        .column("failed", verdicts(3))
        .column("non_monotone", |r: &SizeSummary| {
            Cell::Int(r.non_monotone as u64)
        })
        .column("q10", q(0.1))
        .column("median", q(0.5))
        .column("q90", q(0.9))
        .column("runs_mean", |r: &SizeSummary| {
            format!("{:.1}", r.runs_mean).into()
        })
        .render(&rows);
    let q_csv = out.join("quantiles.csv");
    write_atomic(&q_csv, q.as_bytes())?;
    let mut files = vec![t_csv, q_csv];
    files.extend(plot_thresholds(def, records, &out.join("thresholds"))?);
    Ok(files)
}

/// The reference value of a threshold where one is known, with its label: for γ1 and a
/// collision, Theorem 1's bound γ1 = M_b·ℓ_y (f_y^max = γ1/ℓ_y < M_b is sufficient for no
/// collision), M_b·ℓ_y/M for a team of M ([`gamma1_bound`]).
pub fn reference(def: &ThresholdDef) -> Option<(f64, String)> {
    let base = def.base.as_ref()?;
    let collision_like = matches!(
        def.until,
        Until::Collision
            | Until::Value {
                field: Field::MinPairDistance,
                below: true,
                ..
            }
    );
    let m = def.n_shepherds();
    let label = if m == 1 {
        "Theorem 1: γ1 = M_b·ℓ_y".to_string()
    } else {
        format!("Theorem 1 for M = {m} shepherds: γ1 = M_b·ℓ_y/M")
    };
    (def.key == "model.gamma1" && collision_like).then(|| (gamma1_bound(&base.model, m), label))
}

/// Where the strip plot puts a placement: against its seed for one size, else against N,
/// spread a little so that equal values do not hide each other.
struct Strip<'d> {
    def: &'d ThresholdDef,
    by_seed: bool,
    /// The x range the plot's reference lines span.
    ends: (f64, f64),
}

impl<'d> Strip<'d> {
    fn new(def: &'d ThresholdDef) -> Self {
        let by_seed = def.sizes.len() == 1;
        let span = |v: &mut dyn Iterator<Item = f64>| {
            v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            })
        };
        let ends = if by_seed {
            let (a, b) = span(&mut def.seeds.iter().map(|&s| s as f64));
            (a - 0.5, b + 0.5)
        } else {
            let (a, b) = span(&mut def.sizes.iter().map(|&n| n as f64));
            (a * 0.9, b * 1.1)
        };
        Strip { def, by_seed, ends }
    }

    fn x(&self, p: &Placement) -> f64 {
        if self.by_seed {
            return p.seed as f64;
        }
        let k = self
            .def
            .seeds
            .iter()
            .position(|&s| s == p.seed)
            .unwrap_or(0);
        p.n_sheep as f64 * (1.0 + 0.04 * ((k % 9) as f64 - 4.0) / 4.0)
    }

    /// A median's points: a level across the plot for one size, one point per size else.
    fn level(&self, n: usize, y: f64) -> Vec<(f64, f64)> {
        if self.by_seed {
            vec![(self.ends.0, y), (self.ends.1, y)]
        } else {
            vec![(n as f64, y)]
        }
    }
}

fn strip_curve(label: String, color: [u8; 3], dash: Dash, points: Vec<(f64, f64)>) -> Curve {
    Curve {
        label,
        color,
        dash,
        markers: dash != Dash::Points && dash != Dash::Bars,
        points,
        bars: Vec::new(),
        band: Vec::new(),
    }
}

/// The strip plot: each placement's threshold, every window where its outcome holds (several
/// for a placement whose outcome flips more than once), the median per size over every placement (censored at the range's
/// ends, [`censored_quantile`]), the placements beyond either end drawn at it, and Theorem
/// 1's bound where it applies.
/// The median over every placement per N (censored at the range's ends: dotted where it lies
/// beyond them) and, where one is known, the reference value ([`reference`]).
fn median_curves(def: &ThresholdDef, records: &[ThresholdRecord], strip: &Strip<'_>) -> Vec<Curve> {
    let (lo, hi) = def.range;
    let mut curves = Vec::new();
    let (mut medians, mut beyond) = (Vec::new(), Vec::new());
    for s in by_size(def, records) {
        match s.quantile(0.5) {
            Some(Censored::Value(m)) => medians.extend(strip.level(s.n_sheep, m)),
            Some(Censored::Below) => beyond.extend(strip.level(s.n_sheep, lo)),
            Some(Censored::Above) => beyond.extend(strip.level(s.n_sheep, hi)),
            None => {}
        }
    }
    let red = [214, 39, 40];
    curves.push(strip_curve(
        "median over all placements (censored at the range's ends)".into(),
        red,
        Dash::Solid,
        medians,
    ));
    if !beyond.is_empty() {
        curves.push(strip_curve(
            "median beyond the range (drawn at its end)".into(),
            red,
            Dash::Dotted,
            beyond,
        ));
    }
    if let Some((v, label)) = reference(def) {
        let (x0, x1) = strip.ends;
        curves.push(strip_curve(
            format!("{label} = {v}"),
            [44, 160, 44],
            Dash::Dashed,
            vec![(x0, v), (x1, v)],
        ));
        curves.last_mut().expect("pushed").markers = false;
    }
    curves
}

fn plot_thresholds(
    def: &ThresholdDef,
    records: &[ThresholdRecord],
    stem: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let strip = Strip::new(def);
    let (lo, hi) = def.range;
    let of = |v: Verdict| records.iter().filter(move |r| r.verdict == v);
    let mut curves = vec![strip_curve(
        "threshold per placement".into(),
        [31, 119, 180],
        Dash::Points,
        of(Verdict::Found)
            .map(|r| (strip.x(&r.placement), r.threshold.unwrap_or(f64::NAN)))
            .collect(),
    )];
    // Where the outcome holds: every window the scan found, so that a placement whose outcome
    // flips more than once shows each (a monotone one's is its threshold up to HI).
    let mut windows = strip_curve(
        "where it holds (every window found)".into(),
        [140, 190, 225],
        Dash::Bars,
        Vec::new(),
    );
    for r in records {
        for (a, b) in r.windows(def.range) {
            windows.points.push((strip.x(&r.placement), a));
            windows.bars.push((a, b));
        }
    }
    if !windows.points.is_empty() {
        curves.push(windows);
    }
    curves.extend(median_curves(def, records, &strip));
    // Placements whose outcome never flips to holding inside the range, drawn at its ends.
    let (above, below) = (
        of(Verdict::AboveRange).count(),
        of(Verdict::BelowRange).count(),
    );
    for (verdict, y, label, color) in [
        (
            Verdict::AboveRange,
            hi,
            format!("none up to {hi} (drawn at it)"),
            [150, 150, 150],
        ),
        (
            Verdict::BelowRange,
            lo,
            format!("already at {lo} (drawn at it)"),
            [0, 0, 0],
        ),
    ] {
        let points: Vec<(f64, f64)> = of(verdict).map(|r| (strip.x(&r.placement), y)).collect();
        if !points.is_empty() {
            curves.push(strip_curve(label, color, Dash::Points, points));
        }
    }
    let flipping = records.iter().filter(|r| r.flips.len() > 1).count();
    // The counts that are not zero, short enough for the title's width.
    let counts: Vec<String> = [
        (above, format!("{above} above {hi}")),
        (below, format!("{below} below {lo}")),
        (flipping, format!("{flipping} non-monotone")),
    ]
    .into_iter()
    .filter(|(k, _)| *k > 0)
    .map(|(_, s)| s)
    .collect();
    let plot = LinePlot {
        title: format!(
            "{}: first {} ({} placements{}{})",
            def.key,
            def.until,
            records.len(),
            if counts.is_empty() { "" } else { ": " },
            counts.join(", ")
        ),
        x_label: format!(
            "{}{}",
            if strip.by_seed {
                format!("placement (seed), N = {}", def.sizes[0])
            } else {
                "swarm size N".into()
            },
            team_label(def)
        ),
        y_label: def.key.clone(),
        log_x: !strip.by_seed,
        log_y: def.log,
        curves,
    };
    Ok(plot::lines(stem, &plot)?)
}

/// The study's team for a plot's label (`, 4 shepherds, 4 targets`; nothing for one of each).
fn team_label(def: &ThresholdDef) -> String {
    match def.base.as_ref() {
        Some(b) if b.n_shepherds() > 1 || b.n_targets() > 1 => {
            let plural =
                |k: usize, what: &str| format!("{k} {what}{}", if k == 1 { "" } else { "s" });
            format!(
                "; {}, {}",
                plural(b.n_shepherds(), "shepherd"),
                plural(b.n_targets(), "target")
            )
        }
        _ => String::new(),
    }
}

/// Records the runs at both ends of each found threshold's bracket in `brackets/`, named
/// `N<n>-seed<s>-{below,above}` (the outcome does not hold, then holds).
fn record_bracket_ends(
    def: &ThresholdDef,
    records: &[ThresholdRecord],
    out: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let dir = out.join("brackets");
    create_dir(&dir)?;
    let mut files = Vec::new();
    for r in records {
        let Some((a, b)) = r.bracket else { continue };
        for (v, side) in [(a, "below"), (b, "above")] {
            let mut exp = def.experiment_at(r.placement.n_sheep, r.placement.seed, v)?;
            exp.name = format!("N{}-seed{}-{side}", r.placement.n_sheep, r.placement.seed);
            let res = run_experiment(
                &exp,
                RunRequest {
                    outputs: Outputs {
                        rrd: true,
                        mcap: true,
                        force: true,
                        ..Outputs::default()
                    },
                    dir: Some(dir.clone()),
                    ..RunRequest::default()
                },
            )?;
            files.extend(res.files.iter().cloned());
            super::settle(res.summary)?;
        }
    }
    Ok(files)
}
