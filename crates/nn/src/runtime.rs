//! Finding and loading ONNX Runtime (`ort` with `load-dynamic`): one environment per
//! process.
//!
//! The library is, in order:
//! 1. the path given to [`init_runtime`] (the Python bindings pass the `onnxruntime`
//!    package they import),
//! 2. `ORT_DYLIB_PATH`,
//! 3. `site-packages/onnxruntime/capi/libonnxruntime.so.1.*` (or `.dylib`) of a Python
//!    environment: `$VIRTUAL_ENV`, then a `.venv/` in the current folder or any folder
//!    above it, then one beside or above the running executable, then the project's
//!    own `.venv/` (where this crate was built).
//!
//! Without one, the error says how to install it (`pip install onnxruntime>=1.31`).

use crate::{NnError, Result};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

static ENV: OnceLock<std::result::Result<(ort::environment::Environment, PathBuf), String>> =
    OnceLock::new();
static REQUESTED: Mutex<Option<PathBuf>> = Mutex::new(None);

/// How to get a runtime, for error messages.
pub const INSTALL_HINT: &str = "install it with `pip install \"onnxruntime>=1.31\"` into the \
project's .venv (python -m venv .venv && .venv/bin/pip install onnxruntime), or set \
ORT_DYLIB_PATH to the full path of libonnxruntime.so.1.<minor>.<patch>";

fn lib_in_site_packages(site: &Path) -> Option<PathBuf> {
    lib_in_package(&site.join("onnxruntime"))
}

/// The runtime library inside an installed `onnxruntime` Python package folder
/// (`<pkg>/capi/libonnxruntime.so.1.*`; the newest when there are several).
pub fn lib_in_package(pkg: &Path) -> Option<PathBuf> {
    let capi = pkg.join("capi");
    let mut found: Vec<PathBuf> = std::fs::read_dir(&capi)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                (n.starts_with("libonnxruntime.so.1") || n.starts_with("libonnxruntime.1"))
                    && !n.contains("providers")
                    || n == "onnxruntime.dll"
            })
        })
        .collect();
    found.sort();
    found.pop()
}

/// The `onnxruntime` library inside the Python environment folder `venv`
/// (`venv/lib/python3.*/site-packages/...` or `venv/Lib/site-packages/...`).
pub fn lib_in_venv(venv: &Path) -> Option<PathBuf> {
    let mut sites = Vec::new();
    if let Ok(rd) = std::fs::read_dir(venv.join("lib")) {
        for e in rd.flatten() {
            let n = e.file_name();
            if n.to_string_lossy().starts_with("python") {
                sites.push(e.path().join("site-packages"));
            }
        }
    }
    sites.push(venv.join("Lib").join("site-packages"));
    sites.sort();
    sites.iter().rev().find_map(|s| lib_in_site_packages(s))
}

fn ancestors_venv(start: &Path) -> Option<PathBuf> {
    start
        .ancestors()
        .find_map(|d| lib_in_venv(&d.join(".venv")))
}

/// The library path [`init_runtime`] would use (without loading it), or the error
/// that explains where it looked.
pub fn find_library() -> Result<PathBuf> {
    if let Ok(p) = std::env::var("ORT_DYLIB_PATH") {
        if !p.is_empty() {
            let p = PathBuf::from(p);
            if p.is_file() {
                return Ok(p);
            }
            return Err(NnError::Runtime(format!(
                "ORT_DYLIB_PATH = {} is not a file; {INSTALL_HINT}",
                p.display()
            )));
        }
    }
    let mut tried = Vec::new();
    if let Ok(v) = std::env::var("VIRTUAL_ENV") {
        if let Some(p) = lib_in_venv(Path::new(&v)) {
            return Ok(p);
        }
        tried.push(format!("$VIRTUAL_ENV ({v})"));
    }
    if let Ok(cwd) = std::env::current_dir() {
        if let Some(p) = ancestors_venv(&cwd) {
            return Ok(p);
        }
        tried.push(format!(".venv in {} and above", cwd.display()));
    }
    if let Ok(exe) = std::env::current_exe() {
        if let Some(p) = exe.parent().and_then(ancestors_venv) {
            return Ok(p);
        }
        tried.push(format!(".venv above {}", exe.display()));
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR"));
    if let Some(p) = ancestors_venv(built) {
        return Ok(p);
    }
    tried.push(format!(".venv above {}", built.display()));
    Err(NnError::Runtime(format!(
        "no ONNX Runtime library found (ORT_DYLIB_PATH is unset; looked for \
         site-packages/onnxruntime/capi/libonnxruntime.so.1.* in {}); {INSTALL_HINT}",
        tried.join(", ")
    )))
}

/// Asks for a specific library file; takes effect only when called before the first
/// [`init_runtime`]/[`environment`] (one environment per process).
pub fn request_library(path: impl Into<PathBuf>) {
    if let Ok(mut g) = REQUESTED.lock() {
        *g = Some(path.into());
    }
}

/// Loads ONNX Runtime once per process and returns its environment and library path.
/// Later calls return the same result (also the same error).
pub fn environment() -> Result<(&'static ort::environment::Environment, &'static Path)> {
    let r = ENV.get_or_init(|| {
        let requested = REQUESTED.lock().ok().and_then(|g| g.clone());
        let path = match requested {
            Some(p) => p,
            None => find_library().map_err(|e| e.to_string())?,
        };
        let builder = ort::init_from(&path).map_err(|e| {
            format!(
                "ONNX Runtime: cannot load {}: {e}; {INSTALL_HINT}",
                path.display()
            )
        })?;
        let env = builder
            .with_name("bridgerecon")
            .build()
            .map_err(|e| format!("ONNX Runtime: {}: {e}", path.display()))?;
        Ok((env, path))
    });
    match r {
        Ok((env, p)) => Ok((env, p.as_path())),
        Err(e) => Err(NnError::Runtime(
            e.trim_start_matches("ONNX Runtime: ").to_string(),
        )),
    }
}

/// Loads ONNX Runtime, from `path` when given (see the module documentation); returns
/// the library path in use.
pub fn init_runtime(path: Option<&Path>) -> Result<PathBuf> {
    if let Some(p) = path {
        request_library(p);
    }
    environment().map(|(_, p)| p.to_path_buf())
}
