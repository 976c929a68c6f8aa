//! Sweeps (whole, resumed, sharded and merged), the Fig. 1 command and the claims report.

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
    let kept: Vec<&str> = runs.lines().take(6).collect();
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
    let (n, files) = merge(&[a, b], &merged, false).unwrap();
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
    let out = Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args(["figure", "fig1", "--set", "run.t_max=3.0", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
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
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .args(&args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line: {err}");
    }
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
