//! A sweep's failures recorded: the first runs of each group that did not reach, run again
//! with every recorder into `failures/`, each with the experiment that reproduces it.

use std::collections::BTreeMap;
use std::path::Path;

use super::{by_group, reached, RunRecord, SweepDef, Task};
use crate::config::Experiment;
use crate::error::Error;
use crate::record::{create_dir, write_atomic, Outputs};
use crate::run::{run_experiment, RunRequest, RunResult, StopReason};
use crate::study::ensemble::Ensemble;

/// Records, for each group (cell, N, controller), its first `k` runs (by seed) that did not
/// reach the stop radius: each is run again with `.rrd` and `.mcap` recorders into
/// `out/failures/<name>.*`, and its experiment is written to `failures/<name>.toml`. A run
/// already recorded is not run again. Returns, per recorded task, the command that reproduces
/// it from the sweep folder. A re-run must end as its record did (runs are deterministic); a
/// run stopped by a wall limit is not recorded (it could not be reproduced).
pub fn record_failures_in(
    def: &SweepDef,
    records: &[RunRecord],
    out: &Path,
    k: usize,
    ensemble: &Ensemble,
) -> Result<BTreeMap<Task, String>, Error> {
    let dir = out.join("failures");
    let mut chosen: Vec<&RunRecord> = Vec::new();
    for rs in by_group(records).values() {
        chosen.extend(
            rs.iter()
                .filter(|r| !reached(r) && r.summary.stop_reason != StopReason::WallLimit)
                .take(k),
        );
    }
    let mut commands = BTreeMap::new();
    let mut todo: Vec<(Experiment, &RunRecord)> = Vec::new();
    for r in &chosen {
        let exp = def.experiment(&r.task)?.with(|s| {
            // The reproducing run writes everything a run writes, where a run writes it.
            s.output.csv = true;
            s.output.rrd = true;
            s.output.mcap = true;
            s.output.dir = "recordings".into();
        })?;
        commands.insert(
            r.task.clone(),
            format!("shepherd run failures/{}.toml", exp.name),
        );
        let done = ["toml", "rrd", "mcap"]
            .iter()
            .all(|ext| dir.join(format!("{}.{ext}", exp.name)).exists());
        if !done {
            todo.push((exp, r));
        }
    }
    if todo.is_empty() {
        return Ok(commands);
    }
    create_dir(&dir)?;
    let ensemble = ensemble.clone().with_progress("recording failures", None);
    let ran = ensemble.run(
        &todo,
        |(e, _)| e.n_sheep() as f64,
        |(exp, rec), limits| {
            let toml = exp.to_commented_toml();
            let outputs = Outputs {
                csv: false,
                rrd: true,
                mcap: true,
                viewer: None,
                force: true,
                csv_sheep: false,
            };
            let RunResult { summary, files, .. } = run_experiment(
                exp,
                RunRequest {
                    outputs,
                    dir: Some(dir.clone()),
                    limits: limits.clone(),
                    ..RunRequest::default()
                },
            )?;
            let summary = match crate::study::admit(summary) {
                Ok(Some(s)) => s,
                interrupted_or_failed => {
                    // Not the recorded run: its files must not stand under its name.
                    for f in files.iter() {
                        let _ = std::fs::remove_file(f);
                    }
                    interrupted_or_failed?;
                    return Ok(None);
                }
            };
            let wrong = summary.t_end != rec.summary.t_end
                || summary.x_T_norm_final != rec.summary.x_T_norm_final;
            if wrong {
                for f in files.iter() {
                    let _ = std::fs::remove_file(f);
                }
                return Err(Error::study(format!(
                    "recording {} did not reproduce its run (t_end {} against {}): the sweep \
                     folder's records come from another build or machine",
                    exp.name, summary.t_end, rec.summary.t_end
                )));
            }
            write_atomic(&dir.join(format!("{}.toml", exp.name)), toml.as_bytes())?;
            Ok(Some(()))
        },
        |_, r| r.map(|_| String::new()),
    )?;
    if ran.interrupted {
        return Err(Error::Interrupted(
            "interrupted while recording failures; run the same command again to finish".into(),
        ));
    }
    Ok(commands)
}
