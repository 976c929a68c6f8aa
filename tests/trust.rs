//! Nothing silently wrong in a study: a law's own failures named as the law's, records
//! resumed only with the law that made them, partial tables and figures that say so, and
//! threshold quantiles over every placement.

mod common;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use shepherd::config::Experiment;
use shepherd::control::{self, ControlInput, Controller, FnLaw, LawIdentity, BUILTIN_VERSION};
use shepherd::run::{run_experiment, RunRequest, StopReason};
use shepherd::study::sweep::{self, SweepDef};
use shepherd::study::threshold::{self, ThresholdDef, Until};
use shepherd::study::Ensemble;

fn sets(s: &[&str]) -> Vec<String> {
    s.iter().map(|x| x.to_string()).collect()
}

fn ensemble() -> Ensemble {
    Ensemble::new(Some(2), Ensemble::no_interrupt())
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A law that goes towards the target, and returns NaN while the target is within
/// `nan_within` of the origin.
#[derive(Debug)]
struct Towards {
    nan_within: f64,
}

impl Controller for Towards {
    fn name(&self) -> &str {
        "towards_nan"
    }
    fn control(&self, s: &ControlInput<'_>) -> [f64; 2] {
        if s.x_t[0].hypot(s.x_t[1]) < self.nan_within {
            return [f64::NAN, f64::NAN];
        }
        [2.0 * (s.x_t[0] - s.y[0]), 2.0 * (s.x_t[1] - s.y[1])]
    }
}

#[test]
fn a_law_returning_nan_stops_the_run_as_its_own_failure_with_every_method() {
    let exp = common::experiment(&["run.t_max=20"]);
    // Where the target starts, |x_T| ≈ 19: the law is undefined inside 100, at once.
    let law = Arc::new(Towards { nan_within: 100.0 });
    for method in ["dopri5", "rk4", "rkc", "bdf"] {
        let e = exp
            .with_sets(&[format!("integrator.method=\"{method}\"")], "test")
            .unwrap();
        let r = run_experiment(
            &e,
            RunRequest {
                controller: Some(law.clone()),
                ..RunRequest::default()
            },
        )
        .unwrap();
        let s = r.summary;
        assert_eq!(s.stop_reason, StopReason::ControllerNonFinite, "{method}");
        let msg = s.failure.clone().unwrap();
        assert!(
            msg.starts_with("law towards_nan returned NaN at t = 0"),
            "{method}: {msg}"
        );
        assert!(
            !msg.contains("underflow") && !msg.contains("chatter"),
            "{msg}"
        );
        // The command line's and Python's error: the law's, not a numerical failure.
        let err = s.failure_error().unwrap().to_string();
        assert!(err.starts_with("the run failed: law towards_nan"), "{err}");
    }
}

#[test]
fn a_law_that_panics_once_stops_the_run_as_a_controller_error() {
    #[derive(Debug)]
    struct PanicsOnce(AtomicBool);
    impl Controller for PanicsOnce {
        fn name(&self) -> &str {
            "panics_once"
        }
        fn control(&self, s: &ControlInput<'_>) -> [f64; 2] {
            if !self.0.swap(true, Ordering::SeqCst) {
                panic!("the law's own bug");
            }
            [s.x_t[0] - s.y[0], s.x_t[1] - s.y[1]]
        }
    }
    let exp = common::experiment(&["run.t_max=5"]);
    let r = run_experiment(
        &exp,
        RunRequest {
            controller: Some(Arc::new(PanicsOnce(AtomicBool::new(false)))),
            ..RunRequest::default()
        },
    )
    .unwrap();
    // One panic is enough: the run stops even though the next call would succeed.
    assert_eq!(r.summary.stop_reason, StopReason::ControllerError);
    let msg = r.summary.failure.unwrap();
    assert!(
        msg.contains("law panics_once panicked at t = 0: the law's own bug"),
        "{msg}"
    );
}

/// The tests that run the switchable law, one at a time (one of them switches it).
fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// A law whose behaviour a test switches: it panics while `FAIL` is set.
static FAIL: AtomicBool = AtomicBool::new(false);

fn register_switchable() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        #[derive(Debug)]
        struct Switchable;
        impl Controller for Switchable {
            fn name(&self) -> &str {
                "switchable"
            }
            fn control(&self, s: &ControlInput<'_>) -> [f64; 2] {
                if FAIL.load(Ordering::SeqCst) && s.swarm.len() == 6 {
                    panic!("switched off");
                }
                [2.0 * (s.x_t[0] - s.y[0]), 2.0 * (s.x_t[1] - s.y[1])]
            }
        }
        let law = FnLaw::new("switchable", "a test law", Vec::new(), |_, _| {
            Ok(Arc::new(Switchable) as Arc<dyn Controller>)
        })
        .with_version("1");
        control::register(Arc::new(law)).unwrap();
    });
}

