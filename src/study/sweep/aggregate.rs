//! A sweep's reduction: from the records alone (sorted, so whole, resumed and merged folders
//! agree byte for byte) to `summary.csv` (|x_T(t)| statistics per group and grid time),
//! `outcomes.csv` (per group — cell, N, controller: success rates with Wilson intervals,
//! times, final |x_T|, collisions, failures), the figures and `<name>.rrd`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::adaptive;
use super::def::{cell_label, cell_values, Manifest, Task};
use super::figures;
use super::outcome::{by_group, outcomes, reached, Coverage, Group, Outcome};
use super::store::RunRecord;
use crate::config::Law;
use crate::error::{Error, FileError};
use crate::plot::{self, Curve, Dash, LinePlot};
use crate::record::blueprint::{vertical, view, Blueprint, Class};
use crate::record::{close, open_stream, write_atomic, Field, Partial, RrdSink, Table, Values};
use crate::stats::{mean, quantile};
use crate::study::folder::files;
use crate::style::{group_color, size_color};

/// |x_T| of each run on the full grid 0..=t_max, holding each run's last value after it
/// stopped (as the paper's curves do).
pub fn held_curves(records: &[&RunRecord], grid: f64, t_max: f64) -> Vec<Vec<f64>> {
    let k = (t_max / grid).round() as usize + 1;
    records
        .iter()
        .map(|r| {
            let mut c = r.x_T.clone();
            c.truncate(k);
            let last = r.summary.x_T_norm_final;
            c.resize(k, last);
            c
        })
        .collect()
}

/// Mean |x_T(t)| curves per group: ((cell, N, controller), curve).
pub fn mean_curves(manifest: &Manifest, records: &[RunRecord]) -> Vec<(Group, Vec<f64>)> {
    by_group(records)
        .into_iter()
        .map(|(g, rs)| {
            let curves = held_curves(&rs, manifest.grid, manifest.t_max);
            let k = curves.first().map_or(0, Vec::len);
            let m = (0..k)
                .map(|i| mean(&curves.iter().map(|c| c[i]).collect::<Vec<_>>()))
                .collect();
            (g, m)
        })
        .collect()
}

/// The grid statistics of one group: times, and mean, median, 10 % and 90 % quantiles.
struct Series {
    cell: usize,
    n_sheep: usize,
    controller: Law,
    runs: usize,
    times: Vec<f64>,
    stats: [Vec<f64>; 4],
    /// Fraction of the runs that have reached the stop radius by each time.
    reached: Vec<f64>,
}

const STATS: [&str; 4] = ["mean", "median", "p10", "p90"];

/// Writes `summary.csv`, `outcomes.csv`, the figures and `<name>.rrd` from the records;
/// returns the files and the values of `outcomes.csv`. `reproduce` holds the command that
/// reproduces each recorded failure (`--record-failures`); with it, `outcomes.csv` has a
/// `reproduce` column.
pub fn aggregate(
    manifest: &Manifest,
    records: &[RunRecord],
    out: &Path,
    reproduce: Option<&BTreeMap<Task, String>>,
) -> Result<(Vec<PathBuf>, Values), Error> {
    // An adaptive sweep's tables are made of the seeds each cell was judged on.
    let judged = adaptive::judge(manifest, records);
    let outcomes = outcomes(manifest, &judged);
    let cov = Coverage::of(manifest, &judged);
    let records = &judged.records[..];
    let series = grid_series(manifest, records);
    let mut files = Vec::new();
    let summary_path = out.join(files::SWEEP_SUMMARY);
    write_atomic(
        &summary_path,
        summary_csv(manifest, &series, &cov).as_bytes(),
    )?;
    files.push(summary_path);
    let oc_path = out.join(files::OUTCOMES);
    let groups = by_group(records);
    let table = outcomes_values(manifest, &outcomes, &groups, reproduce, &cov);
    write_atomic(&oc_path, table.csv().as_bytes())?;
    files.push(oc_path);
    if manifest.vary.is_empty() {
        files.extend(mean_plot(manifest, &series, out, &cov)?);
    } else {
        files.extend(figures::maps(manifest, &outcomes, out, &cov)?);
    }
    files.extend(figures::boxes(manifest, &outcomes, &groups, out, &cov)?);
    files.push(write_curves_rrd(manifest, &series, out)?);
    Ok((files, table))
}

