//! What a comparison says: the slopes that mean something, the cheapest cell per accuracy
//! band, the CSV files, the work-precision diagram and the table for stdout.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::{Cell, Comparison, Norm, ReferenceInfo, SeedRow, Slope, Slopes, AT_REFERENCE, BANDS};
use crate::config::Experiment;
use crate::error::Error;
use crate::integrate::Method;
use crate::plot::{self, Curve, Dash, LinePlot};
use crate::record::{write_atomic, Field, Table, Values};
use crate::run::SolverStats;
use crate::stats::{log_slope, quantile};
use crate::study::folder::files;
use crate::style::method_color;

/// The cost of an adaptive method must span at least this factor over its tolerances for a
/// slope against RHS evaluations to mean something.
const WORK_SPAN: f64 = 2.0;

/// The cheapest cell that reaches one accuracy band.
#[derive(Debug, Clone, Serialize)]
pub struct Recommendation {
    /// The band: the error (drawn norm) every placement must reach.
    pub band: f64,
    /// The cell (index into the comparison's cells), if any reaches the band and the band is
    /// not beyond the reference.
    pub cell: Option<usize>,
    /// The band is within 10× of the reference's own error: it cannot be judged.
    pub beyond_reference: bool,
}

/// The (method, dynamics) pairs of the cells, in grid order.
fn groups(cells: &[Cell]) -> Vec<(Method, &'static str)> {
    let mut keys: Vec<(Method, &'static str)> = Vec::new();
    for c in cells {
        let k = (c.point.spec.method(), c.point.dynamics.name());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys
}

/// A cell that finished on every placement with a finite error.
fn usable(c: &Cell, norm: Norm) -> bool {
    c.failures == 0 && c.errors.get(norm).is_finite()
}

/// Slopes of each (method, dynamics) over its cells above reference accuracy: against dt
/// (the observed order) for fixed-step methods; against the tolerance and, where the cost
/// spans at least 2×, against RHS evaluations for adaptive ones.
pub fn slopes(cells: &[Cell], norm: Norm) -> Vec<Slopes> {
    groups(cells)
        .into_iter()
        .map(|(method, dynamics)| {
            let mine: Vec<&Cell> = cells
                .iter()
                .filter(|c| c.point.spec.method() == method && c.point.dynamics.name() == dynamics)
                .filter(|c| usable(c, norm))
                .collect();
            let fit: Vec<&&Cell> = mine
                .iter()
                .filter(|c| !c.at_reference && !c.past_floor)
                .collect();
            let errs: Vec<f64> = fit.iter().map(|c| c.errors.get(norm)).collect();
            let settings: Vec<f64> = fit.iter().map(|c| c.point.setting).collect();
            let mut slopes = Vec::new();
            if fit.len() >= 2 {
                if method.is_fixed_step() {
                    slopes.push(Slope::Order(log_slope(&settings, &errs)));
                } else {
                    slopes.push(Slope::Tolerance(log_slope(&settings, &errs)));
                }
            }
            if !method.is_fixed_step() && mine.len() >= 2 {
                // Over every finished cell: a cost that does not move with the tolerance is
                // a property of the method on this problem, whatever the errors do.
                let rhs: Vec<f64> = mine.iter().map(|c| c.rhs_evals).collect();
                let span = rhs.iter().copied().fold(0.0, f64::max)
                    / rhs.iter().copied().fold(f64::INFINITY, f64::min);
                if span < WORK_SPAN {
                    slopes.push(Slope::StabilityLimited(span));
                } else if fit.len() >= 2 {
                    let rhs: Vec<f64> = fit.iter().map(|c| c.rhs_evals).collect();
                    slopes.push(Slope::Work(-log_slope(&rhs, &errs)));
                }
            }
            Slopes {
                method,
                dynamics: dynamics.to_string(),
                slopes,
            }
        })
        .collect()
}

/// For each band of [`BANDS`], the cell with the least wall time (the median over placements
/// of the fastest run) whose error reaches the band on every placement, without failures.
pub fn recommend(cells: &[Cell], norm: Norm, reference_error: f64) -> Vec<Recommendation> {
    BANDS
        .iter()
        .map(|&band| {
            let beyond_reference =
                reference_error.is_finite() && band <= AT_REFERENCE * reference_error;
            // A band the reference cannot resolve gets no recommendation: every cell's error
            // there is the reference's as much as its own.
            let cell = cells
                .iter()
                .enumerate()
                .filter(|(_, c)| !beyond_reference && usable(c, norm) && c.spread.1 <= band)
                .min_by(|a, b| a.1.wall_min.total_cmp(&b.1.wall_min))
                .map(|(i, _)| i);
            Recommendation {
                band,
                cell,
                beyond_reference,
            }
        })
        .collect()
}

/// `results.csv`: one row per cell, medians over the placements.
fn results_values(info: &ReferenceInfo, norm: Norm, cells: &[Cell]) -> Values {
    // Tolerances for adaptive cells, the step for fixed-step ones.
    let tol = |c: &Cell, k: usize| match c.point.spec.adaptive() {
        Some(o) => Field::Sci([o.rtol, o.atol][k]),
        None => Field::Empty,
    };
    let dt = |c: &Cell| match c.point.spec.adaptive() {
        Some(_) => Field::Empty,
        None => Field::Sci(c.point.spec.setting()),
    };
    let count = |k: usize| move |c: &Cell| Field::num_or_empty(c.counts[k]);
    Table::new()
        .column("label", |c: &Cell| c.point.label().into())
        .column("method", |c: &Cell| c.point.spec.name().into())
        .column("dynamics", |c: &Cell| c.point.dynamics.name().into())
        .column("setting", |c: &Cell| Field::Sci(c.point.setting))
        .column("rtol", move |c: &Cell| tol(c, 0))
        .column("atol", move |c: &Cell| tol(c, 1))
        .column("dt", dt)
        .column("seeds", |c: &Cell| Field::Int(c.seeds as u64))
        .column("stops", |c: &Cell| Field::text(&c.stops))
        .column("failures", |c: &Cell| Field::Int(c.failures as u64))
        .column("state_error_end", |c: &Cell| Field::Sci(c.errors.state_end))
        .column("state_error_max", |c: &Cell| Field::Sci(c.errors.state_max))
        .column("state_error_rms", |c: &Cell| Field::Sci(c.errors.state_rms))
        .column("x_T_error_end", |c: &Cell| Field::Sci(c.errors.x_t_end))
        .column("x_T_error_max", |c: &Cell| Field::Sci(c.errors.x_t_max))
        .column("t_end_error", |c: &Cell| Field::Sci(c.errors.t_end))
        .column("norm", move |_: &Cell| norm.as_str().into())
        .column("error_lo", |c: &Cell| Field::Sci(c.spread.0))
        .column("error_hi", |c: &Cell| Field::Sci(c.spread.1))
        .column("at_reference_accuracy", |c: &Cell| {
            Field::Bool(c.at_reference)
        })
        .column("past_floor", |c: &Cell| Field::Bool(c.past_floor))
        .column("rhs_evals", |c: &Cell| Field::Num(c.rhs_evals))
        .column("steps_accepted", |c: &Cell| Field::Num(c.steps_accepted))
        .column("steps_rejected", |c: &Cell| Field::Num(c.steps_rejected))
        .column("jacobian_evals", count(0))
        .column("lu_factorisations", count(1))
        .column("stages", count(2))
        .column("rho_estimates", count(3))
        .column("wall_s_min", |c: &Cell| Field::Sci(c.wall_min))
        .column("wall_s_min_lo", |c: &Cell| Field::Sci(c.wall_spread.0))
        .column("wall_s_min_hi", |c: &Cell| Field::Sci(c.wall_spread.1))
        .column("wall_s_median", |c: &Cell| Field::Sci(c.wall_median))
        .column("repeats", |c: &Cell| Field::Int(c.repeats as u64))
        .column("min_pair_distance", |c: &Cell| {
            Field::Num(c.min_pair_distance)
        })
        .column("v_rises_sliding", |c: &Cell| Field::Int(c.v_rises.sliding))
        .column("v_intervals_sliding", |c: &Cell| {
            Field::Int(c.v_rises.sliding_intervals)
        })
        .column("v_rises_raw", |c: &Cell| Field::Int(c.v_rises.raw))
        .column("v_intervals_raw", |c: &Cell| {
            Field::Int(c.v_rises.raw_intervals)
        })
        .column("reference", |_: &Cell| Field::quoted(&info.describe))
        .column("reference_error", |_: &Cell| Field::Sci(info.error))
        .values(cells)
}

/// `results-by-seed.csv`: one row per cell and placement.
fn by_seed_csv(cells: &[Cell]) -> String {
    let rows: Vec<(&Cell, &SeedRow)> = cells
        .iter()
        .flat_map(|c| c.rows.iter().map(move |r| (c, r)))
        .collect();
    type R<'a> = (&'a Cell, &'a SeedRow);
    let count = |v: fn(&SolverStats) -> Option<u64>| {
        move |(_, r): &R| Field::int_or_empty(v(&r.summary.stats))
    };
    Table::new()
        .column("label", |(_, r): &R| Field::text(&r.label))
        .column("method", |(c, _): &R| c.point.spec.name().into())
        .column("dynamics", |(c, _): &R| c.point.dynamics.name().into())
        .column("setting", |(c, _): &R| Field::Sci(c.point.setting))
        .column("seed", |(_, r): &R| Field::int_or_empty(r.seed))
        .column("stop_reason", |(_, r): &R| {
            r.summary.stop_reason.as_str().into()
        })
        .column("t_end", |(_, r): &R| Field::Num(r.summary.t_end))
        .column("state_error_end", |(_, r): &R| {
            Field::Sci(r.errors.state_end)
        })
        .column("state_error_max", |(_, r): &R| {
            Field::Sci(r.errors.state_max)
        })
        .column("state_error_rms", |(_, r): &R| {
            Field::Sci(r.errors.state_rms)
        })
        .column("x_T_error_end", |(_, r): &R| Field::Sci(r.errors.x_t_end))
        .column("x_T_error_max", |(_, r): &R| Field::Sci(r.errors.x_t_max))
        .column("t_end_error", |(_, r): &R| Field::Sci(r.errors.t_end))
        .column("rhs_evals", |(_, r): &R| {
            Field::Int(r.summary.stats.rhs_evals)
        })
        .column("steps_accepted", |(_, r): &R| {
            Field::Int(r.summary.stats.steps_accepted)
        })
        .column("steps_rejected", |(_, r): &R| {
            Field::Int(r.summary.stats.steps_rejected)
        })
        .column("jacobian_evals", count(|s| s.jacobian_evals))
        .column("lu_factorisations", count(|s| s.lu_factorisations))
        .column("stages", count(|s| s.stages))
        .column("rho_estimates", count(|s| s.rho_estimates))
        .column("wall_s_min", |(_, r): &R| Field::Sci(r.wall_min()))
        .column("wall_s_median", |(_, r): &R| {
            Field::Sci(quantile(&r.walls, 0.5))
        })
        .column("repeats", |(_, r): &R| Field::Int(r.walls.len() as u64))
        .column("min_pair_distance", |(_, r): &R| {
            Field::Num(r.summary.min_pair_distance)
        })
        .column("reference_error", |(_, r): &R| {
            Field::Sci(r.reference_error)
        })
        .column("failure", |(_, r): &R| {
            Field::quoted(r.summary.failure.as_deref().unwrap_or(""))
        })
        .render(&rows)
}

/// `recommendation.csv`: the cheapest cell per band (a band no cell reaches has only a note).
fn recommendation_values(norm: Norm, cells: &[Cell], recs: &[Recommendation]) -> Values {
    let cell = |r: &Recommendation| r.cell.map(|i| &cells[i]);
    let of = |f: fn(&Cell) -> Field| move |r: &Recommendation| cell(r).map_or(Field::Empty, f);
    Table::new()
        .column("band", |r: &Recommendation| Field::Sci(r.band))
        .column("norm", move |_: &Recommendation| norm.as_str().into())
        .column("label", of(|c| c.point.label().into()))
        .column("method", of(|c| c.point.spec.name().into()))
        .column("dynamics", of(|c| c.point.dynamics.name().into()))
        .column("setting", of(|c| Field::Sci(c.point.setting)))
        .column("error", move |r: &Recommendation| {
            cell(r).map_or(Field::Empty, |c| Field::Sci(c.errors.get(norm)))
        })
        .column("error_worst", of(|c| Field::Sci(c.spread.1)))
        .column("wall_s_min", of(|c| Field::Sci(c.wall_min)))
        .column("rhs_evals", of(|c| Field::Num(c.rhs_evals)))
        .column("note", move |r: &Recommendation| match cell(r) {
            Some(_) => Field::Empty,
            None if r.beyond_reference => {
                "not judged: within 10x of the reference's own error".into()
            }
            None => "no cell reaches this band on every placement".into(),
        })
        .values(recs)
}

/// (setting, (x, y), (spread low, high), the setting as labelled) of one cell in a diagram.
type SortedPoint = (f64, (f64, f64), (f64, f64), String);

fn norm_label(norm: Norm) -> &'static str {
    match norm {
        Norm::End => "state error at the end (max-norm)",
        Norm::Max => "max state error over the grid",
        Norm::Rms => "RMS state error over the grid",
    }
}

/// A cell's setting as its point in a work-precision diagram is labelled: the tolerance of
/// an adaptive method (`1e-6`), the step of a fixed-step one (`dt 0.01`).
fn setting_note(c: &Cell) -> String {
    if !c.point.spec.is_adaptive() {
        format!("dt {}", c.point.setting)
    } else {
        format!("{:.0e}", c.point.setting)
    }
}

/// The curves of one work-precision diagram, errors against `x` of each cell: one per method
/// and dynamics (each point labelled with its setting), rings around the recommended cells,
/// and the reference's own error as a labelled floor line.
fn work_precision_curves(
    cells: &[Cell],
    info: &ReferenceInfo,
    norm: Norm,
    recs: &[Recommendation],
    x: &dyn Fn(&Cell) -> f64,
) -> Vec<Curve> {
    let floor = 1e-16;
    let mut curves: Vec<Curve> = groups(cells)
        .into_iter()
        .map(|(m, d)| {
            // Joined in the order of the setting (loosest first), as work-precision
            // diagrams are: a noisy timing then shows as a kink, not a reordering.
            let mut pts: Vec<SortedPoint> = cells
                .iter()
                .filter(|c| {
                    c.point.spec.method() == m && c.point.dynamics.name() == d && usable(c, norm)
                })
                .map(|c| {
                    let y = c.errors.get(norm).max(floor);
                    (
                        c.point.setting,
                        (x(c), y),
                        (c.spread.0.max(floor), c.spread.1.max(floor)),
                        setting_note(c),
                    )
                })
                .collect();
            pts.sort_by(|a, b| b.0.total_cmp(&a.0));
            // One colour per method, in every diagram; the dynamics is the line style.
            Curve {
                label: format!("{m} ({d})"),
                color: method_color(m),
                dash: if d == "raw" {
                    Dash::Dashed
                } else {
                    Dash::Solid
                },
                markers: true,
                points: pts.iter().map(|p| p.1).collect(),
                bars: if cells.first().is_some_and(|c| c.seeds > 1) {
                    pts.iter().map(|p| p.2).collect()
                } else {
                    Vec::new()
                },
                band: Vec::new(),
                notes: pts.iter().map(|p| p.3.clone()).collect(),
            }
        })
        .filter(|c| !c.points.is_empty())
        .collect();
    let mut chosen: Vec<usize> = recs.iter().filter_map(|r| r.cell).collect();
    chosen.sort_unstable();
    chosen.dedup();
    if !chosen.is_empty() {
        curves.push(Curve {
            label: "recommended (recommendation.csv)".into(),
            color: [20, 20, 20],
            dash: Dash::Rings,
            points: chosen
                .iter()
                .map(|&i| (x(&cells[i]), cells[i].errors.get(norm).max(floor)))
                .collect(),
            ..Curve::default()
        });
    }
    let xs: Vec<f64> = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.0))
        .collect();
    if info.error.is_finite() && info.error > 0.0 && !xs.is_empty() {
        let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().copied().fold(0.0, f64::max);
        curves.push(Curve {
            label: "reference's own error".into(),
            color: [150, 150, 150],
            dash: Dash::Dashed,
            markers: false,
            // Labelled in the middle (the x axes are logarithmic), clear of a legend in a
            // corner.
            points: [lo, (lo * hi).sqrt(), hi]
                .map(|x| (x, info.error.max(floor)))
                .to_vec(),
            bars: Vec::new(),
            band: Vec::new(),
            notes: vec![
                String::new(),
                format!("reference's own error {:.1e}", info.error),
                String::new(),
            ],
        });
    }
    curves
}

