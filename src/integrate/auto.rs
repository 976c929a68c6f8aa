//! `integrator.method = "auto"`: the method chosen from what the problem is, and the check that
//! an explicit method can finish at all.
//!
//! The choice looks at the stiffness (the largest eigenvalue's magnitude, which the caller
//! estimates: for the swarm the attraction's m_a·N) and the tolerance. The rule is the one the
//! measurements of `docs/auto-method.csv` give (`scripts/auto-table.sh`: `shepherd compare` of
//! dopri5, bdf and rkc over N, m_a, both laws and three tolerances; numerics guide, "Choosing
//! the method"): the fastest method whose error is within 10× of the most accurate one's.
//! This module knows nothing of the model; it is numbers in, a method and its reason out.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::Method;
use crate::error::ConfigError;

/// `integrator.method`: a method, or the automatic choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MethodChoice {
    /// Chosen from the problem ([`choose`]).
    Auto,
    /// This method.
    Given(Method),
}

impl MethodChoice {
    /// The names, `|`-separated, as the key reference and `--help` list them.
    pub const NAMES: &'static str =
        "auto | euler | rk4 | dopri5 | dop853 | bdf | rkc | euler_maruyama";

    /// The name used in files, flags and summaries.
    pub fn as_str(&self) -> &'static str {
        match self {
            MethodChoice::Auto => "auto",
            MethodChoice::Given(m) => m.as_str(),
        }
    }

    /// The names, comma-separated (for messages).
    pub fn choices() -> String {
        format!("auto, {}", Method::choices())
    }

    /// Whether the choice takes a fixed step `dt` (auto never does).
    pub fn is_fixed_step(&self) -> bool {
        matches!(self, MethodChoice::Given(m) if m.is_fixed_step())
    }

    /// Whether `integrator.h_max` may bound the steps (auto may pick a method it bounds).
    pub fn takes_h_max(&self) -> bool {
        match self {
            MethodChoice::Auto => true,
            MethodChoice::Given(m) => m.takes_h_max(),
        }
    }

    /// Whether `integrator.stiffness_check` may apply (auto may pick dopri5).
    pub fn has_stiffness_check(&self) -> bool {
        match self {
            MethodChoice::Auto => true,
            MethodChoice::Given(m) => m.has_stiffness_check(),
        }
    }
}

impl From<Method> for MethodChoice {
    fn from(m: Method) -> Self {
        MethodChoice::Given(m)
    }
}

impl fmt::Display for MethodChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for MethodChoice {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        if s == "auto" {
            return Ok(MethodChoice::Auto);
        }
        s.parse::<Method>()
            .map(MethodChoice::Given)
            .map_err(|_| ConfigError::new(format!("\"{s}\" is not a method ({})", Self::choices())))
    }
}

impl Serialize for MethodChoice {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for MethodChoice {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

/// What the automatic choice looks at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Facts {
    /// The stiffness: the magnitude of the largest (negative real) eigenvalue of the
    /// Jacobian, for the swarm the attraction's m_a·N.
    pub stiffness: f64,
    /// What `stiffness` is, for the reason (`"m_a·N"`).
    pub stiffness_name: &'static str,
    /// The relative tolerance asked for.
    pub rtol: f64,
    /// The control switches at every RHS call (a sliding-mode law integrated raw, without a
    /// sample period): it chatters, and every method's steps collapse to the chattering's.
    pub chattering: bool,
    /// The system has noise: only an SDE method can integrate it.
    pub noisy: bool,
}

/// A method chosen, and why (what summaries and reports print after `auto: `).
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// The method.
    pub method: Method,
    /// Why, in a few words: `stiff: m_a·N = 100 ≥ 20`.
    pub reason: String,
}

impl Choice {
    /// `auto: rkc (stiff: m_a·N = 100 ≥ 20)`.
    pub fn describe(&self) -> String {
        format!("auto: {} ({})", self.method, self.reason)
    }
}

/// Below this stiffness the explicit Dormand–Prince method is not stability-bound on the
/// problems measured, and wins (`docs/auto-method.csv`).
pub const STIFF_FROM: f64 = 20.0;

/// The method for a problem (module doc): euler_maruyama for a noisy one (the one SDE
/// method; at `integrator.dt`), else rkc once it is stiff (its stages grow as the
/// square root of the stiffness where dopri5's steps grow linearly), dopri5 below, and
/// dopri5 where the control chatters (its steps are the chattering's, not the stiffness's:
/// rkc's stages do not pay there; `tests/snapshots/solver-stats.txt`: 16× the RHS calls).
pub fn choose(f: &Facts) -> Choice {
    let lam = crate::error::Num(f.stiffness);
    if f.noisy {
        return Choice {
            method: Method::EulerMaruyama,
            reason: "noise: the SDE method built so far".to_string(),
        };
    }
    if f.chattering {
        return Choice {
            method: Method::Dopri5,
            reason: "a sliding-mode law integrated raw chatters; shepherd.dynamics = \
                     \"ideal_sliding\" is exact and fast"
                .to_string(),
        };
    }
    if f.stiffness >= STIFF_FROM {
        Choice {
            method: Method::Rkc,
            reason: format!("stiff: {} = {lam} ≥ {STIFF_FROM}", f.stiffness_name),
        }
    } else {
        Choice {
            method: Method::Dopri5,
            reason: format!("not stiff: {} = {lam} < {STIFF_FROM}", f.stiffness_name),
        }
    }
}

/// The fewest steps an explicit method takes over `span` on a problem of this stiffness:
/// `span·stiffness/β`, β its stability reach on the negative real axis; `None` for a method
/// without such a bound (bdf, and rkc whose stages follow the stiffness).
pub fn explicit_steps(method: Method, stiffness: f64, span: f64) -> Option<f64> {
    method.real_stability().map(|beta| span * stiffness / beta)
}
