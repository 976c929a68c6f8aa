//! The real binary in a temporary folder: exit codes, one-line errors, JSON, determinism.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn shepherd(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("binary runs")
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&out.stdout)))
}

#[test]
fn default_run_prints_a_json_summary_with_the_documented_fields() {
    let dir = tempfile::tempdir().unwrap();
    let out = shepherd(dir.path(), &["run", "--json", "--t-max", "5"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    for key in [
        "integrator",
        "controller",
        "shepherd_dynamics",
        "n_sheep",
        "seed",
        "t_end",
        "stop_reason",
        "x_T_final",
        "x_T_norm_final",
        "V_initial",
        "V_final",
        "min_pair_distance",
        "rhs_evals",
        "steps_accepted",
        "steps_rejected",
        "wall_s",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    // The embedded default runs integrator.method = "auto", and says what it chose.
    assert_eq!(v["integrator"], "rkc");
    assert_eq!(v["method_choice"], "auto: rkc (stiff: m_a·N = 100 ≥ 20)");
    assert_eq!(v["controller"], "lyapunov");
    assert_eq!(v["shepherd_dynamics"], "ideal_sliding");
    assert_eq!(v["n_sheep"], 10);
    assert_eq!(v["stop_reason"], "t_max");
    assert!(v["V_final"].as_f64().unwrap() < v["V_initial"].as_f64().unwrap());
    let csv = std::fs::read_to_string(dir.path().join("recordings/fig1a.csv")).unwrap();
    let grid = csv
        .lines()
        .filter(|l| l.split(',').nth(1) == Some("grid"))
        .count();
    assert_eq!(grid, 101, "samples at 0, 0.05, …, 5");
    assert!(
        csv.lines().any(|l| l.contains(",event,sliding,")),
        "the sliding entry is a row"
    );
    // A second run does not overwrite the first recording.
    let again = shepherd(dir.path(), &["run", "--json", "--t-max", "1"]);
    assert!(again.status.success());
    assert!(dir.path().join("recordings/fig1a-2.csv").exists());
    assert_eq!(
        std::fs::read_to_string(dir.path().join("recordings/fig1a.csv")).unwrap(),
        csv
    );
}

#[test]
fn each_method_reports_its_own_counts_in_the_json_and_the_human_summary() {
    let dir = tempfile::tempdir().unwrap();
    let run = |method: &str, json_out: bool| {
        let mut args = vec!["run", "--integrator", method, "--t-max", "2", "--no-rrd"];
        args.extend(["--no-mcap", "--no-csv", "-q"]);
        if json_out {
            args.push("--json");
        }
        let out = shepherd(dir.path(), &args);
        assert!(out.status.success(), "{method}");
        out
    };
    let count = |v: &serde_json::Value, k: &str| v.get(k).map(|x| x.as_u64().unwrap());
    let all = [
        "stages",
        "rho_estimates",
        "jacobian_evals",
        "lu_factorisations",
    ];
    for (method, own) in [
        ("rkc", &all[..2]),
        ("bdf", &all[2..]),
        ("dopri5", &all[..0]),
    ] {
        let v = json(&run(method, true));
        for k in all {
            assert_eq!(
                count(&v, k).is_some(),
                own.contains(&k),
                "{method}: {k} in {v}"
            );
        }
        let attempts = count(&v, "steps_accepted").unwrap() + count(&v, "steps_rejected").unwrap();
        let rhs = count(&v, "rhs_evals").unwrap();
        match method {
            "rkc" => {
                // At least two stages a step, each one RHS evaluation (the first reuses the
                // last step's end), and ρ estimated at the start at least.
                let stages = count(&v, "stages").unwrap();
                assert!(2 * attempts <= stages && stages <= rhs, "{v}");
                assert!(count(&v, "rho_estimates").unwrap() >= 1);
            }
            "bdf" => {
                assert!(count(&v, "jacobian_evals").unwrap() >= 1);
                let lu = count(&v, "lu_factorisations").unwrap();
                assert!(lu >= 1 && lu <= attempts, "{v}");
            }
            _ => {}
        }
        let text = String::from_utf8(run(method, false).stdout).unwrap();
        assert_eq!(
            text.contains("stages ("),
            method == "rkc",
            "{method}: {text}"
        );
        assert_eq!(text.contains("LU factorisations"), method == "bdf");
    }
}

#[test]
fn same_inputs_give_bit_identical_summaries_except_wall_time() {
    let dir = tempfile::tempdir().unwrap();
    let summary = |seed: &str| {
        let args = [
            "run",
            "--json",
            "--no-csv",
            "--controller",
            "farthest",
            "--t-max",
            "20",
            "--seed",
            seed,
        ];
        let mut v = json(&shepherd(dir.path(), &args));
        v.as_object_mut().unwrap().remove("wall_s");
        v
    };
    let (a, b, c) = (summary("7"), summary("7"), summary("8"));
    assert_eq!(a.to_string(), b.to_string());
    assert_ne!(
        a.to_string(),
        c.to_string(),
        "a different seed is a different run"
    );
}

#[test]
fn check_exits_0_when_theorem_1_holds_and_1_when_it_fails() {
    let dir = tempfile::tempdir().unwrap();
    let ok = shepherd(dir.path(), &["check"]);
    assert_eq!(ok.status.code(), Some(0));
    let text = String::from_utf8_lossy(&ok.stdout);
    assert!(
        text.contains("Theorem 1") && text.contains("holds") && text.contains("Controllability")
    );
    let bad = shepherd(dir.path(), &["check", "--set", "model.gamma1=6"]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stdout).contains("FAILS"));
    // l_y > 1: the true supremum, not γ1/ℓ_y, is reported.
    let far = shepherd(dir.path(), &["check", "--set", "model.l_y=2"]);
    assert!(
        String::from_utf8_lossy(&far.stdout).contains("0.606531"),
        "{}",
        String::from_utf8_lossy(&far.stdout)
    );
    // run warns but does not refuse.
    let run = shepherd(
        dir.path(),
        &[
            "run",
            "--no-csv",
            "--set",
            "model.gamma1=11",
            "--t-max",
            "0.5",
        ],
    );
    assert_eq!(run.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&run.stderr).contains("warning: Theorem 1"));
}

#[test]
fn config_prints_a_commented_experiment_that_loads_back_identically() {
    let dir = tempfile::tempdir().unwrap();
    let first = shepherd(
        dir.path(),
        &["config", "--controller", "farthest", "--sheep", "23"],
    );
    assert!(first.status.success());
    let text = String::from_utf8(first.stdout).unwrap();
    assert!(text.contains("# ") && text.contains("[integrator]") && text.contains("n_sheep = 23"));
    std::fs::write(dir.path().join("mine.toml"), &text).unwrap();
    let second = shepherd(dir.path(), &["config", "mine.toml"]);
    assert!(
        second.status.success(),
        "{}",
        String::from_utf8_lossy(&second.stderr)
    );
    assert_eq!(String::from_utf8(second.stdout).unwrap(), text);
}

#[test]
fn csv_scenarios_are_read_with_the_target_by_row_index() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("sheep.csv"), "x,y\n1,1\n13,14\n2,3\n").unwrap();
    std::fs::write(
        dir.path().join("exp.toml"),
        "[scenario]\nplacement = \"csv\"\ncsv = \"sheep.csv\"\ntarget = 1\n[run]\nt_max = 0.5\n",
    )
    .unwrap();
    let out = shepherd(dir.path(), &["run", "exp.toml", "--json", "--no-csv"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    assert_eq!(v["n_sheep"], 3);
    assert_eq!(v["seed"], serde_json::Value::Null);
    assert!(
        (v["V_initial"].as_f64().unwrap()
            - (0.5 * (13f64 * 13.0 + 14.0 * 14.0) + (19.5f64 - 17.0).hypot(21.0 - 17.0)))
        .abs()
            < 1e-12
    );
    // A swarm read from a file has no placements to vary.
    let out = shepherd(
        dir.path(),
        &["compare", "exp.toml", "--seeds", "1..3", "--out", "c"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seeds needs a random placement"));
    assert!(!dir.path().join("c").exists());
}

#[test]
fn a_numerical_failure_exits_3_and_says_when_and_why() {
    let dir = tempfile::tempdir().unwrap();
    let out = shepherd(
        dir.path(),
        &["run", "--no-csv", "--set", "integrator.max_steps=20"],
    );
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("failed numerically") && err.contains("max_steps = 20 reached at t ="),
        "{err}"
    );
}

/// The example of issue 12: explicit methods on the swarm are stability-limited, so their cost
/// does not follow the tolerance; the table says so instead of printing a slope against work,
/// and the per-placement rows and the recommendation are written.
#[test]
fn compare_says_when_the_cost_does_not_follow_the_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let out = shepherd(
        dir.path(),
        &[
            "compare",
            "--controller",
            "farthest",
            "--sheep",
            "10",
            "--t-max",
            "5",
            "--integrators",
            "dopri5,dop853",
            "--tol",
            "1e-4,1e-6,1e-8",
            "--seeds",
            "1..2",
            "--repeats",
            "1",
            "--norm",
            "rms",
            "--no-rrd",
            "-q",
            "--out",
            "cmp",
        ],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("reference: dop853 rtol=1e-11"), "{stdout}");
    assert!(stdout.contains("placements: 1, 2"), "{stdout}");
    assert!(stdout.contains("slopes (rms norm"), "{stdout}");
    let dopri5: Vec<&str> = stdout
        .lines()
        .filter(|l| l.trim_start().starts_with("dopri5 (raw):"))
        .collect();
    assert!(
        dopri5
            .iter()
            .any(|l| l.contains("cost does not follow the tolerance")),
        "{stdout}"
    );
    assert!(
        !dopri5.iter().any(|l| l.contains("per unit work")),
        "{stdout}"
    );
    let by_seed = std::fs::read_to_string(dir.path().join("cmp/results-by-seed.csv")).unwrap();
    assert_eq!(by_seed.lines().count(), 1 + 6 * 2);
    let rec = std::fs::read_to_string(dir.path().join("cmp/recommendation.csv")).unwrap();
    assert!(rec.lines().all(|l| l
        .split(',')
        .nth(1)
        .is_some_and(|n| n == "norm" || n == "rms")));
    assert!(!dir.path().join("cmp/compare.rrd").exists());
}

#[test]
fn compare_refuses_a_reference_that_did_not_finish_and_leaves_no_files() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("cmp");
    // dop853 on the raw (chattering) law cannot get past t ≈ 1e-3 in half a second.
    let args = [
        "compare",
        "--dynamics",
        "raw",
        "--integrators",
        "euler",
        "--dts",
        "1e-3",
        "--reference",
        "dop853:1e-11",
        "--max-wall",
        "0.5",
        "-q",
        "--out",
        out_dir.to_str().unwrap(),
    ];
    let out = shepherd(dir.path(), &args);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("the reference run") && err.contains("wall_limit"),
        "{err}"
    );
    // The folder was made for this comparison, so it goes too.
    assert!(!out_dir.exists(), "{} left behind", out_dir.display());
    // A folder that was there before stays, empty.
    std::fs::create_dir(&out_dir).unwrap();
    let again = shepherd(dir.path(), &args);
    assert_eq!(again.status.code(), Some(1));
    let left: Vec<_> = std::fs::read_dir(&out_dir).unwrap().collect();
    assert!(left.is_empty(), "files left behind: {left:?}");
}

