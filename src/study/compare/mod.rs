//! Integrator comparison (a work-precision study): one experiment under a grid of methods,
//! settings and shepherd dynamics, on one or several placements, every cell measured against a
//! reference computed outside the grid.
//!
//! - The reference is the most accurate method (DOP853) at a tolerance 1000× tighter than the
//!   grid's tightest, with ideal-sliding dynamics where the law slides; a second run 10×
//!   tighter still estimates the reference's own error, and cells within 10× of it are "at
//!   reference accuracy" (kept in the tables, left out of order fits).
//! - Errors are taken on the common output grid k·Δt in several norms: the full state at the
//!   last common time (`end`), its maximum over the grid (`max`) and its RMS over the grid and
//!   the components (`rms`); |x_T| at the end and over the grid; the stop time.
//! - Timings are a benchmark's: a warm-up run (whose trace gives the errors), then repeats until
//!   0.2 s of runs or 5 repeats; the minimum is drawn.
//! - With several placements (`--seeds`), each cell is reduced to its median and its spread
//!   (min–max) over them; the per-placement rows are kept in `results-by-seed.csv`.
//! - Slopes are reported only where they mean something, and a recommendation names the
//!   cheapest cell that reaches each accuracy band.

use std::path::{Path, PathBuf};

use serde::Serialize;

mod report;

pub use report::{table, Recommendation};

use super::ensemble::Ensemble;
use super::stats::{quantile, VRises};
use crate::config::{ConfigError, DynamicsChoice, Experiment, DEFAULT_SLIDING_TOL};
use crate::error::Error;
use crate::integrate::{IntegratorSpec, Method, SolverStats};
use crate::names::named_enum;
use crate::observe::{Observer, SampleKind, Trace};
use crate::plot::PALETTE;
use crate::problem::ShepherdDynamics;
use crate::record::{
    check_dir, close, open_stream, overlay_layout, Bounds, FolderLock, Partial, RrdRecorder,
    RrdSink,
};
use crate::run::{simulate, Limits, StopReason, Summary};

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
    /// Methods to compare.
    pub methods: Vec<Method>,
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

/// The command line's defaults: every method, four steps, three tolerances, atol = tol/100,
/// the experiment's dynamics, the default reference.
impl Default for CompareGrid {
    fn default() -> Self {
        CompareGrid {
            methods: Method::ALL.to_vec(),
            dts: vec![1e-3, 5e-4, 2.5e-4, 1.25e-4],
            tols: vec![1e-4, 1e-6, 1e-8],
            atol_factor: 1e-2,
            dynamics: Vec::new(),
            reference: None,
        }
    }
}

impl CompareGrid {
    /// The grid points and the reference, checked against the experiment.
    pub fn points(
        &self,
        exp: &Experiment,
    ) -> Result<(Vec<GridPoint>, Option<Reference>), ConfigError> {
        let positive =
            |name: &str, v: &[f64]| match v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                Some(x) => Err(ConfigError::new(format!(
                    "--{name}: {x} is not a positive number"
                ))),
                None => Ok(()),
            };
        positive("dts", &self.dts)?;
        // A fixed step that `shepherd run` would refuse (more than MAX_FIXED_STEPS to t_max
        // without an explicit step limit) is refused here before any cell runs, not found
        // at the step limit after minutes.
        let fixed = self.methods.iter().any(|m| m.is_fixed_step());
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
            for m in &self.methods {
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
        Ok((grid, reference))
    }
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

named_enum! {
    /// The error norm a comparison draws and fits.
    pub enum Norm("norm") {
        /// The full state's max-norm error at the last common output time.
        End = "end",
        /// Its maximum over the common output grid.
        Max = "max",
        /// The RMS over the common output grid and the state's components.
        Rms = "rms",
    }
}

/// How many timed repeats follow the warm-up run of a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Repeats {
    /// Until the repeats add up to 0.2 s of wall time, or five of them.
    Auto,
    /// Exactly this many (at least one).
    Fixed(u32),
}

