//! The farthest-agent baseline (Tsunoda et al., 2018), specialised to the task's targets, in the
//! frame of the chased target's goal:
//!
//! u = C1·(x_T − y)/|x_T − y| − C2·(x_T − y)/|x_T − y|³ + C3·y/|y|.
//!
//! The first term approaches the target, the second keeps the shepherd from overrunning it, the
//! third keeps it on the far side of the goal. The paper gives no gains; the defaults
//! (C1, C2, C3) = (2, 0.5, 1) are this crate's choice. At y = 0 the third term has no direction
//! and is taken as zero; at x_T = y the law is singular and returns NaN.
//!
//! Which target a shepherd chases is the rule's "farthest agent", among the task's targets (the
//! sheep that must reach their goals; the other sheep are not the task):
//! - `farthest`: every shepherd chases the target farthest from its goal (ties: the first).
//!   With one target, the target: the paper's baseline.
//! - `farthest_assigned`: the shepherds do not chase the same target while there are targets
//!   enough. The targets are ranked farthest from their goals first (ties by index), and the
//!   r-th of that ranking (r = 0, 1, …; after K, round again) gets the nearest shepherd not yet
//!   assigned (ties by index). With M ≤ K the M farthest targets get one shepherd each.
//!
//! `farthest_sectors` gives each shepherd a sector of its own instead (the division of labour
//! by sectors that the farthest-agent rule's team forms lack; ours): shepherd j works on
//! target j mod K, as the s-th of that target's m shepherds, and the third term pushes it
//! along its sector's direction behind the target instead of away from the goal,
//!
//! u_j = C1·(x_T − y)/|x_T − y| − C2·(x_T − y)/|x_T − y|³ + C3·R(φ_s)·x_T/|x_T|,
//!
//! with φ_s spread over the angle Δ (`controller.spread`) exactly as the arc formation's
//! ([`super::ArcFormation`]). Where the first two terms balance the third (C1 > C3), the
//! shepherd rests at |x_T − y| = √(C2/(C1 − C3)) from a resting target in its sector's
//! direction, so the copies no longer merge: each pushes from its own side. The law is
//! given by that standoff d (`controller.standoff`, C2 = d²·(C1 − C3)) with C1 and C3. With one shepherd (φ = 0) it differs from the
//! baseline only in the third term's direction (x_T/|x_T| for y/|y|, the same on the far side
//! of the goal).

use std::sync::Arc;

use super::{
    norm, ControlInput, Controller, Domain, FnLaw, LawContext, Param, ParamValues, TeamInput,
};
use crate::model::Vec2;

/// The farthest-agent baseline law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Farthest {
    /// Approach gain C1.
    pub c1: f64,
    /// Overrun-avoidance gain C2.
    pub c2: f64,
    /// Far-side gain C3.
    pub c3: f64,
}

impl Default for Farthest {
    fn default() -> Self {
        Farthest {
            c1: 2.0,
            c2: 0.5,
            c3: 1.0,
        }
    }
}

/// Target k's distance from its goal.
fn from_goal(s: &TeamInput<'_>, k: usize) -> f64 {
    let (x, g) = (s.target_position(k), s.targets[k].goal);
    norm([x[0] - g[0], x[1] - g[1]])
}

/// The target farthest from its goal (ties: the first).
fn farthest(s: &TeamInput<'_>) -> usize {
    (1..s.n_targets()).fold(0, |best, k| {
        if from_goal(s, k) > from_goal(s, best) {
            k
        } else {
            best
        }
    })
}

/// Puts into `order` the targets of `s` ranked farthest from their goals first (ties: by
/// index).
fn rank_into(s: &TeamInput<'_>, order: &mut Vec<usize>) {
    order.clear();
    order.extend(0..s.n_targets());
    order.sort_by(|&a, &b| from_goal(s, b).total_cmp(&from_goal(s, a)).then(a.cmp(&b)));
}

impl Farthest {
    /// The first two terms' factor a = C1/|r| − C2/|r|³ and r = x_T − y (the law's formula
    /// is a·r plus its third term); `None` at x_T = y, where the law is singular.
    fn approach(&self, s: &ControlInput<'_>) -> Option<(f64, Vec2)> {
        let r = [s.x_t[0] - s.y[0], s.x_t[1] - s.y[1]];
        let d = norm(r);
        (d != 0.0).then(|| (self.c1 / d - self.c2 / (d * d * d), r))
    }

