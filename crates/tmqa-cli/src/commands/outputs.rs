//! The rule every command follows before it writes: never over one of its inputs, never over
//! anything that is not a regular file (a folder, a device, a symbolic link, which the atomic
//! rename would replace rather than write through), never two outputs onto one path.
//! Refusals are usage errors (exit code 2), found before any work is done where the outputs
//! are known then.

use std::path::{Path, PathBuf};

use anyhow::anyhow;
use tmqa_mesh::Mesh;

use crate::exit::Usage;

/// The files a command reads: those it was given plus those its meshes were read from.
#[derive(Default)]
pub struct Inputs {
    files: Vec<PathBuf>,
}

impl Inputs {
    pub fn new<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Self {
        let mut inputs = Inputs::default();
        inputs
            .files
            .extend(paths.into_iter().map(Path::to_path_buf));
        inputs
    }

    pub fn add_mesh(&mut self, mesh: &Mesh) {
        self.add_files(mesh.source_files.iter().cloned());
    }

    pub fn add_files(&mut self, files: impl IntoIterator<Item = PathBuf>) {
        self.files.extend(files);
    }

    /// Refuses `output` if it is one of the inputs (the same file, by any path or hard link)
    /// or exists and is not a regular file (a folder, a device such as /dev/full, a symbolic
    /// link).
    pub fn check(&self, output: &Path) -> anyhow::Result<()> {
        let refuse = |why: String| {
            Err(anyhow!("{}: {why}; not writing there", output.display()).context(Usage))
        };
        let Ok(meta) = std::fs::symlink_metadata(output) else {
            return Ok(());
        };
        if meta.file_type().is_symlink() {
            return refuse(
                "is a symbolic link (an output replaces it, never writes through it)".into(),
            );
        }
        if !meta.is_file() {
            return refuse("exists and is not a regular file".into());
        }
        if let Some(input) = self.files.iter().find(|input| same_file(input, &meta)) {
            return refuse(format!("is an input of this command ({})", input.display()));
        }
        Ok(())
    }

    /// [`Inputs::check`] for every output, and no two outputs onto the same path (the second
    /// would replace the first).
    pub fn check_all<'a>(&self, outputs: impl IntoIterator<Item = &'a Path>) -> anyhow::Result<()> {
        let mut seen: Vec<(PathBuf, &Path)> = Vec::new();
        for output in outputs {
            self.check(output)?;
            let absolute = std::path::absolute(output).unwrap_or_else(|_| output.to_path_buf());
            if let Some((_, first)) = seen.iter().find(|(a, _)| *a == absolute) {
                return Err(anyhow!(
                    "{}: two outputs of this command would be written there ({} and {}): name them apart",
                    output.display(),
                    first.display(),
                    output.display()
                )
                .context(Usage));
            }
            seen.push((absolute, output));
        }
        Ok(())
    }
}

#[cfg(unix)]
fn same_file(input: &Path, output: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(input).is_ok_and(|m| m.dev() == output.dev() && m.ino() == output.ino())
}

#[cfg(not(unix))]
fn same_file(input: &Path, output: &std::fs::Metadata) -> bool {
    std::fs::metadata(input)
        .is_ok_and(|m| m.len() == output.len() && m.modified().ok() == output.modified().ok())
}
