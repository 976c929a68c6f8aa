//! Recordings read back with the formats' own readers: the rerun crate's decoder and the mcap
//! crate's reader, and (in `external_readers_accept_the_files`) the independent Python
//! readers and the `rerun` CLI.

mod common;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use rerun::{ComponentIdentifier, TimelineName};
use shepherd::observe::{Observer, Trace};
use shepherd::record::{open_stream, McapRecorder, Partial, RrdRecorder, RrdSink};
use shepherd::simulate;

/// Every chunk of an .rrd; stops at the first undecodable message (a file cut by a kill).
fn rrd_chunks(path: &Path) -> (Vec<Chunk>, bool) {
    let reader = BufReader::new(File::open(path).expect("rrd exists"));
    let mut chunks = Vec::new();
    let mut clean = true;
    for msg in DecoderApp::decode_lazy(reader) {
        match msg {
            Ok(LogMsg::ArrowMsg(_, m)) => chunks.push(Chunk::from_arrow_msg(&m).expect("chunk")),
            Ok(_) => {}
            Err(_) => {
                clean = false;
                break;
            }
        }
    }
    (chunks, clean)
}

/// (sim_time ns, value) of a scalar entity, in time order.
fn rrd_scalars(chunks: &[Chunk], entity: &str) -> Vec<(i64, f64)> {
    let component: ComponentIdentifier = rerun::Scalars::descriptor_scalars().component;
    let timeline = TimelineName::from("sim_time");
    let mut out = Vec::new();
    for c in chunks
        .iter()
        .filter(|c| c.entity_path().to_string() == entity && !c.is_static())
    {
        let times = c.iter_component_indices(timeline, component);
        let values = c.iter_slices::<f64>(component);
        for ((t, _), v) in times.zip(values) {
            out.push((t.as_i64(), v[0]));
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    out
}

fn rrd_rows(chunks: &[Chunk], entity: &str) -> usize {
    chunks
        .iter()
        .filter(|c| c.entity_path().to_string() == entity && !c.is_static())
        .map(|c| c.num_rows())
        .sum()
}

fn rrd_texts(chunks: &[Chunk], entity: &str) -> Vec<String> {
    let component = rerun::TextLog::descriptor_text().component;
    let mut out = Vec::new();
    for c in chunks
        .iter()
        .filter(|c| c.entity_path().to_string() == entity)
    {
        for texts in c.iter_slices::<String>(component) {
            out.extend(texts.iter().map(|t| t.to_string()));
        }
    }
    out
}

/// Messages per topic of an MCAP file, as JSON; `clean` is false when the file is cut.
fn mcap_messages(path: &Path) -> (BTreeMap<String, Vec<(u64, serde_json::Value)>>, bool) {
    let buf = std::fs::read(path).expect("mcap exists");
    let mut out: BTreeMap<String, Vec<(u64, serde_json::Value)>> = BTreeMap::new();
    let mut clean = true;
    let options = enumset::enum_set!(mcap::read::Options::IgnoreEndMagic);
    let stream = match mcap::MessageStream::new_with_options(&buf, options) {
        Ok(s) => s,
        Err(_) => return (out, false),
    };
    for m in stream {
        match m {
            Ok(m) => out
                .entry(m.channel.topic.clone())
                .or_default()
                .push((m.log_time, serde_json::from_slice(&m.data).expect("JSON"))),
            Err(_) => {
                clean = false;
                break;
            }
        }
    }
    (out, clean)
}

fn record(sets: &[&str], dir: &Path) -> (shepherd::Summary, Trace, PathBuf, PathBuf) {
    let exp = common::experiment(sets);
    let problem = exp.problem().unwrap();
    let rrd = dir.join("run.rrd");
    let mcap = dir.join("run.mcap");
    let toml = exp.to_commented_toml();
    let sink = RrdSink {
        file: Some(rrd.clone()),
        viewer: None,
    };
    let rec = open_stream(&sink, "run", "run").unwrap();
    let mut trace = Trace::default();
    let summary = {
        let mut observers: Vec<Box<dyn Observer + '_>> = vec![
            Box::new(RrdRecorder::new(rec, toml.clone()).with_run_layout("run")),
            Box::new(McapRecorder::new(&mcap, toml)),
            Box::new(&mut trace),
        ];
        simulate(
            &problem,
            exp.integrator.build(problem.layout().len()).as_mut(),
            &mut observers,
            &exp.limits(),
        )
        .unwrap()
    };
    (summary, trace, rrd, mcap)
}

#[test]
fn both_recordings_hold_exactly_what_the_run_computed() {
    let dir = tempfile::tempdir().unwrap();
    let (summary, trace, rrd, mcap) = record(&["run.t_max=6.0"], dir.path());
    let n = trace.samples.len();
    assert_eq!(n as u64, summary.samples);

    let (chunks, clean) = rrd_chunks(&rrd);
    assert!(clean, "the .rrd decodes to the end");
    let ns = |t: f64| (t * 1e9).round() as i64;
    let mut expected: Vec<(i64, f64)> = trace.samples.iter().map(|s| (ns(s.t), s.v)).collect();
    expected.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    assert_eq!(rrd_scalars(&chunks, "/metrics/V"), expected);
    let mut dist: Vec<(i64, f64)> = trace
        .samples
        .iter()
        .map(|s| (ns(s.t), s.min_pair_distance))
        .collect();
    dist.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    assert_eq!(rrd_scalars(&chunks, "/metrics/min_pair_distance"), dist);
    assert_eq!(
        rrd_rows(&chunks, "/world/field/sheep"),
        n,
        "one frame per sample"
    );
    assert_eq!(rrd_rows(&chunks, "/world/field/target"), n);
    assert_eq!(rrd_rows(&chunks, "/world/field/shepherd"), n);
    let events = rrd_texts(&chunks, "/events");
    assert_eq!(events.len(), summary.events.len());
    assert!(events.last().unwrap().contains("[t_max]"), "{events:?}");
    assert!(events[0].contains("Theorem 1"), "{events:?}");

    let (topics, clean) = mcap_messages(&mcap);
    assert!(clean);
    let buf = std::fs::read(&mcap).unwrap();
    let s = mcap::Summary::read(&buf).unwrap().expect("summary section");
    assert!(!s.chunk_indexes.is_empty(), "indexed chunks");
    let metrics = &topics["/metrics"];
    assert_eq!(metrics.len(), n);
    for (m, p) in metrics.iter().zip(&trace.samples) {
        assert_eq!(m.1["V"].as_f64().unwrap(), p.v);
        assert_eq!(
            m.1["min_pair_distance"].as_f64().unwrap(),
            p.min_pair_distance
        );
        assert_eq!(m.0, ns(p.t).max(0) as u64);
        let stamp = &m.1["timestamp"];
        assert_eq!(
            stamp["sec"].as_u64().unwrap() * 1_000_000_000 + stamp["nsec"].as_u64().unwrap(),
            m.0
        );
    }
    let scene = &topics["/scene"];
    assert_eq!(scene.len(), n);
    let first = &scene[0].1["entities"];
    let sheep = first
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["id"] == "sheep")
        .unwrap();
    assert_eq!(
        sheep["spheres"].as_array().unwrap().len(),
        summary.n_sheep - 1
    );
    assert_eq!(sheep["frame_id"], "world");
    assert_eq!(topics["/events"].len(), summary.events.len());
    assert_eq!(topics["/config"].len(), 1);
    assert!(topics["/config"][0].1["experiment_toml"]
        .as_str()
        .unwrap()
        .contains("[model]"));
}

