//! The proposed Lyapunov controller of Theorem 2 (eq. `uy`).
//!
//! u_y = γ·ê_y·[(K1 + |x_T|)·|w_T| + (|x_T|² + |x_T|·|y| + K1·|x_T − y|)/|x_T − y|²], with
//! e_y = K1·x_T − y (eq. `ey`), ê_y = e_y/|e_y| and γ = γ(x_T, y). It is a unit-vector
//! (sliding-mode) law: off the surface e_y = 0 it drives |e_y| to zero in finite time.
//!
//! Two points where eq. `uy` is not defined, and what this crate does there:
//! - e_y = 0: ê_y has no direction. We use the Filippov equivalent control u_y = K1·ẋ_T, the
//!   unique velocity that keeps e_y = 0.
//! - x_T = y: the 1/|x_T − y|² term is infinite. The law returns NaN, so a run that reaches
//!   it stops with `non_finite` at that time instead of inventing a value.
//!
//! A team of M = K shepherds runs it shepherd by shepherd: shepherd j on target T_j, with w_T
//! counting the other shepherds' pushes on T_j (eq. `wt` for a team: everything that moves
//! the target but shepherd j), each on its own surface y_j = K1·x_{T_j} (relative to T_j's
//! goal). That is the default of [`super::Controller::control_team`]; the laws refuse a team
//! of another shape (M ≠ K), where shepherds would share a target's surface.
//!
//! Held for a sample period T (`controller.sample_period`), the switching law overshoots the
//! surface by about its gain × T at every sample. [`LyapunovSampled`] (`lyapunov_sampled`) is
//! its sampled-data form: the equivalent control K1·ẋ_T plus the correction e_y/T that would
//! reach e_y = 0 within one period, capped in magnitude by the law's own gain.

use std::sync::Arc;

use super::{norm, ControlInput, Controller, FnLaw, LawContext, ScaledTarget, SlidingSurface};
use crate::error::ConfigError;
use crate::model::{forces::gamma_of, ModelParams, Vec2};

/// The Lyapunov controller of eq. `uy`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lyapunov {
    /// Model constants (γ1, γ2, ℓ_y, K1 are used).
    pub params: ModelParams,
    surface: ScaledTarget,
}

impl Lyapunov {
    /// The law for these model constants; its sliding surface is y = K1·x_T (eq. `ey`).
    pub fn new(params: ModelParams) -> Self {
        Lyapunov {
            params,
            surface: ScaledTarget { k: params.k1 },
        }
    }

    /// The switching gain G = |u_y| off the surface.
    pub fn gain(&self, s: &ControlInput) -> f64 {
        let p = &self.params;
        let d = norm([s.x_t[0] - s.y[0], s.x_t[1] - s.y[1]]);
        if d == 0.0 {
            return f64::NAN;
        }
        let nx = norm(s.x_t);
        let gamma = gamma_of(p, d);
        gamma * ((p.k1 + nx) * norm(s.w_t) + (nx * nx + nx * norm(s.y) + p.k1 * d) / (d * d))
    }
}

impl Controller for Lyapunov {
    fn name(&self) -> &str {
        "lyapunov"
    }

    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        let k1 = self.params.k1;
        let e = [k1 * s.x_t[0] - s.y[0], k1 * s.x_t[1] - s.y[1]];
        let ne = norm(e);
        if ne == 0.0 {
            return [k1 * s.xdot_t[0], k1 * s.xdot_t[1]];
        }
        let g = self.gain(s) / ne;
        [g * e[0], g * e[1]]
    }

    fn surface(&self) -> Option<&dyn SlidingSurface> {
        Some(&self.surface)
    }

    fn sliding_gain(&self, s: &ControlInput<'_>) -> Option<f64> {
        Some(self.gain(s))
    }
}

/// The laws' names, in files, summaries and messages.
const LYAPUNOV: &str = "lyapunov";
const SAMPLED: &str = "lyapunov_sampled";

