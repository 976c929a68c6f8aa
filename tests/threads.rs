//! One run's right-hand side on several threads: the split pair loop gives the same bits on
//! any number of threads, and a large run is the same run on one thread and on two.

mod common;

use std::process::Command;

use shepherd::model::{
    min_pair_distance, pair_forces, pair_forces_chunked, team, ModelParams, Swarm, CHUNKED_FROM,
};
use shepherd::observe::Trace;
use shepherd::Limits;

/// A random swarm of `n` sheep in a square of side `side` (deterministic).
fn swarm(n: usize, side: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 * side
    };
    let xs = (0..n).map(|_| next()).collect();
    let ys = (0..n).map(|_| next()).collect();
    (xs, ys)
}

#[test]
fn the_split_pair_loop_gives_the_same_bits_on_any_number_of_threads() {
    // Sizes off the 8-lane blocks, and one past the 16-chunk size.
    for (n, side) in [(CHUNKED_FROM + 3, 30.0), (1501, 40.0), (8199, 110.0)] {
        let (xs, ys) = swarm(n, side, n as u64);
        let (l_b, m_b) = (1.0, 5.0);
        let eval = |threads: usize| {
            let (mut fx, mut fy) = (vec![0.5; n], vec![-0.25; n]);
            pair_forces_chunked(&xs, &ys, &mut fx, &mut fy, l_b, m_b, team::team(threads));
            (fx, fy)
        };
        let one = eval(1);
        assert_eq!(team::team(2).map(|t| t.threads()), Some(2));
        for threads in [2, 3] {
            assert!(
                eval(threads) == one,
                "N = {n}: {threads} threads differ from one"
            );
        }
        // The split loop sums the same terms in another order: equal to rounding.
        let (mut fx, mut fy) = (vec![0.5; n], vec![-0.25; n]);
        pair_forces(&xs, &ys, &mut fx, &mut fy, l_b, m_b);
        let scale = fx.iter().chain(&fy).fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = common::max_diff(&fx, &one.0).max(common::max_diff(&fy, &one.1));
        assert!(
            diff <= 1e-13 * scale,
            "N = {n}: split vs whole {diff:e} (scale {scale})"
        );
    }
}

#[test]
fn the_smallest_pair_distance_is_the_same_on_any_number_of_threads() {
    for (n, side) in [(CHUNKED_FROM, 30.0), (2003, 45.0)] {
        let (mut xs, mut ys) = swarm(n, side, 7 + n as u64);
        // The closest pair in the last rows, where the last chunk finds it.
        (xs[n - 2], ys[n - 2]) = (xs[n - 1] + 3e-7, ys[n - 1] - 4e-7);
        let serial = min_pair_distance(&xs, &ys);
        assert!((serial - 5e-7).abs() < 1e-12, "N = {n}: {serial}");
        for threads in [1, 2, 3] {
            let s = Swarm::new(ModelParams::default(), n).with_threads(threads);
            assert_eq!(
                s.min_pair_distance(&xs, &ys).to_bits(),
                serial.to_bits(),
                "N = {n}, {threads} threads"
            );
        }
    }
}

#[test]
fn a_large_run_is_the_same_on_one_thread_and_on_two() {
    let run = |threads: usize| {
        let mut exp = common::experiment(&[
            "scenario.n_sheep=600",
            "scenario.side=45",
            "integrator.method=rkc",
            "run.t_max=0.4",
            "run.output_interval=0.1",
        ]);
        exp.threads = threads;
        let p = exp.problem().unwrap();
        assert_eq!(p.swarm.threads, threads);
        let mut trace = Trace::with_states();
        let mut s = exp.run(&mut trace, &Limits::default()).unwrap();
        s.wall_s = 0.0;
        (s, trace)
    };
    let (s1, t1) = run(1);
    let (s2, t2) = run(2);
    assert_eq!(
        serde_json::to_string(&s1).unwrap(),
        serde_json::to_string(&s2).unwrap()
    );
    assert!(t1.states.len() > 3);
    assert!(
        t1.states == t2.states,
        "the states differ between one and two threads"
    );
}

/// `shepherd run --json` with `threads` threads and the kernel `kernel`, its summary without
/// the wall time and the provenance (whose command line and kernel differ by design; its
/// kernel is checked to be the one forced).
fn cli_summary(threads: &str, kernel: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let out = common::succeed(
        Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .env("SHEPHERD_KERNEL", kernel)
            .args(["run", "--sheep", "530", "--set", "scenario.side=40"])
            .args(["--integrator", "rkc", "--t-max", "0.3", "--json", "-q"])
            .args(["--threads", threads, "--out"])
            .arg(dir.path()),
    );
    let mut v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    v.as_object_mut().unwrap().remove("wall_s");
    let provenance = v.as_object_mut().unwrap().remove("provenance").unwrap();
    if kernel != "auto" {
        assert_eq!(provenance["kernel"], kernel);
    }
    v
}

