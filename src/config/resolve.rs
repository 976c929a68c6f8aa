//! Resolving a spec's sections into an experiment's values: the controller and its shepherd
//! dynamics, the placement, the integrator (with `auto`'s choice and the stability check),
//! each refusal one line naming the key.

use std::path::{Path, PathBuf};

use super::spec::{DynamicsChoice, ExperimentSpec, PlacementKind, DEFAULT_MAX_STEPS_ADAPTIVE};
use super::{err, keys, team, Placement, MAX_SHEEP};
use crate::control::{self, Controller, LawContext, ParamValues};
use crate::error::{ConfigError, Num};
use crate::integrate::{auto, AdaptiveOptions, IntegratorSpec, MethodChoice};
use crate::model::noise::{DEFAULT_RESOLUTION, LEAVES_PER_STEP};
use crate::model::{read_positions, ModelParams, Noise, Vec2};
use crate::problem::ShepherdDynamics;

pub(super) fn positive(what: &str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(ConfigError::at(
            what,
            format!("{what} must be a positive finite number, got {}", Num(v)),
        ))
    }
}

pub(super) fn non_negative(what: &str, v: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(ConfigError::at(
            what,
            format!("{what} must be a finite number ≥ 0, got {}", Num(v)),
        ))
    }
}

pub(super) fn finite_point(what: &str, p: Vec2) -> Result<Vec2, ConfigError> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(p)
    } else {
        Err(ConfigError::at(
            what,
            format!("{what} must be finite, got [{}, {}]", p[0], p[1]),
        ))
    }
}

/// The model's noise ([`crate::model::noise`]): σ and σ_y finite and ≥ 0, the path's
/// resolution positive and below `t_max`; `None` for the deterministic model (both σ 0 or
/// absent).
pub(super) fn resolve_noise(
    spec: &ExperimentSpec,
    t_max: f64,
) -> Result<Option<Noise>, ConfigError> {
    let m = &spec.model;
    let sigma = m
        .noise
        .map(|v| non_negative("model.noise", v))
        .transpose()?;
    let sigma_y = m
        .shepherd_noise
        .map(|v| non_negative("model.shepherd_noise", v))
        .transpose()?;
    let s = &spec.scenario;
    let resolution = match s.noise_resolution {
        Some(r) => positive("scenario.noise_resolution", r)?,
        None => DEFAULT_RESOLUTION,
    };
    let noise = Noise::of(
        sigma.unwrap_or(0.0),
        sigma_y.unwrap_or(0.0),
        s.noise_seed.unwrap_or(s.seed),
        resolution,
    );
    if noise.is_some() && resolution >= t_max {
        return Err(ConfigError::at(
            "scenario.noise_resolution",
            format!(
                "scenario.noise_resolution = {} is not below run.t_max = {}: the path would be one straight line",
                Num(resolution),
                Num(t_max)
            ),
        ));
    }
    Ok(noise)
}

