//! Integrator comparison (work-precision study): one experiment under a grid of methods,
//! settings and shepherd dynamics, every run measured against one reference run.
//!
//! All runs share the experiment's output grid k·Δt, so errors are taken at identical times:
//! at the last grid time both runs reach ("end") and as the maximum over the common grid.

use std::path::{Path, PathBuf};

use serde::Serialize;

use super::ensemble::Ensemble;
use super::stats::{log_slope, VRises};
use crate::config::{ConfigError, DynamicsChoice, Experiment, Law, DEFAULT_SLIDING_TOL};
use crate::error::Error;
use crate::integrate::{IntegratorSpec, Method};
use crate::observe::{Observer, SampleKind, Trace};
use crate::plot::{self, Curve, LinePlot, PALETTE};
use crate::problem::ShepherdDynamics;
use crate::record::{
    close, create_dir, open_stream, overlay_layout, write_atomic, Bounds, FolderLock, Partial,
    RrdRecorder, RrdSink,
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
    /// The reference as `method:setting`; default: the tightest adaptive grid point.
    pub reference: Option<String>,
}

impl CompareGrid {
    /// The grid points and the reference, checked against the experiment.
    pub fn points(
        &self,
        exp: &Experiment,
    ) -> Result<(Vec<GridPoint>, Option<Reference>), ConfigError> {
        let positive =
            |name: &str, v: &[f64]| match v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                Some(x) => Err(ConfigError(format!(
                    "--{name}: {x} is not a positive number"
                ))),
                None => Ok(()),
            };
        positive("dts", &self.dts)?;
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
                    DynamicsChoice::IdealSliding if exp.law == Law::Lyapunov => {
                        Ok(ShepherdDynamics::IdealSliding { tol })
                    }
                    DynamicsChoice::IdealSliding => Err(ConfigError(
                        "--dynamics ideal_sliding needs the lyapunov controller".into(),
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
    let bad = |why: String| ConfigError(format!("--reference {s}: {why}"));
    let (m, v) = s
        .split_once(':')
        .ok_or_else(|| bad("expected method:setting, e.g. dop853:1e-12".into()))?;
    let v: f64 = v.parse().map_err(|_| bad(format!("{v} is not a number")))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(bad("the setting must be positive".into()));
    }
    let method: Method = m.parse().map_err(|e: ConfigError| bad(e.0))?;
    Ok(method.at(v, atol_factor))
}

/// One run's measured results (one row of `results.csv`).
#[derive(Debug, Clone, Serialize)]
pub struct RunRow {
    /// Row label.
    pub label: String,
    /// Method.
    pub method: Method,
    /// Shepherd dynamics.
    pub dynamics: String,
    /// dt or tol.
    pub setting: f64,
    /// Stop reason.
    pub stop_reason: StopReason,
    /// Failure message, if any.
    pub failure: String,
    /// End time.
    pub t_end: f64,
    /// |t_end − t_end,ref|.
    pub t_end_error: f64,
    /// |x_T − x_T,ref| at the last common grid time.
    pub x_t_error_end: f64,
    /// max over the common grid of |x_T − x_T,ref|.
    pub x_t_error_max: f64,
    /// Max-norm full-state error at the last common grid time.
    pub state_error_end: f64,
    /// Max over the common grid of the max-norm full-state error.
    pub state_error_max: f64,
    /// RHS evaluations.
    pub rhs_evals: u64,
    /// Accepted steps.
    pub steps_accepted: u64,
    /// Rejected steps.
    pub steps_rejected: u64,
    /// Wall seconds.
    pub wall_s: f64,
    /// Smallest pair distance.
    pub min_pair_distance: f64,
    /// Whether the run ended in a collision.
    pub collision: bool,
    /// Sample intervals in which V rose, split by sliding or not.
    #[serde(skip)]
    pub v_rises: VRises,
    /// Whether this row is the reference.
    pub is_reference: bool,
}

/// What an observed slope is taken against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Against {
    /// The fixed step: the observed order.
    Dt,
    /// RHS evaluations: minus the order per unit work.
    RhsEvals,
    /// The tolerance: 1 when the error follows it.
    Tolerance,
}

impl Against {
    fn as_str(&self) -> &'static str {
        match self {
            Against::Dt => "dt",
            Against::RhsEvals => "RHS evaluations",
            Against::Tolerance => "tolerance",
        }
    }
}

