//! The one error type of `bridgerecon-synth`.

use std::path::PathBuf;

/// Everything that can go wrong generating or writing a synthetic sample.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A bridge or sensor parameter outside its documented range; `name` is the
    /// field path (`params.truss_depth`).
    #[error("{name} = {value} is outside its documented range [{min}, {max}]")]
    OutOfRange {
        name: String,
        value: f64,
        min: f64,
        max: f64,
    },
    /// An option that cannot be used (zero views, zero image size, ...).
    #[error("invalid option: {0}")]
    Invalid(String),
    /// The OS refused a file or folder.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A geometry kernel failed (mesh, camera, COLMAP/PLY writer).
    #[error("{context}: {source}")]
    Geom {
        context: String,
        #[source]
        source: bridgerecon_geom::GeomError,
    },
    /// The parse tree failed to validate or assemble.
    #[error("{context}: {source}")]
    Tree {
        context: String,
        #[source]
        source: bridgerecon_tree::TreeError,
    },
    /// An image encoder error on a named file.
    #[error("{path}: {message}")]
    Image { path: PathBuf, message: String },
}

/// `Result` with [`SynthError`].
pub type Result<T> = std::result::Result<T, SynthError>;

impl SynthError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SynthError::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn geom(context: impl Into<String>, source: bridgerecon_geom::GeomError) -> Self {
        SynthError::Geom {
            context: context.into(),
            source,
        }
    }
    pub(crate) fn tree(context: impl Into<String>, source: bridgerecon_tree::TreeError) -> Self {
        SynthError::Tree {
            context: context.into(),
            source,
        }
    }
}
