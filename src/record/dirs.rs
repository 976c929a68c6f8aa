//! Output folders: a path that must be a folder, its creation, and the error of one that
//! cannot be written into. Every recorder and study checks its folder here before any work.

use std::path::Path;

use crate::error::{Error, FileError};

/// The error of a file that could not be made in the output folder `dir` before any work
/// (a claimed partial file, a lock): the folder cannot be written into, an unusable output
/// location named as the folder the user gave (not the hidden file), unless the disk is full
/// (a failure to write, as during the work).
pub(crate) fn unwritable(dir: &Path, e: FileError) -> Error {
    if e.is_disk_full() {
        return e.into();
    }
    Error::output(
        dir,
        format!(
            "cannot write into output folder {}: {}",
            dir.display(),
            e.source
        ),
    )
}

/// Refuses a path that exists but is not a folder (before any work is done).
pub fn check_dir(dir: &Path) -> Result<(), Error> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::output(
            dir,
            format!("{} is not a folder; give --out a folder", dir.display()),
        ));
    }
    Ok(())
}

/// Creates an output folder (and its parents); a path that exists but is not a folder, or
/// cannot be created, is an unusable output location.
pub fn create_dir(dir: &Path) -> Result<(), Error> {
    check_dir(dir)?;
    std::fs::create_dir_all(dir).map_err(|e| {
        if crate::error::is_disk_full(&e) {
            Error::File(FileError::new("create", dir, e))
        } else {
            Error::output(
                dir,
                format!("cannot create output folder {}: {e}", dir.display()),
            )
        }
    })
}
