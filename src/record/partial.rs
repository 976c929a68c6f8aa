//! Files that are complete under their final name: a file is written under a hidden
//! `.<name>.partial` sibling, created exclusively (so two writers never share one), and moved to
//! its final name only when finished — without replacing a file another writer put there
//! meanwhile. And folders that one writer holds at a time ([`FolderLock`]).

use std::fs::{File, OpenOptions};
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, FileError};

/// A file in progress: `partial` now, `path` once published.
#[derive(Debug)]
pub struct Partial {
    path: PathBuf,
    partial: PathBuf,
    overwrite: bool,
}

/// `dir/.name.partial` for `dir/name`.
pub fn partial_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{}.partial", name.unwrap_or_default()))
}

impl Partial {
    /// Claims `path`: creates its partial file exclusively. Fails with `AlreadyExists` if the
    /// partial exists (another writer, or one that was killed) or, unless `overwrite`, if
    /// `path` itself does.
    pub fn create(path: &Path, overwrite: bool) -> Result<(Partial, File), FileError> {
        Partial::create_via(path, partial_path(path), overwrite)
    }

    /// [`Partial::create`] through a partial file of another name.
    pub fn create_via(
        path: &Path,
        partial: PathBuf,
        overwrite: bool,
    ) -> Result<(Partial, File), FileError> {
        if !overwrite && path.exists() {
            return Err(FileError::new(
                "create",
                path,
                std::io::Error::new(ErrorKind::AlreadyExists, "the file exists"),
            ));
        }
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&partial)
            .map_err(|e| FileError::new("create", &partial, e))?;
        Ok((
            Partial {
                path: path.to_path_buf(),
                partial,
                overwrite,
            },
            file,
        ))
    }

    /// Claims `path` in a folder this process holds ([`FolderLock`]): a partial file found
    /// there was left by a writer that died, and is replaced.
    pub fn create_held(path: &Path) -> Result<(Partial, File), FileError> {
        let _ = std::fs::remove_file(partial_path(path));
        Partial::create(path, true)
    }

    /// Where the file is written until it is complete.
    pub fn partial(&self) -> &Path {
        &self.partial
    }

    /// Its final name.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether publishing replaces a file of the final name.
    pub fn overwrites(&self) -> bool {
        self.overwrite
    }

    /// A second partial file for the same final name, `.<name>.finishing`, into which the
    /// finished file is rewritten from this one (the recorders reorder and rechunk at the end).
    pub fn create_finishing(&self) -> Result<(Partial, File), FileError> {
        let name = self
            .path()
            .file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default();
        let finishing = self.path().with_file_name(format!(".{name}.finishing"));
        Partial::create_via(self.path(), finishing, self.overwrite)
    }

    /// Moves the finished file to its final name. Without `overwrite`, a file that appeared
    /// there meanwhile is not replaced (the link fails) and the partial file stays.
    pub fn publish(&self) -> Result<(), FileError> {
        if self.overwrite {
            return std::fs::rename(&self.partial, &self.path)
                .map_err(|e| FileError::new("rename", &self.path, e));
        }
        match std::fs::hard_link(&self.partial, &self.path) {
            Ok(()) => std::fs::remove_file(&self.partial)
                .map_err(|e| FileError::new("remove", &self.partial, e)),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => {
                Err(FileError::new("publish", &self.path, e))
            }
            // A file system without hard links: rename, having checked the name is free.
            Err(_) if !self.path.exists() => std::fs::rename(&self.partial, &self.path)
                .map_err(|e| FileError::new("rename", &self.path, e)),
            Err(e) => Err(FileError::new("publish", &self.path, e)),
        }
    }

    /// Gives the claim up: removes the partial file.
    pub fn discard(&self) {
        let _ = std::fs::remove_file(&self.partial);
    }
}

/// Writes `path` (in a folder this process holds) completely or not at all: through a partial
/// file and a rename, which replaces an older version of the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let (p, mut f) = Partial::create_held(path)?;
    let written = f.write_all(bytes).and_then(|_| f.sync_data());
    drop(f);
    if let Err(e) = written {
        p.discard();
        return Err(FileError::new("write", path, e));
    }
    p.publish()
}

/// A folder held by one writer (a sweep, a comparison, …): `DIR/.shepherd.lock` names the
/// holder (process and host) and is removed when the lock is dropped. A lock left by a dead
/// process of this host is taken over.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
    /// The folder, if [`FolderLock::create`] made it: removed again with the lock if the
    /// work failed before writing anything into it.
    created: Option<PathBuf>,
}

/// The name of this host (for lock files; `unknown` if it cannot be read).
fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into())
}

fn alive(pid: u32) -> bool {
    !Path::new("/proc").is_dir() || Path::new(&format!("/proc/{pid}")).exists()
}

impl FolderLock {
    /// Creates `dir` if need be and takes its lock for `what`. A folder made here and still
    /// empty when the lock is dropped (the work failed before writing) is removed, so a
    /// refused or failed study leaves nothing behind.
    pub fn create(dir: &Path, what: &str) -> Result<FolderLock, Error> {
        let existed = dir.exists();
        super::dirs::create_dir(dir)?;
        let mut lock = FolderLock::acquire(dir, what);
        if let Ok(l) = &mut lock {
            l.created = (!existed).then(|| dir.to_path_buf());
        } else if !existed {
            let _ = std::fs::remove_dir(dir);
        }
        lock
    }

    /// Takes the lock of `dir` (which must exist) for `what` (e.g. "sweep").
    pub fn acquire(dir: &Path, what: &str) -> Result<FolderLock, Error> {
        let path = dir.join(".shepherd.lock");
        let me = format!("{} {} {what}\n", std::process::id(), host());
        for _ in 0..2 {
            match OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    f.write_all(me.as_bytes())
                        .map_err(|e| FileError::new("write", &path, e))?;
                    return Ok(FolderLock {
                        path,
                        created: None,
                    });
                }
                Err(e) if e.kind() == ErrorKind::AlreadyExists => {
                    let held = std::fs::read_to_string(&path).unwrap_or_default();
                    let mut it = held.split_whitespace();
                    let pid = it.next().and_then(|p| p.parse::<u32>().ok());
                    let their_host = it.next().unwrap_or("?").to_string();
                    let their_what = it.next().unwrap_or("shepherd").to_string();
                    match pid {
                        // Dead on this host (or never written completely): stale.
                        Some(pid) if their_host == host() && !alive(pid) => {
                            let _ = std::fs::remove_file(&path);
                        }
                        None if held.is_empty() => {
                            let _ = std::fs::remove_file(&path);
                        }
                        _ => {
                            return Err(Error::output(dir, format!(
                                "{} is in use by another shepherd {their_what} (pid {}, host {their_host}); \
                                 wait for it to finish, or remove {} if that process is gone",
                                dir.display(),
                                pid.map_or("?".to_string(), |p| p.to_string()),
                                path.display()
                            )))
                        }
                    }
                }
                Err(e) => {
                    return Err(super::dirs::unwritable(
                        dir,
                        FileError::new("create", &path, e),
                    ))
                }
            }
        }
        Err(Error::output(
            &path,
            format!(
                "cannot take the lock {} (it keeps reappearing)",
                path.display()
            ),
        ))
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
        if let Some(dir) = &self.created {
            // Fails, as it should, unless the folder is empty.
            let _ = std::fs::remove_dir(dir);
        }
    }
}