fn switchable_sweep() -> SweepDef {
    register_switchable();
    SweepDef::load(
        None,
        &sets(&[
            "sweep.controllers=[\"switchable\", \"farthest\"]",
            "sweep.n_sheep=[5, 6]",
            "sweep.seeds=[1, 2]",
            "run.t_max=3",
            "name=\"sw\"",
        ]),
    )
    .unwrap()
}

#[test]
fn a_law_that_fails_in_a_sweep_stops_it_unfinished_and_a_rerun_runs_its_runs() {
    let _guard = serial();
    let def = switchable_sweep();
    let dir = tempfile::tempdir().unwrap();
    FAIL.store(true, Ordering::SeqCst);
    let e = sweep::run_sweep(&def, dir.path(), (1, 1), &ensemble()).unwrap_err();
    FAIL.store(false, Ordering::SeqCst);
    assert!(e.to_string().contains("law switchable panicked"), "{e}");
    let status: serde_json::Value =
        serde_json::from_str(&read(&dir.path().join("status.json"))).unwrap();
    assert_eq!(status["complete"], false);
    let why = status["error"].as_str().unwrap();
    assert!(
        why.contains("N=6 switchable seed") && why.contains("switched off"),
        "{why}"
    );
    // No record of a run of the failing law at N = 6: it is not an outcome.
    let (runs, _) = sweep::read_runs(&dir.path().join("runs.jsonl")).unwrap();
    assert!(runs
        .iter()
        .all(|r| !(r.task.n_sheep == 6 && r.task.controller.is("switchable"))));
    // Fixed (the same law, the same version), the sweep runs what is missing and completes,
    // as a whole sweep of it does.
    let r = sweep::run_sweep(&def, dir.path(), (1, 1), &ensemble()).unwrap();
    assert!(r.ran >= 2, "{r:?}");
    let whole = tempfile::tempdir().unwrap();
    sweep::run_sweep(&def, whole.path(), (1, 1), &ensemble()).unwrap();
    assert_eq!(
        read(&dir.path().join("outcomes.csv")),
        read(&whole.path().join("outcomes.csv"))
    );
    let status: serde_json::Value =
        serde_json::from_str(&read(&dir.path().join("status.json"))).unwrap();
    assert_eq!(status["complete"], true);
    assert!(status.get("error").is_none());
}

#[test]
fn a_sweep_refuses_records_made_by_another_version_of_a_law_and_fresh_starts_over() {
    let def = switchable_sweep();
    let dir = tempfile::tempdir().unwrap();
    let _guard = serial();
    sweep::run_sweep(&def, dir.path(), (1, 1), &ensemble()).unwrap();
    let manifest = dir.path().join("sweep.json");
    let text = read(&manifest);
    let m: sweep::Manifest = serde_json::from_str(&text).unwrap();
    let ids: Vec<&LawIdentity> = m.laws.iter().collect();
    assert_eq!(ids.len(), 2);
    assert_eq!(
        (ids[0].name.as_str(), ids[0].version.as_str()),
        ("switchable", "1")
    );
    assert_eq!(ids[1].version, BUILTIN_VERSION);
    assert_eq!(ids[1].params["c1"], 2.0);
    // The folder's runs of `switchable` were made by its version 0.
    std::fs::write(
        &manifest,
        text.replacen("\"version\": \"1\"", "\"version\": \"0\"", 1),
    )
    .unwrap();
    let e = sweep::open(&def, dir.path(), (1, 1)).err().unwrap();
    let msg = e.to_string();
    assert_eq!(e.exit_code(), 2, "{msg}");
    assert!(
        msg.contains("runs of law switchable were made by switchable (0)")
            && msg.contains("this one is switchable (1)")
            && msg.contains("--fresh"),
        "{msg}"
    );
    assert!(!msg.contains('\n'));
    // --fresh: the records go, every run is made again.
    let r = sweep::open_fresh(&def, dir.path(), (1, 1))
        .unwrap()
        .run(&ensemble(), 0)
        .unwrap();
    assert_eq!((r.already_done, r.ran), (0, def.tasks().len()));
    assert!(read(&manifest).contains("\"version\": \"1\""));
}

