//! A run as a Rerun recording (`.rrd` file and/or a live viewer), with a ready blueprint.
//!
//! Entity names are part of the interface (docs/guide/recordings.md). Everything lives under an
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

use super::layout::{horizontal, tabs, vertical, view, Class, Layout};
use rerun::components::TextLogLevel;
use rerun::external::re_log_encoding::FileSink;
use rerun::sink::GrpcSink;
use rerun::{
    Color, LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines,
    TextDocument, TextLog, TimeColumn, Transform3D,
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

/// Opens a recording stream shared by one or more [`RrdRecorder`]s. Its layout is sent by the
/// recorders ([`run_layout`]) or by the study that shares it ([`overlay_layout`]).
pub fn open_stream(
    sink: &RrdSink,
    recording_name: &str,
    recording_id: &str,
) -> Result<RecordingStream, ObserveError> {
    let err = |e: &dyn std::fmt::Display| {
        ObserveError::Recording(format!("cannot open the recording: {e}"))
    };
    let builder = RecordingStreamBuilder::new("shepherd")
        .recording_id(recording_id)
        .recording_name(recording_name)
        .send_properties(false);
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

/// The region the agents covered, in field coordinates (+y up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Smallest x and y.
    pub min: [f64; 2],
    /// Largest x and y.
    pub max: [f64; 2],
}

impl Default for Bounds {
    /// The goal alone.
    fn default() -> Self {
        Bounds {
            min: [0.0, 0.0],
            max: [0.0, 0.0],
        }
    }
}

impl Bounds {
    /// Widens the bounds to include `p`.
    pub fn include(&mut self, p: [f64; 2]) {
        for (k, v) in p.into_iter().enumerate().filter(|(_, v)| v.is_finite()) {
            self.min[k] = self.min[k].min(v);
            self.max[k] = self.max[k].max(v);
        }
    }

    /// The union of two regions.
    pub fn union(mut self, other: Bounds) -> Bounds {
        self.include(other.min);
        self.include(other.max);
        self
    }

    /// A square around the region with a margin, in view coordinates (y flipped, as the field
    /// is shown with +y up): x and y ranges.
    pub fn view_ranges(&self) -> ([f64; 2], [f64; 2]) {
        let c = [
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
        ];
        let half = 0.5
            * (self.max[0] - self.min[0])
                .max(self.max[1] - self.min[1])
                .max(1.0)
            * 1.12;
        ([c[0] - half, c[0] + half], [-c[1] - half, -c[1] + half])
    }

    /// A grid step giving 5–12 lines across the region: 1, 2 or 5 times a power of ten.
    fn grid_step(&self) -> f64 {
        let span = (self.max[0] - self.min[0])
            .max(self.max[1] - self.min[1])
            .max(1.0)
            * 1.12;
        let raw = span / 8.0;
        let p = 10f64.powf(raw.log10().floor());
        [1.0, 2.0, 5.0, 10.0]
            .into_iter()
            .map(|m| m * p)
            .find(|s| span / s <= 12.0)
            .unwrap_or(10.0 * p)
    }
}

/// The layout of one run: the field with whole paths on the left; on the right the last
/// five seconds of every agent (a window that follows the time cursor), V, the distances, and
/// the event log with the experiment and the summary in tabs. Opens framed to `bounds`.
pub fn run_layout(id: &str, bounds: &Bounds) -> Layout {
    let (x, y) = bounds.view_ranges();
    let recent = view(
        Class::Spatial2D,
        "last 5 s",
        "/world",
        &[
            "+ /world/field",
            "+ /world/field/sheep",
            "+ /world/field/target",
            "+ /world/field/shepherd",
            "+ /world/field/goal",
            "+ /world/field/grid/**",
        ],
    )
    .bounds(x, y)
    .window(5.0);
    Layout {
        id: id.to_string(),
        root: horizontal(vec![
            (
                view(Class::Spatial2D, "world", "/world", &["+ /world/**"])
                    .bounds(x, y)
                    .node(),
                1.25,
            ),
            (
                vertical(vec![
                    (recent.node(), 1.3),
                    (
                        view(Class::TimeSeries, "Lyapunov V", "/", &["+ /metrics/V"]).node(),
                        0.8,
                    ),
                    (
                        view(
                            Class::TimeSeries,
                            "distances",
                            "/",
                            &[
                                "+ /metrics/min_pair_distance",
                                "+ /metrics/target_distance",
                                "+ /metrics/tracking_error",
                            ],
                        )
                        .node(),
                        0.8,
                    ),
                    (
                        tabs(vec![
                            view(Class::TextLog, "events", "/events", &["+ /events"]).node(),
                            view(
                                Class::TextDocument,
                                "experiment",
                                "/experiment",
                                &["+ /experiment"],
                            )
                            .node(),
                            view(Class::TextDocument, "summary", "/summary", &["+ /summary"])
                                .node(),
                        ]),
                        0.9,
                    ),
                ]),
                1.0,
            ),
        ]),
    }
}

/// The layout of several runs under `runs/<label>/` (a comparison): the targets' and
/// shepherds' paths of every run overlaid on the first run's field, V and |x_T| of every run,
/// and their events. Each run's entities are named, so the views show exactly the runs.
pub fn overlay_layout(id: &str, labels: &[String], bounds: &Bounds) -> Layout {
    let (x, y) = bounds.view_ranges();
    let per_run = |parts: &[&str]| -> Vec<String> {
        labels
            .iter()
            .flat_map(|l| parts.iter().map(move |p| format!("+ /runs/{l}/{p}")))
            .collect()
    };
    let mut world = per_run(&[
        "world/field",
        "world/field/target",
        "world/field/shepherd",
        "world/field/trails/target/**",
        "world/field/trails/shepherd/**",
    ]);
    if let Some(first) = labels.first() {
        world.push(format!("+ /runs/{first}/world/field/goal"));
        world.push(format!("+ /runs/{first}/world/field/grid/**"));
    }
    let refs = |v: &[String]| {
        v.iter()
            .map(String::as_str)
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    let as_view = |class, name: &str, contents: Vec<String>| {
        let c: Vec<&str> = contents.iter().map(String::as_str).collect();
        view(class, name, "/runs", &c)
    };
    Layout {
        id: id.to_string(),
        root: horizontal(vec![
            (
                as_view(Class::Spatial2D, "trajectories", refs(&world))
                    .bounds(x, y)
                    .node(),
                1.2,
            ),
            (
                vertical(vec![
                    (
                        as_view(Class::TimeSeries, "V", per_run(&["metrics/V"])).node(),
                        1.0,
                    ),
                    (
                        as_view(
                            Class::TimeSeries,
                            "|x_T|",
                            per_run(&["metrics/target_distance"]),
                        )
                        .node(),
                        1.0,
                    ),
                    (
                        as_view(Class::TextLog, "events", per_run(&["events"])).node(),
                        0.8,
                    ),
                ]),
                1.0,
            ),
        ]),
    }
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
    /// Send the layout of one run (identified by this id) at the first sample and, framed to
    /// the whole run, at the end.
    layout: Option<String>,
    /// In a comparison: the run's label (series names) and colour (paths, series).
    overlay: Option<(String, [u8; 3])>,
    /// What the agents covered so far.
    bounds: Bounds,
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
    /// The step of the last sample: an event's place on the `step` timeline (kept apart from
    /// the buffered rows, which a flush empties).
    last_step: i64,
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
            layout: None,
            overlay: None,
            bounds: Bounds::default(),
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
            last_step: 0,
        }
    }

    /// The stream writes this partial file: `finish` closes the stream (`owns_stream`),
    /// checks the file is complete and moves it to its final name.
    pub fn publishing(mut self, partial: Partial) -> Self {
        self.partial = Some(partial);
        self
    }

    /// Sends the layout of one run ([`run_layout`], identified by `id`), framed to the field.
    pub fn with_run_layout(mut self, id: impl Into<String>) -> Self {
        self.layout = Some(id.into());
        self
    }

    /// One run of several on a shared stream: its series are named `label`, its target and
    /// shepherd drawn in `color`.
    pub fn in_overlay(mut self, label: impl Into<String>, color: [u8; 3]) -> Self {
        self.overlay = Some((label.into(), color));
        self
    }

    /// What the agents have covered so far.
    pub fn bounds(&self) -> Bounds {
        self.bounds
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
        self.send_points("world/field/sheep", &self.sheep)?;
        self.send_points("world/field/target", &self.target_pos)?;
        self.send_points("world/field/shepherd", &self.shepherd_pos)?;
        for (who, rows) in [
            ("target", &self.target_trail_rows),
            ("shepherd", &self.shepherd_trail_rows),
        ] {
            for (seg, r) in rows {
                self.send_strips(&format!("world/field/trails/{who}/{seg:05}"), r)?;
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

    /// Colours of the target and the shepherd: red and blue, or the run's colour in a
    /// comparison (the target's a little darker).
    fn lead_colors(&self) -> ([u8; 3], [u8; 3]) {
        match &self.overlay {
            Some((_, rgb)) => (rgb.map(|v| (u16::from(v) * 3 / 4) as u8), *rgb),
            None => (TARGET_COLOR, SHEPHERD_COLOR),
        }
    }

    /// A light grid over the region covered so far, with its coordinates written along the
    /// bottom and left edges (static: drawn again, the newer one replaces it).
    fn draw_grid(&self) -> Result<(), ObserveError> {
        let step = self.bounds.grid_step();
        let (xr, yr) = self.bounds.view_ranges();
        // View y is field −y.
        let (x0, x1) = ((xr[0] / step).floor() * step, (xr[1] / step).ceil() * step);
        let (y0, y1) = (
            (-yr[1] / step).floor() * step,
            (-yr[0] / step).ceil() * step,
        );
        let ticks = |a: f64, b: f64| {
            let n = ((b - a) / step).round() as i64;
            (0..=n).map(move |k| a + k as f64 * step)
        };
        let mut lines: Vec<Vec<[f32; 2]>> = Vec::new();
        let (mut points, mut labels) = (Vec::new(), Vec::new());
        let label = |v: f64| {
            let r = (v / step).round() * step;
            if step >= 1.0 {
                format!("{r:.0}")
            } else {
                format!("{r}")
            }
        };
        // The labels sit on the first grid lines inside the framed region (bottom and left),
        // where the view does not clip them.
        let above = ((-yr[1] / step).ceil() * step + 0.2 * step) as f32;
        let inside = ((xr[0] / step).ceil() * step + 0.2 * step) as f32;
        for x in ticks(x0, x1) {
            lines.push(vec![[x as f32, y0 as f32], [x as f32, y1 as f32]]);
            points.push([x as f32, above]);
            labels.push(label(x));
        }
        for y in ticks(y0, y1) {
            lines.push(vec![[x0 as f32, y as f32], [x1 as f32, y as f32]]);
            points.push([inside, y as f32]);
            labels.push(label(y));
        }
        let grey = Color::from_rgb(225, 225, 225);
        self.log_static(
            "world/field/grid/lines",
            &LineStrips2D::new(lines)
                .with_colors([grey])
                .with_radii([0.01])
                .with_draw_order(0.0),
        )?;
        self.log_static(
            "world/field/grid/labels",
            &Points2D::new(points)
                .with_labels(labels)
                .with_show_labels(true)
                .with_colors([Color::from_rgb(160, 160, 160)])
                .with_radii([0.02])
                .with_draw_order(1.0),
        )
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
        let path = format!("world/field/trails/others/{seg:05}");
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
            "world/field/sheep",
            &Points2D::update_fields()
                .with_colors([c(SHEEP_COLOR)])
                .with_radii([0.12])
                .with_draw_order(10.0),
        )?;
        // The field is drawn with +y up, as in the paper's figures: 2D views put +y down, so
        // everything below `world/field` is mirrored (logged coordinates stay as they are).
        self.log_static("world/field", &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
        let (target_rgb, shepherd_rgb) = self.lead_colors();
        let mut target = Points2D::update_fields()
            .with_colors([c(target_rgb)])
            .with_radii([0.2])
            .with_draw_order(30.0);
        if let Some((label, _)) = &self.overlay {
            target = target.with_labels([label.as_str()]).with_show_labels(true);
        }
        self.log_static("world/field/target", &target)?;
        self.log_static(
            "world/field/shepherd",
            &Points2D::update_fields()
                .with_colors([c(shepherd_rgb)])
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
            "world/field/goal",
            &Points2D::new([[0.0f32, 0.0]])
                .with_colors([c(GOAL_COLOR)])
                .with_radii([0.08])
                .with_labels(["goal"]),
        )?;
        self.log_static(
            "world/field/goal",
            &LineStrips2D::new([circle]).with_colors([c(GOAL_COLOR)]),
        )?;
        for name in SERIES {
            let short = name.rsplit('/').next().unwrap_or(name);
            let series = match &self.overlay {
                // A comparison's plots show every run: the legend names the run.
                Some((label, rgb)) => SeriesLines::new()
                    .with_names([label.as_str()])
                    .with_colors([c(*rgb)]),
                None => SeriesLines::new().with_names([short]),
            };
            self.log_static(name, &series)?;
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
        self.last_step = step;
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
        for i in 0..self.n {
            self.bounds.include([xs[i], ys[i]]);
        }
        self.bounds.include(l.shepherd(s.state));
        if self.samples == 0 {
            // The viewer opens framed to where the run starts, the grid around it.
            self.draw_grid()?;
            if let Some(id) = &self.layout {
                run_layout(id, &self.bounds).send(&self.rec)?;
            }
        }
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
            let (target_rgb, shepherd_rgb) = self.lead_colors();
            let rgb = if who == "target" {
                target_rgb
            } else {
                shepherd_rgb
            };
            self.style_segment(
                &format!("world/field/trails/{who}/{seg:05}"),
                rgb,
                0.05,
                20.0,
            )?;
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
        let step = self.last_step;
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
            let step = summary.stats.steps_accepted as i64;
            self.send_others_segment(summary.t_end, step)?;
        }
        self.send()?;
        // Wall time is left out, so that identical runs record identical files; the printed
        // and JSON summaries have it.
        let mut doc = serde_json::to_value(summary).map_err(rr_err)?;
        if let Some(o) = doc.as_object_mut() {
            o.remove("wall_s");
        }
        let json = serde_json::to_string_pretty(&doc).map_err(rr_err)?;
        self.log_static(
            "summary",
            &TextDocument::new(json).with_media_type("text/plain"),
        )?;
        // Framed to the whole run, with the grid under all of it.
        self.draw_grid()?;
        if let Some(id) = &self.layout {
            run_layout(id, &self.bounds).send(&self.rec)?;
        }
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

/// Flushes and closes a stream that writes the partial file `p`, then writes the final file
/// from it (`rrd_file::rewrite`: merged chunks, identifiers numbered so that identical
/// runs give identical bytes, a footer) and publishes it. A stream that cannot be completed
/// stays under its partial name.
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
    let (out, file) = p.create_finishing()?;
    match super::rrd_file::rewrite(p.partial(), file, p.path(), false) {
        Ok(_) => {
            out.publish()?;
            p.discard();
            Ok(())
        }
        Err(e) => {
            out.discard();
            Err(match e {
                crate::Error::File(f) if disk_full(p.partial()) => {
                    FileError::new("write", f.path, std::io::Error::from_raw_os_error(28)).into()
                }
                other => ObserveError::Recording(other.to_string()),
            })
        }
    }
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
