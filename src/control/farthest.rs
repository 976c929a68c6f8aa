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
    /// u for one shepherd on one target (the law's formula).
    fn chase(&self, s: &ControlInput<'_>) -> Vec2 {
        let r = [s.x_t[0] - s.y[0], s.x_t[1] - s.y[1]];
        let d = norm(r);
        if d == 0.0 {
            return [f64::NAN, f64::NAN];
        }
        let ny = norm(s.y);
        let away = if ny > 0.0 { self.c3 / ny } else { 0.0 };
        let a = self.c1 / d - self.c2 / (d * d * d);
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
