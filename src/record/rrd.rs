//! A run as a Rerun recording (`.rrd` file and/or a live viewer), with a ready blueprint.
//!
//! Entity names are part of the interface (README, "Recordings"). Everything lives under an
//! optional prefix so that several runs can share one recording (`runs/<label>/…`, as
//! `shepherd compare` does).
//!
//! Samples are buffered as columns and sent with `send_columns`, on a bounded interval of
//! wall time and at the end; each send is followed by a flush, so a killed run leaves a file
//! readable up to the last flush. Timelines are `sim_time` (duration) and `step` (sequence);
//! the wall-clock `log_time` timeline and the start-time property are off, so identical runs
//! give identical content.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rerun::blueprint::{
    Blueprint, Horizontal, Spatial2DView, TextDocumentView, TextLogView, TimeSeriesView, Vertical,
};
use rerun::components::TextLogLevel;
use rerun::external::re_log_encoding::FileSink;
use rerun::sink::GrpcSink;
use rerun::{
    Color, LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines,
    TextDocument, TextLog, TimeColumn,
};

use super::partial::Partial;
use crate::error::FileError;
use crate::observe::{Event, ObserveError, Observer, RunMeta, Sample, Summary};

/// Red target, blue shepherd, grey others, as in the paper's Fig. 1.
pub const TARGET_COLOR: [u8; 3] = [214, 39, 40];
/// Shepherd colour.
pub const SHEPHERD_COLOR: [u8; 3] = [31, 119, 180];
/// Colour of the other sheep.
pub const SHEEP_COLOR: [u8; 3] = [150, 150, 150];
const GOAL_COLOR: [u8; 3] = [44, 160, 44];

/// Samples per trail segment of the target and shepherd (re-sent while they grow).
const LEAD_SEGMENT: usize = 64;
/// Samples per trail segment of the other sheep (sent once, when complete).
const OTHERS_SEGMENT: usize = 16;

/// The scalar series, in the order they are buffered.
const SERIES: [&str; 7] = [
    "metrics/V",
    "metrics/min_pair_distance",
    "metrics/target_distance",
    "metrics/tracking_error",
    "metrics/shepherd_speed",
    "solver/step_size",
    "solver/rhs_evals",
];

/// Where a recording goes.
#[derive(Debug, Clone, Default)]
pub struct RrdSink {
    /// `.rrd` file to write.
    pub file: Option<PathBuf>,
    /// gRPC URL of a running viewer, e.g. `rerun+http://127.0.0.1:9876/proxy`.
    pub viewer: Option<String>,
}

/// Opens a recording stream shared by one or more [`RrdRecorder`]s.
///
/// `blueprint` is the layout the file opens with; see [`run_blueprint`] and
/// [`overlay_blueprint`].
pub fn open_stream(
    sink: &RrdSink,
    recording_name: &str,
    recording_id: &str,
    blueprint: Blueprint,
) -> Result<RecordingStream, ObserveError> {
    let err = |e: &dyn std::fmt::Display| {
        ObserveError::Recording(format!("cannot open the recording: {e}"))
    };
    let builder = RecordingStreamBuilder::new("shepherd")
        .recording_id(recording_id)
        .recording_name(recording_name)
        .send_properties(false)
        .with_blueprint(blueprint);
    let grpc = |url: &str| -> Result<GrpcSink, ObserveError> {
        let uri = url
            .parse()
            .map_err(|e| ObserveError::Recording(format!("bad viewer URL {url:?}: {e}")))?;
        Ok(GrpcSink::new(uri))
    };
    let file = |p: &Path| {
        FileSink::new(p)
            .map_err(|e| ObserveError::Recording(format!("cannot write {}: {e}", p.display())))
    };
    let rec = match (&sink.file, &sink.viewer) {
        (Some(p), None) => builder.set_sinks((file(p)?,)),
        (None, Some(url)) => builder.set_sinks((grpc(url)?,)),
        (Some(p), Some(url)) => builder.set_sinks((file(p)?, grpc(url)?)),
        (None, None) => builder.buffered(),
    }
    .map_err(|e| err(&e))?;
    rec.set_log_time_enabled(false);
    rec.set_log_tick_enabled(false);
    rec.send_recording_name(recording_name)
        .map_err(|e| err(&e))?;
    Ok(rec)
}

