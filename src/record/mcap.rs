//! A run as an MCAP file for Foxglove: JSON messages with jsonschema schemas.
//!
//! | topic | schema | content |
//! |---|---|---|
//! | `/scene` | `foxglove.SceneUpdate` | sheep, target, shepherd as spheres; goal circle; frame `world` |
//! | `/metrics` | `shepherd.Metrics` | V, min pair distance, \|x_T\|, \|e_y\|, shepherd speed, step size |
//! | `/events` | `foxglove.Log` | located events and the stop reason |
//! | `/config` | `shepherd.Config` | the resolved experiment (TOML), once |
//!
//! A Metadata record `shepherd` holds the resolved experiment and the version; a finished run
//! adds `shepherd.summary` ([`SUMMARY_RECORD`]), its summary's values. log_time =
//! publish_time = simulated time in ns. The partial file is chunked (LZ4), its chunks closed and
//! flushed on a bounded interval of wall time, so a killed run leaves a file readable up to the
//! last flush; at the end the final file is written again from it, chunked by size, with summary
//! and indexes, so identical runs give identical bytes.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mcap::records::MessageHeader;
use mcap::{Compression, McapError, MessageStream, WriteOptions, Writer};

use super::partial::Partial;
use super::rrd::lead_names;
use crate::error::{ConfigError, Error, FileError};

use crate::observe::{Event, ObserveError, Observer, RunMeta, Sample, Summary};

/// The Metadata record a finished run writes last: the values of its summary a reader of the
/// file alone cannot get from the samples (the smallest pair distances located in time, not
/// sampled), and how it ended. Deterministic: no wall time.
pub const SUMMARY_RECORD: &str = "shepherd.summary";

/// The [`SUMMARY_RECORD`] fields of `s`.
fn summary_fields(s: &Summary) -> BTreeMap<String, String> {
    let num = |v: f64| {
        if v.is_finite() {
            v.to_string()
        } else {
            String::new()
        }
    };
    [
        ("stop_reason", s.stop_reason.as_str().to_string()),
        ("t_end", s.t_end.to_string()),
        ("x_T_norm_final", s.x_T_norm_final.to_string()),
        ("min_pair_distance", num(s.min_pair_distance)),
        (
            "min_pair_distance_settled",
            s.min_pair_distance_settled.map_or(String::new(), num),
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

const SCENE_SCHEMA: &str = r##"{
 "title": "foxglove.SceneUpdate", "type": "object",
 "$defs": {
  "Time": {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}},
  "Vector3": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}},
  "Quaternion": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}},
  "Pose": {"type": "object", "properties": {"position": {"$ref": "#/$defs/Vector3"}, "orientation": {"$ref": "#/$defs/Quaternion"}}},
  "Color": {"type": "object", "properties": {"r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}},
  "SpherePrimitive": {"type": "object", "properties": {"pose": {"$ref": "#/$defs/Pose"}, "size": {"$ref": "#/$defs/Vector3"}, "color": {"$ref": "#/$defs/Color"}}},
  "LinePrimitive": {"type": "object", "properties": {"type": {"type": "integer"}, "pose": {"$ref": "#/$defs/Pose"}, "thickness": {"type": "number"}, "scale_invariant": {"type": "boolean"}, "points": {"type": "array", "items": {"$ref": "#/$defs/Vector3"}}, "color": {"$ref": "#/$defs/Color"}, "colors": {"type": "array", "items": {"$ref": "#/$defs/Color"}}, "indices": {"type": "array", "items": {"type": "integer"}}}},
  "SceneEntity": {"type": "object", "properties": {
    "timestamp": {"$ref": "#/$defs/Time"}, "frame_id": {"type": "string"}, "id": {"type": "string"},
    "lifetime": {"$ref": "#/$defs/Time"}, "frame_locked": {"type": "boolean"},
    "metadata": {"type": "array", "items": {"type": "object", "properties": {"key": {"type": "string"}, "value": {"type": "string"}}}},
    "arrows": {"type": "array"}, "cubes": {"type": "array"},
    "spheres": {"type": "array", "items": {"$ref": "#/$defs/SpherePrimitive"}},
    "cylinders": {"type": "array"}, "lines": {"type": "array", "items": {"$ref": "#/$defs/LinePrimitive"}},
    "triangles": {"type": "array"}, "texts": {"type": "array"}, "models": {"type": "array"}}}
 },
 "properties": {
  "deletions": {"type": "array"},
  "entities": {"type": "array", "items": {"$ref": "#/$defs/SceneEntity"}}
 }
}"##;

