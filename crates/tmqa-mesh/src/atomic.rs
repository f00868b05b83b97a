use std::io::{BufWriter, Write};
use std::path::Path;

use crate::MeshError;

/// Writes a file through a temporary sibling and a rename, so that a reader (or a rerun of
/// an interrupted batch job) never sees a half-written file. Only a regular file (or
/// nothing) is replaced: the rename would otherwise put a file where a device node, a
/// folder or a socket was.
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), MeshError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if let Ok(existing) = std::fs::symlink_metadata(path) {
        if !existing.is_file() {
            let refused = std::io::Error::new(std::io::ErrorKind::AlreadyExists, "it exists and is not a regular file; not replacing it");
            return Err(MeshError::write(path, refused));
        }
    }
    let tmp = tempfile::Builder::new()
        .prefix(".tmqa-")
        .tempfile_in(dir)
        .map_err(|e| MeshError::write(dir, e))?;
    {
        let mut writer = BufWriter::new(tmp.as_file());
        write(&mut writer).map_err(|e| MeshError::write(path, e))?;
        writer.flush().map_err(|e| MeshError::write(path, e))?;
    }
    // Temporary files are created owner-only; the result is an ordinary shareable file.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(0o644)).map_err(|e| MeshError::write(path, e))?;
    }
    tmp.persist(path).map_err(|e| MeshError::write(path, e.error))?;
    Ok(())
}

/// [`atomic_write`] for a buffer that is already in memory.
pub fn atomic_write_bytes(path: &Path, bytes: &[u8]) -> Result<(), MeshError> {
    atomic_write(path, |w| w.write_all(bytes))
}
