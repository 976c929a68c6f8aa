//! What a comparison compares: the grid of (method, setting, dynamics) points asked for on
//! the command line, and the reference outside it with the run that checks the reference.

use serde::Serialize;

use super::CompareOptions;
use crate::config::{ConfigError, DynamicsChoice, Experiment, DEFAULT_SLIDING_TOL};
use crate::integrate::auto::Choice;
use crate::integrate::{IntegratorSpec, Method, MethodChoice};
use crate::problem::ShepherdDynamics;

/// The default reference is this much tighter than the grid's tightest tolerance (the issue's
/// "at least 100×": the C⁰ force laws keep an adaptive method's global error well above its
/// tolerance, so 100× leaves the reference's own error too close to the grid's) …
const REFERENCE_TIGHTER: f64 = 1000.0;
/// … and its own error is estimated by a run this much tighter still.
const CHECK_TIGHTER: f64 = 10.0;
/// Tolerances below this are not asked of DOP853 (rounding dominates).
const TIGHTEST_TOL: f64 = 1e-14;

/// One point of the grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GridPoint {
    /// Method and settings.
    pub spec: IntegratorSpec,
    /// Shepherd dynamics.
    pub dynamics: ShepherdDynamics,
    /// The setting that varies: dt for fixed-step methods, tol for adaptive ones.
    pub setting: f64,
}

impl GridPoint {
    /// `<method>-<dynamics>-<setting>`, used for entity paths and table rows.
    pub fn label(&self) -> String {
        format!(
            "{}-{}-{:e}",
            self.spec.name(),
            self.dynamics.name(),
            self.setting
        )
    }
}

/// The reference run: a method at its setting, and the dynamics it integrates.
pub type Reference = (IntegratorSpec, ShepherdDynamics);

/// A comparison as asked for on the command line: methods, their settings, the dynamics.
#[derive(Debug, Clone)]
pub struct CompareGrid {
    /// Methods to compare; `auto` stands for the method `integrator.method = "auto"` picks
    /// for the experiment ([`CompareGrid::methods`]).
    pub methods: Vec<MethodChoice>,
    /// Steps of the fixed-step methods.
    pub dts: Vec<f64>,
    /// Tolerances of the adaptive methods (rtol; atol = tol·`atol_factor`).
    pub tols: Vec<f64>,
    /// atol = tol × this.
    pub atol_factor: f64,
    /// Dynamics to compare; empty: the experiment's.
    pub dynamics: Vec<DynamicsChoice>,
    /// The reference as `method:setting`; default: DOP853 1000× tighter than the grid.
    pub reference: Option<String>,
}

/// The command line's defaults: every ODE method (an SDE method without noise is its ODE
/// counterpart: euler_maruyama is euler), four steps, three tolerances, atol = tol/100,
/// the experiment's dynamics, the default reference.
impl Default for CompareGrid {
    fn default() -> Self {
        CompareGrid {
            methods: Method::ALL
                .iter()
                .filter(|m| !m.is_stochastic())
                .map(|&m| m.into())
                .collect(),
            dts: vec![1e-3, 5e-4, 2.5e-4, 1.25e-4],
            tols: vec![1e-4, 1e-6, 1e-8],
            atol_factor: 1e-2,
            dynamics: Vec::new(),
            reference: None,
        }
    }
}

