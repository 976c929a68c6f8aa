//! A sweep's pictures of its outcomes: success-rate and final-|x_T| maps over the first two
//! varied keys (one panel per size, controller and value of any further key), rates against
//! a single varied key with their intervals, and box plots of final |x_T| and time to reach
//! per group.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::def::{cell_indices, cell_label, Manifest};
use super::outcome::{reached, Coverage, Group, Outcome};
use super::store::RunRecord;
use crate::config::Law;
use crate::error::Error;
use crate::plot::{self, BoxPlot, BoxRow, Curve, Dash, HeatMap, LinePlot};
use crate::record::plain;

/// One colour per (N, controller) group: per N from the palette, each law after the sweep's
/// first a shade lighter (the baseline of Fig. 2 half-way to white).
fn group_color(manifest: &Manifest, sizes: &[usize], n: usize, law: &Law) -> [u8; 3] {
    crate::style::group_color(sizes, n, manifest.law_rank(law))
}

fn sizes(outcomes: &[Outcome]) -> Vec<usize> {
    let mut s: Vec<usize> = outcomes.iter().map(|o| o.n_sheep).collect();
    s.sort_unstable();
    s.dedup();
    s
}

/// The maps (two or more varied keys, or one that is not a number) or the curves against the
/// one varied key: `<name>-success.{png,svg}` and `<name>-final.{png,svg}`.
pub fn maps(
    manifest: &Manifest,
    outcomes: &[Outcome],
    out: &Path,
    cov: &Coverage,
) -> Result<Vec<PathBuf>, Error> {
    let vary = &manifest.vary;
    let numeric: Option<Vec<f64>> = vary
        .first()
        .and_then(|v| v.values.iter().map(|x| x.parse::<f64>().ok()).collect());
    match (vary.len(), numeric) {
        (0, _) => Ok(Vec::new()),
        (1, Some(xs)) => curves(manifest, outcomes, &xs, out, cov),
        _ => heat(manifest, outcomes, out, cov),
    }
}

/// Success rate (band: its interval, [`Manifest::interval_name`]) and median final |x_T| (10–90 % band) against the varied
/// key, one curve per (N, controller).
fn curves(
    manifest: &Manifest,
    outcomes: &[Outcome],
    xs: &[f64],
    out: &Path,
    cov: &Coverage,
) -> Result<Vec<PathBuf>, Error> {
    let key = &manifest.vary[0];
    let sizes = sizes(outcomes);
    let mut groups: BTreeMap<(usize, Law), Vec<&Outcome>> = BTreeMap::new();
    for o in outcomes {
        groups
            .entry((o.n_sheep, o.controller.clone()))
            .or_default()
            .push(o);
    }
    let curve = |n: usize, law: &Law, os: &[&Outcome], f: &dyn Fn(&Outcome) -> (f64, f64, f64)| {
        let mut pts: Vec<(f64, (f64, f64, f64))> = os.iter().map(|o| (xs[o.cell], f(o))).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        Curve {
            label: format!("N = {n}, {law}"),
            color: group_color(manifest, &sizes, n, law),
            dash: Dash::for_rank(manifest.law_rank(law)),
            markers: true,
            points: pts.iter().map(|(x, v)| (*x, v.0)).collect(),
            bars: Vec::new(),
            band: pts.iter().map(|(_, v)| (v.1, v.2)).collect(),
            notes: Vec::new(),
        }
    };
    let rate = |o: &Outcome| {
        (
            o.reached as f64 / o.runs as f64,
            o.success_ci.0,
            o.success_ci.1,
        )
    };
    let finals = |o: &Outcome| (o.final_x_t[0], o.final_x_t[1], o.final_x_t[2]);
    let placements = cov.placements(outcomes.iter().map(|o| o.runs));
    let name = cov.title(&manifest.name);
    // Values spread over two decades or more (a period, a tolerance) read on a log axis.
    let (lo, hi) = xs.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
        (lo.min(x), hi.max(x))
    });
    let log_x = lo > 0.0 && hi / lo >= 100.0;
    let plots = [
        LinePlot {
            title: format!(
                "{name}: success rate ({placements}; band: {})",
                manifest.interval_name()
            ),
            x_label: key.key.clone(),
            log_x,
            y_label: format!("fraction reaching |x_T| < {}", manifest.stop_radius),
            curves: groups
                .iter()
                .map(|((n, l), os)| curve(*n, l, os, &rate))
                .collect(),
            ..LinePlot::default()
        },
        LinePlot {
            title: format!("{name}: final |x_T| (median; band: 10–90 %)"),
            x_label: key.key.clone(),
            y_label: "final |x_T|".into(),
            log_x,
            log_y: true,
            curves: groups
                .iter()
                .map(|((n, l), os)| curve(*n, l, os, &finals))
                .collect(),
        },
    ];
    Ok(plot::lines_side_by_side(
        &out.join(format!("{}-success", manifest.name)),
        &plots,
    )?)
}

/// Outcomes by heat-map panel: (N, law, indices of the keys beyond the first two).
type Panels<'o> = BTreeMap<(usize, Law, Vec<usize>), Vec<&'o Outcome>>;

/// The heat maps' panels: the outcomes grouped by (N, law, indices of the varied keys beyond
/// the first two).
fn panels<'o>(manifest: &Manifest, outcomes: &'o [Outcome]) -> Panels<'o> {
    let mut panels = Panels::new();
    for o in outcomes {
        let idx = cell_indices(&manifest.vary, o.cell);
        let rest = idx.get(2..).map(<[usize]>::to_vec).unwrap_or_default();
        panels
            .entry((o.n_sheep, o.controller.clone(), rest))
            .or_default()
            .push(o);
    }
    panels
}

