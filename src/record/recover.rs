//! Finishing a recording that was cut short (a killed run leaves `.<name>.partial` files):
//! everything that reached the disk up to the cut is read with the format's own reader and
//! written again as a complete file under the final name (`shepherd recover`).
//!
//! `.rrd`: the messages up to the first undecodable one, re-encoded with a footer. `.mcap`:
//! the messages of every complete chunk and the metadata records, with a summary and indexes.
//! `.csv`: the complete rows.

use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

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
        ConfigError::new(format!(
            "{}: not a partial recording (expected a name like .fig1a.rrd.partial)",
            partial.display()
        ))
    })?;
    let bad =
        |e: std::io::Error| ConfigError::new(format!("cannot read {}: {e}", partial.display()));
    let ext = target.extension().and_then(|e| e.to_str()).unwrap_or("");
    if !matches!(ext, "rrd" | "mcap" | "csv") {
        return Err(ConfigError::new(format!(
            "{}: recover finishes .rrd, .mcap and .csv recordings",
            partial.display()
        ))
        .into());
    }
    // A file that does not start as the format does is not ours to finish (a wrong path, a
    // damaged disk): refused, and left as it is. One cut inside its first bytes is.
    let (magic, format): (&[u8], &str) = match ext {
        "rrd" => (b"RRF2", "a Rerun"),
        "mcap" => (b"\x89MCAP0\r\n", "an MCAP"),
        _ => (b"t,", "a shepherd CSV"),
    };
    let mut head = Vec::with_capacity(magic.len());
    File::open(partial)
        .and_then(|f| f.take(magic.len() as u64).read_to_end(&mut head))
        .map_err(bad)?;
    if !magic.starts_with(&head) {
        return Err(ConfigError::new(format!(
            "{}: not {format} recording (it does not start as one); nothing written, the file is left as it is",
            partial.display()
        ))
        .into());
    }
    let (out, file) = claim(&target)?;
    let written = match ext {
        "rrd" => super::rrd_file::rewrite(partial, file, out.path(), true),
        "mcap" => super::mcap::rewrite(partial, file, out.path(), true),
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

fn csv(partial: &Path, mut out: File, path: &Path) -> Result<usize, Error> {
    let text = std::fs::read_to_string(partial)
        .map_err(|e| ConfigError::new(format!("cannot read {}: {e}", partial.display())))?;
    // Complete lines only: a row cut by the kill is dropped.
    let end = text.rfind('\n').map_or(0, |i| i + 1);
    out.write_all(&text.as_bytes()[..end])
        .map_err(|e| FileError::new("write", path, e))?;
    Ok(text[..end].lines().count().saturating_sub(1))
}