/// The layout of a single run: the world on the left; V, distances and the event log on the
/// right.
pub fn run_blueprint() -> Blueprint {
    Blueprint::new(
        Horizontal::new([
            Spatial2DView::new("world").with_origin("/world").into(),
            Vertical::new([
                TimeSeriesView::new("Lyapunov V")
                    .with_contents(["/metrics/V"])
                    .into(),
                TimeSeriesView::new("distances")
                    .with_contents([
                        "/metrics/min_pair_distance",
                        "/metrics/target_distance",
                        "/metrics/tracking_error",
                    ])
                    .into(),
                TextLogView::new("events").with_origin("/events").into(),
                TextDocumentView::new("experiment")
                    .with_origin("/experiment")
                    .into(),
            ])
            .with_row_shares([1.0, 1.0, 1.0, 0.6])
            .into(),
        ])
        .with_column_shares([1.2, 1.0]),
    )
    .with_auto_views(false)
}

/// The layout of several runs under `runs/<label>/`: all worlds overlaid, V and |x_T| of every
/// run in one plot each.
pub fn overlay_blueprint() -> Blueprint {
    Blueprint::new(Horizontal::new([
        Spatial2DView::new("trajectories")
            .with_origin("/runs")
            .with_contents([
                "/runs/*/world/target/**",
                "/runs/*/world/shepherd/**",
                "/runs/*/world/trails/target/**",
                "/runs/*/world/trails/shepherd/**",
            ])
            .into(),
        Vertical::new([
            TimeSeriesView::new("V")
                .with_contents(["/runs/*/metrics/V"])
                .into(),
            TimeSeriesView::new("|x_T|")
                .with_contents(["/runs/*/metrics/target_distance"])
                .into(),
            TextLogView::new("events")
                .with_contents(["/runs/*/events"])
                .into(),
        ])
        .into(),
    ]))
    .with_auto_views(false)
}

/// One trail being built from consecutive samples.
#[derive(Default)]
struct Trail {
    segment: usize,
    points: Vec<[f32; 2]>,
}

impl Trail {
    /// Adds a point; returns true when the segment is full (the caller sends it and calls
    /// [`Trail::next_segment`]).
    fn push(&mut self, p: [f32; 2], len: usize) -> bool {
        self.points.push(p);
        self.points.len() > len
    }

    fn next_segment(&mut self) {
        let last = *self.points.last().expect("a full segment has points");
        self.points.clear();
        self.points.push(last);
        self.segment += 1;
    }
}

/// Buffered rows of one entity.
#[derive(Default)]
struct Rows<T> {
    times: Vec<f64>,
    steps: Vec<i64>,
    values: Vec<T>,
    lengths: Vec<usize>,
}

impl<T> Rows<T> {
    fn clear(&mut self) {
        self.times.clear();
        self.steps.clear();
        self.values.clear();
        self.lengths.clear();
    }
    fn indexes(&self) -> [TimeColumn; 2] {
        [
            TimeColumn::new_duration_secs("sim_time", self.times.iter().copied()),
            TimeColumn::new_sequence("step", self.steps.iter().copied()),
        ]
    }
}

/// Records samples and events of one run to a Rerun stream.
pub struct RrdRecorder {
    rec: RecordingStream,
    prefix: String,
    experiment_toml: String,
    owns_stream: bool,
    /// The `.rrd` file being written, published when the stream is closed.
    partial: Option<Partial>,
    flush_every: Duration,
    last_flush: Instant,
    n: usize,
    target: usize,
    stop_radius: f64,
    series: [Rows<f64>; SERIES.len()],
    sliding_margin: Rows<f64>,
    sheep: Rows<[f32; 2]>,
    target_pos: Rows<[f32; 2]>,
    shepherd_pos: Rows<[f32; 2]>,
    target_trail: Trail,
    shepherd_trail: Trail,
    target_trail_rows: Vec<(usize, Rows<[f32; 2]>)>,
    shepherd_trail_rows: Vec<(usize, Rows<[f32; 2]>)>,
    others: Vec<Trail>,
    samples: u64,
}

fn rr_err(e: impl std::fmt::Display) -> ObserveError {
    ObserveError::Recording(format!("Rerun recording failed: {e}"))
}

