//! Solver statistics of a few swarm runs, pinned: accepted and rejected steps, RHS calls,
//! samples, the stop and its time, for every method. A change in any of them shows as a diff
//! against `tests/snapshots/solver-stats.txt`; when the change is intended, regenerate it with
//! `SHEPHERD_BLESS=1 cargo test --release --test snapshots` and commit the new file.
//!
//! The runs use the portable pair kernel (`SHEPHERD_KERNEL=portable`), whose fixed summation
//! order gives the same bits on every x86-64 CPU; the AVX-512 kernel agrees to a few ulps,
//! which can move a step count by one.

use std::path::Path;
use std::process::Command;

/// (label, arguments to `shepherd run`).
const CASES: &[(&str, &[&str])] = &[
    ("fig1a dopri5", &["--t-max", "20", "--integrator", "dopri5"]),
    // The embedded default runs auto: rkc at N = 10.
    ("fig1a auto", &["--t-max", "20"]),
    ("fig1a dop853", &["--t-max", "20", "--integrator", "dop853"]),
    ("fig1a bdf", &["--t-max", "20", "--integrator", "bdf"]),
    ("fig1a rkc", &["--t-max", "20", "--integrator", "rkc"]),
    (
        "fig1a rk4",
        &["--t-max", "5", "--integrator", "rk4", "--dt", "1e-3"],
    ),
    (
        "fig1a euler",
        &["--t-max", "2", "--integrator", "euler", "--dt", "1e-4"],
    ),
    (
        "fig1a raw dopri5",
        &[
            "--t-max",
            "0.2",
            "--integrator",
            "dopri5",
            "--set",
            "shepherd.dynamics=\"raw\"",
        ],
    ),
    (
        "fig1b dopri5",
        &[
            "--t-max",
            "10",
            "--controller",
            "farthest",
            "--integrator",
            "dopri5",
        ],
    ),
    (
        "fig1b bdf",
        &[
            "--t-max",
            "10",
            "--controller",
            "farthest",
            "--integrator",
            "bdf",
        ],
    ),
    (
        "fig1b rkc",
        &[
            "--t-max",
            "10",
            "--controller",
            "farthest",
            "--integrator",
            "rkc",
        ],
    ),
    (
        "N=50 rkc",
        &["--t-max", "10", "--sheep", "50", "--integrator", "rkc"],
    ),
    ("fig1a to the goal rkc", &["--integrator", "rkc"]),
];

fn line(label: &str, args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args(["run", "--json", "--no-csv", "--no-rrd", "--no-mcap", "-q"])
        .args(args)
        .env("SHEPHERD_KERNEL", "portable")
        .output()
        .expect("binary runs");
    assert!(
        out.status.success(),
        "{label}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON summary");
    format!(
        "{label:<22} {:<28} {} at t = {}; {} accepted, {} rejected steps; {} RHS calls; {} samples; sliding from {}",
        v["integrator_settings"].as_str().unwrap(),
        v["stop_reason"].as_str().unwrap(),
        v["t_end"],
        v["steps_accepted"],
        v["steps_rejected"],
        v["rhs_evals"],
        v["samples"],
        v["sliding_entry_time"],
    )
}

#[test]
fn solver_statistics_match_the_snapshot() {
    let now: Vec<String> = CASES.iter().map(|(l, a)| line(l, a)).collect();
    let text = now.join("\n") + "\n";
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/solver-stats.txt");
    if std::env::var("SHEPHERD_BLESS").is_ok_and(|v| v == "1") {
        std::fs::write(&path, &text).unwrap();
        return;
    }
    let pinned = std::fs::read_to_string(&path).unwrap_or_default();
    let changed: Vec<String> = pinned
        .lines()
        .zip(now.iter())
        .filter(|(a, b)| a != b)
        .map(|(a, b)| format!("- {a}\n+ {b}"))
        .collect();
    assert!(
        changed.is_empty() && pinned.lines().count() == now.len(),
        "solver statistics changed (SHEPHERD_BLESS=1 regenerates {}):\n{}",
        path.display(),
        if changed.is_empty() {
            format!("{} pinned lines, {} now", pinned.lines().count(), now.len())
        } else {
            changed.join("\n")
        }
    );
}
