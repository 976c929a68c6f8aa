//! A CSV time series of a run's samples: one row per sample, written atomically.
//!
//! Rows go to a hidden `.partial` file that is renamed into place at `finish`, so a reader
//! never sees a half-written file under the final name.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::FileError;
use crate::observe::{ObserveError, Observer, RunMeta, Sample, SampleKind, Summary};
use crate::problem::Mode;

/// Writes `t, kind, mode, …` per sample to a CSV file.
#[derive(Debug)]
pub struct CsvRecorder {
    path: PathBuf,
    partial: PathBuf,
    out: Option<BufWriter<File>>,
}

const HEADER: &str = "t,kind,mode,step,target_x,target_y,shepherd_x,shepherd_y,V,\
target_distance,tracking_error,min_pair_distance,shepherd_speed,sliding_margin,step_size,rhs_evals";

fn io(path: &Path, e: std::io::Error) -> ObserveError {
    FileError::new("write", path, e).into()
}

impl CsvRecorder {
    /// A recorder that will write `path` (created at `begin`).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        let path = path.into();
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let partial = path.with_file_name(format!(".{name}.partial"));
        CsvRecorder {
            path,
            partial,
            out: None,
        }
    }

    /// Where the finished file goes.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Observer for CsvRecorder {
    fn begin(&mut self, _meta: &RunMeta) -> Result<(), ObserveError> {
        let f = File::create(&self.partial).map_err(|e| io(&self.partial, e))?;
        let mut w = BufWriter::new(f);
        writeln!(w, "{HEADER}").map_err(|e| io(&self.partial, e))?;
        self.out = Some(w);
        Ok(())
    }

    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        let Some(w) = self.out.as_mut() else {
            return Ok(());
        };
        let x_t = s.layout.sheep(s.state, s.target);
        let y = s.layout.shepherd(s.state);
        let kind = match s.kind {
            SampleKind::Grid => "grid",
            SampleKind::Event => "event",
        };
        let mode = match s.mode {
            Mode::Raw => "raw",
            Mode::Sliding => "sliding",
        };
        let margin = s.sliding_margin.map(|m| m.to_string()).unwrap_or_default();
        writeln!(
            w,
            "{},{kind},{mode},{},{},{},{},{},{},{},{},{},{},{margin},{},{}",
            s.t,
            s.step,
            x_t[0],
            x_t[1],
            y[0],
            y[1],
            s.v,
            s.target_distance,
            s.tracking_error,
            s.min_pair_distance,
            s.shepherd_velocity[0].hypot(s.shepherd_velocity[1]),
            s.step_size,
            s.rhs_evals
        )
        .map_err(|e| io(&self.partial, e))
    }

    fn finish(&mut self, _summary: &Summary) -> Result<(), ObserveError> {
        if let Some(mut w) = self.out.take() {
            w.flush().map_err(|e| io(&self.partial, e))?;
            drop(w);
            std::fs::rename(&self.partial, &self.path).map_err(|e| io(&self.path, e))?;
        }
        Ok(())
    }
}

/// `dir/name.ext`, or `dir/name-2.ext`, `dir/name-3.ext`, … if taken: recordings are never
/// overwritten silently.
pub fn unused_path(dir: &Path, name: &str, ext: &str) -> PathBuf {
    let first = dir.join(format!("{name}.{ext}"));
    if !first.exists() {
        return first;
    }
    (2..)
        .map(|k| dir.join(format!("{name}-{k}.{ext}")))
        .find(|p| !p.exists())
        .expect("an unused name exists")
}

/// The first of `name`, `name-2`, `name-3`, … for which none of `dir/<stem>.<ext>` exists for
/// any of `exts`, so that the files of one run share a stem and none is overwritten.
pub fn unused_stem(dir: &Path, name: &str, exts: &[&str]) -> String {
    let free = |stem: &str| {
        exts.iter()
            .all(|e| !dir.join(format!("{stem}.{e}")).exists())
    };
    if free(name) {
        return name.to_string();
    }
    (2..)
        .map(|k| format!("{name}-{k}"))
        .find(|s| free(s))
        .expect("an unused name exists")
}
