//! Nothing lost, nothing silently wrong: concurrent writers, a full disk, the exit-code
//! contract, and the validation that refuses what would run wrong.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn shepherd(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shepherd"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {}", stderr(o)))
}

const SECTION5: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/section5.toml");

#[test]
fn two_runs_into_one_folder_write_two_complete_files() {
    let dir = tempfile::tempdir().unwrap();
    let spawn = |seed: &str| {
        Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .args([
                "run",
                SECTION5,
                "--json",
                "--no-rrd",
                "--no-mcap",
                "-q",
                "--t-max",
                "1",
                "--seed",
                seed,
                "--out",
                "o",
            ])
            .current_dir(dir.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn("1"), spawn("2"));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success(), "{}", stderr(&a));
    assert!(b.status.success(), "{}", stderr(&b));
    let files = common::listing(&dir.path().join("o"));
    assert_eq!(
        files,
        ["section5-2.csv", "section5.csv"],
        "no partial files left"
    );
    // Each file holds one run's rows, all of them, none of the other's.
    let mut samples: Vec<u64> = [a, b]
        .iter()
        .map(|o| json(o)["samples"].as_u64().unwrap())
        .collect();
    samples.sort();
    let mut rows: Vec<u64> = files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(dir.path().join("o").join(f)).unwrap();
            assert!(text.starts_with("t,kind,mode,"));
            assert!(
                text.lines().all(|l| l.split(',').count() == 16),
                "{f}: malformed rows"
            );
            text.lines().count() as u64 - 1
        })
        .collect();
    rows.sort();
    assert_eq!(rows, samples);
}

/// A sweep long enough to be running when a second one starts.
const SLOW_SWEEP: &[&str] = &[
    "sweep",
    "--set",
    "sweep.n_sheep=[50]",
    "--set",
    "sweep.seeds=[1,4]",
    "--set",
    "run.t_max=30.0",
    "-j",
    "1",
    "-q",
    "--out",
    "o",
];

#[test]
fn a_sweep_folder_in_use_is_refused_and_a_stale_lock_taken_over() {
    let dir = tempfile::tempdir().unwrap();
    let first = common::Reaped::spawn(
        Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .args(SLOW_SWEEP)
            .current_dir(dir.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    )
    .unwrap();
    let lock = dir.path().join("o/.shepherd.lock");
    let start = Instant::now();
    while !lock.exists() {
        assert!(start.elapsed() < Duration::from_secs(30), "no lock");
        std::thread::sleep(Duration::from_millis(20));
    }
    let second = shepherd(dir.path(), SLOW_SWEEP);
    assert_eq!(second.status.code(), Some(2), "{}", stderr(&second));
    let msg = stderr(&second);
    assert!(
        msg.contains("in use by another shepherd sweep")
            && msg.contains(&format!("pid {}", first.id())),
        "{msg}"
    );
    assert_eq!(msg.trim().lines().count(), 1);
    let first = first.wait_with_output().unwrap();
    assert!(first.status.success(), "{}", stderr(&first));
    let runs = std::fs::read_to_string(dir.path().join("o/runs.jsonl")).unwrap();
    assert_eq!(runs.lines().count(), 8, "each of the 8 tasks once");
    assert!(!lock.exists(), "the lock is released");

    // A lock left by a dead process of this host is taken over.
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    std::fs::write(&lock, format!("999999999 {} sweep\n", host.trim())).unwrap();
    let again = shepherd(dir.path(), SLOW_SWEEP);
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(String::from_utf8_lossy(&again.stdout).contains("8 of 8 runs done (0 now, 8 before)"));
}

#[test]
fn a_task_recorded_twice_counts_once() {
    let dir = tempfile::tempdir().unwrap();
    let args = [common::TINY_SWEEP, &["-q", "--out", "o"]].concat();
    assert!(shepherd(dir.path(), &args).status.success());
    let runs = dir.path().join("o/runs.jsonl");
    let text = std::fs::read_to_string(&runs).unwrap();
    let outcomes = std::fs::read_to_string(dir.path().join("o/outcomes.csv")).unwrap();
    // Every record appended once more, as two writers of an older version did.
    std::fs::write(&runs, format!("{text}{text}")).unwrap();
    let again = shepherd(dir.path(), &args);
    assert!(again.status.success(), "{}", stderr(&again));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("o/outcomes.csv")).unwrap(),
        outcomes
    );
}

/// A folder on a tmpfs of `kib` KiB, unmounted on drop. `None` where mounting is not allowed
/// (not root); CI runs as root.
struct TinyDisk(std::path::PathBuf);

impl TinyDisk {
    fn new(at: &Path, kib: u32) -> Option<TinyDisk> {
        std::fs::create_dir_all(at).unwrap();
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs"])
            .arg(at)
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| TinyDisk(at.to_path_buf()))
    }
}

impl Drop for TinyDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_is_named_with_its_own_exit_code_and_leaves_no_final_file() {
    let dir = tempfile::tempdir().unwrap();
    let Some(disk) = TinyDisk::new(&dir.path().join("disk"), 160) else {
        eprintln!("skipped: mounting a tmpfs needs root");
        assert!(!common::on_ci(), "CI must be able to mount");
        return;
    };
    for only in ["--no-rrd", "--no-csv"] {
        let out = shepherd(
            dir.path(),
            &["run", "-q", only, "--out", disk.0.to_str().unwrap()],
        );
        assert_eq!(out.status.code(), Some(4), "{only}: {}", stderr(&out));
        let msg = stderr(&out);
        assert!(msg.contains("disk full") && msg.contains("fig1a."), "{msg}");
        assert_eq!(msg.trim().lines().count(), 1, "{msg}");
        let left = common::listing(&disk.0);
        assert!(left.iter().all(|f| f.ends_with(".partial")), "{left:?}");
        for f in left {
            std::fs::remove_file(disk.0.join(f)).unwrap();
        }
    }
}

