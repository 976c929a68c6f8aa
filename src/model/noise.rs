//! Additive noise on the agents, our extension of Section II for noisy studies (#53): every
//! sheep's eq. `dot xi` gains a Brownian term,
//!
//! dx_i = (f_ai + f_bi + Σ_j f_yi(y_j)) dt + σ dW_i,
//!
//! with independent 2-D Wiener processes W_i (σ is `model.noise`; readers of the diffusion
//! literature use D = σ²/2), and optionally each shepherd's dy_j = u_j dt + σ_y dB_j
//! (`model.shepherd_noise`, default 0). σ = σ_y = 0 is the paper's model, and no noise is
//! built at all then (every deterministic result keeps its bits).
//!
//! The Brownian path is part of the experiment: it is a function of its own seed
//! (`scenario.noise_seed`, by default the placement's `scenario.seed`; the path's generator
//! is not the placement's, so the two streams are independent) and of the time alone, a
//! virtual Brownian tree ([`crate::integrate::BrownianPath`]) over [0, t_max] whose leaves
//! are at most `scenario.noise_resolution` long. Every method and step size samples that one
//! path, so strong errors can be measured; below the resolution the path is linear.

use serde::{Deserialize, Serialize};

use super::Layout;

/// The finest interval of the Brownian path by default (`scenario.noise_resolution`): a
/// tenth of the default fixed step (`integrator.dt` = 1e-4), the coarsest a step allows
/// ([`LEAVES_PER_STEP`]).
pub const DEFAULT_RESOLUTION: f64 = 1e-5;

/// The fewest leaves of the path a fixed step spans. Below the resolution δ the path is
/// linear, so the increment over a step of h whose ends fall inside leaves misses up to δ/2
/// of its variance h: at ten leaves a step, at most 5 %.
pub const LEAVES_PER_STEP: f64 = 10.0;

/// The noise of a model (module doc), resolved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Noise {
    /// σ of the sheep (`model.noise`).
    pub sigma: f64,
    /// σ_y of the shepherds (`model.shepherd_noise`).
    pub sigma_shepherd: f64,
    /// The Brownian path's seed (`scenario.noise_seed`).
    pub seed: u64,
    /// The path's finest interval (`scenario.noise_resolution`).
    pub resolution: f64,
}

impl Noise {
    /// Whether σ and σ_y add noise at all (either above 0): the one rule of what a noisy
    /// model is.
    pub fn adds(sigma: f64, sigma_shepherd: f64) -> bool {
        sigma > 0.0 || sigma_shepherd > 0.0
    }

    /// The noise of σ and σ_y, or `None` when both are 0 (the deterministic model).
    pub fn of(sigma: f64, sigma_shepherd: f64, seed: u64, resolution: f64) -> Option<Self> {
        Noise::adds(sigma, sigma_shepherd).then_some(Noise {
            sigma,
            sigma_shepherd,
            seed,
            resolution,
        })
    }

    /// The key that adds it and its σ, for messages: `model.noise` if the sheep have noise,
    /// else `model.shepherd_noise`.
    pub fn key(&self) -> (&'static str, f64) {
        if self.sigma > 0.0 {
            ("model.noise", self.sigma)
        } else {
            ("model.shepherd_noise", self.sigma_shepherd)
        }
    }

    /// The sheep's diffusion coefficient D = σ²/2.
    pub fn diffusion(&self) -> f64 {
        0.5 * self.sigma * self.sigma
    }

    /// σ per component of a state in `layout` order: σ on each sheep's x and y, σ_y on each
    /// shepherd's.
    pub fn per_component(&self, layout: Layout) -> Vec<f64> {
        let mut s = vec![self.sigma; 2 * layout.n];
        s.resize(layout.len(), self.sigma_shepherd);
        s
    }
}
