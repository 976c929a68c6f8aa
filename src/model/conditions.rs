//! The paper's conditions on the constants, with verdicts: Theorem 1's collision-free
//! condition f_y^max < M_b (eq. `M_b-m_a>fy`) and Section IV's controllability line
//! f_y^max ≥ N·(M_b − m_a).
//!
//! For a team of M shepherds (our extension, not the paper's): a sheep feels at most
//! M·f_y^max from them, and the proof of Theorem 1 needs only a bound on the shepherds' force
//! on a sheep (its f_yi enters through |f_yi − f_yj| ≤ 2·sup|f_y|), so M·f_y^max < M_b is
//! sufficient; the controllability line compares M·f_y^max likewise. With M = 1 both are the
//! paper's.

use serde::Serialize;

use super::ModelParams;
use crate::error::Num;

/// Verdicts for one set of constants and swarm size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Conditions {
    /// Swarm size N.
    pub n_sheep: usize,
    /// Shepherds M (1: the paper's; the verdicts below use M·f_y^max).
    #[serde(skip_serializing_if = "is_one")]
    pub n_shepherds: usize,
    /// The true sup_{d>0} |f_y(d)|.
    pub f_y_max: f64,
    /// The paper's γ1/ℓ_y (equal to `f_y_max` when ℓ_y ≤ 1).
    pub f_y_max_paper: f64,
    /// M_b.
    pub big_m_b: f64,
    /// f_y^max < M_b (M·f_y^max < M_b for a team).
    pub theorem1: bool,
    /// N·(M_b − m_a).
    pub controllability_bound: f64,
    /// f_y^max ≥ N·(M_b − m_a) (M·f_y^max for a team).
    pub controllable: bool,
    /// 2/(m_a·N): explicit Euler's stability limit on the attraction's eigenvalue −m_a·N.
    pub explicit_step_limit: f64,
    /// K1.
    pub k1: f64,
    /// K1 > 1: the proposed law's desired position y_d = K1·x_T lies behind the target.
    pub behind_target: bool,
}

/// The swarm's stiffness: m_a·N, the magnitude of the attraction's eigenvalue −m_a·N (the
/// linear attraction of eq. `fai` couples every pair alike). What `integrator.method =
/// "auto"` chooses on and explicit methods are stability-limited by.
pub fn stiffness(p: &ModelParams, n_sheep: usize) -> f64 {
    p.m_a * n_sheep as f64
}

/// Theorem 1's bound on γ1 for a team of `m` shepherds: M·γ1/ℓ_y < M_b, so γ1 < M_b·ℓ_y/M
/// (M_b·ℓ_y for one, the paper's). Where f_y^max = γ1/ℓ_y, that is for ℓ_y ≤ 1.
pub fn gamma1_bound(p: &ModelParams, m: usize) -> f64 {
    let one = p.big_m_b * p.l_y;
    if m == 1 {
        one
    } else {
        one / m as f64
    }
}

fn holds(b: bool) -> &'static str {
    if b {
        "holds"
    } else {
        "FAILS"
    }
}

fn is_one(v: &usize) -> bool {
    *v == 1
}

impl Conditions {
    /// Evaluate the conditions for one shepherd.
    pub fn of(p: &ModelParams, n_sheep: usize) -> Self {
        Conditions::of_team(p, n_sheep, 1)
    }

    /// Evaluate the conditions for a team of `m` shepherds (module doc).
    pub fn of_team(p: &ModelParams, n_sheep: usize, m: usize) -> Self {
        let f_y_max = p.f_y_max();
        let bound = n_sheep as f64 * (p.big_m_b - p.m_a);
        // One shepherd's force alone when M = 1 (not 1.0 × it: the same bits as ever).
        let team_max = if m == 1 { f_y_max } else { m as f64 * f_y_max };
        Conditions {
            n_sheep,
            n_shepherds: m,
            f_y_max,
            f_y_max_paper: p.f_y_max_paper(),
            big_m_b: p.big_m_b,
            theorem1: team_max < p.big_m_b,
            controllability_bound: bound,
            controllable: team_max >= bound,
            explicit_step_limit: 2.0 / (p.m_a * n_sheep as f64),
            k1: p.k1,
            behind_target: p.k1 > 1.0,
        }
    }