#[test]
fn a_wall_budget_ends_any_run_and_the_summary_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = shepherd(
        dir.path(),
        &[
            "run",
            SECTION5,
            "--json",
            "--no-csv",
            "--no-rrd",
            "--no-mcap",
            "--set",
            "run.max_wall=0.3",
        ],
    );
    assert!(out.status.success(), "{}", stderr(&out));
    let v = json(&out);
    assert_eq!(v["stop_reason"], "wall_limit");
    assert!(v["t_end"].as_f64().unwrap() < 48.0);
    assert!(v["failure"]
        .as_str()
        .unwrap()
        .contains("wall-time limit of 0.3 s"));
}

#[test]
fn merge_refuses_missing_shards_unless_partial_and_claims_then_lack_evidence() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = |k: &str, out: &str| {
        let o = shepherd(
            d,
            &[
                "sweep",
                "--set",
                "sweep.n_sheep=[5]",
                "--set",
                "sweep.seeds=[1,4]",
                "--set",
                "run.t_max=2.0",
                "-q",
                "--shard",
                k,
                "--out",
                out,
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    };
    sweep("1/3", "s1");
    sweep("3/3", "s3");
    let refused = shepherd(d, &["merge", "s1", "s3", "--out", "m"]);
    assert_eq!(refused.status.code(), Some(2), "{}", stderr(&refused));
    let msg = stderr(&refused);
    assert!(
        msg.contains("shards 2/3 missing") && msg.contains("--partial"),
        "{msg}"
    );
    assert!(!d.join("m").exists(), "nothing written");
    let partial = shepherd(d, &["merge", "s1", "s3", "--out", "m", "--partial"]);
    assert!(partial.status.success(), "{}", stderr(&partial));
    let status: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("m/status.json")).unwrap()).unwrap();
    assert_eq!(status["complete"], false);
    assert_eq!(status["tasks"], 8);
    let claims = shepherd(
        d,
        &[
            "claims",
            "--seeds",
            "1",
            "--theorem-sizes",
            "3",
            "--from-sweep",
            "m",
            "--out",
            "c",
        ],
    );
    assert!(claims.status.success(), "{}", stderr(&claims));
    let md = std::fs::read_to_string(d.join("c/claims.md")).unwrap();
    assert!(md.contains("## fig2 — **not enough evidence**"), "{md}");
    // The missing shard completes it.
    sweep("2/3", "s2");
    let whole = shepherd(d, &["merge", "s1", "s2", "s3", "--out", "m2"]);
    assert!(whole.status.success(), "{}", stderr(&whole));
}

#[test]
fn a_one_sheep_sweep_runs_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "sweep",
        "--set",
        "sweep.n_sheep=[1]",
        "--set",
        "sweep.seeds=[1,2]",
        "--set",
        "run.t_max=5.0",
        "-q",
        "--out",
        "o",
    ];
    let first = shepherd(dir.path(), &args);
    assert!(first.status.success(), "{}", stderr(&first));
    let again = shepherd(dir.path(), &args);
    assert!(again.status.success(), "{}", stderr(&again));
    assert!(String::from_utf8_lossy(&again.stdout).contains("(0 now, 4 before)"));
    // The banner counts the threads that work: no more than runs to do (at least one).
    let many = shepherd(dir.path(), &[&args[..], &["-j", "64"]].concat());
    assert!(
        stderr(&many).contains("0 to do, 1 thread,"),
        "{}",
        stderr(&many)
    );
}

#[test]
fn plausible_commands_on_presets_run() {
    let dir = tempfile::tempdir().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    // The preset names a method for the baseline; narrowing to the proposed law keeps it.
    let narrowed = shepherd(
        dir.path(),
        &[
            "sweep",
            "--set",
            r#"sweep.controllers=["lyapunov"]"#,
            "--set",
            "sweep.n_sheep=[5]",
            "--set",
            "sweep.seeds=[1,1]",
            "--set",
            "run.t_max=1.0",
            "-q",
            "--out",
            "o",
        ],
    );
    assert!(narrowed.status.success(), "{}", stderr(&narrowed));
    let config = shepherd(
        dir.path(),
        &["config", &format!("{root}/experiments/fig2.toml")],
    );
    assert!(config.status.success(), "{}", stderr(&config));
    let text = String::from_utf8_lossy(&config.stdout);
    assert!(
        text.contains("[sweep]") && text.contains("methods = { farthest = \"rkc\""),
        "{text}"
    );
    // What config prints loads back as the same sweep.
    std::fs::write(dir.path().join("mine.toml"), text.as_bytes()).unwrap();
    let back = shepherd(dir.path(), &["config", "mine.toml"]);
    assert_eq!(String::from_utf8_lossy(&back.stdout), text);
    let methods = shepherd(
        dir.path(),
        &[
            "sweep",
            "--set",
            "sweep.methods.farthest=rk4",
            "--set",
            "sweep.n_sheep=[5]",
            "--set",
            "sweep.seeds=[1,1]",
            "--set",
            "run.t_max=1.0",
            "-q",
            "--out",
            "p",
        ],
    );
    assert!(methods.status.success(), "{}", stderr(&methods));
    let runs = std::fs::read_to_string(dir.path().join("p/runs.jsonl")).unwrap();
    assert!(
        runs.contains("\"integrator\":\"rk4\""),
        "sweep.methods.farthest took effect"
    );
}
