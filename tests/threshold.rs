//! Threshold studies (`shepherd threshold`, `study::threshold`): a threshold known in closed
//! form is found to the tolerance, the ends of the range are reported as such, a non-monotone
//! outcome is reported with every flip, a key of whole numbers is searched over integers (and
//! its smallest value reaching a success rate found with its confidence), and a study killed
//! part-way resumes to the same files.

mod common;

use std::path::Path;
use std::process::Command;

use shepherd::config::Experiment;
use shepherd::run::Limits;
use shepherd::study::threshold::{find, run_threshold, smallest, ThresholdDef, Until, Verdict};
use shepherd::study::Ensemble;

fn exp(sets: &[&str]) -> Experiment {
    Experiment::load(
        None,
        &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
    )
    .unwrap()
}

/// Two sheep and a shepherd too weak (γ1 = 10⁻⁹) and too far to matter: the pair's distance r
/// obeys ṙ = 2(−m_a·r + m_b/r) beyond ℓ_b, so it settles at r* = √(m_b/m_a) from above, and
/// `min_pair_distance > d` first holds at m_b = m_a·d².
fn pair() -> Experiment {
    exp(&[
        "scenario.n_sheep=2",
        "scenario.shepherd_start=[1000.0, 1000.0]",
        "model.gamma1=1e-9",
        "controller.law=\"farthest\"",
        "run.t_max=4",
    ])
}

#[test]
fn a_threshold_known_in_closed_form_is_found_to_the_tolerance() {
    let base = pair();
    let (d, tol) = (0.3, 1e-4);
    let expected = base.model.m_a * d * d;
    let def = ThresholdDef::new(
        &base,
        "model.m_b",
        (0.1, 3.0),
        false,
        Until::parse(&format!("min_pair_distance>{d}")).unwrap(),
        vec![1, 2, 3],
        None,
        tol,
        5,
    )
    .unwrap();
    for p in def.placements() {
        let r = find(&def, p, &Limits::default()).unwrap().unwrap();
        assert_eq!(r.verdict, Verdict::Found, "{r:?}");
        let (a, b) = r.bracket.unwrap();
        assert!(
            a < expected && expected <= b * (1.0 + 1e-9),
            "{expected} not in [{a}, {b}]"
        );
        assert!((b - a) <= tol * b, "[{a}, {b}] wider than the tolerance");
        assert_eq!(r.flips.len(), 1, "{r:?}");
        // A scan of 5 points and a bisection: far fewer runs than a grid of this accuracy.
        let grid = ((3.0 - 0.1) / (tol * expected)).ceil() as usize;
        assert!(r.runs < 30 && grid > 1000, "{} runs", r.runs);
    }
}

#[test]
fn the_ends_of_the_range_are_reported_as_such() {
    let base = pair();
    let study = |range, log| {
        ThresholdDef::new(
            &base,
            "model.m_b",
            range,
            log,
            Until::parse("min_pair_distance>0.3").unwrap(),
            vec![1],
            None,
            1e-2,
            3,
        )
        .unwrap()
    };
    let p = study((1.0, 2.0), false).placements()[0];
    let below = find(&study((1.0, 2.0), false), p, &Limits::default())
        .unwrap()
        .unwrap();
    assert_eq!(below.verdict, Verdict::BelowRange);
    assert_eq!(below.threshold, Some(1.0));
    let above = find(&study((0.1, 0.5), true), p, &Limits::default())
        .unwrap()
        .unwrap();
    assert_eq!(above.verdict, Verdict::AboveRange);
    assert_eq!((above.threshold, above.runs), (None, 3));
}