const LOG_SCHEMA: &str = r##"{
 "title": "foxglove.Log", "type": "object",
 "properties": {
  "timestamp": {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}},
  "level": {"type": "integer", "description": "0 UNKNOWN, 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL"},
  "message": {"type": "string"}, "name": {"type": "string"}, "file": {"type": "string"}, "line": {"type": "integer", "minimum": 0}
 }
}"##;

const METRICS_SCHEMA: &str = r##"{
 "title": "shepherd.Metrics", "type": "object",
 "properties": {
  "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
  "t": {"type": "number", "description": "simulated time, s"},
  "step": {"type": "integer"},
  "V": {"type": "number", "description": "Lyapunov function 1/2 |x_T|^2 + |e_y|"},
  "min_pair_distance": {"type": "number"},
  "target_distance": {"type": "number", "description": "|x_T|"},
  "tracking_error": {"type": "number", "description": "|e_y|"},
  "shepherd_speed": {"type": "number"},
  "sliding_margin": {"type": ["number", "null"]},
  "step_size": {"type": "number"},
  "rhs_evals": {"type": "integer"},
  "mode": {"type": "string", "enum": ["raw", "sliding"]}
 }
}"##;

const CONFIG_SCHEMA: &str = r##"{
 "title": "shepherd.Config", "type": "object",
 "properties": {"name": {"type": "string"}, "experiment_toml": {"type": "string"}}
}"##;

struct Channels {
    scene: u16,
    metrics: u16,
    events: u16,
    config: u16,
}

/// Writes one run to an MCAP file.
pub struct McapRecorder {
    path: PathBuf,
    claimed: Option<(Partial, File)>,
    partial: Option<Partial>,
    experiment_toml: String,
    writer: Option<Writer<BufWriter<File>>>,
    channels: Option<Channels>,
    flush_every: Duration,
    last_flush: Instant,
    n: usize,
    /// The targets (their sheep and goals).
    targets: Vec<crate::control::Target>,
    /// Shepherds M.
    m: usize,
    stop_radius: f64,
    sequence: u32,
    last_t: u64,
    goal_sent: bool,
    buf: String,
    spheres: String,
    /// The other sheep's colour.
    grey: String,
    /// The targets', then the shepherds' (one of each: red and blue).
    colors: Vec<String>,
    /// The targets', then the shepherds' entity ids ([`lead_names`], as in the .rrd).
    leads: Vec<String>,
}

/// A writer error, as a file error when it is one (a full disk is then named as such).
fn io(path: &Path, e: impl Into<McapError>) -> ObserveError {
    match e.into() {
        McapError::Io(e) => FileError::new("write", path, e).into(),
        other => ObserveError::Recording(format!("cannot write {}: {other}", path.display())),
    }
}

/// Simulated seconds to ns; the log times must not decrease, so clamp at 0.
fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

fn time_json(ns: u64) -> String {
    format!(
        "{{\"sec\":{},\"nsec\":{}}}",
        ns / 1_000_000_000,
        ns % 1_000_000_000
    )
}

/// A JSON number; non-finite values become null (JSON has no NaN).
fn num(out: &mut String, v: f64) {
    if v.is_finite() {
        let _ = write!(out, "{v}");
    } else {
        out.push_str("null");
    }
}

/// A JSON number at f32 precision (shortest round-trip form); non-finite becomes null.
fn num32(out: &mut String, v: f32) {
    if v.is_finite() {
        let _ = write!(out, "{v}");
    } else {
        out.push_str("null");
    }
}