/// The work-precision diagram: error (median over placements, bars: least to greatest)
/// against wall time and against RHS evaluations, each point labelled with its tolerance or
/// step, the recommended cells ringed; the reference's own error as a grey line.
fn work_precision(
    out: &Path,
    exp: &Experiment,
    info: &ReferenceInfo,
    norm: Norm,
    cells: &[Cell],
    recs: &[Recommendation],
) -> Result<Vec<PathBuf>, Error> {
    let curves = |x: &dyn Fn(&Cell) -> f64| work_precision_curves(cells, info, norm, recs, x);
    let seeds = cells.first().map_or(1, |c| c.seeds);
    let title = format!(
        "{}: N = {}{}",
        exp.name,
        exp.n_sheep(),
        if seeds > 1 {
            format!(", median of {seeds} placements")
        } else {
            String::new()
        }
    );
    let plots = [
        LinePlot {
            title: format!("{title}, error vs wall time"),
            x_label: "wall time (s, fastest of the repeats)".into(),
            y_label: norm_label(norm).into(),
            log_x: true,
            log_y: true,
            curves: curves(&|c| c.wall_min.max(1e-6)),
        },
        LinePlot {
            title: format!("{title}, error vs RHS evaluations"),
            x_label: "RHS evaluations".into(),
            y_label: norm_label(norm).into(),
            log_x: true,
            log_y: true,
            curves: curves(&|c| c.rhs_evals.max(1.0)),
        },
    ];
    Ok(plot::lines_side_by_side(
        &out.join("work-precision"),
        &plots,
    )?)
}