#[test]
fn a_key_of_whole_numbers_is_searched_over_integers_to_neighbours() {
    // Shepherds of the baseline, all on the one target, N = 10: at t = 5 the target is the
    // nearer its goal the more shepherds push it (|x_T| falls with M on these placements), so
    // `x_T_norm_final<11.3` first holds at some M, found by bisection from a scan of the two
    // ends alone. It must be the smallest M where the outcome holds, run by run.
    let base = exp(&["controller.law=\"farthest\"", "run.t_max=5"]);
    let until = Until::parse("x_T_norm_final<11.3").unwrap();
    let def = ThresholdDef::new(
        &base,
        "scenario.n_shepherds",
        (1.0, 8.0),
        false,
        until.clone(),
        vec![1, 2, 3],
        None,
        1e-2,
        2,
    )
    .unwrap();
    assert_eq!(def.scan_values(), vec![1.0, 8.0]);
    let holds = |n: usize, seed: u64, m: usize| {
        let e = def.experiment_at(n, seed, m as f64).unwrap();
        assert_eq!(e.n_shepherds(), m);
        let s = e
            .run(&mut shepherd::observe::Trace::default(), &Limits::default())
            .unwrap();
        until.holds(&s).unwrap()
    };
    let mut thresholds = Vec::new();
    for p in def.placements() {
        let r = find(&def, p, &Limits::default()).unwrap().unwrap();
        assert_eq!(r.verdict, Verdict::Found, "{r:?}");
        let (a, b) = r.bracket.unwrap();
        assert!(
            a.fract() == 0.0 && b == a + 1.0,
            "not neighbours: [{a}, {b}]"
        );
        let smallest = (1..=8).find(|&m| holds(p.n_sheep, p.seed, m)).unwrap();
        assert_eq!(r.threshold, Some(smallest as f64), "{r:?}");
        // Two ends and a bisection of 1..8: at most 2 + 3 runs, every one at a whole M.
        assert!(r.runs <= 5, "{} runs", r.runs);
        thresholds.push(smallest);
    }
    // The placements differ, so the search did not find one value by luck.
    thresholds.dedup();
    assert!(thresholds.len() > 1, "{thresholds:?}");
    // Its table reads whole numbers as whole numbers (`3`, not `3e0`).
    let records: Vec<_> = def
        .placements()
        .into_iter()
        .map(|p| find(&def, p, &Limits::default()).unwrap().unwrap())
        .collect();
    let table = shepherd::study::threshold::quantile_values(&def, &records).csv();
    let cells = |k: usize| -> Vec<String> {
        table
            .lines()
            .nth(k)
            .unwrap()
            .split(',')
            .map(str::to_string)
            .collect()
    };
    let median = cells(0).iter().position(|c| c == "median").unwrap();
    let m: f64 = cells(1)[median].parse().unwrap();
    assert!(
        m.fract() == 0.0 && !cells(1)[median].contains('e'),
        "{table}"
    );
    // A range with an end that is not whole is refused, naming the key.
    let err = ThresholdDef::new(
        &base,
        "scenario.n_shepherds",
        (1.5, 4.0),
        false,
        until,
        vec![1],
        None,
        1e-2,
        3,
    )
    .unwrap_err();
    assert!(
        err.message
            .contains("scenario.n_shepherds takes whole numbers"),
        "{}",
        err.message
    );
}

