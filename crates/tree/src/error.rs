//! The one error type of `bridgerecon-tree`.

/// Everything that can go wrong reading, validating or assembling a tree.
///
/// Messages say what was expected, what was found, and where: `path` is a JSON path
/// (`$.root[1][2].count`) for documents, or a tree path (`/0/s/1`, see
/// [`crate::path`]) for typed trees.
#[derive(Debug, thiserror::Error)]
pub enum TreeError {
    /// Text that is not JSON at all (`line`/`column` are 1-based, from serde_json).
    #[error("invalid JSON at line {line} column {column}: {message}")]
    Syntax {
        line: usize,
        column: usize,
        message: String,
    },
    /// JSON that is not a valid tree document (unknown node or shape type, wrong
    /// arity, missing or unknown field, wrong format/version).
    #[error("{path}: {message}")]
    Schema { path: String, message: String },
    /// A well-formed value that cannot be used (NaN/Inf, non-positive size, copy
    /// count out of range, zero direction vector, ...).
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
}

impl TreeError {
    pub(crate) fn schema(path: impl Into<String>, message: impl Into<String>) -> Self {
        TreeError::Schema {
            path: path.into(),
            message: message.into(),
        }
    }
    pub(crate) fn invalid(path: impl Into<String>, message: impl Into<String>) -> Self {
        TreeError::Invalid {
            path: path.into(),
            message: message.into(),
        }
    }
    /// The JSON path or tree path the error points at (empty for syntax errors).
    pub fn path(&self) -> &str {
        match self {
            TreeError::Syntax { .. } => "",
            TreeError::Schema { path, .. } | TreeError::Invalid { path, .. } => path,
        }
    }
}

/// `Result` with [`TreeError`].
pub type Result<T> = std::result::Result<T, TreeError>;
