#![allow(dead_code)]
//! Shared fixtures: a small bridge tree, and the Node / Chromium tools.

use bridgerecon_tree::{AssembleOptions, Component, TreeDoc};
use std::path::PathBuf;
use std::process::Command;

/// A bridge-ish tree: chords (similar translate-1D of a cuboid), a pair of cables
/// (reflected cylinder), a deck, and an irregular tower (a sphere-ish occupancy grid).
pub fn sample_tree_json() -> String {
    let n = 8usize;
    let mut occ = Vec::with_capacity(n * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let p = [
                    i as f64 + 0.5 - 4.0,
                    j as f64 + 0.5 - 4.0,
                    k as f64 + 0.5 - 4.0,
                ];
                let d = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                occ.push(if d < 3.5 { 1.0 } else { 0.0 });
            }
        }
    }
    let occ: Vec<String> = occ.iter().map(|v: &f64| format!("{v}")).collect();
    format!(
        r#"{{
  "format": "bridgerecon-tree", "version": 1,
  "obb": {{"tx": 500000.0, "ty": 4100000.0, "rz": 0.3, "dx": 120, "dy": 12, "tz": 30, "dz": 20}},
  "root": ["split",
    ["split",
      ["similar",
        ["shape", {{"type": "cuboid", "a": [-2.5, -0.2, -0.3], "b": [-2.0, -0.2, -0.3], "w": 0.05, "h": 0.08, "family": "chord"}}],
        {{"type": "translate1d", "count": 10, "distance": 0.5, "dir": [1, 0, 0]}}],
      ["similar",
        ["shape", {{"type": "cylinder", "a": [-1.0, -0.15, -0.25], "b": [0.0, -0.15, 0.4], "r": 0.01, "family": "cable"}}],
        {{"type": "reflect", "offset": 0.0, "normal": [1, 0, 0]}}]],
    ["split",
      ["shape", {{"type": "cuboid", "a": [-3, 0, -0.35], "b": [3, 0, -0.35], "w": 0.5, "h": 0.05, "family": "deck"}}],
      ["shape", {{"type": "irregular", "min": [-0.1, -0.1, -0.4], "max": [0.1, 0.1, 0.45],
                 "resolution": [{n}, {n}, {n}], "occupancy": [{}], "family": "tower"}}]]]
}}"#,
        occ.join(",")
    )
}

pub fn sample_components() -> Vec<Component> {
    let doc = TreeDoc::from_json_str(&sample_tree_json()).expect("tree json");
    bridgerecon_export::world_components(&doc, None, &AssembleOptions::exact(), "sample")
        .expect("assemble")
}

pub fn node_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/node")
}

/// `Some(reason)` when Node or the npm packages are missing.
pub fn node_missing() -> Option<String> {
    if Command::new("node").arg("--version").output().is_err() {
        return Some("`node` is not installed (run scripts/test-deps-export.sh)".into());
    }
    if !node_dir().join("node_modules/gltf-validator").exists() {
        return Some("tests/node/node_modules is missing (run scripts/test-deps-export.sh)".into());
    }
    None
}

pub fn chromium_path() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists())
}

/// Runs the Khronos validator on `file`; returns its JSON report.
pub fn validate_glb(file: &std::path::Path) -> serde_json::Value {
    let out = Command::new("node")
        .arg(node_dir().join("validate.mjs"))
        .arg(file)
        .output()
        .expect("run node validate.mjs");
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "validator output is not JSON ({e}): {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}