#[test]
fn the_smallest_team_reaching_a_rate_is_the_smallest_m_where_enough_placements_hold() {
    // The baseline's shepherds on one target at t = 5 (the test above): per placement the
    // outcome holds from some M on. Over 8 placements, the smallest M at which at least 60 %
    // hold must be the brute force's, run by run, with the confidence sequence's interval of
    // the counts there and one below.
    let base = exp(&["controller.law=\"farthest\"", "run.t_max=5"]);
    let until = Until::parse("x_T_norm_final<11.3").unwrap();
    let seeds: Vec<u64> = (1..=8).collect();
    let def = ThresholdDef::new(
        &base,
        "scenario.n_shepherds",
        (1.0, 6.0),
        false,
        until.clone(),
        seeds.clone(),
        None,
        1e-2,
        2,
    )
    .unwrap()
    .with_rate(0.6)
    .unwrap();
    // Every value of the range is run.
    assert_eq!(def.scan_values(), vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let records: Vec<_> = def
        .placements()
        .into_iter()
        .map(|p| find(&def, p, &Limits::default()).unwrap().unwrap())
        .collect();
    let holding = |m: usize| {
        seeds
            .iter()
            .filter(|&&seed| {
                let e = def.experiment_at(10, seed, m as f64).unwrap();
                let s = e
                    .run(&mut shepherd::observe::Trace::default(), &Limits::default())
                    .unwrap();
                until.holds(&s).unwrap()
            })
            .count() as u64
    };
    let counts: Vec<u64> = (1..=6).map(holding).collect();
    let want = (1..=6)
        .find(|&m| counts[m - 1] as f64 >= 0.6 * 8.0)
        .unwrap();
    let got = &smallest(&def, &records)[0];
    assert_eq!(
        got.value,
        Some(want as f64),
        "{got:?} against counts {counts:?}"
    );
    let ci = |s: u64| (s, shepherd::stats::sequential::interval(s, 8, 0.95));
    assert_eq!(got.at, Some(ci(counts[want - 1])));
    assert_eq!(got.below, (want > 1).then(|| ci(counts[want - 2])));
    // Eight placements cannot show a rate ≥ 0.6 at 95 %: the answer says so.
    assert_eq!(got.verdict, "undecided");
    // Refused: a rate outside (0, 1), a key of real numbers, a range too long to run whole.
    let study = |key: &str, range| {
        ThresholdDef::new(
            &base,
            key,
            range,
            false,
            until.clone(),
            vec![1],
            None,
            1e-2,
            3,
        )
        .unwrap()
    };
    for (def, p, says) in [
        (
            study("scenario.n_shepherds", (1.0, 4.0)),
            1.5,
            "--rate 1.5: a success rate in (0, 1)",
        ),
        (
            study("model.gamma1", (1.0, 4.0)),
            0.9,
            "needs a key of whole numbers",
        ),
        (
            study("scenario.n_shepherds", (1.0, 200.0)),
            0.9,
            "has 200 values",
        ),
    ] {
        let e = def.with_rate(p).unwrap_err();
        assert!(e.message.contains(says), "{}", e.message);
    }
}

fn csv(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("thresholds.csv")).unwrap()
}

#[test]
fn a_study_killed_part_way_resumes_to_the_same_files() {
    let dir = tempfile::tempdir().unwrap();
    let args = |out: &Path| -> Vec<String> {
        [
            "threshold",
            "--set",
            "scenario.n_sheep=2",
            "--set",
            "scenario.shepherd_start=[1000.0, 1000.0]",
            "--set",
            "model.gamma1=1e-9",
            "--controller",
            "farthest",
            "--t-max",
            "4",
            "--key",
            "model.m_b",
            "--range",
            "0.1,3",
            "--until",
            "min_pair_distance>0.3",
            "--seeds",
            "1..30",
            "--tol",
            "1e-6",
            "-j",
            "1",
            "--quiet",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([out.display().to_string()])
        .collect()
    };
    let whole = dir.path().join("whole");
    common::succeed(Command::new(env!("CARGO_BIN_EXE_shepherd")).args(args(&whole)));
    // Killed once a placement is recorded, then run again.
    let part = dir.path().join("part");
    let child =
        common::Reaped::spawn(Command::new(env!("CARGO_BIN_EXE_shepherd")).args(args(&part)))
            .unwrap();
    let log = part.join("thresholds.jsonl");
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&log).map_or(0, |s| s.lines().count()) < 1 {
        assert!(t0.elapsed().as_secs() < 60, "no placement recorded");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    drop(child);
    let done = std::fs::read_to_string(&log).unwrap().lines().count();
    assert!(
        done < 8,
        "the kill came too late to test a resume ({done} done)"
    );
    let again = common::succeed(Command::new(env!("CARGO_BIN_EXE_shepherd")).args(args(&part)));
    let said = String::from_utf8_lossy(&again.stdout);
    assert!(said.contains("30 of 30 placements done"), "{said}");
    assert_eq!(csv(&part), csv(&whole));
    assert_eq!(
        std::fs::read(part.join("quantiles.csv")).unwrap(),
        std::fs::read(whole.join("quantiles.csv")).unwrap()
    );
    // A different study in the same folder is refused.
    let mut other = args(&part);
    let i = other.iter().position(|a| a == "0.1,3").unwrap();
    other[i] = "0.2,3".into();
    let refused = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args(other)
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("different threshold study"));
}