impl CompareGrid {
    /// The methods compared on `exp`, each once, in the order given: `auto` is the method
    /// the automatic choice picks for it (the choice, with its reason, is returned too).
    pub fn methods(&self, exp: &Experiment) -> Result<(Vec<Method>, Option<Choice>), ConfigError> {
        if let Some(n) = exp.noise {
            return Err(ConfigError::at(
                "model.noise",
                format!(
                    "compare measures ODE methods against a reference on one deterministic run; this model has noise (σ = {}, σ_y = {}), whose strong and weak errors on shared Brownian paths compare does not measure yet: run euler_maruyama at several integrator.dt with the same scenario.noise_seed",
                    crate::error::Num(n.sigma),
                    crate::error::Num(n.sigma_shepherd)
                ),
            ));
        }
        let mut choice = None;
        let mut methods = Vec::with_capacity(self.methods.len());
        for m in &self.methods {
            let m = match m {
                MethodChoice::Given(m) => *m,
                MethodChoice::Auto => {
                    let auto = exp.with(|s| s.integrator.method = MethodChoice::Auto)?;
                    let c = auto
                        .method_choice
                        .expect("an experiment resolved with auto has its choice");
                    let m = c.method;
                    choice = Some(c);
                    m
                }
            };
            if !methods.contains(&m) {
                methods.push(m);
            }
        }
        Ok((methods, choice))
    }

    /// The grid points and the reference, checked against the experiment, with the
    /// automatic choice if `auto` was among the methods.
    pub fn points(&self, exp: &Experiment) -> Result<Points, ConfigError> {
        let positive =
            |name: &str, v: &[f64]| match v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                Some(x) => Err(ConfigError::new(format!(
                    "--{name}: {x} is not a positive number"
                ))),
                None => Ok(()),
            };
        positive("dts", &self.dts)?;
        let (methods, auto) = self.methods(exp)?;
        // A fixed step that `shepherd run` would refuse (more than MAX_FIXED_STEPS to t_max
        // without an explicit step limit) is refused here before any cell runs, not found
        // at the step limit after minutes.
        let fixed = methods.iter().any(|m| m.is_fixed_step());
        if let (true, Some(&dt)) = (fixed, self.dts.iter().min_by(|a, b| a.total_cmp(b))) {
            let steps = exp.t_max / dt;
            if steps > crate::config::MAX_FIXED_STEPS as f64
                && exp.spec.integrator.max_steps.is_none()
            {
                return Err(ConfigError::new(format!(
                    "--dts {dt:e} takes {steps:.1e} steps to run.t_max = {}, more than {:.0e}; \
                     raise it, or set integrator.max_steps to allow it",
                    exp.t_max,
                    crate::config::MAX_FIXED_STEPS as f64
                )));
            }
        }
        positive("tol", &self.tols)?;
        positive("atol-factor", &[self.atol_factor])?;
        let tol = match exp.dynamics {
            ShepherdDynamics::IdealSliding { tol } => tol,
            ShepherdDynamics::Raw => DEFAULT_SLIDING_TOL,
        };
        let dynamics: Vec<ShepherdDynamics> = if self.dynamics.is_empty() {
            vec![exp.dynamics]
        } else {
            self.dynamics
                .iter()
                .map(|d| match d {
                    DynamicsChoice::Auto => Ok(exp.dynamics),
                    DynamicsChoice::Raw => Ok(ShepherdDynamics::Raw),
                    DynamicsChoice::IdealSliding if exp.can_slide() => {
                        Ok(ShepherdDynamics::IdealSliding { tol })
                    }
                    DynamicsChoice::IdealSliding => Err(ConfigError::new(
                        "--dynamics ideal_sliding needs a sliding-mode controller (one with a sliding surface, like lyapunov) acting continuously (no controller.sample_period)",
                    )),
                })
                .collect::<Result<_, _>>()?
        };
        let mut grid = Vec::new();
        for d in &dynamics {
            for m in &methods {
                let settings = if m.is_fixed_step() {
                    &self.dts
                } else {
                    &self.tols
                };
                for &v in settings {
                    grid.push(GridPoint {
                        spec: m.at(v, self.atol_factor),
                        dynamics: *d,
                        setting: v,
                    });
                }
            }
        }
        let reference = match &self.reference {
            Some(r) => Some((
                parse_reference(r, self.atol_factor)?,
                // The exact (Filippov) solution where it is compared: raw runs converge to it.
                *dynamics
                    .iter()
                    .find(|d| d.name() == "ideal_sliding")
                    .unwrap_or(&dynamics[0]),
            )),
            None => None,
        };
        Ok(Points {
            grid,
            reference,
            auto,
        })
    }
}

