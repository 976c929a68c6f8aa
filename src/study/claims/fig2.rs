//! Fig. 2 (the proposed law against the baseline over N): the adaptive paired sweep, its
//! evidence (paired e-values, success and time to goal) and why a stalled cell stopped.

use std::collections::BTreeMap;

use super::{Claim, ClaimsOptions, Verdict};
use crate::config::{AdaptiveSpec, ConfigError};
use crate::error::{Error, Num};
use crate::run::StopReason;
use crate::stats::quantile;
use crate::stats::sequential::{discordant, paired_e_value};
use crate::study::ensemble::Ensemble;
use crate::study::folder::files;
use crate::study::sweep::{
    adaptive, mean_curves, missing, outcomes, reached, read_runs, run_sweep, Group, Manifest,
    Outcome, RunRecord, SweepDef,
};

/// The Fig. 2 evidence: a finished sweep's records, or a reduced sweep of our own.
fn fig2_evidence(
    o: &ClaimsOptions,
    ensemble: &Ensemble,
) -> Result<(Manifest, Vec<RunRecord>), Error> {
    Ok(match &o.sweep_dir {
        Some(d) => {
            let m: Manifest = serde_json::from_str(
                &std::fs::read_to_string(d.join(files::SWEEP_MANIFEST)).map_err(|e| {
                    ConfigError::new(format!("{}: not a sweep folder ({e})", d.display()))
                })?,
            )
            .map_err(|e| ConfigError::new(format!("{}: {e}", d.display())))?;
            if !m.vary.is_empty() {
                return Err(ConfigError::new(format!(
                    "{}: a sweep over [sweep.vary] mixes parameter cells; the Fig. 2 claim \
                     needs a sweep without it",
                    d.display()
                ))
                .into());
            }
            let (r, _) = read_runs(&d.join(files::RUNS))?;
            (m, r)
        }
        None => {
            let fig2 = SweepDef::load(None, &[])?.base.with(|s| {
                s.name = Some("claims-fig2".into());
                let sweep = s.sweep.get_or_insert_with(Default::default);
                sweep.seeds = vec![1, o.seeds];
                sweep.n_sheep = Some(o.sizes.iter().map(|&n| n as u64).collect());
                // Adaptive: a size stops once both rates are known to ±0.1 or the paired
                // test has decided between the laws; at most --seeds seeds.
                sweep.adaptive = Some(AdaptiveSpec {
                    half_width: Some(0.1),
                    confidence: 0.95,
                    batch: o.seeds.min(10),
                    max_seeds: Some(o.seeds),
                    decide: None,
                });
            })?;
            let def = SweepDef::new(fig2)?;
            let dir = o.out.join("claims-fig2");
            let report = run_sweep(&def, &dir, (1, 1), ensemble)?;
            if report.interrupted {
                return Err(Error::Interrupted(format!(
                    "interrupted; the runs so far are kept in {}",
                    dir.display()
                )));
            }
            let (r, _) = read_runs(&dir.join(files::RUNS))?;
            (def.manifest(), r)
        }
    })
}

/// Where the proposed law's unsuccessful runs stop (their final |x_T|), held against the
/// stall-radius explanation and the K1 × ℓ_y map.
fn stall_note(manifest: &Manifest, records: &[RunRecord]) -> Result<Option<String>, Error> {
    let stalled: Vec<f64> = records
        .iter()
        .filter(|r| {
            r.task.controller.is("lyapunov") && r.summary.stop_reason != StopReason::TargetReached
        })
        .map(|r| r.summary.x_T_norm_final)
        .collect();
    if stalled.is_empty() {
        return Ok(None);
    }
    // The sweep's own model (a campaign may have set K1 or ℓ_y), not the default's.
    let model = SweepDef::from_manifest(manifest)?.base.model;
    let (k1, l_y) = (model.k1, model.l_y);
    let median = quantile(&stalled, 0.5);
    Ok(Some(format!(
        "The proposed law's {} unsuccessful runs end with |x_T| between {:.3} and {:.3} (median {:.3}): \
         on the sliding surface y = K1·x_T the shepherd then stands (K1 − 1)|x_T| = {:.3} from the \
         target (median), against ℓ_y = {l_y}. The K1 × ℓ_y map \
         (`shepherd sweep experiments/k1-ly-map.toml`; README, \"Parameter studies\") finds that \
         distance unchanged by ℓ_y (about 0.53 for every ℓ_y from 0.05 to 1): the stall is not where f_y \
         changes to its near-field law (|x_T| = ℓ_y/(K1 − 1) = {:.3} here).",
        stalled.len(),
        quantile(&stalled, 0.0),
        quantile(&stalled, 1.0),
        median,
        (k1 - 1.0) * median,
        l_y / (k1 - 1.0)
    )))
}

/// The paired comparison of the two laws at size `n` on the seeds both ran: (seeds the
/// proposed law alone reached, seeds the baseline alone reached, the e-value of a difference).
fn paired_at(records: &[RunRecord], n: usize) -> (u64, u64, f64) {
    let at = |law: &str| -> BTreeMap<u64, bool> {
        records
            .iter()
            .filter(|r| r.task.n_sheep == n && r.task.controller.is(law))
            .map(|r| (r.task.seed, reached(r)))
            .collect()
    };
    let (lyap, far) = (at("lyapunov"), at("farthest"));
    let (won, lost) = discordant(
        lyap.iter()
            .filter_map(|(seed, l)| far.get(seed).map(|f| (*l, *f))),
    );
    (won, lost, paired_e_value(won, lost))
}

