//! The arc formation: a team's shepherds hold an arc behind their target, facing its goal, so
//! that they push side by side instead of merging onto one shepherd's path. After Pierson &
//! Schwager (IEEE T-RO 2018), whose herders spread on an arc behind a cohesive herd; here the
//! arc is centred on the target (the sheep the task is about), in the frame of its goal g:
//!
//! p_j = x_T + d·R(φ_j)·x_T/|x_T|,  u_j = k·(p_j − y_j),
//!
//! with d the standoff (`controller.standoff`), R(φ) the rotation by φ, and the m shepherds on
//! one target spread evenly over the arc's angle Δ (`controller.spread`): φ_s = Δ·(s/(m − 1) − ½)
//! for the s-th of them (s = 0 … m − 1, in shepherd order), φ = 0 for a lone shepherd. Each
//! shepherd tracks its point with the gain k (`controller.gain`). With several targets,
//! shepherd j works on target j mod K ([`super::assigned`]), each target's shepherds on their
//! own arc. With one shepherd the law drives from straight behind the target.
//!
//! A function of the state alone and continuous away from x_T = 0 (where "behind" has no
//! direction and p_j = x_T); its velocity has no bound of its own (k times the distance to the
//! arc). What it assumes: a cohesive swarm (the linear attraction drags the swarm after its
//! target), and shepherds that start behind the swarm (a shepherd whose straight path to its
//! point crosses the swarm pushes sheep on its way).
//!
//! [`LyapunovArc`] (`lyapunov_arc`) puts the proposed law in such a team: on one target,
//! shepherd 0 runs eq. `uy` (its surface y_0 = K1·x_T, slid on exactly as the paper's shepherd
//! is) and shepherds 1 … M − 1 hold the arc behind the target (the s-th of them at φ_s for
//! m = M − 1). With M = 1 it is the paper's law. What of the theorems still holds: Theorem 1's
//! collision bound becomes the team's M·f_y^max < M_b (Numerics, "Teams"); Theorem 2's
//! decrease of V along shepherd 0's surface holds with w_T counting the other shepherds'
//! pushes, as for any team (its proof takes w_T as given), but the others are not steered by
//! V, so V of the whole task is not a Lyapunov function of the team.

use std::f64::consts::PI;
use std::sync::Arc;

use super::lyapunov::{check_k1, Lyapunov};
use super::{
    norm, ControlInput, Controller, Domain, FnLaw, LawContext, Param, ParamValues, SlidingSurface,
    TeamInput,
};
use crate::error::ConfigError;
use crate::model::Vec2;

/// The arc formation law (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArcFormation {
    /// The standoff d: the arc's radius about the target.
    pub standoff: f64,
    /// The arc's angle Δ (radians, 0 … π).
    pub spread: f64,
    /// The tracking gain k.
    pub gain: f64,
}

impl Default for ArcFormation {
    fn default() -> Self {
        // experiments/arc-gains.toml's pick: every placement brought home at every M of the
        // sweep, the time to goal falling with M (docs/guide/studies.md, "Teams that work").
        ArcFormation {
            standoff: 1.5,
            spread: PI / 2.0,
            gain: 4.0,
        }
    }
}

impl ArcFormation {
    /// The velocity of a shepherd at angle `phi` on the arc of its target (input `s`).
    fn hold(&self, s: &ControlInput<'_>, phi: f64) -> Vec2 {
        let d = behind(s.x_t, phi);
        let p = [
            s.x_t[0] + self.standoff * d[0],
            s.x_t[1] + self.standoff * d[1],
        ];
        [self.gain * (p[0] - s.y[0]), self.gain * (p[1] - s.y[1])]
    }

    /// The angle of the s-th of m shepherds on one arc.
    fn angle(&self, s: usize, m: usize) -> f64 {
        angle(self.spread, s, m)
    }
}

/// The unit direction R(φ)·x_T/|x_T|: "behind" the target, away from its goal, turned by φ
/// (zero at x_T = 0, where behind has no direction). The arc's points and the sectors' pushes
/// are taken along it.
pub(super) fn behind(x_t: Vec2, phi: f64) -> Vec2 {
    let r = norm(x_t);
    let (e0, e1) = if r > 0.0 {
        (x_t[0] / r, x_t[1] / r)
    } else {
        (0.0, 0.0)
    };
    let (sin, cos) = phi.sin_cos();
    [cos * e0 - sin * e1, sin * e0 + cos * e1]
}

/// The angle φ_s = Δ·(s/(m − 1) − ½) of the s-th of m shepherds spread over an arc of angle Δ
/// (0 for a lone shepherd).
fn angle(spread: f64, s: usize, m: usize) -> f64 {
    if m < 2 {
        0.0
    } else {
        spread * (s as f64 / (m - 1) as f64 - 0.5)
    }
}

/// Where shepherd `j` of a team stands among its target's shepherds, spread over an arc of
/// angle `spread`: its target j mod K ([`super::assigned`]) and its angle φ_s, the s-th
/// (s = j div K) of that target's ⌈(M − target)/K⌉ shepherds. The arc formation and the
/// sectors of [`super::FarthestSectors`] place their shepherds by this one rule.
pub(super) fn place(j: usize, m: usize, k: usize, spread: f64) -> (usize, f64) {
    let target = super::assigned(j, k);
    (target, angle(spread, j / k, (m - target).div_ceil(k)))
}

/// A role's angle as the recordings label it: whole degrees with their sign (`+45°`).
pub(super) fn degrees(phi: f64) -> String {
    let d = phi.to_degrees().round();
    if d == 0.0 {
        "0°".to_string()
    } else {
        format!("{d:+}°")
    }
}

