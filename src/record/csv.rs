//! A CSV time series of a run's samples: one row per sample, written atomically.
//!
//! Rows go to a hidden `.partial` file that is moved into place at `finish` ([`Partial`]), so
//! a reader never sees a half-written file under the final name.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::partial::Partial;
use super::table::{Field, Table};
use crate::error::FileError;
use crate::observe::{ObserveError, Observer, RunMeta, Sample, SampleKind, Summary};

use crate::problem::Mode;

/// Writes `t, kind, mode, …` per sample to a CSV file.
pub struct CsvRecorder {
    path: PathBuf,
    claimed: Option<(Partial, File)>,
    out: Option<(Partial, BufWriter<File>)>,
    table: Table<'static, Row>,
    line: String,
}

impl std::fmt::Debug for CsvRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsvRecorder")
            .field("path", &self.path)
            .finish_non_exhaustive()
    }
}

/// One sample as a row of the file.
struct Row {
    t: f64,
    kind: SampleKind,
    mode: Mode,
    step: u64,
    target: [f64; 2],
    shepherd: [f64; 2],
    v: f64,
    target_distance: f64,
    tracking_error: f64,
    min_pair_distance: f64,
    shepherd_speed: f64,
    sliding_margin: Option<f64>,
    step_size: f64,
    rhs_evals: u64,
}

/// The file's columns (docs/guide/recordings.md lists them).
fn table() -> Table<'static, Row> {
    Table::new()
        .column("t", |r: &Row| Field::Num(r.t))
        .column("kind", |r: &Row| {
            Field::from(match r.kind {
                SampleKind::Grid => "grid",
                SampleKind::Event => "event",
            })
        })
        .column("mode", |r: &Row| {
            Field::from(match r.mode {
                Mode::Raw => "raw",
                Mode::Sliding => "sliding",
            })
        })
        .column("step", |r: &Row| Field::Int(r.step))
        .column("target_x", |r: &Row| Field::Num(r.target[0]))
        .column("target_y", |r: &Row| Field::Num(r.target[1]))
        .column("shepherd_x", |r: &Row| Field::Num(r.shepherd[0]))
        .column("shepherd_y", |r: &Row| Field::Num(r.shepherd[1]))
        .column("V", |r: &Row| Field::Num(r.v))
        .column("target_distance", |r: &Row| Field::Num(r.target_distance))
        .column("tracking_error", |r: &Row| Field::Num(r.tracking_error))
        .column("min_pair_distance", |r: &Row| {
            Field::Num(r.min_pair_distance)
        })
        .column("shepherd_speed", |r: &Row| Field::Num(r.shepherd_speed))
        .column("sliding_margin", |r: &Row| {
            Field::num_or_empty(r.sliding_margin)
        })
        .column("step_size", |r: &Row| Field::Num(r.step_size))
        .column("rhs_evals", |r: &Row| Field::Int(r.rhs_evals))
}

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
            table: table(),
            line: String::new(),
        }
    }

    /// A recorder for a partial file already claimed (see [`super::recorders`]).
    pub fn claimed(partial: Partial, file: File) -> Self {
        CsvRecorder {
            path: partial.path().to_path_buf(),
            claimed: Some((partial, file)),
            out: None,
            table: table(),
            line: String::new(),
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
        w.write_all(self.table.header().as_bytes())
            .map_err(|e| io(&self.path, e))?;
        self.out = Some((partial, w));
        Ok(())
    }

    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        let Some((_, w)) = self.out.as_mut() else {
            return Ok(());
        };
        let row = Row {
            t: s.t,
            kind: s.kind,
            mode: s.mode,
            step: s.step,
            target: s.layout.sheep(s.state, s.target),
            shepherd: s.layout.shepherd(s.state),
            v: s.v,
            target_distance: s.target_distance,
            tracking_error: s.tracking_error,
            min_pair_distance: s.min_pair_distance,
            shepherd_speed: s.shepherd_velocity[0].hypot(s.shepherd_velocity[1]),
            sliding_margin: s.sliding_margin,
            step_size: s.step_size,
            rhs_evals: s.rhs_evals,
        };
        self.line.clear();
        self.table.write_row(&row, &mut self.line);
        w.write_all(self.line.as_bytes())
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