impl Repeats {
    /// From `--repeats`: none for automatic, else at least one.
    pub fn from_flag(n: Option<i64>) -> Result<Repeats, ConfigError> {
        match n {
            None => Ok(Repeats::Auto),
            Some(n) if n >= 1 => Ok(Repeats::Fixed(n.min(i64::from(u32::MAX)) as u32)),
            Some(n) => Err(ConfigError::new(format!(
                "--repeats {n}: give at least 1 timed repeat"
            ))),
        }
    }
}

/// Wall time the automatic repeats of a cell add up to at least (unless five come first).
const TIMED_SECONDS: f64 = 0.2;
/// Most automatic repeats of a cell.
const MAX_REPEATS: usize = 5;
/// A cell whose error is within this factor of the reference's is "at reference accuracy".
const AT_REFERENCE: f64 = 10.0;
/// The default reference is this much tighter than the grid's tightest tolerance (the issue's
/// "at least 100×": the C⁰ force laws keep an adaptive method's global error well above its
/// tolerance, so 100× leaves the reference's own error too close to the grid's) …
const REFERENCE_TIGHTER: f64 = 1000.0;
/// … and its own error is estimated by a run this much tighter still.
const CHECK_TIGHTER: f64 = 10.0;
/// Tolerances below this are not asked of DOP853 (rounding dominates).
const TIGHTEST_TOL: f64 = 1e-14;
/// The accuracy bands of the recommendation.
pub const BANDS: [f64; 5] = [1e-2, 1e-4, 1e-6, 1e-8, 1e-10];

/// Settings of a comparison.
pub struct CompareOptions {
    /// The grid.
    pub grid: Vec<GridPoint>,
    /// The reference (method, dynamics); DOP853 1000× tighter than the grid if `None`.
    pub reference: Option<Reference>,
    /// Placement seeds; empty: the experiment's own placement.
    pub seeds: Vec<u64>,
    /// Timed repeats after each cell's warm-up run.
    pub repeats: Repeats,
    /// The norm drawn and fitted.
    pub norm: Norm,
    /// Wall-time bound per run.
    pub max_wall: Option<f64>,
    /// Output folder.
    pub out: PathBuf,
    /// Write `compare.rrd` (the first placement's runs).
    pub rrd: bool,
    /// Show a progress bar.
    pub progress: bool,
}

impl CompareOptions {
    /// The line a comparison starts with (after [`CompareOptions::check`] of its input).
    pub fn banner(&self, exp: &Experiment, jobs: usize) -> Result<String, Error> {
        let placements = self.check(exp)?.len();
        Ok(format!(
            "shepherd compare {}: N = {}, {} cells + reference and its check, on {placements} \
             placement{}, {jobs} threads",
            exp.name,
            exp.n_sheep(),
            self.grid.len(),
            if placements == 1 { "" } else { "s" },
        ))
    }

    /// Refuses what cannot be run before anything is run or written: an empty grid, a bad
    /// bound or repeat count, placements for a file-read swarm, an output path that is not a
    /// folder. Returns the placements.
    pub fn check(&self, exp: &Experiment) -> Result<Vec<Option<u64>>, Error> {
        if self.grid.is_empty() {
            return Err(ConfigError::new("the comparison grid is empty").into());
        }
        if let Some(w) = self.max_wall.filter(|w| !(w.is_finite() && *w > 0.0)) {
            return Err(
                ConfigError::new(format!("--max-wall: {w} is not a positive number")).into(),
            );
        }
        if self.repeats == Repeats::Fixed(0) {
            return Err(ConfigError::new("--repeats must be at least 1").into());
        }
        check_dir(&self.out)?;
        let seeds: Vec<Option<u64>> = if self.seeds.is_empty() {
            vec![exp.seed()]
        } else if exp.seed().is_none() {
            return Err(ConfigError::new(
                "--seeds needs a random placement (this experiment reads its sheep from a CSV file)"
            )
            .into());
        } else {
            self.seeds.iter().map(|&s| Some(s)).collect()
        };
        Ok(seeds)
    }
}

