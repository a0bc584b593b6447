use std::path::PathBuf;

/// The one error type of `bridgerecon-geom`.
///
/// Messages say what was expected, what was found, and where (file, line, byte).
#[derive(Debug, thiserror::Error)]
pub enum GeomError {
    /// An operating-system I/O error on a named file.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file whose content does not parse; `location` names the line, element or byte.
    #[error("{path}: {location}: {message}")]
    Parse {
        path: PathBuf,
        location: String,
        message: String,
    },
    /// A file format or feature we do not support.
    #[error("{path}: unsupported: {message}")]
    Unsupported { path: PathBuf, message: String },
    /// An argument that cannot be used (empty cloud, NaN, wrong parameter count, ...).
    #[error("invalid input: {0}")]
    Invalid(String),
    /// A workspace folder that lacks what is needed.
    #[error("{path}: {message}")]
    Workspace { path: PathBuf, message: String },
}

/// `Result` with [`GeomError`].
pub type Result<T> = std::result::Result<T, GeomError>;

impl GeomError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        GeomError::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn parse(
        path: impl Into<PathBuf>,
        location: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        GeomError::Parse {
            path: path.into(),
            location: location.into(),
            message: message.into(),
        }
    }
}