#[test]
fn a_numerical_failure_is_the_last_event_of_finished_files() {
    let dir = tempfile::tempdir().unwrap();
    let (summary, _, rrd, mcap) = record(&["integrator.max_steps=40", "run.t_max=5.0"], dir.path());
    assert_eq!(summary.stop_reason.as_str(), "max_steps");
    let (chunks, clean) = rrd_chunks(&rrd);
    assert!(clean);
    let events = rrd_texts(&chunks, "/events");
    assert!(events.last().unwrap().contains("[max_steps]"), "{events:?}");
    let (topics, clean) = mcap_messages(&mcap);
    assert!(clean);
    let last = &topics["/events"].last().unwrap().1;
    assert_eq!(last["name"], "max_steps");
    assert_eq!(last["level"], 4);
}

fn binary() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shepherd"))
}

/// Starts a long Section V run (N = 200) writing into `dir`.
fn long_run(dir: &Path) -> std::process::Child {
    binary()
        .args([
            "run",
            "experiments/section5.toml",
            "--json",
            "--no-csv",
            "--set",
            "run.output_interval=0.01",
            "--out",
        ])
        .arg(dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary starts")
}

/// Waits until both files have data from at least two flushes.
fn wait_for_flushes(dir: &Path) {
    let start = Instant::now();
    let size = |e: &str| {
        std::fs::metadata(dir.join(format!(".section5.{e}.partial")))
            .map(|m| m.len())
            .unwrap_or(0)
    };
    while start.elapsed() < Duration::from_secs(60) {
        if start.elapsed() > Duration::from_millis(3500) && size("rrd") > 0 && size("mcap") > 1000 {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    panic!("no flushed data after 60 s");
}

#[test]
fn sigkill_leaves_partial_files_that_recover_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = long_run(dir.path());
    wait_for_flushes(dir.path());
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let d = dir.path();
    for f in ["section5.rrd", "section5.mcap"] {
        assert!(
            !d.join(f).exists(),
            "{f}: nothing unfinished under a final name"
        );
    }
    let (rrd_partial, mcap_partial) = (
        d.join(".section5.rrd.partial"),
        d.join(".section5.mcap.partial"),
    );
    let (chunks, _) = rrd_chunks(&rrd_partial);
    let v = rrd_scalars(&chunks, "/metrics/V");
    assert!(v.len() > 10, "V samples survive the kill: {}", v.len());
    assert!(v.windows(2).all(|w| w[0].0 <= w[1].0) && v.iter().all(|p| p.1.is_finite()));
    let (topics, _) = mcap_messages(&mcap_partial);
    let m = topics.get("/metrics").map_or(0, Vec::len);
    assert!(m > 10, "metrics survive the kill: {m}");

    // `shepherd recover` finishes both: complete files with everything that was read.
    let out = binary()
        .arg("recover")
        .args([&rrd_partial, &mcap_partial])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!rrd_partial.exists() && !mcap_partial.exists());
    let (chunks, clean) = rrd_chunks(&d.join("section5.rrd"));
    assert!(clean, "the recovered .rrd decodes to its end");
    assert_eq!(rrd_scalars(&chunks, "/metrics/V"), v);
    let verify = Command::new("rerun")
        .args(["rrd", "verify"])
        .arg(d.join("section5.rrd"))
        .output()
        .expect("the rerun CLI (pip install rerun-sdk==0.36.3)");
    assert!(
        verify.status.success(),
        "{}",
        String::from_utf8_lossy(&verify.stderr)
    );
    let buf = std::fs::read(d.join("section5.mcap")).unwrap();
    assert!(mcap::Summary::read(&buf).unwrap().is_some(), "MCAP summary");
    let (recovered, clean) = mcap_messages(&d.join("section5.mcap"));
    assert!(clean);
    assert_eq!(recovered["/metrics"].len(), m);
}

/// `recover` refuses a file that does not start as its format does (a wrong path, another
/// program's file): one line, exit 2, nothing written, the file left as it was. A file cut
/// inside its first bytes is a recording with no messages.
#[test]
fn recover_leaves_a_file_that_is_no_recording_alone() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let junk: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    for (name, what) in [
        (".a.rrd.partial", "not a Rerun recording"),
        (".b.mcap.partial", "not an MCAP recording"),
        (".c.csv.partial", "not a shepherd CSV recording"),
    ] {
        let bytes = if name.ends_with("csv.partial") {
            b"time,value\n1,2\n".to_vec()
        } else {
            junk.clone()
        };
        std::fs::write(d.join(name), &bytes).unwrap();
        let out = binary().arg("recover").arg(d.join(name)).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(what), "{err}");
        assert_eq!(
            std::fs::read(d.join(name)).unwrap(),
            bytes,
            "{name} is left as it was"
        );
    }
    assert_eq!(std::fs::read_dir(d).unwrap().count(), 3, "nothing written");
    std::fs::write(d.join(".e.rrd.partial"), b"RR").unwrap();
    common::succeed(binary().arg("recover").arg(d.join(".e.rrd.partial")));
    assert!(d.join("e.rrd").exists() && !d.join(".e.rrd.partial").exists());
}