/// Errors of one run against the reference on the common output grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Errors {
    /// Max-norm full-state error at the last common grid time.
    pub state_end: f64,
    /// Its maximum over the common grid.
    pub state_max: f64,
    /// RMS over the common grid and the components.
    pub state_rms: f64,
    /// |x_T − x_T,ref| at the last common grid time.
    pub x_t_end: f64,
    /// Its maximum over the common grid.
    pub x_t_max: f64,
    /// |t_end − t_end,ref|.
    pub t_end: f64,
}

impl Errors {
    /// The error in `norm`.
    pub fn get(&self, norm: Norm) -> f64 {
        match norm {
            Norm::End => self.state_end,
            Norm::Max => self.state_max,
            Norm::Rms => self.state_rms,
        }
    }

    fn map(rows: &[&Errors], f: impl Fn(&[f64]) -> f64) -> Errors {
        let col = |g: fn(&Errors) -> f64| f(&rows.iter().map(|e| g(e)).collect::<Vec<_>>());
        Errors {
            state_end: col(|e| e.state_end),
            state_max: col(|e| e.state_max),
            state_rms: col(|e| e.state_rms),
            x_t_end: col(|e| e.x_t_end),
            x_t_max: col(|e| e.x_t_max),
            t_end: col(|e| e.t_end),
        }
    }
}

/// One cell on one placement (one row of `results-by-seed.csv`).
#[derive(Debug, Clone)]
pub struct SeedRow {
    /// The cell's label.
    pub label: String,
    /// The placement.
    pub seed: Option<u64>,
    /// The warm-up run's summary.
    pub summary: Summary,
    /// Its errors against this placement's reference.
    pub errors: Errors,
    /// The method's counts.
    pub stats: SolverStats,
    /// Wall seconds of the timed repeats (the warm-up's alone if it did not complete).
    pub walls: Vec<f64>,
    /// Sample intervals in which V rose.
    pub v_rises: VRises,
    /// This placement's reference error (its check against it, drawn norm).
    pub reference_error: f64,
}

