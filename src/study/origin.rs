//! `shepherd provenance PATH`: the provenance record of any output — a run's summary JSON
//! (`run --json`), its MCAP, a study folder (`provenance.json`, and for a sweep which builds
//! its records came from).

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{ConfigError, Error};
use crate::provenance::Provenance;
use crate::study::folder::files;

fn unreadable(path: &Path, why: impl std::fmt::Display) -> Error {
    ConfigError::new(format!("{}: {why}", path.display())).into()
}

/// The record of `path` as text: `key: value` lines (and a study folder's builds).
pub fn provenance_of(path: &Path) -> Result<String, Error> {
    if path.is_dir() {
        return folder(path);
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    match ext {
        "mcap" => {
            let r = crate::record::read_mcap(path)?;
            Ok(Provenance::from_properties(&r.meta)
                .ok_or_else(|| {
                    unreadable(
                        path,
                        "written before recordings kept their provenance (only its version is known)",
                    )
                })?
                .text())
        }
        "json" => {
            let text = std::fs::read_to_string(path).map_err(|e| unreadable(path, e))?;
            let v: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| unreadable(path, format!("not JSON ({e})")))?;
            let p = v.get("provenance").unwrap_or(&v);
            let p: Provenance = serde_json::from_value(p.clone())
                .map_err(|_| unreadable(path, "holds no provenance record"))?;
            Ok(p.text())
        }
        "rrd" => Err(unreadable(
            path,
            "an .rrd keeps its provenance in its recording properties (open it in Rerun); \
             give the run's .mcap or its `run --json` summary here",
        )),
        _ => Err(unreadable(
            path,
            "give a run's summary JSON or .mcap, or a study folder",
        )),
    }
}

/// A study folder's `provenance.json`, and for a sweep the builds its records came from.
fn folder(dir: &Path) -> Result<String, Error> {
    let file = dir.join(crate::study::folder::FOLDER_FILE);
    let text = std::fs::read_to_string(&file).map_err(|_| {
        unreadable(
            dir,
            "no provenance.json: not a study folder, or one written before folders kept it",
        )
    })?;
    let p: Provenance =
        serde_json::from_str(&text).map_err(|e| unreadable(&file, format!("unreadable ({e})")))?;
    let mut out = format!("begun by:\n{}", p.text());
    let runs = dir.join(files::RUNS);
    if runs.exists() {
        let (records, _) = crate::study::sweep::read_runs(&runs)?;
        let mut builds: BTreeMap<String, usize> = BTreeMap::new();
        for r in &records {
            *builds
                .entry(
                    r.build
                        .clone()
                        .unwrap_or_else(|| "unknown (before records said)".into()),
                )
                .or_default() += 1;
        }
        out.push_str(&match builds.len() {
            0 => "\nrecords: none yet".to_string(),
            1 => format!(
                "\nrecords: all {} from build {}",
                records.len(),
                builds.keys().next().unwrap()
            ),
            k => format!(
                "\nrecords: from {k} builds: {}",
                builds
                    .iter()
                    .map(|(b, n)| format!("{n} by {b}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        });
    }
    Ok(out)
}
