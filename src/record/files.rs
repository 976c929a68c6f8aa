//! The files of one recorded run: which recorders to attach and where they write.

use std::path::{Path, PathBuf};

use std::fs::File;
use std::io::ErrorKind;

use super::dirs::{create_dir, unwritable};
use super::partial::Partial;
use super::{open_stream, CsvRecorder, McapRecorder, RrdRecorder, RrdSink};
use crate::error::{ConfigError, Error};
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
    /// The CSV holds every sheep's position (`output.csv_sheep`).
    pub csv_sheep: bool,
}

impl Outputs {
    /// Whether anything is written or streamed (a run that records nothing skips rendering
    /// its experiment's text and hashing it).
    pub fn records(&self) -> bool {
        self.csv || self.rrd || self.mcap || self.viewer.is_some()
    }

    /// Refuses, before the run, an output folder `dir` that cannot be one (a file) where files
    /// are written, and a viewer URL where no viewer answers: for a caller that reports
    /// before the run starts, so that bad input is refused before anything is printed.
    /// ([`recorders`] checks the viewer again when it connects.)
    pub fn check(&self, dir: &Path) -> Result<(), Error> {
        if self.csv || self.rrd || self.mcap {
            super::dirs::check_dir(dir)?;
        }
        if let Some(url) = &self.viewer {
            check_viewer(url)?;
        }
        Ok(())
    }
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
/// recordings. The stem is `name`, or `name-2`, … : the first whose files (final or partial)
/// do not exist, claimed by creating its partial files exclusively, so that two runs never
/// write the same file. With `force`, the stem is `name` and finished files are replaced.
/// Creates `dir`.
pub fn recorders(
    dir: &Path,
    name: &str,
    experiment_toml: &str,
    outputs: &Outputs,
) -> Result<(Vec<Box<dyn Observer>>, RunFiles), Error> {
    if let Some(url) = &outputs.viewer {
        check_viewer(url)?;
    }
    let exts: Vec<&str> = [
        (outputs.csv, "csv"),
        (outputs.rrd, "rrd"),
        (outputs.mcap, "mcap"),
    ]
    .into_iter()
    .filter_map(|(on, ext)| on.then_some(ext))
    .collect();
    let mut observers: Vec<Box<dyn Observer>> = Vec::new();
    let mut files = RunFiles::default();
    if exts.is_empty() && outputs.viewer.is_none() {
        return Ok((observers, files));
    }
    let (stem, mut claimed) = if exts.is_empty() {
        (name.to_string(), Vec::new())
    } else {
        create_dir(dir)?;
        claim(dir, name, &exts, outputs.force)?
    };
    let mut take = |ext: &str| {
        let i = exts.iter().position(|e| *e == ext)?;
        claimed[i].take()
    };
    if let Some((p, f)) = take("csv") {
        files.csv = Some(p.path().to_path_buf());
        observers.push(Box::new(
            CsvRecorder::claimed(p, f).with_sheep(outputs.csv_sheep),
        ));
    }
    let rrd = take("rrd");
    if rrd.is_some() || outputs.viewer.is_some() {
        let sink = RrdSink {
            file: rrd.as_ref().map(|(p, _)| p.partial().to_path_buf()),
            viewer: outputs.viewer.clone(),
        };
        let rec = open_stream(&sink, &stem, &stem)?;
        let mut recorder = RrdRecorder::new(rec, experiment_toml).with_run_layout(&stem);
        if let Some((p, f)) = rrd {
            drop(f); // the file sink opens it again
            files.rrd = Some(p.path().to_path_buf());
            recorder = recorder.publishing(p);
        }
        observers.push(Box::new(recorder));
    }
    if let Some((p, f)) = take("mcap") {
        files.mcap = Some(p.path().to_path_buf());
        observers.push(Box::new(McapRecorder::claimed(p, f, experiment_toml)));
    }
    Ok((observers, files))
}

/// A file claimed for writing, and its handle.
type Claimed = (Partial, File);

/// The first free stem among `name`, `name-2`, … and its claimed files, one per extension.
fn claim(
    dir: &Path,
    name: &str,
    exts: &[&str],
    force: bool,
) -> Result<(String, Vec<Option<Claimed>>), Error> {
    for k in 1u32.. {
        let stem = if k == 1 {
            name.to_string()
        } else {
            format!("{name}-{k}")
        };
        let mut got = Vec::new();
        for ext in exts {
            match Partial::create(&dir.join(format!("{stem}.{ext}")), force) {
                Ok(c) => got.push(Some(c)),
                Err(e) if e.source.kind() == ErrorKind::AlreadyExists && !force => break,
                Err(e) if e.source.kind() == ErrorKind::AlreadyExists => {
                    got.iter().flatten().for_each(|(p, _)| p.discard());
                    return Err(Error::output(
                        &e.path,
                        format!(
                            "{} is being written by another run (or was left by a killed one: \
                         remove it, or run without --force)",
                            e.path.display()
                        ),
                    ));
                }
                Err(e) => {
                    got.iter().flatten().for_each(|(p, _)| p.discard());
                    return Err(unwritable(dir, e));
                }
            }
        }
        if got.len() == exts.len() {
            return Ok((stem, got));
        }
        got.iter().flatten().for_each(|(p, _)| p.discard());
    }
    unreachable!("some stem is free")
}

/// Refuses a viewer URL that nothing listens on, before the run starts: a stream that cannot
/// connect would otherwise fail the run seconds in, with its files unfinished.
fn check_viewer(url: &str) -> Result<(), ConfigError> {
    use std::net::{TcpStream, ToSocketAddrs};
    let bad = |why: &str| ConfigError::new(format!("--viewer {url}: {why}"));
    let rest = url
        .split_once("://")
        .map(|(_, r)| r)
        .ok_or_else(|| bad("expected a URL like rerun+http://127.0.0.1:9876/proxy"))?;
    let authority = rest.split('/').next().unwrap_or_default();
    let addrs: Vec<_> = authority
        .to_socket_addrs()
        .map_err(|e| bad(&format!("cannot resolve {authority}: {e}")))?
        .collect();
    let timeout = std::time::Duration::from_secs(2);
    let Some(mut stream) = addrs
        .iter()
        .find_map(|a| TcpStream::connect_timeout(a, timeout).ok())
    else {
        return Err(bad(&format!(
            "no Rerun viewer listens at {authority} (start one with `rerun`)"
        )));
    };
    if speaks_http2(&mut stream, timeout) {
        Ok(())
    } else {
        Err(bad(&format!(
            "what listens at {authority} is not a Rerun viewer (it does not answer gRPC)"
        )))
    }
}

/// Whether the peer answers the HTTP/2 connection preface with a SETTINGS frame, as every
/// gRPC server (the Rerun viewer among them) does at once.
fn speaks_http2(stream: &mut std::net::TcpStream, timeout: std::time::Duration) -> bool {
    use std::io::{Read, Write};
    const PREFACE: &[u8] = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";
    // An empty SETTINGS frame: length 0, type 4, no flags, stream 0.
    const SETTINGS: [u8; 9] = [0, 0, 0, 4, 0, 0, 0, 0, 0];
    let mut head = [0u8; 9];
    stream.set_read_timeout(Some(timeout)).is_ok()
        && stream.write_all(PREFACE).is_ok()
        && stream.write_all(&SETTINGS).is_ok()
        && stream.read_exact(&mut head).is_ok()
        && head[3] == 4
}
