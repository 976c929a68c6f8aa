//! Studies built from many runs: parameter sweeps (Fig. 2), the paper's figures and claims.

pub mod claims;
pub mod compare;
pub mod figures;
pub mod stats;
pub mod sweep;

/// Writes `path` through a temporary sibling and a rename, so a reader never sees half a file.
pub(crate) fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, bytes)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}
