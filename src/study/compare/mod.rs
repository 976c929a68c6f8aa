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

use std::path::PathBuf;

use serde::Serialize;

mod grid;
mod measure;
mod reduce;
mod report;

pub use grid::{parse_reference, parse_seeds, CompareGrid, GridPoint, Points, Reference};
pub use report::{recommendation, results, table, Recommendation};

use self::grid::references;
use self::measure::{Overlay, Runs};
use super::ensemble::Ensemble;
use super::v_rises::VRises;
use crate::config::{ConfigError, Experiment};
use crate::error::Error;
use crate::integrate::Method;
use crate::names::named_enum;
use crate::record::check_dir;
use crate::run::Summary;
use crate::stats::quantile;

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

/// A cell whose error is within this factor of the reference's is "at reference accuracy".
const AT_REFERENCE: f64 = 10.0;
/// The accuracy bands of the recommendation.
pub const BANDS: [f64; 5] = [1e-2, 1e-4, 1e-6, 1e-8, 1e-10];

/// The norm a comparison draws, fits and recommends on unless asked for another.
pub const DEFAULT_NORM: Norm = Norm::Max;

/// What a user asks of a comparison, as both skins take it (the command line's flags,
/// Python's keyword arguments): what is not given is the library's default. Made into the
/// comparison's options by [`CompareSettings::prepare`], the one assembly both call.
#[derive(Debug, Clone)]
pub struct CompareSettings {
    /// The grid (its `Default` is the command line's).
    pub grid: CompareGrid,
    /// Placement seeds as written: `1..5` or `3,7,11`; `None`: the experiment's own.
    pub seeds: Option<String>,
    /// Timed repeats after the warm-up (at least 1); `None`: until 0.2 s or five.
    pub repeats: Option<i64>,
    /// The norm drawn, fitted and recommended on.
    pub norm: Norm,
    /// Wall-time bound per run.
    pub max_wall: Option<f64>,
    /// Output folder; `None`: [`default_dir`].
    pub out: Option<PathBuf>,
    /// Write `compare.rrd`.
    pub rrd: bool,
}

impl Default for CompareSettings {
    fn default() -> Self {
        CompareSettings {
            grid: CompareGrid::default(),
            seeds: None,
            repeats: None,
            norm: DEFAULT_NORM,
            max_wall: None,
            out: None,
            rrd: true,
        }
    }
}

/// A comparison made ready to run: its options, and what both skins tell before it runs
/// (the command line on stderr, Python as `warnings.warn`): the method `auto` stands for.
pub struct Prepared {
    /// The comparison's options.
    pub options: CompareOptions,
    /// The lines to tell first.
    pub notes: Vec<String>,
}

impl CompareSettings {
    /// The comparison of `exp` these settings ask for, checked ([`CompareOptions::check`]).
    pub fn prepare(self, exp: &Experiment) -> Result<Prepared, Error> {
        let Points {
            grid,
            reference,
            auto,
        } = self.grid.points(exp)?;
        let options = CompareOptions {
            grid,
            reference,
            seeds: self
                .seeds
                .as_deref()
                .map(parse_seeds)
                .transpose()?
                .unwrap_or_default(),
            repeats: Repeats::from_flag(self.repeats)?,
            norm: self.norm,
            max_wall: self.max_wall,
            out: self.out.unwrap_or_else(|| default_dir(exp)),
            rrd: self.rrd,
        };
        options.check(exp)?;
        let notes = auto
            .map(|c| format!("--integrators auto is {}", c.describe()))
            .into_iter()
            .collect();
        Ok(Prepared { options, notes })
    }
}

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
}