    /// M·f_y^max, the most a team's shepherds push one sheep (f_y^max for one).
    pub fn team_force(&self) -> f64 {
        if self.n_shepherds == 1 {
            self.f_y_max
        } else {
            self.n_shepherds as f64 * self.f_y_max
        }
    }

    /// One line for event logs.
    pub fn one_line(&self) -> String {
        if self.n_shepherds > 1 {
            let m = self.n_shepherds;
            return format!(
                "Theorem 1 for a team of M = {m} {} (M·f_y^max = {:.6} vs M_b = {}); controllability {} (M·f_y^max vs N(M_b − m_a) = {})",
                holds(self.theorem1),
                self.team_force(),
                self.big_m_b,
                holds(self.controllable),
                Num(self.controllability_bound)
            );
        }
        format!(
            "Theorem 1 {} (f_y^max = {:.6} vs M_b = {}); controllability {} (f_y^max vs N(M_b − m_a) = {})",
            holds(self.theorem1),
            self.f_y_max,
            self.big_m_b,
            holds(self.controllable),
            Num(self.controllability_bound)
        )
    }

    /// The multi-line report printed by `shepherd check` and before `shepherd run`; the line
    /// on K1 (eq. `ey`) only for a law that steers by it (`uses_k1`).
    pub fn report(&self, uses_k1: bool) -> String {
        let mut s = String::new();
        if self.n_shepherds > 1 {
            let m = self.n_shepherds;
            s.push_str(&format!(
                "Theorem 1 for a team (ours: a sheep feels at most M·f_y^max from M = {m} shepherds): M·f_y^max = {:.6} {} M_b = {} → {}\n",
                self.team_force(),
                if self.theorem1 { "<" } else { "≥" },
                self.big_m_b,
                holds(self.theorem1)
            ));
            s.push_str(&format!(
                "Controllability (Sec. IV, for a team): M·f_y^max = {:.6} {} N(M_b − m_a) = {} (N = {}) → {}\n",
                self.team_force(),
                if self.controllable { "≥" } else { "<" },
                Num(self.controllability_bound),
                self.n_sheep,
                holds(self.controllable)
            ));
            s.push_str(&format!(
                "  (one shepherd: f_y^max = {:.6})\n",
                self.f_y_max
            ));
            return s + &self.rest(uses_k1);
        }
        s.push_str(&format!(
            "Theorem 1 (collision-free): f_y^max = {:.6} {} M_b = {} → {}\n",
            self.f_y_max,
            if self.theorem1 { "<" } else { "≥" },
            self.big_m_b,
            holds(self.theorem1)
        ));
        if (self.f_y_max - self.f_y_max_paper).abs() > 1e-12 * self.f_y_max {
            s.push_str(&format!(
                "  note: l_y > 1, so the near law peaks at d = 1: f_y^max = {:.6}, not γ1/ℓ_y = {:.6}\n",
                self.f_y_max, self.f_y_max_paper
            ));
        }
        s.push_str(&format!(
            "Controllability (Sec. IV): f_y^max = {:.6} {} N(M_b − m_a) = {} (N = {}) → {}\n",
            self.f_y_max,
            if self.controllable { "≥" } else { "<" },
            Num(self.controllability_bound),
            self.n_sheep,
            holds(self.controllable)
        ));
        s + &self.rest(uses_k1)
    }

    /// The report's lines on K1 (for a law that uses it) and stiffness.
    fn rest(&self, uses_k1: bool) -> String {
        let mut s = String::new();
        if uses_k1 {
            s.push_str(&self.k1_line());
        }
        s.push_str(&format!(
            "Stiffness: attraction eigenvalue −m_a·N; explicit steps stable below ≈ 2/(m_a·N) = {:.3e}\n",
            self.explicit_step_limit
        ));
        s
    }

    /// The line on K1 of eq. `ey`.
    fn k1_line(&self) -> String {
        format!(
            "Desired position (eq. ey): K1 = {} {} 1, y_d = K1·x_T {} the target → {}{}\n",
            self.k1,
            if self.behind_target { ">" } else { "≤" },
            if self.behind_target {
                "behind"
            } else {
                "not behind"
            },
            holds(self.behind_target),
            if self.behind_target {
                ""
            } else {
                " (the lyapunov law refuses to run)"
            }
        )
    }
}
