//! The one mapping from crate errors onto the Python exception tree:
//!
//! ```text
//! BridgeReconError (Exception)
//! ├── FormatError      a file that does not parse
//! ├── InvalidInputError an argument that cannot be used
//! └── FileError        the OS refused a file
//! ```
//!
//! Binding files call [`invalid`], [`format`], [`file`] or the `From`-style helpers
//! below; nothing else creates Python exceptions.

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(bridgerecon_rs, BridgeReconError, PyException);
create_exception!(bridgerecon_rs, FormatError, BridgeReconError);
create_exception!(bridgerecon_rs, InvalidInputError, BridgeReconError);
create_exception!(bridgerecon_rs, FileError, BridgeReconError);

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("BridgeReconError", py.get_type::<BridgeReconError>())?;
    m.add("FormatError", py.get_type::<FormatError>())?;
    m.add("InvalidInputError", py.get_type::<InvalidInputError>())?;
    m.add("FileError", py.get_type::<FileError>())?;
    Ok(())
}

/// An argument that cannot be used.
pub fn invalid(msg: impl Into<String>) -> PyErr {
    InvalidInputError::new_err(msg.into())
}
/// A file that does not parse.
pub fn format(msg: impl Into<String>) -> PyErr {
    FormatError::new_err(msg.into())
}
/// The OS refused a file.
pub fn file(msg: impl Into<String>) -> PyErr {
    FileError::new_err(msg.into())
}

/// Maps a geom error.
pub fn geom(e: bridgerecon_geom::GeomError) -> PyErr {
    use bridgerecon_geom::GeomError as E;
    let msg = e.to_string();
    match e {
        E::Io { .. } => file(msg),
        E::Parse { .. } | E::Unsupported { .. } | E::Workspace { .. } => format(msg),
        E::Invalid(_) => invalid(msg),
    }
}
