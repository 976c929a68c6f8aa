//! The claims report: each of the paper's claims, what was run to test it, the numbers, and a
//! verdict computed from those numbers.

use std::path::PathBuf;

use serde::Serialize;

use super::ensemble::Ensemble;
use crate::config::{ConfigError, Experiment, MAX_SHEEP};
use crate::error::Error;
use crate::observe::{Trace, TracePoint};
use crate::run::{Limits, StopReason};
use crate::study::folder::files;

mod fig2;
mod report;
mod theorem1;
mod theorem2;

pub use report::{to_markdown, write_report};

/// A verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The simulations agree with the claim.
    Holds,
    /// They agree, with a qualification stated in the numbers.
    HoldsWithCaveats,
    /// They contradict it; the breaking cases are listed.
    DoesNotHold,
    /// The runs that would decide it are not all there (an unfinished or partial sweep).
    NotEnoughEvidence,
}

impl Verdict {
    /// Words for the report.
    pub fn as_str(&self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::HoldsWithCaveats => "holds with caveats",
            Verdict::DoesNotHold => "does not hold",
            Verdict::NotEnoughEvidence => "not enough evidence",
        }
    }
}

/// One claim and its evidence.
#[derive(Debug, Clone, Serialize)]
pub struct Claim {
    /// Short id.
    pub id: String,
    /// The claim, as the paper makes it.
    pub claim: String,
    /// What was run.
    pub ran: String,
    /// The numbers.
    pub numbers: Vec<String>,
    /// The verdict.
    pub verdict: Verdict,
    /// Cases that break or qualify the claim (seed, N, …).
    pub cases: Vec<String>,
}

/// What `shepherd claims` runs.
#[derive(Debug, Clone)]
pub struct ClaimsOptions {
    /// Seeds per configuration (1..=seeds).
    pub seeds: u64,
    /// Swarm sizes for the Fig. 2 claim.
    pub sizes: Vec<usize>,
    /// Swarm sizes for the Theorem 1 and 2 runs.
    pub theorem_sizes: Vec<usize>,
    /// Use the records of an existing sweep folder for the Fig. 2 claim instead of running.
    pub sweep_dir: Option<PathBuf>,
    /// Folder for the claims' own sweep and recordings.
    pub out: PathBuf,
    /// Random off-surface states sampled for Theorem 2.
    pub vdot_samples: usize,
    /// Finished `shepherd threshold --key model.gamma1` folders whose measured thresholds
    /// the Theorem 1 claim reports as its margin.
    pub threshold_dirs: Vec<PathBuf>,
}

impl ClaimsOptions {
    /// Refuses options that cannot give evidence, before anything runs.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.seeds == 0 {
            return Err(ConfigError::new("--seeds must be at least 1"));
        }
        for (flag, sizes) in [
            ("--sizes", &self.sizes),
            ("--theorem-sizes", &self.theorem_sizes),
        ] {
            if sizes.is_empty() {
                return Err(ConfigError::new(format!(
                    "{flag}: give at least one swarm size"
                )));
            }
            if let Some(n) = sizes.iter().find(|&&n| n == 0 || n > MAX_SHEEP) {
                return Err(ConfigError::new(format!(
                    "{flag}: {n} is not a swarm size (1 … {MAX_SHEEP})"
                )));
            }
        }
        // The largest of its studies: the Fig. 2 sweep (both laws on every size) or the
        // theorem runs.
        let per_seed = (2 * self.sizes.len()).max(self.theorem_sizes.len()) as u64;
        super::check_runs(
            &format!("--seeds {}", self.seeds),
            self.seeds.saturating_mul(per_seed),
        )?;
        for d in &self.threshold_dirs {
            let (def, _) = super::threshold::read_study(d)?;
            if def.key != "model.gamma1" {
                return Err(ConfigError::new(format!(
                    "--from-threshold {}: a study of {}, not of model.gamma1",
                    d.display(),
                    def.key
                )));
            }
        }
        if let Some(d) = &self.sweep_dir {
            if !d.join(files::SWEEP_MANIFEST).is_file() {
                return Err(ConfigError::new(format!(
                    "--from-sweep {}: not a sweep folder (no sweep.json)",
                    d.display()
                )));
            }
        }
        Ok(())
    }
}

/// The Fig. 1a preset (Section V's constants) with its own method, recording nothing: the
/// theorem runs of `docs/claims.md` (the embedded default's `auto` would change their bits).
fn base() -> Result<Experiment, ConfigError> {
    Experiment::fig1a_preset()?.with(|s| {
        s.output.csv = false;
        s.output.rrd = false;
        s.output.mcap = false;
    })
}

struct ClaimRun {
    n: usize,
    seed: u64,
    stop: StopReason,
    t_end: f64,
    min_pair: f64,
    samples: Vec<TracePoint>,
}

/// Runs `exp` for every size and seed 1..=seeds; results in (size, seed) order.
fn runs(
    exp: &Experiment,
    sizes: &[usize],
    seeds: u64,
    ensemble: &Ensemble,
) -> Result<Vec<ClaimRun>, Error> {
    let tasks: Vec<(usize, u64)> = sizes
        .iter()
        .flat_map(|&n| (1..=seeds).map(move |s| (n, s)))
        .collect();
    let mut results: Vec<Option<ClaimRun>> = (0..tasks.len()).map(|_| None).collect();
    let ran = ensemble.run(
        &tasks,
        |&(n, _)| n as f64,
        |&(n, seed), limits: &Limits| {
            let exp = exp.with(|s| {
                s.scenario.n_sheep = n as u64;
                s.scenario.seed = seed;
            })?;
            let mut trace = Trace::default();
            let Some(sum) = super::admit(exp.run(&mut trace, limits)?)? else {
                return Ok(None);
            };
            Ok(Some(ClaimRun {
                n,
                seed,
                stop: sum.stop_reason,
                t_end: sum.t_end,
                min_pair: sum.min_pair_distance,
                samples: trace.samples,
            }))
        },
        |i, r| {
            results[i] = Some(r?);
            Ok(String::new())
        },
    )?;
    if ran.interrupted {
        return Err(Error::Interrupted("interrupted; no report written".into()));
    }
    Ok(results.into_iter().flatten().collect())
}

/// Runs every claim's simulations on `ensemble`, writes the report to `out/claims.md`, and
/// returns the claims with verdicts and the report's path.
pub fn claims(o: &ClaimsOptions, ensemble: &Ensemble) -> Result<(Vec<Claim>, PathBuf), Error> {
    o.validate()?;
    let _lock = super::StudyKind::Claims.open(&o.out, "claims")?;
    let (t1, held) = theorem1::theorem1(o, ensemble)?;
    let t2 = theorem2::theorem2(o, &held)?;
    let f2 = fig2::fig2(o, ensemble)?;
    let claims = vec![t1, t2, f2];
    let path = o.out.join(files::CLAIMS);
    write_report(&path, &claims)?;
    super::folder::stamp_folder(&o.out)?;
    Ok((claims, path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_theorem_runs_use_the_presets_own_method_not_the_defaults_auto() {
        // docs/claims.md was made with the preset's dopri5; the embedded default's `auto`
        // (rkc at N = 50) changed its numbers once without a word.
        let preset: toml::Table = crate::config::DEFAULT_EXPERIMENT.parse().unwrap();
        let written = preset["integrator"]["method"].as_str().unwrap();
        assert_eq!(base().unwrap().spec.integrator.method.as_str(), written);
        assert_ne!(written, crate::config::DEFAULT_METHOD.as_str());
    }
}
