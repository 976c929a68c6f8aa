//! Finishing a recording that was cut short (a killed run leaves `.<name>.partial` files):
//! everything that reached the disk up to the cut is read with the format's own reader and
//! written again as a complete file under the final name (`shepherd recover`).
//!
//! `.rrd`: the messages up to the first undecodable one, re-encoded with a footer. `.mcap`:
//! the messages of every complete chunk and the metadata records, with a summary and indexes.
//! `.csv`: the complete rows.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use mcap::{Compression, MessageStream, WriteOptions};
use rerun::external::re_log_encoding::{CrateVersion, DecoderApp, Encoder, EncodingOptions};
use rerun::log::LogMsg;

use super::partial::Partial;
use crate::error::{ConfigError, Error, FileError};

/// A recovered file: where it went and how many messages (rows) it holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    /// The complete file.
    pub path: PathBuf,
    /// Messages (or CSV rows) carried over.
    pub messages: usize,
}

/// The final name of a partial file: `dir/.fig1a.rrd.partial` → `dir/fig1a.rrd`.
fn final_name(partial: &Path) -> Option<PathBuf> {
    let name = partial.file_name()?.to_str()?;
    let inner = name.strip_prefix('.')?.strip_suffix(".partial")?;
    Some(partial.with_file_name(inner))
}

/// Claims the final name, or `<stem>-recovered.<ext>`, `<stem>-recovered-2.<ext>`, … if taken.
fn claim(path: &Path) -> Result<(Partial, File), Error> {
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("recording");
    let ext = path.extension().and_then(|s| s.to_str()).unwrap_or("");
    for k in 0u32.. {
        let candidate = match k {
            0 => path.to_path_buf(),
            1 => path.with_file_name(format!("{stem}-recovered.{ext}")),
            k => path.with_file_name(format!("{stem}-recovered-{k}.{ext}")),
        };
        // Not through the usual partial name: that is the file being recovered.
        let via = candidate.with_extension(format!("{ext}.recovering"));
        match Partial::create_via(&candidate, via, false) {
            Ok(c) => return Ok(c),
            Err(e) if e.source.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e.into()),
        }
    }
    unreachable!("some name is free")
}

/// Finishes the partial file `partial` (a `.rrd`, `.mcap` or `.csv` recording) and removes it.
pub fn recover(partial: &Path) -> Result<Recovered, Error> {
    let target = final_name(partial).ok_or_else(|| {
        ConfigError(format!(
            "{}: not a partial recording (expected a name like .fig1a.rrd.partial)",
            partial.display()
        ))
    })?;
    let bad = |e: std::io::Error| ConfigError(format!("cannot read {}: {e}", partial.display()));
    let ext = target.extension().and_then(|e| e.to_str()).unwrap_or("");
    if !matches!(ext, "rrd" | "mcap" | "csv") {
        return Err(ConfigError(format!(
            "{}: recover finishes .rrd, .mcap and .csv recordings",
            partial.display()
        ))
        .into());
    }
    let input = File::open(partial).map_err(bad)?;
    let (out, file) = claim(&target)?;
    let written = match ext {
        "rrd" => rrd(input, file, out.path()),
        "mcap" => mcap(partial, file, out.path()),
        _ => csv(partial, file, out.path()),
    };
    match written {
        Ok(messages) => {
            out.publish()?;
            // Everything the partial file held that can be read is in the new one.
            let _ = std::fs::remove_file(partial);
            Ok(Recovered {
                path: out.path().to_path_buf(),
                messages,
            })
        }
        Err(e) => {
            out.discard();
            Err(e)
        }
    }
}

fn rrd(input: File, out: File, path: &Path) -> Result<usize, Error> {
    let failed = |e: &dyn std::fmt::Display| {
        FileError::new("write", path, std::io::Error::other(e.to_string()))
    };
    let mut enc = Encoder::new_eager(
        CrateVersion::LOCAL,
        EncodingOptions::PROTOBUF_COMPRESSED,
        BufWriter::new(out),
    )
    .map_err(|e| failed(&e))?;
    let mut n = 0;
    for msg in DecoderApp::decode_lazy(BufReader::new(input)) {
        let Ok(msg): Result<LogMsg, _> = msg else {
            break; // the cut
        };
        enc.append(&msg).map_err(|e| failed(&e))?;
        n += 1;
    }
    enc.finish().map_err(|e| failed(&e))?;
    let mut w = enc.into_inner().map_err(|e| failed(&e))?;
    w.flush().map_err(|e| FileError::new("write", path, e))?;
    Ok(n)
}

fn mcap(partial: &Path, out: File, path: &Path) -> Result<usize, Error> {
    let bytes = std::fs::read(partial)
        .map_err(|e| ConfigError(format!("cannot read {}: {e}", partial.display())))?;
    let failed = |e: mcap::McapError| match e {
        mcap::McapError::Io(e) => FileError::new("write", path, e),
        e => FileError::new("write", path, std::io::Error::other(e.to_string())),
    };
    let options = enumset::enum_set!(mcap::read::Options::IgnoreEndMagic);
    let mut w = WriteOptions::new()
        .compression(Some(Compression::Lz4))
        .profile("")
        .library(concat!(
            "shepherd ",
            env!("CARGO_PKG_VERSION"),
            " (recovered)"
        ))
        .create(BufWriter::new(out))
        .map_err(failed)?;
    // Metadata records lie between chunks; read them up to the cut.
    if let Ok(records) = mcap::read::LinearReader::new_with_options(&bytes, options) {
        for r in records {
            match r {
                Ok(mcap::records::Record::Metadata(m)) => w.write_metadata(&m).map_err(failed)?,
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }
    let mut channels: HashMap<u16, u16> = HashMap::new();
    let mut n = 0;
    let stream = MessageStream::new_with_options(&bytes, options)
        .map_err(|e| ConfigError(format!("{}: not an MCAP file ({e})", partial.display())))?;
    for m in stream {
        let Ok(m) = m else {
            break; // the cut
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

fn csv(partial: &Path, mut out: File, path: &Path) -> Result<usize, Error> {
    let text = std::fs::read_to_string(partial)
        .map_err(|e| ConfigError(format!("cannot read {}: {e}", partial.display())))?;
    // Complete lines only: a row cut by the kill is dropped.
    let end = text.rfind('\n').map_or(0, |i| i + 1);
    out.write_all(&text.as_bytes()[..end])
        .map_err(|e| FileError::new("write", path, e))?;
    Ok(text[..end].lines().count().saturating_sub(1))
}
