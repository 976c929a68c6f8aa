//! A run as a Rerun recording (`.rrd` file and/or a live viewer), with a ready blueprint.
//!
//! Entity names are part of the interface (docs/guide/recordings.md). Everything lives under an
//! optional prefix so that several runs can share one recording (`runs/<label>/…`, as
//! `shepherd compare` does).
//!
//! The run is buffered in a [`scene::Scene`] (plain rows per entity) and sent as columns with
//! `send_columns`, on a bounded interval of wall time and at the end; each send is followed by
//! a flush, so a killed run leaves a file readable up to the last flush. Timelines are
//! `sim_time` (duration) and `step` (sequence); the wall-clock `log_time` timeline and the
//! start-time property are off, and nothing recorded depends on when a flush happened, so
//! identical runs give identical content.

mod scene;
mod views;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rerun::components::TextLogLevel;
use rerun::external::re_log_encoding::FileSink;
use rerun::sink::GrpcSink;
use rerun::{
    Color, LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder, Scalars, SeriesLines,
    TextDocument, TextLog, TimeColumn, Transform3D,
};

pub use self::scene::lead_names;
pub use self::scene::Bounds;
use self::scene::{Rows, Scene, SERIES};
pub use self::views::{overlay_layout, run_layout};
use super::partial::Partial;
use crate::error::FileError;
use crate::observe::{Event, ObserveError, Observer, RunMeta, Sample, Summary};
use crate::style::{self, Rgb};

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

/// What a recorder does with its stream.
enum Stream {
    /// The run's own recording: the recorder stores the experiment, and at the end closes the
    /// stream (and publishes its file, if it writes one).
    Own { experiment_toml: String },
    /// One run of several on a stream the caller owns and closes (a comparison).
    Shared,
}

/// Records samples and events of one run to a Rerun stream.
pub struct RrdRecorder {
    rec: RecordingStream,
    prefix: String,
    stream: Stream,
    /// The `.rrd` file being written (by a stream the recorder owns), published at the end.
    partial: Option<Partial>,
    /// Send the layout of one run (identified by this id) at the first sample and, framed to
    /// the whole run, at the end.
    layout: Option<String>,
    /// In a comparison: the run's label (series names) and colour (paths, series).
    overlay: Option<(String, Rgb)>,
    flush_every: Duration,
    last_flush: Instant,
    scene: Scene,
    /// The targets' and shepherds' entity names ([`lead_names`]).
    leads: Vec<String>,
    /// A team's agents are labelled on entities of their own (`world/field/labels/<lead>`, at
    /// the agents' positions), so that the "last 5 s" view, which shows every position of its
    /// window, draws the agents without a label at each.
    labels: bool,
}

/// Where a team's lead `who` is labelled (module doc of [`RrdRecorder::labels`]).
fn label_path(who: &str) -> String {
    format!("world/field/labels/{who}")
}

fn rr_err(e: impl std::fmt::Display) -> ObserveError {
    ObserveError::Recording(format!("Rerun recording failed: {e}"))
}

fn color(rgb: Rgb) -> Color {
    Color::from_rgb(rgb[0], rgb[1], rgb[2])
}

fn indexes<T>(rows: &Rows<T>) -> [TimeColumn; 2] {
    [
        TimeColumn::new_duration_secs("sim_time", rows.times.iter().copied()),
        TimeColumn::new_sequence("step", rows.steps.iter().copied()),
    ]
}

impl RrdRecorder {
    /// A recorder of one run on its own stream `rec` (see [`open_stream`]): it stores
    /// `experiment_toml` as the static document `experiment`, and `finish` flushes and closes
    /// the stream (writing the footer).
    pub fn new(rec: RecordingStream, experiment_toml: impl Into<String>) -> Self {
        Self::with_stream(
            rec,
            String::new(),
            Stream::Own {
                experiment_toml: experiment_toml.into(),
            },
        )
    }

    /// A recorder of one run of several on the stream `rec`, under `prefix` (e.g.
    /// `runs/rk4-1e-4/`); the caller stores the experiment, sends the layout and closes the
    /// stream.
    pub fn on_shared(rec: RecordingStream, prefix: impl Into<String>) -> Self {
        Self::with_stream(rec, prefix.into(), Stream::Shared)
    }