#[test]
fn ctrl_c_finishes_both_files_and_the_summary_says_interrupted() {
    let dir = tempfile::tempdir().unwrap();
    let child = long_run(dir.path());
    wait_for_flushes(dir.path());
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["stop_reason"], "interrupted");
    let (chunks, clean) = rrd_chunks(&dir.path().join("section5.rrd"));
    assert!(clean, "the .rrd decodes to its end");
    let v = rrd_scalars(&chunks, "/metrics/V");
    assert_eq!(v.len() as u64, summary["samples"].as_u64().unwrap());
    let events = rrd_texts(&chunks, "/events");
    assert!(events.last().unwrap().contains("[interrupted]"));
    let buf = std::fs::read(dir.path().join("section5.mcap")).unwrap();
    assert!(mcap::Summary::read(&buf).unwrap().is_some(), "MCAP summary");
}

#[test]
fn recordings_are_never_overwritten_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        common::succeed(
            binary()
                .args(["run", "--json", "--t-max", "0.5", "--out"])
                .arg(dir.path())
                .args(extra),
        );
    };
    run(&[]);
    run(&[]);
    for f in ["fig1a.rrd", "fig1a.mcap", "fig1a-2.rrd", "fig1a-2.mcap"] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    let before = std::fs::metadata(dir.path().join("fig1a.rrd"))
        .unwrap()
        .modified()
        .unwrap();
    std::thread::sleep(Duration::from_millis(20));
    run(&["--force"]);
    let after = std::fs::metadata(dir.path().join("fig1a.rrd"))
        .unwrap()
        .modified()
        .unwrap();
    assert!(after > before, "--force rewrites fig1a.rrd");
    assert!(!dir.path().join("fig1a-3.rrd").exists());
}