/// The grid statistics of every group, with the fraction that has reached by each t.
fn grid_series(manifest: &Manifest, records: &[RunRecord]) -> Vec<Series> {
    by_group(records)
        .iter()
        .map(|((cell, n, c), rs)| {
            let curves = held_curves(rs, manifest.grid, manifest.t_max);
            let reach: Vec<Option<f64>> = rs
                .iter()
                .map(|r| reached(r).then_some(r.summary.t_end))
                .collect();
            let k = curves.first().map_or(0, Vec::len);
            let mut s = Series {
                cell: *cell,
                n_sheep: *n,
                controller: c.clone(),
                runs: rs.len(),
                times: Vec::with_capacity(k),
                stats: Default::default(),
                reached: Vec::with_capacity(k),
            };
            for i in 0..k {
                let t = i as f64 * manifest.grid;
                let at: Vec<f64> = curves.iter().map(|c| c[i]).collect();
                let stats = [
                    mean(&at),
                    quantile(&at, 0.5),
                    quantile(&at, 0.1),
                    quantile(&at, 0.9),
                ];
                for (col, v) in s.stats.iter_mut().zip(stats) {
                    col.push(v);
                }
                s.times.push(t);
                s.reached.push(
                    reach.iter().filter(|r| r.is_some_and(|x| x <= t)).count() as f64
                        / rs.len() as f64,
                );
            }
            s
        })
        .collect()
}

/// A table whose leading columns are the varied keys (none without `[sweep.vary]`), read from
/// the cell a row names.
fn vary_table<'c, R: 'c>(manifest: &'c Manifest, cell: fn(&R) -> usize) -> Table<'c, R> {
    manifest
        .vary
        .iter()
        .enumerate()
        .fold(Table::new(), |t, (k, v)| {
            t.column(v.key.as_str(), move |r: &R| {
                Field::Toml(cell_values(&manifest.vary, cell(r))[k].1.to_string().into())
            })
        })
}

fn summary_csv(manifest: &Manifest, series: &[Series], cov: &Coverage) -> String {
    // A row is one series at one of its times.
    type R<'a> = (&'a Series, usize);
    let rows: Vec<R> = series
        .iter()
        .flat_map(|s| (0..s.times.len()).map(move |i| (s, i)))
        .collect();
    let stat = |k: usize| move |(s, i): &R| Field::Num(s.stats[k][*i]);
    vary_table(manifest, |(s, _): &R| s.cell)
        .column("n_sheep", |(s, _): &R| Field::Int(s.n_sheep as u64))
        .column("controller", |(s, _): &R| s.controller.to_string().into())
        .column("t", |(s, i): &R| Field::Num(s.times[*i]))
        .column("runs", |(s, _): &R| Field::Int(s.runs as u64))
        .column(STATS[0], stat(0))
        .column(STATS[1], stat(1))
        .column(STATS[2], stat(2))
        .column(STATS[3], stat(3))
        .column("reached_fraction", |(s, i): &R| Field::Num(s.reached[*i]))
        .column_if(cov.is_partial(), "complete", |(s, _): &R| {
            cov.complete((s.cell, s.n_sheep), s.runs)
        })
        .render(&rows)
}

/// An adaptive sweep's columns of `outcomes.csv` (none for a fixed one): why each group
/// stopped and its paired verdict against the law it was compared with.
fn adaptive_columns<'c>(table: Table<'c, Outcome>, shown: bool) -> Table<'c, Outcome> {
    fn pairing(o: &Outcome) -> Option<&adaptive::Pairing> {
        o.adaptive.as_ref().and_then(|v| v.pairing.as_ref())
    }
    table
        .column_if(shown, "stopped", |o: &Outcome| {
            match o.adaptive.as_ref().and_then(|v| v.stop) {
                Some(s) => s.as_str().into(),
                None => "going on".into(),
            }
        })
        .column_if(shown, "versus", |o: &Outcome| {
            pairing(o).map_or(Field::Empty, |p| p.versus.to_string().into())
        })
        .column_if(shown, "won", |o: &Outcome| {
            Field::int_or_empty(pairing(o).map(|p| p.won))
        })
        .column_if(shown, "lost", |o: &Outcome| {
            Field::int_or_empty(pairing(o).map(|p| p.lost))
        })
        .column_if(shown, "e_value", |o: &Outcome| {
            Field::num_or_empty(pairing(o).map(|p| p.e_value))
        })
        .column_if(shown, "verdict", |o: &Outcome| {
            pairing(o).map_or(Field::Empty, |p| match p.better {
                Some(true) => "better".into(),
                Some(false) => "worse".into(),
                None => "undecided".into(),
            })
        })
}