/// Writes `results.csv`, `results-by-seed.csv`, `recommendation.csv` and the work-precision
/// diagram; returns their paths.
pub fn write(
    out: &Path,
    exp: &Experiment,
    info: &ReferenceInfo,
    norm: Norm,
    cells: &[Cell],
    recs: &[Recommendation],
) -> Result<Vec<PathBuf>, Error> {
    let mut files = Vec::new();
    for (name, text) in [
        (files::RESULTS, results_values(info, norm, cells).csv()),
        (files::RESULTS_BY_SEED, by_seed_csv(cells)),
        (
            files::RECOMMENDATION,
            recommendation_values(norm, cells, recs).csv(),
        ),
    ] {
        let path = out.join(name);
        write_atomic(&path, text.as_bytes())?;
        files.push(path);
    }
    // After the tables that make the folder a comparison's (StudyKind::Comparison).
    crate::study::folder::stamp_folder(out)?;
    files.extend(work_precision(out, exp, info, norm, cells, recs)?);
    Ok(files)
}

/// The values of a comparison's `results.csv`.
pub fn results(c: &Comparison) -> Values {
    results_values(&c.reference_info, c.norm, &c.cells)
}

/// The values of a comparison's `recommendation.csv`.
pub fn recommendation(c: &Comparison) -> Values {
    recommendation_values(c.norm, &c.cells, &c.recommendations)
}

