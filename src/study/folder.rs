//! Study folders: which kind of study a folder holds (told by the file each kind keeps), the
//! opening that refuses a folder of another kind, and the folder's `provenance.json` (the
//! build that began it), which only the study that owns the folder writes.

use std::path::Path;

use crate::error::{Error, FileError};
use crate::provenance::Provenance;
use crate::record::FolderLock;

/// The file a study folder keeps the provenance of the build that began it in.
pub const FOLDER_FILE: &str = "provenance.json";

/// The files of study folders, each name written once.
pub mod files {
    /// A sweep's manifest: what must agree between folders of the same sweep.
    pub const SWEEP_MANIFEST: &str = "sweep.json";
    /// A sweep's run log, one record a line (resumed).
    pub const RUNS: &str = "runs.jsonl";
    /// How far a sweep folder's share has come.
    pub const STATUS: &str = "status.json";
    /// A sweep's outcomes per cell, size and law.
    pub const OUTCOMES: &str = "outcomes.csv";
    /// A sweep's mean curves.
    pub const SWEEP_SUMMARY: &str = "summary.csv";
    /// A threshold study's manifest.
    pub const THRESHOLD_MANIFEST: &str = "threshold.json";
    /// A threshold study's record log (resumed).
    pub const THRESHOLD_RECORDS: &str = "thresholds.jsonl";
    /// A threshold study's thresholds per placement.
    pub const THRESHOLDS: &str = "thresholds.csv";
    /// A threshold study's quantiles per size.
    pub const QUANTILES: &str = "quantiles.csv";
    /// A threshold study's smallest value reaching a success rate (`--rate`).
    pub const SMALLEST: &str = "smallest.csv";
    /// A comparison's cells.
    pub const RESULTS: &str = "results.csv";
    /// A comparison's cells per placement.
    pub const RESULTS_BY_SEED: &str = "results-by-seed.csv";
    /// A comparison's cheapest cell per accuracy band.
    pub const RECOMMENDATION: &str = "recommendation.csv";
    /// A claims report.
    pub const CLAIMS: &str = "claims.md";
}

/// The kinds of study that keep a folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StudyKind {
    /// `shepherd sweep` (and `merge`): `sweep.json`.
    Sweep,
    /// `shepherd threshold`: `threshold.json`.
    Threshold,
    /// `shepherd compare`: `results.csv` and `recommendation.csv`.
    Comparison,
    /// `shepherd claims`: `claims.md`.
    Claims,
}

impl StudyKind {
    /// Every kind, in the order a folder is told by.
    pub const ALL: [StudyKind; 4] = [
        StudyKind::Sweep,
        StudyKind::Threshold,
        StudyKind::Comparison,
        StudyKind::Claims,
    ];

    /// The files whose presence says a folder holds this kind (all of them).
    pub fn markers(self) -> &'static [&'static str] {
        match self {
            StudyKind::Sweep => &[files::SWEEP_MANIFEST],
            StudyKind::Threshold => &[files::THRESHOLD_MANIFEST],
            StudyKind::Comparison => &[files::RESULTS, files::RECOMMENDATION],
            StudyKind::Claims => &[files::CLAIMS],
        }
    }

    /// What it is called in messages: "a sweep".
    pub fn describe(self) -> &'static str {
        match self {
            StudyKind::Sweep => "a sweep",
            StudyKind::Threshold => "a threshold study",
            StudyKind::Comparison => "a comparison of integrators",
            StudyKind::Claims => "a claims report",
        }
    }

    /// The kind of study `dir` holds, if any.
    pub fn of(dir: &Path) -> Option<StudyKind> {
        StudyKind::ALL
            .into_iter()
            .find(|k| k.markers().iter().all(|m| dir.join(m).is_file()))
    }

    /// Takes `dir` for a study of this kind (`what` names it in the lock, "sweep"): refused,
    /// before anything is written, when the folder holds another kind of study, or a
    /// `provenance.json` of no study (its records or tables would mix with this one's, and
    /// `shepherd provenance` would name the wrong command).
    pub fn open(self, dir: &Path, what: &str) -> Result<FolderLock, Error> {
        self.check(dir)?;
        FolderLock::create(dir, what)
    }

    /// The refusal of [`StudyKind::open`], without taking the folder.
    pub fn check(self, dir: &Path) -> Result<(), Error> {
        let held = StudyKind::of(dir);
        let why = match held {
            Some(k) if k != self => format!(
                "{} holds {} ({}); {} needs a folder of its own: give another --out",
                dir.display(),
                k.describe(),
                k.markers().join(", "),
                self.describe()
            ),
            None if dir.join(FOLDER_FILE).is_file() => format!(
                "{} holds a {FOLDER_FILE} of no study (none of {}): give another --out",
                dir.display(),
                StudyKind::ALL
                    .iter()
                    .flat_map(|k| k.markers())
                    .copied()
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            _ => return Ok(()),
        };
        Err(Error::output(dir, why))
    }
}

/// Claims a study folder for this build: writes `provenance.json` into a folder that has none,
/// and says (as a warning to print) when the folder was begun by another build, naming both:
/// its records then come from both, which `shepherd provenance DIR` reports. Never refuses
/// (a study refuses a folder only for a different experiment, or another kind of study).
pub fn claim_folder(dir: &Path) -> Result<Option<String>, FileError> {
    let path = dir.join(FOLDER_FILE);
    let now = Provenance::process();
    if let Some(old) = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str::<Provenance>(&t).ok())
    {
        return Ok((!old.same_build(now)).then(|| {
            format!(
                "{} was begun by build {}; this is build {}: its records will come from both",
                dir.display(),
                old.build(),
                now.build()
            )
        }));
    }
    stamp_folder(dir)?;
    Ok(None)
}

/// Writes this build's `provenance.json` into a study folder whose every output it remakes
/// (a comparison, a claims report, a merge), after [`StudyKind::open`] took the folder for
/// that study.
pub fn stamp_folder(dir: &Path) -> Result<(), FileError> {
    let text = serde_json::to_string_pretty(Provenance::process())
        .expect("a provenance record serialises");
    crate::record::write_atomic(&dir.join(FOLDER_FILE), text.as_bytes())
}

/// The refusal of a folder whose manifest is another study's: `what` is the study
/// (`a different sweep`), `manifest` its file.
pub fn different_study(out: &Path, what: &str, manifest: &str) -> Error {
    Error::output(
        out,
        format!(
            "{} holds {what} (its {manifest} differs); use another --out, or --fresh to start \
             over there",
            out.display()
        ),
    )
}

/// The refusal of a folder whose records were made by another law: `why` names both.
pub fn other_law(out: &Path, why: &str) -> Error {
    Error::output(
        out,
        format!(
            "{}: {why}; run with --fresh to start over, or use another --out",
            out.display()
        ),
    )
}