#[test]
fn bad_input_gets_exit_2_and_one_line_naming_the_problem() {
    // Every kind of bad input in one table: usage, experiment files and values, placement
    // files, output locations, viewers, study flags. Each is refused before any work, with
    // exit 2 and one line that names the problem, and nothing is written.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("afile"), "x").unwrap();
    // A listener that is not a viewer: it answers with HTTP/1 and closes.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    std::thread::spawn(move || {
        for s in listener.incoming().flatten() {
            use std::io::Write;
            let mut s = s;
            let _ = s.write_all(b"HTTP/1.1 400 Bad Request\r\n\r\n");
        }
    });
    let viewer = format!("rerun+http://127.0.0.1:{port}/proxy");
    std::fs::write(d.join("syntax.toml"), "[model\nm_a = 1\n").unwrap();
    std::fs::write(d.join("unknown_key.toml"), "[model]\nm_x = 1.0\n").unwrap();
    std::fs::write(d.join("unknown_section.toml"), "[modle]\nm_a = 1.0\n").unwrap();
    std::fs::write(d.join("wrong_type.toml"), "[run]\nt_max = \"long\"\n").unwrap();
    std::fs::write(
        d.join("nocsv.toml"),
        "[scenario]\nplacement = \"csv\"\ncsv = \"missing.csv\"\n",
    )
    .unwrap();
    std::fs::write(d.join("header.csv"), "a,b\n1,2\n").unwrap();
    std::fs::write(
        d.join("badheader.toml"),
        "[scenario]\ncsv = \"header.csv\"\n",
    )
    .unwrap();
    std::fs::write(d.join("row.csv"), "x,y\n1,2\n3,zz\n").unwrap();
    std::fs::write(d.join("badrow.toml"), "[scenario]\ncsv = \"row.csv\"\n").unwrap();
    std::fs::write(d.join("dup.csv"), "x,y\n1,2\n1,2\n").unwrap();
    std::fs::write(d.join("dup.toml"), "[scenario]\ncsv = \"dup.csv\"\n").unwrap();
    // Folders that hold a study of one kind (told by the file each kind keeps), and one that
    // holds only a provenance.json.
    for (dir, files) in [
        ("thr", &["threshold.json"][..]),
        ("swp", &["sweep.json"][..]),
        ("cmp", &["results.csv", "recommendation.csv"][..]),
        ("prov", &["provenance.json"][..]),
    ] {
        std::fs::create_dir(d.join(dir)).unwrap();
        for f in files {
            std::fs::write(d.join(dir).join(f), "{}").unwrap();
        }
    }
    std::fs::write(
        d.join("x.rrd"),
        [0x52u8, 0x52, 0x46, 0x32, 0xff, 0xfe, 0x00],
    )
    .unwrap();
    std::fs::write(d.join("binary.bin"), [0xffu8, 0xfe, 0x00, 0x81]).unwrap();
    let one_seed = "sweep.seeds=[1,1]";
    let cases: &[(&[&str], &str)] = &[
        // A study never writes into a folder of another kind of study.
        (
            &["sweep", "--out", "thr", "--set", one_seed],
            "thr holds a threshold study (threshold.json); a sweep needs a folder of its own",
        ),
        (
            &["sweep", "--out", "cmp", "--set", one_seed],
            "holds a comparison of integrators",
        ),
        (
            &["sweep", "--out", "prov", "--set", one_seed],
            "prov holds a provenance.json of no study",
        ),
        (
            &["compare", "--out", "swp", "--t-max", "1"],
            "swp holds a sweep (sweep.json); a comparison of integrators needs a folder",
        ),
        (
            &[
                "threshold",
                "--key",
                "model.gamma1",
                "--range",
                "1,2",
                "--until",
                "collision",
                "--out",
                "swp",
            ],
            "swp holds a sweep",
        ),
        (
            &["claims", "--seeds", "1", "--out", "thr"],
            "thr holds a threshold study",
        ),
        // The words of a file's values, not Rust's types.
        (
            &["sweep", "--set", "sweep.adaptive=0.1"],
            "expected a table { key = value, … }",
        ),
        (
            &["run", "--set", "scenario.target_start=[1,2,3]"],
            "a list of length 3, expected fewer",
        ),
        (
            &["run", "--set", "run.t_max=[1]"],
            "invalid type: list, expected a number",
        ),
        (
            &["run", "--set", "scenario.n_shepherds=-1"],
            "expected a whole number from 1 to 1000",
        ),
        (
            &["sweep", "--set", "sweep.n_sheep=[0.5]"],
            "expected a whole number from 1 to 100000",
        ),
        // `summary` says what it reads and what is missing.
        (&["summary", "x.rrd"], "x.rrd: a Rerun recording"),
        (
            &["summary", "binary.bin"],
            "binary.bin: not a shepherd run's CSV (not text)",
        ),
        (&["summary", "nothere"], "nothere: no such file or folder"),
        // A user's string with a newline stays on the one line, escaped.
        (&["run", "--set", "name=\"multi\\n\""], "got \"multi\\n\""),
        (&["run", "nope.toml"], "cannot read experiment"),
        (
            &["run", "--viewer", "rerun+http://127.0.0.1:9/proxy"],
            "no Rerun viewer listens",
        ),
        (&["run", "--viewer", "localhost:9876"], "expected a URL"),
        (&["compare", "--tol", "-1e-6"], "--tol"),
        (&["compare", "--integrators", "rk5"], "unknown integrator"),
        (&["compare", "--dynamics", "chaotic"], "not a dynamics"),
        (&["compare", "--reference", "dop853"], "method:setting"),
        (&["claims", "--sizes", "10,0"], "--sizes"),
        (&["claims", "--from-sweep", "nowhere"], "not a sweep folder"),
        (
            &["claims", "--from-threshold", "nowhere"],
            "not a threshold study folder",
        ),
        (&["figure", "fig1", "--set", "model.m_a=-1"], "model.m_a"),
        (&["run", "syntax.toml"], "syntax.toml:1"),
        (&["run", "unknown_key.toml"], "m_x"),
        (&["run", "unknown_section.toml"], "modle"),
        (&["run", "wrong_type.toml"], "[run]"),
        (&["run", "--set", "model.m_a=-1"], "model.m_a"),
        // Non-finite, also where the law ignores the key (the baseline's gain under lyapunov).
        (&["run", "--set", "controller.c1=nan"], "controller.c1"),
        // The arc formation's spread beyond a half circle, and a negative one.
        (
            &["run", "--controller", "arc", "--set", "controller.spread=4"],
            "controller.spread = 4 is wider than a half circle",
        ),
        (
            &[
                "run",
                "--controller",
                "arc",
                "--set",
                "controller.spread=-1",
            ],
            "controller.spread",
        ),
        // A goal layout whose goals crowd within 2·stop_radius.
        (
            &[
                "run",
                "--controller",
                "arc",
                "--set",
                "scenario.n_targets=2",
                "--set",
                "scenario.goal_circle=0.01",
            ],
            "scenario.goal_circle = 0.01 puts neighbouring goals",
        ),
        // A smallest-team rate outside (0, 1).
        (
            &[
                "threshold",
                "--key",
                "scenario.n_shepherds",
                "--range",
                "1,4",
                "--until",
                "reached",
                "--rate",
                "1.5",
                "--controller",
                "arc",
            ],
            "--rate 1.5: a success rate in (0, 1)",
        ),
        // A team key of the threshold study with an end that is not whole.
        (
            &[
                "threshold",
                "--key",
                "scenario.n_shepherds",
                "--range",
                "1,2.5",
                "--until",
                "reached",
            ],
            "scenario.n_shepherds takes whole numbers",
        ),
        (&["check", "--set", "run.t_max=inf"], "run.t_max"),
        (
            &["compare", "--integrators", "euler", "--dts", "1e-300"],
            "--dts 1e-300",
        ),
        (
            &["merge", "shard-1", "shard-2", "--out", "shard-2"],
            "one of the shards",
        ),
        (
            &[
                "run",
                "--set",
                "model.M_b=3",
                "--set",
                "model.m_b=5",
                "--set",
                "model.l_b=0.5",
            ],
            "inconsistent",
        ),
        (&["run", "--set", "model.gamma2=3"], "gamma_epsilon"),
        (&["run", "--controller", "sheepdog"], "controller.law"),
        (&["run", "--integrator", "rk45"], "integrator.method"),
        (
            &["run", "--integrator", "rk4", "--dt", "0"],
            "integrator.dt",
        ),
        (&["run", "--rtol", "-1e-6"], "integrator.rtol"),
        (&["run", "--sheep", "0"], "n_sheep"),
        (&["run", "--progress-every", "0"], "--progress-every"),
        (&["sweep", "--progress-every", "soon"], "--progress-every"),
        // A flag of the commands that report progress, not of merge (nor before a command).
        (&["merge", "--progress-every", "5", "x"], "--progress-every"),
        (&["--progress-every", "5", "run"], "run --progress-every"),
        (
            &["threshold", "--key", "model.K1"],
            "not provided: --range <LO,HI>; --until",
        ),
        (&["run", "--sheep", "1000000000"], "n_sheep must be between"),
        // A number far out of range is shown in exponent form, not in 309 digits.
        (&["sweep", "--set", "sweep.grid=1e308"], "got 1e308"),
        // A range a few digits too long is refused before it is expanded (it aborted,
        // failing to allocate a trillion seeds).
        (
            &["sweep", "--set", "sweep.seeds=[1,1000000000000]"],
            "a study has at most 10000000 runs",
        ),
        (
            &["sweep", "--set", "sweep.seeds=[1,2000000]"],
            "asks for 20000000 runs",
        ),
        (
            &["compare", "--seeds", "1..1000000000000"],
            "at most 10000000",
        ),
        // Errors in the user's words: the override blamed where it was typed, no Rust type
        // names, the nearest key suggested, a sweep's seeds explained.
        (
            &["run", "--set", "model.K1=abc"],
            "--set model.K1=\"abc\": [model] K1: invalid type: string \"abc\", expected a number",
        ),
        (
            &["run", "--set", "scenario.n_sheep=-3"],
            "expected a whole number from 1 to 100000",
        ),
        (
            &["run", "--set", "model.gama1=2"],
            "(did you mean `gamma1`?)",
        ),
        (
            &["run", "--set", "modle.K1=2"],
            "unknown section [modle] (did you mean [model]?)",
        ),
        (
            &["sweep", "--seeds", "3"],
            "a sweep takes its seeds from its file",
        ),
        (
            &["summary", "afile"],
            "afile: not a shepherd run's CSV (no column t, V",
        ),
        (&["summary", "."], "not a study folder"),
        // [sweep.adaptive]: each setting out of its range, and adaptive runs only locally.
        (
            &["sweep", "--set", "sweep.adaptive={half_width=0.5}"],
            "half_width must be in (0, 0.5), got 0.5",
        ),
        (
            &[
                "sweep",
                "--set",
                "sweep.adaptive={half_width=0.1, confidence=1.0}",
            ],
            "confidence must be in (0, 1)",
        ),
        (
            &["sweep", "--set", "sweep.adaptive={half_width=0.1, batch=0}"],
            "batch must be at least 1",
        ),
        (
            &[
                "sweep",
                "--set",
                "sweep.adaptive={half_width=0.1, batch=20, max_seeds=10}",
            ],
            "max_seeds (10) is smaller than batch (20)",
        ),
        (
            &[
                "sweep",
                "--set",
                "sweep.adaptive={half_width=0.1, max_seeds=500}",
            ],
            "more than the 100 seeds of sweep.seeds",
        ),
        (
            &["sweep", "--set", "sweep.adaptive={decide=1.5}"],
            "decide must be a rate in (0, 1)",
        ),
        (
            &[
                "sweep",
                "--set",
                "sweep.adaptive={half_width=0.1}",
                "--set",
                "sweep.seeds=[5]",
            ],
            "sweep.seeds must be [first, last]",
        ),
        (
            &[
                "sweep",
                "--set",
                "sweep.adaptive={confidence=0.9}",
                "--set",
                "sweep.controllers=[\"lyapunov\"]",
            ],
            "give half_width or decide",
        ),
        (
            &[
                "sweep",
                "--set",
                "sweep.adaptive={half_width=0.1}",
                "--shard",
                "1/2",
            ],
            "runs on one machine",
        ),
        (
            &[
                "sweep",
                "--set",
                "sweep.adaptive={half_width=0.1}",
                "--slurm-script",
                "4",
            ],
            "runs on one machine",
        ),
        (
            &["sweep", "--set", "sweep.adaptive={half_width=0.1, width=2}"],
            "width",
        ),
        (
            &["run", "--set", "scenario.target_start=[nan, 1.0]"],
            "target_start",
        ),
        (&["run", "--set", "scenario.target=10"], "scenario.target"),
        (&["run", "--t-max", "-5"], "run.t_max"),
        (
            &["run", "--set", "run.output_interval=0"],
            "run.output_interval",
        ),
        (&["run", "--set", "t_max=5"], "section.key=value"),
        (&["run", "--set", "sim.t_max=5"], "unknown section"),
        (&["run", "--set", "run.t_max"], "section.key=value"),
        (
            &[
                "run",
                "--controller",
                "farthest",
                "--set",
                "shepherd.dynamics=\"ideal_sliding\"",
            ],
            "sliding-mode",
        ),
        (
            &["run", "--set", "shepherd.dynamics=\"magic\""],
            "shepherd.dynamics",
        ),
        (
            &[
                "run",
                "--sheep",
                "2000",
                "--set",
                "scenario.min_separation=2",
            ],
            "cannot place",
        ),
        (&["run", "nocsv.toml"], "cannot read scenario CSV"),
        (&["run", "badheader.toml"], "header must be"),
        (&["run", "badrow.toml"], "row.csv:3"),
        (&["run", "dup.toml"], "apart"),
        (
            &["run", "--set", "scenario.shepherd_start=[13.0, 14.0]"],
            "singular",
        ),
        (&["run", "--sheep", "many"], "invalid value"),
        (&["run", "--frobnicate"], "--frobnicate"),
        (&["check", "--set", "model.K1=0"], "model.K1"),
        (
            &[
                "threshold",
                "--key",
                "model.m_x",
                "--range",
                "1,2",
                "--until",
                "collision",
            ],
            "model.m_x",
        ),
        (
            &[
                "threshold",
                "--key",
                "scenario.shepherd_start",
                "--range",
                "1,2",
                "--until",
                "collision",
            ],
            "scenario.shepherd_start",
        ),
        (
            &[
                "threshold",
                "--key",
                "model.gamma1",
                "--range",
                "2,1",
                "--until",
                "collision",
            ],
            "reversed",
        ),
        (
            &[
                "threshold",
                "--key",
                "model.gamma1",
                "--range",
                "0,1",
                "--log",
                "--until",
                "collision",
            ],
            "LO must be > 0",
        ),
        (
            &[
                "threshold",
                "--key",
                "model.gamma1",
                "--range",
                "1,2",
                "--until",
                "sliding",
            ],
            "not an outcome",
        ),
        (
            &[
                "threshold",
                "--key",
                "model.gamma1",
                "--range",
                "1,2",
                "--until",
                "min_pair_distance<0",
            ],
            "never negative",
        ),
        (
            &[
                "threshold",
                "--key",
                "scenario.seed",
                "--range",
                "1,2",
                "--until",
                "reached",
            ],
            "--seeds",
        ),
        (
            &[
                "compare",
                "--out",
                "afile",
                "--integrators",
                "rk4",
                "--dts",
                "1e-3",
                "--reference",
                "dop853:1e-8",
                "--t-max",
                "1",
            ],
            "not a folder",
        ),
        (&["figure", "fig1", "--out", "afile"], "not a folder"),
        (
            &["sweep", "--out", "afile", "--set", "sweep.seeds=[1,1]"],
            "not a folder",
        ),
        (&["run", "--out", "afile"], "not a folder"),
        (&["run", "--viewer", &viewer], "not a Rerun viewer"),
        (&["run", "--sheep", "-5"], "n_sheep"),
        (&["run", "--seed", "-1"], "scenario.seed"),
        (&["run", "--set", "model.K1=1"], "model.K1 = 1 must be > 1"),
        (&["run", "--set", "model.K1=0.5"], "in front of"),
        (
            &["run", "--integrator", "rk4", "--dt", "1e-300"],
            "integrator.dt",
        ),
        (&["run", "--set", "run.max_wall=-1"], "run.max_wall"),
        (&["run", "--frobnicate"], "--frobnicate"),
        (&["run", "--integrator"], "--integrator"),
        (&["compare", "--dts", "1e-3,x"], "--dts"),
        (&["compare", "--seeds", "3..1"], "the range is empty"),
        (&["compare", "--seeds", "1,x"], "x is not a seed"),
        (&["compare", "--repeats", "0"], "--repeats 0"),
        (&["compare", "--norm", "l7"], "--norm"),
        (&["merge", "--out", "m"], "required"),
        (&["recover", "afile"], "not a partial recording"),
        (&["sweep", "--slurm-script", "2", "--fresh"], "drop --fresh"),
        // Teams: every new key's bad values.
        (
            &["run", "--set", "scenario.n_shepherds=0"],
            "scenario.n_shepherds must be between 1 and",
        ),
        (
            &["run", "--set", "scenario.n_targets=0"],
            "scenario.n_targets must be between 1 and",
        ),
        (
            &[
                "run",
                "--controller",
                "farthest",
                "--set",
                "scenario.n_targets=11",
            ],
            "scenario.n_targets = 11 is more than the 10 sheep",
        ),
        (
            &[
                "run",
                "--controller",
                "farthest",
                "--set",
                "scenario.n_targets=2",
                "--set",
                "scenario.targets=[3, 3]",
            ],
            "lists sheep 3 twice",
        ),
        (
            &[
                "run",
                "--controller",
                "farthest",
                "--set",
                "scenario.n_targets=2",
                "--set",
                "scenario.targets=[0, 12]",
            ],
            "scenario.targets[1] = 12 is out of range",
        ),
        (
            &[
                "run",
                "--set",
                "scenario.n_shepherds=2",
                "--set",
                "scenario.n_targets=2",
                "--set",
                "scenario.shepherd_starts=[[17.0, 17.0], [13.0, 14.0]]",
            ],
            "shepherd 1 starts on target sheep 0",
        ),
        (
            &[
                "run",
                "--set",
                "scenario.shepherd_starts=[[1.0, 1.0], [2.0, 2.0]]",
            ],
            "scenario.shepherd_starts has 2 points, but scenario.n_shepherds = 1",
        ),
        (
            &[
                "run",
                "--controller",
                "farthest",
                "--set",
                "scenario.n_targets=2",
                "--set",
                "scenario.goals=[[0.0, 0.0]]",
            ],
            "scenario.goals has 1 point, but scenario.n_targets = 2",
        ),
        (
            &[
                "run",
                "--controller",
                "farthest",
                "--set",
                "scenario.n_targets=2",
                "--set",
                "scenario.target_starts=[[1.0, nan], [2.0, 2.0]]",
            ],
            "scenario.target_starts",
        ),
        (
            &["run", "--set", "scenario.n_shepherds=2"],
            "the lyapunov law runs one shepherd per target",
        ),
    ];
    let before = common::listing(d);
    for (args, needle) in cases {
        let out = shepherd(d, args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: exit {:?}, stderr {err}",
            out.status.code()
        );
        assert!(
            err.contains(needle),
            "{args:?}: stderr lacks {needle:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line: {err}");
        // Refused before anything is printed (a run's header, a study's banner).
        assert!(
            out.stdout.is_empty(),
            "{args:?} printed before refusing: {}",
            String::from_utf8_lossy(&out.stdout)
        );
        // No Rust type or serde word in a message.
        for word in [
            "expected struct",
            "sequence",
            "expected a map",
            "usize",
            "f64",
        ] {
            assert!(!err.contains(word), "{args:?}: {word:?} in {err}");
        }
    }
    assert_eq!(common::listing(d), before, "nothing written for bad input");
}