    /// u for one shepherd on one target (the law's formula).
    fn chase(&self, s: &ControlInput<'_>) -> Vec2 {
        let Some((a, r)) = self.approach(s) else {
            return [f64::NAN, f64::NAN];
        };
        let ny = norm(s.y);
        let away = if ny > 0.0 { self.c3 / ny } else { 0.0 };
        [a * r[0] + away * s.y[0], a * r[1] + away * s.y[1]]
    }
}

impl Controller for Farthest {
    fn name(&self) -> &str {
        "farthest"
    }

    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        self.chase(s)
    }

    /// Every shepherd on the target farthest from its goal.
    fn control_team(&self, s: &TeamInput<'_>, out: &mut [Vec2]) {
        let k = farthest(s);
        for (j, u) in out.iter_mut().enumerate() {
            *u = self.chase(&s.input_on(j, k));
        }
    }

    fn switching(&self, ctx: &LawContext) -> Option<String> {
        (ctx.n_targets > 1).then(|| "which target the shepherds chase".to_string())
    }
}

/// The farthest-agent baseline with the targets shared out (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FarthestAssigned(pub Farthest);

impl FarthestAssigned {
    /// Which target each shepherd chases at this instant (module doc).
    pub fn assignment(s: &TeamInput<'_>) -> Vec<usize> {
        let (mut order, mut chase) = (Vec::new(), Vec::new());
        Self::assign_into(s, &mut order, &mut chase);
        chase
    }

    /// [`FarthestAssigned::assignment`] into `chase`, with `order` as scratch (the RHS calls
    /// it with buffers it keeps, so that it allocates nothing).
    fn assign_into(s: &TeamInput<'_>, order: &mut Vec<usize>, chase: &mut Vec<usize>) {
        let m = s.n_shepherds();
        rank_into(s, order);
        chase.clear();
        chase.resize(m, usize::MAX);
        for r in 0..m {
            let k = order[r % order.len()];
            let x = s.target_position(k);
            let d = |j: usize| {
                let y = s.shepherd(j);
                norm([x[0] - y[0], x[1] - y[1]])
            };
            let nearest = (0..m)
                .filter(|&j| chase[j] == usize::MAX)
                .min_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)))
                .expect("a shepherd is left for each rank");
            chase[nearest] = k;
        }
    }
}

thread_local! {
    /// The ranking and the assignment of [`FarthestAssigned::control_team`], kept between
    /// calls on this thread.
    static SCRATCH: std::cell::RefCell<(Vec<usize>, Vec<usize>)> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

impl Controller for FarthestAssigned {
    fn name(&self) -> &str {
        "farthest_assigned"
    }

    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        self.0.chase(s)
    }

    fn control_team(&self, s: &TeamInput<'_>, out: &mut [Vec2]) {
        SCRATCH.with(|cell| {
            let (order, chase) = &mut *cell.borrow_mut();
            Self::assign_into(s, order, chase);
            for (j, &k) in chase.iter().enumerate() {
                out[j] = self.0.chase(&s.input_on(j, k));
            }
        });
    }

    fn switching(&self, ctx: &LawContext) -> Option<String> {
        (ctx.n_targets > 1).then(|| "which target each shepherd chases".to_string())
    }
}

/// The farthest-agent rule with its shepherds in sectors (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FarthestSectors {
    /// The rule's gains; C3 pushes along the shepherd's sector instead of away from the goal,
    /// and C2 = d²·(C1 − C3) puts the resting point at the standoff d.
    pub gains: Farthest,
    /// The angle Δ (radians, 0 … π) over which a target's sectors are spread.
    pub spread: f64,
}

impl FarthestSectors {
    /// The law whose shepherds rest `standoff` behind their target (C1 > C3).
    pub fn new(c1: f64, c3: f64, standoff: f64, spread: f64) -> Self {
        FarthestSectors {
            gains: Farthest {
                c1,
                c2: standoff * standoff * (c1 - c3),
                c3,
            },
            spread,
        }
    }

    /// The standoff d at which a shepherd rests behind a resting target, √(C2/(C1 − C3)).
    pub fn standoff(&self) -> f64 {
        (self.gains.c2 / (self.gains.c1 - self.gains.c3)).sqrt()
    }

    /// u for a shepherd whose sector is at angle `phi` behind its target (input `s`).
    fn chase_in(&self, s: &ControlInput<'_>, phi: f64) -> Vec2 {
        let Some((a, r)) = self.gains.approach(s) else {
            return [f64::NAN, f64::NAN];
        };
        let d = super::arc::behind(s.x_t, phi);
        let c3 = self.gains.c3;
        [a * r[0] + c3 * d[0], a * r[1] + c3 * d[1]]
    }
}