/// The law's parameter values (each key checked against the law's declaration), the shepherd
/// dynamics of its controller (on a `noisy` model, raw: [`dynamics_for`]), and whether the
/// control chatters (a sliding-mode law integrated raw in continuous time).
pub(super) fn resolve_controller(
    spec: &ExperimentSpec,
    model: &ModelParams,
    noisy: bool,
) -> Result<(ParamValues, ShepherdDynamics, bool), ConfigError> {
    let c = &spec.controller;
    let law = c.law.law();
    for k in c.params.keys() {
        let own = law.params().iter().any(|p| &p.key == k);
        // A key of another registered law is ignored with a warning (keys::unused), so that
        // one file can hold the gains of every law a sweep compares.
        let other = control::laws()
            .iter()
            .any(|l| l.params().iter().any(|p| &p.key == k));
        if !own && !other {
            let takes: Vec<&str> = law.params().iter().map(|p| p.key.as_str()).collect();
            return Err(ConfigError::at(
                &format!("controller.{k}"),
                format!(
                    "[controller] unknown key `{k}`: no controller takes it ({} takes {})",
                    law.name(),
                    if takes.is_empty() {
                        "no parameters".to_string()
                    } else {
                        takes.join(", ")
                    }
                ),
            ));
        }
    }
    let values = ParamValues::resolve(law.as_ref(), &c.params)?;
    let sampled = match c.sample_period {
        Some(t) => Some(positive("controller.sample_period", t)?),
        None => None,
    };
    let (n_shepherds, n_targets) = team::counts(spec)?;
    let ctx = LawContext {
        model: *model,
        sample_period: sampled,
        n_shepherds,
        n_targets,
    };
    let controller = law.build(&values, &ctx)?;
    let tol = positive("shepherd.sliding_tol", spec.shepherd.sliding_tol)?;
    let dynamics = dynamics_for(
        spec.shepherd.dynamics,
        tol,
        controller.as_ref(),
        sampled,
        noisy,
    )?;
    // A fixed step holds the law over each step: a noisy run's raw law does not chatter the
    // steps down (they are fixed).
    let chatters = !noisy
        && sampled.is_none()
        && controller.surface().is_some()
        && matches!(dynamics, ShepherdDynamics::Raw);
    Ok((values, dynamics, chatters))
}

/// The shepherd dynamics that `choice` gives `controller`: `auto` is ideal sliding for a law
/// that declares a sliding surface and raw otherwise; `ideal_sliding` needs a surface, and a
/// continuous law (a zero-order-held law, `sample_period`, has no sliding mode), and a
/// deterministic model.
///
/// Under noise (`noisy`) a sliding shepherd is not defined: ideal sliding keeps y = K1·x_T
/// by ẏ = K1·ẋ_T, and ẋ_T now has a Brownian part (no value; a shepherd that followed it
/// would move as fast as Brownian motion, beyond any speed bound), while following the drift
/// alone would leave e_y to wander as K1·σ·W with nothing to bring it back. What runs is the
/// law as written (raw), on the SDE method's fixed step: u is evaluated at each step's start
/// and held over the step, the sampled-data form at the step's period, whose discontinuous
/// term keeps pulling e_y back as a real shepherd's would. `auto` is that; `ideal_sliding` is
/// refused.
pub fn dynamics_for(
    choice: DynamicsChoice,
    sliding_tol: f64,
    controller: &dyn Controller,
    sample_period: Option<f64>,
    noisy: bool,
) -> Result<ShepherdDynamics, ConfigError> {
    if noisy {
        if choice == DynamicsChoice::IdealSliding {
            return Err(ConfigError::at(
                "shepherd.dynamics",
                "shepherd.dynamics = \"ideal_sliding\" cannot be used with model.noise: a sliding shepherd would follow the target's Brownian velocity, which has no value; the law runs raw on the SDE method's fixed step (use \"auto\" or \"raw\")".to_string(),
            ));
        }
        return Ok(ShepherdDynamics::Raw);
    }
    if let Some(t) = sample_period {
        if choice == DynamicsChoice::IdealSliding {
            return Err(ConfigError::at(
                "shepherd.dynamics",
                format!(
                    "shepherd.dynamics = \"ideal_sliding\" cannot be used with controller.sample_period = {t}: a law held between sample instants has no sliding mode (use \"auto\" or \"raw\")"
                ),
            ));
        }
        return Ok(ShepherdDynamics::Raw);
    }
    let sliding = controller.surface().is_some();
    Ok(match choice {
        DynamicsChoice::Auto | DynamicsChoice::IdealSliding if sliding => {
            ShepherdDynamics::IdealSliding { tol: sliding_tol }
        }
        DynamicsChoice::Auto | DynamicsChoice::Raw => ShepherdDynamics::Raw,
        DynamicsChoice::IdealSliding => {
            return Err(ConfigError::at(
                "shepherd.dynamics",
                format!(
                    "shepherd.dynamics = \"ideal_sliding\" needs a sliding-mode law (one that declares a sliding surface, like lyapunov); {} has none and is always raw",
                    controller.name()
                ),
            ))
        }
    })
}

