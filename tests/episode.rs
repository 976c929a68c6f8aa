//! Episodes (`run::Episode`, the Gymnasium environment's core): a run stepped by its caller
//! one control period at a time. Driven by the law's own command it is the law's sampled run;
//! the exact held solution; events inside a period; a batch on worker threads equals the
//! episodes stepped one by one; recordings of an episode are complete files.

use std::collections::BTreeMap;
use std::sync::Arc;

use shepherd::config::Experiment;
use shepherd::record::Outputs;
use shepherd::run::{run_experiment, Episode, EpisodeBatch, EpisodeSpec, RunRequest, StopReason};

fn exp(sets: &[&str]) -> Experiment {
    Experiment::load(
        None,
        &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
    )
    .unwrap()
}

fn spec(e: Experiment, period: f64) -> EpisodeSpec {
    EpisodeSpec {
        experiment: Arc::new(e),
        control_period: period,
        outputs: Outputs::default(),
        dir: None,
    }
}

/// Steps `e` with the law `law`'s command until it ends; returns the number of steps.
fn drive(e: &mut Episode, law: &str) -> u64 {
    let none = BTreeMap::new();
    let mut k = 0;
    while e.summary().is_none() {
        let u = e.law_velocities(law, &none).unwrap()[0];
        e.step(u).unwrap();
        k += 1;
    }
    k
}

#[test]
fn an_episode_driven_by_the_law_is_the_laws_sampled_run() {
    for method in ["dopri5", "rkc", "rk4"] {
        let period = 0.05;
        let sets = [
            format!("integrator.method=\"{method}\""),
            "integrator.dt=1e-3".to_string(),
            "run.t_max=80".to_string(),
        ];
        let sets: Vec<&str> = sets
            .iter()
            .map(|s| s.as_str())
            .filter(|s| method == "rk4" || !s.contains("dt="))
            .collect();
        let base = exp(&sets);
        let mut e = Episode::start(&spec(base.clone(), period)).unwrap();
        let steps = drive(&mut e, "lyapunov_sampled");
        let ep = e.summary().unwrap().clone();

        let mut held = sets.clone();
        held.push("controller.law=\"lyapunov_sampled\"");
        held.push("controller.sample_period=0.05");
        let run = run_experiment(&exp(&held), RunRequest::default())
            .unwrap()
            .summary;
        assert_eq!(ep.stop_reason, run.stop_reason, "{method}: {ep:?} {run:?}");
        // Same sample instants up to the end (a located arrival inside the last period).
        assert_eq!(steps, (run.t_end / period - 1e-9).ceil() as u64, "{method}");
        // The driver restarts the method the same way at every sample, whoever holds the
        // control: the episode is the law's sampled run, to the bit, with every method.
        assert_eq!(ep.t_end.to_bits(), run.t_end.to_bits(), "{method}");
        assert_eq!(ep.y_final, run.y_final, "{method}");
        assert_eq!(ep.x_T_final, run.x_T_final, "{method}");
        assert_eq!(ep.V_final.to_bits(), run.V_final.to_bits(), "{method}");
        assert_eq!(
            ep.min_pair_distance.to_bits(),
            run.min_pair_distance.to_bits(),
            "{method}"
        );
        assert_eq!(ep.stats, run.stats, "{method}");
    }
}

#[test]
fn a_standing_shepherd_leaves_the_swarm_to_its_own_dynamics_and_a_collision_is_located() {
    // The shepherd held still far away: the swarm contracts under attraction alone, and with
    // a repulsion too weak to keep sheep apart the first contact is located inside a period.
    let e = exp(&[
        "scenario.shepherd_start=[200.0, 200.0]",
        "model.m_b=0.001",
        "model.M_b=0.002",
        "run.collision_distance=0.05",
        "run.t_max=5",
    ]);
    let mut ep = Episode::start(&spec(e.clone(), 0.25)).unwrap();
    let mut k = 0;
    while ep.summary().is_none() {
        ep.step([0.0, 0.0]).unwrap();
        assert_eq!(&ep.state()[2 * e.n_sheep()..], &[200.0, 200.0]);
        k += 1;
    }
    let s = ep.summary().unwrap();
    assert_eq!(s.stop_reason, StopReason::Collision, "{:?}", s.events);
    // Located inside the last period, not at its end.
    let t = s.t_end;
    assert!(
        t < k as f64 * 0.25 && t > (k - 1) as f64 * 0.25,
        "t = {t}, k = {k}"
    );
    assert!(
        (s.min_pair_distance - 0.05).abs() < 1e-6,
        "{}",
        s.min_pair_distance
    );
}

/// Five seeded episodes of `method`, each stepped alone with the baseline law to its end:
/// their specs and final states.
fn alone(method: &str) -> (Vec<EpisodeSpec>, Vec<Vec<f64>>) {
    let base = exp(&[&format!("integrator.method=\"{method}\""), "run.t_max=3"]);
    let specs: Vec<EpisodeSpec> = [1u64, 2, 3, 4, 5]
        .iter()
        .map(|&s| spec(base.with(|x| x.scenario.seed = s).unwrap(), 0.1))
        .collect();
    let ends = specs
        .iter()
        .map(|sp| {
            let mut e = Episode::start(sp).unwrap();
            drive(&mut e, "farthest");
            e.state().to_vec()
        })
        .collect();
    (specs, ends)
}

/// Starts every slot of `batch` from `specs`.
fn start_all(batch: &EpisodeBatch, specs: Vec<EpisodeSpec>) {
    let specs = Arc::new(specs);
    batch
        .map(Arc::new(move |i, slot: &mut Option<Episode>| {
            *slot = Some(Episode::start(&specs[i]).unwrap());
        }))
        .unwrap();
}