impl SeedRow {
    /// The fastest timed run.
    pub fn wall_min(&self) -> f64 {
        self.walls.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// A cell reduced over the placements (one row of `results.csv`).
#[derive(Debug, Clone)]
pub struct Cell {
    /// The grid point.
    pub point: GridPoint,
    /// Placements run.
    pub seeds: usize,
    /// Stop reasons: `t_max` when all placements stopped alike, else counted:
    /// `t_max×4 wall_limit×1`.
    pub stops: String,
    /// Runs that failed numerically or did not finish (wall limit).
    pub failures: usize,
    /// Median errors over the placements that finished (NaN if none did).
    pub errors: Errors,
    /// Least and greatest error (drawn norm) over the placements.
    pub spread: (f64, f64),
    /// Median RHS evaluations, accepted and rejected steps.
    pub rhs_evals: f64,
    /// Median accepted steps.
    pub steps_accepted: f64,
    /// Median rejected steps.
    pub steps_rejected: f64,
    /// Median Jacobian evaluations, LU factorisations, stages and ρ estimates, where counted.
    pub counts: [Option<f64>; 4],
    /// Median over the placements of the fastest timed run.
    pub wall_min: f64,
    /// Least and greatest of those minima.
    pub wall_spread: (f64, f64),
    /// Median over the placements of the median timed run.
    pub wall_median: f64,
    /// Timed repeats per placement (the least).
    pub repeats: usize,
    /// Error within 10× of the reference's own.
    pub at_reference: bool,
    /// Smallest pair distance over the placements.
    pub min_pair_distance: f64,
    /// Sample intervals in which V rose, summed.
    pub v_rises: VRises,
    /// The per-placement rows.
    pub rows: Vec<SeedRow>,
}

/// What a slope of a method's error is, where it means something.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Slope {
    /// Against dt (fixed-step methods): the observed order.
    Order(f64),
    /// Against the tolerance: 1 when the error follows it.
    Tolerance(f64),
    /// Against RHS evaluations, where the cost spans at least 2×: minus the order per unit work.
    Work(f64),
    /// The cost does not follow the tolerance: RHS calls span less than 2× (this factor).
    StabilityLimited(f64),
}

/// The slopes of one (method, dynamics).
#[derive(Debug, Clone, Serialize)]
pub struct Slopes {
    /// Method.
    pub method: Method,
    /// Dynamics.
    pub dynamics: String,
    /// What could be said.
    pub slopes: Vec<Slope>,
}

/// The reference of a comparison and its estimated error.
#[derive(Debug, Clone)]
pub struct ReferenceInfo {
    /// The reference, described (`dop853 rtol=1e-12 atol=1e-14 (ideal_sliding)`).
    pub describe: String,
    /// The run that estimates its error.
    pub check: String,
    /// Its estimated error (drawn norm; the median over placements).
    pub error: f64,
    /// The least and greatest over the placements.
    pub error_spread: (f64, f64),
}

/// A finished comparison.
#[derive(Debug)]
pub struct Comparison {
    /// The reference's description.
    pub reference: String,
    /// The reference, its check and its estimated error.
    pub reference_info: ReferenceInfo,
    /// The norm drawn and fitted.
    pub norm: Norm,
    /// The placements.
    pub seeds: Vec<Option<u64>>,
    /// The cells, in grid order.
    pub cells: Vec<Cell>,
    /// Slopes per (method, dynamics).
    pub slopes: Vec<Slopes>,
    /// The cheapest cell per accuracy band.
    pub recommendations: Vec<Recommendation>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// What one task of the ensemble runs.
#[derive(Debug, Clone)]
enum Job {
    Reference,
    Check,
    Point(usize),
}

/// A run measured: its trace (for errors), summary, counts and timed repeats.
struct Measured {
    summary: Summary,
    trace: Trace,
    stats: SolverStats,
    walls: Vec<f64>,
}

/// Runs `spec` on `problem`: a warm-up run with a trace (and the recording, if any), then the
/// timed repeats, each with a fresh integrator and no observer.
fn measure(
    problem: &crate::Problem,
    spec: &IntegratorSpec,
    limits: &Limits,
    repeats: Repeats,
    recorder: Option<RrdRecorder>,
) -> Result<Option<Measured>, Error> {
    let dim = problem.layout().len();
    let mut trace = Trace::with_states();
    let mut integrator = spec.build(dim);
    let summary = {
        let mut obs: Vec<Box<dyn Observer + '_>> = vec![Box::new(&mut trace)];
        if let Some(r) = recorder {
            obs.push(Box::new(r));
        }
        simulate(problem, integrator.as_mut(), &mut obs, limits)?
    };
    if summary.stop_reason == StopReason::Interrupted {
        return Ok(None);
    }
    let stats = integrator.stats();
    let mut walls = Vec::new();
    if summary.stop_reason.is_complete() {
        loop {
            let mut integrator = spec.build(dim);
            let s = simulate(problem, integrator.as_mut(), &mut (), limits)?;
            if s.stop_reason == StopReason::Interrupted {
                return Ok(None);
            }
            walls.push(s.wall_s);
            let done = match repeats {
                Repeats::Fixed(n) => walls.len() >= n.max(1) as usize,
                Repeats::Auto => {
                    walls.iter().sum::<f64>() >= TIMED_SECONDS || walls.len() >= MAX_REPEATS
                }
            };
            if done {
                break;
            }
        }
    } else {
        walls.push(summary.wall_s);
    }
    Ok(Some(Measured {
        summary,
        trace,
        stats,
        walls,
    }))
}

/// (t, sample index) of a trace's output-grid samples.
fn grid_samples(t: &Trace) -> Vec<(f64, usize)> {
    t.samples
        .iter()
        .enumerate()
        .filter(|(_, s)| s.kind == SampleKind::Grid)
        .map(|(i, s)| (s.t, i))
        .collect()
}

/// Errors of `run` against `reference` on their common output grid; a run that became NaN
/// counts as infinitely wrong, and one that did not finish (a wall limit, a numerical failure)
/// has no error (NaN): its common grid would be only the part it covered.
fn errors(n: usize, target: usize, run: &Measured, reference: &Measured) -> Errors {
    if !run.summary.stop_reason.is_complete() {
        return Errors {
            state_end: f64::NAN,
            state_max: f64::NAN,
            state_rms: f64::NAN,
            x_t_end: f64::NAN,
            x_t_max: f64::NAN,
            t_end: f64::NAN,
        };
    }
    let b = grid_samples(&reference.trace);
    let mut e = Errors {
        state_end: f64::NAN,
        state_max: 0.0,
        state_rms: f64::NAN,
        x_t_end: f64::NAN,
        x_t_max: 0.0,
        t_end: (run.summary.t_end - reference.summary.t_end).abs(),
    };
    let (mut sq, mut count) = (0.0, 0usize);
    let mut j = 0;
    for (t, i) in grid_samples(&run.trace) {
        while j < b.len() && b[j].0 < t {
            j += 1;
        }
        if j >= b.len() || b[j].0 != t {
            continue;
        }
        let (ya, yb) = (&run.trace.states[i], &reference.trace.states[b[j].1]);
        let nan_inf = |v: f64| if v.is_nan() { f64::INFINITY } else { v };
        let se = ya
            .iter()
            .zip(yb.iter())
            .map(|(p, q)| nan_inf((p - q).abs()))
            .fold(0.0, f64::max);
        for (p, q) in ya.iter().zip(yb.iter()) {
            sq += nan_inf((p - q).powi(2));
        }
        count += ya.len();
        let xe = nan_inf((ya[target] - yb[target]).hypot(ya[n + target] - yb[n + target]));
        e.x_t_max = e.x_t_max.max(xe);
        e.state_max = e.state_max.max(se);
        e.x_t_end = xe;
        e.state_end = se;
    }
    if count > 0 {
        e.state_rms = (sq / count as f64).sqrt();
    }
    e
}

/// The reference and the run that checks it: the one asked for, or DOP853 1000× tighter than
/// the grid's tightest tolerance (with ideal sliding where the law slides); the check is the
/// same method 10× tighter (half the step for a fixed-step reference).
fn references(exp: &Experiment, opts: &CompareOptions) -> (GridPoint, GridPoint) {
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

/// Runs the comparison on `ensemble` and writes `results.csv`, `results-by-seed.csv`,
/// `recommendation.csv`, the work-precision diagram and `compare.rrd`.
pub fn compare(
    exp: &Experiment,
    opts: &CompareOptions,
    ensemble: &Ensemble,
) -> Result<Comparison, Error> {
    let seeds = opts.check(exp)?;
    let experiments: Vec<Experiment> = seeds
        .iter()
        .map(|s| match s {
            Some(seed) if Some(*seed) != exp.seed() => exp.with(|sp| sp.scenario.seed = *seed),
            _ => Ok(exp.clone()),
        })
        .collect::<Result<_, _>>()?;
    let (reference, check) = references(exp, opts);
    let _lock = FolderLock::create(&opts.out, "compare")?;
    let overlay = if opts.rrd {
        Some(Overlay::open(exp, &opts.out)?)
    } else {
        None
    };
    let runs = Runs {
        experiments: &experiments,
        reference: &reference,
        check: &check,
        opts,
    };
    let done = match runs
        .measure_all(ensemble, overlay.as_ref())
        .and_then(|done| runs.require_references(&seeds, done))
    {
        Ok(done) => done,
        Err(e) => {
            if let Some(o) = overlay {
                o.discard();
            }
            return Err(e);
        }
    };
    let (cells, reference_errors) = runs.reduce(exp, &seeds, &done);
    let reference_error = quantile(&reference_errors, 0.5);
    let slopes = report::slopes(&cells, opts.norm);
    let recommendations = report::recommend(&cells, opts.norm, reference_error);
    let info = ReferenceInfo {
        describe: format!(
            "{} ({})",
            reference.spec.describe(),
            reference.dynamics.name()
        ),
        check: check.spec.describe(),
        error: reference_error,
        error_spread: (
            quantile(&reference_errors, 0.0),
            quantile(&reference_errors, 1.0),
        ),
    };
    let mut files = report::write(&opts.out, exp, &info, opts.norm, &cells, &recommendations)?;
    if let Some(o) = overlay {
        let labels: Vec<String> = std::iter::once(reference.label())
            .chain(opts.grid.iter().map(GridPoint::label))
            .collect();
        files.push(o.finish(&labels, &runs.first_placement_bounds(exp.n_sheep(), &done))?);
    }
    Ok(Comparison {
        reference: info.describe.clone(),
        reference_info: info,
        norm: opts.norm,
        seeds,
        cells,
        slopes,
        recommendations,
        files,
    })
}

/// `compare.rrd` while it is written: the partial file and the stream into it.
struct Overlay {
    file: Partial,
    stream: rerun::RecordingStream,
    name: String,
}

impl Overlay {
    fn open(exp: &Experiment, out: &Path) -> Result<Overlay, Error> {
        let file = Partial::create_held(&out.join("compare.rrd"))?.0;
        let name = format!("compare-{}", exp.name);
        let sink = RrdSink {
            file: Some(file.partial().to_path_buf()),
            viewer: None,
        };
        let stream = open_stream(&sink, &name, &name)?;
        let _ = stream.log_static(
            "experiment",
            &rerun::TextDocument::new(exp.to_commented_toml()),
        );
        Ok(Overlay { file, stream, name })
    }

    /// A recorder of one run under `runs/<label>/`, drawn in its method's colour.
    fn recorder(&self, g: &GridPoint) -> RrdRecorder {
        RrdRecorder::new(
            self.stream.clone(),
            format!("runs/{}/", g.label()),
            String::new(),
            false,
        )
        .in_overlay(g.label(), method_color(g.spec.method()))
    }

    fn discard(self) {
        self.stream.disconnect();
        self.file.discard();
    }

    /// Sends the layout (the runs `labels`, framed to `bounds`) and publishes the file.
    fn finish(self, labels: &[String], bounds: &Bounds) -> Result<PathBuf, Error> {
        overlay_layout(&self.name, labels, bounds).send(&self.stream)?;
        close(&self.stream, &self.file)?;
        Ok(self.file.path().to_path_buf())
    }
}

/// The runs of a comparison: for each placement k, the reference, its check and every grid
/// point, at indices k·(grid + 2) + {0, 1, 2 + i}.
struct Runs<'a> {
    experiments: &'a [Experiment],
    reference: &'a GridPoint,
    check: &'a GridPoint,
    opts: &'a CompareOptions,
}

impl Runs<'_> {
    fn per_seed(&self) -> usize {
        self.opts.grid.len() + 2
    }

