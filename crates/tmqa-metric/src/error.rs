use std::path::PathBuf;

/// Everything that can go wrong while scoring, each variant saying whose fault it is.
#[derive(Debug, thiserror::Error)]
pub enum MetricError {
    /// A model file that cannot be read, is not ONNX, or does not follow the contract.
    #[error("model {}: {message}", path.display())]
    Model { path: PathBuf, message: String },
    /// An inference backend that cannot be used (library missing, wrong version, failed run).
    #[error("{backend}: {message}")]
    Backend {
        backend: &'static str,
        message: String,
    },
    /// Images or masks that cannot be scored together (sizes differ, no patch kept...).
    #[error("{0}")]
    Input(String),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl MetricError {
    /// True when the error comes from what the user gave (a model, images, a manifest)
    /// rather than from the machine: the CLI maps these to its bad-input exit code.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, Self::Model { .. } | Self::Input(_))
    }
}

pub type Result<T, E = MetricError> = std::result::Result<T, E>;