    fn with_stream(rec: RecordingStream, prefix: String, stream: Stream) -> Self {
        RrdRecorder {
            rec,
            prefix,
            stream,
            partial: None,
            layout: None,
            overlay: None,
            flush_every: Duration::from_secs(1),
            last_flush: Instant::now(),
            scene: Scene::default(),
            leads: lead_names(1, 1),
            labels: false,
        }
    }

    /// The stream writes this partial file: `finish` closes the stream, checks the file is
    /// complete and moves it to its final name (a recorder made with [`RrdRecorder::new`]; a
    /// shared stream's file is its owner's to publish, with [`close`]).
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
    pub fn in_overlay(mut self, label: impl Into<String>, color: Rgb) -> Self {
        self.overlay = Some((label.into(), color));
        self
    }

    /// What the agents have covered so far.
    pub fn bounds(&self) -> Bounds {
        self.scene.bounds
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
        if rows.is_empty() {
            return Ok(());
        }
        let cols = Points2D::new(rows.values.iter().copied())
            .columns(rows.lengths.iter().copied())
            .map_err(rr_err)?;
        self.rec
            .send_columns(self.path(path), indexes(rows), cols)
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
            .send_columns(self.path(path), indexes(rows), cols)
            .map_err(rr_err)
    }

    fn send_scalars(&self, path: &str, rows: &Rows<f64>) -> Result<(), ObserveError> {
        if rows.is_empty() {
            return Ok(());
        }
        let cols = Scalars::new(rows.values.iter().copied())
            .columns_of_unit_batches()
            .map_err(rr_err)?;
        self.rec
            .send_columns(self.path(path), indexes(rows), cols)
            .map_err(rr_err)
    }