    fn point(&self, job: &Job) -> &GridPoint {
        match job {
            Job::Reference => self.reference,
            Job::Check => self.check,
            Job::Point(i) => &self.opts.grid[*i],
        }
    }

    /// Every run on the ensemble, in task order; the first placement's runs (not the check,
    /// which would only repeat the reference) also go to the overlay.
    fn measure_all(
        &self,
        ensemble: &Ensemble,
        overlay: Option<&Overlay>,
    ) -> Result<Vec<Measured>, Error> {
        let tasks: Vec<(usize, Job)> = (0..self.experiments.len())
            .flat_map(|k| {
                [(k, Job::Reference), (k, Job::Check)]
                    .into_iter()
                    .chain((0..self.opts.grid.len()).map(move |i| (k, Job::Point(i))))
            })
            .collect();
        let ensemble = ensemble.clone().with_max_wall(self.opts.max_wall);
        let mut done: Vec<Option<Measured>> = (0..tasks.len()).map(|_| None).collect();
        let ran = ensemble.run(
            &tasks,
            |_| 0.0,
            |(k, job), limits| {
                let e = &self.experiments[*k];
                let g = self.point(job);
                let mut problem = e.problem()?;
                problem.dynamics = g.dynamics;
                let limits = e.limits_within(limits);
                let recorder = overlay
                    .filter(|_| *k == 0 && !matches!(job, Job::Check))
                    .map(|o| o.recorder(g));
                measure(&problem, &g.spec, &limits, self.opts.repeats, recorder)
            },
            |i, m| {
                done[i] = Some(m?);
                let (k, job) = &tasks[i];
                let seed = self.experiments[*k].seed();
                Ok(format!(
                    "{} (seed {})",
                    self.point(job).label(),
                    seed.map_or("–".into(), |s| s.to_string())
                ))
            },
        )?;
        if ran.interrupted || done.iter().any(Option::is_none) {
            return Err(Error::Interrupted("interrupted; nothing written".into()));
        }
        Ok(done.into_iter().flatten().collect())
    }

