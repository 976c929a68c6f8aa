//! A study's folder: the manifest it answers to, the log of finished placements (resumed
//! where a killed study left it), the run over what is left, the recorded bracket ends.

use super::*;
use crate::study::folder::files;

/// What [`run_threshold`] did.
#[derive(Debug)]
pub struct ThresholdReport {
    /// Placements of the study.
    pub total: usize,
    /// Done before this invocation.
    pub already_done: usize,
    /// Done now.
    pub ran: usize,
    /// Whether Ctrl-C stopped it.
    pub interrupted: bool,
    /// The records, sorted.
    pub records: Vec<ThresholdRecord>,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// The values of `quantiles.csv` (none if interrupted).
    pub quantiles: Values,
    /// What to warn of: a folder begun by another build.
    pub warnings: Vec<String>,
}

pub(super) fn read_records(path: &Path) -> Result<(Vec<ThresholdRecord>, u64), ConfigError> {
    crate::study::sweep::read_jsonl(path, "threshold record", |r: &ThresholdRecord| r.placement)
}

/// A finished study folder: its definition (without the base experiment object: the
/// resolved TOML is in `experiment`) and its records, sorted.
pub fn read_study(dir: &Path) -> Result<(ThresholdDef, Vec<ThresholdRecord>), ConfigError> {
    let path = dir.join(files::THRESHOLD_MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        ConfigError::new(format!(
            "{}: not a threshold study folder ({}: {e})",
            dir.display(),
            path.display()
        ))
    })?;
    let def: ThresholdDef = serde_json::from_str(&text).map_err(|e| {
        ConfigError::new(format!("{}: not a threshold manifest: {e}", path.display()))
    })?;
    let (mut records, _) = read_records(&dir.join(files::THRESHOLD_RECORDS))?;
    records.sort_by_key(|r| r.placement);
    Ok((def, records))
}

pub(super) fn record_line(rec: &ThresholdRecord) -> String {
    let mut s = serde_json::to_string(rec).expect("a record serialises");
    s.push('\n');
    s
}

/// Runs the placements of `def` that `out/thresholds.jsonl` does not hold yet, then writes
/// `thresholds.csv`, `quantiles.csv` and `thresholds.png`/`.svg` from all the records; with
/// `record_brackets`, each found threshold's two bracket ends are recorded in `brackets/`.
/// With `fresh`, what a study left in `out` (its manifest and records, the recorded bracket
/// ends) is removed first, whatever study that was.
pub fn run_threshold(
    def: &ThresholdDef,
    out: &Path,
    ensemble: &Ensemble,
    record_brackets: bool,
    fresh: bool,
) -> Result<ThresholdReport, Error> {
    let _lock = crate::study::StudyKind::Threshold.open(out, "threshold study")?;
    if fresh {
        crate::study::sweep::remove_records(
            out,
            &[
                files::THRESHOLD_MANIFEST,
                files::THRESHOLD_RECORDS,
                "brackets",
                crate::study::folder::FOLDER_FILE,
            ],
        )?;
    }
    open_manifest(def, out)?;
    let warnings: Vec<String> = crate::study::folder::claim_folder(out)?
        .into_iter()
        .collect();
    let log_path = out.join(files::THRESHOLD_RECORDS);
    let (done, intact) = read_records(&log_path)?;
    let done_keys: BTreeSet<Placement> = done.iter().map(|r| r.placement).collect();
    let all = def.placements();
    let todo: Vec<Placement> = all
        .iter()
        .copied()
        .filter(|p| !done_keys.contains(p))
        .collect();
    let io = |e| FileError::new("write", &log_path, e);
    let mut log = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(io)?;
    log.set_len(intact).map_err(io)?;
    let ran = ensemble.run(
        &todo,
        |p| (p.n_sheep * p.n_sheep) as f64,
        |p, limits| find(def, *p, limits),
        |_, rec| {
            let rec = rec?;
            log.write_all(record_line(&rec).as_bytes())
                .and_then(|_| log.flush())
                .map_err(|e| FileError::new("write", &log_path, e))?;
            Ok(format!(
                "N = {} seed {}: {}",
                rec.placement.n_sheep,
                rec.placement.seed,
                rec.threshold
                    .map_or(rec.verdict.as_str().to_string(), |t| format!("{t:.6e}"))
            ))
        },
    )?;
    let (mut records, _) = read_records(&log_path)?;
    records.sort_by_key(|r| r.placement);
    let mut files = Vec::new();
    let mut quantiles = Values::default();
    if !ran.interrupted {
        let canonical: String = records.iter().map(record_line).collect();
        write_atomic(&log_path, canonical.as_bytes())?;
        let (written, q) = write_tables(def, &records, out)?;
        files.extend(written);
        quantiles = q;
        if record_brackets {
            files.extend(record_bracket_ends(def, &records, out)?);
        }
    }
    Ok(ThresholdReport {
        total: all.len(),
        already_done: all.len() - todo.len(),
        ran: ran.done,
        interrupted: ran.interrupted,
        records,
        files,
        quantiles,
        warnings,
    })
}

