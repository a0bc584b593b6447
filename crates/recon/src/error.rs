//! The one error type of `bridgerecon-recon`.

use std::path::PathBuf;

/// Why a reconstruction failed. Every variant names the file or folder concerned.
#[derive(Debug, thiserror::Error)]
pub enum ReconError {
    /// No model bundle was given.
    #[error("no model bundle: pass --model DIR (see docs/model-bundle.md)")]
    NoModel,
    /// The workspace has no photographs to build views from.
    #[error("{path}: no images: {message}")]
    NoImages { path: PathBuf, message: String },
    /// No points to reconstruct from.
    #[error("{path}: no points: {message}")]
    NoPoints { path: PathBuf, message: String },
    /// A photograph that does not decode.
    #[error("{path}: the image does not decode: {message}")]
    Image { path: PathBuf, message: String },
    /// No camera sees the bridge's points.
    #[error("{path}: the cameras see nothing: {message}")]
    CamerasSeeNothing { path: PathBuf, message: String },
    /// The output folder cannot be written.
    #[error("{path}: {message}")]
    Output { path: PathBuf, message: String },
    /// The workspace, a point file or a camera (geom).
    #[error(transparent)]
    Geom(#[from] bridgerecon_geom::GeomError),
    /// The region of interest (roi).
    #[error("region of interest: {0}")]
    Roi(#[from] bridgerecon_roi::RoiError),
    /// The bundle or a network run (nn).
    #[error(transparent)]
    Nn(#[from] bridgerecon_nn::NnError),
    /// Decoding the tree.
    #[error("decoding the tree: {0}")]
    Decode(#[from] bridgerecon_tree::decode::DecodeError),
    /// Assembling the tree.
    #[error("assembling the tree: {0}")]
    Tree(#[from] bridgerecon_tree::TreeError),
    /// Writing the model files.
    #[error("export: {0}")]
    Export(#[from] bridgerecon_export::ExportError),
    /// An option that cannot be used.
    #[error("invalid option: {0}")]
    Invalid(String),
}

/// `Result` with [`ReconError`].
pub type Result<T> = std::result::Result<T, ReconError>;
