//! Recorders: observers that write a run to files — the CSV time series, the Rerun recording
//! (`.rrd`, or a live viewer) and the MCAP file for Foxglove — and the choice of which files a
//! run writes and under which names ([`recorders`]).

mod csv;
mod files;
mod mcap;
mod rrd;

pub use self::csv::{unused_path, unused_stem, CsvRecorder};
pub use self::files::{create_dir, recorders, write_atomic, Outputs, RunFiles};
pub use self::mcap::McapRecorder;
pub use self::rrd::{
    open_stream, overlay_blueprint, run_blueprint, RrdRecorder, RrdSink, SHEEP_COLOR,
    SHEPHERD_COLOR, TARGET_COLOR,
};
