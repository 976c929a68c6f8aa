//! Viewer layouts (Rerun blueprints), written by hand so that they are the same bytes every
//! time: fixed identifiers for the blueprint store, its containers and views, and the view
//! properties the Rust view builders have no setter for — the 2D view's bounds
//! (`VisualBounds2D`) and a time window that follows the cursor (`VisibleTimeRanges`). The
//! time panel opens on `sim_time`.

use rerun::external::re_log_types::{BlueprintActivationCommand, LogMsg, StoreId};
use rerun::external::re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, PanelBlueprint, TimePanelBlueprint, ViewBlueprint, ViewContents,
    ViewportBlueprint, VisibleTimeRanges, VisualBounds2D,
};
use rerun::external::re_sdk_types::blueprint::components::{
    AutoLayout, AutoViews, ColumnShare, ContainerKind, IncludedContent, PanelState,
    QueryExpression, RootContainer, RowShare, ViewClass,
};
use rerun::external::re_sdk_types::datatypes::{
    Range1D, Range2D, TimeInt, TimeRange, TimeRangeBoundary, Uuid, VisibleTimeRange,
};
use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::error::ObserveError;

/// What a view shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Class {
    /// A 2D spatial view.
    Spatial2D,
    /// Scalars against time.
    TimeSeries,
    /// Text log entries.
    TextLog,
    /// A text document.
    TextDocument,
}

impl Class {
    fn id(self) -> &'static str {
        match self {
            Class::Spatial2D => "2D",
            Class::TimeSeries => "TimeSeries",
            Class::TextLog => "TextLog",
            Class::TextDocument => "TextDocument",
        }
    }
}

/// One view: its class, name, origin and contents (entity path expressions; `+ path` to
/// include, `- path` to exclude, `/**` for a subtree).
#[derive(Debug, Clone)]
pub struct ViewSpec {
    class: Class,
    name: String,
    origin: String,
    contents: Vec<String>,
    /// x range and y range of a 2D view, in the view's coordinates.
    bounds: Option<[[f64; 2]; 2]>,
    /// Show only the last this many seconds of `sim_time` before the cursor.
    window: Option<f64>,
}

/// A node of the layout: a view, or a container of nodes with their shares.
#[derive(Debug, Clone)]
pub enum Node {
    /// A view.
    View(ViewSpec),
    /// Children side by side (`Horizontal`), stacked (`Vertical`) or in tabs.
    Container(ContainerKind, Vec<(Node, f32)>),
}

/// A view of `class` named `name` showing `contents` below `origin`.
pub fn view(class: Class, name: &str, origin: &str, contents: &[&str]) -> ViewSpec {
    ViewSpec {
        class,
        name: name.to_string(),
        origin: origin.to_string(),
        contents: contents.iter().map(|s| s.to_string()).collect(),
        bounds: None,
        window: None,
    }
}

impl ViewSpec {
    /// The 2D region shown when the file opens: x and y ranges in the view's coordinates.
    pub fn bounds(mut self, x: [f64; 2], y: [f64; 2]) -> Self {
        self.bounds = Some([x, y]);
        self
    }

    /// Show only the `seconds` of `sim_time` before the time cursor.
    pub fn window(mut self, seconds: f64) -> Self {
        self.window = Some(seconds);
        self
    }

    /// As a node of the layout.
    pub fn node(self) -> Node {
        Node::View(self)
    }
}

/// Children laid out left to right, with their column shares.
pub fn horizontal(children: Vec<(Node, f32)>) -> Node {
    Node::Container(ContainerKind::Horizontal, children)
}

/// Children stacked top to bottom, with their row shares.
pub fn vertical(children: Vec<(Node, f32)>) -> Node {
    Node::Container(ContainerKind::Vertical, children)
}

/// Children in tabs.
pub fn tabs(children: Vec<Node>) -> Node {
    Node::Container(
        ContainerKind::Tabs,
        children.into_iter().map(|c| (c, 1.0)).collect(),
    )
}

/// A layout: its root and the name its identifiers are derived from.
#[derive(Debug, Clone)]
pub struct Blueprint {
    /// Identifies the layout (the recording's id): identifiers are derived from it.
    pub id: String,
    /// The root node.
    pub root: Node,
}

/// A UUID derived from `text` (FNV-1a, 128-bit), the same every time.
fn uuid_of(text: &str) -> [u8; 16] {
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for b in text.bytes() {
        h ^= u128::from(b);
        h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013b);
    }
    let mut bytes = h.to_be_bytes();
    bytes[6] = (bytes[6] & 0x0f) | 0x40; // version 4 layout
    bytes[8] = (bytes[8] & 0x3f) | 0x80;
    bytes
}

fn uuid_text(b: &[u8; 16]) -> String {
    let h: String = b.iter().map(|x| format!("{x:02x}")).collect();
    format!(
        "{}-{}-{}-{}-{}",
        &h[..8],
        &h[8..12],
        &h[12..16],
        &h[16..20],
        &h[20..]
    )
}