/// What one swarm size shows: its line of numbers, its failing cases, whether the proposed law
/// reached in every run and whether its mean |x_T| curve lies below the baseline's.
struct SizeEvidence {
    numbers: String,
    cases: Vec<String>,
    all_reach: bool,
    better: bool,
}

/// The evidence at swarm size `n`, if the proposed law ran there.
fn size_evidence(
    manifest: &Manifest,
    records: &[RunRecord],
    outs: &[Outcome],
    curves: &[(Group, Vec<f64>)],
    n: usize,
    confidence: f64,
) -> Option<SizeEvidence> {
    let l = outs
        .iter()
        .find(|o| o.n_sheep == n && o.controller.is("lyapunov"))?;
    let far = outs
        .iter()
        .find(|o| o.n_sheep == n && o.controller.is("farthest"));
    let area = |c: &str| {
        curves
            .iter()
            .find(|((_, m, cc), _)| *m == n && cc.is(c))
            .map(|(_, v)| v.iter().sum::<f64>() * manifest.grid)
    };
    let mut cases = Vec::new();
    let all_reach = l.reached >= l.runs;
    if !all_reach {
        cases.push(format!(
            "proposed, N = {n}: seeds {:?} did not reach |x_T| < {} by t = {} (`shepherd run --sheep {n} --seed {}`)",
            l.not_reached_seeds, manifest.stop_radius, manifest.t_max, l.not_reached_seeds[0]
        ));
    }
    let (al, af) = (area("lyapunov"), area("farthest"));
    let better = match (al, af) {
        (Some(a), Some(b)) => a < b,
        _ => true,
    };
    let (won, lost, e) = paired_at(records, n);
    let paired = if e >= 1.0 / (1.0 - confidence) {
        format!(
            "the {} law reaches more often",
            if won > lost { "proposed" } else { "baseline" }
        )
    } else {
        "undecided".to_string()
    };
    let numbers = format!(
        "N = {n}: proposed reached in {}/{} runs ({} {:.2}–{:.2}), mean time {:.2}; baseline {}; ∫ mean |x_T| dt: proposed {}, baseline {}; paired on the same seeds: proposed alone reached {won}, baseline alone {lost}, e-value {e:.3} ({paired} at {} %).",
        l.reached,
        l.runs,
        manifest.interval_name(),
        l.success_ci.0,
        l.success_ci.1,
        l.time_to_reach_mean,
        far.map(|f| format!("reached in {}/{} runs, mean time {:.2}", f.reached, f.runs, f.time_to_reach_mean))
            .unwrap_or_else(|| "not run".into()),
        al.map_or("–".into(), |a| format!("{a:.2}")),
        af.map_or("–".into(), |a| format!("{a:.2}")),
        Num(100.0 * confidence),
    );
    if !better {
        cases.push(format!(
            "N = {n}: the baseline's mean curve is lower than the proposed one"
        ));
    }
    Some(SizeEvidence {
        numbers,
        cases,
        all_reach,
        better,
    })
}

pub(super) fn fig2(o: &ClaimsOptions, ensemble: &Ensemble) -> Result<Claim, Error> {
    let (manifest, all) = fig2_evidence(o, ensemble)?;
    // An adaptive sweep's numbers are of the seeds each size was judged on.
    let judged = adaptive::judge(&manifest, &all);
    let records = &judged.records[..];
    let confidence = manifest.adaptive.map_or(0.95, |a| a.confidence);
    let outs = outcomes(&manifest, &judged);
    let mut numbers = Vec::new();
    let mut cases = Vec::new();
    let mut all_reach = true;
    let mut beats = true;
    let sizes: Vec<usize> = {
        let mut s: Vec<usize> = outs.iter().map(|o| o.n_sheep).collect();
        s.dedup();
        s
    };
    let curves = mean_curves(&manifest, records);
    for &n in &sizes {
        let Some(size) = size_evidence(&manifest, records, &outs, &curves, n, confidence) else {
            continue;
        };
        numbers.push(size.numbers);
        cases.extend(size.cases);
        all_reach &= size.all_reach;
        beats &= size.better;
    }
    if let Some(note) = stall_note(&manifest, records)? {
        numbers.push(note);
    }
    let absent = missing(&manifest, &all);
    if !absent.is_empty() {
        numbers.insert(
            0,
            format!(
                "Only {} of the sweep's {} runs are there (an unfinished or partially merged sweep): \
                 the numbers below are not evidence for the claim.",
                records.len(),
                records.len() + absent.len()
            ),
        );
    }
    let verdict = match (absent.is_empty(), all_reach, beats) {
        (false, _, _) => Verdict::NotEnoughEvidence,
        (true, true, true) => Verdict::Holds,
        _ => Verdict::DoesNotHold,
    };
    Ok(Claim {
        id: "fig2".into(),
        claim: "Fig. 2: the proposed method brings the target within |x_T| < 0.1 before t = 200 for every swarm size, and faster than the farthest-agent baseline.".into(),
        ran: format!(
            "{} runs{}: N ∈ {:?}, seeds {}–{}, both controllers (baseline gains C1, C2, C3 = 2, 0.5, 1){}.",
            records.len(),
            match &manifest.adaptive {
                Some(_) => format!(
                    " of at most {} (adaptive: each size stopped when the paired test decided, both \
                     rates were known, or at the last seed)",
                    manifest.tasks().len()
                ),
                None => String::new(),
            },
            sizes,
            manifest.seeds.first().copied().unwrap_or(0),
            manifest.seeds.last().copied().unwrap_or(0),
            o.sweep_dir
                .as_ref()
                .map(|d| format!(", read from {}", d.display()))
                .unwrap_or_default()
        ),
        numbers,
        verdict,
        cases,
    })
}
