//! A loaded bundle: one ONNX Runtime session per network, checked against the
//! network table, and batched run helpers.

use crate::manifest::{network_spec, verify, Dim, Manifest, NetworkSpec};
use crate::{runtime, NnError, Result};
use ort::session::Session;
use ort::value::{TensorElementType, TensorRef, ValueType};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A float32 tensor: row-major `data` of shape `shape`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

/// The encoder's close-up inputs ([`Bundle::encode`]): roi's `close_ups` of the
/// cloud in the box; empty slices for what the bundle does not take.
#[derive(Debug, Clone, Copy, Default)]
pub struct CloseInputs<'a> {
    pub probes: &'a [f32],
    pub profile: &'a [f32],
    pub strip: &'a [f32],
}

impl Tensor {
    /// Checks that `data.len()` is the product of `shape`.
    pub fn new(shape: Vec<usize>, data: Vec<f32>) -> Result<Tensor> {
        let n: usize = shape.iter().product();
        if n != data.len() {
            return Err(NnError::Invalid(format!(
                "tensor of shape {shape:?} needs {n} values, got {}",
                data.len()
            )));
        }
        Ok(Tensor { shape, data })
    }
}

/// The name and declared shape (`-1` = dynamic) of a model input or output.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct TensorInfo {
    pub name: String,
    pub shape: Vec<i64>,
}

/// One network: its session (behind a lock: `ort` runs take `&mut`), checked inputs
/// and outputs.
#[derive(Debug)]
pub struct Net {
    pub name: String,
    pub file: PathBuf,
    pub spec: NetworkSpec,
    pub inputs: Vec<TensorInfo>,
    pub outputs: Vec<TensorInfo>,
    session: Mutex<Session>,
}

fn build_session(env: &ort::environment::Environment, path: &Path) -> ort::Result<Session> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut b = Session::builder(env)?.with_intra_threads(threads)?;
    b.commit_from_file(path)
}

fn outlet_info(
    file: &Path,
    net: &str,
    kind: &str,
    name: &str,
    dtype: &ValueType,
) -> Result<TensorInfo> {
    match dtype {
        ValueType::Tensor { ty, shape, .. } => {
            if *ty != TensorElementType::Float32 {
                return Err(NnError::bundle(
                    file,
                    format!("{net}.{kind} {name:?}"),
                    format!("expected float32, the model declares {ty:?}"),
                ));
            }
            Ok(TensorInfo {
                name: name.to_string(),
                shape: shape.to_vec(),
            })
        }
        other => Err(NnError::bundle(
            file,
            format!("{net}.{kind} {name:?}"),
            format!("expected a float32 tensor, the model declares {other:?}"),
        )),
    }
}

fn dims_text(d: &[Dim]) -> String {
    let v: Vec<String> = d
        .iter()
        .map(|x| match x {
            Dim::Batch => "N".to_string(),
            Dim::Free => "*".to_string(),
            Dim::Is(n) => n.to_string(),
        })
        .collect();
    format!("[{}]", v.join(", "))
}

/// Checks declared tensors against the table (names, rank, fixed sizes, a dynamic
/// batch axis for node heads).
fn check_tensors(
    file: &Path,
    spec: &NetworkSpec,
    kind: &str,
    want: &[crate::manifest::TensorSpec],
    got: &[TensorInfo],
) -> Result<()> {
    let names: Vec<&str> = got.iter().map(|t| t.name.as_str()).collect();
    for w in want {
        let key = format!("{}.{kind} {:?}", spec.name, w.name);
        let Some(g) = got.iter().find(|g| g.name == w.name) else {
            return Err(NnError::bundle(
                file,
                key,
                format!(
                    "missing: docs/model-bundle.md wants {kind} {:?} {}, the model has {kind}s {names:?}",
                    w.name,
                    dims_text(&w.dims)
                ),
            ));
        };
        if g.shape.len() != w.dims.len() {
            return Err(NnError::bundle(
                file,
                key,
                format!(
                    "expected shape {} (rank {}), the model declares {:?}",
                    dims_text(&w.dims),
                    w.dims.len(),
                    g.shape
                ),
            ));
        }
        for (k, (d, &s)) in w.dims.iter().zip(&g.shape).enumerate() {
            let ok = match d {
                Dim::Is(n) => s < 0 || s as usize == *n,
                Dim::Free => true,
                Dim::Batch => s < 0 || !spec.node_head || kind == "output",
            };
            if !ok {
                let why = if matches!(d, Dim::Batch) {
                    "the node-count axis must be dynamic (export with a dynamic axis 0)".to_string()
                } else {
                    format!("axis {k} must be {}", dims_text(&w.dims[k..=k]))
                };
                return Err(NnError::bundle(
                    file,
                    key,
                    format!(
                        "expected shape {}, the model declares {:?}: {why}",
                        dims_text(&w.dims),
                        g.shape
                    ),
                ));
            }
        }
    }
    if kind == "input" && got.len() != want.len() {
        let extra: Vec<&str> = names
            .iter()
            .copied()
            .filter(|n| !want.iter().any(|w| w.name == *n))
            .collect();
        return Err(NnError::bundle(
            file,
            format!("{}.input", spec.name),
            format!(
                "unexpected inputs {extra:?} (docs/model-bundle.md lists only {:?})",
                want.iter().map(|w| w.name).collect::<Vec<_>>()
            ),
        ));
    }
    Ok(())
}

