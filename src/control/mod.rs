//! Shepherd controllers: the law u_y that sets ẏ (eq. `u_y`).
//!
//! A controller sees only what the paper's shepherd knows ([`ControlInput`]) and returns a
//! velocity. Integrators never see controllers; the problem's RHS calls them.

mod farthest;
mod lyapunov;

use std::fmt::Debug;

pub use farthest::Farthest;
pub use lyapunov::{lyapunov_v, Lyapunov};

use crate::model::Vec2;

/// What a controller may use: target position, shepherd position, the target's interaction
/// force w_T (eq. `wt`) and the target's velocity ẋ_T (eq. `dotxt`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput {
    /// Target position x_T.
    pub x_t: Vec2,
    /// Shepherd position y.
    pub y: Vec2,
    /// w_T = f_aT + f_bT.
    pub w_t: Vec2,
    /// ẋ_T = w_T + f_yT.
    pub xdot_t: Vec2,
}

/// A shepherd control law.
pub trait Controller: Debug + Send + Sync {
    /// Short name used in configs and summaries.
    fn name(&self) -> &'static str;

    /// The shepherd velocity u_y.
    fn control(&self, s: &ControlInput) -> Vec2;

    /// For a sliding-mode law on the surface e_y = K1·x_T − y = 0: the magnitude |u_y| of the
    /// switching control at this state. The ideal-sliding dynamics use it for the sliding
    /// margin |u_y| − K1·|ẋ_T|. `None` for laws without a sliding surface.
    fn sliding_gain(&self, _s: &ControlInput) -> Option<f64> {
        None
    }
}

pub(crate) fn norm(v: Vec2) -> f64 {
    v[0].hypot(v[1])
}
