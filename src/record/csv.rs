//! A CSV time series of a run's samples: one row per sample, written atomically. A team's
//! file has a column pair per target (`target_k_x`, `target_k_y`) and per shepherd
//! (`shepherd_j_x`, `shepherd_j_y`, with its mode `shepherd_j_mode` in place of the one
//! `mode`); a one-shepherd, one-target run keeps its columns (docs/guide/recordings.md).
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
    /// The row being written (its lists refilled per sample).
    row: Row,
    line: String,
    /// Every sheep's position as well (`output.csv_sheep`).
    sheep: bool,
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
    /// Each shepherd's mode.
    modes: Vec<Mode>,
    step: u64,
    /// Each target's position.
    targets: Vec<[f64; 2]>,
    /// Each shepherd's.
    shepherds: Vec<[f64; 2]>,
    v: f64,
    target_distance: f64,
    tracking_error: f64,
    min_pair_distance: f64,
    shepherd_speed: f64,
    sliding_margin: Option<f64>,
    step_size: f64,
    rhs_evals: u64,
    /// Every sheep's position, when the file holds them.
    sheep: Vec<[f64; 2]>,
}

impl Row {
    fn empty() -> Self {
        Row {
            t: 0.0,
            kind: SampleKind::Grid,
            modes: Vec::new(),
            step: 0,
            targets: Vec::new(),
            shepherds: Vec::new(),
            v: 0.0,
            target_distance: 0.0,
            tracking_error: 0.0,
            min_pair_distance: 0.0,
            shepherd_speed: 0.0,
            sliding_margin: None,
            step_size: 0.0,
            rhs_evals: 0,
            sheep: Vec::new(),
        }
    }
}

fn mode_name(m: Mode) -> Field {
    Field::from(match m {
        Mode::Raw => "raw",
        Mode::Sliding => "sliding",
    })
}