#[test]
fn the_study_writes_its_tables_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let base = pair();
    let def = ThresholdDef::new(
        &base,
        "model.m_b",
        (0.1, 3.0),
        true,
        Until::parse("min_pair_distance>0.3").unwrap(),
        vec![1, 2],
        Some(vec![2, 3]),
        1e-3,
        4,
    )
    .unwrap();
    let ens = Ensemble::new(Some(2), Ensemble::no_interrupt());
    let r = run_threshold(&def, dir.path(), &ens, true, false).unwrap();
    assert_eq!((r.total, r.ran), (4, 4));
    let t = csv(dir.path());
    assert_eq!(t.lines().count(), 5, "{t}");
    assert!(t.starts_with("n_sheep,seed,verdict,threshold,"));
    let q = std::fs::read_to_string(dir.path().join("quantiles.csv")).unwrap();
    assert_eq!(q.lines().count(), 3, "{q}");
    for f in ["thresholds.png", "thresholds.svg"] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    // Both ends of each found bracket, recorded.
    let brackets: Vec<_> = std::fs::read_dir(dir.path().join("brackets"))
        .unwrap()
        .collect();
    let found = r
        .records
        .iter()
        .filter(|r| r.verdict == Verdict::Found)
        .count();
    assert_eq!(brackets.len(), 4 * found);
}

#[test]
fn a_non_monotone_outcome_is_reported_with_every_flip() {
    // The farthest baseline circles the goal: |x_T(t)| rises and falls, so whether it is below
    // 1.5 at the end of a run flips back and forth with run.t_max.
    let base = exp(&["controller.law=\"farthest\""]);
    let bound = 1.5;
    // The flips, independently: one long run's |x_T| samples, where they cross the bound.
    let long = base
        .with(|s| {
            s.run.t_max = 60.0;
            s.run.output_interval = 0.01;
        })
        .unwrap();
    let trace = shepherd::run::run_experiment(
        &long,
        shepherd::run::RunRequest {
            keep: shepherd::run::Keep::Scalars,
            ..Default::default()
        },
    )
    .unwrap()
    .trace
    .unwrap();
    let (lo, hi) = (36.0, 56.0);
    let crossings: Vec<(f64, bool)> = trace
        .samples
        .windows(2)
        .filter(|w| w[0].t >= lo && w[1].t <= hi)
        .filter(|w| (w[0].target_distance < bound) != (w[1].target_distance < bound))
        .map(|w| (w[1].t, w[1].target_distance < bound))
        .collect();
    assert!(crossings.len() >= 4, "{crossings:?}");
    let def = ThresholdDef::new(
        &base,
        "run.t_max",
        (lo, hi),
        false,
        Until::parse(&format!("x_T_norm_final<{bound}")).unwrap(),
        vec![base.seed().unwrap()],
        None,
        1e-4,
        41,
    )
    .unwrap();
    let r = find(&def, def.placements()[0], &Limits::default())
        .unwrap()
        .unwrap();
    assert_eq!(
        r.flips.len(),
        crossings.len(),
        "{:?} vs {crossings:?}",
        r.flips
    );
    for (f, (t, rising)) in r.flips.iter().zip(&crossings) {
        assert_eq!(f.rising, *rising, "{f:?} vs {t}");
        assert!(
            f.a >= t - 0.02 && f.b <= t + 0.02,
            "{f:?} vs the trace's crossing at {t}"
        );
        assert!(f.b - f.a <= 1e-4 * f.b);
    }
    // The threshold is the first rise; the later flips are reported, not hidden.
    let first = crossings.iter().find(|c| c.1).unwrap().0;
    assert!((r.threshold.unwrap() - first).abs() <= 0.02);
    assert_eq!(r.verdict, Verdict::Found);
}

#[test]
fn a_run_that_fails_leaves_its_placement_failed_with_the_reason() {
    // A step limit no run can live with: the outcome at the first value is unknown, not "no".
    let base = exp(&["integrator.max_steps=3"]);
    let def = ThresholdDef::new(
        &base,
        "model.K1",
        (1.5, 3.0),
        false,
        Until::Reached,
        vec![1],
        None,
        1e-2,
        3,
    )
    .unwrap();
    let r = find(&def, def.placements()[0], &Limits::default())
        .unwrap()
        .unwrap();
    assert_eq!((r.verdict, r.runs, r.threshold), (Verdict::Failed, 1, None));
    let why = r.failure.unwrap();
    assert!(
        why.starts_with("model.K1 = 1.5: ") && why.contains("max_steps"),
        "{why}"
    );
}
