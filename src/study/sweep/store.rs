//! A sweep folder's records: `runs.jsonl`, one line per finished run, appended and flushed as
//! each run ends; a line torn by a kill is dropped when the folder is read again.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::def::Task;
use crate::error::{ConfigError, Error, FileError};
use crate::run::Summary;

/// What the sweep keeps of one run (one line of `runs.jsonl`).
#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunRecord {
    /// Which run.
    #[serde(flatten)]
    pub task: Task,
    /// Its summary.
    pub summary: Summary,
    /// |x_T| on the grid k·grid up to the run's end.
    pub x_T: Vec<f64>,
    /// The build that ran it ([`crate::provenance::Provenance::build`]); absent from records
    /// written before records said so.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub build: Option<String>,
}

impl RunRecord {
    /// Whether the run reached the stop radius.
    pub fn reached(&self) -> bool {
        self.summary.stop_reason == crate::run::StopReason::TargetReached
    }
}

/// Reads `runs.jsonl`, ignoring a torn last line left by a kill and any second record of a
/// task (a task is counted once, by its first record). Returns the records and the byte length
/// of the intact part.
pub fn read_runs(path: &Path) -> Result<(Vec<RunRecord>, u64), ConfigError> {
    read_jsonl(path, "run record", |r: &RunRecord| r.task.clone())
}

/// Reads a log of one JSON record per line, as a study appends it: a torn last line (a kill
/// in mid-write) is dropped, a second record of the same `key` ignored. Returns the records
/// and the byte length of the intact part (where appending resumes). A missing file is empty.
pub fn read_jsonl<T: DeserializeOwned, K: Ord>(
    path: &Path,
    what: &str,
    key: impl Fn(&T) -> K,
) -> Result<(Vec<T>, u64), ConfigError> {
    let f = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((Vec::new(), 0)),
        Err(e) => {
            return Err(ConfigError::new(format!(
                "cannot read {}: {e}",
                path.display()
            )))
        }
    };
    let mut out = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    let mut good = 0u64;
    let mut reader = BufReader::new(f);
    let mut line = String::new();
    let mut lineno = 0;
    loop {
        line.clear();
        let n = reader
            .read_line(&mut line)
            .map_err(|e| ConfigError::new(format!("cannot read {}: {e}", path.display())))?;
        if n == 0 {
            break;
        }
        lineno += 1;
        if !line.ends_with('\n') {
            break; // torn last line: dropped, and truncated before appending
        }
        let rec: T = serde_json::from_str(&line).map_err(|e| {
            ConfigError::new(format!("{}:{lineno}: not a {what}: {e}", path.display()))
        })?;
        if seen.insert(key(&rec)) {
            out.push(rec);
        }
        good += n as u64;
    }
    Ok((out, good))
}

/// One record as a line of `runs.jsonl`, without the run's wall time, so that the same run
/// gives the same line on any machine, in any shard.
pub fn record_line(rec: &RunRecord) -> String {
    let mut line = serde_json::to_string(&record_value(rec)).expect("a record serialises");
    line.push('\n');
    line
}

/// A record as `runs.jsonl` holds it: its summary without the wall time (which differs
/// between two runs of the same task, and would make two folders of the same runs differ).
pub fn record_value(rec: &RunRecord) -> serde_json::Value {
    let mut v = serde_json::to_value(rec).expect("a record serialises");
    if let Some(s) = v.get_mut("summary").and_then(|s| s.as_object_mut()) {
        s.remove("wall_s");
    }
    v
}

/// The records in task order, as `runs.jsonl` holds them once a folder's runs are done.
pub fn canonical(records: &[RunRecord]) -> String {
    let mut sorted: Vec<&RunRecord> = records.iter().collect();
    sorted.sort_by(|a, b| a.task.cmp(&b.task));
    sorted.into_iter().map(record_line).collect()
}

/// Appends records to `runs.jsonl`, one flushed line each.
pub struct RunLog {
    path: PathBuf,
    file: File,
}

impl RunLog {
    /// Opens `path` for appending after its first `intact` bytes (a torn last line is cut).
    pub fn open(path: &Path, intact: u64) -> Result<Self, Error> {
        let io = |e| FileError::new("write", path, e);
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io)?;
        // Drop a torn last line so appended records start on a line of their own.
        file.set_len(intact).map_err(io)?;
        Ok(RunLog {
            path: path.to_path_buf(),
            file,
        })
    }

    /// Appends one record and flushes it.
    pub fn append(&mut self, rec: &RunRecord) -> Result<(), Error> {
        let line = record_line(rec);
        self.file
            .write_all(line.as_bytes())
            .and_then(|_| self.file.flush())
            .map_err(|e| FileError::new("write", &self.path, e).into())
    }
}
