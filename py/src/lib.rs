//! The `bridgerecon_rs` extension module: thin numpy bindings over the crates.
//!
//! Each crate's bindings live in their own file (`geom.rs`, `tree.rs`, `roi.rs`,
//! `export.rs`) with a `register` function; errors map onto one exception tree in
//! `errors.rs`. Heavy calls release the GIL with `py.detach`.

use pyo3::prelude::*;

mod errors;
mod export;
mod geom;
mod recon;
mod roi;
mod synth;
mod tree;

#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    export::register(m)?;
    geom::register(m)?;
    recon::register(m)?;
    roi::register(m)?;
    synth::register(m)?;
    tree::register(m)?;
    Ok(())
}
