//! Errors, typed by what went wrong and where, and the exit-code contract of the command line
//! ([`Error::exit_code`], documented in docs/guide/getting-started.md).
//!
//! Stopping a run is not an error (it is a [`crate::run::StopReason`]); these are the things
//! that keep a command from doing its work: bad input, an unusable output location, a file
//! that cannot be written, a study whose result cannot be computed, an interrupt.

use std::path::{Path, PathBuf};

/// Exit code: a checked condition fails (`check`), or a study could not compute its result.
pub const EXIT_FAILED: u8 = 1;
/// Exit code: bad input, usage or output location; found before any work, nothing written.
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code: the run failed (non-finite state, step limit, solver failure, or its control
/// law failed).
pub const EXIT_NUMERICAL: u8 = 3;
/// Exit code: an output could not be written (disk full, I/O error); nothing incomplete is
/// left under a final name.
pub const EXIT_WRITE_FAILED: u8 = 4;
/// Exit code: interrupted by Ctrl-C (the files are finished).
pub const EXIT_INTERRUPTED: u8 = 130;

/// A number in a message: as written (`0.5`, `200`) unless it is very large or very small,
/// then in exponent form (`1e308`, where `{}` would print 309 digits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-4..1e15).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// A bad experiment, flag or file. Its message is one line that names the problem; `key` is
/// the experiment key it concerns, where there is one (`model.K1`, `controller.c1`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct ConfigError {
    /// The one-line message.
    pub message: String,
    /// The experiment key it concerns, if any.
    pub key: Option<String>,
}

impl ConfigError {
    /// A config error with this message.
    pub fn new(msg: impl Into<String>) -> Self {
        ConfigError {
            message: msg.into(),
            key: None,
        }
    }

    /// A config error about experiment key `key`.
    pub fn at(key: &str, msg: impl Into<String>) -> Self {
        ConfigError {
            message: msg.into(),
            key: Some(key.to_string()),
        }
    }
}

/// A file that could not be read, written, created or renamed.
#[derive(Debug, thiserror::Error)]
#[error("cannot {op} {}: {}", path.display(), describe_io(source))]
pub struct FileError {
    /// What was being done: "write", "create", "rename", "read", ….
    pub op: &'static str,
    /// The file.
    pub path: PathBuf,
    /// The cause.
    #[source]
    pub source: std::io::Error,
}

impl FileError {
    /// `op` on `path` failed with `source`.
    pub fn new(op: &'static str, path: impl AsRef<Path>, source: std::io::Error) -> Self {
        FileError {
            op,
            path: path.as_ref().to_path_buf(),
            source,
        }
    }

    /// Whether the disk (or the quota) is full.
    pub fn is_disk_full(&self) -> bool {
        is_disk_full(&self.source)
    }
}