fn outcomes_values(
    manifest: &Manifest,
    outcomes: &[Outcome],
    groups: &BTreeMap<Group, Vec<&RunRecord>>,
    reproduce: Option<&BTreeMap<Task, String>>,
    cov: &Coverage,
) -> Values {
    let x_t = |k: usize| move |o: &Outcome| Field::Num(o.final_x_t[k]);
    let adaptive = manifest.adaptive;
    // The commands that reproduce a group's recorded failures, `; `-separated.
    let commands = move |o: &Outcome| {
        let cmds: Vec<&str> = groups
            .get(&(o.cell, o.n_sheep, o.controller.clone()))
            .into_iter()
            .flatten()
            .filter_map(|r| reproduce?.get(&r.task).map(String::as_str))
            .collect();
        Field::Quoted(cmds.join("; ").into())
    };
    let table = vary_table(manifest, |o: &Outcome| o.cell)
        .column("n_sheep", |o: &Outcome| Field::Int(o.n_sheep as u64))
        .column("controller", |o: &Outcome| o.controller.to_string().into())
        .column("runs", |o: &Outcome| Field::Int(o.runs as u64))
        .column("reached", |o: &Outcome| Field::Int(o.reached as u64))
        .column("success_rate", |o: &Outcome| {
            Field::Num(o.reached as f64 / o.runs as f64)
        })
        // An adaptive sweep's interval is the confidence sequence, at its level, and says so.
        .column(
            if adaptive.is_some() {
                "success_lo"
            } else {
                "success_lo95"
            },
            |o: &Outcome| Field::Num(o.success_ci.0),
        )
        .column(
            if adaptive.is_some() {
                "success_hi"
            } else {
                "success_hi95"
            },
            |o: &Outcome| Field::Num(o.success_ci.1),
        )
        .column_if(adaptive.is_some(), "interval", move |_: &Outcome| {
            manifest.interval_name().into()
        })
        .column("time_to_reach_mean", |o: &Outcome| {
            Field::Num(o.time_to_reach_mean)
        })
        .column("time_to_reach_median", |o: &Outcome| {
            Field::Num(o.time_to_reach_median)
        })
        .column("final_x_T_median", x_t(0))
        .column("final_x_T_p10", x_t(1))
        .column("final_x_T_p90", x_t(2))
        .column("collisions", |o: &Outcome| Field::Int(o.collisions as u64))
        .column("failures", |o: &Outcome| Field::Int(o.failures as u64))
        .column("min_pair_distance", |o: &Outcome| {
            Field::Num(o.min_pair_distance)
        })
        .column("min_pair_distance_settled", |o: &Outcome| {
            Field::Num(o.min_pair_distance_settled)
        })
        .column("not_reached_seeds", |o: &Outcome| {
            let seeds: Vec<String> = o.not_reached_seeds.iter().map(u64::to_string).collect();
            seeds.join(" ").into()
        });
    adaptive_columns(table, adaptive.is_some())
        .column_if(reproduce.is_some(), "reproduce", commands)
        .column_if(cov.is_partial(), "complete", |o: &Outcome| {
            cov.complete((o.cell, o.n_sheep), o.runs)
        })
        .values(outcomes)
}

/// The columns of `outcomes.csv` a terminal shows, after the varied keys: success with its
/// interval (Wilson's or the confidence sequence, whichever the sweep has) and an adaptive
/// sweep's stops and verdicts.
const SCREEN_COLUMNS: [&str; 14] = [
    "n_sheep",
    "controller",
    "runs",
    "reached",
    "success_rate",
    "success_lo95",
    "success_hi95",
    "success_lo",
    "success_hi",
    "time_to_reach_median",
    "stopped",
    "verdict",
    "e_value",
    "complete",
];

/// An outcome table as a terminal shows it: the varied keys, then the screen columns.
pub fn screen_table(outcomes: &Values) -> String {
    let mut columns: Vec<&str> = outcomes
        .columns
        .iter()
        .take_while(|c| *c != "n_sheep")
        .map(String::as_str)
        .collect();
    columns.extend(SCREEN_COLUMNS);
    outcomes.text(&columns)
}

/// The values of `outcomes.csv` from a folder's records, without writing anything.
pub fn outcome_values(manifest: &Manifest, records: &[RunRecord]) -> Values {
    let judged = adaptive::judge(manifest, records);
    let outcomes = outcomes(manifest, &judged);
    let cov = Coverage::of(manifest, &judged);
    outcomes_values(manifest, &outcomes, &by_group(&judged.records), None, &cov)
}