/// The independent readers: `rerun rrd verify`, `rerun mcap check`, and a Python check that
/// reads /metrics/V from the .rrd (rerun-sdk) and /metrics from the MCAP (mcap) and compares
/// them with the run's JSON summary. `.ci/run` installs them (see the README's test command).
#[test]
fn external_readers_accept_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = binary()
        .args(["run", "--json", "--no-csv", "--t-max", "8", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success());
    let summary = dir.path().join("summary.json");
    std::fs::write(&summary, &out.stdout).unwrap();
    let rrd = dir.path().join("fig1a.rrd");
    let mcap = dir.path().join("fig1a.mcap");
    let tool = |cmd: &mut Command, what: &str| {
        let o = cmd.output().unwrap_or_else(|e| {
            panic!("{what} not found ({e}): pip install rerun-sdk==0.36.3 mcap")
        });
        assert!(
            o.status.success(),
            "{what} failed:\n{}\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    tool(
        Command::new("rerun").args(["rrd", "verify"]).arg(&rrd),
        "rerun rrd verify",
    );
    tool(
        Command::new("rerun").args(["mcap", "check"]).arg(&mcap),
        "rerun mcap check",
    );
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/readers/check_recordings.py");
    let report = tool(
        Command::new("python3")
            .arg(script)
            .arg(&rrd)
            .arg(&mcap)
            .arg(&summary),
        "tests/readers/check_recordings.py",
    );
    assert!(report.contains("ok"), "{report}");
}

/// `--viewer URL` streams the run to a running Rerun gRPC server: here the real `rerun` CLI,
/// which saves what it receives (`rerun --port P --save FILE`).
#[test]
fn viewer_streaming_reaches_a_real_rerun_server() {
    let dir = tempfile::tempdir().unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let saved = dir.path().join("received.rrd");
    let log = std::fs::File::create(dir.path().join("rerun.log")).unwrap();
    // The viewer and its Python wrapper in a group of their own, killed whole at the end,
    // also if an assertion below fails.
    let server = common::Reaped::spawn(
        Command::new("rerun")
            .args(["--port", &port.to_string(), "--save"])
            .arg(&saved)
            .stdout(Stdio::null())
            .stderr(log),
    )
    .expect("the rerun CLI (pip install rerun-sdk==0.36.3)");
    let start = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "rerun did not listen"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let out = binary()
        .args([
            "run",
            "--json",
            "--t-max",
            "3",
            "--no-csv",
            "--no-mcap",
            "--out",
        ])
        .arg(dir.path())
        .args(["--viewer", &format!("rerun+http://127.0.0.1:{port}/proxy")])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let samples = summary["samples"].as_u64().unwrap() as usize;
    // The file copy was written as well.
    let (chunks, _) = rrd_chunks(&dir.path().join("fig1a.rrd"));
    assert_eq!(rrd_scalars(&chunks, "/metrics/V").len(), samples);
    // Everything sent reaches the server: wait for it to be on disk, then stop the server.
    let start = Instant::now();
    loop {
        let got = std::fs::metadata(&saved).is_ok_and(|m| m.len() > 0)
            && rrd_scalars(&rrd_chunks(&saved).0, "/metrics/V").len() == samples;
        if got {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the server did not get the run"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    drop(server);
}

/// Runs Section V briefly through the binary with `dir` as its working folder, recording into
/// `recordings/` there (a relative path, so that two folders record the same experiment text).
fn recorded_run(dir: &Path, t_max: &str) -> (PathBuf, PathBuf) {
    let experiment = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/section5.toml");
    common::succeed(
        binary()
            .arg("run")
            .arg(&experiment)
            .args(["--no-csv", "-q", "--t-max", t_max])
            .current_dir(dir),
    );
    (
        dir.join("recordings/section5.rrd"),
        dir.join("recordings/section5.mcap"),
    )
}

/// How two files differ, or `None` if they are the same bytes: their sizes, the first byte
/// that differs and, for `.rrd` files, the first chunk that differs.
fn difference(x: &Path, y: &Path) -> Option<String> {
    let (bx, by) = (std::fs::read(x).unwrap(), std::fs::read(y).unwrap());
    if bx == by {
        return None;
    }
    let at = bx.iter().zip(&by).position(|(u, v)| u != v);
    let mut why = format!(
        "sizes {} and {}, first byte differing {at:?}",
        bx.len(),
        by.len()
    );
    if x.extension().is_some_and(|e| e == "rrd") {
        let (ca, cb) = (rrd_chunks(x).0, rrd_chunks(y).0);
        why += &format!("; {} and {} chunks", ca.len(), cb.len());
        if let Some((u, v)) = ca.iter().zip(&cb).find(|(u, v)| u != v) {
            why += &format!("; first differing chunk:\n{u}\nagainst\n{v}");
        }
    }
    Some(why)
}

/// Fig. 1a (with its events) recorded as a run records it, through partial files finished at
/// the end, with the recorders sending what they buffered every `flush` of wall time.
fn recorded_flushing_every(dir: &Path, flush: Duration) -> (PathBuf, PathBuf) {
    let exp = common::experiment(&["run.t_max=4.0"]);
    let problem = exp.problem().unwrap();
    let toml = exp.to_commented_toml();
    let (rrd, f) = Partial::create(&dir.join("run.rrd"), false).unwrap();
    drop(f);
    let sink = RrdSink {
        file: Some(rrd.partial().to_path_buf()),
        viewer: None,
    };
    let rec = open_stream(&sink, "run", "run").unwrap();
    let (rrd_path, mcap_path) = (rrd.path().to_path_buf(), dir.join("run.mcap"));
    let (mcap, f) = Partial::create(&mcap_path, false).unwrap();
    let mut observers: Vec<Box<dyn Observer>> = vec![
        Box::new(
            RrdRecorder::new(rec, toml.clone())
                .with_run_layout("run")
                .publishing(rrd)
                .with_flush_interval(flush),
        ),
        Box::new(McapRecorder::claimed(mcap, f, toml).with_flush_interval(flush)),
    ];
    let summary = simulate(
        &problem,
        exp.integrator.build(problem.layout().len()).as_mut(),
        &mut observers,
        &exp.limits(),
    )
    .unwrap();
    assert!(
        !summary.events.is_empty(),
        "the run has events between its samples"
    );
    (rrd_path, mcap_path)
}

#[test]
fn the_final_files_do_not_depend_on_when_the_recorders_flushed() {
    // Flushing after every sample against never before the end: wall time decides when a
    // recorder flushes, so this is what two identical runs on a busy and an idle machine do.
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (rrd_a, mcap_a) = recorded_flushing_every(a.path(), Duration::ZERO);
    let (rrd_b, mcap_b) = recorded_flushing_every(b.path(), Duration::from_secs(3600));
    for (x, y) in [(&rrd_a, &rrd_b), (&mcap_a, &mcap_b)] {
        if let Some(why) = difference(x, y) {
            panic!("{} and {} differ: {why}", x.display(), y.display());
        }
    }
}

#[test]
fn identical_runs_record_byte_identical_files() {
    // Long enough for several flushes of the partial files (a second of wall time apart), so
    // the partial files' chunking differs between the runs; the final files must not.
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (rrd_a, mcap_a) = recorded_run(a.path(), "12");
    let (rrd_b, mcap_b) = recorded_run(b.path(), "12");
    for (x, y) in [(&rrd_a, &rrd_b), (&mcap_a, &mcap_b)] {
        assert!(
            std::fs::metadata(x).unwrap().len() > 100_000,
            "{}",
            x.display()
        );
        if let Some(why) = difference(x, y) {
            // Kept for a look at what differs.
            let keep = Path::new(env!("CARGO_TARGET_TMPDIR")).join("byte-identical");
            std::fs::create_dir_all(&keep).unwrap();
            for (tag, f) in [("a", x), ("b", y)] {
                let name = format!("{tag}-{}", f.file_name().unwrap().to_string_lossy());
                std::fs::copy(f, keep.join(name)).unwrap();
            }
            panic!(
                "{} and {} differ ({why}); kept in {}",
                x.display(),
                y.display(),
                keep.display()
            );
        }
    }
    // No wall time in the recorded summary.
    let (chunks, _) = rrd_chunks(&rrd_a);
    let doc = rerun::TextDocument::descriptor_text().component;
    let summary: Vec<String> = chunks
        .iter()
        .filter(|c| c.entity_path().to_string() == "/summary")
        .flat_map(|c| {
            c.iter_slices::<String>(doc)
                .flatten()
                .map(|t| t.to_string())
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(
        summary.iter().any(|t| t.contains("\"stop_reason\"")),
        "{summary:?}"
    );
    assert!(summary.iter().all(|t| !t.contains("wall_s")));
}

/// What the file opens with: +y up, framed, the time panel on sim_time, a window of the last
/// seconds following the cursor; and the MCAP's messages valid against Foxglove's own schemas.
#[test]
fn the_recordings_open_as_the_paper_draws_and_validate_against_foxglove() {
    let dir = tempfile::tempdir().unwrap();
    let (rrd, mcap) = recorded_run(dir.path(), "3");
    let (chunks, clean) = rrd_chunks(&rrd);
    assert!(clean);
    let has = |entity: &str, component: &str| {
        chunks.iter().any(|c| {
            c.entity_path().to_string().ends_with(entity)
                && c.components()
                    .0
                    .keys()
                    .any(|k| k.to_string().contains(component))
        })
    };
    assert!(
        has("/world/field", "Transform3D:scale"),
        "the field is mirrored to +y up"
    );
    assert!(
        has("/world/field/grid/lines", "LineStrips2D:strips"),
        "a grid"
    );
    assert!(has("/VisualBounds2D", "range"), "the views are framed");
    assert!(
        has("/VisibleTimeRanges", "ranges"),
        "a window follows the cursor"
    );
    assert!(has("/time_panel", "timeline"), "the time panel is set");
    let timeline = chunks
        .iter()
        .filter(|c| c.entity_path().to_string() == "/time_panel")
        .flat_map(|c| {
            let comp = c
                .components()
                .0
                .keys()
                .find(|k| k.to_string().contains("timeline"))
                .copied()
                .unwrap();
            c.iter_slices::<String>(comp)
                .flatten()
                .map(|t| t.to_string())
                .collect::<Vec<_>>()
        })
        .collect::<Vec<_>>();
    assert_eq!(timeline.last().map(String::as_str), Some("sim_time"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let check = Command::new("python3")
        .arg(root.join("tests/readers/check_foxglove.py"))
        .arg(&mcap)
        .arg(root.join("tests/foxglove"))
        .output()
        .expect("python3 with mcap and jsonschema (see the README's test command)");
    assert!(
        check.status.success(),
        "{}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
}

/// The labels a static `Points2D` of `entity` carries.
fn rrd_labels(chunks: &[Chunk], entity: &str) -> Vec<String> {
    let component = rerun::Points2D::descriptor_labels().component;
    let mut out = Vec::new();
    for c in chunks
        .iter()
        .filter(|c| c.entity_path().to_string() == entity && c.is_static())
    {
        for labels in c.iter_slices::<String>(component) {
            out.extend(labels.iter().map(|t| t.to_string()));
        }
    }
    out
}

#[test]
fn a_teams_shepherds_are_labelled_with_the_role_each_plays_in_its_law() {
    // One recording per team, its chunks read back.
    let chunks_of = |sets: &[&str]| {
        let dir = tempfile::tempdir().unwrap();
        let (_, _, rrd, _) = record(sets, dir.path());
        let (chunks, clean) = rrd_chunks(&rrd);
        assert!(clean);
        chunks
    };
    let expect = |chunks: &[Chunk], want: &[(&str, &str)]| {
        for (lead, label) in want {
            let entity = format!("/world/field/labels/{lead}");
            assert_eq!(rrd_labels(chunks, &entity), [*label], "{entity}");
        }
    };
    let team = chunks_of(&[
        "controller.law=\"lyapunov_arc\"",
        "scenario.n_shepherds=3",
        "run.t_max=0.5",
    ]);
    expect(
        &team,
        &[
            ("shepherd_0", "S0 eq. uy"),
            ("shepherd_1", "S1 arc -45°"),
            ("shepherd_2", "S2 arc +45°"),
            ("target_0", "T0"),
        ],
    );
    // Two targets: the arc names each shepherd's target; copies of the baseline have no roles.
    let two = chunks_of(&[
        "controller.law=\"arc\"",
        "scenario.n_shepherds=3",
        "scenario.n_targets=2",
        "scenario.goal_line=2.0",
        "run.t_max=0.5",
    ]);
    expect(
        &two,
        &[
            ("shepherd_1", "S1 arc T1 0°"),
            ("shepherd_2", "S2 arc T0 +45°"),
        ],
    );
    let copies = chunks_of(&[
        "controller.law=\"farthest\"",
        "scenario.n_shepherds=2",
        "run.t_max=0.5",
    ]);
    expect(&copies, &[("shepherd_1", "S1")]);
    // The agents' own entities carry no label (the "last 5 s" view draws every position of
    // its window, each would be labelled), and the labels follow the agents.
    assert!(rrd_labels(&copies, "/world/field/shepherd_1").is_empty());
    let rows = |e: &str| rrd_rows(&copies, e);
    assert!(rows("/world/field/shepherd_1") > 0);
    assert_eq!(
        rows("/world/field/labels/shepherd_1"),
        rows("/world/field/shepherd_1")
    );
    // The paper's one shepherd: no label entities at all.
    let paper = chunks_of(&["run.t_max=0.5"]);
    assert!(paper.iter().all(|c| !c
        .entity_path()
        .to_string()
        .starts_with("/world/field/labels")));
}