fn rgba(rgb: [u8; 3]) -> String {
    format!(
        "{{\"r\":{:.4},\"g\":{:.4},\"b\":{:.4},\"a\":1}}",
        rgb[0] as f64 / 255.0,
        rgb[1] as f64 / 255.0,
        rgb[2] as f64 / 255.0
    )
}

const IDENTITY: &str = "\"orientation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}";

impl McapRecorder {
    /// A recorder for a partial file already claimed (see [`super::recorders`]).
    pub fn claimed(partial: Partial, file: File, experiment_toml: impl Into<String>) -> Self {
        let mut r = McapRecorder::new(partial.path().to_path_buf(), experiment_toml);
        r.claimed = Some((partial, file));
        r
    }

    /// A recorder that will write `path` (its partial file is claimed at `begin`; an
    /// existing `path` is replaced when the run finishes).
    pub fn new(path: impl Into<PathBuf>, experiment_toml: impl Into<String>) -> Self {
        McapRecorder {
            path: path.into(),
            claimed: None,
            partial: None,
            experiment_toml: experiment_toml.into(),
            writer: None,
            channels: None,
            flush_every: Duration::from_secs(1),
            last_flush: Instant::now(),
            n: 0,
            targets: Vec::new(),
            m: 1,
            stop_radius: 0.0,
            sequence: 0,
            last_t: 0,
            goal_sent: false,
            buf: String::new(),
            spheres: String::new(),
            grey: rgba(crate::style::SHEEP),
            colors: Vec::new(),
            leads: Vec::new(),
        }
    }

    /// Close the chunk and flush the file at least this often (wall time). Default 1 s.
    pub fn with_flush_interval(mut self, every: Duration) -> Self {
        self.flush_every = every;
        self
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write(&mut self, channel: u16, t_ns: u64, data: &[u8]) -> Result<(), ObserveError> {
        let Some(w) = self.writer.as_mut() else {
            return Ok(());
        };
        self.sequence += 1;
        // Event samples can lie a rounding below the last grid time; keep log times monotone.
        let t_ns = t_ns.max(self.last_t);
        self.last_t = t_ns;
        let header = MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: t_ns,
            publish_time: t_ns,
        };
        w.write_to_known_channel(&header, data)
            .map_err(|e| io(&self.path, e))
    }

    /// Positions are written at f32 precision (as Rerun stores them): enough to draw, and
    /// half the text of f64.
    fn sphere(out: &mut String, x: f64, y: f64, d: f64, color: &str) {
        out.push_str("{\"pose\":{\"position\":{\"x\":");
        num32(out, x as f32);
        out.push_str(",\"y\":");
        num32(out, y as f32);
        let _ = write!(
            out,
            ",\"z\":0}},{IDENTITY}}},\"size\":{{\"x\":{d},\"y\":{d},\"z\":{d}}},\"color\":{color}}}"
        );
    }

    fn entity(out: &mut String, stamp: &str, id: &str, spheres: &str, lines: &str) {
        let _ = write!(
            out,
            "{{\"timestamp\":{stamp},\"frame_id\":\"world\",\"id\":\"{id}\",\
             \"lifetime\":{{\"sec\":0,\"nsec\":0}},\"frame_locked\":false,\"metadata\":[],\
             \"arrows\":[],\"cubes\":[],\"spheres\":[{spheres}],\"cylinders\":[],\
             \"lines\":[{lines}],\"triangles\":[],\"texts\":[],\"models\":[]}}"
        );
    }
}