/// Writes the study's manifest `threshold.json` in `out`, or checks that the one there is this
/// study's (the same definition and law identity): a folder answers one question.
pub(super) fn open_manifest(def: &ThresholdDef, out: &Path) -> Result<(), Error> {
    let manifest_path = out.join(files::THRESHOLD_MANIFEST);
    match std::fs::read_to_string(&manifest_path) {
        Ok(text) => {
            let old: ThresholdDef = serde_json::from_str(&text).map_err(|e| {
                ConfigError::new(format!(
                    "{}: not a threshold manifest: {e}",
                    manifest_path.display()
                ))
            })?;
            if !old.same_as(def) {
                return Err(crate::study::folder::different_study(
                    out,
                    "a different threshold study",
                    files::THRESHOLD_MANIFEST,
                ));
            }
            let (was, now) = (old.law.as_slice(), def.law.as_slice());
            if let Some(why) = identity_mismatch(was, now) {
                return Err(crate::study::folder::other_law(out, &why));
            }
            if old.law.is_none() {
                // A folder from before laws were recorded, whose built-in law passes: it now
                // records it.
                let text = serde_json::to_string_pretty(def).expect("a study serialises");
                write_atomic(&manifest_path, text.as_bytes())?;
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let text = serde_json::to_string_pretty(def).expect("a study serialises");
            write_atomic(&manifest_path, text.as_bytes())?;
        }
        Err(e) => return Err(FileError::new("read", &manifest_path, e).into()),
    }
    Ok(())
}

/// Records the runs at both ends of each found threshold's bracket in `brackets/`, named
/// `N<n>-seed<s>-{below,above}` (the outcome does not hold, then holds).
pub(super) fn record_bracket_ends(
    def: &ThresholdDef,
    records: &[ThresholdRecord],
    out: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let dir = out.join("brackets");
    create_dir(&dir)?;
    let mut files = Vec::new();
    for r in records {
        let Some((a, b)) = r.bracket else { continue };
        for (v, side) in [(a, "below"), (b, "above")] {
            let mut exp = def.experiment_at(r.placement.n_sheep, r.placement.seed, v)?;
            exp.name = format!("N{}-seed{}-{side}", r.placement.n_sheep, r.placement.seed);
            let res = run_experiment(
                &exp,
                RunRequest {
                    outputs: Outputs {
                        rrd: true,
                        mcap: true,
                        force: true,
                        ..Outputs::default()
                    },
                    dir: Some(dir.clone()),
                    ..RunRequest::default()
                },
            )?;
            files.extend(res.files.iter().cloned());
            crate::study::admit(res.summary)?;
        }
    }
    Ok(files)
}