impl Blueprint {
    /// The blueprint's store id: the recording's id with `-blueprint`.
    fn recording_id(&self) -> String {
        format!("{}-blueprint", self.id)
    }

    /// The blueprint as messages of its own store, and the command that activates it.
    fn messages(&self) -> Result<(Vec<LogMsg>, StoreId), ObserveError> {
        let err = |e: &dyn std::fmt::Display| ObserveError::Recording(format!("blueprint: {e}"));
        let (rec, storage) = RecordingStreamBuilder::new("shepherd")
            .recording_id(self.recording_id())
            .send_properties(false)
            .blueprint()
            .memory()
            .map_err(|e| err(&e))?;
        rec.set_log_time_enabled(false);
        rec.set_log_tick_enabled(false);
        // The viewer identifies blueprint data by this timeline.
        rec.set_time_sequence("blueprint", 0);
        let root = self.log(&rec, &self.root, "root").map_err(|e| err(&e))?;
        let viewport = ViewportBlueprint::new()
            .with_root_container(RootContainer(Uuid { bytes: root.1 }))
            .with_auto_layout(AutoLayout(false.into()))
            .with_auto_views(AutoViews(false.into()));
        rec.log("viewport", &viewport).map_err(|e| err(&e))?;
        rec.log(
            "time_panel",
            &TimePanelBlueprint::new()
                .with_timeline("sim_time")
                .with_state(PanelState::Expanded),
        )
        .map_err(|e| err(&e))?;
        // The views get the room: the blueprint tree and the selection stay one click away.
        for panel in ["blueprint_panel", "selection_panel"] {
            rec.log(
                panel,
                &PanelBlueprint::new().with_state(PanelState::Collapsed),
            )
            .map_err(|e| err(&e))?;
        }
        rec.flush_blocking().map_err(|e| err(&e))?;
        let msgs = storage.take();
        let id = msgs
            .first()
            .map(|m| m.store_id().clone())
            .ok_or_else(|| ObserveError::Recording("blueprint: no messages".into()))?;
        Ok((msgs, id))
    }

    /// Logs `node` (at `key`, which names it for its identifier); returns its blueprint path
    /// and id.
    fn log(
        &self,
        rec: &RecordingStream,
        node: &Node,
        key: &str,
    ) -> rerun::RecordingStreamResult<(String, [u8; 16])> {
        let id = uuid_of(&format!("{}/{key}", self.id));
        match node {
            Node::View(v) => {
                let path = format!("view/{}", uuid_text(&id));
                rec.log(
                    format!("{path}/ViewContents"),
                    &ViewContents::new(
                        v.contents.iter().map(|q| QueryExpression(q.clone().into())),
                    ),
                )?;
                rec.log(
                    path.as_str(),
                    &ViewBlueprint::new(ViewClass(v.class.id().into()))
                        .with_display_name(v.name.as_str())
                        .with_space_origin(v.origin.as_str()),
                )?;
                if let Some([x, y]) = v.bounds {
                    rec.log(
                        format!("{path}/VisualBounds2D"),
                        &VisualBounds2D::new(Range2D {
                            x_range: Range1D(x),
                            y_range: Range1D(y),
                        }),
                    )?;
                }
                if let Some(seconds) = v.window {
                    let ns = (seconds * 1e9) as i64;
                    rec.log(
                        format!("{path}/VisibleTimeRanges"),
                        &VisibleTimeRanges::new([VisibleTimeRange {
                            timeline: "sim_time".into(),
                            range: TimeRange {
                                start: TimeRangeBoundary::CursorRelative(TimeInt(-ns)),
                                end: TimeRangeBoundary::CursorRelative(TimeInt(0)),
                            },
                        }]),
                    )?;
                }
                Ok((path, id))
            }
            Node::Container(kind, children) => {
                let mut paths = Vec::new();
                for (i, (child, _)) in children.iter().enumerate() {
                    paths.push(self.log(rec, child, &format!("{key}/{i}"))?.0);
                }
                let path = format!("container/{}", uuid_text(&id));
                let shares = children.iter().map(|(_, s)| *s);
                let mut arch = ContainerBlueprint::new(*kind)
                    .with_contents(paths.iter().map(|p| IncludedContent(p.as_str().into())));
                arch = match kind {
                    ContainerKind::Horizontal => {
                        arch.with_col_shares(shares.map(ColumnShare::from))
                    }
                    ContainerKind::Vertical => arch.with_row_shares(shares.map(RowShare::from)),
                    _ => arch,
                };
                rec.log(path.as_str(), &arch)?;
                Ok((path, id))
            }
        }
    }

    /// Sends the layout on `rec` and makes it the recording's active and default layout.
    /// Sent again later (say, with bounds that frame the whole run), the newer values win.
    pub fn send(&self, rec: &RecordingStream) -> Result<(), ObserveError> {
        let (msgs, blueprint_id) = self.messages()?;
        rec.send_blueprint(
            msgs,
            BlueprintActivationCommand {
                blueprint_id,
                make_active: true,
                make_default: true,
            },
        );
        Ok(())
    }
}
