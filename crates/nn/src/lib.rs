//! bridgerecon-nn: the one place that loads ONNX Runtime (`ort` with `load-dynamic`,
//! no binary downloaded at build time) and reads model bundles.
//!
//! * [`runtime`] — finds `libonnxruntime` (`ORT_DYLIB_PATH`, else the `onnxruntime`
//!   package of the project's Python environment) and creates the process's one
//!   environment; without one, a clear error says how to install it.
//! * [`manifest`] — `manifest.json` of a bundle (docs/model-bundle.md): format,
//!   version, input sizes, the network table ([`network_spec`]); [`verify`] checks
//!   the files and their SHA-256 without loading the runtime.
//! * [`Bundle`] — every network opened as a [`Net`] (one session each), its declared
//!   inputs and outputs checked against the table; [`Net::run`] runs a batch.
//!
//! All tensors are float32, row-major; the first axis is the batch `B` (or node
//! count `N`). This crate knows nothing about geometry or trees.

pub mod bundle;
mod error;
pub mod manifest;
pub mod runtime;

pub use bundle::{Bundle, CloseInputs, Net, Tensor, TensorInfo};
pub use error::{NnError, Result};
pub use manifest::{
    network_spec, sha256_file, verify, BundleInputs, Dim, Manifest, NetworkEntry, NetworkSpec,
    TensorSpec, FORMAT, OPTIONAL, REQUIRED, VERSION,
};
pub use runtime::{
    environment, find_library, init_runtime, lib_in_package, lib_in_venv, request_library,
    INSTALL_HINT,
};