    /// Sends everything buffered, then flushes the stream.
    fn send(&mut self) -> Result<(), ObserveError> {
        let scene = &self.scene;
        for (name, rows) in SERIES.iter().zip(&scene.series) {
            self.send_scalars(name, rows)?;
        }
        self.send_scalars("metrics/sliding_margin", &scene.sliding_margin)?;
        self.send_points("world/field/sheep", &scene.sheep)?;
        for (who, lead) in self.leads.iter().zip(&scene.leads) {
            self.send_points(&format!("world/field/{who}"), &lead.position)?;
            if self.labels {
                self.send_points(&label_path(who), &lead.position)?;
            }
        }
        for (who, lead) in self.leads.iter().zip(&scene.leads) {
            for (seg, r) in &lead.trail_rows {
                self.send_strips(&format!("world/field/trails/{who}/{seg:05}"), r)?;
            }
        }
        self.scene.clear_sent();
        if let Err(e) = self.rec.flush_with_timeout(Duration::from_secs(10)) {
            return Err(match &self.partial {
                Some(p) => incomplete(p, &e.to_string()),
                None => rr_err(e),
            });
        }
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Colours of the targets, then the shepherds: red and blue for one of each (a team: one
    /// colour each, [`style::target_color`], [`style::shepherd_color`]), or the run's colour in
    /// a comparison (the targets' a little darker).
    fn lead_colors(&self) -> Vec<Rgb> {
        let k = self.scene.targets.len();
        (0..self.leads.len())
            .map(|w| match (&self.overlay, w < k) {
                (Some((_, rgb)), true) => rgb.map(|v| (u16::from(v) * 3 / 4) as u8),
                (Some((_, rgb)), false) => *rgb,
                (None, true) => style::target_color(w),
                (None, false) => style::shepherd_color(w - k),
            })
            .collect()
    }

    /// A light grid over the region covered so far, with its coordinates written along the
    /// bottom and left edges (static: drawn again, the newer one replaces it).
    fn draw_grid(&self) -> Result<(), ObserveError> {
        let grid = self.scene.bounds.grid();
        let grey = Color::from_rgb(225, 225, 225);
        self.log_static(
            "world/field/grid/lines",
            &LineStrips2D::new(grid.lines)
                .with_colors([grey])
                .with_radii([0.01])
                .with_draw_order(0.0),
        )?;
        self.log_static(
            "world/field/grid/labels",
            &Points2D::new(grid.label_at)
                .with_labels(grid.labels)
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
        rgb: Rgb,
        radius: f32,
        draw_order: f32,
    ) -> Result<(), ObserveError> {
        self.log_static(
            path,
            &LineStrips2D::update_fields()
                .with_colors([color(rgb)])
                .with_radii([radius])
                .with_draw_order(draw_order),
        )
    }

    fn send_others_segment(&mut self, t: f64, step: i64) -> Result<(), ObserveError> {
        let (seg, strips) = self.scene.others_segment();
        let path = format!("world/field/trails/others/{seg:05}");
        self.style_segment(&path, style::SHEEP, 0.015, 5.0)?;
        let cols = LineStrips2D::new(strips)
            .columns([self.scene.others.len()])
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
        self.scene.next_others_segment();
        Ok(())
    }

    /// The static entities of a run: what it is, and how its agents, goal and series look.
    fn log_run(&mut self, meta: &RunMeta) -> Result<(), ObserveError> {
        if let Stream::Own { experiment_toml } = &self.stream {
            self.log_static(
                "experiment",
                &TextDocument::new(experiment_toml.as_str()).with_media_type("text/plain"),
            )?;
        }
        let props = meta.properties();
        let text: String = props
            .iter()
            .map(|(k, v)| format!("{k} = {v:?}\n"))
            .collect();
        self.log_static("properties", &TextDocument::new(text))?;
        // The same as recording properties (the viewer's recording panel shows them).
        use rerun::components::Text;
        let values = props.iter().fold(rerun::AnyValues::default(), |a, (k, v)| {
            a.with_component::<Text>(*k, [v.as_str()])
        });
        let property = match self.prefix.trim_matches('/') {
            "" => "shepherd".to_string(),
            p => format!("shepherd/{}", p.replace('/', "_")),
        };
        self.rec.send_property(property, &values).map_err(rr_err)?;
        self.log_static(
            "world/field/sheep",
            &Points2D::update_fields()
                .with_colors([color(style::SHEEP)])
                .with_radii([0.12])
                .with_draw_order(10.0),
        )?;
        // The field is drawn with +y up, as in the paper's figures: 2D views put +y down, so
        // everything below `world/field` is mirrored (logged coordinates stay as they are).
        self.log_static("world/field", &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
        let colors = self.lead_colors();
        let k = self.scene.targets.len();
        let team = self.leads.len() > 2;
        self.labels = team && self.overlay.is_none();
        for (w, (who, rgb)) in self.leads.iter().zip(colors).enumerate() {
            let mut lead = Points2D::update_fields()
                .with_colors([color(rgb)])
                .with_radii([0.2])
                .with_draw_order(30.0);
            if let Some((label, _)) = self.overlay.as_ref().filter(|_| w < k) {
                lead = lead.with_labels([label.as_str()]).with_show_labels(true);
            } else if team {
                // A team's agents are labelled: T0, T1, … and S0, S1, …, each shepherd with
                // its role in the law when the law gives the shepherds different ones.
                let label = if w < k {
                    format!("T{w}")
                } else {
                    let j = w - k;
                    match meta.roles.get(j).and_then(|r| r.as_deref()) {
                        Some(role) => format!("S{j} {role}"),
                        None => format!("S{j}"),
                    }
                };
                if self.labels {
                    self.log_static(
                        &label_path(who),
                        &Points2D::update_fields()
                            .with_colors([color(rgb)])
                            .with_radii([0.0])
                            .with_labels([label])
                            .with_show_labels(true)
                            .with_draw_order(31.0),
                    )?;
                } else {
                    lead = lead.with_labels([label]).with_show_labels(true);
                }
            }
            self.log_static(&format!("world/field/{who}"), &lead)?;
        }
        let (goals, circles, labels) = goal_marks(meta);
        self.log_static(
            "world/field/goal",
            &Points2D::new(goals)
                .with_colors([color(style::GOAL)])
                .with_radii([0.08])
                .with_labels(labels),
        )?;
        self.log_static(
            "world/field/goal",
            &LineStrips2D::new(circles).with_colors([color(style::GOAL)]),
        )?;
        for name in SERIES {
            let short = name.rsplit('/').next().unwrap_or(name);
            let series = match &self.overlay {
                // A comparison's plots show every run: the legend names the run.
                Some((label, rgb)) => SeriesLines::new()
                    .with_names([label.as_str()])
                    .with_colors([color(*rgb)]),
                None => SeriesLines::new().with_names([short]),
            };
            self.log_static(name, &series)?;
        }
        self.log_static(
            "metrics/sliding_margin",
            &SeriesLines::new().with_names(["sliding_margin"]),
        )
    }
}

/// Every goal (each point once), its stop circle, and its label.
type GoalMarks = (Vec<[f32; 2]>, Vec<Vec<[f32; 2]>>, Vec<String>);

/// Every goal (the origin, for one target: each point once), its stop circle, and its label
/// (`goal`, or `goal 0`, `goal 1`, … for several).
fn goal_marks(meta: &RunMeta) -> GoalMarks {
    let circle: Vec<[f32; 2]> = (0..=64)
        .map(|k| {
            let a = k as f64 / 64.0 * std::f64::consts::TAU;
            [
                (meta.stop_radius * a.cos()) as f32,
                (meta.stop_radius * a.sin()) as f32,
            ]
        })
        .collect();
    // Every goal (the origin, for one target) and its stop circle.
    let mut goals: Vec<[f32; 2]> = Vec::new();
    for t in &meta.targets {
        let g = [t.goal[0] as f32, t.goal[1] as f32];
        if !goals.contains(&g) {
            goals.push(g);
        }
    }
    let circles: Vec<Vec<[f32; 2]>> = goals
        .iter()
        .map(|g| circle.iter().map(|p| [p[0] + g[0], p[1] + g[1]]).collect())
        .collect();
    let labels: Vec<String> = match goals.len() {
        1 => vec!["goal".into()],
        _ => (0..goals.len()).map(|i| format!("goal {i}")).collect(),
    };
    (goals, circles, labels)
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
        let targets: Vec<usize> = meta.targets.iter().map(|t| t.index).collect();
        self.leads = lead_names(targets.len(), meta.n_shepherds);
        self.scene = Scene::new(meta.n_sheep, targets, meta.n_shepherds);
        self.log_run(meta)?;
        self.last_flush = Instant::now();
        Ok(())
    }

    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        let started = self.scene.push(s);
        if self.scene.samples == 1 {
            // The viewer opens framed to where the run starts, the grid around it.
            self.draw_grid()?;
            if let Some(id) = &self.layout {
                let b = &self.scene.bounds;
                run_layout(id, b, b, &self.leads).send(&self.rec)?;
            }
        }
        let colors = self.lead_colors();
        for ((who, segments), rgb) in self.leads.iter().zip(&started.segments).zip(colors) {
            for seg in segments {
                let path = format!("world/field/trails/{who}/{seg:05}");
                self.style_segment(&path, rgb, 0.05, 20.0)?;
            }
        }
        if started.others_full {
            self.send_others_segment(s.t, s.step as i64)?;
        }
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
        self.rec
            .send_columns(
                self.path("events"),
                [
                    TimeColumn::new_duration_secs("sim_time", [e.t]),
                    TimeColumn::new_sequence("step", [self.scene.last_step]),
                ],
                cols,
            )
            .map_err(rr_err)
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), ObserveError> {
        if self.scene.others_pending() {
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
        // Framed to the whole run, with the grid under all of it; a team's "last 5 s" view
        // on where its herd and shepherds ended (the paper's one-shepherd layout keeps the
        // whole run's framing there too, as its recordings always had).
        self.draw_grid()?;
        if let Some(id) = &self.layout {
            let recent = if self.leads.len() > 2 {
                self.scene.recent_bounds()
            } else {
                self.scene.bounds
            };
            run_layout(id, &self.scene.bounds, &recent, &self.leads).send(&self.rec)?;
        }
        if let Stream::Own { .. } = self.stream {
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
