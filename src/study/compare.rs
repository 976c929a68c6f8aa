//! Integrator comparison (work-precision study): one experiment under a grid of methods,
//! settings and shepherd dynamics, every run measured against one reference run.
//!
//! All runs share the experiment's output grid k·Δt, so errors are taken at identical times:
//! at the last grid time both runs reach ("end") and as the maximum over the common grid.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;
use serde::Serialize;

use super::stats::mean;
use crate::config::Experiment;
use crate::integrate::{AdaptiveOptions, IntegratorSpec};
use crate::observe::{open_stream, overlay_blueprint, Observer, RrdRecorder, RrdSink, Trace};
use crate::plot::{self, Curve, LinePlot, PALETTE};
use crate::problem::{Mode, ShepherdDynamics};
use crate::simulate::{simulate_with, Limits, StopReason, Summary};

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

/// The spec of `method` at `setting` (dt or tol; atol = tol·`atol_factor`).
pub fn spec_for(method: &str, setting: f64, atol_factor: f64) -> Result<IntegratorSpec, String> {
    let adaptive = |tol: f64| AdaptiveOptions {
        rtol: tol,
        atol: tol * atol_factor,
        ..AdaptiveOptions::default()
    };
    Ok(match method {
        "euler" => IntegratorSpec::Euler { dt: setting },
        "rk4" => IntegratorSpec::Rk4 { dt: setting },
        "dopri5" => IntegratorSpec::Dopri5(adaptive(setting)),
        "dop853" => IntegratorSpec::Dop853(adaptive(setting)),
        "bdf" => IntegratorSpec::Bdf(adaptive(setting)),
        "rkc" => IntegratorSpec::Rkc(adaptive(setting)),
        other => {
            return Err(format!(
                "unknown integrator \"{other}\" ({})",
                IntegratorSpec::NAMES.join(", ")
            ))
        }
    })
}

/// `method:setting`, e.g. `dop853:1e-12`.
pub fn parse_reference(s: &str, atol_factor: f64) -> Result<IntegratorSpec, String> {
    let (m, v) = s
        .split_once(':')
        .ok_or_else(|| format!("--reference {s}: expected method:setting, e.g. dop853:1e-12"))?;
    let v: f64 = v
        .parse()
        .map_err(|_| format!("--reference {s}: {v} is not a number"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("--reference {s}: the setting must be positive"));
    }
    spec_for(m, v, atol_factor)
}

/// One run's measured results (one row of `results.csv`).
#[derive(Debug, Clone, Serialize)]
pub struct RunRow {
    /// Row label.
    pub label: String,
    /// Method.
    pub method: String,
    /// Shepherd dynamics.
    pub dynamics: String,
    /// dt or tol.
    pub setting: f64,
    /// Stop reason.
    pub stop_reason: String,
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
    /// Sample intervals where V rose, while sliding.
    pub v_rises_sliding: u64,
    /// Sample intervals while sliding.
    pub v_intervals_sliding: u64,
    /// Sample intervals where V rose, not sliding.
    pub v_rises_raw: u64,
    /// Sample intervals not sliding.
    pub v_intervals_raw: u64,
    /// Whether this row is the reference.
    pub is_reference: bool,
}