/// One slope as a sentence.
fn sentence(s: &Slope) -> String {
    match s {
        Slope::Order(p) => format!("observed order {p:.2} (error against dt)"),
        Slope::Tolerance(p) => format!(
            "slope {p:.2} against the tolerance ({})",
            if (0.7..=1.3).contains(p) {
                "the error follows it"
            } else {
                "the error does not follow it proportionally"
            }
        ),
        Slope::Work(p) => format!(
            "error ∝ work^−{p:.2} (minus the slope of the error against RHS evaluations; a rate \
             in work, not the method's order)"
        ),
        Slope::StabilityLimited(span) => format!(
            "cost does not follow the tolerance (RHS evaluations span {span:.2}×, under 2×): \
             stability-limited (or bounded by the output grid), not accuracy; no slope against work"
        ),
    }
}

/// A time for the table: three decimals, or two digits where that would print 0.000.
fn time(t: f64) -> String {
    if t == 0.0 || t.abs() >= 0.01 {
        format!("{t:.3}")
    } else {
        format!("{t:.1e}")
    }
}

/// The table for stdout: the reference, the cells, the slopes and the recommendations.
pub fn table(c: &Comparison) -> String {
    let mut s = table_reference(c);
    table_cells(c, &mut s);
    table_slopes(c, &mut s);
    table_recommendations(c, &mut s);
    s
}