impl CompareOptions {
    /// The line a comparison starts with (after [`CompareOptions::check`] of its input).
    pub fn banner(&self, exp: &Experiment, jobs: usize) -> Result<String, Error> {
        let placements = self.check(exp)?.len();
        // The threads that will work: no more than runs (the cells, the reference and its
        // check on each placement).
        let jobs = jobs.min((self.grid.len() + 2) * placements).max(1);
        Ok(format!(
            "shepherd compare {}: N = {}, {} cell{} + reference and its check, on {placements} \
             placement{}, {jobs} thread{}",
            exp.name,
            exp.n_sheep(),
            self.grid.len(),
            if self.grid.len() == 1 { "" } else { "s" },
            if placements == 1 { "" } else { "s" },
            if jobs == 1 { "" } else { "s" },
        ))
    }

    /// Refuses what cannot be run before anything is run or written: an empty grid, a bad
    /// bound or repeat count, placements for a file-read swarm, an output path that is not a
    /// folder or holds another kind of study. Returns the placements.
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
        crate::study::StudyKind::Comparison.check(&self.out)?;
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
    /// |x_T − x_T,ref| at the last common grid time: the largest over every target of a team.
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
    /// The warm-up run's summary (with the method's counts).
    pub summary: Summary,
    /// Its errors against this placement's reference.
    pub errors: Errors,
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
    /// Past its method's floor: its error, or that of a looser cell of its method, did not
    /// fall when the setting was tightened (halving dt, a smaller tolerance). Left out of the
    /// fits, as `at_reference` cells are.
    pub past_floor: bool,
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
    /// Against RHS evaluations, where the cost spans at least 2×: p in error ∝ work^(−p),
    /// minus the log-log slope (a rate of convergence in work, not a method's order).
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
    /// The task compared: N sheep, M shepherds, K targets (the errors are over all of them).
    pub task: Task,
    /// The cells, in grid order.
    pub cells: Vec<Cell>,
    /// Slopes per (method, dynamics).
    pub slopes: Vec<Slopes>,
    /// The cheapest cell per accuracy band.
    pub recommendations: Vec<Recommendation>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// The size of the task a comparison ran: its errors are over every sheep and shepherd (the
/// state) and every target (x_T).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Task {
    /// Sheep N.
    pub n_sheep: usize,
    /// Shepherds M.
    pub n_shepherds: usize,
    /// Targets K.
    pub n_targets: usize,
}

impl Task {
    /// The task of `exp`.
    pub fn of(exp: &Experiment) -> Task {
        Task {
            n_sheep: exp.n_sheep(),
            n_shepherds: exp.n_shepherds(),
            n_targets: exp.n_targets(),
        }
    }

    /// `20 sheep, 3 shepherds, 2 targets`.
    pub fn describe(&self) -> String {
        format!(
            "{} sheep, {}",
            self.n_sheep,
            crate::config::team::size_text(self.n_shepherds, self.n_targets)
        )
    }
}

/// The name of an experiment's comparison: its folder under the experiment's output folder
/// (`recordings/compare-fig1a`, where `--out` does not name another) and its recording.
pub fn study_name(exp: &Experiment) -> String {
    format!("compare-{}", exp.name)
}

/// The folder a comparison of `exp` writes into when none is given.
pub fn default_dir(exp: &Experiment) -> std::path::PathBuf {
    exp.out_dir.join(study_name(exp))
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
    let _lock = crate::study::StudyKind::Comparison.open(&opts.out, "compare")?;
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
    let placements = match runs
        .measure_all(&seeds, ensemble, overlay.as_ref())
        .and_then(|p| runs.require_references(&p).map(|_| p))
    {
        Ok(p) => p,
        Err(e) => {
            if let Some(o) = overlay {
                o.discard();
            }
            return Err(e);
        }
    };
    let (cells, reference_errors) = reduce::reduce(
        &opts.grid,
        exp.n_sheep(),
        &exp.team.targets.iter().map(|t| t.index).collect::<Vec<_>>(),
        opts.norm,
        &placements,
    );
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
        files.push(o.finish(&labels, &placements[0].bounds(exp.n_sheep()))?);
    }
    Ok(Comparison {
        reference: info.describe.clone(),
        reference_info: info,
        norm: opts.norm,
        seeds,
        task: Task::of(exp),
        cells,
        slopes,
        recommendations,
        files,
    })
}
