//! Adaptive sweeps (`[sweep.adaptive]`): each (cell, N) runs its laws on the same seeds, taken
//! in order a batch at a time, and stops at the first look where the answer is known: every
//! law's confidence sequence is at most `half_width` from its rate on each side (or lies above
//! or below `decide`), or the paired test has decided between the first law and each other, or
//! `max_seeds` seeds have run. The numbers are [`crate::stats::sequential`]'s, valid at every
//! look, so stopping on them keeps their level.
//!
//! What a folder holds decides everything: the looks are at batch, 2·batch, … seeds, and a
//! (cell, N) is judged at a look only once all its laws have all those seeds, so a whole, an
//! interrupted-and-resumed and a re-aggregated sweep stop every cell at the same look with the
//! same records. An adaptive cell is a prefix of the fixed sweep of the same seeds.

use std::borrow::Cow;
use std::collections::BTreeMap;

use serde::Serialize;

pub use super::def::Adaptive;
use super::def::{cell_count, Group, Manifest, Task};
use super::store::RunRecord;
use crate::config::Law;
use crate::stats::sequential::{discordant, excludes, interval, paired_e_value};

/// The rules of the looks, on the checked settings.
impl Adaptive {
    /// The looks: batch, 2·batch, … seeds, and `max_seeds` last.
    fn next_look(&self, n: u64) -> u64 {
        (n + self.batch).min(self.max_seeds)
    }

    /// The paired test's bound on the e-value: 1/α, shared by the pairings of the first law
    /// with each other (Bonferroni).
    fn e_bound(&self, laws: usize) -> f64 {
        laws.saturating_sub(1).max(1) as f64 / (1.0 - self.confidence)
    }

    /// By which rule a law's rate is known after `s` of `n`, if it is: its interval within
    /// `half_width` of it ([`Stop::HalfWidth`], asked first), or wholly above or below
    /// `decide` ([`Stop::Decide`]).
    fn settled(&self, s: u64, n: u64) -> Option<Stop> {
        let p = s as f64 / n as f64;
        let narrow = self.half_width.is_some_and(|h| {
            let (lo, hi) = interval(s, n, self.confidence);
            p - lo <= h && hi - p <= h
        });
        if narrow {
            return Some(Stop::HalfWidth);
        }
        self.decide
            .is_some_and(|p0| excludes(s, n, p0, self.confidence))
            .then_some(Stop::Decide)
    }
}

/// Why a (cell, N) stopped: each rule its own value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Stop {
    /// Every law's interval is within `half_width` of its rate on each side.
    HalfWidth,
    /// Every law's interval lies wholly above or below `decide`.
    Decide,
    /// Every law's rate is known, some by `half_width` and the others by `decide`.
    HalfWidthOrDecide,
    /// The paired test decided between the first law and every other.
    Paired,
    /// `max_seeds` ran.
    MaxSeeds,
}

impl Stop {
    /// The name `outcomes.csv` gives it.
    pub fn as_str(self) -> &'static str {
        match self {
            Stop::HalfWidth => "half_width",
            Stop::Decide => "decide",
            Stop::HalfWidthOrDecide => "half_width+decide",
            Stop::Paired => "paired",
            Stop::MaxSeeds => "max_seeds",
        }
    }
}

/// A (cell, N): its laws run on the same seeds.
pub type Unit = (usize, usize);

/// Where a (cell, N) stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitState {
    /// Seeds judged (the last look that all its laws have run).
    pub seeds: u64,
    /// Why it stopped, if it has.
    pub stop: Option<Stop>,
    /// Seeds it needs now: `seeds` once stopped, the next look otherwise.
    pub wanted: u64,
}

/// The paired test of a group's law against another on the seeds judged, as the group's row
/// tells it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pairing {
    /// The other law.
    pub versus: Law,
    /// Seeds this law alone reached.
    pub won: u64,
    /// Seeds the other law alone reached.
    pub lost: u64,
    /// The e-value of a difference between the two.
    pub e_value: f64,
    /// Whether this law reaches more often (`Some(true)`) or less, once the test has decided.
    pub better: Option<bool>,
}