/// What the reference was, its own error, and the placements.
fn table_reference(c: &Comparison) -> String {
    let info = &c.reference_info;
    let spread = if c.seeds.len() > 1 {
        format!(
            " (median; {:.1e} … {:.1e} over the placements)",
            info.error_spread.0, info.error_spread.1
        )
    } else {
        String::new()
    };
    let mut s = format!(
        "task: {} (errors over every sheep and shepherd, |Δx_T| over every target)\n\
         reference: {}\n  its own error ({} norm, against {}): {:.1e}{spread}; cells within 10× \
         of it are marked ≈ref and left out of the fits\n",
        c.task.describe(),
        info.describe,
        c.norm.as_str(),
        info.check,
        info.error
    );
    let seeds: Vec<String> = c
        .seeds
        .iter()
        .map(|s| s.map_or("(from file)".into(), |s| s.to_string()))
        .collect();
    let _ = writeln!(
        s,
        "placements: {}{}\n",
        if seeds.len() > 8 {
            format!("{}…{} ({})", seeds[0], seeds[seeds.len() - 1], seeds.len())
        } else {
            seeds.join(", ")
        },
        if seeds.len() > 1 {
            "; errors and times are medians over them (errors over those that finished), [least, greatest] in brackets"
        } else {
            ""
        }
    );
    s
}

