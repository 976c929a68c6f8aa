//! Theorem 2 (under eq. (uy), V = ½|x_T|² + |e_y| decreases): V̇ sampled at states off the
//! sliding surface with the raw law, and V along the held runs of Theorem 1.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use super::{base, Claim, ClaimRun, ClaimsOptions, Verdict};
use crate::control::norm;
use crate::error::Error;
use crate::study::v_rises::{slid, v_rose, VRises};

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

pub(super) fn theorem2(o: &ClaimsOptions, held: &[ClaimRun]) -> Result<Claim, Error> {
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