/// A log-log slope of the max state error of one (method, dynamics).
#[derive(Debug, Clone, Serialize)]
pub struct Order {
    /// Method.
    pub method: Method,
    /// Dynamics.
    pub dynamics: String,
    /// What the error is fitted against.
    pub against: Against,
    /// The slope (sign chosen so an order is positive).
    pub slope: f64,
}

/// A finished comparison.
#[derive(Debug)]
pub struct Comparison {
    /// The reference's description.
    pub reference: String,
    /// Rows, in grid order (the reference first).
    pub rows: Vec<RunRow>,
    /// Observed orders.
    pub orders: Vec<Order>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// Settings of a comparison.
pub struct CompareOptions {
    /// The grid.
    pub grid: Vec<GridPoint>,
    /// Reference (method, dynamics); the tightest adaptive grid point if `None`.
    pub reference: Option<Reference>,
    /// Wall-time bound per run.
    pub max_wall: Option<f64>,
    /// Output folder.
    pub out: PathBuf,
    /// Write `compare.rrd`.
    pub rrd: bool,
    /// Show a progress bar.
    pub progress: bool,
}

struct Done {
    summary: Summary,
    trace: Trace,
}

fn run_one(
    exp: &Experiment,
    g: &GridPoint,
    limits: &Limits,
    stream: Option<&rerun::RecordingStream>,
) -> Result<Done, Error> {
    let mut problem = exp.problem()?;
    problem.dynamics = g.dynamics;
    let mut trace = Trace::with_states();
    let limits = Limits {
        max_steps: exp.max_steps,
        max_wall: limits.max_wall.or(exp.max_wall),
        interrupt: limits.interrupt.clone(),
    };
    let summary = {
        let mut obs: Vec<Box<dyn Observer + '_>> = vec![Box::new(&mut trace)];
        if let Some(stream) = stream {
            obs.push(Box::new(
                RrdRecorder::new(
                    stream.clone(),
                    format!("runs/{}/", g.label()),
                    String::new(),
                    false,
                )
                .in_overlay(g.label(), method_color(g.spec.method())),
            ));
        }
        let mut integrator = g.spec.build(problem.layout().len());
        simulate(&problem, integrator.as_mut(), &mut obs, &limits)?
    };
    Ok(Done { summary, trace })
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

/// Errors of a run against the reference.
struct Errors {
    x_t_end: f64,
    state_end: f64,
    x_t_max: f64,
    state_max: f64,
}

/// Errors of `run` against `reference`, whose grid samples are `b` ([`grid_samples`]).
fn errors(exp: &Experiment, run: &Trace, reference: &Trace, b: &[(f64, usize)]) -> Errors {
    let n = exp.n_sheep();
    let target = exp.target;
    let mut e = Errors {
        x_t_end: f64::NAN,
        state_end: f64::NAN,
        x_t_max: 0.0,
        state_max: 0.0,
    };
    let mut j = 0;
    for (t, i) in grid_samples(run) {
        while j < b.len() && b[j].0 < t {
            j += 1;
        }
        if j >= b.len() || b[j].0 != t {
            continue;
        }
        let (ya, yb) = (&run.states[i], &reference.states[b[j].1]);
        let se = ya
            .iter()
            .zip(yb.iter())
            .map(|(p, q)| (p - q).abs())
            .fold(
                0.0,
                |m: f64, v| if v.is_nan() { f64::INFINITY } else { m.max(v) },
            );
        let dx = ya[target] - yb[target];
        let dy = ya[n + target] - yb[n + target];
        let xe = dx.hypot(dy);
        let xe = if xe.is_nan() { f64::INFINITY } else { xe };
        e.x_t_max = e.x_t_max.max(xe);
        e.state_max = e.state_max.max(se);
        e.x_t_end = xe;
        e.state_end = se;
    }
    e
}

/// The reference point: the one asked for, or the tightest adaptive point of the grid (among
/// equals, the highest-order method, ideal sliding first).
fn reference_point(opts: &CompareOptions) -> Result<GridPoint, ConfigError> {
    if let Some((spec, dynamics)) = &opts.reference {
        return Ok(GridPoint {
            setting: spec.setting(),
            spec: spec.clone(),
            dynamics: *dynamics,
        });
    }
    let rank = |g: &GridPoint| match g.spec.method() {
        Method::Dop853 => 0,
        Method::Dopri5 => 1,
        _ => 2,
    };
    opts.grid
        .iter()
        .filter(|g| g.spec.is_adaptive())
        .min_by(|a, b| {
            a.setting
                .total_cmp(&b.setting)
                .then(rank(a).cmp(&rank(b)))
                .then(
                    (a.dynamics.name() != "ideal_sliding")
                        .cmp(&(b.dynamics.name() != "ideal_sliding")),
                )
        })
        .cloned()
        .ok_or_else(|| {
            ConfigError(
                "no adaptive method in the grid to serve as reference; give --reference".into(),
            )
        })
}

/// Runs the comparison on `ensemble` and writes `results.csv`, the work-precision diagram and
/// `compare.rrd`.
pub fn compare(
    exp: &Experiment,
    opts: &CompareOptions,
    ensemble: &Ensemble,
) -> Result<Comparison, Error> {
    if opts.grid.is_empty() {
        return Err(ConfigError("the comparison grid is empty".into()).into());
    }
    if let Some(w) = opts.max_wall.filter(|w| !(w.is_finite() && *w > 0.0)) {
        return Err(ConfigError(format!("--max-wall: {w} is not a positive number")).into());
    }
    let reference = reference_point(opts)?;
    create_dir(&opts.out)?;
    let mut points: Vec<GridPoint> = vec![reference.clone()];
    points.extend(opts.grid.iter().filter(|g| **g != reference).cloned());

    let _lock = FolderLock::acquire(&opts.out, "compare")?;
    let rrd = if opts.rrd {
        Some(Partial::create_held(&opts.out.join("compare.rrd"))?.0)
    } else {
        None
    };
    let stream = if let Some(p) = &rrd {
        let sink = RrdSink {
            file: Some(p.partial().to_path_buf()),
            viewer: None,
        };
        let name = format!("compare-{}", exp.name);
        let s = open_stream(&sink, &name, &name)?;
        let _ = s.log_static(
            "experiment",
            &rerun::TextDocument::new(exp.to_commented_toml()),
        );
        Some(s)
    } else {
        None
    };
    let ensemble = ensemble.clone().with_max_wall(opts.max_wall);
    let mut done: Vec<Option<Done>> = (0..points.len()).map(|_| None).collect();
    let ran = ensemble.run(
        &points,
        |_| 0.0,
        |g, limits| run_one(exp, g, limits, stream.as_ref()).map(Some),
        |i, d| {
            done[i] = Some(d?);
            Ok(points[i].label())
        },
    );
    let discard = |stream: Option<rerun::RecordingStream>| {
        if let Some(s) = stream {
            s.disconnect();
        }
        if let Some(p) = &rrd {
            p.discard();
        }
    };
    let ran = match ran {
        Ok(r) => r,
        Err(e) => {
            discard(stream);
            return Err(e);
        }
    };
    if ran.interrupted || done.iter().any(Option::is_none) {
        discard(stream);
        return Err(Error::Interrupted("interrupted; nothing written".into()));
    }
    let done: Vec<Done> = done.into_iter().flatten().collect();
    let ref_done = &done[0];
    if !ref_done.summary.stop_reason.is_complete() || ref_done.summary.failure.is_some() {
        discard(stream);
        return Err(Error::study(format!(
            "the reference run ({}, {}) stopped at t = {} ({}){}: there is nothing to measure \
             errors against; give a --reference that can finish, or a larger --max-wall",
            points[0].spec.describe(),
            points[0].dynamics.name(),
            ref_done.summary.t_end,
            ref_done.summary.stop_reason.as_str(),
            ref_done
                .summary
                .failure
                .as_deref()
                .map(|f| format!(": {f}"))
                .unwrap_or_default()
        )));
    }
    let rows = rows(exp, &points, &done);
    let orders = orders(&rows);
    let mut files = Vec::new();
    let csv_path = opts.out.join("results.csv");
    write_atomic(&csv_path, results_csv(&rows).as_bytes())?;
    files.push(csv_path);
    files.extend(work_precision(&opts.out, exp, &rows)?);
    if let (Some(s), Some(p)) = (stream, &rrd) {
        let labels: Vec<String> = points.iter().map(GridPoint::label).collect();
        let n = exp.n_sheep();
        let mut bounds = Bounds::default();
        for d in &done {
            for st in &d.trace.states {
                for i in 0..n {
                    bounds.include([st[i], st[n + i]]);
                }
                bounds.include([st[2 * n], st[2 * n + 1]]);
            }
        }
        overlay_layout(&format!("compare-{}", exp.name), &labels, &bounds).send(&s)?;
        close(&s, p)?;
        files.push(p.path().to_path_buf());
    }
    Ok(Comparison {
        reference: format!(
            "{} ({})",
            reference.spec.describe(),
            reference.dynamics.name()
        ),
        rows,
        orders,
        files,
    })
}

/// One row per run, its errors measured against the first (the reference).
fn rows(exp: &Experiment, points: &[GridPoint], done: &[Done]) -> Vec<RunRow> {
    let ref_done = &done[0];
    let ref_grid = grid_samples(&ref_done.trace);
    points
        .iter()
        .zip(done)
        .enumerate()
        .map(|(i, (g, d))| {
            let e = errors(exp, &d.trace, &ref_done.trace, &ref_grid);
            let s = &d.summary;
            RunRow {
                label: g.label(),
                method: g.spec.method(),
                dynamics: g.dynamics.name().to_string(),
                setting: g.setting,
                stop_reason: s.stop_reason,
                failure: s.failure.clone().unwrap_or_default(),
                t_end: s.t_end,
                t_end_error: (s.t_end - ref_done.summary.t_end).abs(),
                x_t_error_end: e.x_t_end,
                x_t_error_max: e.x_t_max,
                state_error_end: e.state_end,
                state_error_max: e.state_max,
                rhs_evals: s.rhs_evals,
                steps_accepted: s.steps_accepted,
                steps_rejected: s.steps_rejected,
                wall_s: s.wall_s,
                min_pair_distance: s.min_pair_distance,
                collision: s.stop_reason == StopReason::Collision,
                v_rises: VRises::of(&d.trace.samples),
                is_reference: i == 0,
            }
        })
        .collect()
}

/// Observed orders per (method, dynamics): against dt for fixed-step methods; against RHS
/// evaluations and against the tolerance for adaptive ones.
fn orders(rows: &[RunRow]) -> Vec<Order> {
    let mut orders = Vec::new();
    for (m, dy) in method_keys(rows) {
        let rs: Vec<&RunRow> = rows
            .iter()
            .filter(|r| {
                r.method == m && r.dynamics == dy && !r.is_reference && r.failure.is_empty()
            })
            .collect();
        let errs: Vec<f64> = rs.iter().map(|r| r.state_error_max).collect();
        let settings: Vec<f64> = rs.iter().map(|r| r.setting).collect();
        let mut push = |against, slope| {
            orders.push(Order {
                method: m,
                dynamics: dy.clone(),
                against,
                slope,
            })
        };
        if m.is_fixed_step() {
            push(Against::Dt, log_slope(&settings, &errs));
        } else {
            let evals: Vec<f64> = rs.iter().map(|r| r.rhs_evals as f64).collect();
            push(Against::RhsEvals, -log_slope(&evals, &errs));
            push(Against::Tolerance, log_slope(&settings, &errs));
        }
    }
    orders
}

/// The (method, dynamics) pairs of the non-reference rows, sorted.
fn method_keys(rows: &[RunRow]) -> Vec<(Method, String)> {
    let mut keys: Vec<(Method, String)> = rows
        .iter()
        .filter(|r| !r.is_reference)
        .map(|r| (r.method, r.dynamics.clone()))
        .collect();
    keys.sort();
    keys.dedup();
    keys
}

fn results_csv(rows: &[RunRow]) -> String {
    let mut s = String::from(
        "label,method,dynamics,setting,stop_reason,t_end,t_end_error,x_T_error_end,x_T_error_max,\
         state_error_end,state_error_max,rhs_evals,steps_accepted,steps_rejected,wall_s,\
         min_pair_distance,collision,v_rises_sliding,v_intervals_sliding,v_rises_raw,v_intervals_raw,\
         is_reference,failure\n",
    );
    for r in rows {
        let v = &r.v_rises;
        s.push_str(&format!(
            "{},{},{},{:e},{},{},{:e},{:e},{:e},{:e},{:e},{},{},{},{},{},{},{},{},{},{},{},\"{}\"\n",
            r.label,
            r.method,
            r.dynamics,
            r.setting,
            r.stop_reason,
            r.t_end,
            r.t_end_error,
            r.x_t_error_end,
            r.x_t_error_max,
            r.state_error_end,
            r.state_error_max,
            r.rhs_evals,
            r.steps_accepted,
            r.steps_rejected,
            r.wall_s,
            r.min_pair_distance,
            r.collision,
            v.sliding,
            v.sliding_intervals,
            v.raw,
            v.raw_intervals,
            r.is_reference,
            r.failure.replace('"', "'")
        ));
    }
    s
}

fn work_precision(out: &Path, exp: &Experiment, rows: &[RunRow]) -> Result<Vec<PathBuf>, Error> {
    let keys = method_keys(rows);
    let curves = |x: &dyn Fn(&RunRow) -> f64| -> Vec<Curve> {
        keys.iter()
            .map(|(m, d)| {
                let mut pts: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(|r| {
                        r.method == *m
                            && &r.dynamics == d
                            && !r.is_reference
                            && r.failure.is_empty()
                    })
                    .map(|r| (x(r), r.state_error_max.max(1e-16)))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                // One colour per method, in every diagram; the dynamics is the line style.
                Curve {
                    label: format!("{m} ({d})"),
                    color: method_color(*m),
                    dashed: d == "raw",
                    markers: true,
                    points: pts,
                }
            })
            .collect()
    };
    let title = format!("{}: N = {}", exp.name, exp.n_sheep());
    let plots = [
        LinePlot {
            title: format!("{title}, error vs wall time"),
            x_label: "wall time (s)".into(),
            y_label: "max state error vs reference".into(),
            log_x: true,
            log_y: true,
            curves: curves(&|r| r.wall_s.max(1e-6)),
        },
        LinePlot {
            title: format!("{title}, error vs RHS evaluations"),
            x_label: "RHS evaluations".into(),
            y_label: "max state error vs reference".into(),
            log_x: true,
            log_y: true,
            curves: curves(&|r| r.rhs_evals as f64),
        },
    ];
    Ok(plot::lines_side_by_side(
        &out.join("work-precision"),
        &plots,
    )?)
}

/// One colour per method, the same in the diagrams and in `compare.rrd`.
pub fn method_color(m: Method) -> [u8; 3] {
    let c = Method::ALL.iter().position(|n| *n == m).unwrap_or(0);
    PALETTE[c % PALETTE.len()]
}

/// The table for stdout.
pub fn table(c: &Comparison) -> String {
    let mut s = format!("reference: {}\n\n", c.reference);
    s.push_str(&format!(
        "{:<34} {:<15} {:>9} {:>10} {:>10} {:>10} {:>10} {:>11} {:>9} {:>8} {:>10} {:>9}\n",
        "run",
        "stop",
        "t_end",
        "Δt_end",
        "|Δx_T|end",
        "|Δx_T|max",
        "|Δy|max",
        "RHS evals",
        "steps",
        "wall s",
        "min dist",
        "V↑ sl/raw"
    ));
    for r in &c.rows {
        s.push_str(&format!(
            "{:<34} {:<15} {:>9.4} {:>10.2e} {:>10.2e} {:>10.2e} {:>10.2e} {:>11} {:>9} {:>8.3} {:>10.4} {:>4}/{:<4}{}\n",
            r.label,
            r.stop_reason.as_str(),
            r.t_end,
            r.t_end_error,
            r.x_t_error_end,
            r.x_t_error_max,
            r.state_error_max,
            r.rhs_evals,
            r.steps_accepted,
            r.wall_s,
            r.min_pair_distance,
            r.v_rises.sliding,
            r.v_rises.raw,
            if r.is_reference { "  (reference)" } else { "" }
        ));
    }
    if !c.orders.is_empty() {
        s.push_str(
            "\nlog-log slope of the max state error (against dt: the observed order; against RHS \
             evaluations: minus the order per unit work; against the tolerance: 1 if the error \
             follows it):\n",
        );
        for o in &c.orders {
            s.push_str(&format!(
                "  {:<7} {:<14} {:>6.2} against {}\n",
                o.method.as_str(),
                o.dynamics,
                o.slope,
                o.against.as_str()
            ));
        }
    }
    s
}