/// The paired test of the first law against law `j`: (the first's lone wins, law j's, the
/// e-value, whether it has decided).
struct Paired {
    wins: u64,
    losses: u64,
    e_value: f64,
    decided: bool,
}

/// Each (cell, N)'s reached flags: per law (in the sweep's order), per seed index, if run.
fn flags(manifest: &Manifest, records: &[RunRecord]) -> BTreeMap<Unit, Vec<Vec<Option<bool>>>> {
    let first = manifest.seeds.first().copied().unwrap_or(0);
    let mut units: BTreeMap<Unit, Vec<Vec<Option<bool>>>> = BTreeMap::new();
    for cell in 0..cell_count(&manifest.vary) {
        for &n in &manifest.sizes {
            units.insert(
                (cell, n),
                vec![vec![None; manifest.seeds.len()]; manifest.controllers.len()],
            );
        }
    }
    for r in records {
        let law = manifest
            .controllers
            .iter()
            .position(|l| *l == r.task.controller);
        let at = usize::try_from(r.task.seed.wrapping_sub(first)).ok();
        if let (Some(unit), Some(law), Some(at)) =
            (units.get_mut(&(r.task.cell, r.task.n_sheep)), law, at)
        {
            if let Some(slot) = unit[law].get_mut(at) {
                *slot = Some(r.reached());
            }
        }
    }
    units
}

/// Successes among the first `n` seeds.
fn successes(law: &[Option<bool>], n: u64) -> u64 {
    law[..n as usize]
        .iter()
        .filter(|f| **f == Some(true))
        .count() as u64
}

fn pairing(a: &Adaptive, laws: usize, runs: &[Vec<Option<bool>>], j: usize, n: u64) -> Paired {
    // Every seed before a look has run for every law, so the flags are all known here.
    let (wins, losses) = discordant(
        runs[0][..n as usize]
            .iter()
            .zip(&runs[j][..n as usize])
            .map(|(x, y)| (*x == Some(true), *y == Some(true))),
    );
    let e_value = paired_e_value(wins, losses);
    Paired {
        wins,
        losses,
        e_value,
        decided: e_value >= a.e_bound(laws),
    }
}

/// The first look's rule that holds after `n` seeds of every law.
fn rule(a: &Adaptive, laws: &[Law], runs: &[Vec<Option<bool>>], n: u64) -> Option<Stop> {
    let rules: Option<Vec<Stop>> = runs.iter().map(|r| a.settled(successes(r, n), n)).collect();
    if let Some(rules) = rules {
        return Some(if rules.iter().all(|r| *r == rules[0]) {
            rules[0]
        } else {
            Stop::HalfWidthOrDecide
        });
    }
    if laws.len() > 1 && (1..laws.len()).all(|j| pairing(a, laws.len(), runs, j, n).decided) {
        return Some(Stop::Paired);
    }
    (n >= a.max_seeds).then_some(Stop::MaxSeeds)
}

fn state(a: &Adaptive, laws: &[Law], runs: &[Vec<Option<bool>>]) -> UnitState {
    let mut n = 0;
    loop {
        let look = a.next_look(n);
        if !runs
            .iter()
            .all(|r| r[..look as usize].iter().all(Option::is_some))
        {
            return UnitState {
                seeds: n,
                stop: None,
                wanted: look,
            };
        }
        n = look;
        if let Some(stop) = rule(a, laws, runs, n) {
            return UnitState {
                seeds: n,
                stop: Some(stop),
                wanted: n,
            };
        }
    }
}

/// Every (cell, N)'s state, from what `records` hold.
pub fn plan(manifest: &Manifest, a: &Adaptive, records: &[RunRecord]) -> BTreeMap<Unit, UnitState> {
    flags(manifest, records)
        .into_iter()
        .map(|(u, runs)| (u, state(a, &manifest.controllers, &runs)))
        .collect()
}

/// The runs a sweep wants now, in its task order: every (cell, N)'s seeds up to its last look
/// once it has stopped, up to its next look while it goes on (recorded or not).
pub fn wanted(manifest: &Manifest, a: &Adaptive, records: &[RunRecord]) -> Vec<Task> {
    wanted_by(manifest, &plan(manifest, a, records))
}