#[test]
fn a_folder_from_before_law_identities_resumes_with_the_builtin_laws_only() {
    let def = SweepDef::load(
        None,
        &sets(&["sweep.n_sheep=[5]", "sweep.seeds=[1, 2]", "run.t_max=2"]),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    sweep::run_sweep(&def, dir.path(), (1, 1), &ensemble()).unwrap();
    let path = dir.path().join("sweep.json");
    let mut m: serde_json::Value = serde_json::from_str(&read(&path)).unwrap();
    m.as_object_mut().unwrap().remove("laws");
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let r = sweep::run_sweep(&def, dir.path(), (1, 1), &ensemble()).unwrap();
    assert_eq!((r.already_done, r.ran), (4, 0));
    // It now records them.
    assert!(read(&path).contains(BUILTIN_VERSION));
    // A law of its own cannot be told from such a folder.
    let _guard = serial();
    let other = switchable_sweep();
    let dir = tempfile::tempdir().unwrap();
    sweep::run_sweep(&other, dir.path(), (1, 1), &ensemble()).unwrap();
    let path = dir.path().join("sweep.json");
    let mut m: serde_json::Value = serde_json::from_str(&read(&path)).unwrap();
    m.as_object_mut().unwrap().remove("laws");
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let msg = sweep::open(&other, dir.path(), (1, 1))
        .err()
        .unwrap()
        .to_string();
    assert!(
        msg.contains("does not record which switchable made its runs"),
        "{msg}"
    );
}

#[test]
fn a_partial_sweep_says_so_in_its_tables_and_figure_titles() {
    let def = SweepDef::load(
        None,
        &sets(&[
            "sweep.n_sheep=[5, 6]",
            "sweep.seeds=[1, 3]",
            "run.t_max=2",
            "name=\"p\"",
        ]),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    // The first of two shards: half the runs, every group short of some.
    sweep::run_sweep(&def, dir.path(), (1, 2), &ensemble()).unwrap();
    let outcomes = read(&dir.path().join("outcomes.csv"));
    let header = outcomes.lines().next().unwrap();
    assert!(header.ends_with(",complete"), "{header}");
    assert!(
        outcomes.lines().skip(1).all(|l| l.ends_with(",false")),
        "{outcomes}"
    );
    assert!(read(&dir.path().join("summary.csv"))
        .lines()
        .next()
        .unwrap()
        .ends_with(",complete"));
    for fig in ["p.svg", "p-boxes.svg"] {
        let svg = read(&dir.path().join(fig));
        assert!(svg.contains("p (partial: 6 of 12 runs)"), "{fig}");
    }
    // 1–2 placements per group, not the sweep's 3.
    assert!(read(&dir.path().join("p.svg")).contains("over 1–2 placements"));
    // Whole, the tables have no such column, and the titles no such note.
    let whole = tempfile::tempdir().unwrap();
    sweep::run_sweep(&def, whole.path(), (1, 1), &ensemble()).unwrap();
    let header = read(&whole.path().join("outcomes.csv"));
    assert!(!header.lines().next().unwrap().contains("complete"));
    assert!(!read(&whole.path().join("p.svg")).contains("partial"));
}

fn threshold_def(dir: &Path) -> ThresholdDef {
    let exp = Experiment::load(None, &sets(&["run.t_max=1"])).unwrap();
    let def = ThresholdDef::new(
        &exp,
        "model.K1",
        (1.5, 4.0),
        false,
        Until::Reached,
        vec![1, 2, 3, 4, 5],
        None,
        1e-2,
        5,
    )
    .unwrap();
    std::fs::create_dir_all(dir).unwrap();
    def
}

fn record(seed: u64, verdict: &str, threshold: Option<f64>, flips: &str) -> String {
    format!(
        "{{\"n_sheep\":10,\"seed\":{seed},\"verdict\":\"{verdict}\",\"threshold\":{},\"bracket\":null,\"flips\":{flips},\"runs\":5}}\n",
        threshold.map_or("null".into(), |t| t.to_string())
    )
}

#[test]
fn threshold_quantiles_are_taken_over_every_placement_censored_at_the_range_ends() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let def = threshold_def(&out);
    std::fs::write(
        out.join("threshold.json"),
        serde_json::to_string(&def).unwrap(),
    )
    .unwrap();
    // One found at 2, three above the range, one below it. Over every placement the median
    // is above the range (not 2, the median of the one found).
    let flip = |a: f64, b: f64, up: bool| format!("{{\"a\":{a},\"b\":{b},\"rising\":{up}}}");
    let lines = [
        record(
            1,
            "found",
            Some(2.0),
            &format!("[{}]", flip(1.9, 2.0, true)),
        ),
        record(2, "above-range", None, "[]"),
        record(3, "above-range", None, "[]"),
        record(4, "above-range", None, "[]"),
        // Holds at 1.5, stops at 2.5, holds again from 3.5: two windows.
        record(
            5,
            "below-range",
            Some(1.5),
            &format!("[{},{}]", flip(2.5, 2.6, false), flip(3.4, 3.5, true)),
        ),
    ];
    std::fs::write(out.join("thresholds.jsonl"), lines.concat()).unwrap();
    let r = threshold::run_threshold(&def, &out, &ensemble(), false, false).unwrap();
    assert_eq!(r.ran, 0, "every placement has its record");
    let q = read(&out.join("quantiles.csv"));
    let row: Vec<&str> = q.lines().nth(1).unwrap().split(',').collect();
    // q10 is the placement below the range, the median and q90 above it.
    assert_eq!(&row[7..10], &["<1.5e0", ">4e0", ">4e0"], "{q}");
    // One found: the median of the found alone would be 2.
    let s = &threshold::by_size(&def, &r.records)[0];
    assert_eq!(s.found, vec![2.0]);
    // Each non-monotone placement's windows drawn, with a legend entry.
    assert_eq!(
        r.records[4].windows(def.range),
        vec![(1.5, 2.5), (3.5, 4.0)]
    );
    let svg = read(&out.join("thresholds.svg"));
    assert!(svg.contains("where it holds (every window found)"));
    assert!(svg.contains("median beyond the range"));
    assert!(svg.contains("(5 placements: 3 above 4, 1 below 1.5, 1 non-monotone)"));
}

#[test]
fn a_threshold_study_refuses_records_of_another_law_version() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let def = threshold_def(&out);
    let mut old = serde_json::to_value(&def).unwrap();
    old["law"]["version"] = "shepherd 0.0.1".into();
    std::fs::write(out.join("threshold.json"), old.to_string()).unwrap();
    let msg = threshold::run_threshold(&def, &out, &ensemble(), false, false)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("(shepherd 0.0.1)")
            && msg.contains(BUILTIN_VERSION)
            && msg.contains("--fresh"),
        "{msg}"
    );
}

