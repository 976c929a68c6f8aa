//! Recorders: observers that write a run to files — the CSV time series, the Rerun recording
//! (`.rrd`, or a live viewer) and the MCAP file for Foxglove — and the choice of which files a
//! run writes and under which names ([`recorders`]). Every file is written under a partial
//! name and appears under its final name only complete ([`Partial`]).

mod csv;
mod files;
pub mod layout;
mod mcap;
mod partial;
mod recover;
mod rrd;
mod rrd_file;

pub use self::csv::{quoted, CsvRecorder};
pub use self::files::{check_dir, create_dir, recorders, Outputs, RunFiles};
pub use self::mcap::McapRecorder;
pub use self::partial::{partial_path, write_atomic, FolderLock, Partial};
pub use self::recover::{recover, Recovered};
pub use self::rrd::{
    close, open_stream, overlay_layout, run_layout, Bounds, RrdRecorder, RrdSink, SHEEP_COLOR,
    SHEPHERD_COLOR, TARGET_COLOR,
};