/// The role of shepherd `j` at angle `phi` on target `target` of `k`: the angle, and the
/// target when there are several.
pub(super) fn role_at(what: &str, phi: f64, target: usize, k: usize) -> String {
    if k > 1 {
        format!("{what} T{target} {}", degrees(phi))
    } else {
        format!("{what} {}", degrees(phi))
    }
}

impl Controller for ArcFormation {
    fn name(&self) -> &str {
        "arc"
    }

    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        self.hold(s, 0.0)
    }

    /// Shepherd j on target j mod K, the s-th (s = j div K) of that target's shepherds.
    fn control_team(&self, s: &TeamInput<'_>, out: &mut [Vec2]) {
        let (m, k) = (s.n_shepherds(), s.n_targets());
        for (j, u) in out.iter_mut().enumerate() {
            let (_, phi) = place(j, m, k, self.spread);
            *u = self.hold(&s.input(j), phi);
        }
    }

    fn role(&self, j: usize, m: usize, k: usize) -> Option<String> {
        let (target, phi) = place(j, m, k, self.spread);
        Some(role_at("arc", phi, target, k))
    }
}

/// The arc's parameters, defaulting to [`ArcFormation::default`].
fn arc_params() -> Vec<Param> {
    let d = ArcFormation::default();
    vec![
        Param::new(
            "standoff",
            d.standoff,
            "arc: the arc's radius about the target",
            Domain::Positive,
        ),
        Param::new(
            "spread",
            d.spread,
            "arc: the arc's angle in radians (0 … π; 0 puts every shepherd straight behind)",
            Domain::NonNegative,
        ),
        Param::new(
            "gain",
            d.gain,
            "arc: how fast a shepherd closes on its point (1/s)",
            Domain::Positive,
        ),
    ]
}

/// `controller.spread` of `v`, checked to lie behind the target (0 … π; its domain has
/// refused a negative one).
pub(super) fn spread_of(v: &ParamValues) -> Result<f64, ConfigError> {
    let spread = v.get("spread");
    if spread > PI {
        return Err(ConfigError::at(
            "controller.spread",
            format!(
                "controller.spread = {} is wider than a half circle (π); the shepherds stand \
                 behind the target, 0 … π",
                crate::error::Num(spread)
            ),
        ));
    }
    Ok(spread)
}

/// The arc of `v`.
fn arc_of(v: &ParamValues) -> Result<ArcFormation, ConfigError> {
    Ok(ArcFormation {
        standoff: v.get("standoff"),
        spread: spread_of(v)?,
        gain: v.get("gain"),
    })
}

/// `law = "arc"` (module doc).
pub(super) fn law() -> FnLaw {
    FnLaw::new(
        "arc",
        "the arc formation (after Pierson & Schwager 2018): each target's shepherds spread on an arc behind it, facing its goal, each tracking its point",
        arc_params(),
        |v, _| Ok(Arc::new(arc_of(v)?)),
    )
    .without_k1()
}

/// The proposed law in a team (module doc): shepherd 0 on eq. `uy`, the others on the arc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LyapunovArc {
    /// Shepherd 0's law.
    pub lyapunov: Lyapunov,
    /// The other shepherds' arc.
    pub arc: ArcFormation,
}

/// The law's name, in files, summaries and messages.
const LYAPUNOV_ARC: &str = "lyapunov_arc";

impl Controller for LyapunovArc {
    fn name(&self) -> &str {
        LYAPUNOV_ARC
    }

    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        self.lyapunov.control(s)
    }

    fn surface(&self) -> Option<&dyn SlidingSurface> {
        self.lyapunov.surface()
    }

    /// Shepherd 0 slides on y = K1·x_T; the arc's shepherds have no surface.
    fn surface_of(&self, j: usize) -> Option<&dyn SlidingSurface> {
        if j == 0 {
            self.lyapunov.surface()
        } else {
            None
        }
    }

    fn sliding_gain(&self, s: &ControlInput<'_>) -> Option<f64> {
        self.lyapunov.sliding_gain(s)
    }

    fn control_team(&self, s: &TeamInput<'_>, out: &mut [Vec2]) {
        let m = s.n_shepherds();
        out[0] = self.lyapunov.control(&s.input(0));
        for (j, u) in out.iter_mut().enumerate().skip(1) {
            *u = self.arc.hold(&s.input(j), self.arc.angle(j - 1, m - 1));
        }
    }

    fn role(&self, j: usize, m: usize, _k: usize) -> Option<String> {
        Some(match j {
            0 => "eq. uy".to_string(),
            _ => role_at("arc", self.arc.angle(j - 1, m - 1), 0, 1),
        })
    }
}

/// One target: the law's shepherds all herd target 0.
fn check_one_target(ctx: &LawContext) -> Result<(), ConfigError> {
    if ctx.n_targets == 1 {
        return Ok(());
    }
    Err(ConfigError::at(
        "scenario.n_targets",
        format!(
            "the {LYAPUNOV_ARC} law herds one target (shepherd 0 on eq. uy, the others on the \
             arc behind it): scenario.n_targets = {}; lyapunov (M = K) and arc herd several",
            ctx.n_targets
        ),
    ))
}

/// `law = "lyapunov_arc"` (module doc).
pub(super) fn lyapunov_arc_law() -> FnLaw {
    FnLaw::new(
        LYAPUNOV_ARC,
        "the proposed law in a team on one target: shepherd 0 on eq. uy (surface y = K1·x_T), the others on the arc behind the target",
        arc_params(),
        |v, ctx| {
            check_k1(&ctx.model, LYAPUNOV_ARC)?;
            check_one_target(ctx)?;
            Ok(Arc::new(LyapunovArc {
                lyapunov: Lyapunov::new(ctx.model),
                arc: arc_of(v)?,
            }))
        },
    )
}