/// One row per cell under its header, then the legend.
fn table_cells(c: &Comparison, s: &mut String) {
    let many = c.seeds.len() > 1;
    let (lw, sw) = c.cells.iter().fold((4, 4), |(l, w), x| {
        (
            l.max(x.point.label().chars().count()),
            w.max(x.stops.chars().count()),
        )
    });
    let _ = writeln!(
        s,
        "{:<lw$} {:<sw$} {:>8} {:>10}{} {:>10} {:>10} {:>11} {:>9} {:>9} {:>10}{} {:>10} {:>9}",
        "cell",
        "stop",
        "t_end",
        format!("err {}", c.norm.as_str()),
        if many {
            format!(" {:>19}", "[spread]")
        } else {
            String::new()
        },
        "|Δx_T|max",
        "Δt_end",
        "RHS evals",
        "steps",
        "rejected",
        "wall s",
        if many {
            format!(" {:>19}", "[spread]")
        } else {
            String::new()
        },
        "min dist",
        "V↑ sl/raw"
    );
    for cell in &c.cells {
        let e = cell.errors.get(c.norm);
        let _ = writeln!(
            s,
            "{:<lw$} {:<sw$} {:>8} {:>10.2e}{} {:>10.2e} {:>10.2e} {:>11.0} {:>9.0} {:>9.0} {:>10.4}{} {:>10.4} {:>4}/{:<4}{}",
            cell.point.label(),
            cell.stops,
            time(quantile(
                &cell.rows.iter().map(|r| r.summary.t_end).collect::<Vec<_>>(),
                0.5
            )),
            e,
            if many {
                format!(" [{:>8.1e},{:>8.1e}]", cell.spread.0, cell.spread.1)
            } else {
                String::new()
            },
            cell.errors.x_t_max,
            cell.errors.t_end,
            cell.rhs_evals,
            cell.steps_accepted,
            cell.steps_rejected,
            cell.wall_min,
            if many {
                format!(" [{:>8.4},{:>8.4}]", cell.wall_spread.0, cell.wall_spread.1)
            } else {
                String::new()
            },
            cell.min_pair_distance,
            cell.v_rises.sliding,
            cell.v_rises.raw,
            if cell.at_reference {
                "  ≈ref"
            } else if cell.past_floor {
                "  floor"
            } else {
                ""
            }
        );
    }
    table_legend(c, s);
}

