//! The farthest-agent baseline (Tsunoda et al., 2018), specialised to one target and the goal
//! at the origin:
//!
//! u = C1·(x_T − y)/|x_T − y| − C2·(x_T − y)/|x_T − y|³ + C3·y/|y|.
//!
//! The first term approaches the target, the second keeps the shepherd from overrunning it, the
//! third keeps it on the far side of the goal. The paper gives no gains; the defaults
//! (C1, C2, C3) = (2, 0.5, 1) are this crate's choice. At y = 0 the third term has no direction
//! and is taken as zero; at x_T = y the law is singular and returns NaN.

use std::sync::Arc;

use super::{norm, ControlInput, Controller, Domain, FnLaw, Param};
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

impl Controller for Farthest {
    fn name(&self) -> &str {
        "farthest"
    }

    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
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

/// `law = "farthest"`: parameters `c1 > 0`, `c2 > 0`, `c3 ≥ 0`, defaulting to this crate's
/// gains.
pub(super) fn law() -> FnLaw {
    let g = Farthest::default();
    let params = vec![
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
    ];
    FnLaw::new(
        "farthest",
        "the farthest-agent baseline (Tsunoda et al. 2018), integrated raw",
        params,
        |v, _| {
            Ok(Arc::new(Farthest {
                c1: v.get("c1"),
                c2: v.get("c2"),
                c3: v.get("c3"),
            }))
        },
    )
}
