//! The claims report: each of the paper's claims, what was run to test it, the numbers, and a
//! verdict computed from those numbers.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::Serialize;

use super::ensemble::Ensemble;
use super::sweep::{
    adaptive, mean_curves, missing, outcomes, reached, read_runs, run_sweep, Manifest, RunRecord,
    SweepDef,
};
use super::v_rises::{slid, v_rose, VRises};
use crate::config::{AdaptiveSpec, ConfigError, Experiment, MAX_SHEEP};
use crate::control::norm;
use crate::error::{Error, Num};
use crate::model::conditions::{gamma1_bound, Conditions};
use crate::observe::{Trace, TracePoint};
use crate::record::write_atomic;
use crate::run::{Limits, StopReason};
use crate::stats::sequential::{discordant, paired_e_value};
use crate::stats::{quantile, Censored};
use crate::study::folder::files;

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

/// The measured margins of the threshold study in `d`, one line per swarm size: where, in γ1,
/// its outcome first holds, against the theorem's bound for the study's team (γ1 = M_b·ℓ_y
/// for one shepherd).
fn measured_margins(d: &Path, exp: &Experiment) -> Result<Vec<String>, Error> {
    let mut out = Vec::new();
    let (def, records) = super::threshold::read_study(d)?;
    let m = def.n_shepherds();
    let bound = super::threshold::reference(&def).map_or(gamma1_bound(&exp.model, 1), |r| r.0);
    let bound_text = if m == 1 {
        format!("Theorem 1's bound is γ1 = M_b·ℓ_y = {bound}")
    } else {
        format!("Theorem 1's bound for M = {m} shepherds is γ1 = M_b·ℓ_y/M = {bound}")
    };
    for size in super::threshold::by_size(&def, &records) {
        let (n, total, found) = (size.n_sheep, size.placements, &size.found);
        let above = size.verdicts[2];
        let none = format!(
            "up to γ1 = {} ({:.0}× the bound)",
            def.range.1,
            def.range.1 / bound
        );
        let measured = if found.is_empty() {
            format!("holds in none of {total} placements {none}")
        } else {
            let (lo, hi) = (
                found.iter().copied().fold(f64::INFINITY, f64::min),
                found.iter().copied().fold(0.0, f64::max),
            );
            let rest = if above > 0 {
                format!("; in {above} it never holds {none}")
            } else {
                String::new()
            };
            // The median over every placement, those beyond the range at its ends.
            let median = match size.quantile(0.5) {
                Some(Censored::Value(m)) => {
                    format!("median {m:.3}, {:.1}× the bound", m / bound)
                }
                Some(Censored::Above) => format!("median above {}", def.range.1),
                Some(Censored::Below) | None => format!("median below {}", def.range.0),
            };
            format!(
                "first holds in {} of {total} placements at γ1 = {lo:.3}–{hi:.3} ({median}){rest}",
                found.len(),
            )
        };
        out.push(format!(
            "Measured margin ({}, N = {n}, tolerance {}): `{}` {measured}; {bound_text}.",
            d.display(),
            def.tol,
            def.until,
        ));
    }
    Ok(out)
}

fn theorem1(o: &ClaimsOptions, ensemble: &Ensemble) -> Result<(Claim, Vec<ClaimRun>), Error> {
    let exp = base()?;
    let c = Conditions::of(&exp.model, 10);
    let held = runs(&exp, &o.theorem_sizes, o.seeds, ensemble)?;
    let min_held = held
        .iter()
        .map(|r| r.min_pair)
        .fold(f64::INFINITY, f64::min);
    let collided: Vec<&ClaimRun> = held
        .iter()
        .filter(|r| r.stop == StopReason::Collision)
        .collect();
    // Violate the condition: γ1 = 6 and 20 give f_y^max = 12 and 40 > M_b = 10.
    let mut violated = Vec::new();
    for g in [6.0, 20.0] {
        let e = exp.with(|s| s.model.gamma1 = Some(g))?;
        let cv = Conditions::of(&e.model, 10);
        let rs = runs(&e, &o.theorem_sizes, o.seeds, ensemble)?;
        violated.push((g, cv.f_y_max, rs));
    }
    let mut numbers = vec![
        format!(
            "Section V constants: f_y^max = {:.4} < M_b = {} ({}).",
            c.f_y_max,
            c.big_m_b,
            if c.theorem1 { "condition holds" } else { "condition fails" }
        ),
        format!(
            "{} runs (N ∈ {:?}, seeds 1–{}, lyapunov, to |x_T| < 0.1 or t = 200): smallest pairwise \
             distance over all runs {:.4e}; collisions {}.",
            held.len(),
            o.theorem_sizes,
            o.seeds,
            min_held,
            collided.len()
        ),
    ];
    let mut cases = Vec::new();
    for (g, fy, rs) in &violated {
        let m = rs.iter().map(|r| r.min_pair).fold(f64::INFINITY, f64::min);
        let worst = rs
            .iter()
            .min_by(|a, b| a.min_pair.total_cmp(&b.min_pair))
            .expect("runs");
        let coll = rs
            .iter()
            .filter(|r| r.stop == StopReason::Collision)
            .count();
        numbers.push(format!(
            "Condition violated, γ1 = {g} (f_y^max = {fy:.4} > M_b): smallest distance {m:.4e} \
             (N = {}, seed {}), collisions {coll} of {} runs, compared with {min_held:.4e} when it holds.",
            worst.n,
            worst.seed,
            rs.len()
        ));
        cases.push(format!(
            "closest approach with γ1 = {g}: N = {}, seed {} (`shepherd run --set model.gamma1={g} --sheep {} --seed {}`)",
            worst.n, worst.seed, worst.n, worst.seed
        ));
    }
    for d in &o.threshold_dirs {
        numbers.extend(measured_margins(d, &exp)?);
    }
    let verdict = if !collided.is_empty() || min_held <= 0.0 {
        for r in &collided {
            cases.push(format!(
                "collision: N = {}, seed {} at t = {}",
                r.n, r.seed, r.t_end
            ));
        }
        Verdict::DoesNotHold
    } else {
        Verdict::Holds
    };
    Ok((
        Claim {
            id: "theorem1".into(),
            claim: "Theorem 1: if f_y^max < M_b, no two sheep collide (x_i(t) ≠ x_j(t) for all t).".into(),
            ran: format!(
                "{} seeded random swarms under the Section V constants, then the same swarms with γ1 raised until the condition fails.",
                held.len()
            ),
            numbers,
            verdict,
            cases,
        },
        held,
    ))
}