#[test]
fn the_identity_check_names_the_law_and_both_versions() {
    let id = |v: &str| LawIdentity {
        name: "push".into(),
        version: v.into(),
        params: [("k".to_string(), 2.0)].into(),
    };
    assert_eq!(control::identity_mismatch(&[id("a")], &[id("a")]), None);
    let why = control::identity_mismatch(&[id("a")], &[id("b")]).unwrap();
    assert_eq!(
        why,
        "its runs of law push were made by push (a, k = 2), this one is push (b, k = 2)"
    );
    let builtin = LawIdentity {
        name: "lyapunov".into(),
        version: BUILTIN_VERSION.into(),
        params: Default::default(),
    };
    assert_eq!(control::identity_mismatch(&[], &[builtin]), None);
    assert!(control::identity_mismatch(&[], &[id("a")]).is_some());
}

#[test]
fn the_smallest_pair_distance_once_the_swarm_settled_leaves_out_the_placements_contraction() {
    // Fig. 1a placed, the shepherd far off: the swarm contracts in its first instants, and
    // its smallest pair distance then is the placement's, whatever the law.
    let dense = ["run.t_max=3", "run.output_interval=0.01"];
    let placed = common::experiment(&dense);
    let r = run_experiment(
        &placed,
        RunRequest {
            keep: shepherd::run::Keep::Scalars,
            ..RunRequest::default()
        },
    )
    .unwrap();
    let s = &r.summary;
    let settled = s.min_pair_distance_settled.unwrap();
    assert!(s.min_pair_distance < 0.26 && settled > 0.3, "{s:?}");
    // From 5/m_a = 0.5 s on: the samples of that span (every 0.01 s) agree with it, to the
    // difference between a located minimum and a sampled one.
    let after: f64 = r
        .trace
        .unwrap()
        .samples
        .iter()
        .filter(|p| p.t >= 0.5)
        .map(|p| p.min_pair_distance)
        .fold(f64::INFINITY, f64::min);
    assert!(
        (after - settled).abs() < 2e-3 * settled,
        "{after} {settled}"
    );
    // A settled start of the transient or more: the run's whole span counts.
    let at_rest = common::experiment(&["run.t_max=3", "scenario.settle=0.5"]);
    let s = run_experiment(&at_rest, RunRequest::default())
        .unwrap()
        .summary;
    assert_eq!(s.min_pair_distance_settled, Some(s.min_pair_distance));
    // A run that ends within the transient has none.
    let short = common::experiment(&["run.t_max=0.3"]);
    let s = run_experiment(&short, RunRequest::default())
        .unwrap()
        .summary;
    assert_eq!(s.min_pair_distance_settled, None);
    assert!(s.min_pair_distance.is_finite());
}