fn wanted_by(manifest: &Manifest, plan: &BTreeMap<Unit, UnitState>) -> Vec<Task> {
    manifest
        .tasks()
        .into_iter()
        .filter(|t| {
            let at = t.seed - manifest.seeds[0];
            plan.get(&(t.cell, t.n_sheep))
                .is_some_and(|s| at < s.wanted)
        })
        .collect()
}

/// A folder's records as its sweep judges them, worked out once for every table and figure
/// made of them. A fixed sweep judges every record.
pub struct Judged<'a> {
    /// Records the folder holds.
    pub recorded: usize,
    /// The records the outcomes are made of: each (cell, N)'s seeds up to its last look.
    pub records: Cow<'a, [RunRecord]>,
    /// Every (cell, N)'s state; `None` in a fixed sweep.
    pub plan: Option<BTreeMap<Unit, UnitState>>,
    /// Every group's verdict; empty in a fixed sweep.
    pub verdicts: BTreeMap<Group, GroupVerdict>,
}

impl Judged<'_> {
    /// The runs the sweep wants now (see [`wanted`]); `None` in a fixed sweep.
    pub fn wanted(&self, manifest: &Manifest) -> Option<Vec<Task>> {
        self.plan.as_ref().map(|p| wanted_by(manifest, p))
    }
}

/// Judges `records` (a folder's, each a task of the sweep).
pub fn judge<'a>(manifest: &Manifest, records: &'a [RunRecord]) -> Judged<'a> {
    let Some(a) = &manifest.adaptive else {
        return Judged {
            recorded: records.len(),
            records: Cow::Borrowed(records),
            plan: None,
            verdicts: BTreeMap::new(),
        };
    };
    let laws = &manifest.controllers;
    let mut plan = BTreeMap::new();
    let mut verdicts = BTreeMap::new();
    for (unit, runs) in flags(manifest, records) {
        let st = state(a, laws, &runs);
        verdicts.extend(unit_verdicts(a, laws, unit, &runs, &st));
        plan.insert(unit, st);
    }
    let first = manifest.seeds[0];
    let judged = records
        .iter()
        .filter(|r| {
            let at = r.task.seed.wrapping_sub(first);
            plan.get(&(r.task.cell, r.task.n_sheep))
                .is_some_and(|s: &UnitState| at < s.seeds)
        })
        .cloned()
        .collect();
    Judged {
        recorded: records.len(),
        records: Cow::Owned(judged),
        plan: Some(plan),
        verdicts,
    }
}

/// What an adaptive group's row says besides its rate: why its (cell, N) stopped (if it
/// has), its confidence sequence, and its pairing with the first law.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupVerdict {
    /// Why the (cell, N) stopped; `None` while it goes on.
    pub stop: Option<Stop>,
    /// The confidence sequence of the rate after the seeds judged.
    pub interval: (f64, f64),
    /// The paired test with the first law (for the first law itself: with the second, when
    /// there are exactly two).
    pub pairing: Option<Pairing>,
}

/// The verdicts of a (cell, N)'s groups after the seeds judged.
fn unit_verdicts(
    a: &Adaptive,
    laws: &[Law],
    (cell, n_sheep): Unit,
    runs: &[Vec<Option<bool>>],
    st: &UnitState,
) -> Vec<(Group, GroupVerdict)> {
    laws.iter()
        .enumerate()
        .map(|(j, law)| {
            // Law j ≥ 1 against the first; the first against the second when there are two.
            let pair_with = match (j, laws.len()) {
                (0, 2) => Some(1),
                (0, _) => None,
                (j, _) => Some(j),
            };
            let pairing = pair_with.map(|k| {
                let p = pairing(a, laws.len(), runs, k, st.seeds);
                let (won, lost) = if j == 0 {
                    (p.wins, p.losses)
                } else {
                    (p.losses, p.wins)
                };
                Pairing {
                    versus: laws[if j == 0 { k } else { 0 }].clone(),
                    won,
                    lost,
                    e_value: p.e_value,
                    better: p.decided.then_some(won > lost),
                }
            });
            let verdict = GroupVerdict {
                stop: st.stop,
                interval: interval(successes(&runs[j], st.seeds), st.seeds, a.confidence),
                pairing,
            };
            ((cell, n_sheep, law.clone()), verdict)
        })
        .collect()
}