/// A finished comparison.
#[derive(Debug)]
pub struct Comparison {
    /// The reference's description.
    pub reference: String,
    /// Rows, in grid order (the reference first).
    pub rows: Vec<RunRow>,
    /// Observed orders: (method, dynamics, slope against dt or against RHS evaluations).
    pub orders: Vec<(String, String, String, f64)>,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// Settings of a comparison.
pub struct CompareOptions {
    /// The grid.
    pub grid: Vec<GridPoint>,
    /// Reference (method, dynamics); the tightest adaptive grid point if `None`.
    pub reference: Option<(IntegratorSpec, ShepherdDynamics)>,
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
    spec: &IntegratorSpec,
    dynamics: ShepherdDynamics,
    limits: &Limits,
    rec: Option<(rerun::RecordingStream, String)>,
) -> Result<Done, String> {
    let mut problem = exp.problem().map_err(|e| e.to_string())?;
    problem.dynamics = dynamics;
    let mut trace = Trace::with_states();
    let summary = {
        let mut obs: Vec<Box<dyn Observer + '_>> = vec![Box::new(&mut trace)];
        if let Some((stream, label)) = rec {
            obs.push(Box::new(RrdRecorder::new(
                stream,
                format!("runs/{label}/"),
                String::new(),
                false,
            )));
        }
        simulate_with(&problem, spec, &mut obs, limits).map_err(|e| e.to_string())?
    };
    Ok(Done { summary, trace })
}

/// (x_T error, state error) at the last common grid time and maxima over the common grid.
/// (t, sample index) of a trace's output-grid samples.
fn grid_samples(t: &Trace) -> Vec<(f64, usize)> {
    t.samples
        .iter()
        .enumerate()
        .filter(|(_, s)| s.kind == crate::observe::SampleKind::Grid)
        .map(|(i, s)| (s.t, i))
        .collect()
}

/// Errors of `run` against `reference`, whose grid samples are `b` ([`grid_samples`]).
fn errors(
    exp: &Experiment,
    run: &Trace,
    reference: &Trace,
    b: &[(f64, usize)],
) -> (f64, f64, f64, f64) {
    let n = exp.n_sheep();
    let target = exp.target;
    let a = grid_samples(run);
    let (mut xe_end, mut se_end, mut xe_max, mut se_max) = (f64::NAN, f64::NAN, 0.0f64, 0.0f64);
    let mut j = 0;
    for &(t, i) in &a {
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
        xe_max = xe_max.max(xe);
        se_max = se_max.max(se);
        xe_end = xe;
        se_end = se;
    }
    (xe_end, se_end, xe_max, se_max)
}

fn v_rises(trace: &Trace) -> (u64, u64, u64, u64) {
    let (mut rs, mut ns, mut rr, mut nr) = (0, 0, 0, 0);
    for w in trace.samples.windows(2) {
        if w[1].t <= w[0].t {
            continue;
        }
        let rose = (w[1].v > w[0].v * (1.0 + 1e-12) + 1e-15) as u64;
        if w[0].mode == Mode::Sliding && w[1].mode == Mode::Sliding {
            ns += 1;
            rs += rose;
        } else {
            nr += 1;
            rr += rose;
        }
    }
    (rs, ns, rr, nr)
}

fn slope(xs: &[f64], ys: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .zip(ys)
        .filter(|(x, y)| **x > 0.0 && **y > 0.0 && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let mx = mean(&pts.iter().map(|p| p.0).collect::<Vec<_>>());
    let my = mean(&pts.iter().map(|p| p.1).collect::<Vec<_>>());
    let num: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let den: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    num / den
}

/// Runs the comparison and writes `results.csv`, the work-precision diagram and `compare.rrd`.
pub fn compare(
    exp: &Experiment,
    opts: &CompareOptions,
    interrupt: Arc<AtomicBool>,
) -> Result<Comparison, String> {
    if opts.grid.is_empty() {
        return Err("the comparison grid is empty".into());
    }
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| format!("cannot create output folder {}: {e}", opts.out.display()))?;
    let reference = match &opts.reference {
        Some((spec, dynamics)) => GridPoint {
            setting: match spec {
                IntegratorSpec::Euler { dt } | IntegratorSpec::Rk4 { dt } => *dt,
                IntegratorSpec::Dopri5(o)
                | IntegratorSpec::Dop853(o)
                | IntegratorSpec::Bdf(o)
                | IntegratorSpec::Rkc(o) => o.rtol,
            },
            spec: spec.clone(),
            dynamics: *dynamics,
        },
        None => {
            // The tightest adaptive point; among equals, the highest-order method.
            let rank = |g: &GridPoint| match g.spec {
                IntegratorSpec::Dop853(_) => 0,
                IntegratorSpec::Dopri5(_) => 1,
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
                .ok_or("no adaptive method in the grid to serve as reference; give --reference")?
        }
    };
    let mut points: Vec<GridPoint> = vec![reference.clone()];
    points.extend(opts.grid.iter().filter(|g| **g != reference).cloned());

    let stream = if opts.rrd {
        let sink = RrdSink {
            file: Some(opts.out.join(".compare.rrd.partial")),
            viewer: None,
        };
        Some(
            open_stream(
                &sink,
                &format!("compare-{}", exp.name),
                &format!("compare-{}", exp.name),
                overlay_blueprint(),
            )
            .map_err(|e| e.to_string())?,
        )
    } else {
        None
    };
    if let Some(s) = &stream {
        let _ = s.log_static(
            "experiment",
            &rerun::TextDocument::new(exp.to_commented_toml()),
        );
    }
    let limits = Limits {
        interrupt: Some(interrupt.clone()),
        max_wall: opts.max_wall,
    };
    let bar = indicatif::ProgressBar::new(points.len() as u64);
    if opts.progress {
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "compare [{bar:30}] {pos}/{len} runs  {elapsed_precise} elapsed  {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let failures = Mutex::new(Vec::new());
    let done: Vec<Option<Done>> = points
        .par_iter()
        .map(|g| {
            if interrupt.load(Ordering::Relaxed) {
                return None;
            }
            let rec = stream.as_ref().map(|s| (s.clone(), g.label()));
            let r = run_one(exp, &g.spec, g.dynamics, &limits, rec);
            bar.inc(1);
            bar.set_message(g.label());
            match r {
                Ok(d) => Some(d),
                Err(e) => {
                    failures.lock().expect("lock").push(e);
                    None
                }
            }
        })
        .collect();
    bar.finish_and_clear();
    if let Some(e) = failures.into_inner().expect("lock").into_iter().next() {
        return Err(e);
    }
    if interrupt.load(Ordering::Relaxed) {
        return Err("interrupted".into());
    }
    let done: Vec<Done> = done
        .into_iter()
        .map(|d| d.expect("every run done"))
        .collect();
    let ref_done = &done[0];
    let complete = matches!(
        ref_done.summary.stop_reason,
        StopReason::TargetReached | StopReason::TMax | StopReason::Collision
    );
    if !complete || ref_done.summary.failure.is_some() {
        drop(stream);
        let _ = std::fs::remove_file(opts.out.join(".compare.rrd.partial"));
        return Err(format!(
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
        ));
    }
    let ref_grid = grid_samples(&ref_done.trace);
    let mut rows = Vec::new();
    for (g, d) in points.iter().zip(&done) {
        let (xe_end, se_end, xe_max, se_max) = errors(exp, &d.trace, &ref_done.trace, &ref_grid);
        let (rs, ns, rr, nr) = v_rises(&d.trace);
        rows.push(RunRow {
            label: g.label(),
            method: g.spec.name().to_string(),
            dynamics: g.dynamics.name().to_string(),
            setting: g.setting,
            stop_reason: d.summary.stop_reason.as_str().to_string(),
            failure: d.summary.failure.clone().unwrap_or_default(),
            t_end: d.summary.t_end,
            t_end_error: (d.summary.t_end - ref_done.summary.t_end).abs(),
            x_t_error_end: xe_end,
            x_t_error_max: xe_max,
            state_error_end: se_end,
            state_error_max: se_max,
            rhs_evals: d.summary.rhs_evals,
            steps_accepted: d.summary.steps_accepted,
            steps_rejected: d.summary.steps_rejected,
            wall_s: d.summary.wall_s,
            min_pair_distance: d.summary.min_pair_distance,
            collision: d.summary.stop_reason == StopReason::Collision,
            v_rises_sliding: rs,
            v_intervals_sliding: ns,
            v_rises_raw: rr,
            v_intervals_raw: nr,
            is_reference: std::ptr::eq(g, &points[0]),
        });
    }
    // Observed orders per (method, dynamics): against dt for fixed-step methods, against RHS
    // evaluations for adaptive ones (slope ≈ −order).
    let mut orders = Vec::new();
    let keys = method_keys(&rows);
    for (m, dy) in &keys {
        let rs: Vec<&RunRow> = rows
            .iter()
            .filter(|r| {
                &r.method == m && &r.dynamics == dy && !r.is_reference && r.failure.is_empty()
            })
            .collect();
        let errs: Vec<f64> = rs.iter().map(|r| r.state_error_max).collect();
        let fixed = m == "euler" || m == "rk4";
        let xs: Vec<f64> = if fixed {
            rs.iter().map(|r| r.setting).collect()
        } else {
            rs.iter().map(|r| r.rhs_evals as f64).collect()
        };
        let s = slope(&xs, &errs);
        if fixed {
            orders.push((m.clone(), dy.clone(), "dt".to_string(), s));
        } else {
            orders.push((m.clone(), dy.clone(), "RHS evaluations".to_string(), -s));
            // Tolerance proportionality: 1 when the error follows the tolerance.
            let tols: Vec<f64> = rs.iter().map(|r| r.setting).collect();
            orders.push((
                m.clone(),
                dy.clone(),
                "tolerance".to_string(),
                slope(&tols, &errs),
            ));
        }
    }
    let mut files = Vec::new();
    let csv_path = opts.out.join("results.csv");
    write_csv(&csv_path, &rows)?;
    files.push(csv_path);
    files.extend(work_precision(&opts.out, exp, &rows)?);
    if let Some(s) = stream {
        s.flush_blocking().map_err(|e| e.to_string())?;
        s.disconnect();
        drop(s);
        let path = opts.out.join("compare.rrd");
        std::fs::rename(opts.out.join(".compare.rrd.partial"), &path)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        files.push(path);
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

/// The (method, dynamics) pairs of the non-reference rows, sorted.
fn method_keys(rows: &[RunRow]) -> Vec<(String, String)> {
    let mut keys: Vec<(String, String)> = rows
        .iter()
        .filter(|r| !r.is_reference)
        .map(|r| (r.method.clone(), r.dynamics.clone()))
        .collect();
    keys.sort();
    keys.dedup();
    keys
}

fn write_csv(path: &Path, rows: &[RunRow]) -> Result<(), String> {
    let mut s = String::from(
        "label,method,dynamics,setting,stop_reason,t_end,t_end_error,x_T_error_end,x_T_error_max,\
         state_error_end,state_error_max,rhs_evals,steps_accepted,steps_rejected,wall_s,\
         min_pair_distance,collision,v_rises_sliding,v_intervals_sliding,v_rises_raw,v_intervals_raw,\
         is_reference,failure\n",
    );
    for r in rows {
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
            r.v_rises_sliding,
            r.v_intervals_sliding,
            r.v_rises_raw,
            r.v_intervals_raw,
            r.is_reference,
            r.failure.replace('"', "'")
        ));
    }
    super::write_atomic(path, s.as_bytes())
}

fn work_precision(out: &Path, exp: &Experiment, rows: &[RunRow]) -> Result<Vec<PathBuf>, String> {
    let keys = method_keys(rows);
    let curves = |x: &dyn Fn(&RunRow) -> f64| -> Vec<Curve> {
        keys.iter()
            .enumerate()
            .map(|(i, (m, d))| {
                let mut pts: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(|r| {
                        &r.method == m
                            && &r.dynamics == d
                            && !r.is_reference
                            && r.failure.is_empty()
                    })
                    .map(|r| (x(r), r.state_error_max.max(1e-16)))
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                // One colour per method, in every diagram; the dynamics is the line style.
                let c = IntegratorSpec::NAMES
                    .iter()
                    .position(|n| n == m)
                    .unwrap_or(i);
                Curve {
                    label: format!("{m} ({d})"),
                    color: PALETTE[c % PALETTE.len()],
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
    plot::lines_side_by_side(&out.join("work-precision"), &plots)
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
            r.stop_reason,
            r.t_end,
            r.t_end_error,
            r.x_t_error_end,
            r.x_t_error_max,
            r.state_error_max,
            r.rhs_evals,
            r.steps_accepted,
            r.wall_s,
            r.min_pair_distance,
            r.v_rises_sliding,
            r.v_rises_raw,
            if r.is_reference { "  (reference)" } else { "" }
        ));
    }
    if !c.orders.is_empty() {
        s.push_str(
            "\nlog-log slope of the max state error (against dt: the observed order; against RHS \
             evaluations: minus the order per unit work; against the tolerance: 1 if the error \
             follows it):\n",
        );
        for (m, d, against, o) in &c.orders {
            s.push_str(&format!("  {m:<7} {d:<14} {o:>6.2} against {against}\n"));
        }
    }
    s
}
