//! A sweep as a Slurm job array: a script that, submitted (`bash script`), queues itself as an
//! array of M shards and a merge job that waits for all of them; run by Slurm as an array task,
//! it takes its shard, the shard count and its threads from the array itself
//! (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_MIN`, `SLURM_ARRAY_TASK_COUNT`,
//! `SLURM_CPUS_PER_TASK`), so that M is written once, in `#SBATCH --array`.

use std::fmt::Write as _;
use std::path::Path;

use super::SweepDef;
use crate::config::ConfigError;

/// What the script runs.
pub struct SlurmJob<'a> {
    /// The sweep's name (job names).
    pub name: &'a str,
    /// The shepherd binary (absolute).
    pub exe: &'a Path,
    /// The sweep file (absolute), or the embedded default.
    pub sweep: Option<&'a Path>,
    /// `--set` overrides, passed on.
    pub sets: &'a [String],
    /// The merged folder (absolute); shards go to `<out>/shard-K`.
    pub out: &'a Path,
    /// Tasks of the sweep (M must not exceed it).
    pub tasks: usize,
    /// How it is split and run.
    pub options: ScriptOptions,
}

/// How `sweep --slurm-script` splits and runs a sweep.
#[derive(Debug, Clone, Copy)]
pub struct ScriptOptions {
    /// Shards M.
    pub shards: usize,
    /// CPUs per array task.
    pub cpus: usize,
    /// `--record-failures` for the merge.
    pub record_failures: usize,
    /// Seconds between a shard's progress lines in its log; `None`: a quiet shard.
    pub progress_every: Option<f64>,
}

/// The script for `def` run from this binary: the sweep file and the output folder made
/// absolute, so the script runs from any directory.
pub fn script_for(
    def: &SweepDef,
    file: Option<&Path>,
    sets: &[String],
    out: &Path,
    o: ScriptOptions,
) -> Result<String, ConfigError> {
    if def.adaptive.is_some() {
        return Err(ConfigError::new(super::ADAPTIVE_LOCALLY));
    }
    let absolute = |p: &Path| {
        std::path::absolute(p)
            .map_err(|e| ConfigError::new(format!("cannot resolve {}: {e}", p.display())))
    };
    let exe = std::env::current_exe()
        .map_err(|e| ConfigError::new(format!("cannot find the shepherd binary: {e}")))?;
    let file = file.map(absolute).transpose()?;
    let out = absolute(out)?;
    script(&SlurmJob {
        name: &def.name,
        exe: &exe,
        sweep: file.as_deref(),
        sets,
        out: &out,
        tasks: def.tasks().len(),
        options: o,
    })
}

/// `s` quoted for a POSIX shell.
fn quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-=+:,@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

fn path(p: &Path) -> String {
    quote(&p.to_string_lossy())
}

/// The script.
pub fn script(j: &SlurmJob<'_>) -> Result<String, ConfigError> {
    let o = &j.options;
    if o.shards == 0 || o.shards > j.tasks {
        return Err(ConfigError::new(format!(
            "--slurm-script {}: give 1 … {} shards (the sweep has {} runs)",
            o.shards, j.tasks, j.tasks
        )));
    }
    crate::study::check_jobs(Some(o.cpus), "--jobs")?;
    let mut args: Vec<String> = Vec::new();
    if let Some(f) = j.sweep {
        args.push(path(f));
    }
    for s in j.sets {
        args.push("--set".into());
        args.push(quote(s));
    }
    let record = if o.record_failures > 0 {
        format!(" --record-failures {}", o.record_failures)
    } else {
        String::new()
    };
    // A shard's log (its --output) gets a progress line every so often, not a redrawn bar.
    let progress = match o.progress_every {
        Some(every) => format!("--progress-every {every}"),
        None => "--quiet".to_string(),
    };
    let mut s = String::new();
    let _ = write!(
        s,
        r#"#!/usr/bin/env bash
# shepherd sweep {name} as a Slurm job array of {m} shards, then a merge that waits for them.
#   bash THIS_FILE           submits both (add --wait to block until the merge has finished)
# Shard count, shard index and threads come from the array (SLURM_ARRAY_TASK_COUNT,
# SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN + 1, SLURM_CPUS_PER_TASK): to change the number
# of shards, edit --array only. A resubmitted shard resumes where it stopped.
#SBATCH --job-name=shepherd-{name}
#SBATCH --array=1-{m}
#SBATCH --cpus-per-task={cpus}
#SBATCH --output={out}/slurm-%A_%a.out
set -euo pipefail
shepherd={exe}
out={out}
if [ -z "${{SLURM_ARRAY_TASK_ID:-}}" ]; then
  mkdir -p "$out"
  wait_flag=()
  if [ "${{1:-}}" = "--wait" ]; then wait_flag=(--wait); fi
  array=$(sbatch --parsable "$0")
  array=${{array%%;*}}
  echo "submitted array job $array"
  merge=$(sbatch --parsable "${{wait_flag[@]}}" --dependency="afterok:$array" \
    --job-name=shepherd-{name}-merge --cpus-per-task={cpus} --output="$out/slurm-merge-%j.out" \
    --wrap="\"$shepherd\" merge \"$out\"/shard-* --out \"$out\" -j {cpus}{record}")
  echo "submitted merge job ${{merge%%;*}} (after $array)"
  exit 0
fi
k=$((SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN + 1))
exec "$shepherd" sweep {args} --shard "$k/$SLURM_ARRAY_TASK_COUNT" \
  --jobs "${{SLURM_CPUS_PER_TASK:-1}}" --out "$out/shard-$k" {progress}
"#,
        name = j.name,
        m = o.shards,
        cpus = o.cpus,
        out = path(j.out),
        exe = path(j.exe),
        args = args.join(" "),
        record = record,
        progress = progress,
    );
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_and_overrides_are_quoted_for_the_shell() {
        assert_eq!(quote("/a/b-c.toml"), "/a/b-c.toml");
        assert_eq!(quote("it's here"), r"'it'\''s here'");
        assert_eq!(
            quote(r#"sweep.vary={"model.K1"=[1.5,2]}"#),
            r#"'sweep.vary={"model.K1"=[1.5,2]}'"#
        );
    }

    #[test]
    fn the_shard_count_is_written_once_and_checked() {
        let job = SlurmJob {
            name: "m",
            exe: Path::new("/bin/shepherd"),
            sweep: Some(Path::new("/x/m.toml")),
            sets: &["sweep.seeds=[1,4]".to_string()],
            out: Path::new("/o"),
            tasks: 8,
            options: ScriptOptions {
                shards: 3,
                cpus: 2,
                record_failures: 1,
                progress_every: Some(60.0),
            },
        };
        let s = script(&job).unwrap();
        assert_eq!(s.matches("1-3").count(), 1, "{s}");
        assert!(!s.contains("/3"), "the count is read from the array: {s}");
        assert!(s.contains("--record-failures 1"));
        // A shard's log gets progress lines unless the sweep was asked to be quiet.
        let shard = s
            .lines()
            .find(|l| l.contains("--out \"$out/shard-$k\""))
            .unwrap();
        assert!(shard.ends_with(" --progress-every 60"), "{shard}");
        let quiet = script(&SlurmJob {
            options: ScriptOptions {
                progress_every: None,
                ..job.options
            },
            ..job
        })
        .unwrap();
        assert!(quiet.contains("shard-$k\" --quiet\n"), "{quiet}");
        let too_many = ScriptOptions {
            shards: 9,
            ..job.options
        };
        assert!(script(&SlurmJob {
            options: too_many,
            ..job
        })
        .is_err());
    }
}