/// Whether an I/O error means no space is left (ENOSPC, EDQUOT), also where it wraps the
/// writer's error (a compressing writer reports the file's failure inside its own error).
pub fn is_disk_full(e: &std::io::Error) -> bool {
    if matches!(
        e.kind(),
        std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded
    ) || matches!(e.raw_os_error(), Some(28) | Some(122))
    {
        return true;
    }
    let mut inner = e.get_ref().map(|i| i as &(dyn std::error::Error + 'static));
    while let Some(i) = inner {
        if let Some(io) = i.downcast_ref::<std::io::Error>() {
            return is_disk_full(io);
        }
        inner = i.source();
    }
    // A writer that kept only the text of the file's error (the MCAP writer's, on some paths):
    // the OS's own words for ENOSPC and EDQUOT end with their codes.
    let text = e.to_string();
    text.ends_with("(os error 28)") || text.ends_with("(os error 122)")
}

fn describe_io(e: &std::io::Error) -> String {
    if is_disk_full(e) {
        "no space left on the device (disk full)".to_string()
    } else {
        e.to_string()
    }
}

/// A recorder could not do its work.
#[derive(Debug, thiserror::Error)]
pub enum ObserveError {
    /// A file of the recording could not be written.
    #[error(transparent)]
    File(#[from] FileError),
    /// The recording library failed, or a viewer could not be reached.
    #[error("{0}")]
    Recording(String),
}

impl ObserveError {
    /// The file error inside, if any.
    pub fn file(&self) -> Option<&FileError> {
        match self {
            ObserveError::File(f) => Some(f),
            ObserveError::Recording(_) => None,
        }
    }
}

/// A run could not be carried out (not a failure of the run: those end in a summary, with a
/// failing stop reason).
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// An observer failed, e.g. a file could not be written.
    #[error("recording failed: {0}")]
    Observer(#[from] ObserveError),
}

/// Everything a command can fail with.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input: an experiment, a flag, a file that cannot be read.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The output location `path` cannot be used (a file where a folder should be, a folder
    /// held by another sweep or by another writer).
    #[error("{message}")]
    Output {
        /// The file or folder.
        path: PathBuf,
        /// One line naming it and the problem.
        message: String,
    },
    /// A file could not be written.
    #[error(transparent)]
    File(#[from] FileError),
    /// A run could not be carried out (its recording failed).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A recorder failed before or outside a run.
    #[error(transparent)]
    Observe(#[from] ObserveError),
    /// A study could not compute its result (its message says why).
    #[error("{0}")]
    Study(String),
    /// The run failed numerically at `time` (its message says when and why).
    #[error("the run failed numerically: {message}")]
    Numerical {
        /// Simulated time at which the run stopped.
        time: f64,
        /// What failed, and when.
        message: String,
    },
    /// The run's control law failed at `time`: it raised or panicked, or returned a
    /// non-finite velocity (its message names the law and says when).
    #[error("the run failed: {message}")]
    Law {
        /// Simulated time at which the run stopped.
        time: f64,
        /// What the law did, and when.
        message: String,
    },
    /// Ctrl-C ended the work; what was finished is kept.
    #[error("{0}")]
    Interrupted(String),
    /// A worker thread stopped without answering (a panic inside it: a bug, reported).
    #[error("{0}")]
    Worker(String),
}

impl Error {
    /// An unusable output location `path`.
    pub fn output(path: impl AsRef<Path>, msg: impl Into<String>) -> Self {
        Error::Output {
            path: path.as_ref().to_path_buf(),
            message: msg.into(),
        }
    }

    /// The file or folder an output error concerns, if this is one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            Error::Output { path, .. } => Some(path),
            Error::File(f) => Some(&f.path),
            Error::Observe(o) | Error::Sim(SimError::Observer(o)) => {
                o.file().map(|f| f.path.as_path())
            }
            _ => None,
        }
    }

    /// A study that could not compute its result.
    pub fn study(msg: impl Into<String>) -> Self {
        Error::Study(msg.into())
    }

    /// The exit code of the command line's contract (docs/guide/getting-started.md, "Exit codes").
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Config(_) | Error::Output { .. } => EXIT_BAD_INPUT,
            Error::Interrupted(_) => EXIT_INTERRUPTED,
            Error::Study(_) | Error::Worker(_) => EXIT_FAILED,
            Error::Numerical { .. } | Error::Law { .. } => EXIT_NUMERICAL,
            // A recording that could not be written, to a file or to a viewer.
            Error::File(_) | Error::Sim(_) | Error::Observe(_) => EXIT_WRITE_FAILED,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{is_disk_full, Num};
    use std::io::{Error, ErrorKind};

    #[test]
    fn a_full_disk_is_seen_however_a_writer_wraps_it() {
        let enospc = || Error::from_raw_os_error(28);
        assert!(is_disk_full(&enospc()));
        assert!(is_disk_full(&Error::from(ErrorKind::StorageFull)));
        // Wrapped as the cause of another error, and kept only as text.
        assert!(is_disk_full(&Error::other(enospc())));
        assert!(is_disk_full(&Error::other(enospc().to_string())));
        assert!(!is_disk_full(&Error::from_raw_os_error(13)));
        assert!(!is_disk_full(&Error::other("a compressor failed")));
    }

    #[test]
    fn a_number_in_a_message_is_short_at_any_magnitude() {
        let shown = |v: f64| Num(v).to_string();
        assert_eq!(shown(0.5), "0.5");
        assert_eq!(shown(200.0), "200");
        assert_eq!(shown(0.0), "0");
        assert_eq!(shown(-1e-9), "-1e-9");
        assert_eq!(shown(1e308), "1e308");
        assert_eq!(shown(f64::NAN), "NaN");
        assert_eq!(shown(f64::NEG_INFINITY), "-inf");
    }
}