/// The initial positions: a random placement's parameters, or a CSV file's rows.
pub(super) fn resolve_placement(
    spec: &ExperimentSpec,
    base_dir: &Path,
) -> Result<Placement, ConfigError> {
    let s = &spec.scenario;
    let placement = match keys::placement(spec) {
        PlacementKind::Random => {
            if s.csv.is_some() {
                return err("scenario.csv is given but scenario.placement = \"random\"; use placement = \"csv\"");
            }
            let n_sheep = usize::try_from(s.n_sheep).unwrap_or(usize::MAX);
            // MAX_SHEEP is the count's largest (super::COUNTS).
            if n_sheep == 0 || n_sheep > MAX_SHEEP {
                return Err(ConfigError::at(
                    "scenario.n_sheep",
                    format!(
                        "scenario.n_sheep must be between 1 and {MAX_SHEEP}, got {}",
                        s.n_sheep
                    ),
                ));
            }
            Placement::Random {
                n_sheep,
                seed: s.seed,
                side: positive("scenario.side", s.side)?,
                min_separation: non_negative("scenario.min_separation", s.min_separation)?,
                target_start: finite_point("scenario.target_start", s.target_start)?,
            }
        }
        PlacementKind::Csv => {
            let Some(path) = s.csv.clone() else {
                return err("scenario.placement = \"csv\" needs scenario.csv = \"file.csv\"");
            };
            let full = if Path::new(&path).is_absolute() {
                PathBuf::from(&path)
            } else {
                base_dir.join(&path)
            };
            let positions = read_positions(&full)?;
            Placement::Csv { path, positions }
        }
    };
    Ok(placement)
}

/// The integrator an experiment resolves to: the method with its settings, why `auto` chose
/// it, the step limit (by default 2·10⁷ for adaptive methods).
pub(super) struct Resolved {
    pub(super) integrator: IntegratorSpec,
    pub(super) choice: Option<auto::Choice>,
    pub(super) max_steps: Option<u64>,
}

/// What an adaptive explicit method's stability limit costs over `t_max`: the sentence, and
/// the steps (`None` for a method without such a limit).
pub(super) fn stability_cost(
    integrator: &IntegratorSpec,
    stiffness: f64,
    t_max: f64,
) -> Option<(String, f64)> {
    if !integrator.is_adaptive() {
        // A fixed-step method takes the steps its dt says (checked with t_max).
        return None;
    }
    let method = integrator.method();
    let steps = auto::explicit_steps(method, stiffness, t_max)?;
    let what = format!(
        "{method} needs at least {steps:.1e} steps to run.t_max = {} at its stability limit \
         (stiff: m_a·N = {})",
        Num(t_max),
        Num(stiffness)
    );
    Some((what, steps))
}

/// Above this many steps at its stability limit an explicit method's run is warned of.
pub(super) const EXPENSIVE_STEPS: f64 = 1e6;