impl RrdRecorder {
    /// A recorder of one run on `rec`, under `prefix` ("" or e.g. "runs/rk4-1e-4/").
    /// `experiment_toml` is stored as the static document `experiment`.
    /// With `owns_stream`, `finish` flushes and closes the stream (writing the footer).
    pub fn new(
        rec: RecordingStream,
        prefix: impl Into<String>,
        experiment_toml: impl Into<String>,
        owns_stream: bool,
    ) -> Self {
        RrdRecorder {
            rec,
            prefix: prefix.into(),
            experiment_toml: experiment_toml.into(),
            owns_stream,
            partial: None,
            flush_every: Duration::from_secs(1),
            last_flush: Instant::now(),
            n: 0,
            target: 0,
            stop_radius: 0.0,
            series: Default::default(),
            sliding_margin: Rows::default(),
            sheep: Rows::default(),
            target_pos: Rows::default(),
            shepherd_pos: Rows::default(),
            target_trail: Trail::default(),
            shepherd_trail: Trail::default(),
            target_trail_rows: Vec::new(),
            shepherd_trail_rows: Vec::new(),
            others: Vec::new(),
            samples: 0,
        }
    }

    /// The stream writes this partial file: `finish` closes the stream (`owns_stream`),
    /// checks the file is complete and moves it to its final name.
    pub fn publishing(mut self, partial: Partial) -> Self {
        self.partial = Some(partial);
        self
    }

    /// Send buffered data at least this often (wall time). Default 1 s.
    pub fn with_flush_interval(mut self, every: Duration) -> Self {
        self.flush_every = every;
        self
    }

    fn path(&self, p: &str) -> String {
        format!("{}{p}", self.prefix)
    }

    fn log_static(&self, path: &str, what: &impl rerun::AsComponents) -> Result<(), ObserveError> {
        self.rec.log_static(self.path(path), what).map_err(rr_err)
    }

    fn send_points(&self, path: &str, rows: &Rows<[f32; 2]>) -> Result<(), ObserveError> {
        if rows.times.is_empty() {
            return Ok(());
        }
        let cols = Points2D::new(rows.values.iter().copied())
            .columns(rows.lengths.iter().copied())
            .map_err(rr_err)?;
        self.rec
            .send_columns(self.path(path), rows.indexes(), cols)
            .map_err(rr_err)
    }

    /// One strip per row (a lead trail as it grows), `rows.lengths` points each.
    fn send_strips(&self, path: &str, rows: &Rows<[f32; 2]>) -> Result<(), ObserveError> {
        let mut strips = Vec::with_capacity(rows.lengths.len());
        let mut at = 0;
        for &len in &rows.lengths {
            strips.push(rows.values[at..at + len].to_vec());
            at += len;
        }
        let cols = LineStrips2D::new(strips)
            .columns(std::iter::repeat_n(1, rows.times.len()))
            .map_err(rr_err)?;
        self.rec
            .send_columns(self.path(path), rows.indexes(), cols)
            .map_err(rr_err)
    }

