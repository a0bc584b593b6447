//! `manifest.json` of a model bundle (docs/model-bundle.md) and the network table
//! every bundle must follow.

use crate::{NnError, Result};
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

/// `manifest.json`'s `"format"`.
pub const FORMAT: &str = "bridgerecon-model";
/// The manifest version this crate reads.
pub const VERSION: u64 = 1;

/// The manifest's `"inputs"`: the sizes every network was trained with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct BundleInputs {
    /// `S`: square views and masks, pixels.
    pub view_size: usize,
    /// `V` used in training (the encoder accepts any `V >= 1`).
    pub num_views: usize,
    /// `P` used in training (the encoder accepts any `P >= 1`).
    pub num_points: usize,
    /// Bird and front view size of the box networks, pixels.
    pub bird_size: usize,
    /// Bird/front view channels (density, height).
    pub bird_channels: usize,
    /// Length of a node code (128).
    pub code_dim: usize,
    /// `R`: irregular occupancy grids are `R × R × R`.
    pub occupancy_resolution: usize,
    /// Points per probe (roi's `probe_points`, the encoder's input `probes`,
    /// `B × 4 × n × 3`); above 0 the encoder also takes `profile` (`B × 32 × 64`, roi's
    /// `profile_view`); 0 (or absent from the manifest): neither.
    pub probe_points: usize,
    /// With `probe_points > 0`: the encoder also takes `strip` (`B × 96 × 512`, roi's
    /// `deck_strip`); false (or absent from the manifest): not.
    pub deck_strip: bool,
    /// `node_cls` also takes `root` (`B × code_dim`: the tree's root code, the same for
    /// every node of a tree) beside `code`; false (or absent from the manifest): not.
    pub node_cls_root: bool,
}

/// One entry of `"networks"`.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct NetworkEntry {
    /// The ONNX file, relative to the bundle folder.
    pub file: String,
    /// Lower-case hex SHA-256 of the file.
    pub sha256: String,
}

/// A parsed `manifest.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Manifest {
    pub name: String,
    pub inputs: BundleInputs,
    pub networks: BTreeMap<String, NetworkEntry>,
    /// The whole manifest as written (config, training data, metrics, ...).
    pub raw: Value,
}

/// One axis of a tensor in the network table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dim {
    /// The leading batch / node-count axis (must be dynamic for the node heads).
    Batch,
    /// Any size (e.g. the encoder's `V` and `P`).
    Free,
    /// Exactly this size.
    Is(usize),
}

/// One tensor of the network table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TensorSpec {
    pub name: &'static str,
    pub dims: Vec<Dim>,
}

/// A network's inputs and outputs as docs/model-bundle.md fixes them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NetworkSpec {
    pub name: &'static str,
    pub inputs: Vec<TensorSpec>,
    pub outputs: Vec<TensorSpec>,
    /// A node head (run on all nodes of a level at once): its batch axis must be dynamic.
    pub node_head: bool,
}

/// Slabs in the encoder's `probes` input (roi's `PROBE_POSITIONS`).
pub const NUM_PROBES: usize = 4;
/// Channels of the encoder's `profile` input (roi's `profile_view`: 2 × `PROFILE_BINS`).
pub const PROFILE_CHANNELS: usize = 32;
/// Cells along the bridge of the `profile` input (roi's `PROFILE_BINS_X`).
pub const PROFILE_LENGTH: usize = 64;
/// Channels × rows of the encoder's `strip` input (roi's `deck_strip`:
/// `STRIP_PLANES` × `STRIP_ROWS`).
pub const STRIP_CHANNELS: usize = 96;
/// Cells along the bridge of the `strip` input (roi's `STRIP_LENGTH`).
pub const STRIP_LENGTH: usize = 512;

/// Networks a bundle must have.
pub const REQUIRED: [&str; 8] = [
    "encoder",
    "node_cls",
    "split",
    "similar",
    "shape_cls",
    "cuboid",
    "cylinder",
    "irregular",
];
/// Networks a bundle may have (both or neither): the learned box estimator.
pub const OPTIONAL: [&str; 2] = ["obb_bird", "obb_front"];

fn t(name: &'static str, dims: &[Dim]) -> TensorSpec {
    TensorSpec {
        name,
        dims: dims.to_vec(),
    }
}