/// The file's columns for `m` shepherds and `k` targets (docs/guide/recordings.md lists them):
/// one's, as a one-shepherd run always had them, or a team's.
fn table(m: usize, k: usize, sheep: Option<usize>) -> Table<'static, Row> {
    let mut t = Table::new()
        .column("t", |r: &Row| Field::Num(r.t))
        .column("kind", |r: &Row| {
            Field::from(match r.kind {
                SampleKind::Grid => "grid",
                SampleKind::Event => "event",
            })
        });
    if m == 1 && k == 1 {
        t = t
            .column("mode", |r: &Row| mode_name(r.modes[0]))
            .column("step", |r: &Row| Field::Int(r.step))
            .column("target_x", |r: &Row| Field::Num(r.targets[0][0]))
            .column("target_y", |r: &Row| Field::Num(r.targets[0][1]))
            .column("shepherd_x", |r: &Row| Field::Num(r.shepherds[0][0]))
            .column("shepherd_y", |r: &Row| Field::Num(r.shepherds[0][1]));
    } else {
        t = t.column("step", |r: &Row| Field::Int(r.step));
        for i in 0..k {
            t = t
                .column(format!("target_{i}_x"), move |r: &Row| {
                    Field::Num(r.targets[i][0])
                })
                .column(format!("target_{i}_y"), move |r: &Row| {
                    Field::Num(r.targets[i][1])
                });
        }
        for j in 0..m {
            t = t
                .column(format!("shepherd_{j}_x"), move |r: &Row| {
                    Field::Num(r.shepherds[j][0])
                })
                .column(format!("shepherd_{j}_y"), move |r: &Row| {
                    Field::Num(r.shepherds[j][1])
                })
                .column(format!("shepherd_{j}_mode"), move |r: &Row| {
                    mode_name(r.modes[j])
                });
        }
    }
    let t = t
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
        .column("step_size", |r: &Row| Field::Num(r.step_size));
    let mut t = t.column("rhs_evals", |r: &Row| Field::Int(r.rhs_evals));
    // Every sheep last, where asked for (`output.csv_sheep`).
    for i in 0..sheep.unwrap_or(0) {
        t = t
            .column(format!("sheep_{i}_x"), move |r: &Row| {
                Field::Num(r.sheep[i][0])
            })
            .column(format!("sheep_{i}_y"), move |r: &Row| {
                Field::Num(r.sheep[i][1])
            });
    }
    t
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
            table: table(1, 1, None),
            row: Row::empty(),
            line: String::new(),
            sheep: false,
        }
    }

    /// A recorder for a partial file already claimed (see [`super::recorders`]).
    pub fn claimed(partial: Partial, file: File) -> Self {
        CsvRecorder {
            path: partial.path().to_path_buf(),
            claimed: Some((partial, file)),
            out: None,
            table: table(1, 1, None),
            row: Row::empty(),
            line: String::new(),
            sheep: false,
        }
    }

    /// The file holds every sheep's position too (`sheep_i_x`, `sheep_i_y`, last).
    pub fn with_sheep(mut self, sheep: bool) -> Self {
        self.sheep = sheep;
        self
    }

    /// Where the finished file goes.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Observer for CsvRecorder {
    fn begin(&mut self, meta: &RunMeta) -> Result<(), ObserveError> {
        self.table = table(
            meta.n_shepherds,
            meta.targets.len(),
            self.sheep.then_some(meta.n_sheep),
        );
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
        let r = &mut self.row;
        r.t = s.t;
        r.kind = s.kind;
        r.modes.clear();
        r.modes.extend_from_slice(s.modes);
        r.step = s.step;
        r.targets.clear();
        r.targets
            .extend(s.targets.iter().map(|t| s.layout.sheep(s.state, t.index)));
        r.shepherds.clear();
        r.shepherds
            .extend((0..s.layout.m).map(|j| s.layout.shepherd_at(s.state, j)));
        if self.sheep {
            r.sheep.clear();
            r.sheep
                .extend((0..s.layout.n).map(|i| s.layout.sheep(s.state, i)));
        }
        r.v = s.v;
        r.target_distance = s.target_distance;
        r.tracking_error = s.tracking_error;
        r.min_pair_distance = s.min_pair_distance;
        // The fastest shepherd's speed (the one's, with one).
        r.shepherd_speed = s
            .shepherd_velocities
            .iter()
            .map(|u| u[0].hypot(u[1]))
            .fold(f64::NEG_INFINITY, f64::max);
        r.sliding_margin = s.sliding_margin;
        r.step_size = s.step_size;
        r.rhs_evals = s.rhs_evals;
        self.line.clear();
        self.table.write_row(&self.row, &mut self.line);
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

/// A run's CSV read back ([`super::read_run`]): its samples as the run gave them (the file
/// writes every float in its shortest exact form, so they are the same bits), its targets'
/// and shepherds' positions, and every sheep where it holds them (`output.csv_sheep`). The
/// columns are this module's (`table`); a file without them is refused, naming what is
/// missing.
pub fn read_csv(path: &Path) -> Result<super::Recorded, crate::error::ConfigError> {
    use crate::error::ConfigError;
    let bad = |why: String| {
        ConfigError::new(format!(
            "{}: not a shepherd run's CSV ({why})",
            path.display()
        ))
    };
    let bytes = std::fs::read(path)
        .map_err(|e| ConfigError::new(format!("cannot read {}: {e}", path.display())))?;
    let text = String::from_utf8(bytes).map_err(|_| bad("not text".into()))?;
    let v = super::Values::from_csv(&text).ok_or_else(|| bad("empty".into()))?;
    let at = |c: &str| v.columns.iter().position(|n| n == c);
    let need = [
        "t",
        "V",
        "target_distance",
        "tracking_error",
        "min_pair_distance",
        "step",
        "rhs_evals",
    ];
    let missing: Vec<&str> = need.iter().copied().filter(|c| at(c).is_none()).collect();
    if !missing.is_empty() {
        return Err(bad(format!("no column {}", missing.join(", "))));
    }
    let num = |row: &[Field], c: usize| match &row[c] {
        Field::Num(x) | Field::Sci(x) => *x,
        _ => f64::NAN,
    };
    let column = |c: &str| -> Vec<f64> {
        let i = at(c).expect("checked above");
        v.rows.iter().map(|r| num(r, i)).collect()
    };
    // (x, y) column pairs of `prefix`: `prefix_0_x`, … (a team's), else `prefix_x` (one's).
    let pairs = |prefix: &str| -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        while let (Some(x), Some(y)) = (
            at(&format!("{prefix}_{}_x", out.len())),
            at(&format!("{prefix}_{}_y", out.len())),
        ) {
            out.push((x, y));
        }
        if out.is_empty() && prefix != "sheep" {
            if let (Some(x), Some(y)) = (at(&format!("{prefix}_x")), at(&format!("{prefix}_y"))) {
                out.push((x, y));
            }
        }
        out
    };
    let positions = |cols: &[(usize, usize)]| -> Vec<Vec<[f64; 2]>> {
        if cols.is_empty() {
            return Vec::new();
        }
        v.rows
            .iter()
            .map(|r| cols.iter().map(|&(x, y)| [num(r, x), num(r, y)]).collect())
            .collect()
    };
    let mode = at("mode").or_else(|| at("shepherd_0_mode"));
    let count = |c: &str| column(c).into_iter().map(|x| x as u64).collect();
    Ok(super::Recorded {
        t: column("t"),
        v: column("V"),
        target_distance: column("target_distance"),
        tracking_error: column("tracking_error"),
        min_pair_distance: column("min_pair_distance"),
        steps: count("step"),
        rhs_evals: count("rhs_evals"),
        sliding: v
            .rows
            .iter()
            .map(|r| mode.is_some_and(|i| matches!(&r[i], Field::Text(t) if t == "sliding")))
            .collect(),
        sheep: positions(&pairs("sheep")),
        targets: positions(&pairs("target")),
        shepherds: positions(&pairs("shepherd")),
        ..super::Recorded::default()
    })
}
