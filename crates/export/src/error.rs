//! The one error type of `bridgerecon-export`.

use std::path::PathBuf;

/// Everything that can go wrong exporting components.
///
/// Messages say what was expected, what was found, and where: the output file, or
/// the component id and tree path.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The operating system refused a file (creating, writing or renaming it).
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A component that cannot be exported (zero-length axis, non-positive or
    /// non-finite section, bad occupancy grid, ...).
    #[error("component {id} at tree path {path}: {message}")]
    Component {
        id: usize,
        path: String,
        message: String,
    },
    /// A name (family, tree path, title) that cannot be written: empty, not valid
    /// UTF-8, or holding control characters.
    #[error("{what}: {message}")]
    Name { what: String, message: String },
    /// An output path that must be valid UTF-8 (it is written into another file).
    #[error("{}: the path is not valid UTF-8", path.display())]
    NonUtf8Path { path: PathBuf },
    /// A tree whose components need the OBB to be placed in the world, without one.
    #[error("{0}: no OBB for world placement (pass the OBB, e.g. labels/obb.json, or export in the bridge-local frame explicitly)")]
    MissingObb(String),
    /// Tree JSON for the viewer that does not parse.
    #[error("tree JSON for the viewer: {0}")]
    TreeJson(String),
    /// A model too large for the format (a .glb is limited to 4 GiB).
    #[error("model too large: {0}")]
    TooLarge(String),
    /// A geometry error (marching cubes, meshes).
    #[error(transparent)]
    Geom(#[from] bridgerecon_geom::GeomError),
    /// A tree error (reading or assembling a tree).
    #[error(transparent)]
    Tree(#[from] bridgerecon_tree::TreeError),
}

/// `Result` with [`ExportError`].
pub type Result<T> = std::result::Result<T, ExportError>;

impl ExportError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ExportError::Io {
            path: path.into(),
            source,
        }
    }
    pub(crate) fn component(c: &bridgerecon_tree::Component, message: impl Into<String>) -> Self {
        ExportError::Component {
            id: c.id,
            path: c.path.clone(),
            message: message.into(),
        }
    }
}