/// `shepherd` as a user without root's powers: itself where the tests run as another user;
/// as `nobody` (setpriv) where they run as root, who may write into any folder. `None` where
/// neither is possible.
fn shepherd_unprivileged(dir: &Path, args: &[&str]) -> Option<Output> {
    let root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| o.stdout.starts_with(b"0\n"));
    let mut c = if root {
        let mut c = Command::new("setpriv");
        c.args(["--reuid=65534", "--regid=65534", "--clear-groups"]);
        c.arg(env!("CARGO_BIN_EXE_shepherd"));
        c
    } else {
        Command::new(env!("CARGO_BIN_EXE_shepherd"))
    };
    c.args(args).current_dir(dir).output().ok()
}

#[test]
fn an_existing_folder_that_cannot_be_written_is_exit_2_naming_the_folder() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The user the binary runs as must reach the folder, and be refused only inside `ro`.
    std::fs::set_permissions(d, std::fs::Permissions::from_mode(0o755)).unwrap();
    std::fs::create_dir(d.join("ro")).unwrap();
    std::fs::set_permissions(d.join("ro"), std::fs::Permissions::from_mode(0o555)).unwrap();
    let cases: &[&[&str]] = &[
        &["run", "--out", "ro", "--t-max", "1"],
        &[
            "sweep",
            "--out",
            "ro",
            "--set",
            "sweep.seeds=[1,1]",
            "--set",
            "run.t_max=1",
        ],
        &[
            "threshold",
            "--key",
            "model.K1",
            "--range",
            "1.5,3",
            "--until",
            "reached",
            "--seeds",
            "1",
            "--out",
            "ro",
        ],
    ];
    for args in cases {
        let Some(out) = shepherd_unprivileged(d, args) else {
            eprintln!("skipped: neither a user without root's powers nor setpriv to become one");
            return;
        };
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        let line = err.lines().last().unwrap_or_default();
        assert!(
            line.contains("cannot write into output folder ro")
                && !line.contains(".partial")
                && !line.contains(".shepherd.lock"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert_eq!(
        std::fs::read_dir(d.join("ro")).unwrap().count(),
        0,
        "nothing written"
    );
}

/// The lines of `err` that start with `prefix`.
fn lines_with<'a>(err: &'a str, prefix: &str) -> Vec<&'a str> {
    err.lines().filter(|l| l.starts_with(prefix)).collect()
}