/// The table of docs/model-bundle.md for the sizes in `inputs`; `None` for an unknown
/// network name.
pub fn network_spec(name: &str, i: &BundleInputs) -> Option<NetworkSpec> {
    use Dim::{Batch as B, Free as F, Is};
    let d = Is(i.code_dim);
    let code = || vec![t("code", &[B, d])];
    let head = |outputs: Vec<TensorSpec>| (code(), outputs, true);
    let (name, (inputs, outputs, node_head)) = match name {
        "obb_bird" => (
            "obb_bird",
            (
                vec![t(
                    "bird",
                    &[B, Is(i.bird_channels), Is(i.bird_size), Is(i.bird_size)],
                )],
                vec![t("obb_xy", &[B, Is(5)])],
                false,
            ),
        ),
        "obb_front" => (
            "obb_front",
            (
                vec![t(
                    "front",
                    &[B, Is(i.bird_channels), Is(i.bird_size), Is(i.bird_size)],
                )],
                vec![t("obb_z", &[B, Is(2)])],
                false,
            ),
        ),
        "encoder" => (
            "encoder",
            (
                {
                    let mut v = vec![
                        t("views", &[B, F, Is(2), Is(i.view_size), Is(i.view_size)]),
                        t("points", &[B, F, Is(3)]),
                    ];
                    if i.probe_points > 0 {
                        v.push(t("probes", &[B, Is(NUM_PROBES), F, Is(3)]));
                        v.push(t("profile", &[B, Is(PROFILE_CHANNELS), Is(PROFILE_LENGTH)]));
                        if i.deck_strip {
                            v.push(t("strip", &[B, Is(STRIP_CHANNELS), Is(STRIP_LENGTH)]));
                        }
                    }
                    v
                },
                vec![t("code", &[B, d])],
                false,
            ),
        ),
        "node_cls" => {
            let mut inputs = code();
            if i.node_cls_root {
                inputs.push(t("root", &[B, d]));
            }
            ("node_cls", (inputs, vec![t("logits", &[B, Is(3)])], true))
        }
        "split" => ("split", head(vec![t("left", &[B, d]), t("right", &[B, d])])),
        "similar" => (
            "similar",
            head(vec![t("child", &[B, d]), t("params", &[B, Is(16)])]),
        ),
        "shape_cls" => ("shape_cls", head(vec![t("logits", &[B, Is(3)])])),
        "cuboid" => ("cuboid", head(vec![t("params", &[B, Is(8)])])),
        "cylinder" => ("cylinder", head(vec![t("params", &[B, Is(7)])])),
        "irregular" => {
            let r = Is(i.occupancy_resolution);
            (
                "irregular",
                head(vec![t("box", &[B, Is(6)]), t("occupancy", &[B, r, r, r])]),
            )
        }
        _ => return None,
    };
    Some(NetworkSpec {
        name,
        inputs,
        outputs,
        node_head,
    })
}

