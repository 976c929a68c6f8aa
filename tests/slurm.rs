//! A sweep as a real Slurm job array (`.ci/slurm` starts a one-node cluster on this host): the
//! script from `sweep --slurm-script` runs three shards and a merge that waits for them, and
//! the merged folder holds the same bytes as a serial run of the same sweep.

mod common;

use std::path::Path;
use std::process::Command;

fn have_slurm() -> bool {
    Command::new("sinfo")
        .arg("-h")
        .output()
        .is_ok_and(|o| o.status.success() && !o.stdout.is_empty())
}

/// The files under `dir`, relative, sorted (shard folders and Slurm's logs left out).
fn files(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            if rel.starts_with("shard-") || rel.starts_with("slurm-") {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(rel);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_job_array_and_its_merge_give_the_files_of_a_serial_run() {
    if !have_slurm() {
        // CI starts a cluster (.ci/slurm) and must not skip this.
        assert!(
            !common::on_ci(),
            "no Slurm cluster answers sinfo; CI runs .ci/slurm first"
        );
        eprintln!("skipped: no Slurm cluster (start one with .ci/slurm)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sweep = [
        "sweep",
        "--set",
        "sweep.n_sheep=[5, 8]",
        "--set",
        "sweep.seeds=[1, 2]",
        "--set",
        "run.t_max=3.0",
        "--set",
        "name=\"slurm\"",
        "--set",
        r#"sweep.vary={"controller.c1"=[1.0, 4.0]}"#,
        "--record-failures",
        "1",
    ];
    let script = common::succeed(
        Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .args(sweep)
            .args(["--slurm-script", "3", "-j", "1", "--out"])
            .arg(d.join("array"))
            .current_dir(d),
    );
    assert!(
        !d.join("array").exists(),
        "printing the script runs nothing"
    );
    std::fs::write(d.join("job.sh"), &script.stdout).unwrap();
    let submit = Command::new("timeout")
        .args(["600", "bash", "job.sh", "--wait"])
        .current_dir(d)
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&submit.stdout);
    assert!(
        submit.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&submit.stderr)
    );
    assert!(said.contains("submitted array job") && said.contains("submitted merge job"));
    for k in 1..=3 {
        let status = std::fs::read_to_string(d.join(format!("array/shard-{k}/status.json")))
            .unwrap_or_else(|e| panic!("shard {k}: {e}"));
        assert!(
            status.contains(&format!("{k},\n    3")),
            "shard {k} of 3: {status}"
        );
    }
    common::succeed(
        Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .args(sweep)
            .args(["-q", "--out"])
            .arg(d.join("serial"))
            .current_dir(d),
    );
    let (a, s) = (d.join("array"), d.join("serial"));
    let names = files(&s);
    assert_eq!(files(&a), names);
    assert!(
        names.iter().any(|n| n.starts_with("failures/")),
        "{names:?}"
    );
    for n in &names {
        if n == "provenance.json" {
            // Which command made the folder (a merge, a sweep): the same build, by design
            // different commands.
            let build = |d: &Path| {
                let p: shepherd::provenance::Provenance =
                    serde_json::from_slice(&std::fs::read(d.join(n)).unwrap()).unwrap();
                p.build()
            };
            assert_eq!(build(&a), build(&s));
            continue;
        }
        assert!(
            std::fs::read(a.join(n)).unwrap() == std::fs::read(s.join(n)).unwrap(),
            "{n} differs between the job array and the serial run"
        );
    }
}
