//! Provenance: the record in a run's summary and recordings (the same in each), the
//! experiment's hash (its values, not its comments), `--version`, and a sweep folder that two
//! builds wrote, reported as such.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn shepherd(dir: &Path, args: &[&str]) -> Output {
    common::succeed(
        Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .args(args)
            .current_dir(dir),
    )
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn a_runs_summary_and_its_mcap_carry_the_same_provenance() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = shepherd(d, &["run", "--t-max", "1", "--json", "--out", "."]);
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let p = &summary["provenance"];
    // The build named here is the one this test was built with.
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["git_revision"], env!("SHEPHERD_GIT_REVISION"));
    assert_eq!(p["kernel"], shepherd::model::kernel_name());
    assert_eq!(p["seed"], summary["seed"]);
    assert_eq!(p["command"][1], "run");
    assert_eq!(p["experiment_sha256"].as_str().unwrap().len(), 64);
    let mcap = shepherd::record::read_mcap(&d.join("fig1a.mcap")).unwrap();
    for key in [
        "git_revision",
        "git_dirty",
        "rustc",
        "target",
        "kernel",
        "os",
        "experiment_sha256",
    ] {
        assert_eq!(
            mcap.meta.get(key).map(String::as_str),
            p[key].as_str(),
            "{key}"
        );
    }
    // `shepherd provenance` reads either back as the same record.
    std::fs::write(d.join("run.json"), &out.stdout).unwrap();
    let from_json = stdout(&shepherd(d, &["provenance", "run.json"]));
    let from_mcap = stdout(&shepherd(d, &["provenance", "fig1a.mcap"]));
    let without_command: Vec<&str> = from_json
        .lines()
        .filter(|l| !l.starts_with("command:"))
        .collect();
    assert_eq!(from_mcap.lines().collect::<Vec<_>>(), without_command);
    // --version names the same revision.
    let v = stdout(&shepherd(d, &["--version"]));
    assert!(v.contains(p["git_revision"].as_str().unwrap()), "{v}");
}

#[test]
fn the_experiment_hash_follows_its_values_not_its_comments_or_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let hash = |toml: &str| {
        std::fs::write(d.join("e.toml"), toml).unwrap();
        let out = shepherd(
            d,
            &[&["run", "e.toml", "--t-max", "0.1"], &common::JSON_ONLY[..]].concat(),
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["provenance"]["experiment_sha256"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let base = hash("[model]\nK1 = 1.5\n");
    assert_eq!(base, hash("# my study\n[model]\nK1 = 1.5 # the gain\n"));
    assert_eq!(
        base,
        hash("[model]\nK1 = 1.5\n[output]\ndir = \"elsewhere\"\n")
    );
    assert_ne!(base, hash("[model]\nK1 = 1.6\n"));
}

#[test]
fn a_sweep_folder_resumed_by_another_build_is_warned_of_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = [
        "sweep",
        "--set",
        "sweep.n_sheep=[4]",
        "--set",
        "sweep.seeds=[1, 2]",
        "--set",
        "run.t_max=2.0",
        "--out",
        "sw",
        "-q",
    ];
    shepherd(d, &args);
    let one = stdout(&shepherd(d, &["provenance", "sw"]));
    assert!(one.contains("records: all 4 from build"), "{one}");
    // As if another build had begun the folder and run one of its records.
    let file = d.join("sw/provenance.json");
    let mut p: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let ours = p["git_revision"].as_str().unwrap().to_string();
    p["git_revision"] = "0123456789abcdef".into();
    std::fs::write(&file, serde_json::to_string(&p).unwrap()).unwrap();
    let runs = d.join("sw/runs.jsonl");
    let text = std::fs::read_to_string(&runs).unwrap();
    let (first, rest) = text.split_once('\n').unwrap();
    let mut r: serde_json::Value = serde_json::from_str(first).unwrap();
    r["build"] = "0.0.9 0123456789ab".into();
    std::fs::write(
        &runs,
        format!("{}\n{rest}", serde_json::to_string(&r).unwrap()),
    )
    .unwrap();
    let again = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args(args)
        .current_dir(d)
        .output()
        .unwrap();
    assert!(again.status.success());
    let err = String::from_utf8_lossy(&again.stderr);
    let warning = err
        .lines()
        .find(|l| l.starts_with("warning:") && l.contains("was begun by build"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        warning.contains("0123456789ab") && warning.contains(&ours[..12]),
        "{warning}"
    );
    let two = stdout(&shepherd(d, &["provenance", "sw"]));
    assert!(
        two.contains("records: from 2 builds: 1 by 0.0.9 0123456789ab, 3 by"),
        "{two}"
    );
}
