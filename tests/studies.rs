//! Sweeps (whole, resumed, sharded and merged; over varied keys; with recorded failures), the
//! Fig. 1 command and the claims report.

mod common;

use shepherd::study::sweep::{merge, run_sweep, SweepDef};
use shepherd::study::Ensemble;
use std::path::Path;
use std::process::Command;

fn small_sweep() -> SweepDef {
    let sets: Vec<String> = [
        "sweep.n_sheep=[5, 8]",
        "sweep.seeds=[1, 3]",
        "sweep.grid=0.5",
        "run.t_max=4.0",
        "name=\"small\"",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    SweepDef::load(None, &sets).expect("valid sweep")
}

/// The Fig. 2 campaign (which sets `[model] K1`) with `"model.K1"` in its own `[sweep.vary]`.
fn root_file_with_vary() -> tempfile::NamedTempFile {
    let text = shepherd::study::sweep::DEFAULT_SWEEP.replace(
        "[sweep.methods]",
        "[sweep.vary]\n\"model.K1\" = [2.0, 3.0]\n\n[sweep.methods]",
    );
    let mut f = tempfile::Builder::new().suffix(".toml").tempfile().unwrap();
    std::io::Write::write_all(&mut f, text.as_bytes()).unwrap();
    f
}

fn flag() -> Ensemble {
    Ensemble::new(None, Ensemble::no_interrupt())
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_sweep_gives_the_same_summary_whole_resumed_and_as_merged_shards() {
    let def = small_sweep();
    assert_eq!(def.tasks().len(), 2 * 2 * 3);
    let root = tempfile::tempdir().unwrap();
    let whole = root.path().join("whole");
    let r = run_sweep(&def, &whole, (1, 1), &flag()).unwrap();
    assert_eq!((r.total, r.ran, r.already_done), (12, 12, 0));
    let summary = read(&whole.join("summary.csv"));
    let lines: Vec<&str> = summary.lines().collect();
    // 2 sizes × 2 controllers × (4.0 / 0.5 + 1) grid times, plus the header.
    assert_eq!(lines.len(), 1 + 2 * 2 * 9);
    assert!(lines[0].starts_with("n_sheep,controller,t,runs,mean,median,p10,p90"));

    // Resume after a kill: five runs done, the sixth line torn in the middle.
    let resumed = root.path().join("resumed");
    std::fs::create_dir_all(&resumed).unwrap();
    std::fs::copy(whole.join("sweep.json"), resumed.join("sweep.json")).unwrap();
    let runs = read(&whole.join("runs.jsonl"));
    // The kept records as a version before RKC's own counts were recorded wrote them: a
    // folder keeps its meaning when the summary gains keys.
    assert!(
        runs.lines().all(|l| l.contains("\"stages\":")),
        "rkc's counts are kept"
    );
    let older: Vec<String> = runs
        .lines()
        .take(6)
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            let s = v["summary"].as_object_mut().unwrap();
            assert!(s.remove("stages").is_some() && s.remove("rho_estimates").is_some());
            v.to_string()
        })
        .collect();
    let kept: Vec<&str> = older.iter().map(String::as_str).collect();
    let mut torn = kept[..5].join("\n");
    torn.push('\n');
    torn.push_str(&kept[5][..kept[5].len() / 2]);
    std::fs::write(resumed.join("runs.jsonl"), torn).unwrap();
    let r = run_sweep(&def, &resumed, (1, 1), &flag()).unwrap();
    assert_eq!((r.ran, r.already_done), (7, 5));
    assert_eq!(read(&resumed.join("summary.csv")), summary);
    // Running again does nothing new.
    let r = run_sweep(&def, &resumed, (1, 1), &flag()).unwrap();
    assert_eq!((r.ran, r.already_done), (0, 12));

    // Two disjoint shards, merged.
    let (a, b) = (root.path().join("shard1"), root.path().join("shard2"));
    let ra = run_sweep(&def, &a, (1, 2), &flag()).unwrap();
    let rb = run_sweep(&def, &b, (2, 2), &flag()).unwrap();
    assert_eq!(ra.total + rb.total, 12);
    let merged = root.path().join("merged");
    let (n, files) = merge(&[a, b], &merged, false, None).unwrap();
    assert_eq!(n, 12);
    assert_eq!(read(&merged.join("summary.csv")), summary);
    assert_eq!(
        read(&merged.join("outcomes.csv")),
        read(&whole.join("outcomes.csv"))
    );
    for f in files {
        assert!(std::fs::metadata(&f).unwrap().len() > 0, "{}", f.display());
    }
}

