//! Writing a file through a temporary file in the same folder and a rename, so a
//! reader never sees half a file and a failed export leaves no partial output.

use crate::{ExportError, Result};
use std::io::Write;
use std::path::Path;

/// Writes what `fill` writes into `path`, atomically (temporary file + rename).
pub(crate) fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| ExportError::io(path, e))?;
    {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, tmp.as_file());
        fill(&mut w).map_err(|e| ExportError::io(path, e))?;
        w.flush().map_err(|e| ExportError::io(path, e))?;
    }
    tmp.persist(path)
        .map_err(|e| ExportError::io(path, e.error))?;
    Ok(())
}
