//! A CSV time series of a run's samples: one row per sample, written atomically.
//!
//! Rows go to a hidden `.partial` file that is moved into place at `finish` ([`Partial`]), so
//! a reader never sees a half-written file under the final name.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::partial::Partial;
use crate::error::FileError;
use crate::observe::{ObserveError, Observer, RunMeta, Sample, SampleKind, Summary};

/// A text field for any of our CSV files: quoted, with inner quotes doubled (RFC 4180).
pub fn quoted(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}
use crate::problem::Mode;

/// Writes `t, kind, mode, …` per sample to a CSV file.
#[derive(Debug)]
pub struct CsvRecorder {
    path: PathBuf,
    claimed: Option<(Partial, File)>,
    out: Option<(Partial, BufWriter<File>)>,
}

const HEADER: &str = "t,kind,mode,step,target_x,target_y,shepherd_x,shepherd_y,V,\
target_distance,tracking_error,min_pair_distance,shepherd_speed,sliding_margin,step_size,rhs_evals";

fn io(path: &Path, e: std::io::Error) -> ObserveError {
    FileError::new("write", path, e).into()
}

impl CsvRecorder {
    /// A recorder that will write `path` (its partial file is claimed at `begin`; an
    /// existing `path` is replaced when the run finishes).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        CsvRecorder {
            path: path.into(),
            claimed: None,
            out: None,
        }
    }

    /// A recorder for a partial file already claimed (see [`super::recorders`]).
    pub fn claimed(partial: Partial, file: File) -> Self {
        CsvRecorder {
            path: partial.path().to_path_buf(),
            claimed: Some((partial, file)),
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
        let (partial, f) = match self.claimed.take() {
            Some(c) => c,
            None => Partial::create(&self.path, true)?,
        };
        let mut w = BufWriter::new(f);
        writeln!(w, "{HEADER}").map_err(|e| io(&self.path, e))?;
        self.out = Some((partial, w));
        Ok(())
    }

    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        let Some((_, w)) = self.out.as_mut() else {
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
        .map_err(|e| io(&self.path, e))
    }

    fn finish(&mut self, _summary: &Summary) -> Result<(), ObserveError> {
        if let Some((partial, mut w)) = self.out.take() {
            w.flush().map_err(|e| io(&self.path, e))?;
            drop(w);
            partial.publish()?;
        }
        Ok(())
    }
}
