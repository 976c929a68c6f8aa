//! Model parameters of Section II, resolved and validated.
//!
//! The paper ties some constants together: `M_b = m_b/ℓ_b` (eq. `MB=`) and
//! `γ2 = γ1·g⁻¹(ℓ_y) = γ1·e^{1/ℓ_y}` (eq. `gamma_epsilon`). [`ModelSpec`] takes what the user
//! gave; [`ModelParams::resolve`] derives the rest and refuses inconsistent sets.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// Relative tolerance when a user gives a derived constant explicitly (M_b, ℓ_b or γ2).
const CONSISTENCY_RTOL: f64 = 1e-9;

/// Section V's constants.
pub mod section_v {
    /// Attraction gain m_a (eq. `phia`).
    pub const M_A: f64 = 10.0;
    /// Far repulsion gain m_b (eq. `phi_b_bounded`).
    pub const M_B_SMALL: f64 = 5.0;
    /// Near repulsion bound M_b (eq. `phi_b_bounded`); ℓ_b = m_b/M_b = 0.5.
    pub const M_B_BIG: f64 = 10.0;
    /// Shepherd repulsion gain γ1 (eq. `fyi`).
    pub const GAMMA1: f64 = 1.0;
    /// Shepherd near-field radius ℓ_y (eq. `fyi`).
    pub const L_Y: f64 = 0.5;
    /// Desired-position gain K1 (y_d = K1·x_T).
    pub const K1: f64 = 1.5;
}

/// Model constants as written in an experiment file: any subset, checked by [`ModelParams::resolve`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// Attraction gain m_a > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_a: Option<f64>,
    /// Far repulsion gain m_b > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_b: Option<f64>,
    /// Near repulsion bound M_b > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(rename = "M_b")]
    pub big_m_b: Option<f64>,
    /// Repulsion switching radius ℓ_b > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l_b: Option<f64>,
    /// Shepherd far gain γ1 > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma1: Option<f64>,
    /// Shepherd near gain γ2; derived from eq. `gamma_epsilon` unless given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma2: Option<f64>,
    /// Shepherd switching radius ℓ_y > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l_y: Option<f64>,
    /// Desired-position gain K1 > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(rename = "K1")]
    pub k1: Option<f64>,
    /// σ of the sheep's additive noise ([`super::noise`]); none or 0: the paper's
    /// deterministic model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<f64>,
    /// σ_y of the shepherds' additive noise; none or 0: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shepherd_noise: Option<f64>,
}

/// Fully resolved, consistent model constants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModelParams {
    /// Attraction gain m_a.
    pub m_a: f64,
    /// Far repulsion gain m_b.
    pub m_b: f64,
    /// Near repulsion bound M_b = m_b/ℓ_b.
    #[serde(rename = "M_b")]
    pub big_m_b: f64,
    /// Repulsion switching radius ℓ_b.
    pub l_b: f64,
    /// Shepherd far gain γ1.
    pub gamma1: f64,
    /// Shepherd near gain γ2 = γ1·e^{1/ℓ_y}.
    pub gamma2: f64,
    /// Shepherd switching radius ℓ_y.
    pub l_y: f64,
    /// Desired-position gain K1.
    #[serde(rename = "K1")]
    pub k1: f64,
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams::resolve(&ModelSpec::default()).expect("Section V constants are consistent")
    }
}

fn positive(name: &str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ConfigError::new(format!(
            "model.{name} must be a positive finite number, got {}",
            crate::error::Num(v)
        )))
    }
}

fn agrees(a: f64, b: f64) -> bool {
    (a - b).abs() <= CONSISTENCY_RTOL * a.abs().max(b.abs())
}