#[test]
fn a_log_gets_plain_progress_lines_and_a_quiet_run_none() {
    // stderr is a pipe here, as in a Slurm job's output or under nohup: progress comes as whole
    // lines at most every --progress-every seconds (here: at every sample), never redrawn.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["run", "--t-max", "5", "--no-csv", "--no-rrd", "--no-mcap"];
    let often = shepherd(d, &[&base[..], &["--progress-every", "1e-9"]].concat());
    assert!(often.status.success());
    let err = String::from_utf8_lossy(&often.stderr);
    assert!(
        !err.contains('\r'),
        "a log gets no carriage returns: {err:?}"
    );
    let lines = lines_with(&err, "progress: t = ");
    assert!(lines.len() >= 10, "{err}");
    let field = |line: &str, after: &str, end: char| -> f64 {
        let rest = &line[line.find(after).unwrap() + after.len()..];
        rest[..rest.find(end).unwrap()].trim().parse().unwrap()
    };
    let mut last = (0.0, 0.0);
    for l in &lines {
        assert!(l.contains(" / 5 (") && l.ends_with(" elapsed"), "{l}");
        let (t, rhs) = (field(l, "t = ", '/'), field(l, "steps, ", 'R'));
        assert!(
            t >= last.0 && t <= 5.0 && rhs >= last.1,
            "{l} after {last:?}"
        );
        last = (t, rhs);
    }
    assert!(
        last.0 > 4.0 && last.1 > 100.0,
        "the lines follow the run: {last:?}"
    );
    // The default interval is a minute: a run this short says nothing, and -q never does.
    let plain = shepherd(d, &base);
    let quiet = shepherd(
        d,
        &[&base[..], &["-q", "--progress-every", "1e-9"]].concat(),
    );
    for out in [&plain, &quiet] {
        assert!(out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(lines_with(&err, "progress:").is_empty(), "{err}");
    }

    // A study reports runs done out of all, in a line of its own each time.
    let often = [
        common::TINY_SWEEP,
        &["--out", "o", "--progress-every", "1e-9"],
    ]
    .concat();
    let sweep = shepherd(d, &often);
    assert!(sweep.status.success());
    let err = String::from_utf8_lossy(&sweep.stderr);
    let runs = std::fs::read_to_string(d.join("o/runs.jsonl")).unwrap();
    let total = runs.lines().count();
    let counts: Vec<usize> = err
        .lines()
        .filter_map(|l| {
            let (_, rest) = l.split_once(": ")?;
            let (done, rest) = rest.split_once('/')?;
            rest.starts_with(&format!("{total} runs ("))
                .then(|| done.parse().unwrap())
        })
        .collect();
    assert!(!counts.is_empty(), "{err}");
    assert!(counts.windows(2).all(|w| w[0] <= w[1]) && counts[counts.len() - 1] <= total);

    // A Slurm script's shards report at the interval it was written with, or not at all.
    for (flags, shard_end) in [
        (&["--progress-every", "90"][..], "--progress-every 90"),
        (&["-q"][..], "--quiet"),
    ] {
        let script = shepherd(d, &[&["sweep", "--slurm-script", "2"][..], flags].concat());
        let text = String::from_utf8_lossy(&script.stdout);
        let shard = text.lines().find(|l| l.contains("shard-$k")).unwrap();
        assert!(shard.ends_with(shard_end), "{shard}");
    }
}

#[test]
fn ci_runs_exactly_the_readme_test_command() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let ci = std::fs::read_to_string(root.join(".ci/run")).unwrap();
    let setup = readme.split("## Set-up").nth(1).unwrap();
    let command = setup
        .lines()
        .find(|l| l.starts_with("pip install"))
        .expect("the README's test command");
    assert!(
        ci.contains(&format!("readme_test='{command}'")),
        ".ci/run does not run the README's test command: {command}"
    );
}