/// An SDE method's fixed step `dt`: within its drift's stability limit (a step above it
/// diverges whatever the noise), and at least [`LEAVES_PER_STEP`] intervals of the Brownian
/// path's resolution (the path is linear inside them, not Brownian).
fn check_sde_step(
    method: crate::integrate::Method,
    dt: f64,
    stiffness: f64,
    noise: Option<&Noise>,
) -> Result<(), ConfigError> {
    if let Some(beta) = method.real_stability() {
        let limit = beta / stiffness;
        if dt > limit {
            return Err(ConfigError::at(
                "integrator.dt",
                format!(
                    "integrator.dt = {} is above {method}'s stability limit {beta}/(m_a·N) = {} for this swarm (m_a·N = {}): lower it",
                    Num(dt),
                    Num(limit),
                    Num(stiffness)
                ),
            ));
        }
    }
    let Some(resolution) = noise.map(|n| n.resolution) else {
        return Ok(());
    };
    if LEAVES_PER_STEP * resolution > dt * (1.0 + 1e-9) {
        return Err(ConfigError::at(
            "integrator.dt",
            format!(
                "integrator.dt = {} spans fewer than {LEAVES_PER_STEP} intervals of scenario.noise_resolution = {}: the Brownian path is linear inside them and the step's increment would miss up to {:.0} % of its variance; lower scenario.noise_resolution to dt/{LEAVES_PER_STEP} or below",
                Num(dt),
                Num(resolution),
                50.0 * resolution / dt
            ),
        ));
    }
    Ok(())
}

/// Resolves `[integrator]` for a swarm of `n` sheep under `model` over `t_max` (module doc of
/// [`crate::integrate::auto`]): `auto` chooses on the attraction's stiffness m_a·N; an
/// explicit method whose stability limit alone needs more steps than the default step limit
/// is refused unless `integrator.force`. Under `noise` only an SDE method is accepted (auto
/// picks one).
pub(super) fn resolve_integrator(
    spec: &ExperimentSpec,
    n: usize,
    model: &ModelParams,
    t_max: f64,
    chattering: bool,
    noise: Option<&Noise>,
) -> Result<Resolved, ConfigError> {
    let i = &spec.integrator;
    let stiffness = crate::model::conditions::stiffness(model, n);
    let (method, choice) = match i.method {
        MethodChoice::Given(m) => (m, None),
        MethodChoice::Auto => {
            let c = auto::choose(&auto::Facts {
                stiffness,
                stiffness_name: "m_a·N",
                rtol: i.rtol,
                chattering,
                noisy: noise.is_some(),
            });
            (c.method, Some(c))
        }
    };
    if let Some(n) = noise.filter(|_| !method.is_stochastic()) {
        let (key, sigma) = n.key();
        return Err(ConfigError::at(
            "integrator.method",
            format!(
                "integrator.method = \"{method}\" integrates ODEs only and {key} = {} adds noise: use an SDE method ({}) or \"auto\"",
                Num(sigma),
                crate::integrate::Method::stochastic_names()
            ),
        ));
    }
    let integrator = if method.is_fixed_step() {
        let dt = positive("integrator.dt", i.dt)?;
        if method.is_stochastic() {
            check_sde_step(method, dt, stiffness, noise)?;
        }
        method.at(dt, 0.0)
    } else {
        let o = AdaptiveOptions {
            rtol: positive("integrator.rtol", i.rtol)?,
            atol: positive("integrator.atol", i.atol)?,
            h_max: non_negative("integrator.h_max", i.h_max)?,
            stiffness_check: i.stiffness_check,
        };
        method
            .adaptive(o)
            .expect("a method that is not fixed-step is adaptive")
    };
    let max_steps = match i.max_steps {
        Some(m) => Some(m).filter(|&m| m > 0),
        None if integrator.is_adaptive() => Some(DEFAULT_MAX_STEPS_ADAPTIVE),
        None => None,
    };
    // Against the default limit only: a limit given explicitly says the user means it (a run
    // that ends there, exit 3, is what they asked for).
    if let (Some((what, steps)), Some(limit), None) = (
        stability_cost(&integrator, stiffness, t_max),
        max_steps,
        i.max_steps,
    ) {
        if steps > limit as f64 && !i.force {
            return err(format!(
                "{what}, more than integrator.max_steps = {limit}: use integrator.method = \
                 \"rkc\" or \"bdf\" (or \"auto\"), or set integrator.force = true to run it \
                 anyway"
            ));
        }
    }
    Ok(Resolved {
        integrator,
        choice,
        max_steps,
    })
}
