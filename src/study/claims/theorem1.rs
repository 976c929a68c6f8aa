//! Theorem 1 (collision avoidance): the runs of the proposed law across sizes and seeds, their
//! smallest pair distance against the bound, and the measured margins of a threshold study.

use std::path::Path;

use super::{base, runs, Claim, ClaimRun, ClaimsOptions, Verdict};
use crate::config::Experiment;
use crate::error::Error;
use crate::model::conditions::{gamma1_bound, Conditions};
use crate::run::StopReason;
use crate::stats::Censored;
use crate::study::ensemble::Ensemble;

/// The measured margins of the threshold study in `d`, one line per swarm size: where, in γ1,
/// its outcome first holds, against the theorem's bound for the study's team (γ1 = M_b·ℓ_y
/// for one shepherd).
fn measured_margins(d: &Path, exp: &Experiment) -> Result<Vec<String>, Error> {
    let mut out = Vec::new();
    let (def, records) = crate::study::threshold::read_study(d)?;
    let m = def.n_shepherds();
    let bound =
        crate::study::threshold::reference(&def).map_or(gamma1_bound(&exp.model, 1), |r| r.0);
    let bound_text = if m == 1 {
        format!("Theorem 1's bound is γ1 = M_b·ℓ_y = {bound}")
    } else {
        format!("Theorem 1's bound for M = {m} shepherds is γ1 = M_b·ℓ_y/M = {bound}")
    };
    for size in crate::study::threshold::by_size(&def, &records) {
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

pub(super) fn theorem1(
    o: &ClaimsOptions,
    ensemble: &Ensemble,
) -> Result<(Claim, Vec<ClaimRun>), Error> {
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