/// Mean |x_T(t)|: solid for the proposed law, dashed for the baseline, one colour per N.
fn mean_plot(
    manifest: &Manifest,
    series: &[Series],
    out: &Path,
    cov: &Coverage,
) -> Result<Vec<PathBuf>, Error> {
    let mut sizes: Vec<usize> = series.iter().map(|s| s.n_sheep).collect();
    sizes.dedup();
    let curves: Vec<Curve> = series
        .iter()
        .map(|s| {
            let color = size_color(&sizes, s.n_sheep);
            Curve {
                label: format!("N = {}, {}", s.n_sheep, s.controller),
                color,
                dash: Dash::for_rank(manifest.law_rank(&s.controller)),
                markers: false,
                points: s
                    .times
                    .iter()
                    .copied()
                    .zip(s.stats[0].iter().copied())
                    .collect(),
                bars: Vec::new(),
                band: Vec::new(),
                notes: Vec::new(),
            }
        })
        .collect();
    let plot = LinePlot {
        title: format!(
            "{}: mean |x_T(t)| over {} ({})",
            cov.title(&manifest.name),
            cov.placements(series.iter().map(|s| s.runs)),
            manifest
                .controllers
                .iter()
                .enumerate()
                .map(|(i, l)| format!("{}: {l}", Dash::for_rank(i).name()))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        x_label: "t".into(),
        y_label: "mean |x_T|".into(),
        log_x: false,
        log_y: false,
        curves,
    };
    Ok(plot::lines(&out.join(&manifest.name), &plot)?)
}

fn write_curves_rrd(manifest: &Manifest, series: &[Series], out: &Path) -> Result<PathBuf, Error> {
    let (partial, _) = Partial::create_held(&out.join(format!("{}.rrd", manifest.name)))?;
    let path = partial.path().to_path_buf();
    let sink = RrdSink {
        file: Some(partial.partial().to_path_buf()),
        viewer: None,
    };
    let rec = open_stream(&sink, &manifest.name, &manifest.name)?;
    let base = |s: &Series| {
        if manifest.vary.is_empty() {
            format!("sweep/{}/N{}", s.controller, s.n_sheep)
        } else {
            format!("sweep/c{}/{}/N{}", s.cell, s.controller, s.n_sheep)
        }
    };
    let means: Vec<String> = series
        .iter()
        .map(|s| format!("+ /{}/mean", base(s)))
        .collect();
    let means: Vec<&str> = means.iter().map(String::as_str).collect();
    Blueprint {
        id: manifest.name.clone(),
        root: vertical(vec![
            (
                view(Class::TimeSeries, "mean |x_T|", "/sweep", &means).node(),
                1.0,
            ),
            (
                view(
                    Class::TimeSeries,
                    "mean, median and 10–90 % band",
                    "/sweep",
                    &["+ /sweep/**"],
                )
                .node(),
                1.0,
            ),
        ]),
    }
    .send(&rec)?;
    let err = |e: &dyn std::fmt::Display| {
        FileError::new("write", &path, std::io::Error::other(e.to_string()))
    };
    let mut sizes: Vec<usize> = series.iter().map(|s| s.n_sheep).collect();
    sizes.dedup();
    for s in series {
        let (n, c) = (s.n_sheep, &s.controller);
        // One colour per N, as in the PNG; each law after the first a shade lighter.
        let rgb = group_color(&sizes, n, manifest.law_rank(c));
        let cell = if manifest.vary.is_empty() {
            String::new()
        } else {
            format!("{} ", cell_label(&manifest.vary, s.cell))
        };
        for (stat, col) in STATS.iter().zip(&s.stats) {
            let entity = format!("{}/{stat}", base(s));
            rec.log_static(
                entity.as_str(),
                &rerun::SeriesLines::new()
                    .with_names([format!("{cell}N={n} {c} {stat}")])
                    .with_colors([rerun::Color::from_rgb(rgb[0], rgb[1], rgb[2])]),
            )
            .map_err(|e| err(&e))?;
            let scalars = rerun::Scalars::new(col.iter().copied())
                .columns_of_unit_batches()
                .map_err(|e| err(&e))?;
            rec.send_columns(
                entity.as_str(),
                [rerun::TimeColumn::new_duration_secs(
                    "sim_time",
                    s.times.iter().copied(),
                )],
                scalars,
            )
            .map_err(|e| err(&e))?;
        }
    }
    close(&rec, &partial)?;
    Ok(path)
}