/// V̇ at random states off the sliding surface, with the raw law.
struct VdotSamples {
    taken: usize,
    negative: usize,
    /// The largest V̇ ≥ 0 and where.
    worst: f64,
    worst_at: String,
}

/// Swarm size of the V̇ samples.
const VDOT_N: usize = 10;

fn vdot_off_surface(samples: usize) -> Result<VdotSamples, Error> {
    let e = base()?.with(|s| {
        s.scenario.n_sheep = VDOT_N as u64;
        s.scenario.seed = 1;
    })?;
    let p = e.problem()?;
    let l = p.layout();
    let mut state = p.initial.clone();
    let k1 = p.params().k1;
    let mut rng = Pcg64::seed_from_u64(2024);
    let mut r = VdotSamples {
        taken: 0,
        negative: 0,
        worst: f64::NEG_INFINITY,
        worst_at: String::new(),
    };
    while r.taken < samples {
        for v in state.iter_mut().take(2 * VDOT_N) {
            *v = rng.random_range(0.0..17.0);
        }
        let y = [rng.random_range(-5.0..25.0), rng.random_range(-5.0..25.0)];
        l.set_shepherd(&mut state, y);
        let ey = p.tracking_error_of(&state, 0);
        let ne = norm(ey);
        if ne < 1e-3 {
            continue;
        }
        let xt = l.sheep(&state, p.target());
        if norm([xt[0] - y[0], xt[1] - y[1]]) < 1e-6 {
            continue;
        }
        r.taken += 1;
        let c = p.control_input(&state);
        let u = p.controller.control(&c);
        let de = [k1 * c.xdot_t[0] - u[0], k1 * c.xdot_t[1] - u[1]];
        let vdot = xt[0] * c.xdot_t[0] + xt[1] * c.xdot_t[1] + (ey[0] * de[0] + ey[1] * de[1]) / ne;
        if vdot < 0.0 {
            r.negative += 1;
        } else if vdot > r.worst {
            r.worst = vdot;
            r.worst_at = format!(
                "x_T = ({:.3}, {:.3}), y = ({:.3}, {:.3})",
                xt[0], xt[1], y[0], y[1]
            );
        }
    }
    Ok(r)
}

/// V along real runs: the rises, split by mode, and the largest rise as a case.
fn v_along_runs(held: &[ClaimRun]) -> (VRises, String) {
    let mut rises = VRises::default();
    let mut largest_rise: f64 = 0.0;
    let mut rise_case = String::new();
    for r in held {
        let v = VRises::of(&r.samples);
        rises.sliding += v.sliding;
        rises.sliding_intervals += v.sliding_intervals;
        rises.raw += v.raw;
        rises.raw_intervals += v.raw_intervals;
        for w in r.samples.windows(2).filter(|w| w[1].t > w[0].t) {
            let (rose, sliding) = (v_rose(&w[0], &w[1]), slid(&w[0], &w[1]));
            if rose && w[1].v - w[0].v > largest_rise {
                largest_rise = w[1].v - w[0].v;
                rise_case = format!(
                    "N = {}, seed {}: V rose by {:.3e} between t = {:.4} and {:.4} ({})",
                    r.n,
                    r.seed,
                    largest_rise,
                    w[0].t,
                    w[1].t,
                    if sliding { "sliding" } else { "not sliding" }
                );
            }
        }
    }
    (rises, rise_case)
}