/// What [`CompareGrid::points`] makes of a grid on one experiment.
#[derive(Debug, Clone)]
pub struct Points {
    /// The grid points, method by method, in the order given.
    pub grid: Vec<GridPoint>,
    /// The reference given, if any (else the comparison's default).
    pub reference: Option<Reference>,
    /// What `auto` picked, with its reason, if it was among the methods.
    pub auto: Option<Choice>,
}

/// `method:setting`, e.g. `dop853:1e-12`.
pub fn parse_reference(s: &str, atol_factor: f64) -> Result<IntegratorSpec, ConfigError> {
    let bad = |why: String| ConfigError::new(format!("--reference {s}: {why}"));
    let (m, v) = s
        .split_once(':')
        .ok_or_else(|| bad("expected method:setting, e.g. dop853:1e-12".into()))?;
    let v: f64 = v.parse().map_err(|_| bad(format!("{v} is not a number")))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(bad("the setting must be positive".into()));
    }
    let method: Method = m.parse().map_err(|e: ConfigError| bad(e.message))?;
    Ok(method.at(v, atol_factor))
}

/// The reference and the run that checks it: the one asked for, or DOP853 1000× tighter than
/// the grid's tightest tolerance (with ideal sliding where the law slides); the check is the
/// same method 10× tighter (half the step for a fixed-step reference).
pub(super) fn references(exp: &Experiment, opts: &CompareOptions) -> (GridPoint, GridPoint) {
    let (spec, dynamics) = match &opts.reference {
        Some((spec, d)) => (spec.clone(), *d),
        None => {
            let tightest = opts
                .grid
                .iter()
                .filter(|g| g.spec.is_adaptive())
                .map(|g| g.setting)
                .fold(1e-8, f64::min);
            let tol = round3((tightest / REFERENCE_TIGHTER).max(TIGHTEST_TOL * CHECK_TIGHTER));
            let dynamics = if exp.can_slide() {
                ShepherdDynamics::IdealSliding {
                    tol: exp.sliding_tol,
                }
            } else {
                ShepherdDynamics::Raw
            };
            (Method::Dop853.at(tol, 1e-2), dynamics)
        }
    };
    let check = match spec.adaptive() {
        Some(o) => spec.method().at(
            round3((o.rtol / CHECK_TIGHTER).max(TIGHTEST_TOL)),
            round3(o.atol / o.rtol),
        ),
        None => spec.method().at(spec.setting() / 2.0, 0.0),
    };
    let point = |spec: IntegratorSpec| GridPoint {
        setting: spec.setting(),
        spec,
        dynamics,
    };
    (point(spec), point(check))
}

/// `x` to three significant digits, so that derived tolerances print as they were meant
/// (1e-11, not 1.0000000000000001e-11).
fn round3(x: f64) -> f64 {
    format!("{x:.2e}").parse().unwrap_or(x)
}

/// Placements from `A..B` (inclusive) or a comma-separated list.
pub fn parse_seeds(s: &str) -> Result<Vec<u64>, ConfigError> {
    let bad = |why: &str| ConfigError::new(format!("--seeds {s}: {why}"));
    let num = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| bad(&format!("{t} is not a seed (an integer ≥ 0)")))
    };
    let seeds: Vec<u64> = match s.split_once("..") {
        Some((a, b)) => {
            let (a, b) = (num(a)?, num(b)?);
            if b < a {
                return Err(bad("the range is empty (A..B needs A ≤ B)"));
            }
            crate::study::check_runs(&format!("--seeds {s}"), (b - a).saturating_add(1))?;
            (a..=b).collect()
        }
        None => s.split(',').map(num).collect::<Result<_, _>>()?,
    };
    if seeds.is_empty() {
        return Err(bad("no seeds"));
    }
    Ok(seeds)
}