/// Steps every episode of `batch` with the baseline law, at most `steps` times (to its end
/// if `None`); answers whether all are over.
fn drive_all(batch: &EpisodeBatch, steps: Option<usize>) -> bool {
    for _ in 0..steps.unwrap_or(usize::MAX) {
        let over = batch
            .map(Arc::new(|_, slot: &mut Option<Episode>| {
                let e = slot.as_mut().unwrap();
                if e.summary().is_none() {
                    let u = e.law_velocities("farthest", &BTreeMap::new()).unwrap()[0];
                    e.step(u).unwrap();
                }
                e.summary().is_some()
            }))
            .unwrap();
        if over.iter().all(|&o| o) {
            return true;
        }
    }
    false
}

fn states(batch: &EpisodeBatch) -> Vec<Vec<f64>> {
    batch
        .map(Arc::new(|_, slot: &mut Option<Episode>| {
            slot.as_ref().unwrap().state().to_vec()
        }))
        .unwrap()
}

#[test]
fn a_batch_on_any_number_of_threads_equals_the_episodes_stepped_one_by_one() {
    // BDF too: its solver holds shared ownership of its own parts, moved as one.
    for method in ["rkc", "bdf"] {
        let (specs, ends) = alone(method);
        for threads in [1, 2, 3, 8] {
            let batch = EpisodeBatch::new(specs.len(), threads).unwrap();
            // The caller's thread steps a share: 1 thread is the caller alone, and there are
            // never more threads than slots.
            assert_eq!(batch.threads(), threads.min(specs.len()));
            start_all(&batch, specs.clone());
            assert!(drive_all(&batch, None));
            assert_eq!(states(&batch), ends, "{method} on {threads} threads");
        }
    }
}

#[test]
fn a_batch_moved_to_another_thread_steps_on_there_with_the_same_bits() {
    // The caller's share lives with the batch, not with the thread that made it: a caller
    // may step from one thread, then another.
    let (specs, ends) = alone("bdf");
    let batch = EpisodeBatch::new(specs.len(), 2).unwrap();
    start_all(&batch, specs);
    assert!(!drive_all(&batch, Some(5)));
    let batch = std::thread::spawn(move || {
        assert!(drive_all(&batch, None));
        batch
    })
    .join()
    .unwrap();
    assert_eq!(states(&batch), ends);
}

#[test]
fn a_thread_held_up_in_one_episode_leaves_the_rest_of_its_share_to_the_others() {
    // Two threads over six slots: the caller's share 0..3, the worker's 3..6. Every slot the
    // worker steps takes it 200 ms (as when the system takes it off its core): the caller,
    // done with its own share, steps what is left of the worker's.
    let batch = EpisodeBatch::new(6, 2).unwrap();
    let caller = std::thread::current().id();
    let ran = batch
        .map(Arc::new(move |i, _: &mut Option<Episode>| {
            let here = std::thread::current().id();
            if here != caller {
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
            (i, here == caller)
        }))
        .unwrap();
    assert_eq!(
        ran.iter().map(|r| r.0).collect::<Vec<_>>(),
        [0, 1, 2, 3, 4, 5]
    );
    let by_caller = ran.iter().filter(|r| r.1).count();
    assert!(by_caller >= 5, "{ran:?}");
}

#[test]
fn a_step_that_panics_stops_the_batch_with_an_error_naming_the_episode() {
    // Whichever thread steps it; the batch answers every later call with the error too, as
    // that episode is in an unknown state.
    for bad in [0usize, 3] {
        let batch = EpisodeBatch::new(4, 2).unwrap();
        let err = batch
            .map(Arc::new(move |i, _: &mut Option<Episode>| {
                assert_ne!(i, bad, "a deliberate panic");
            }))
            .unwrap_err()
            .to_string();
        let whose = format!("episode {bad} stopped: a step panicked");
        assert!(err.contains(&whose), "{err}");
        let again = batch.map(Arc::new(|_, _: &mut Option<Episode>| ()));
        assert!(again.unwrap_err().to_string().contains(&whose));
    }
}

#[test]
fn an_episode_ended_by_its_caller_finishes_its_recordings() {
    let dir = tempfile::tempdir().unwrap();
    let mut sp = spec(exp(&[]), 0.05);
    sp.outputs = Outputs {
        rrd: true,
        mcap: true,
        csv: true,
        ..Outputs::default()
    };
    sp.dir = Some(dir.path().to_path_buf());
    let mut e = Episode::start(&sp).unwrap();
    for _ in 0..10 {
        e.step([-1.0, -1.0]).unwrap();
    }
    let s = e.end().unwrap().clone();
    assert_eq!(s.stop_reason, StopReason::Interrupted);
    assert!((s.t_end - 0.5).abs() < 1e-12, "{}", s.t_end);
    let files: Vec<_> = e.files().iter().cloned().collect();
    assert_eq!(files.len(), 3);
    for f in &files {
        assert!(f.exists(), "{f:?}");
    }
    // No partial file is left behind.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|d| d.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("partial"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    let csv = std::fs::read_to_string(
        files
            .iter()
            .find(|f| f.extension().unwrap() == "csv")
            .unwrap(),
    )
    .unwrap();
    // One row per output sample: t = 0, 0.05, …, 0.5 (the last twice: the stop's own sample).
    assert!(csv.lines().count() >= 12, "{csv}");
}

#[test]
fn a_bad_control_period_is_refused() {
    for t in [0.0, -1.0, f64::NAN] {
        let err = Episode::start(&spec(exp(&[]), t)).err().unwrap();
        assert!(err.to_string().contains("control period"), "{err}");
    }
}