impl McapRecorder {
    /// The `/scene` message of a sample into `out`: the sheep, one entity per target and per
    /// shepherd, and (the first time) the goals.
    fn scene_json(&mut self, s: &Sample<'_>, stamp: &str, out: &mut String, spheres: &mut String) {
        let l = s.layout;
        let (xs, ys) = (l.xs(s.state), l.ys(s.state));
        spheres.clear();
        out.push_str("{\"deletions\":[],\"entities\":[");
        let targets = &self.targets;
        for i in (0..self.n).filter(|&i| !targets.iter().any(|t| t.index == i)) {
            if !spheres.is_empty() {
                spheres.push(',');
            }
            Self::sphere(spheres, xs[i], ys[i], 0.3, &self.grey);
        }
        Self::entity(out, stamp, "sheep", spheres, "");
        let k = self.targets.len();
        for (w, id) in self.leads.iter().enumerate() {
            out.push(',');
            spheres.clear();
            let p = if w < k {
                let i = self.targets[w].index;
                [xs[i], ys[i]]
            } else {
                l.shepherd_at(s.state, w - k)
            };
            Self::sphere(spheres, p[0], p[1], 0.45, &self.colors[w]);
            Self::entity(out, stamp, id, spheres, "");
        }
        if !self.goal_sent {
            // Entities persist until replaced: the goals are sent once.
            self.goal_sent = true;
            out.push(',');
            self.goals_json(stamp, out, spheres);
        }
        out.push_str("]}");
    }

    /// The goals' entity into `out`: each distinct goal a sphere and its stop circle.
    fn goals_json(&self, stamp: &str, out: &mut String, spheres: &mut String) {
        let green = rgba([44, 160, 44]);
        let mut goals: Vec<[f64; 2]> = Vec::new();
        for t in &self.targets {
            if !goals.contains(&t.goal) {
                goals.push(t.goal);
            }
        }
        let mut circles = String::new();
        spheres.clear();
        for (c, g) in goals.iter().enumerate() {
            if c > 0 {
                circles.push(',');
                spheres.push(',');
            }
            let _ = write!(
                circles,
                "{{\"type\":1,\"pose\":{{\"position\":{{\"x\":{},\"y\":{},\"z\":0}},{IDENTITY}}},\
                 \"thickness\":0.03,\"scale_invariant\":false,\"points\":[",
                g[0], g[1]
            );
            for k in 0..64 {
                let a = k as f64 / 64.0 * std::f64::consts::TAU;
                if k > 0 {
                    circles.push(',');
                }
                let _ = write!(
                    circles,
                    "{{\"x\":{},\"y\":{},\"z\":0}}",
                    self.stop_radius * a.cos(),
                    self.stop_radius * a.sin()
                );
            }
            let _ = write!(
                circles,
                "],\"color\":{green},\"colors\":[],\"indices\":[]}}"
            );
            Self::sphere(spheres, g[0], g[1], 0.15, &green);
        }
        Self::entity(out, stamp, "goal", spheres, &circles);
    }
}

/// A mode as the metrics write it.
fn mode_name(m: crate::problem::Mode) -> &'static str {
    match m {
        crate::problem::Mode::Raw => "raw",
        crate::problem::Mode::Sliding => "sliding",
    }
}

/// The `/metrics` message of a sample into `out`.
fn metrics_json(s: &Sample<'_>, stamp: &str, out: &mut String) {
    // The fastest shepherd's speed (the one's, with one).
    let speed = s
        .shepherd_velocities
        .iter()
        .map(|u| u[0].hypot(u[1]))
        .fold(f64::NEG_INFINITY, f64::max);
    let _ = write!(out, "{{\"timestamp\":{stamp},\"t\":");
    num(out, s.t);
    let _ = write!(out, ",\"step\":{},\"V\":", s.step);
    num(out, s.v);
    out.push_str(",\"min_pair_distance\":");
    num(out, s.min_pair_distance);
    out.push_str(",\"target_distance\":");
    num(out, s.target_distance);
    out.push_str(",\"tracking_error\":");
    num(out, s.tracking_error);
    out.push_str(",\"shepherd_speed\":");
    num(out, speed);
    out.push_str(",\"sliding_margin\":");
    num(out, s.sliding_margin.unwrap_or(f64::NAN));
    out.push_str(",\"step_size\":");
    num(out, s.step_size);
    let _ = write!(
        out,
        ",\"rhs_evals\":{},\"mode\":\"{}\"",
        s.rhs_evals,
        mode_name(s.mode)
    );
    if s.modes.len() > 1 {
        // A team's shepherds, each its own mode (`mode` is the first's).
        out.push_str(",\"modes\":[");
        for (j, m) in s.modes.iter().enumerate() {
            if j > 0 {
                out.push(',');
            }
            let _ = write!(out, "\"{}\"", mode_name(*m));
        }
        out.push(']');
    }
    out.push('}');
}

