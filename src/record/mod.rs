//! Recorders: observers that write a run to files — the CSV time series, the Rerun recording
//! (`.rrd`, or a live viewer) and the MCAP file for Foxglove — and the choice of which files a
//! run writes and under which names ([`recorders`]). Every file is written under a partial
//! name and appears under its final name only complete ([`Partial`]).
//!
//! ```
//! use shepherd::config::Experiment;
//! use shepherd::record::Outputs;
//! use shepherd::run::{run_experiment, RunRequest};
//! let dir = tempfile::tempdir().unwrap();
//! let exp = Experiment::load(None, &["run.t_max=1.0".into()]).unwrap();
//! let outputs = Outputs { csv: true, rrd: false, mcap: true, ..Outputs::default() };
//! let request = RunRequest { outputs, dir: Some(dir.path().into()), ..RunRequest::default() };
//! let files = run_experiment(&exp, request).unwrap().files;
//! let csv = std::fs::read_to_string(files.csv.unwrap()).unwrap();
//! // A header, the grid t = 0, 0.05, …, 1 and the sliding entry's own sample.
//! assert!(csv.starts_with("t,") && csv.lines().filter(|l| l.contains(",grid,")).count() == 21);
//! assert!(files.mcap.unwrap().ends_with("fig1a.mcap"));
//! ```

pub mod blueprint;
mod csv;
mod dirs;
mod files;
mod mcap;
mod mcap_read;
mod partial;
mod recover;
mod rrd;
mod rrd_file;
mod saved;
mod table;

pub use self::csv::{read_csv, CsvRecorder};
pub use self::dirs::{check_dir, create_dir};
pub use self::files::{recorders, Outputs, RunFiles};
pub use self::mcap::McapRecorder;
pub use self::mcap_read::read_mcap;
pub use self::partial::{partial_path, write_atomic, FolderLock, Partial};
pub use self::recover::{recover, Recovered};
pub use self::rrd::{
    close, lead_names, open_stream, overlay_layout, run_layout, Bounds, RrdRecorder, RrdSink,
};
pub use self::saved::{read_run, Recorded, RecordedEvent, SavedRun, SavedSummary};
pub use self::table::{plain, Field, Table, Values};
