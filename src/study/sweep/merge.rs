//! Merging shard folders of one sweep into one folder, byte for byte the whole sweep's.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use super::open::read_manifest;
use super::status::write_status;
use super::{
    aggregate, canonical, describe_task, missing, read_runs, read_status, record_failures_in,
    Manifest, RunRecord, Status, SweepDef, Task,
};
use crate::config::ConfigError;
use crate::error::Error;
use crate::record::write_atomic;
use crate::study::ensemble::Ensemble;
use crate::study::folder::files;
use crate::study::StudyKind;

/// What shard folders hold together.
struct Shards {
    /// Their manifest (they must agree, laws too); `None` without folders.
    manifest: Option<Manifest>,
    /// Their records (a task found in several must have the same outcome).
    records: BTreeMap<Task, RunRecord>,
    /// The shard counts their status files name.
    shards: BTreeSet<usize>,
}

/// Reads shard folders ([`Shards`]).
fn read_shards(dirs: &[PathBuf]) -> Result<Shards, Error> {
    let mut manifest: Option<Manifest> = None;
    let mut records: BTreeMap<Task, RunRecord> = BTreeMap::new();
    let mut shards = BTreeSet::new();
    for d in dirs {
        if let Some(s) = read_status(d) {
            shards.insert(s.shard.1);
        }
        let m = read_manifest(d)?.ok_or_else(|| {
            ConfigError::new(format!(
                "{}: not a sweep folder (no sweep.json)",
                d.display()
            ))
        })?;
        match &manifest {
            Some(first) if !first.same_sweep(&m) => {
                return Err(ConfigError::new(format!(
                    "{} is a different sweep from {} (sweep.json differs)",
                    d.display(),
                    dirs[0].display()
                ))
                .into())
            }
            Some(first) => {
                let why = m.law_mismatch(first).or_else(|| first.law_mismatch(&m));
                if let Some(why) = why {
                    return Err(ConfigError::new(format!(
                        "{} cannot be merged with {}: {why}",
                        d.display(),
                        dirs[0].display()
                    ))
                    .into());
                }
            }
            None => {}
        }
        // The first folder's manifest, or a later one that records its laws.
        if manifest.as_ref().is_none_or(|f| f.laws.is_empty()) {
            manifest = Some(m);
        }
        let (runs, _) = read_runs(&d.join(files::RUNS))?;
        for r in runs {
            if let Some(prev) = records.get(&r.task) {
                if prev.x_T != r.x_T || prev.summary.t_end != r.summary.t_end {
                    return Err(ConfigError::new(format!(
                        "{} has different results in two folders",
                        describe_task(manifest.as_ref().expect("set above"), &r.task)
                    ))
                    .into());
                }
            }
            records.insert(r.task.clone(), r);
        }
    }
    Ok(Shards {
        manifest,
        records,
        shards,
    })
}

/// Merges shard folders: their manifests must agree; records are combined (a task found in
/// several folders must have the same outcome) and aggregated into `out`. A set of folders
/// that lacks runs of the sweep is refused, naming the missing shards, unless `partial`.
/// With `record_failures` (K, ensemble), the merged sweep's failures are recorded as by
/// [`record_failures_in`].
pub fn merge(
    dirs: &[PathBuf],
    out: &Path,
    partial: bool,
    record_failures: Option<(usize, &Ensemble)>,
) -> Result<(usize, Vec<PathBuf>), Error> {
    // The merged tables would overwrite a shard's own: refuse before reading anything.
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    if let Some(d) = dirs.iter().find(|d| same(d, out)) {
        return Err(ConfigError::new(format!(
            "--out {} is one of the shards to merge: give a new folder",
            d.display()
        ))
        .into());
    }
    let Shards {
        manifest,
        records,
        shards,
    } = read_shards(dirs)?;
    let manifest = manifest.ok_or_else(|| ConfigError::new("merge needs at least one folder"))?;
    let all: Vec<RunRecord> = records.into_values().collect();
    let absent = missing(&manifest, &all);
    if !absent.is_empty() && !partial {
        let total = manifest.tasks().len();
        let which = match shards.iter().collect::<Vec<_>>().as_slice() {
            // One shard count among the folders: say which slices lack runs.
            [&m] => {
                let ks: BTreeSet<usize> = absent.iter().map(|(i, _)| i % m + 1).collect();
                let ks: Vec<String> = ks.iter().map(|k| format!("{k}/{m}")).collect();
                format!(" (shards {} missing or unfinished)", ks.join(", "))
            }
            _ => String::new(),
        };
        return Err(ConfigError::new(format!(
            "the folders hold {} of the sweep's {total} runs{which}; merge the other shards too, \
             or give --partial to merge what is there",
            total - absent.len()
        ))
        .into());
    }
    let _lock = StudyKind::Sweep.open(out, "merge")?;
    write_atomic(&out.join(files::RUNS), canonical(&all).as_bytes())?;
    write_atomic(
        &out.join(files::SWEEP_MANIFEST),
        serde_json::to_string_pretty(&manifest)
            .expect("a manifest serialises")
            .as_bytes(),
    )?;
    // After sweep.json: the folder is a sweep's when its provenance is written.
    crate::study::folder::stamp_folder(out)?;
    let tasks = manifest.tasks().len();
    write_status(
        out,
        &Status {
            shard: (1, 1),
            tasks,
            done: tasks - absent.len(),
            complete: absent.is_empty(),
            error: None,
        },
    )?;
    let reproduce = match record_failures {
        Some((k, ensemble)) if k > 0 => {
            let def = SweepDef::from_manifest(&manifest)?;
            Some(record_failures_in(&def, &all, out, k, ensemble)?)
        }
        _ => None,
    };
    let (files, _) = aggregate(&manifest, &all, out, reproduce.as_ref())?;
    Ok((all.len(), files))
}
