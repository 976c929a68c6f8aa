//! The files of one recorded run: which recorders to attach and where they write.

use std::path::{Path, PathBuf};

use super::{
    open_stream, run_blueprint, unused_stem, CsvRecorder, McapRecorder, RrdRecorder, RrdSink,
};
use crate::error::{ConfigError, Error, FileError};
use crate::observe::Observer;

/// Which files (and live viewer) a run writes.
#[derive(Debug, Clone, Default)]
pub struct Outputs {
    /// `<stem>.csv`.
    pub csv: bool,
    /// `<stem>.rrd`.
    pub rrd: bool,
    /// `<stem>.mcap`.
    pub mcap: bool,
    /// Stream to a running Rerun viewer at this gRPC URL.
    pub viewer: Option<String>,
    /// Overwrite existing files instead of choosing a fresh stem.
    pub force: bool,
}

/// Paths of the files a run writes.
#[derive(Debug, Clone, Default)]
pub struct RunFiles {
    /// CSV time series.
    pub csv: Option<PathBuf>,
    /// Rerun recording.
    pub rrd: Option<PathBuf>,
    /// MCAP recording.
    pub mcap: Option<PathBuf>,
}

impl RunFiles {
    /// The files, in a fixed order.
    pub fn iter(&self) -> impl Iterator<Item = &PathBuf> {
        [&self.csv, &self.rrd, &self.mcap].into_iter().flatten()
    }
}

/// Recorders for one run named `name` in `dir`, with `experiment_toml` stored in the
/// recordings. The stem is `name`, or `name-2`, … if any of its files exists (unless
/// `force`). Creates `dir`.
pub fn recorders(
    dir: &Path,
    name: &str,
    experiment_toml: &str,
    outputs: &Outputs,
) -> Result<(Vec<Box<dyn Observer>>, RunFiles), Error> {
    if let Some(url) = &outputs.viewer {
        check_viewer(url)?;
    }
    let mut exts = Vec::new();
    for (on, ext) in [
        (outputs.csv, "csv"),
        (outputs.rrd, "rrd"),
        (outputs.mcap, "mcap"),
    ] {
        if on {
            exts.push(ext);
        }
    }
    let mut observers: Vec<Box<dyn Observer>> = Vec::new();
    let mut files = RunFiles::default();
    if exts.is_empty() && outputs.viewer.is_none() {
        return Ok((observers, files));
    }
    if !exts.is_empty() {
        create_dir(dir)?;
    }
    let stem = if outputs.force {
        name.to_string()
    } else {
        unused_stem(dir, name, &exts)
    };
    let path = |ext: &str| dir.join(format!("{stem}.{ext}"));
    if outputs.csv {
        let p = path("csv");
        observers.push(Box::new(CsvRecorder::new(&p)));
        files.csv = Some(p);
    }
    if outputs.rrd || outputs.viewer.is_some() {
        let file = outputs.rrd.then(|| path("rrd"));
        let sink = RrdSink {
            file: file.clone(),
            viewer: outputs.viewer.clone(),
        };
        let rec = open_stream(&sink, &stem, &stem, run_blueprint())?;
        observers.push(Box::new(RrdRecorder::new(rec, "", experiment_toml, true)));
        files.rrd = file;
    }
    if outputs.mcap {
        let p = path("mcap");
        observers.push(Box::new(McapRecorder::new(&p, experiment_toml)));
        files.mcap = Some(p);
    }
    Ok((observers, files))
}

/// Refuses a viewer URL that nothing listens on, before the run starts: a stream that cannot
/// connect would otherwise fail the run seconds in, with its files unfinished.
fn check_viewer(url: &str) -> Result<(), ConfigError> {
    use std::net::{TcpStream, ToSocketAddrs};
    let bad = |why: &str| ConfigError(format!("--viewer {url}: {why}"));
    let rest = url
        .split_once("://")
        .map(|(_, r)| r)
        .ok_or_else(|| bad("expected a URL like rerun+http://127.0.0.1:9876/proxy"))?;
    let authority = rest.split('/').next().unwrap_or_default();
    let addrs: Vec<_> = authority
        .to_socket_addrs()
        .map_err(|e| bad(&format!("cannot resolve {authority}: {e}")))?
        .collect();
    let reachable = addrs
        .iter()
        .any(|a| TcpStream::connect_timeout(a, std::time::Duration::from_secs(2)).is_ok());
    if reachable {
        Ok(())
    } else {
        Err(bad(&format!(
            "no Rerun viewer listens at {authority} (start one with `rerun`)"
        )))
    }
}

/// Creates an output folder (and its parents); a path that exists but is not a folder, or
/// cannot be created, is an unusable output location.
pub fn create_dir(dir: &Path) -> Result<(), Error> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::output(format!(
            "{} is not a folder; give --out a folder",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| {
        if crate::error::is_disk_full(&e) {
            Error::File(FileError::new("create", dir, e))
        } else {
            Error::output(format!(
                "cannot create output folder {}: {e}",
                dir.display()
            ))
        }
    })
}

/// Writes `path` through a hidden `.partial` sibling and a rename, so a reader never sees half
/// a file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{}.partial", name.unwrap_or_default()));
    std::fs::write(&tmp, bytes).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        FileError::new("write", path, e)
    })?;
    std::fs::rename(&tmp, path).map_err(|e| FileError::new("rename", path, e))
}