impl Net {
    /// Opens `file` as network `spec.name` and checks its inputs and outputs.
    pub fn open(file: &Path, spec: NetworkSpec) -> Result<Net> {
        let (env, _) = runtime::environment()?;
        let session = build_session(env, file).map_err(|e| {
            NnError::bundle(file, spec.name, format!("ONNX Runtime cannot load it: {e}"))
        })?;
        let inputs = session
            .inputs()
            .iter()
            .map(|o| outlet_info(file, spec.name, "input", o.name(), o.dtype()))
            .collect::<Result<Vec<_>>>()?;
        let outputs = session
            .outputs()
            .iter()
            .map(|o| outlet_info(file, spec.name, "output", o.name(), o.dtype()))
            .collect::<Result<Vec<_>>>()?;
        check_tensors(file, &spec, "input", &spec.inputs, &inputs)?;
        check_tensors(file, &spec, "output", &spec.outputs, &outputs)?;
        Ok(Net {
            name: spec.name.to_string(),
            file: file.to_path_buf(),
            spec,
            inputs,
            outputs,
            session: Mutex::new(session),
        })
    }

    /// Runs the network on named inputs `(name, shape, data)` and returns every
    /// output of the table by name. Checks the input lengths, and that each output
    /// has the table's shape with the batch of the first input.
    pub fn run(&self, inputs: &[(&str, &[usize], &[f32])]) -> Result<BTreeMap<String, Tensor>> {
        let batch = inputs
            .first()
            .and_then(|i| i.1.first().copied())
            .unwrap_or(0);
        if batch == 0 {
            return Err(NnError::Invalid(format!(
                "network {:?}: empty batch",
                self.name
            )));
        }
        let mut values = Vec::with_capacity(inputs.len());
        for (name, shape, data) in inputs {
            let n: usize = shape.iter().product();
            if n != data.len() {
                return Err(NnError::Invalid(format!(
                    "network {:?} input {name:?}: shape {shape:?} needs {n} values, got {}",
                    self.name,
                    data.len()
                )));
            }
            let t = TensorRef::from_array_view((shape.to_vec(), *data))
                .map_err(|e| NnError::run(&self.name, format!("input {name:?}: {e}")))?;
            values.push((Cow::Borrowed(*name), t));
        }
        let mut session = self
            .session
            .lock()
            .map_err(|_| NnError::run(&self.name, "the session lock is poisoned"))?;
        let outs = session
            .run(values)
            .map_err(|e| NnError::run(&self.name, e))?;
        let mut result = BTreeMap::new();
        for w in &self.spec.outputs {
            let v = outs
                .get(w.name)
                .ok_or_else(|| NnError::run(&self.name, format!("no output {:?}", w.name)))?;
            let (shape, data) = v
                .try_extract_tensor::<f32>()
                .map_err(|e| NnError::run(&self.name, format!("output {:?}: {e}", w.name)))?;
            let shape: Vec<usize> = shape.iter().map(|&d| d.max(0) as usize).collect();
            let ok = shape.len() == w.dims.len()
                && w.dims.iter().zip(&shape).all(|(d, &s)| match d {
                    Dim::Batch => s == batch,
                    Dim::Free => true,
                    Dim::Is(n) => s == *n,
                });
            if !ok {
                return Err(NnError::run(
                    &self.name,
                    format!(
                        "output {:?} has shape {shape:?}, expected {} with N = {batch}",
                        w.name,
                        dims_text(&w.dims)
                    ),
                ));
            }
            if let Some(i) = data.iter().position(|x| !x.is_finite()) {
                return Err(NnError::run(
                    &self.name,
                    format!(
                        "output {:?}[{i}] is {} (the model produced a non-finite value)",
                        w.name, data[i]
                    ),
                ));
            }
            result.insert(w.name.to_string(), Tensor::new(shape, data.to_vec())?);
        }
        Ok(result)
    }