fn theorem2(o: &ClaimsOptions, held: &[ClaimRun]) -> Result<Claim, Error> {
    let VdotSamples {
        taken,
        negative,
        worst,
        worst_at,
    } = vdot_off_surface(o.vdot_samples)?;
    let n = VDOT_N;
    let (rises, rise_case) = v_along_runs(held);
    let numbers = vec![
        format!(
            "{negative} of {taken} random states off the surface (N = {n}, |e_y| ≥ 1e-3) have V̇ < 0{}.",
            if negative < taken {
                format!("; the largest V̇ ≥ 0 is {worst:.4e} at {worst_at}")
            } else {
                String::new()
            }
        ),
        format!(
            "Along {} real runs: V rose in {} of {} sample intervals off the surface, and in {} of {} while sliding (e_y = 0).",
            held.len(),
            rises.raw,
            rises.raw_intervals,
            rises.sliding,
            rises.sliding_intervals
        ),
    ];
    let mut cases = Vec::new();
    if !rise_case.is_empty() {
        cases.push(format!("largest rise: {rise_case}"));
    }
    let verdict = if negative < taken || rises.raw > 0 {
        Verdict::DoesNotHold
    } else if rises.sliding > 0 {
        Verdict::HoldsWithCaveats
    } else {
        Verdict::Holds
    };
    Ok(Claim {
        id: "theorem2".into(),
        claim: "Theorem 2: under the controller (uy), V = ½|x_T|² + |e_y| has V̇ < 0 (the proof's bound), so every set {V ≤ c} is forward invariant.".into(),
        ran: format!(
            "V̇ at {taken} random off-surface states from the equations; V between consecutive samples of the Theorem 1 runs."
        ),
        numbers,
        verdict,
        cases,
    })
}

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

fn fig2(o: &ClaimsOptions, ensemble: &Ensemble) -> Result<Claim, Error> {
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
    for n in &sizes {
        let lyap = outs
            .iter()
            .find(|o| o.n_sheep == *n && o.controller.is("lyapunov"));
        let far = outs
            .iter()
            .find(|o| o.n_sheep == *n && o.controller.is("farthest"));
        let area = |c: &str| {
            curves
                .iter()
                .find(|((_, m, cc), _)| m == n && cc.is(c))
                .map(|(_, v)| v.iter().sum::<f64>() * manifest.grid)
        };
        if let Some(l) = lyap {
            if l.reached < l.runs {
                all_reach = false;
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
            beats &= better;
            let (won, lost, e) = paired_at(records, *n);
            let paired = if e >= 1.0 / (1.0 - confidence) {
                format!(
                    "the {} law reaches more often",
                    if won > lost { "proposed" } else { "baseline" }
                )
            } else {
                "undecided".to_string()
            };
            numbers.push(format!(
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
            ));
            if !better {
                cases.push(format!(
                    "N = {n}: the baseline's mean curve is lower than the proposed one"
                ));
            }
        }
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

/// Runs every claim's simulations on `ensemble`, writes the report to `out/claims.md`, and
/// returns the claims with verdicts and the report's path.
pub fn claims(o: &ClaimsOptions, ensemble: &Ensemble) -> Result<(Vec<Claim>, PathBuf), Error> {
    o.validate()?;
    let _lock = super::StudyKind::Claims.open(&o.out, "claims")?;
    let (t1, held) = theorem1(o, ensemble)?;
    let t2 = theorem2(o, &held)?;
    let f2 = fig2(o, ensemble)?;
    let claims = vec![t1, t2, f2];
    let path = o.out.join(files::CLAIMS);
    write_report(&path, &claims)?;
    super::folder::stamp_folder(&o.out)?;
    Ok((claims, path))
}

/// The report as Markdown.
pub fn to_markdown(claims: &[Claim]) -> String {
    let mut s = String::from("# Claims of the paper, checked by fresh simulations\n\n");
    for c in claims {
        let _ = writeln!(s, "## {} — **{}**\n", c.id, c.verdict.as_str());
        let _ = writeln!(s, "*Claim.* {}\n", c.claim);
        let _ = writeln!(s, "*Ran.* {}\n", c.ran);
        for n in &c.numbers {
            let _ = writeln!(s, "- {n}");
        }
        if !c.cases.is_empty() {
            let _ = writeln!(s, "\n*Cases.*\n");
            for k in &c.cases {
                let _ = writeln!(s, "- {k}");
            }
        }
        s.push('\n');
    }
    s
}

/// Writes the Markdown report atomically.
pub fn write_report(path: &Path, claims: &[Claim]) -> Result<(), Error> {
    Ok(write_atomic(path, to_markdown(claims).as_bytes())?)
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