/// The colour range of the final-|x_T| maps (a log scale): from the smallest positive median
/// or the stop radius, whichever is smaller, to the largest median, at least a decade.
fn final_range(manifest: &Manifest, outcomes: &[Outcome]) -> (f64, f64) {
    let finals: Vec<f64> = outcomes
        .iter()
        .map(|o| o.final_x_t[0])
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let lo = finals
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .min(manifest.stop_radius);
    let hi = finals.iter().copied().fold(0.0, f64::max).max(lo * 10.0);
    (lo, hi)
}

/// Maps over the first two varied keys (the first along x; a single non-numeric key gives
/// one row): one panel per N, controller and combination of the further keys.
fn heat(
    manifest: &Manifest,
    outcomes: &[Outcome],
    out: &Path,
    cov: &Coverage,
) -> Result<Vec<PathBuf>, Error> {
    let vary = &manifest.vary;
    let (kx, ky) = (&vary[0], vary.get(1));
    let ny = ky.map_or(1, |k| k.values.len());
    let panels = panels(manifest, outcomes);
    let title = |n: usize, law: &Law, rest: &[usize], os: &[&Outcome]| {
        let extra: Vec<String> = rest
            .iter()
            .zip(vary.iter().skip(2))
            .map(|(i, k)| format!(", {}={}", k.short(), plain(&k.values[*i])))
            .collect();
        let partial = if cov.is_partial() { " (partial)" } else { "" };
        format!(
            "N = {n}, {law}{}, {}{partial}",
            extra.concat(),
            cov.placements(os.iter().map(|o| o.runs))
        )
    };
    let build = |what: &str,
                 value: &dyn Fn(&Outcome) -> f64,
                 text: &dyn Fn(&Outcome) -> (String, String),
                 range: (f64, f64),
                 log: bool| {
        panels
            .iter()
            .map(|((n, law, rest), os)| {
                let mut values = vec![vec![f64::NAN; kx.values.len()]; ny];
                let mut texts = vec![vec![(String::new(), String::new()); kx.values.len()]; ny];
                for o in os {
                    let idx = cell_indices(vary, o.cell);
                    let (i, j) = (idx[0], idx.get(1).copied().unwrap_or(0));
                    values[j][i] = value(o);
                    texts[j][i] = text(o);
                }
                HeatMap {
                    title: format!("{what}: {}", title(*n, law, rest, os)),
                    x_label: kx.key.clone(),
                    y_label: ky.map_or(String::new(), |k| k.key.clone()),
                    x_ticks: kx.values.iter().map(|v| plain(v).to_string()).collect(),
                    y_ticks: ky.map_or(vec![String::new()], |k| {
                        k.values.iter().map(|v| plain(v).to_string()).collect()
                    }),
                    values,
                    text: texts,
                    range,
                    log,
                }
            })
            .collect::<Vec<_>>()
    };
    let cols = panels.len().min(if kx.values.len() > 6 { 2 } else { 3 });
    let rate = |o: &Outcome| o.reached as f64 / o.runs as f64;
    let success = build(
        "success rate",
        &rate,
        &|o| {
            (
                format!("{:.2}", rate(o)),
                format!("{}/{}", o.reached, o.runs),
            )
        },
        (0.0, 1.0),
        false,
    );
    let fin = build(
        "median final |x_T|",
        &|o| o.final_x_t[0],
        &|o| (format!("{:.2}", o.final_x_t[0]), String::new()),
        final_range(manifest, outcomes),
        true,
    );
    let mut files = plot::heatmaps(
        &out.join(format!("{}-success", manifest.name)),
        &success,
        cols,
    )?;
    files.extend(plot::heatmaps(
        &out.join(format!("{}-final", manifest.name)),
        &fin,
        cols,
    )?);
    Ok(files)
}

/// Box plots of final |x_T| (every run) and of the time to reach (the runs that reached),
/// one row per group: `<name>-boxes.{png,svg}`.
pub fn boxes(
    manifest: &Manifest,
    outcomes: &[Outcome],
    groups: &BTreeMap<Group, Vec<&RunRecord>>,
    out: &Path,
    cov: &Coverage,
) -> Result<Vec<PathBuf>, Error> {
    let sizes = sizes(outcomes);
    let name = cov.title(&manifest.name);
    let label = |(cell, n, law): &Group| {
        let c = if manifest.vary.is_empty() {
            String::new()
        } else {
            format!("{} · ", cell_label(&manifest.vary, *cell))
        };
        format!("{c}N={n} {law}")
    };
    let rows = |f: &dyn Fn(&RunRecord) -> Option<f64>| -> Vec<BoxRow> {
        groups
            .iter()
            .map(|(g, rs)| {
                let values: Vec<f64> = rs.iter().filter_map(|r| f(r)).collect();
                BoxRow {
                    label: format!("{} ({})", label(g), values.len()),
                    values,
                    color: group_color(manifest, &sizes, g.1, &g.2),
                }
            })
            .collect()
    };
    let plots = [
        BoxPlot {
            title: format!("{name}: final |x_T| (dashed: the stop radius)"),
            x_label: "final |x_T|".into(),
            log_x: true,
            rows: rows(&|r| Some(r.summary.x_T_norm_final)),
            marker: Some(manifest.stop_radius),
        },
        BoxPlot {
            title: format!("{name}: time to reach (runs that reached)"),
            x_label: "t at |x_T| < stop radius".into(),
            log_x: false,
            rows: rows(&|r| reached(r).then_some(r.summary.t_end)),
            marker: None,
        },
    ];
    Ok(plot::boxplots(
        &out.join(format!("{}-boxes", manifest.name)),
        &plots,
    )?)
}
