use std::path::PathBuf;

/// Everything that can go wrong while reading or writing a mesh. Each variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    // Not a `#[source]`: the message already says it, and error chains would repeat it.
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}{}: {message}", line_suffix(*.line))]
    Parse {
        path: PathBuf,
        line: Option<usize>,
        message: String,
    },
    #[error("{path}: the mesh is empty ({message})")]
    Empty { path: PathBuf, message: String },
    #[error("{mtl}: texture '{texture}' of material '{material}' cannot be read: {reason}")]
    Texture {
        mtl: PathBuf,
        material: String,
        texture: PathBuf,
        reason: String,
    },
    /// Writing an output failed: not the input's fault (exit code 1, not 3).
    #[error("cannot write {path}: {error}")]
    Write {
        path: PathBuf,
        error: std::io::Error,
    },
}

fn line_suffix(line: Option<usize>) -> String {
    line.map(|l| format!(":{l}")).unwrap_or_default()
}

impl MeshError {
    /// Whether the error is in the data read (as opposed to writing an output).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, MeshError::Write { .. })
    }

    pub(crate) fn write(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        MeshError::Write {
            path: path.into(),
            error: source,
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        MeshError::Io {
            path: path.into(),
            error: source,
        }
    }
}