    /// Sends everything buffered, then flushes the stream.
    fn send(&mut self) -> Result<(), ObserveError> {
        for (name, rows) in SERIES.iter().zip(&self.series) {
            if rows.times.is_empty() {
                continue;
            }
            let cols = Scalars::new(rows.values.iter().copied())
                .columns_of_unit_batches()
                .map_err(rr_err)?;
            self.rec
                .send_columns(self.path(name), rows.indexes(), cols)
                .map_err(rr_err)?;
        }
        if !self.sliding_margin.times.is_empty() {
            let rows = &self.sliding_margin;
            let cols = Scalars::new(rows.values.iter().copied())
                .columns_of_unit_batches()
                .map_err(rr_err)?;
            self.rec
                .send_columns(self.path("metrics/sliding_margin"), rows.indexes(), cols)
                .map_err(rr_err)?;
        }
        self.send_points("world/sheep", &self.sheep)?;
        self.send_points("world/target", &self.target_pos)?;
        self.send_points("world/shepherd", &self.shepherd_pos)?;
        for (who, rows) in [
            ("target", &self.target_trail_rows),
            ("shepherd", &self.shepherd_trail_rows),
        ] {
            for (seg, r) in rows {
                self.send_strips(&format!("world/trails/{who}/{seg:05}"), r)?;
            }
        }
        self.series.iter_mut().for_each(Rows::clear);
        self.sliding_margin.clear();
        self.sheep.clear();
        self.target_pos.clear();
        self.shepherd_pos.clear();
        self.target_trail_rows.clear();
        self.shepherd_trail_rows.clear();
        if let Err(e) = self.rec.flush_with_timeout(Duration::from_secs(10)) {
            return Err(match &self.partial {
                Some(p) => incomplete(p, &e.to_string()),
                None => rr_err(e),
            });
        }
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Colour and width of a trail segment entity, logged when the segment starts.
    fn style_segment(
        &self,
        path: &str,
        rgb: [u8; 3],
        radius: f32,
        draw_order: f32,
    ) -> Result<(), ObserveError> {
        self.log_static(
            path,
            &LineStrips2D::update_fields()
                .with_colors([Color::from_rgb(rgb[0], rgb[1], rgb[2])])
                .with_radii([radius])
                .with_draw_order(draw_order),
        )
    }

    fn send_others_segment(&mut self, t: f64, step: i64) -> Result<(), ObserveError> {
        let seg = self.others.first().map_or(0, |tr| tr.segment);
        let path = format!("world/trails/others/{seg:05}");
        self.style_segment(&path, SHEEP_COLOR, 0.015, 5.0)?;
        let strips: Vec<Vec<[f32; 2]>> = self.others.iter().map(|tr| tr.points.clone()).collect();
        let cols = LineStrips2D::new(strips)
            .columns([self.others.len()])
            .map_err(rr_err)?;
        self.rec
            .send_columns(
                self.path(&path),
                [
                    TimeColumn::new_duration_secs("sim_time", [t]),
                    TimeColumn::new_sequence("step", [step]),
                ],
                cols,
            )
            .map_err(rr_err)?;
        self.others.iter_mut().for_each(Trail::next_segment);
        Ok(())
    }
}

fn push_trail_row(rows: &mut Vec<(usize, Rows<[f32; 2]>)>, trail: &Trail, t: f64, step: i64) {
    if rows.last().is_none_or(|(s, _)| *s != trail.segment) {
        rows.push((trail.segment, Rows::default()));
    }
    let r = &mut rows.last_mut().expect("just pushed").1;
    r.times.push(t);
    r.steps.push(step);
    r.values.extend_from_slice(&trail.points);
    r.lengths.push(trail.points.len());
}

fn level(e: &Event) -> &'static str {
    match e.kind.severity() {
        4 => TextLogLevel::ERROR,
        3 => TextLogLevel::WARN,
        _ => TextLogLevel::INFO,
    }
}