impl Observer for McapRecorder {
    fn begin(&mut self, meta: &RunMeta) -> Result<(), ObserveError> {
        self.n = meta.n_sheep;
        self.targets = meta.targets.clone();
        self.m = meta.n_shepherds;
        self.leads = lead_names(self.targets.len(), self.m);
        self.colors = (0..self.targets.len())
            .map(|k| rgba(crate::style::target_color(k)))
            .chain((0..self.m).map(|j| rgba(crate::style::shepherd_color(j))))
            .collect();
        self.stop_radius = meta.stop_radius;
        let (partial, file) = match self.claimed.take() {
            Some(c) => c,
            None => Partial::create(&self.path, true)?,
        };
        self.partial = Some(partial);
        let mut w = WriteOptions::new()
            // LZ4: a third of zstd's cost per byte here, and Foxglove reads both.
            .compression(Some(Compression::Lz4))
            .profile("")
            .library(concat!("shepherd ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|e| io(&self.path, e))?;
        let none = BTreeMap::new();
        let mut channel = |schema: &str, data: &str, topic: &str| -> Result<u16, ObserveError> {
            let sid = w
                .add_schema(schema, "jsonschema", data.as_bytes())
                .map_err(|e| io(&self.path, e))?;
            w.add_channel(sid, topic, "json", &none)
                .map_err(|e| io(&self.path, e))
        };
        let channels = Channels {
            scene: channel("foxglove.SceneUpdate", SCENE_SCHEMA, "/scene")?,
            metrics: channel("shepherd.Metrics", METRICS_SCHEMA, "/metrics")?,
            events: channel("foxglove.Log", LOG_SCHEMA, "/events")?,
            config: channel("shepherd.Config", CONFIG_SCHEMA, "/config")?,
        };
        let config = serde_json::json!({
            "name": meta.name,
            "experiment_toml": self.experiment_toml,
        })
        .to_string();
        let config_channel = channels.config;
        // The run's configuration where the MCAP format keeps it: a Metadata record.
        let fields: BTreeMap<String, String> = meta
            .properties()
            .into_iter()
            .chain([("experiment_toml", self.experiment_toml.clone())])
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        w.write_metadata(&mcap::records::Metadata {
            name: "shepherd".into(),
            metadata: fields,
        })
        .map_err(|e| io(&self.path, e))?;
        self.writer = Some(w);
        self.channels = Some(channels);
        self.write(config_channel, 0, config.as_bytes())?;
        self.last_flush = Instant::now();
        Ok(())
    }

    fn observe(&mut self, s: &Sample<'_>) -> Result<(), ObserveError> {
        let Some(ch) = self.channels.as_ref() else {
            return Ok(());
        };
        let (scene, metrics) = (ch.scene, ch.metrics);
        let ns = nanos(s.t);
        let stamp = time_json(ns);
        // Both text buffers are reused from sample to sample.
        let mut out = std::mem::take(&mut self.buf);
        let mut spheres = std::mem::take(&mut self.spheres);
        out.clear();
        self.scene_json(s, &stamp, &mut out, &mut spheres);
        self.write(scene, ns, out.as_bytes())?;
        out.clear();
        metrics_json(s, &stamp, &mut out);
        self.write(metrics, ns, out.as_bytes())?;
        self.buf = out;
        self.spheres = spheres;
        if self.last_flush.elapsed() >= self.flush_every {
            if let Some(w) = self.writer.as_mut() {
                w.flush().map_err(|e| io(&self.path, e))?;
            }
            self.last_flush = Instant::now();
        }
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), ObserveError> {
        let Some(ch) = self.channels.as_ref() else {
            return Ok(());
        };
        let channel = ch.events;
        let level = e.kind.severity();
        let ns = nanos(e.t);
        let msg = serde_json::json!({
            "timestamp": {"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000},
            "level": level,
            "message": format!("[{}] t = {}: {}", e.kind.as_str(), e.t, e.message),
            "name": e.kind.as_str(),
            "file": "",
            "line": 0,
        })
        .to_string();
        self.write(channel, ns, msg.as_bytes())
    }

    fn finish(&mut self, summary: &Summary) -> Result<(), ObserveError> {
        if let Some(mut w) = self.writer.take() {
            w.write_metadata(&mcap::records::Metadata {
                name: SUMMARY_RECORD.into(),
                metadata: summary_fields(summary),
            })
            .map_err(|e| io(&self.path, e))?;
            w.finish().map_err(|e| io(&self.path, e))?;
            let mut inner = w.into_inner();
            std::io::Write::flush(&mut inner).map_err(|e| io(&self.path, e))?;
        }
        if let Some(p) = self.partial.take() {
            // The final file is written again from the partial one, chunked by size: the
            // partial file's chunks end where the wall clock said to flush.
            let (out, file) = p.create_finishing()?;
            match rewrite(p.partial(), file, p.path(), false) {
                Ok(_) => {
                    out.publish()?;
                    p.discard();
                }
                Err(e) => {
                    out.discard();
                    return Err(match e {
                        Error::File(f) => f.into(),
                        other => ObserveError::Recording(other.to_string()),
                    });
                }
            }
        }
        Ok(())
    }
}

/// Writes the MCAP file `partial` again into `out` as a complete file: its metadata records and
/// its messages, chunked by size (so chunk boundaries do not depend on when the recorder
/// flushed, and identical runs give identical bytes), with summary and indexes. With
/// `tolerant`, a file cut short is read up to the cut; otherwise a record that does not read is
/// an error. Returns the number of messages.
pub(crate) fn rewrite(
    partial: &Path,
    out: File,
    path: &Path,
    tolerant: bool,
) -> Result<usize, Error> {
    let bytes = std::fs::read(partial)
        .map_err(|e| ConfigError::new(format!("cannot read {}: {e}", partial.display())))?;
    let failed = |e: mcap::McapError| match e {
        mcap::McapError::Io(e) => FileError::new("write", path, e),
        e => FileError::new("write", path, std::io::Error::other(e.to_string())),
    };
    let options = enumset::enum_set!(mcap::read::Options::IgnoreEndMagic);
    let mut w = WriteOptions::new()
        .compression(Some(Compression::Lz4))
        .profile("")
        .library(concat!("shepherd ", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(out))
        .map_err(failed)?;
    // Metadata records lie between chunks; read them up to the cut.
    if let Ok(records) = mcap::read::LinearReader::new_with_options(&bytes, options) {
        for r in records {
            match r {
                Ok(mcap::records::Record::Metadata(m)) => w.write_metadata(&m).map_err(failed)?,
                Ok(_) => {}
                Err(_) if tolerant => break,
                Err(e) => return Err(failed(e).into()),
            }
        }
    }
    let mut channels: HashMap<u16, u16> = HashMap::new();
    let mut n = 0;
    let stream = MessageStream::new_with_options(&bytes, options)
        .map_err(|e| ConfigError::new(format!("{}: not an MCAP file ({e})", partial.display())))?;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(_) if tolerant => break, // the cut
            Err(e) => return Err(failed(e).into()),
        };
        let ch = &m.channel;
        let id = match channels.get(&ch.id) {
            Some(&id) => id,
            None => {
                let schema = match &ch.schema {
                    Some(s) => w
                        .add_schema(&s.name, &s.encoding, &s.data)
                        .map_err(failed)?,
                    None => 0,
                };
                let id = w
                    .add_channel(schema, &ch.topic, &ch.message_encoding, &ch.metadata)
                    .map_err(failed)?;
                channels.insert(ch.id, id);
                id
            }
        };
        let header = MessageHeader {
            channel_id: id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        w.write_to_known_channel(&header, &m.data).map_err(failed)?;
        n += 1;
    }
    w.finish().map_err(failed)?;
    let mut inner = w.into_inner();
    inner
        .flush()
        .map_err(|e| FileError::new("write", path, e))?;
    Ok(n)
}