#[test]
fn every_kernel_this_cpu_runs_forced_gives_the_portable_loops_results() {
    // N = 530: the split pair loop and the split smallest distance, on every kernel the CPU
    // runs, forced by SHEPHERD_KERNEL (AVX2's loops would never run on an AVX-512 CPU else).
    let portable = cli_summary("2", "portable");
    let names: Vec<&str> = shepherd::model::kernels().iter().map(|k| k.0).collect();
    assert_eq!(names[0], "portable");
    for name in &names[1..] {
        let s = cli_summary("2", name);
        if *name == "avx2" {
            assert_eq!(s, portable, "avx2 gives the portable loop's bits");
        } else {
            // AVX-512 agrees to a few ulps per call: the same run, the same outcome.
            assert_eq!(s["stop_reason"], portable["stop_reason"], "{name}");
            let (a, b) = (
                s["t_end"].as_f64().unwrap(),
                portable["t_end"].as_f64().unwrap(),
            );
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                "{name}: {a} vs {b}"
            );
        }
    }
    // A kernel the CPU does not run (or no kernel) is refused before any work.
    let out = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .env("SHEPHERD_KERNEL", "sse9")
        .args(["run", "--t-max", "0.1"])
        .args(common::JSON_ONLY)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("SHEPHERD_KERNEL=sse9: not a kernel this CPU runs (it runs portable"),
        "{err}"
    );
}

#[test]
fn the_command_line_run_is_the_same_on_any_number_of_threads_with_either_kernel() {
    for kernel in ["portable", "auto"] {
        let one = cli_summary("1", kernel);
        assert_eq!(one, cli_summary("2", kernel), "kernel {kernel}");
        assert_eq!(one, cli_summary("3", kernel), "kernel {kernel}");
    }
    // More threads than the pair loop has chunks: the run uses as many as it has (it once
    // tried to start them all, and a hundred billion aborted the process).
    assert_eq!(
        cli_summary("1", "auto"),
        cli_summary("100000000000", "auto")
    );
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args(["run", "--threads", "0", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--threads 0"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// RKC takes its samples from its interpolant, so its steps, and every result but the
/// samples, do not depend on the output interval.
#[test]
fn an_rkc_run_does_not_depend_on_its_output_interval() {
    let run = |interval: &str| {
        let exp = common::experiment(&[
            "integrator.method=rkc",
            "run.t_max=60",
            &format!("run.output_interval={interval}"),
        ]);
        let mut trace = Trace::default();
        let s = exp.run(&mut trace, &Limits::default()).unwrap();
        (s, trace)
    };
    let (a, ta) = run("0.05");
    let (b, tb) = run("0.7");
    assert_eq!(a.stop_reason, b.stop_reason);
    assert_eq!(a.t_end.to_bits(), b.t_end.to_bits());
    assert_eq!(a.x_T_final, b.x_T_final);
    assert_eq!(a.stats, b.stats);
    let (na, nb) = (ta.samples.len(), tb.samples.len());
    assert!(na > 5 * nb, "{na} vs {nb} samples");
}

#[test]
fn a_team_whose_helpers_hold_its_jobs_up_runs_alone_for_a_while_then_tries_again() {
    use std::time::Duration;
    use team::{Ledger, ALONE, WINDOW};
    let us = Duration::from_micros;
    // A quiet machine: the caller waits microseconds for a helper's last chunk.
    let quiet = Ledger::default();
    for _ in 0..3 * WINDOW {
        quiet.after_job(8, 4, us(600), us(6));
        assert!(!quiet.run_alone());
    }
    // A busy neighbour (measured at N = 1 000 on two cores): every sixth job held up for a
    // time slice, more than half of what the helpers save.
    let busy = Ledger::default();
    for k in 0..WINDOW {
        assert!(!busy.run_alone(), "alone before the window closed ({k})");
        busy.after_job(8, 4, us(600), if k % 6 == 5 { us(4000) } else { us(5) });
    }
    for _ in 0..ALONE {
        assert!(busy.run_alone());
    }
    assert!(!busy.run_alone(), "the team is tried again");
    // Jobs the helpers ran entirely say nothing of what they save.
    let idle = Ledger::default();
    for _ in 0..2 * WINDOW {
        idle.after_job(8, 0, us(0), us(4000));
    }
    assert!(!idle.run_alone());
    // A rare hold-up (one a window) is worth the team.
    let rare = Ledger::default();
    for k in 0..WINDOW {
        rare.after_job(8, 4, us(600), if k == 7 { us(4000) } else { us(5) });
    }
    assert!(!rare.run_alone());
}
