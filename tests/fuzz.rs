//! A property test of the experiment-file parser and validator over mutated presets: whatever
//! the file says, loading it never panics and either gives an experiment or one line naming
//! the problem; the binary then exits 0 or 2 (1 or 3 where the file asks for a run that fails
//! a condition or numerically), and writes nothing when it exits 2.
//!
//! Bounded in time (`SHEPHERD_FUZZ_SECONDS`, default 20 s for the library part), seeded, and
//! the failing input is printed, so a failure reproduces.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use shepherd::config::Experiment;

const PRESETS: &[&str] = &[
    include_str!("../experiments/fig1a.toml"),
    include_str!("../experiments/fig1b.toml"),
    include_str!("../experiments/fig2.toml"),
    include_str!("../experiments/section5.toml"),
];

const VALUES: &[&str] = &[
    "-1",
    "0",
    "1",
    "1e308",
    "-1e308",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "\"x\"",
    "\"\"",
    "[1, 2]",
    "[]",
    "[1.0, nan]",
    "true",
    "{ a = 1 }",
    "99999999999",
    "-99999999999",
    "0.5",
    "2",
    "200",
    "\"rk4\"",
    "\"raw\"",
    "\"csv\"",
    "\"farthest\"",
    "[[1]]",
    "1.5",
    "18446744073709551615",
    "\"../x\"",
    "[0, 0]",
];

const KEYS: &[&str] = &[
    "m_a",
    "m_b",
    "M_b",
    "l_b",
    "gamma1",
    "gamma2",
    "l_y",
    "K1",
    "law",
    "c1",
    "c2",
    "c3",
    "dynamics",
    "sliding_tol",
    "placement",
    "n_sheep",
    "seed",
    "side",
    "min_separation",
    "target",
    "target_start",
    "shepherd_start",
    "csv",
    "method",
    "dt",
    "rtol",
    "atol",
    "h_max",
    "stiffness_check",
    "max_steps",
    "t_max",
    "stop_radius",
    "output_interval",
    "collision_distance",
    "max_wall",
    "dir",
    "controllers",
    "seeds",
    "grid",
    "methods",
    "bogus",
    "name",
];

const SECTIONS: &[&str] = &[
    "[model]",
    "[controller]",
    "[shepherd]",
    "[scenario]",
    "[integrator]",
    "[run]",
    "[output]",
    "[sweep]",
    "[sweep.methods]",
    "[bogus]",
    "[run.deeper]",
];

/// One random edit of a TOML text, line-wise.
fn mutate(text: &str, rng: &mut Pcg64) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for _ in 0..rng.random_range(1..4) {
        let i = rng.random_range(0..lines.len().max(1));
        let pick = |rng: &mut Pcg64, v: &[&str]| v[rng.random_range(0..v.len())].to_string();
        match rng.random_range(0..7) {
            0 if !lines.is_empty() => {
                lines.remove(i.min(lines.len() - 1));
            }
            1 => {
                // Replace a value.
                if let Some(l) = lines.get_mut(i) {
                    if let Some((k, _)) = l.split_once('=') {
                        *l = format!("{k}= {}", pick(rng, VALUES));
                    }
                }
            }
            2 => {
                let line = format!("{} = {}", pick(rng, KEYS), pick(rng, VALUES));
                lines.insert(i, line);
            }
            3 => lines.insert(i, pick(rng, SECTIONS)),
            4 => {
                // Misspell a key.
                if let Some(l) = lines.get_mut(i) {
                    if let Some((k, v)) = l.split_once('=') {
                        *l = format!("{}x ={v}", k.trim());
                    }
                }
            }
            5 if !lines.is_empty() => {
                let l = lines[i.min(lines.len() - 1)].clone();
                lines.insert(i, l);
            }
            _ => {
                // Cut a line short (a broken file).
                if let Some(l) = lines.get_mut(i) {
                    let cut = rng.random_range(0..=l.len());
                    if l.is_char_boundary(cut) {
                        l.truncate(cut);
                    }
                }
            }
        }
    }
    lines.join("\n") + "\n"
}

#[test]
fn mutated_experiment_files_load_or_are_refused_in_one_line_without_panic() {
    let seconds: u64 = std::env::var("SHEPHERD_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fuzz.toml");
    let mut rng = Pcg64::seed_from_u64(13);
    let (start, mut n, mut refused) = (Instant::now(), 0u64, 0u64);
    while start.elapsed() < Duration::from_secs(seconds) {
        let text = mutate(PRESETS[n as usize % PRESETS.len()], &mut rng);
        std::fs::write(&path, &text).unwrap();
        let loaded = std::panic::catch_unwind(|| Experiment::load(Some(&path), &[]));
        match loaded {
            Err(_) => panic!("panicked on:\n{text}"),
            Ok(Err(e)) => {
                refused += 1;
                let msg = e.to_string();
                assert!(
                    !msg.is_empty() && !msg.contains('\n'),
                    "{msg:?} for:\n{text}"
                );
            }
            Ok(Ok(exp)) => {
                // What loads can be printed and loads back the same.
                let again = dir.path().join("again.toml");
                std::fs::write(&again, exp.to_commented_toml()).unwrap();
                let back = Experiment::load(Some(&again), &[])
                    .unwrap_or_else(|e| panic!("{e}: config output of:\n{text}"));
                assert_eq!(back.to_commented_toml(), exp.to_commented_toml(), "{text}");
            }
        }
        n += 1;
    }
    eprintln!("{n} mutated files, {refused} refused");
    assert!(
        n > 100 && refused > n / 10 && refused < n,
        "{n} files, {refused} refused"
    );
}

#[test]
fn the_binary_exits_0_or_2_on_mutated_files_and_writes_nothing_on_2() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Pcg64::seed_from_u64(7);
    let mut codes = std::collections::BTreeMap::new();
    for k in 0..60 {
        let text = mutate(PRESETS[k % 2], &mut rng);
        let case = dir.path().join(format!("case{k}"));
        std::fs::create_dir(&case).unwrap();
        std::fs::write(case.join("exp.toml"), &text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_shepherd"))
            .args([
                "run", "exp.toml", "--t-max", "0.02", "-q", "--json", "--out", "o",
            ])
            .current_dir(&case)
            .output()
            .unwrap();
        let code = out.status.code();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked"), "{err}\n{text}");
        *codes.entry(code).or_insert(0) += 1;
        match code {
            Some(0) | Some(3) => {}
            Some(2) => {
                assert_eq!(err.trim().lines().count(), 1, "{err}\n{text}");
                assert!(
                    !Path::new(&case.join("o")).exists(),
                    "wrote on exit 2:\n{text}"
                );
            }
            other => panic!("exit {other:?}: {err}\n{text}"),
        }
    }
    eprintln!("exit codes: {codes:?}");
    assert!(
        codes.contains_key(&Some(0)) && codes.contains_key(&Some(2)),
        "{codes:?}"
    );
}
