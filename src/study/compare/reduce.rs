//! A comparison's runs reduced: each placement's reference error (its check against it), and
//! each grid point's cell (its runs against their placements' references: medians and
//! spreads over the placements).

use super::measure::{errors, PlacementRuns};
use super::{Cell, Errors, Norm, SeedRow, AT_REFERENCE};
use crate::run::SolverStats;
use crate::stats::quantile;
use crate::study::v_rises::VRises;

/// The cells, in grid order, and each placement's reference error (NaN where the check did
/// not finish).
pub(super) fn reduce(
    grid: &[super::GridPoint],
    n: usize,
    targets: &[usize],
    norm: Norm,
    placements: &[PlacementRuns],
) -> (Vec<Cell>, Vec<f64>) {
    let reference_errors: Vec<f64> = placements
        .iter()
        .map(|p| {
            if p.check.summary.stop_reason.is_complete() {
                errors(n, targets, &p.check, &p.reference).get(norm)
            } else {
                f64::NAN
            }
        })
        .collect();
    let reference_error = quantile(&reference_errors, 0.5);
    let cells = grid
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let rows: Vec<SeedRow> = placements
                .iter()
                .zip(&reference_errors)
                .map(|(p, &reference_error)| {
                    let m = &p.cells[i];
                    SeedRow {
                        label: g.label(),
                        seed: p.seed,
                        summary: m.summary.clone(),
                        errors: errors(n, targets, m, &p.reference),
                        walls: m.walls.clone(),
                        v_rises: VRises::of(&m.trace.samples),
                        reference_error,
                    }
                })
                .collect();
            cell(g.clone(), rows, norm, reference_error)
        })
        .collect();
    let mut cells: Vec<Cell> = cells;
    mark_floors(&mut cells, norm);
    (cells, reference_errors)
}

/// Marks the cells past their method's floor ([`past_floor`]), each (method, dynamics) apart.
fn mark_floors(cells: &mut [Cell], norm: Norm) {
    let mut keys: Vec<(crate::integrate::Method, &'static str)> = Vec::new();
    for c in cells.iter() {
        let k = (c.point.spec.method(), c.point.dynamics.name());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for key in keys {
        let mine: Vec<usize> = (0..cells.len())
            .filter(|&i| (cells[i].point.spec.method(), cells[i].point.dynamics.name()) == key)
            .collect();
        let points: Vec<(f64, Option<f64>)> = mine
            .iter()
            .map(|&i| {
                let c = &cells[i];
                let e = c.errors.get(norm);
                (
                    c.point.setting,
                    (c.failures == 0 && e.is_finite()).then_some(e),
                )
            })
            .collect();
        for (&i, past) in mine.iter().zip(past_floor(&points)) {
            cells[i].past_floor = past;
        }
    }
}

/// Which of one method's points (its setting, dt or tolerance, and its error where it
/// finished) lie past its floor: going from the loosest setting to the tightest, the first
/// finished point whose error did not fall below the previous finished point's, and every
/// tighter one. There the error is the round-off's or the reference's, not the method's: a
/// fit through it reports an order the method does not have (rk4's 1.4e-5 → 2.4e-5 at dt/2
/// on a team gave 2.59). Unfinished points are never marked.
pub(super) fn past_floor(points: &[(f64, Option<f64>)]) -> Vec<bool> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[b].0.total_cmp(&points[a].0));
    let mut marks = vec![false; points.len()];
    let (mut last, mut past) = (f64::INFINITY, false);
    for i in order {
        if let Some(e) = points[i].1 {
            past = past || e >= last;
            marks[i] = past;
            last = e;
        }
    }
    marks
}

/// A cell's rows reduced: medians and spreads over the placements.
fn cell(point: super::GridPoint, rows: Vec<SeedRow>, norm: Norm, reference_error: f64) -> Cell {
    let median = |v: Vec<f64>| quantile(&v, 0.5);
    let lo_hi = |v: &[f64]| (quantile(v, 0.0), quantile(v, 1.0));
    let errs: Vec<&Errors> = rows.iter().map(|r| &r.errors).collect();
    let errors = Errors::map(&errs, |v| quantile(v, 0.5));
    let drawn: Vec<f64> = rows.iter().map(|r| r.errors.get(norm)).collect();
    let mins: Vec<f64> = rows.iter().map(SeedRow::wall_min).collect();
    let count = |f: fn(&SolverStats) -> Option<u64>| {
        let v: Vec<f64> = rows
            .iter()
            .filter_map(|r| f(&r.summary.stats))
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
        past_floor: false,
        min_pair_distance: rows
            .iter()
            .map(|r| r.summary.min_pair_distance)
            .fold(f64::INFINITY, f64::min),
        v_rises,
        point,
        rows,
    }
}

#[cfg(test)]
mod tests {
    use super::past_floor;

    #[test]
    fn a_point_whose_error_rose_when_the_step_was_halved_and_every_tighter_one_are_past_the_floor()
    {
        // rk4 at dt 4e-2 … 5e-3: falls as dt⁴, then rises at dt/2 (round-off, the reference).
        let pts = [
            (4e-2, Some(2.3e-3)),
            (2e-2, Some(1.43e-5)),
            (1e-2, Some(2.40e-5)),
            (5e-3, Some(1.0e-6)),
        ];
        assert_eq!(past_floor(&pts), [false, false, true, true]);
        // In any order of the grid, and an unfinished cell is skipped, not marked.
        let pts = [
            (1e-2, Some(1e-6)),
            (4e-2, None),
            (2e-2, Some(1e-4)),
            (8e-2, Some(1e-2)),
        ];
        assert_eq!(past_floor(&pts), [false, false, false, false]);
        // An error that stays put is past the floor too.
        assert_eq!(
            past_floor(&[(1e-3, Some(1e-8)), (1e-4, Some(1e-8))]),
            [false, true]
        );
    }
}
