//! A sweep folder's status (`status.json`: how far its shard is, and why it stopped) and the
//! tasks its records still lack.

use std::collections::BTreeSet;
use std::path::Path;

use super::{adaptive, Manifest, RunRecord, Status, Task};
use crate::error::Error;
use crate::record::write_atomic;
use crate::study::folder::files;

pub(super) fn write_status(dir: &Path, s: &Status) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(s).expect("a status serialises");
    Ok(write_atomic(&dir.join(files::STATUS), text.as_bytes())?)
}

/// A folder's `status.json`, if it has one.
pub fn read_status(dir: &Path) -> Option<Status> {
    let text = std::fs::read_to_string(dir.join(files::STATUS)).ok()?;
    serde_json::from_str(&text).ok()
}

/// The tasks of a sweep without a record in `records` (of an adaptive sweep: those its
/// looks under way want), with their places in the task order.
pub fn missing(manifest: &Manifest, records: &[RunRecord]) -> Vec<(usize, Task)> {
    let present: BTreeSet<&Task> = records.iter().map(|r| &r.task).collect();
    let wanted: Option<BTreeSet<Task>> = manifest.adaptive.map(|a| {
        adaptive::wanted(manifest, &a, records)
            .into_iter()
            .collect()
    });
    manifest
        .tasks()
        .into_iter()
        .enumerate()
        .filter(|(_, t)| !present.contains(t) && wanted.as_ref().is_none_or(|w| w.contains(t)))
        .collect()
}