#[test]
fn a_sweep_file_run_as_one_experiment_says_its_sweep_is_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let preset = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/k1-ly-map.toml");
    let p = preset.to_str().unwrap();
    let out = shepherd(
        dir.path(),
        &[&["run", p, "--t-max", "0.1"], &common::JSON_ONLY[..]].concat(),
    );
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("[sweep] is ignored") && err.contains("[50]") && err.contains("N = 10"),
        "{err}"
    );
    // `config` prints the whole file, sweep and all: no such warning there.
    let out = shepherd(dir.path(), &["config", p]);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("[sweep] is ignored"));
}

#[test]
fn sweep_and_threshold_print_their_result_tables_when_they_finish() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = shepherd(
        d,
        &[
            "sweep",
            "--set",
            "sweep.n_sheep=[4]",
            "--set",
            "sweep.seeds=[1,3]",
            "--set",
            "run.t_max=20",
            "--out",
            "sw",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let table: Vec<&str> = text
        .lines()
        .skip_while(|l| !l.starts_with("n_sheep  controller"))
        .take_while(|l| !l.is_empty())
        .collect();
    assert!(
        table
            .first()
            .is_some_and(|h| h.contains("success_rate") && h.contains("success_hi95")),
        "{text}"
    );
    // One row per law, each the file's: N, law, runs, reached.
    let csv = std::fs::read_to_string(d.join("sw/outcomes.csv")).unwrap();
    for (row, line) in table[1..].iter().zip(csv.lines().skip(1)) {
        let f: Vec<&str> = line.split(',').collect();
        let shown: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(&shown[..4], &f[..4], "{row} against {line}");
    }
    assert_eq!(table.len(), 3, "{text}");

    let out = shepherd(
        d,
        &[
            "threshold",
            "--key",
            "model.gamma1",
            "--range",
            "1,40",
            "--until",
            "reached",
            "--seeds",
            "1..2",
            "--sizes",
            "4",
            "--set",
            "run.t_max=20",
            "--out",
            "th",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("model.gamma1 threshold per size"), "{text}");
    // The row of N = 4 is the file's: placements, found, below and above the range.
    let q = std::fs::read_to_string(d.join("th/quantiles.csv")).unwrap();
    let f: Vec<&str> = q.lines().nth(1).unwrap().split(',').collect();
    let row = text
        .lines()
        .find(|l| l.trim_start().starts_with("4 "))
        .unwrap();
    let shown: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(&shown[..5], &f[..5], "{row} against {q}");
}

#[test]
fn completions_and_the_man_page_come_from_the_command_lines_definitions() {
    let dir = tempfile::tempdir().unwrap();
    for shell in ["bash", "zsh", "fish"] {
        let out = shepherd(dir.path(), &["completions", shell]);
        assert!(out.status.success(), "{shell}");
        let text = String::from_utf8_lossy(&out.stdout);
        // Every subcommand and a flag of one are offered.
        for word in ["sweep", "threshold", "compare", "--record-failures"] {
            assert!(text.contains(word), "{shell} completions lack {word}");
        }
    }
    if Command::new("bash").arg("--version").output().is_ok() {
        // The bash script is valid bash.
        let script = dir.path().join("c.bash");
        std::fs::write(
            &script,
            shepherd(dir.path(), &["completions", "bash"]).stdout,
        )
        .unwrap();
        let ok = Command::new("bash")
            .arg("-n")
            .arg(&script)
            .status()
            .unwrap();
        assert!(ok.success());
    }
    let man = shepherd(dir.path(), &["man"]);
    assert!(man.status.success());
    let text = String::from_utf8_lossy(&man.stdout);
    assert!(
        text.contains(".TH shepherd 1") && text.contains("sweep"),
        "{text}"
    );
}

#[test]
fn a_starter_file_runs_without_warnings_and_sweeps_over_a_key_it_leaves_commented() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = shepherd(d, &["new", "mine"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(d.join("mine.toml")).unwrap();
    // Named after NAME, short of values: only the starter's keys are set.
    assert!(
        text.contains("name = \"mine\"") && text.contains("# K1 = 1.5"),
        "{text}"
    );
    let set: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('[') && l.contains(" = "))
        .collect();
    assert_eq!(set.len(), 7, "{set:?}");
    // It settles the placed swarm, so its smallest pair distance measures the shepherd.
    assert!(text.contains("settle = 0.5"), "{text}");
    let run = shepherd(d, &["run", "mine.toml", "--t-max", "1", "--json"]);
    assert!(run.status.success());
    assert!(
        String::from_utf8_lossy(&run.stderr).trim().is_empty(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(d.join("recordings/mine.csv").exists());
    let sweep = shepherd(
        d,
        &[
            "sweep",
            "mine.toml",
            "--set",
            "sweep.vary={\"model.K1\"=[1.5,2]}",
            "--set",
            "sweep.seeds=[1,1]",
            "--set",
            "run.t_max=2",
            "--set",
            "sweep.controllers=[\"lyapunov\"]",
        ],
    );
    assert!(
        sweep.status.success(),
        "{}",
        String::from_utf8_lossy(&sweep.stderr)
    );
    // A second `new` of the same name is refused; --force overwrites.
    let again = shepherd(d, &["new", "mine"]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("exists"));
    assert!(shepherd(d, &["new", "mine", "--force"]).status.success());
    let bad = shepherd(d, &["new", "a b"]);
    assert_eq!(bad.status.code(), Some(2));
    // A name given as the file it makes, or with a folder, is that file (not mine.toml.toml).
    std::fs::create_dir(d.join("sub")).unwrap();
    for (arg, file) in [
        ("other.toml", "other.toml"),
        ("sub/third.toml", "sub/third.toml"),
    ] {
        let out = shepherd(d, &["new", arg]);
        assert!(out.status.success(), "{arg}: {out:?}");
        let text = std::fs::read_to_string(d.join(file)).unwrap();
        let stem = file.rsplit('/').next().unwrap().trim_end_matches(".toml");
        assert!(text.contains(&format!("name = \"{stem}\"")), "{text}");
    }
    assert!(!d.join("other.toml.toml").exists());
}

#[test]
fn compare_explains_its_columns_and_says_when_its_window_is_cut_short() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "compare",
        "--integrators",
        "dopri5",
        "--tol",
        "1e-5",
        "--no-rrd",
        "--repeats",
        "1",
    ];
    let short = shepherd(
        dir.path(),
        &[&args[..], &["--t-max", "2", "--out", "a"]].concat(),
    );
    assert!(
        short.status.success(),
        "{}",
        String::from_utf8_lossy(&short.stderr)
    );
    let text = String::from_utf8_lossy(&short.stdout);
    assert!(
        text.contains("V↑ sl/raw: sample intervals in which V rose"),
        "{text}"
    );
    assert!(
        text.contains("min dist: the smallest distance between two sheep"),
        "{text}"
    );
    assert!(
        text.contains(
            "note: compared over t ∈ [0, 2], shorter than the experiment's own span (t_max = 200)"
        ),
        "{text}"
    );
    // A file whose own span is the window compared: no note.
    std::fs::write(dir.path().join("short.toml"), "[run]\nt_max = 2.0\n").unwrap();
    let whole = shepherd(
        dir.path(),
        &[&args[..], &["short.toml", "--out", "b"]].concat(),
    );
    assert!(
        whole.status.success(),
        "{}",
        String::from_utf8_lossy(&whole.stderr)
    );
    assert!(!String::from_utf8_lossy(&whole.stdout).contains("note: compared over"));
}

#[test]
fn the_csv_holds_every_sheep_when_asked_and_keeps_its_columns_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |extra: &[&str], name: &str| {
        let mut args = vec![
            "run",
            "--sheep",
            "4",
            "--t-max",
            "0.5",
            "--no-rrd",
            "--no-mcap",
        ];
        args.extend_from_slice(extra);
        let name = format!("name=\"{name}\"");
        args.extend_from_slice(&["--set", &name, "-q"]);
        assert!(shepherd(d, &args).status.success());
    };
    run(&[], "plain");
    run(&["--set", "output.csv_sheep=true"], "herd");
    let plain = std::fs::read_to_string(d.join("recordings/plain.csv")).unwrap();
    let herd = std::fs::read_to_string(d.join("recordings/herd.csv")).unwrap();
    let header: Vec<&str> = herd.lines().next().unwrap().split(',').collect();
    let plain_header = plain.lines().next().unwrap();
    assert!(!plain_header.contains("sheep_"), "{plain_header}");
    // The same columns first, then a pair per sheep; the target's pair is its sheep's.
    assert_eq!(header[..header.len() - 8].join(","), plain_header);
    assert_eq!(
        &header[header.len() - 8..header.len() - 6],
        &["sheep_0_x", "sheep_0_y"]
    );
    for (a, b) in plain.lines().zip(herd.lines()).skip(1) {
        let f: Vec<&str> = b.split(',').collect();
        assert!(b.starts_with(a), "the shared columns agree");
        let at = |c: &str| f[header.iter().position(|h| *h == c).unwrap()];
        assert_eq!(
            (at("target_x"), at("target_y")),
            (at("sheep_0_x"), at("sheep_0_y"))
        );
    }
}

#[test]
fn summary_reads_a_study_folder_alone_and_says_whether_it_is_complete() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = shepherd(
        d,
        &[
            "sweep",
            "--set",
            "sweep.n_sheep=[4]",
            "--set",
            "sweep.seeds=[1,4]",
            "--set",
            "run.t_max=20",
            "--out",
            "sw",
            "-q",
        ],
    );
    assert!(sweep.status.success());
    let printed = String::from_utf8_lossy(&sweep.stdout).to_string();
    let s = shepherd(d, &["summary", "sw"]);
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let text = String::from_utf8_lossy(&s.stdout).to_string();
    assert!(
        text.starts_with("sweep fig2: 8 of 8 runs, complete"),
        "{text}"
    );
    // The same table the sweep printed when it finished.
    let table = |t: &str| -> Vec<String> {
        t.lines()
            .skip_while(|l| !l.starts_with("n_sheep"))
            .take_while(|l| !l.is_empty())
            .map(str::to_string)
            .collect()
    };
    assert_eq!(table(&text), table(&printed));
    // Runs lost from the log: the folder alone says it is partial.
    let log = d.join("sw/runs.jsonl");
    let lines: Vec<String> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    std::fs::write(&log, lines[..5].join("\n") + "\n").unwrap();
    let text = String::from_utf8_lossy(&shepherd(d, &["summary", "sw"]).stdout).to_string();
    assert!(
        text.starts_with("sweep fig2: 5 of 8 runs, partial"),
        "{text}"
    );
    assert!(
        text.contains("complete"),
        "the partial table has its complete column: {text}"
    );
}

