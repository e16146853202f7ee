//! Writing files: every file rom-train produces (model files, checkpoints, metrics, report,
//! dataset manifests) goes through [`write_atomic`], so a crash never leaves half a file.

use std::path::Path;

use crate::error::Error;

/// Writes `bytes` to `path` atomically (fom-sim's [`fom_sim::atomic_write`]: temporary file
/// in the same directory, synced, renamed; removed on failure), creating the parent
/// directory first.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
    }
    fom_sim::atomic_write(path, |w| std::io::Write::write_all(w, bytes))?;
    Ok(())
}
