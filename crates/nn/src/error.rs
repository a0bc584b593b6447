//! The one error type of `bridgerecon-nn`.

use std::path::PathBuf;

/// Everything that can go wrong finding ONNX Runtime, reading and checking a model
/// bundle, or running a network.
///
/// Messages say what was expected, what was found, and where (the file, the
/// manifest key, the network and tensor name).
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// The ONNX Runtime library could not be found or loaded.
    #[error("ONNX Runtime: {0}")]
    Runtime(String),
    /// An operating-system I/O error on a named file.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A bundle that does not match docs/model-bundle.md: `path` is the file,
    /// `key` the manifest key or network/tensor name.
    #[error("{path}: {key}: {message}")]
    Bundle {
        path: PathBuf,
        key: String,
        message: String,
    },
    /// A network run that failed or returned something unexpected.
    #[error("network {network:?}: {message}")]
    Run { network: String, message: String },
    /// An argument that cannot be used (wrong tensor length, empty batch, ...).
    #[error("invalid input: {0}")]
    Invalid(String),
}

impl NnError {
    pub(crate) fn bundle(
        path: impl Into<PathBuf>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        NnError::Bundle {
            path: path.into(),
            key: key.into(),
            message: message.into(),
        }
    }
    pub(crate) fn run(network: impl Into<String>, message: impl std::fmt::Display) -> Self {
        NnError::Run {
            network: network.into(),
            message: message.to_string(),
        }
    }
}

/// `Result` with [`NnError`].
pub type Result<T> = std::result::Result<T, NnError>;