    /// The references must have covered what the cells are measured on.
    fn require_references(
        &self,
        seeds: &[Option<u64>],
        done: Vec<Measured>,
    ) -> Result<Vec<Measured>, Error> {
        for (k, seed) in seeds.iter().enumerate() {
            let r = &done[k * self.per_seed()].summary;
            if !r.stop_reason.is_complete() || r.failure.is_some() {
                return Err(Error::study(format!(
                    "the reference run ({}, {}{}) stopped at t = {} ({}){}: there is nothing to \
                     measure errors against; give a --reference that can finish, or a larger --max-wall",
                    self.reference.spec.describe(),
                    self.reference.dynamics.name(),
                    seed.map(|s| format!(", seed {s}")).unwrap_or_default(),
                    r.t_end,
                    r.stop_reason.as_str(),
                    r.failure
                        .as_deref()
                        .map(|f| format!(": {f}"))
                        .unwrap_or_default()
                )));
            }
        }
        Ok(done)
    }

    /// The cells (each grid point's placements against their references) and each
    /// placement's reference error (its reference against the check; NaN if the check did not
    /// finish).
    fn reduce(
        &self,
        exp: &Experiment,
        seeds: &[Option<u64>],
        done: &[Measured],
    ) -> (Vec<Cell>, Vec<f64>) {
        let (n, target, norm, per_seed) =
            (exp.n_sheep(), exp.target, self.opts.norm, self.per_seed());
        let reference_errors: Vec<f64> = (0..seeds.len())
            .map(|k| {
                let (r, c) = (&done[k * per_seed], &done[k * per_seed + 1]);
                if c.summary.stop_reason.is_complete() {
                    errors(n, target, c, r).get(norm)
                } else {
                    f64::NAN
                }
            })
            .collect();
        let reference_error = quantile(&reference_errors, 0.5);
        let cells = self
            .opts
            .grid
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let rows: Vec<SeedRow> = (0..seeds.len())
                    .map(|k| {
                        let m = &done[k * per_seed + 2 + i];
                        SeedRow {
                            label: g.label(),
                            seed: seeds[k],
                            summary: m.summary.clone(),
                            errors: errors(n, target, m, &done[k * per_seed]),
                            stats: m.stats,
                            walls: m.walls.clone(),
                            v_rises: VRises::of(&m.trace.samples),
                            reference_error: reference_errors[k],
                        }
                    })
                    .collect();
                cell(g.clone(), rows, norm, reference_error)
            })
            .collect();
        (cells, reference_errors)
    }

    /// Where the first placement's recorded runs went (the reference and every grid point):
    /// the overlay is framed to it.
    fn first_placement_bounds(&self, n: usize, done: &[Measured]) -> Bounds {
        let mut bounds = Bounds::default();
        for k in (0..self.per_seed()).filter(|&k| k != 1) {
            for st in &done[k].trace.states {
                for i in 0..n {
                    bounds.include([st[i], st[n + i]]);
                }
                bounds.include([st[2 * n], st[2 * n + 1]]);
            }
        }
        bounds
    }
}