/// `law = "lyapunov"`: no parameters of its own (its constants are the model's γ1, γ2, ℓ_y
/// and K1); refuses K1 ≤ 1.
pub(super) fn law() -> FnLaw {
    FnLaw::new(
        LYAPUNOV,
        "the proposed sliding-mode law of Theorem 2 (eq. uy), surface y = K1·x_T",
        Vec::new(),
        |_, ctx| {
            check_k1(&ctx.model, LYAPUNOV)?;
            check_team(ctx, LYAPUNOV)?;
            Ok(Arc::new(Lyapunov::new(ctx.model)))
        },
    )
}

/// One shepherd per target (M = K): shepherd j on target j.
fn check_team(ctx: &LawContext, law: &str) -> Result<(), ConfigError> {
    let (m, k) = (ctx.n_shepherds, ctx.n_targets);
    if m == k {
        return Ok(());
    }
    Err(ConfigError::at(
        "scenario.n_shepherds",
        format!(
            "the {law} law runs one shepherd per target (shepherd j on target j, eq. uy): \
             scenario.n_shepherds = {m} but scenario.n_targets = {k}; give as many targets as \
             shepherds, or use farthest or farthest_assigned"
        ),
    ))
}

/// K1 > 1, or the desired position is not behind the target.
pub(super) fn check_k1(model: &ModelParams, law: &str) -> Result<(), ConfigError> {
    if model.k1 > 1.0 {
        return Ok(());
    }
    Err(ConfigError::at(
        "model.K1",
        format!(
            "model.K1 = {} must be > 1 for the {law} law: its desired position y_d = K1·x_T \
             (eq. ey) would put the shepherd {} the target, not behind it (Section V: K1 = 1.5)",
            model.k1,
            if model.k1 == 1.0 { "on" } else { "in front of" }
        ),
    ))
}

/// The sampled-data form of eq. `uy` for a hold of period T: u = K1·ẋ_T + e_y/T, scaled down
/// to the switching gain G of eq. `uy` where it is larger. Off the surface it moves the
/// shepherd towards y_d as the switching law does (never faster); near it, it lands on the
/// surface within one period instead of overshooting it by G·T.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LyapunovSampled {
    /// The continuous law (its gain and constants).
    pub law: Lyapunov,
    /// The sample period T.
    pub period: f64,
}

impl Controller for LyapunovSampled {
    fn name(&self) -> &str {
        SAMPLED
    }

    fn control(&self, s: &ControlInput<'_>) -> Vec2 {
        let k1 = self.law.params.k1;
        let e = [k1 * s.x_t[0] - s.y[0], k1 * s.x_t[1] - s.y[1]];
        let u = [
            k1 * s.xdot_t[0] + e[0] / self.period,
            k1 * s.xdot_t[1] + e[1] / self.period,
        ];
        let (nu, g) = (norm(u), self.law.gain(s));
        if nu > g {
            [u[0] * g / nu, u[1] * g / nu]
        } else {
            u
        }
    }
}

/// `law = "lyapunov_sampled"`: eq. `uy` in its sampled-data form; needs
/// `controller.sample_period`.
pub(super) fn sampled_law() -> FnLaw {
    FnLaw::new(
        SAMPLED,
        "eq. uy for a zero-order hold: K1·ẋ_T + e_y/T, capped by the law's gain",
        Vec::new(),
        |_, ctx| {
            check_k1(&ctx.model, SAMPLED)?;
            check_team(ctx, SAMPLED)?;
            let Some(period) = ctx.sample_period else {
                return Err(ConfigError::at(
                    "controller.sample_period",
                    format!(
                        "the {SAMPLED} law is the sampled-data form of eq. uy: give it \
                         controller.sample_period (the continuous law is {LYAPUNOV})"
                    ),
                ));
            };
            Ok(Arc::new(LyapunovSampled {
                law: Lyapunov::new(ctx.model),
                period,
            }))
        },
    )
}

/// V = ½|x_T|² + |e_y| (eq. `V>0`), with e_y = K1·x_T − y.
pub fn lyapunov_v(k1: f64, x_t: Vec2, y: Vec2) -> f64 {
    0.5 * (x_t[0] * x_t[0] + x_t[1] * x_t[1]) + norm([k1 * x_t[0] - y[0], k1 * x_t[1] - y[1]])
}