#[test]
fn the_work_precision_diagram_labels_its_points_rings_the_recommended_and_names_the_reference() {
    let dir = tempfile::tempdir().unwrap();
    let out = shepherd(
        dir.path(),
        &[
            "compare",
            "--integrators",
            "dopri5,rk4",
            "--tol",
            "1e-4,1e-6",
            "--dts",
            "0.01",
            "--t-max",
            "2",
            "--repeats",
            "1",
            "--no-rrd",
            "--out",
            "c",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(dir.path().join("c/work-precision.svg")).unwrap();
    // The coloured texts of the diagram (the notes by the points; titles, ticks and legend
    // entries are black).
    let texts: Vec<&str> = svg
        .split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>'))
        .filter(|(attrs, _)| !attrs.contains(r##"fill="#000000""##))
        .filter_map(|(_, rest)| rest.split('<').next())
        .map(str::trim)
        .collect();
    let count = |s: &str| texts.iter().filter(|t| **t == s).count();
    // Each cell's point is labelled with its setting in both panels (wall time, RHS evaluations).
    assert_eq!(count("1e-4"), 2, "{texts:?}");
    assert_eq!(count("1e-6"), 2, "{texts:?}");
    assert_eq!(count("dt 0.01"), 2, "{texts:?}");
    assert_eq!(
        texts
            .iter()
            .filter(|t| t.starts_with("reference&apos;s own error "))
            .count(),
        2,
        "{texts:?}"
    );
    // A ring around each recommended cell in each panel.
    let recs = std::fs::read_to_string(dir.path().join("c/recommendation.csv")).unwrap();
    let mut chosen: Vec<&str> = recs
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap())
        .filter(|label| !label.is_empty())
        .collect();
    chosen.sort_unstable();
    chosen.dedup();
    assert!(!chosen.is_empty(), "{recs}");
    assert_eq!(svg.matches(r#"r="8""#).count(), 2 * chosen.len(), "{recs}");
    assert!(svg.contains("recommended (recommendation.csv)"));
}

#[test]
fn summary_of_a_runs_mcap_tells_how_it_stopped_and_which_build_made_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = shepherd(
        d,
        &[
            "run", "--t-max", "30", "--json", "--no-csv", "--no-rrd", "-q",
        ],
    );
    assert!(run.status.success());
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let s = shepherd(d, &["summary", "recordings/fig1a.mcap"]);
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let text = String::from_utf8_lossy(&s.stdout).to_string();
    let stop = format!(
        "stopped: {} at t = {}",
        v["stop_reason"].as_str().unwrap(),
        v["t_end"].as_f64().unwrap()
    );
    assert!(text.contains(&stop), "{stop}\n{text}");
    assert!(
        text.contains(&format!("{} samples", v["samples"])),
        "{text}"
    );
    let build = v["provenance"]["git_revision"].as_str().unwrap();
    assert!(
        text.contains(&format!("made by build 0.1.0 {}", &build[..12])),
        "{text}"
    );
    // Not an MCAP of a run: one line, exit 2.
    std::fs::write(d.join("junk.mcap"), "not mcap").unwrap();
    let bad = shepherd(d, &["summary", "junk.mcap"]);
    assert_eq!(bad.status.code(), Some(2));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("not a shepherd run's MCAP") && err.lines().count() == 1,
        "{err}"
    );
}

#[test]
fn summary_of_a_runs_files_says_which_smallest_pair_distance_it_gives() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = shepherd(d, &["run", "--t-max", "5", "--json"]);
    assert!(run.status.success());
    let v = json(&run);
    let located = v["min_pair_distance"].as_f64().unwrap();
    let settled = v["min_pair_distance_settled"].as_f64().unwrap();
    // The MCAP keeps the run's own values: the same numbers, said to be over every step.
    let mcap = shepherd(d, &["summary", "recordings/fig1a.mcap"]);
    let text = String::from_utf8_lossy(&mcap.stdout).to_string();
    assert!(
        text.contains(&format!(
            "smallest pair distance {located} (over every step), {settled} once the placed swarm settled"
        )),
        "{text}"
    );
    // The CSV holds samples, and says so: its figure is the samples', no smaller.
    let csv = shepherd(d, &["summary", "recordings/fig1a.csv"]);
    let text = String::from_utf8_lossy(&csv.stdout).to_string();
    let sampled: f64 = text
        .split("smallest pair distance over the samples ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("{text}"));
    assert!(sampled > located, "{sampled} {located}");
}

#[test]
fn a_baseline_is_reported_with_what_it_uses_and_k1_it_ignores_is_warned_of() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = shepherd(
        d,
        &[
            "run",
            "--controller",
            "farthest",
            "--t-max",
            "1",
            "--no-rrd",
        ],
    );
    assert!(base.status.success());
    let (out, err) = (
        String::from_utf8_lossy(&base.stdout).to_string(),
        String::from_utf8_lossy(&base.stderr).to_string(),
    );
    // Fig. 1a sets model.K1, which the baseline does not read.
    assert!(
        err.contains(
            "warning: model.K1 applies only to the laws that steer to y_d = K1·x_T (lyapunov, \
             lyapunov_sampled, lyapunov_arc) and is ignored"
        ),
        "{err}"
    );
    assert!(
        !out.contains("Desired position") && !out.contains("Lyapunov V"),
        "{out}"
    );
    let check = shepherd(d, &["check", "--controller", "farthest"]);
    assert!(!String::from_utf8_lossy(&check.stdout).contains("K1"));
    // The proposed law reports both, and warns of nothing.
    let law = shepherd(d, &["run", "--t-max", "1", "--no-rrd"]);
    let out = String::from_utf8_lossy(&law.stdout).to_string();
    assert!(
        out.contains("Desired position (eq. ey): K1 = 1.5") && out.contains("Lyapunov V"),
        "{out}"
    );
    assert!(!String::from_utf8_lossy(&law.stderr).contains("K1"));
}

#[test]
fn a_sweep_prints_the_warnings_of_its_cells_once_each_with_the_cells() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Two targets with the default goals share the origin: those cells cannot succeed.
    let out = shepherd(
        d,
        &[
            "sweep",
            "--set",
            "sweep.vary={\"scenario.n_targets\"=[1,2]}",
            "--set",
            "sweep.controllers=[\"farthest\"]",
            "--set",
            "sweep.n_sheep=[6, 7]",
            "--set",
            "sweep.seeds=[1,1]",
            "--set",
            "run.t_max=0.5",
            "--set",
            "controller.sample_period=0.05",
            "-q",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    let shared: Vec<&str> = err.lines().filter(|l| l.contains("share a goal")).collect();
    assert_eq!(shared.len(), 1, "{err}");
    assert!(
        shared[0].starts_with("warning: scenario.goals: targets 0 and 1 share a goal")
            && shared[0].ends_with("(in n_targets=2, N = 6; n_targets=2, N = 7)"),
        "{}",
        shared[0]
    );
    // The file's K1, which no law of this sweep reads, is told once too.
    assert_eq!(err.matches("model.K1 applies only to").count(), 1, "{err}");
}

#[test]
fn compare_and_summary_name_which_error_they_print() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = shepherd(
        d,
        &[
            "compare",
            "--integrators",
            "rk4",
            "--dts",
            "1e-2,5e-3",
            "--seeds",
            "1,2",
            "--t-max",
            "1",
            "--repeats",
            "1",
            "--no-rrd",
            "--out",
            "c",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout).to_string();
    let rec = std::fs::read_to_string(d.join("c/recommendation.csv")).unwrap();
    let header: Vec<&str> = rec.lines().next().unwrap().split(',').collect();
    let col = |row: &str, name: &str| -> f64 {
        let i = header.iter().position(|c| *c == name).unwrap();
        row.split(',').nth(i).unwrap().parse().unwrap()
    };
    let label = header.iter().position(|c| *c == "label").unwrap();
    let row = rec
        .lines()
        .skip(1)
        .find(|r| !r.split(',').nth(label).unwrap().is_empty())
        .expect("a recommended cell");
    let worst = col(row, "error_worst");
    assert!(
        worst > col(row, "error"),
        "two placements: the worst is above the median"
    );
    assert!(
        table.contains(&format!("worst error over the placements {worst:.1e}")),
        "{table}"
    );
    let summary = shepherd(d, &["summary", "c"]);
    let text = String::from_utf8_lossy(&summary.stdout).to_string();
    assert!(
        text.contains("error_median") && text.contains("error_worst"),
        "{text}"
    );
}

#[test]
fn study_folders_of_different_kinds_do_not_mix_and_keep_their_provenance() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = shepherd(
        d,
        &[
            "sweep",
            "--out",
            "sw",
            "--set",
            "sweep.seeds=[1,1]",
            "--set",
            "sweep.n_sheep=[5]",
            "--set",
            "run.t_max=0.5",
            "-q",
        ],
    );
    assert!(
        sweep.status.success(),
        "{}",
        String::from_utf8_lossy(&sweep.stderr)
    );
    let threshold = shepherd(
        d,
        &[
            "threshold",
            "--key",
            "model.gamma1",
            "--range",
            "1,2",
            "--until",
            "collision",
            "--seeds",
            "1..1",
            "--sizes",
            "5",
            "--set",
            "run.t_max=0.5",
            "--out",
            "th",
            "-q",
        ],
    );
    assert!(
        threshold.status.success(),
        "{}",
        String::from_utf8_lossy(&threshold.stderr)
    );
    let contents = |dir: &str| -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(d.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
            .collect();
        v.sort();
        v
    };
    let (sw, th) = (contents("sw"), contents("th"));
    let cases: [&[&str]; 3] = [
        &[
            "compare",
            "--integrators",
            "rk4",
            "--dts",
            "1e-2",
            "--t-max",
            "0.5",
            "--out",
            "sw",
        ],
        &[
            "sweep",
            "--set",
            "sweep.seeds=[1,1]",
            "--set",
            "sweep.n_sheep=[5]",
            "--out",
            "th",
        ],
        &[
            "threshold",
            "--key",
            "model.K1",
            "--range",
            "1.5,2",
            "--until",
            "reached",
            "--seeds",
            "1..1",
            "--sizes",
            "5",
            "--out",
            "sw",
        ],
    ];
    for args in cases {
        let out = shepherd(d, args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("needs a folder of its own") && err.trim().lines().count() == 1,
            "{err}"
        );
    }
    // Nothing in either folder changed, their provenance.json among it.
    assert_eq!(contents("sw"), sw);
    assert_eq!(contents("th"), th);
}

#[test]
fn summary_of_a_team_runs_files_names_its_shepherds_and_targets() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["run", "--t-max", "0.5", "--out", "out", "--force", "-q"];
        args.extend_from_slice(extra);
        assert!(shepherd(dir.path(), &args).status.success());
    };
    run(&[
        "--controller",
        "arc",
        "--set",
        "scenario.n_shepherds=3",
        "--set",
        "scenario.n_targets=2",
        "--set",
        "scenario.goal_line=1.0",
    ]);
    for f in ["out/fig1a.mcap", "out/fig1a.csv"] {
        let out = shepherd(dir.path(), &["summary", f]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("3 shepherds, 2 targets, "), "{f}: {text}");
        assert!(
            text.contains("the farthest target's |x_T| at the end"),
            "{f}: {text}"
        );
    }
    // The MCAP keeps which shepherd plays which role.
    let out = shepherd(dir.path(), &["summary", "out/fig1a.mcap"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("roles: S0 arc T0 -45°; S1 arc T1 0°; S2 arc T0 +45°"),
        "{text}"
    );
    // The paper's one shepherd and one target: the summary says nothing of a team.
    run(&[]);
    for f in ["out/fig1a.mcap", "out/fig1a.csv"] {
        let out = shepherd(dir.path(), &["summary", f]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            !text.contains("shepherd,") && !text.contains("target,"),
            "{f}: {text}"
        );
        assert!(text.contains(", |x_T| at the end"), "{f}: {text}");
        assert!(!text.contains("roles"), "{f}: {text}");
    }
}

#[test]
fn a_threshold_warns_of_the_runs_it_makes_not_of_goals_its_key_replaces() {
    // Two targets with no goals given would share the origin; the study places them with its
    // key, so it must not warn of a shared goal — and still warns of what does apply.
    let dir = tempfile::tempdir().unwrap();
    let out = shepherd(
        dir.path(),
        &[
            "threshold",
            "--key",
            "scenario.goal_line",
            "--range",
            "1,2",
            "--until",
            "reached",
            "--controller",
            "arc",
            "--set",
            "scenario.n_shepherds=2",
            "--set",
            "scenario.n_targets=2",
            "--set",
            "model.K1=2",
            "--sizes",
            "10",
            "--seeds",
            "1",
            "--scan",
            "2",
            "--t-max",
            "1",
            "--out",
            "t",
            "-q",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("share a goal"), "{err}");
    assert!(err.contains("model.K1 applies only"), "{err}");
}