/// Lower-case hex SHA-256 of a file (streamed).
pub fn sha256_file(path: &Path) -> Result<String> {
    let io = |e| NnError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let mut f = std::fs::File::open(path).map_err(io)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(io)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

impl Manifest {
    /// Parses manifest text; `path` names the file in errors.
    pub fn parse(path: &Path, text: &str) -> Result<Manifest> {
        let err = |key: &str, msg: String| NnError::bundle(path, key, msg);
        let raw: Value = serde_json::from_str(text).map_err(|e| {
            err(
                "manifest",
                format!("not JSON (line {} column {}): {e}", e.line(), e.column()),
            )
        })?;
        let obj = raw
            .as_object()
            .ok_or_else(|| err("manifest", "expected a JSON object".into()))?;
        match obj.get("format").and_then(Value::as_str) {
            Some(FORMAT) => {}
            other => {
                return Err(err(
                    "format",
                    format!(
                        "expected {FORMAT:?}, got {}",
                        show(other.map(str::to_owned))
                    ),
                ))
            }
        }
        match obj.get("version").and_then(Value::as_u64) {
            Some(VERSION) => {}
            _ => {
                return Err(err(
                    "version",
                    format!(
                        "this build reads version {VERSION}, got {}",
                        obj.get("version")
                            .map_or("nothing".into(), Value::to_string)
                    ),
                ))
            }
        }
        let name = obj
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        let inp = obj
            .get("inputs")
            .and_then(Value::as_object)
            .ok_or_else(|| err("inputs", "missing object \"inputs\"".into()))?;
        let size = |k: &str| -> Result<usize> {
            let v = inp.get(k);
            match v.and_then(Value::as_u64) {
                Some(n) if (1..=1 << 20).contains(&n) => Ok(n as usize),
                _ => Err(err(
                    &format!("inputs.{k}"),
                    format!(
                        "expected a positive integer, got {}",
                        v.map_or("nothing".into(), Value::to_string)
                    ),
                )),
            }
        };
        // an optional true / false (absent: false)
        let flag = |k: &str| -> Result<bool> {
            match inp.get(k) {
                None => Ok(false),
                Some(v) => v.as_bool().ok_or_else(|| {
                    err(
                        &format!("inputs.{k}"),
                        format!("expected true or false, got {v}"),
                    )
                }),
            }
        };
        let inputs = BundleInputs {
            view_size: size("view_size")?,
            num_views: size("num_views")?,
            num_points: size("num_points")?,
            bird_size: size("bird_size")?,
            bird_channels: size("bird_channels")?,
            code_dim: size("code_dim")?,
            occupancy_resolution: size("occupancy_resolution")?,
            probe_points: match inp.get("probe_points") {
                None => 0,
                Some(v) => match v.as_u64() {
                    Some(n) if n <= 1 << 20 => n as usize,
                    _ => {
                        return Err(err(
                            "inputs.probe_points",
                            format!("expected a non-negative integer, got {v}"),
                        ))
                    }
                },
            },
            deck_strip: flag("deck_strip")?,
            node_cls_root: flag("node_cls_root")?,
        };
        if inputs.deck_strip && inputs.probe_points == 0 {
            return Err(err(
                "inputs.deck_strip",
                "a deck strip comes with the probes: inputs.probe_points must be above 0".into(),
            ));
        }
        if inputs.occupancy_resolution > 256 {
            return Err(err(
                "inputs.occupancy_resolution",
                format!("at most 256, got {}", inputs.occupancy_resolution),
            ));
        }
        let nets = obj
            .get("networks")
            .and_then(Value::as_object)
            .ok_or_else(|| err("networks", "missing object \"networks\"".into()))?;
        let mut networks = BTreeMap::new();
        for (k, v) in nets {
            let key = format!("networks.{k}");
            if network_spec(k, &inputs).is_none() {
                return Err(err(
                    &key,
                    format!(
                        "unknown network (expected one of {}, {})",
                        REQUIRED.join(", "),
                        OPTIONAL.join(", ")
                    ),
                ));
            }
            let file = v
                .get("file")
                .and_then(Value::as_str)
                .ok_or_else(|| err(&format!("{key}.file"), "missing string".into()))?;
            if file.is_empty()
                || Path::new(file).is_absolute()
                || Path::new(file)
                    .components()
                    .any(|c| matches!(c, std::path::Component::ParentDir))
            {
                return Err(err(
                    &format!("{key}.file"),
                    format!("expected a file name inside the bundle folder, got {file:?}"),
                ));
            }
            let sha = v
                .get("sha256")
                .and_then(Value::as_str)
                .ok_or_else(|| err(&format!("{key}.sha256"), "missing string".into()))?;
            if sha.len() != 64 || !sha.bytes().all(|b| b.is_ascii_hexdigit()) {
                return Err(err(
                    &format!("{key}.sha256"),
                    format!("expected 64 hex digits, got {sha:?}"),
                ));
            }
            networks.insert(
                k.clone(),
                NetworkEntry {
                    file: file.to_string(),
                    sha256: sha.to_ascii_lowercase(),
                },
            );
        }
        for r in REQUIRED {
            if !networks.contains_key(r) {
                return Err(err(
                    "networks",
                    format!("the required network {r:?} is missing"),
                ));
            }
        }
        if networks.contains_key(OPTIONAL[0]) != networks.contains_key(OPTIONAL[1]) {
            return Err(err(
                "networks",
                "the box networks come as a pair: obb_bird and obb_front both, or neither".into(),
            ));
        }
        Ok(Manifest {
            name,
            inputs,
            networks,
            raw,
        })
    }

    /// Reads `dir/manifest.json`.
    pub fn read(dir: &Path) -> Result<Manifest> {
        let path = dir.join("manifest.json");
        if !dir.is_dir() {
            return Err(NnError::bundle(
                dir,
                "bundle",
                "not a folder (a model bundle holds manifest.json and the .onnx files; see docs/model-bundle.md)",
            ));
        }
        let text = std::fs::read_to_string(&path).map_err(|e| NnError::Io {
            path: path.clone(),
            source: e,
        })?;
        Manifest::parse(&path, &text)
    }

    /// Whether the learned box estimator is in the bundle.
    pub fn has_box_networks(&self) -> bool {
        OPTIONAL.iter().all(|n| self.networks.contains_key(*n))
    }

    /// The path of network `name`'s file inside `dir`.
    pub fn file_of(&self, dir: &Path, name: &str) -> Option<PathBuf> {
        self.networks.get(name).map(|e| dir.join(&e.file))
    }
}

fn show(s: Option<String>) -> String {
    s.map_or("nothing".into(), |s| format!("{s:?}"))
}

/// Reads and checks a bundle without loading ONNX Runtime: the manifest (format,
/// version, inputs, networks) and every network file (present, SHA-256 as listed).
pub fn verify(dir: &Path) -> Result<Manifest> {
    let m = Manifest::read(dir)?;
    for (name, e) in &m.networks {
        let path = dir.join(&e.file);
        if !path.is_file() {
            return Err(NnError::bundle(
                &path,
                format!("networks.{name}"),
                "the network file listed in manifest.json does not exist",
            ));
        }
        let got = sha256_file(&path)?;
        if got != e.sha256 {
            return Err(NnError::bundle(
                &path,
                format!("networks.{name}.sha256"),
                format!(
                    "the file's SHA-256 is {got}, manifest.json says {} (the file changed after export, or the manifest is stale)",
                    e.sha256
                ),
            ));
        }
    }
    Ok(m)
}