    /// Runs a node head on `codes` (`n × code_dim`, row-major).
    pub fn run_codes(&self, codes: &[f32], code_dim: usize) -> Result<BTreeMap<String, Tensor>> {
        if code_dim == 0 || !codes.len().is_multiple_of(code_dim) {
            return Err(NnError::Invalid(format!(
                "network {:?}: {} code values are not a multiple of code_dim {code_dim}",
                self.name,
                codes.len()
            )));
        }
        let n = codes.len() / code_dim;
        self.run(&[("code", &[n, code_dim], codes)])
    }
}

/// A checked, loaded bundle (docs/model-bundle.md).
#[derive(Debug)]
pub struct Bundle {
    pub dir: PathBuf,
    pub manifest: Manifest,
    nets: BTreeMap<String, Net>,
}

impl Bundle {
    /// Verifies the bundle ([`verify`]: manifest, files, SHA-256), loads ONNX Runtime,
    /// opens every network and checks its inputs and outputs against the table.
    pub fn open(dir: &Path) -> Result<Bundle> {
        let manifest = verify(dir)?;
        let mut nets = BTreeMap::new();
        for (name, e) in &manifest.networks {
            let spec = network_spec(name, &manifest.inputs).ok_or_else(|| {
                NnError::bundle(dir.join("manifest.json"), name, "unknown network")
            })?;
            nets.insert(name.clone(), Net::open(&dir.join(&e.file), spec)?);
        }
        Ok(Bundle {
            dir: dir.to_path_buf(),
            manifest,
            nets,
        })
    }

    /// Network `name`, or an error naming the bundle.
    pub fn net(&self, name: &str) -> Result<&Net> {
        self.nets.get(name).ok_or_else(|| {
            NnError::bundle(
                self.dir.join("manifest.json"),
                format!("networks.{name}"),
                "the bundle has no such network",
            )
        })
    }

    /// Whether the learned box estimator (obb_bird + obb_front) is present.
    pub fn has_box_networks(&self) -> bool {
        self.manifest.has_box_networks()
    }

    /// The sizes the bundle was trained with.
    pub fn inputs(&self) -> &crate::BundleInputs {
        &self.manifest.inputs
    }

    /// The encoder on one sample: `views` (`V × 2 × S × S`: grey, mask), `points`
    /// (`P × 3`, bridge-local normalised frame) and, when the bundle's
    /// `inputs.probe_points` is `n > 0`, the close-ups: `probes` (`4 × n × 3`, roi's
    /// `probe_points`), `profile` (`32 × 64`, roi's `profile_view`) and, with
    /// `inputs.deck_strip`, `strip` (`96 × 512`, roi's `deck_strip`) → the root code
    /// (`code_dim`). What the bundle does not take is ignored.
    pub fn encode(
        &self,
        views: &[f32],
        v: usize,
        points: &[f32],
        p: usize,
        close: CloseInputs<'_>,
    ) -> Result<Vec<f32>> {
        use crate::manifest::{
            NUM_PROBES, PROFILE_CHANNELS, PROFILE_LENGTH, STRIP_CHANNELS, STRIP_LENGTH,
        };
        let s = self.manifest.inputs.view_size;
        let n = self.manifest.inputs.probe_points;
        let k = NUM_PROBES;
        let (vs, ps, shape) = ([1, v, 2, s, s], [1, p, 3], [1, k, n, 3]);
        let prof = [1, PROFILE_CHANNELS, PROFILE_LENGTH];
        let strip = [1, STRIP_CHANNELS, STRIP_LENGTH];
        let mut inputs: Vec<(&str, &[usize], &[f32])> =
            vec![("views", &vs, views), ("points", &ps, points)];
        let check = |name: &str, want: usize, got: usize, what: String| {
            if want == got {
                Ok(())
            } else {
                Err(NnError::run(
                    "encoder",
                    format!(
                        "the bundle's encoder takes {what} ({want} floats) as {name}, got {got}"
                    ),
                ))
            }
        };
        if n > 0 {
            check(
                "probes",
                k * n * 3,
                close.probes.len(),
                format!("{k} probes of {n} points"),
            )?;
            let what = format!("a {PROFILE_CHANNELS} x {PROFILE_LENGTH} profile");
            check(
                "profile",
                PROFILE_CHANNELS * PROFILE_LENGTH,
                close.profile.len(),
                what,
            )?;
            inputs.push(("probes", &shape, close.probes));
            inputs.push(("profile", &prof, close.profile));
            if self.manifest.inputs.deck_strip {
                let what = format!("a {STRIP_CHANNELS} x {STRIP_LENGTH} deck strip");
                check(
                    "strip",
                    STRIP_CHANNELS * STRIP_LENGTH,
                    close.strip.len(),
                    what,
                )?;
                inputs.push(("strip", &strip, close.strip));
            }
        }
        let out = self.net("encoder")?.run(&inputs)?;
        out.get("code")
            .map(|t| t.data.clone())
            .ok_or_else(|| NnError::run("encoder", "no output \"code\""))
    }
}