#[test]
fn a_folder_of_another_sweep_is_refused() {
    let def = small_sweep();
    let dir = tempfile::tempdir().unwrap();
    run_sweep(&def, dir.path(), (1, 2), &flag()).unwrap();
    let other = SweepDef::load(
        None,
        &[
            "sweep.n_sheep=[5]".to_string(),
            "sweep.seeds=[1, 3]".to_string(),
            "run.t_max=4.0".to_string(),
            "name=\"small\"".to_string(),
        ],
    )
    .unwrap();
    let e = run_sweep(&other, dir.path(), (1, 1), &flag()).unwrap_err();
    assert!(e.to_string().contains("different sweep"), "{e}");
}

#[test]
fn a_folder_written_with_other_key_comments_is_still_the_same_sweep() {
    // Another version of the program words the comments of the stored experiment differently
    // (they say what each key means); its folder must stay resumable. A changed value must not.
    let def = small_sweep();
    let dir = tempfile::tempdir().unwrap();
    run_sweep(&def, dir.path(), (1, 2), &flag()).unwrap();
    let path = dir.path().join("sweep.json");
    let mut m: serde_json::Value = serde_json::from_str(&read(&path)).unwrap();
    let reworded: String = m["experiment"]
        .as_str()
        .unwrap()
        .lines()
        .map(|l| match l.find("  #") {
            Some(i) => format!("{}  # worded otherwise", &l[..i]),
            None if l.starts_with('#') => "# a header of another version".to_string(),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    m["experiment"] = reworded.clone().into();
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let r = run_sweep(&def, dir.path(), (1, 1), &flag()).unwrap();
    assert_eq!(r.already_done + r.ran, r.total);
    assert!(r.already_done > 0 && r.ran > 0);

    m["experiment"] = reworded.replace("m_a = 10.0", "m_a = 11.0").into();
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let e = run_sweep(&def, dir.path(), (1, 1), &flag()).unwrap_err();
    assert!(e.to_string().contains("different sweep"), "{e}");
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(p: &Path) -> (u32, u32) {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[1..4], b"PNG");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn figure_fig1_draws_four_panels_and_records_each() {
    let dir = tempfile::tempdir().unwrap();
    common::succeed(
        Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .args(["figure", "fig1", "--set", "run.t_max=3.0", "--out"])
            .arg(dir.path()),
    );
    assert_eq!(png_size(&dir.path().join("fig1.png")), (1120, 1080));
    let svg = read(&dir.path().join("fig1.svg"));
    assert!(
        svg.starts_with("<svg") && svg.contains("polyline"),
        "an SVG with paths"
    );
    for p in ["fig1a", "fig1b", "fig1c", "fig1d"] {
        for ext in ["rrd", "mcap"] {
            let f = dir.path().join(format!("{p}.{ext}"));
            assert!(std::fs::metadata(&f).unwrap().len() > 0, "{}", f.display());
        }
    }
}

#[test]
fn a_sweep_plot_has_the_expected_size_and_bad_sweeps_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let def = small_sweep();
    run_sweep(&def, dir.path(), (1, 1), &flag()).unwrap();
    assert_eq!(png_size(&dir.path().join("small.png")), (900, 600));
    let (w, h) = png_size(&dir.path().join("small-boxes.png"));
    assert!(
        w > 1000 && h >= 110 + 32 * 4 && 3 * h >= w / 2,
        "two panels, a row per group: {w}×{h}"
    );
    for (args, needle) in [
        (vec!["sweep", "--set", "sweep.seeds=[3, 1]"], "sweep.seeds"),
        (
            vec!["sweep", "--set", "sweep.controllers=[\"nope\"]"],
            "not a controller",
        ),
        (vec!["sweep", "--shard", "3/2"], "--shard"),
        (
            vec!["sweep", "experiments/fig1a.toml"],
            "no [sweep] section",
        ),
        (
            vec!["merge", "--out", "x", "/nonexistent"],
            "not a sweep folder",
        ),
        (
            vec!["sweep", "--set", r#"sweep.vary={"model.K2"=[1]}"#],
            "unknown key model.K2",
        ),
        (
            vec!["sweep", "--set", r#"sweep.vary={"controller.c1"=[]}"#],
            "controller.c1 has no values",
        ),
        (
            vec!["sweep", "--set", r#"sweep.vary={"controller.c1"=["x"]}"#],
            r#"controller.c1 = "x""#,
        ),
        (
            vec!["sweep", "--set", r#"sweep.vary={"controller.c1"=2}"#],
            "must be a list",
        ),
        (
            vec!["sweep", "--set", r#"sweep.vary={"scenario.seed"=[1,2]}"#],
            "give the seeds in sweep.seeds",
        ),
        (
            vec![
                "sweep",
                "--set",
                "model.K1=2.0",
                "--set",
                r#"sweep.vary={"model.K1"=[1.5,2]}"#,
            ],
            "model.K1 is also set in [model] (K1 = 2.0)",
        ),
        (
            vec![
                "sweep",
                "experiments/k1-ly-map.toml",
                "--set",
                r#"sweep.vary."model.K1"=[0.5, 2]"#,
            ],
            "model.K1 = 0.5",
        ),
        (vec!["sweep", "--slurm-script", "0"], "--slurm-script 0"),
    ] {
        let nowhere = dir.path().join("nowhere");
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_shepherd"));
        cmd.args(&args).current_dir(env!("CARGO_MANIFEST_DIR"));
        if args[0] == "sweep" {
            cmd.arg("--out").arg(&nowhere);
        }
        let out = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line: {err}");
        assert!(!nowhere.exists(), "{args:?}: nothing written");
    }
}

/// A sweep over two varied keys: one outcome row per cell, named by the keys, the values set
/// in each run, and the same files whole and merged from three shards.
#[test]
fn a_varied_sweep_reports_each_cell_and_merges_like_a_whole_one() {
    let sets: Vec<String> = [
        "sweep.n_sheep=[5]",
        "sweep.controllers=[\"lyapunov\"]",
        "sweep.seeds=[1, 2]",
        "run.t_max=4.0",
        "name=\"vary\"",
        r#"sweep.vary."model.K1"=[2.0, 3]"#,
        r#"sweep.vary."controller.c1"=[1.0, 2.0, 4.0]"#,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    // A varied key must not also be set on the command line…
    let mut sets = sets;
    sets.push("model.K1=1.5".into());
    let e = SweepDef::load(None, &sets).unwrap_err();
    assert!(e.to_string().contains("model.K1 is also set"), "{e}");
    sets.pop();
    // … but varied from the command line it wins over the file's own value (the default
    // campaign sets K1 = 1.5): every cell runs its own K1.
    let def = SweepDef::load(None, &sets).unwrap();
    assert_eq!(def.cell_count(), 6);
    // c1 is the baseline's gain: the lyapunov cells over it repeat the same runs, and the
    // sweep says so; K1 applies to lyapunov.
    assert_eq!(
        def.warnings(),
        [
            "sweep.vary: controller.c1 applies only to the farthest, farthest_assigned, \
             farthest_sectors laws; the lyapunov cells repeat the same runs"
        ]
    );
    let k1: std::collections::BTreeSet<String> = def
        .tasks()
        .iter()
        .map(|t| def.experiment(t).unwrap().model.k1.to_string())
        .collect();
    assert_eq!(k1, ["2", "3"].map(String::from).into());
    // A file that sets a key and varies it is refused, naming both.
    let file = root_file_with_vary();
    let e = SweepDef::load(Some(file.path()), &[]).unwrap_err();
    assert!(
        e.to_string()
            .contains("model.K1 is also set in [model] (K1 = 1.5)"),
        "{e}"
    );
    let preset = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/k1-ly-map.toml");
    let def = SweepDef::load(Some(&preset), &sets[..5]).unwrap();
    assert_eq!(def.cell_count(), 64, "the preset's 8 × 8 map");
    assert!(def.warnings().is_empty(), "{:?}", def.warnings());

    let fig2 = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/fig2.toml");
    let text = read(&fig2).replace("K1 = 1.5\n", "");
    let root = tempfile::tempdir().unwrap();
    let file = root.path().join("vary.toml");
    std::fs::write(&file, text).unwrap();
    let def = SweepDef::load(Some(&file), &sets).unwrap();
    assert_eq!(def.cell_count(), 6);
    let tasks = def.tasks();
    assert_eq!(tasks.len(), 6 * 2);
    // The last key varies fastest; every run has its cell's values.
    for t in &tasks {
        let e = def.experiment(t).unwrap();
        assert_eq!(e.model.k1, [2.0, 3.0][t.cell / 3], "cell {}", t.cell);
    }
    let whole = root.path().join("whole");
    run_sweep(&def, &whole, (1, 1), &flag()).unwrap();
    let outcomes = read(&whole.join("outcomes.csv"));
    let rows: Vec<&str> = outcomes.lines().collect();
    assert!(
        rows[0].starts_with("model.K1,controller.c1,n_sheep,controller,runs,reached,success_rate"),
        "{}",
        rows[0]
    );
    assert_eq!(rows.len(), 1 + 6);
    let firsts: Vec<String> = rows[1..]
        .iter()
        .map(|r| r.split(',').take(2).collect::<Vec<_>>().join(","))
        .collect();
    // Values as written: `3` stays an integer in the table.
    assert_eq!(
        firsts,
        ["2.0,1.0", "2.0,2.0", "2.0,4.0", "3,1.0", "3,2.0", "3,4.0"]
    );
    // K1 moves the shepherd, so the two K1 halves end differently (c1 is the baseline's and
    // does not act on the proposed law: its cells agree).
    let final_median = |r: &str| r.split(',').nth(11).unwrap().to_string();
    assert_ne!(final_median(rows[1]), final_median(rows[4]));
    assert_eq!(final_median(rows[1]), final_median(rows[2]));
    let summary = read(&whole.join("summary.csv"));
    assert!(summary.starts_with("model.K1,controller.c1,n_sheep,controller,t,"));
    for f in [
        "vary-success.png",
        "vary-final.png",
        "vary-boxes.png",
        "vary.rrd",
    ] {
        assert!(whole.join(f).exists(), "{f}");
    }
    let shards: Vec<_> = (1..=3)
        .map(|k| {
            let d = root.path().join(format!("shard{k}"));
            run_sweep(&def, &d, (k, 3), &flag()).unwrap();
            d
        })
        .collect();
    let merged = root.path().join("merged");
    merge(&shards, &merged, false, None).unwrap();
    for f in [
        "outcomes.csv",
        "summary.csv",
        "vary.rrd",
        "vary-success.png",
    ] {
        assert_eq!(
            std::fs::read(merged.join(f)).unwrap(),
            std::fs::read(whole.join(f)).unwrap(),
            "{f}"
        );
    }
}

/// `--record-failures 1`: the first unsuccessful run of each group is recorded, and the
/// command in outcomes.csv reproduces it exactly; a merge with the flag writes the same table.
#[test]
fn recorded_failures_come_with_a_command_that_reproduces_them() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = |out: &str, extra: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .args([
                "sweep",
                "--set",
                "sweep.n_sheep=[5]",
                "--set",
                "sweep.seeds=[1, 3]",
                "--set",
                "run.t_max=3.0",
                "--record-failures",
                "1",
                "-q",
                "--out",
                out,
            ])
            .args(extra)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    sweep("s", &[]);
    let s = dir.path().join("s");
    let outcomes = read(&s.join("outcomes.csv"));
    assert!(outcomes.lines().next().unwrap().ends_with(",reproduce"));
    let commands: Vec<String> = outcomes
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().trim_matches('"').to_string())
        .collect();
    assert_eq!(commands.len(), 2, "one group per controller");
    let runs = read(&s.join("runs.jsonl"));
    for cmd in &commands {
        // In 3 s nothing reaches: each group records its first seed.
        assert!(
            cmd.starts_with("shepherd run failures/") && cmd.ends_with("-s1.toml"),
            "{cmd}"
        );
        let toml = cmd.trim_start_matches("shepherd run ");
        let stem = toml
            .trim_start_matches("failures/")
            .trim_end_matches(".toml");
        for ext in ["rrd", "mcap"] {
            let f = s.join(format!("failures/{stem}.{ext}"));
            assert!(std::fs::metadata(&f).unwrap().len() > 0, "{}", f.display());
        }
        let o = Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .args(["run", toml, "--json", "--no-csv", "--no-rrd", "--no-mcap"])
            .current_dir(&s)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let record: serde_json::Value = runs
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .find(|r| r["summary"]["name"] == v["name"])
            .expect("the recorded run is in runs.jsonl");
        for key in ["t_end", "x_T_norm_final", "V_final", "steps_accepted"] {
            assert_eq!(v[key], record["summary"][key], "{key} of {stem}");
        }
    }
    // Merged with the same flag: the same table (the recordings are made again in the merge).
    sweep("a", &["--shard", "1/2"]);
    sweep("b", &["--shard", "2/2"]);
    let o = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args(["merge", "a", "b", "--out", "m", "--record-failures", "1"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(read(&dir.path().join("m/outcomes.csv")), outcomes);
}

#[test]
fn the_claims_report_gives_every_claim_a_verdict_from_its_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args([
            "claims",
            "--seeds",
            "2",
            "--sizes",
            "5",
            "--theorem-sizes",
            "5",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = read(&dir.path().join("claims.md"));
    for id in ["theorem1", "theorem2", "fig2"] {
        let section = md
            .split("\n## ")
            .find(|s| s.starts_with(id))
            .unwrap_or_else(|| panic!("{id} missing:\n{md}"));
        let verdict_line = section.lines().next().unwrap();
        assert!(
            ["**holds**", "**holds with caveats**", "**does not hold**"]
                .iter()
                .any(|v| verdict_line.contains(v)),
            "{verdict_line}"
        );
        assert!(
            section.contains("*Ran.*") && section.contains("\n- "),
            "{section}"
        );
    }
    // The Theorem 1 numbers count the runs that were made: 2 seeds × 1 size.
    assert!(md.contains("2 runs (N ∈ [5]"), "{md}");
}

#[test]
fn an_adaptive_sweep_stops_each_cell_on_its_own_records_and_is_a_prefix_of_the_fixed_one() {
    let sets = |adaptive: bool| -> Vec<String> {
        let mut s: Vec<String> = [
            "sweep.n_sheep=[4, 6]",
            "sweep.seeds=[1, 40]",
            "run.t_max=30.0",
            "name=\"adaptive\"",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        if adaptive {
            s.push("sweep.adaptive={half_width=0.3, batch=5}".into());
        }
        s
    };
    let def = SweepDef::load(None, &sets(true)).unwrap();
    let root = tempfile::tempdir().unwrap();
    let whole = root.path().join("whole");
    let r = run_sweep(&def, &whole, (1, 1), &flag()).unwrap();
    assert!(!r.interrupted && r.ran == r.total && r.total < 2 * 2 * 40);
    let status: serde_json::Value =
        serde_json::from_str(&read(&whole.join("status.json"))).unwrap();
    assert_eq!(status["complete"], true, "{status}");
    let outcomes = read(&whole.join("outcomes.csv"));
    let mut rows = csv_rows(&outcomes);
    assert_eq!(rows.len(), 4);
    for row in &mut rows {
        let (runs, reached): (u64, u64) = (
            row["runs"].parse().unwrap(),
            row["reached"].parse().unwrap(),
        );
        // Looks are at multiples of the batch; the laws of a size ran the same seeds.
        assert_eq!(runs % 5, 0, "{row:?}");
        let (lo, hi) = shepherd::stats::sequential::interval(reached, runs, 0.95);
        assert_eq!(row["success_lo"].parse::<f64>().unwrap(), lo);
        assert_eq!(row["success_hi"].parse::<f64>().unwrap(), hi);
        assert_eq!(row["interval"], "confidence sequence 95 %");
        let p = reached as f64 / runs as f64;
        match row["stopped"].as_str() {
            "half_width" => assert!(p - lo <= 0.3 && hi - p <= 0.3, "{row:?}"),
            "paired" => assert!(row["e_value"].parse::<f64>().unwrap() >= 20.0, "{row:?}"),
            "max_seeds" => assert_eq!(runs, 40),
            other => panic!("stopped {other}"),
        }
    }
    assert_eq!(rows[0]["runs"], rows[1]["runs"], "the two laws of N = 4");
    assert_eq!(rows[0]["won"], rows[1]["lost"]);

    // Each record is the fixed sweep's record of the same task.
    let fixed_def = SweepDef::load(None, &sets(false)).unwrap();
    let fixed = root.path().join("fixed");
    run_sweep(&fixed_def, &fixed, (1, 1), &flag()).unwrap();
    let (fixed_runs, _) = shepherd::study::sweep::read_runs(&fixed.join("runs.jsonl")).unwrap();
    for rec in &r.runs {
        let same = fixed_runs.iter().find(|f| f.task == rec.task).unwrap();
        assert_eq!(same.x_T, rec.x_T);
        assert_eq!(same.summary.t_end.to_bits(), rec.summary.t_end.to_bits());
    }

    // Killed in mid-round: the folder with its first records only, the last one torn. Run
    // again, the same cells stop at the same looks.
    let resumed = root.path().join("resumed");
    std::fs::create_dir_all(&resumed).unwrap();
    std::fs::copy(whole.join("sweep.json"), resumed.join("sweep.json")).unwrap();
    let log = read(&whole.join("runs.jsonl"));
    let lines: Vec<&str> = log.lines().collect();
    let keep = lines.len() / 3;
    let mut torn = lines[..keep].join("\n");
    torn.push('\n');
    torn.push_str(&lines[keep][..lines[keep].len() / 2]);
    std::fs::write(resumed.join("runs.jsonl"), torn).unwrap();
    let again = run_sweep(&def, &resumed, (1, 1), &flag()).unwrap();
    assert_eq!((again.already_done, again.ran), (keep, r.total - keep));
    assert_eq!(read(&resumed.join("outcomes.csv")), outcomes);
    assert_eq!(
        read(&resumed.join("runs.jsonl")),
        read(&whole.join("runs.jsonl"))
    );
}

#[test]
fn an_adaptive_sweeps_stopped_column_names_the_rule_that_stopped_each_cell() {
    // Runs too short to reach: every rate is 0, known after the first batch of 10 to lie
    // below one half (decide) and, with a wide enough half_width, within it.
    let stopped = |adaptive: &str| -> Vec<String> {
        let sets: Vec<String> = [
            "sweep.n_sheep=[4]",
            "sweep.seeds=[1, 40]",
            "run.t_max=1.0",
            "sweep.controllers=[\"lyapunov\"]",
            "name=\"rule\"",
            &format!("sweep.adaptive={adaptive}"),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let def = SweepDef::load(None, &sets).unwrap();
        let root = tempfile::tempdir().unwrap();
        run_sweep(&def, root.path(), (1, 1), &flag()).unwrap();
        csv_rows(&read(&root.path().join("outcomes.csv")))
            .into_iter()
            .map(|r| {
                assert_eq!(r["runs"], "10", "{r:?}");
                r["stopped"].clone()
            })
            .collect()
    };
    assert_eq!(stopped("{decide=0.5, batch=10}"), ["decide"]);
    assert_eq!(stopped("{half_width=0.45, batch=10}"), ["half_width"]);
    // Both rules hold: half_width is asked first.
    assert_eq!(
        stopped("{half_width=0.45, decide=0.5, batch=10}"),
        ["half_width"]
    );
    assert_eq!(
        stopped("{half_width=0.01, decide=0.5, batch=10}"),
        ["decide"]
    );
}

/// A CSV without quoted fields as rows of column → value.
fn csv_rows(text: &str) -> Vec<std::collections::BTreeMap<String, String>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            header
                .iter()
                .zip(l.split(','))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}