impl ModelParams {
    /// Resolve a spec: defaults are Section V's; any two of (m_b, M_b, ℓ_b) fix the third.
    ///
    /// With only one of the three given, m_b keeps its default (5) unless m_b is the one given,
    /// in which case ℓ_b keeps its default (0.5).
    pub fn resolve(spec: &ModelSpec) -> Result<Self, ConfigError> {
        use section_v::*;
        let check = |name: &str, v: Option<f64>| v.map(|v| positive(name, v)).transpose();
        let m_a = check("m_a", spec.m_a)?.unwrap_or(M_A);
        let gamma1 = check("gamma1", spec.gamma1)?.unwrap_or(GAMMA1);
        let l_y = check("l_y", spec.l_y)?.unwrap_or(L_Y);
        let k1 = check("K1", spec.k1)?.unwrap_or(K1);
        let m_b = check("m_b", spec.m_b)?;
        let big = check("M_b", spec.big_m_b)?;
        let l_b = check("l_b", spec.l_b)?;
        let (m_b, big_m_b, l_b) = match (m_b, big, l_b) {
            (Some(m), Some(bm), Some(l)) => {
                if !agrees(bm, m / l) {
                    return Err(ConfigError::new(format!(
                        "model: M_b = {bm} is inconsistent with m_b/l_b = {m}/{l} = {} (eq. MB=)",
                        m / l
                    )));
                }
                (m, bm, l)
            }
            (Some(m), Some(bm), None) => (m, bm, m / bm),
            (Some(m), None, Some(l)) => (m, m / l, l),
            (None, Some(bm), Some(l)) => (bm * l, bm, l),
            (Some(m), None, None) => (m, m / (M_B_SMALL / M_B_BIG), M_B_SMALL / M_B_BIG),
            (None, Some(bm), None) => (M_B_SMALL, bm, M_B_SMALL / bm),
            (None, None, Some(l)) => (M_B_SMALL, M_B_SMALL / l, l),
            (None, None, None) => (M_B_SMALL, M_B_BIG, M_B_SMALL / M_B_BIG),
        };
        let derived_gamma2 = gamma1 * (1.0 / l_y).exp();
        let gamma2 = match check("gamma2", spec.gamma2)? {
            Some(g2) if !agrees(g2, derived_gamma2) => {
                return Err(ConfigError::new(format!(
                    "model: gamma2 = {g2} breaks eq. gamma_epsilon, which requires \
                     gamma1·e^(1/l_y) = {derived_gamma2}; omit gamma2 to derive it"
                )))
            }
            Some(g2) => g2,
            None => derived_gamma2,
        };
        if !derived_gamma2.is_finite() {
            return Err(ConfigError::new(format!(
                "model: gamma2 = gamma1·e^(1/l_y) overflows for l_y = {l_y}"
            )));
        }
        Ok(ModelParams {
            m_a,
            m_b,
            big_m_b,
            l_b,
            gamma1,
            gamma2,
            l_y,
            k1,
        })
    }

    /// The spec that resolves to these parameters (all keys explicit).
    pub fn to_spec(&self) -> ModelSpec {
        ModelSpec {
            m_a: Some(self.m_a),
            m_b: Some(self.m_b),
            big_m_b: Some(self.big_m_b),
            l_b: Some(self.l_b),
            gamma1: Some(self.gamma1),
            gamma2: Some(self.gamma2),
            l_y: Some(self.l_y),
            k1: Some(self.k1),
            noise: None,
            shepherd_noise: None,
        }
    }

    /// The true supremum of |f_y| over distances d > 0 (Theorem 1's f_y^max).
    ///
    /// The far law γ1/d decreases, so its supremum is γ1/ℓ_y (approached as d → ℓ_y⁺). The near
    /// law γ2·e^{−1/d}/d increases up to d = 1 and decreases after, so on (0, ℓ_y] it peaks at
    /// d* = min(1, ℓ_y). For ℓ_y ≤ 1 both give γ1/ℓ_y, the paper's value; for ℓ_y > 1 the near
    /// peak γ2/e = γ1·e^{1/ℓ_y − 1} is larger.
    pub fn f_y_max(&self) -> f64 {
        let far = self.gamma1 / self.l_y;
        let d_star = self.l_y.min(1.0);
        let near = self.gamma2 * (-1.0 / d_star).exp() / d_star;
        far.max(near)
    }

    /// The paper's stated f_y^max = γ1/ℓ_y (valid only for ℓ_y ≤ 1).
    pub fn f_y_max_paper(&self) -> f64 {
        self.gamma1 / self.l_y
    }

    /// How long a placed swarm takes to settle on its own: [`TRANSIENT_RATES`]/m_a (0.5 s
    /// with Section V's m_a = 10). A placement puts the sheep far from the balance of the
    /// attraction (eq. `fai`) and the repulsion; the swarm contracts, overshoots and spreads
    /// back, and its smallest pair distance in that time is the placement's, whatever any
    /// shepherd does.
    pub fn transient(&self) -> f64 {
        TRANSIENT_RATES / self.m_a
    }
}

/// The placed swarm's transient in units of 1/m_a. Measured on Fig. 1a's placement (seed 1,
/// the smallest pair distance sampled every 0.01 s over 6 s): with m_a = 10 it is within
/// 1.5 % of its value at 6 s from t = 0.2 (N = 10) and 0.5 (N = 50, 200); with m_a = 100
/// (N = 10) from 0.05; with m_a = 1 from 0.5 at N = 10, while at N = 50 it still creeps up by
/// 5 % after 5 s (the contraction's fast part goes as m_a·N, the spreading back slower).
pub const TRANSIENT_RATES: f64 = 5.0;