/// Under the table: how the times were taken, and the columns in words.
fn table_legend(c: &Comparison, s: &mut String) {
    let reps: Vec<usize> = c.cells.iter().map(|x| x.repeats).collect();
    let (lo, hi) = (
        reps.iter().copied().min().unwrap_or(0),
        reps.iter().copied().max().unwrap_or(0),
    );
    let _ = writeln!(
        s,
        "\nwall s: the fastest of {} timed repeats after a warm-up run (the warm-up's own time \
         where a run did not finish)",
        if lo == hi {
            lo.to_string()
        } else {
            format!("{lo}–{hi}")
        }
    );
    // The columns in words, for a reader who has not read the guide.
    let _ = writeln!(
        s,
        "err {}: the {} against the reference (every sheep's and shepherd's position); \
         |Δx_T|max: the largest error of {} position; Δt_end: the end time's difference from the reference's; RHS evals, steps, \
         rejected: the solver's counts{}; min dist: the smallest distance between two sheep; \
         V↑ sl/raw: sample intervals in which V rose while sliding / off the surface; stop: why \
         the runs ended; ≈ref: within 10× of the reference's own error; floor: past the \
         method's floor (its error, or a looser cell's, did not fall when dt was halved or the \
         tolerance tightened); ≈ref and floor cells are left out of the fits",
        c.norm.as_str(),
        norm_label(c.norm),
        if c.task.n_targets > 1 {
            "any target's"
        } else {
            "the target's"
        },
        if c.seeds.len() > 1 {
            " (medians over the placements)"
        } else {
            ""
        }
    );
}

/// The slopes, or the sentence that says why there is none.
fn table_slopes(c: &Comparison, s: &mut String) {
    if !c.slopes.is_empty() {
        let _ = writeln!(
            s,
            "\nslopes ({} norm, cells above reference accuracy and short of their floor):",
            c.norm.as_str()
        );
        for sl in &c.slopes {
            let head = format!("  {} ({})", sl.method.as_str(), sl.dynamics);
            if sl.slopes.is_empty() {
                let _ = writeln!(
                    s,
                    "{head}: fewer than two finished cells above reference accuracy"
                );
            }
            for x in &sl.slopes {
                let _ = writeln!(s, "{head}: {}", sentence(x));
            }
        }
    }
}

/// The cheapest cell per accuracy band.
fn table_recommendations(c: &Comparison, s: &mut String) {
    let _ = writeln!(
        s,
        "\ncheapest cell per accuracy band (error ≤ band on every placement, no failures):"
    );
    for r in &c.recommendations {
        let what = match r.cell.map(|i| &c.cells[i]) {
            Some(cell) => format!(
                "{} ({:.4} s, {:.0} RHS evals, worst error over the placements {:.1e})",
                cell.point.label(),
                cell.wall_min,
                cell.rhs_evals,
                cell.spread.1
            ),
            None if r.beyond_reference => {
                "not judged (within 10× of the reference's own error)".into()
            }
            None => "none of the cells reaches it".into(),
        };
        let _ = writeln!(s, "  ≤ {:.0e}: {what}", r.band);
    }
}