impl Observer for RrdRecorder {
    fn begin(&mut self, meta: &RunMeta) -> Result<(), ObserveError> {
        self.n = meta.n_sheep;
        self.target = meta.target;
        self.stop_radius = meta.stop_radius;
        self.others = (0..self.n.saturating_sub(1))
            .map(|_| Trail::default())
            .collect();
        let toml = self.experiment_toml.clone();
        self.log_static(
            "experiment",
            &TextDocument::new(toml).with_media_type("text/plain"),
        )?;
        let props = format!(
            "name = {:?}\nseed = {}\ncontroller = {:?}\nshepherd_dynamics = {:?}\n\
             integrator = {:?}\nn_sheep = {}\nshepherd_version = {:?}\n",
            meta.name,
            meta.seed.map_or("none".to_string(), |s| s.to_string()),
            meta.controller,
            meta.shepherd_dynamics,
            meta.integrator,
            meta.n_sheep,
            env!("CARGO_PKG_VERSION"),
        );
        self.log_static("properties", &TextDocument::new(props))?;
        // The same as recording properties (the viewer's recording panel shows them).
        use rerun::components::Text;
        let seed = meta.seed.map_or("none".to_string(), |s| s.to_string());
        let n = meta.n_sheep.to_string();
        let values = rerun::AnyValues::default()
            .with_component::<Text>("name", [meta.name.as_str()])
            .with_component::<Text>("seed", [seed.as_str()])
            .with_component::<Text>("n_sheep", [n.as_str()])
            .with_component::<Text>("controller", [meta.controller.as_str()])
            .with_component::<Text>("integrator", [meta.integrator.as_str()])
            .with_component::<Text>("shepherd_dynamics", [meta.shepherd_dynamics.as_str()])
            .with_component::<Text>("shepherd_version", [env!("CARGO_PKG_VERSION")]);
        let property = match self.prefix.trim_matches('/') {
            "" => "shepherd".to_string(),
            p => format!("shepherd/{}", p.replace('/', "_")),
        };
        self.rec.send_property(property, &values).map_err(rr_err)?;
        let c = |rgb: [u8; 3]| Color::from_rgb(rgb[0], rgb[1], rgb[2]);
        self.log_static(
            "world/sheep",
            &Points2D::update_fields()
                .with_colors([c(SHEEP_COLOR)])
                .with_radii([0.12])
                .with_draw_order(10.0),
        )?;
        self.log_static(
            "world/target",
            &Points2D::update_fields()
                .with_colors([c(TARGET_COLOR)])
                .with_radii([0.2])
                .with_draw_order(30.0),
        )?;
        self.log_static(
            "world/shepherd",
            &Points2D::update_fields()
                .with_colors([c(SHEPHERD_COLOR)])
                .with_radii([0.2])
                .with_draw_order(30.0),
        )?;
        let circle: Vec<[f32; 2]> = (0..=64)
            .map(|k| {
                let a = k as f64 / 64.0 * std::f64::consts::TAU;
                [
                    (self.stop_radius * a.cos()) as f32,
                    (self.stop_radius * a.sin()) as f32,
                ]
            })
            .collect();
        self.log_static(
            "world/goal",
            &Points2D::new([[0.0f32, 0.0]])
                .with_colors([c(GOAL_COLOR)])
                .with_radii([0.08])
                .with_labels(["goal"]),
        )?;
        self.log_static(
            "world/goal",
            &LineStrips2D::new([circle]).with_colors([c(GOAL_COLOR)]),
        )?;
        for name in SERIES {
            let label = name.rsplit('/').next().unwrap_or(name);
            self.log_static(name, &SeriesLines::new().with_names([label]))?;
        }
        self.log_static(
            "metrics/sliding_margin",
            &SeriesLines::new().with_names(["sliding_margin"]),
        )?;
        self.last_flush = Instant::now();
        Ok(())
    }

    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        let (t, step) = (s.t, s.step as i64);
        let speed = (s.shepherd_velocity[0].hypot(s.shepherd_velocity[1])).abs();
        let values = [
            s.v,
            s.min_pair_distance,
            s.target_distance,
            s.tracking_error,
            speed,
            s.step_size,
            s.rhs_evals as f64,
        ];
        for (rows, v) in self.series.iter_mut().zip(values) {
            rows.times.push(t);
            rows.steps.push(step);
            rows.values.push(v);
        }
        if let Some(m) = s.sliding_margin {
            self.sliding_margin.times.push(t);
            self.sliding_margin.steps.push(step);
            self.sliding_margin.values.push(m);
        }
        let l = s.layout;
        let (xs, ys) = (l.xs(s.state), l.ys(s.state));
        let p = |i: usize| [xs[i] as f32, ys[i] as f32];
        self.sheep.times.push(t);
        self.sheep.steps.push(step);
        self.sheep.values.extend((0..self.n).map(p));
        self.sheep.lengths.push(self.n);
        let target = p(self.target);
        let sh = l.shepherd(s.state);
        let shepherd = [sh[0] as f32, sh[1] as f32];
        for (rows, q) in [
            (&mut self.target_pos, target),
            (&mut self.shepherd_pos, shepherd),
        ] {
            rows.times.push(t);
            rows.steps.push(step);
            rows.values.push(q);
            rows.lengths.push(1);
        }
        let mut new_segments = Vec::new();
        for (who, trail, rows, q) in [
            (
                "target",
                &mut self.target_trail,
                &mut self.target_trail_rows,
                target,
            ),
            (
                "shepherd",
                &mut self.shepherd_trail,
                &mut self.shepherd_trail_rows,
                shepherd,
            ),
        ] {
            if trail.points.is_empty() {
                new_segments.push((who, trail.segment));
            }
            let full = trail.push(q, LEAD_SEGMENT);
            push_trail_row(rows, trail, t, step);
            if full {
                trail.next_segment();
                new_segments.push((who, trail.segment));
                push_trail_row(rows, trail, t, step);
            }
        }
        for (who, seg) in new_segments {
            let rgb = if who == "target" {
                TARGET_COLOR
            } else {
                SHEPHERD_COLOR
            };
            self.style_segment(&format!("world/trails/{who}/{seg:05}"), rgb, 0.05, 20.0)?;
        }
        let mut full = false;
        for (k, i) in (0..self.n).filter(|&i| i != self.target).enumerate() {
            full |= self.others[k].push(p(i), OTHERS_SEGMENT);
        }
        if full {
            self.send_others_segment(t, step)?;
        }
        self.samples += 1;
        if self.last_flush.elapsed() >= self.flush_every {
            self.send()?;
        }
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), ObserveError> {
        let text = format!("[{}] t = {}: {}", e.kind.as_str(), e.t, e.message);
        let cols = TextLog::new(text)
            .with_level(level(e))
            .columns_of_unit_batches()
            .map_err(rr_err)?;
        let step = self.sheep.steps.last().copied().unwrap_or(0);
        self.rec
            .send_columns(
                self.path("events"),
                [
                    TimeColumn::new_duration_secs("sim_time", [e.t]),
                    TimeColumn::new_sequence("step", [step]),
                ],
                cols,
            )
            .map_err(rr_err)
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), ObserveError> {
        if self.others.first().is_some_and(|tr| tr.points.len() > 1) {
            let step = summary.steps_accepted as i64;
            self.send_others_segment(summary.t_end, step)?;
        }
        self.send()?;
        let json = serde_json::to_string_pretty(summary).map_err(rr_err)?;
        self.log_static(
            "summary",
            &TextDocument::new(json).with_media_type("text/plain"),
        )?;
        if self.owns_stream {
            match self.partial.take() {
                Some(p) => close(&self.rec, &p)?,
                None => {
                    self.rec
                        .flush_with_timeout(Duration::from_secs(30))
                        .map_err(rr_err)?;
                    // Dropping the sinks writes the footer.
                    self.rec.disconnect();
                }
            }
        }
        Ok(())
    }
}