impl Default for FarthestSectors {
    fn default() -> Self {
        // experiments/sectors-gains.toml's pick (docs/guide/studies.md, "Teams that work").
        FarthestSectors::new(8.0, 4.0, 2.5, 2.5)
    }
}

impl Controller for FarthestSectors {
    fn name(&self) -> &str {
        SECTORS
    }

    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        self.chase_in(s, 0.0)
    }

    fn control_team(&self, s: &TeamInput<'_>, out: &mut [Vec2]) {
        let (m, k) = (s.n_shepherds(), s.n_targets());
        for (j, u) in out.iter_mut().enumerate() {
            let (_, phi) = super::arc::place(j, m, k, self.spread);
            *u = self.chase_in(&s.input(j), phi);
        }
    }

    fn role(&self, j: usize, m: usize, k: usize) -> Option<String> {
        let (target, phi) = super::arc::place(j, m, k, self.spread);
        Some(super::arc::role_at("sector", phi, target, k))
    }
}

/// The sector law's name, in files, summaries and messages.
const SECTORS: &str = "farthest_sectors";

/// The baseline's parameters: `c1 > 0`, `c2 > 0`, `c3 ≥ 0`, defaulting to this crate's gains.
fn gains() -> Vec<Param> {
    let g = Farthest::default();
    vec![
        Param::new(
            "c1",
            g.c1,
            "baseline: approach the target (ours: the paper gives none)",
            Domain::Positive,
        ),
        Param::new(
            "c2",
            g.c2,
            "baseline: do not overrun the target",
            Domain::Positive,
        ),
        Param::new(
            "c3",
            g.c3,
            "baseline: stay on the far side of the goal",
            Domain::NonNegative,
        ),
    ]
}

fn with_gains(v: &ParamValues) -> Farthest {
    Farthest {
        c1: v.get("c1"),
        c2: v.get("c2"),
        c3: v.get("c3"),
    }
}

/// `law = "farthest"`: every shepherd on the target farthest from its goal.
pub(super) fn law() -> FnLaw {
    FnLaw::new(
        "farthest",
        "the farthest-agent baseline (Tsunoda et al. 2018), integrated raw; a team: every shepherd on the target farthest from its goal",
        gains(),
        |v, _| Ok(Arc::new(with_gains(v))),
    )
    .without_k1()
}

/// `law = "farthest_assigned"`: a team's shepherds share the targets out.
pub(super) fn assigned_law() -> FnLaw {
    FnLaw::new(
        "farthest_assigned",
        "the farthest-agent baseline with the targets shared out: the farthest targets first, each the nearest free shepherd",
        gains(),
        |v, _| Ok(Arc::new(FarthestAssigned(with_gains(v)))),
    )
    .without_k1()
}

/// `law = "farthest_sectors"` (module doc): C1, C3, the standoff and the spread.
pub(super) fn sectors_law() -> FnLaw {
    let d = FarthestSectors::default();
    let params = vec![
        Param::new(
            "c1",
            d.gains.c1,
            "sectors: approach the target (greater than c3)",
            Domain::Positive,
        ),
        Param::new(
            "c3",
            d.gains.c3,
            "sectors: push along the shepherd's own sector behind the target",
            Domain::NonNegative,
        ),
        Param::new(
            "standoff",
            d.standoff(),
            "sectors: how far behind its target a shepherd rests (sets c2 = standoff²·(c1 − c3))",
            Domain::Positive,
        ),
        Param::new(
            "spread",
            d.spread,
            "sectors: the angle in radians over which a target's sectors are spread (0 … π)",
            Domain::NonNegative,
        ),
    ];
    FnLaw::new(
        SECTORS,
        "the farthest-agent baseline with a sector each: shepherd j pushes along its own direction behind its target (spread as the arc's) instead of away from the goal",
        params,
        |v, _| {
            let (c1, c3) = (v.get("c1"), v.get("c3"));
            if c1 <= c3 {
                return Err(crate::error::ConfigError::at(
                    "controller.c1",
                    format!(
                        "controller.c1 = {} is not greater than controller.c3 = {}: a \
                         {SECTORS} shepherd rests behind its target only where its approach \
                         outweighs its push (c1 > c3)",
                        crate::error::Num(c1),
                        crate::error::Num(c3)
                    ),
                ));
            }
            Ok(Arc::new(FarthestSectors::new(
                c1,
                c3,
                v.get("standoff"),
                super::arc::spread_of(v)?,
            )))
        },
    )
    .without_k1()
}
