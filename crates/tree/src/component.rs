//! Components: the assembled, expanded output of a tree.

use crate::node::{ComponentKind, Shape};

/// One component of the assembled model (one copy of one shape leaf).
///
/// * `id` — position in the assembly's output, `0..n`. The order is deterministic:
///   depth first, left before right; at a similar node all components of copy 0
///   (the original) come first, then copy 1, ... .
/// * `kind` — cuboid, cylinder or irregular.
/// * `family` — the leaf's `"family"` label (e.g. `"chord"`, `"cable"`), or the kind
///   name (`"cuboid"`, ...) when the leaf has none.
/// * `path` — the tree path of the shape leaf (syntax in [`crate::path`]), e.g.
///   `"/0/s/1"`. All copies of one leaf share it.
/// * `copy` — which copy of each enclosing similar node this is, outermost first
///   (`copy.len()` = number of similar nodes above the leaf; `0` = the original,
///   `1` = the mirrored copy of a reflection).
/// * `local` — the shape in the bridge-local normalised frame.
/// * `world` — the same shape in the world frame (metres).
#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    pub id: usize,
    pub kind: ComponentKind,
    pub family: String,
    pub path: String,
    pub copy: Vec<u32>,
    pub local: Shape,
    pub world: Shape,
}

impl Component {
    /// A unique, readable name: the path followed by the copy indices,
    /// e.g. `"/0/s/1#3.1"` (copy 3 of the outer, 1 of the inner similar node); just
    /// the path when there are no similar nodes above.
    pub fn name(&self) -> String {
        if self.copy.is_empty() {
            return self.path.clone();
        }
        let c: Vec<String> = self.copy.iter().map(|c| c.to_string()).collect();
        format!("{}#{}", self.path, c.join("."))
    }
}

impl Component {
    /// The JSON object form: `{"id", "kind", "family", "path", "copy", "local",
    /// "world"}`, the shapes in the tree JSON shape form (without family).
    pub fn to_json_value(&self) -> serde_json::Value {
        serde_json::json!({
            "id": self.id,
            "kind": self.kind.name(),
            "family": self.family,
            "path": self.path,
            "copy": self.copy,
            "local": self.local.to_json_value(),
            "world": self.world.to_json_value(),
        })
    }
}