/// Flushes and closes a stream that writes the partial file `p`, checks that the file ends
/// with Rerun's stream footer (the file sink's writer reports failures only to its log), and
/// moves it to its final name. A file that is not complete stays under its partial name.
pub fn close(rec: &RecordingStream, p: &Partial) -> Result<(), ObserveError> {
    let flushed = rec.flush_with_timeout(Duration::from_secs(30));
    // Dropping the sinks writes the footer.
    rec.disconnect();
    if let Err(e) = flushed {
        return Err(incomplete(p, &e.to_string()));
    }
    if !ends_with_footer(p.partial()) {
        return Err(incomplete(p, "its footer was not written"));
    }
    Ok(p.publish()?)
}

/// A complete `.rrd` stream ends with the stream footer: …, `RRF2`, `FOOT`, its entry count.
fn ends_with_footer(path: &Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    let mut tail = [0u8; 12];
    std::fs::File::open(path)
        .and_then(|mut f| {
            f.seek(SeekFrom::End(-12))?;
            f.read_exact(&mut tail)
        })
        .is_ok()
        && &tail[..8] == b"RRF2FOOT"
}

/// The error for a recording that could not be completed: a full disk if the file system says
/// so, else what the writer said.
fn incomplete(p: &Partial, why: &str) -> ObserveError {
    if disk_full(p.partial()) {
        FileError::new("write", p.path(), std::io::Error::from_raw_os_error(28)).into()
    } else {
        ObserveError::Recording(format!(
            "cannot write {}: {why} (the incomplete file is {})",
            p.path().display(),
            p.partial().display()
        ))
    }
}

/// Whether the file system holding `path` has (almost) no space left.
fn disk_full(path: &Path) -> bool {
    #[cfg(unix)]
    {
        let dir = path.parent().unwrap_or(Path::new("."));
        rustix::fs::statvfs(dir).is_ok_and(|s| s.f_bavail.saturating_mul(s.f_frsize) < 1 << 16)
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        false
    }
}