/// A cell's rows reduced: medians and spreads over the placements.
fn cell(point: GridPoint, rows: Vec<SeedRow>, norm: Norm, reference_error: f64) -> Cell {
    let median = |v: Vec<f64>| quantile(&v, 0.5);
    let lo_hi = |v: &[f64]| (quantile(v, 0.0), quantile(v, 1.0));
    let errs: Vec<&Errors> = rows.iter().map(|r| &r.errors).collect();
    let errors = Errors::map(&errs, |v| quantile(v, 0.5));
    let drawn: Vec<f64> = rows.iter().map(|r| r.errors.get(norm)).collect();
    let mins: Vec<f64> = rows.iter().map(SeedRow::wall_min).collect();
    let count = |f: fn(&SolverStats) -> Option<u64>| {
        let v: Vec<f64> = rows
            .iter()
            .filter_map(|r| f(&r.stats))
            .map(|c| c as f64)
            .collect();
        (!v.is_empty()).then(|| quantile(&v, 0.5))
    };
    let mut stops: Vec<(String, usize)> = Vec::new();
    for r in &rows {
        let s = r.summary.stop_reason.as_str().to_string();
        match stops.iter_mut().find(|(x, _)| *x == s) {
            Some((_, c)) => *c += 1,
            None => stops.push((s, 1)),
        }
    }
    let stops = if stops.len() == 1 {
        stops[0].0.clone()
    } else {
        stops
            .iter()
            .map(|(s, c)| format!("{s}×{c}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let error = errors.get(norm);
    let failures = rows
        .iter()
        .filter(|r| !r.summary.stop_reason.is_complete())
        .count();
    let mut v_rises = VRises::default();
    for r in &rows {
        v_rises.sliding += r.v_rises.sliding;
        v_rises.sliding_intervals += r.v_rises.sliding_intervals;
        v_rises.raw += r.v_rises.raw;
        v_rises.raw_intervals += r.v_rises.raw_intervals;
    }
    Cell {
        seeds: rows.len(),
        stops,
        failures,
        errors,
        spread: lo_hi(&drawn),
        rhs_evals: median(
            rows.iter()
                .map(|r| r.summary.stats.rhs_evals as f64)
                .collect(),
        ),
        steps_accepted: median(
            rows.iter()
                .map(|r| r.summary.stats.steps_accepted as f64)
                .collect(),
        ),
        steps_rejected: median(
            rows.iter()
                .map(|r| r.summary.stats.steps_rejected as f64)
                .collect(),
        ),
        counts: [
            count(|s| s.jacobian_evals),
            count(|s| s.lu_factorisations),
            count(|s| s.stages),
            count(|s| s.rho_estimates),
        ],
        wall_min: quantile(&mins, 0.5),
        wall_spread: lo_hi(&mins),
        wall_median: median(rows.iter().map(|r| quantile(&r.walls, 0.5)).collect()),
        repeats: rows.iter().map(|r| r.walls.len()).min().unwrap_or(0),
        at_reference: failures == 0 && error.is_finite() && error <= AT_REFERENCE * reference_error,
        min_pair_distance: rows
            .iter()
            .map(|r| r.summary.min_pair_distance)
            .fold(f64::INFINITY, f64::min),
        v_rises,
        point,
        rows,
    }
}

/// One colour per method, the same in the diagrams and in `compare.rrd`.
pub fn method_color(m: Method) -> [u8; 3] {
    let c = Method::ALL.iter().position(|n| *n == m).unwrap_or(0);
    PALETTE[c % PALETTE.len()]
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
            (a..=b).collect()
        }
        None => s.split(',').map(num).collect::<Result<_, _>>()?,
    };
    if seeds.is_empty() {
        return Err(bad("no seeds"));
    }
    Ok(seeds)
}
