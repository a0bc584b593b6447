//! The tree JSON form (DESIGN.md): nested arrays in a versioned envelope.
//!
//! ```json
//! {
//!   "format": "bridgerecon-tree",
//!   "version": 1,
//!   "obb": {"tx": 0, "ty": 0, "rz": 0, "dx": 120, "dy": 12, "tz": 8, "dz": 20},
//!   "root": ["split",
//!     ["similar",
//!       ["shape", {"type": "cuboid", "a": [0,0,0], "b": [0.5,0,0], "w": 0.05, "h": 0.05,
//!                  "family": "chord"}],
//!       {"type": "translate1d", "count": 4, "distance": 0.5, "dir": [1,0,0]}],
//!     ["shape", {"type": "cylinder", "a": [0,0,0], "b": [0,0,1], "r": 0.01}]]
//! }
//! ```
//!
//! * Nodes: `["split", L, R]`, `["similar", child, params]`, `["shape", shape]`.
//! * Similar params: `{"type": "translate1d", "count", "distance", "dir"}`,
//!   `{"type": "translate2d", "count", "d1", "d2", "dir1", "dir2"}`,
//!   `{"type": "reflect", "offset", "normal"}`.
//! * Shapes: `{"type": "cuboid", "a", "b", "w", "h"}`,
//!   `{"type": "cylinder", "a", "b", "r"}`,
//!   `{"type": "irregular", "min", "max", "resolution": [nx,ny,nz], "occupancy":
//!   [nx·ny·nz numbers, x fastest], "mesh"?: {"vertices": [[x,y,z],..], "faces":
//!   [[i,j,k],..]}, "placement"?: {"linear": [[3],[3],[3]], "translation": [3]}}`;
//!   every shape may carry `"family": "<name>"` (alias `"label"`).
//! * `"obb"` is optional; `"format"` must be `"bridgerecon-tree"` and `"version"` 1.
//!   A bare root array (no envelope) is read as a version-1 document without OBB.
//! * Unknown keys, node types, shape types and similar types are errors; so are
//!   wrong arity, non-finite numbers, non-positive sizes, copy counts outside
//!   `1..=10000` and zero direction vectors. Every error names the JSON path of the
//!   offending value, e.g. `$.root[1][2].count`.
//!
//! Writing uses serde_json's shortest round-trip float formatting, so
//! write → read is lossless.

use std::sync::Arc;

use bridgerecon_geom::{Aabb, Cuboid, Cylinder, TriMesh};
use serde_json::{Map, Value};

use crate::node::{Affine, Irregular, Leaf, Node, Shape, SimilarParams};
use crate::{LocalFrame, Result, TreeError};

/// The `"format"` string of a tree document.
pub const FORMAT: &str = "bridgerecon-tree";
/// The schema version this crate writes and reads.
pub const VERSION: u64 = 1;

/// A tree document: the root and, optionally, the OBB that places the bridge-local
/// frame in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeDoc {
    pub root: Node,
    pub obb: Option<LocalFrame>,
}

impl TreeDoc {
    /// A document without OBB.
    pub fn new(root: Node) -> TreeDoc {
        TreeDoc { root, obb: None }
    }
    /// Parses and validates a document (envelope or bare root array).
    pub fn from_json_str(s: &str) -> Result<TreeDoc> {
        check_nesting(s)?;
        let mut de = serde_json::Deserializer::from_str(s);
        // Deep trees are real (a long truss nests ~100 levels); check_nesting bounds
        // the depth instead of serde_json's fixed limit of 128.
        de.disable_recursion_limit();
        let v: Value = <Value as serde::Deserialize>::deserialize(&mut de)
            .and_then(|v| de.end().map(|()| v))
            .map_err(|e| {
                let full = e.to_string();
                let suffix = format!(" at line {} column {}", e.line(), e.column());
                TreeError::Syntax {
                    line: e.line(),
                    column: e.column(),
                    message: full.strip_suffix(&suffix).unwrap_or(&full).to_string(),
                }
            })?;
        TreeDoc::from_json_value(&v)
    }
    /// Reads and validates a parsed JSON value (envelope or bare root array).
    pub fn from_json_value(v: &Value) -> Result<TreeDoc> {
        match v {
            Value::Array(_) => Ok(TreeDoc {
                root: node_from_value(v, "$")?,
                obb: None,
            }),
            Value::Object(o) => {
                let p = "$";
                allow_keys(o, p, &["format", "version", "obb", "root"])?;
                match o.get("format") {
                    Some(Value::String(f)) if f == FORMAT => {}
                    Some(other) => {
                        return Err(TreeError::schema(
                            "$.format",
                            format!("expected \"{FORMAT}\", got {}", short(other)),
                        ))
                    }
                    None => {
                        return Err(TreeError::schema(
                            p,
                            format!("missing \"format\": \"{FORMAT}\""),
                        ))
                    }
                }
                match o.get("version") {
                    Some(Value::Number(n)) if n.as_u64() == Some(VERSION) => {}
                    Some(other) => {
                        return Err(TreeError::schema(
                            "$.version",
                            format!(
                                "unsupported version {} (this reader knows version {VERSION})",
                                short(other)
                            ),
                        ))
                    }
                    None => return Err(TreeError::schema(p, "missing \"version\"")),
                }
                let obb = match o.get("obb") {
                    None | Some(Value::Null) => None,
                    Some(b) => Some(obb_from_value(b, "$.obb")?),
                };
                let root = o
                    .get("root")
                    .ok_or_else(|| TreeError::schema(p, "missing \"root\""))?;
                Ok(TreeDoc {
                    root: node_from_value(root, "$.root")?,
                    obb,
                })
            }
            other => Err(TreeError::schema(
                "$",
                format!(
                    "expected a tree document object or a root node array, got {}",
                    short(other)
                ),
            )),
        }
    }
    /// The envelope as a JSON value.
    pub fn to_json_value(&self) -> Value {
        let mut o = Map::new();
        o.insert("format".into(), Value::from(FORMAT));
        o.insert("version".into(), Value::from(VERSION));
        if let Some(b) = &self.obb {
            o.insert("obb".into(), obb_to_value(b));
        }
        o.insert("root".into(), node_to_value(&self.root));
        Value::Object(o)
    }
    /// Pretty-printed JSON with a trailing newline (the golden-file form).
    pub fn to_json_string(&self) -> String {
        let mut s = serde_json::to_string_pretty(&self.to_json_value()).unwrap_or_default();
        s.push('\n');
        s
    }
}

impl Node {
    /// Reads and validates a bare node array (`["split", L, R]`, ...); errors name
    /// the JSON path below `$`.
    pub fn from_json_value(v: &Value) -> Result<Node> {
        node_from_value(v, "$")
    }
    /// The node as nested JSON arrays.
    pub fn to_json_value(&self) -> Value {
        node_to_value(self)
    }
}

impl LocalFrame {
    /// Reads a box from JSON text: the object `{"tx", "ty", "rz", "dx", "dy", "tz",
    /// "dz"}` (synth's `labels/obb.json`, a tree document's `"obb"`) or an array of
    /// those 7 numbers.
    pub fn from_json_str(s: &str) -> Result<LocalFrame> {
        let v: Value = serde_json::from_str(s).map_err(|e| TreeError::Syntax {
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        match &v {
            Value::Array(a) if a.len() == 7 => {
                let mut b = [0.0; 7];
                for (k, (x, item)) in b.iter_mut().zip(a).enumerate() {
                    *x = num(item, &format!("$[{k}]"))?;
                }
                LocalFrame::from_obb7(b)
            }
            _ => obb_from_value(&v, "$"),
        }
    }
}

impl SimilarParams {
    /// Reads similar parameters from JSON text (`{"type": "reflect", ...}`).
    pub fn from_json_str(s: &str) -> Result<SimilarParams> {
        let v: Value = serde_json::from_str(s).map_err(|e| TreeError::Syntax {
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        similar_from_value(&v, "$")
    }
    /// Reads similar parameters from their JSON object form.
    pub fn from_json_value(v: &Value) -> Result<SimilarParams> {
        similar_from_value(v, "$")
    }
    /// The JSON object form (`{"type": "translate1d", ...}`).
    pub fn to_json_value(&self) -> Value {
        similar_to_value(self)
    }
}

impl Shape {
    /// Reads a shape (without family) from its JSON object form.
    pub fn from_json_value(v: &Value) -> Result<Shape> {
        Ok(leaf_from_value(v, "$")?.shape)
    }
    /// The JSON object form (`{"type": "cuboid", ...}`), without family.
    pub fn to_json_value(&self) -> Value {
        shape_to_value(self, None)
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 {
        let t: String = s.chars().take(37).collect();
        format!("{t}...")
    } else {
        s
    }
}

fn allow_keys(o: &Map<String, Value>, p: &str, keys: &[&str]) -> Result<()> {
    for k in o.keys() {
        if !keys.contains(&k.as_str()) {
            return Err(TreeError::schema(
                format!("{p}.{k}"),
                format!("unknown key \"{k}\" (expected one of {keys:?})"),
            ));
        }
    }
    Ok(())
}

fn field<'a>(o: &'a Map<String, Value>, p: &str, k: &str) -> Result<&'a Value> {
    o.get(k)
        .ok_or_else(|| TreeError::schema(p, format!("missing field \"{k}\"")))
}

fn num(v: &Value, p: &str) -> Result<f64> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        Some(x) => Err(TreeError::invalid(p, format!("must be finite, got {x}"))),
        None => Err(TreeError::schema(
            p,
            format!("expected a number, got {}", short(v)),
        )),
    }
}

fn get_num(o: &Map<String, Value>, p: &str, k: &str) -> Result<f64> {
    num(field(o, p, k)?, &format!("{p}.{k}"))
}

fn vec3(v: &Value, p: &str) -> Result<[f64; 3]> {
    match v {
        Value::Array(a) if a.len() == 3 => Ok([
            num(&a[0], &format!("{p}[0]"))?,
            num(&a[1], &format!("{p}[1]"))?,
            num(&a[2], &format!("{p}[2]"))?,
        ]),
        Value::Array(a) => Err(TreeError::schema(
            p,
            format!("expected 3 numbers, got {}", a.len()),
        )),
        other => Err(TreeError::schema(
            p,
            format!("expected an array of 3 numbers, got {}", short(other)),
        )),
    }
}

fn get_vec3(o: &Map<String, Value>, p: &str, k: &str) -> Result<[f64; 3]> {
    vec3(field(o, p, k)?, &format!("{p}.{k}"))
}

/// The optional `"sag": [s1, s2]` of a translate-2D (absent: `[0, 0]`).
fn get_sag(o: &Map<String, Value>, p: &str) -> Result<[f64; 2]> {
    let pk = format!("{p}.sag");
    match o.get("sag") {
        None => Ok([0.0, 0.0]),
        Some(Value::Array(a)) if a.len() == 2 => Ok([
            num(&a[0], &format!("{pk}[0]"))?,
            num(&a[1], &format!("{pk}[1]"))?,
        ]),
        Some(other) => Err(TreeError::schema(
            &pk,
            format!("expected an array of 2 numbers, got {}", short(other)),
        )),
    }
}

fn get_dir(o: &Map<String, Value>, p: &str, k: &str) -> Result<[f64; 3]> {
    let d = get_vec3(o, p, k)?;
    if crate::node::norm(d) <= crate::MIN_DIR_NORM {
        return Err(TreeError::invalid(
            format!("{p}.{k}"),
            format!("zero direction vector {d:?}"),
        ));
    }
    Ok(d)
}

fn get_size(o: &Map<String, Value>, p: &str, k: &str) -> Result<f64> {
    let x = get_num(o, p, k)?;
    if x <= 0.0 {
        return Err(TreeError::invalid(
            format!("{p}.{k}"),
            format!("size must be > 0, got {x}"),
        ));
    }
    Ok(x)
}

fn get_count(o: &Map<String, Value>, p: &str) -> Result<u32> {
    let v = field(o, p, "count")?;
    let pc = format!("{p}.count");
    let bad = || {
        TreeError::invalid(
            &pc,
            format!(
                "copy count must be an integer in 1..={}, got {}",
                crate::MAX_COPIES,
                short(v)
            ),
        )
    };
    let n = match v {
        Value::Number(n) => {
            if let Some(i) = n.as_u64() {
                i
            } else if let Some(f) = n.as_f64() {
                if f.fract() == 0.0 && f >= 0.0 && f <= f64::from(u32::MAX) {
                    f as u64
                } else {
                    return Err(bad());
                }
            } else {
                return Err(bad());
            }
        }
        _ => {
            return Err(TreeError::schema(
                &pc,
                format!("expected an integer copy count, got {}", short(v)),
            ))
        }
    };
    if n < 1 || n > u64::from(crate::MAX_COPIES) {
        return Err(bad());
    }
    Ok(n as u32)
}

fn type_of<'a>(o: &'a Map<String, Value>, p: &str) -> Result<&'a str> {
    match o.get("type") {
        Some(Value::String(s)) => Ok(s),
        Some(other) => Err(TreeError::schema(
            format!("{p}.type"),
            format!("expected a type name string, got {}", short(other)),
        )),
        None => Err(TreeError::schema(p, "missing field \"type\"")),
    }
}

/// Deepest JSON nesting a tree document may have: a tree of [`crate::decode::MAX_DEPTH`]
/// levels plus the envelope and a shape's parameter object.
pub const MAX_JSON_NESTING: usize = crate::decode::MAX_DEPTH + 8;

/// Rejects documents nested deeper than [`MAX_JSON_NESTING`] before parsing, so no
/// input can exhaust the stack; the message gives the line.
fn check_nesting(s: &str) -> Result<()> {
    let (mut depth, mut in_str, mut esc, mut line, mut col) =
        (0usize, false, false, 1usize, 0usize);
    for b in s.bytes() {
        col += 1;
        if in_str {
            match (esc, b) {
                (true, _) => esc = false,
                (false, b'\\') => esc = true,
                (false, b'"') => in_str = false,
                _ => {}
            }
            continue;
        }
        match b {
            b'"' => in_str = true,
            b'[' | b'{' => {
                depth += 1;
                if depth > MAX_JSON_NESTING {
                    return Err(TreeError::Syntax {
                        line,
                        column: col,
                        message: format!("nesting deeper than {MAX_JSON_NESTING} levels: not a tree bridgerecon can hold"),
                    });
                }
            }
            b']' | b'}' => depth = depth.saturating_sub(1),
            b'\n' => {
                line += 1;
                col = 0;
            }
            _ => {}
        }
    }
    Ok(())
}

fn node_from_value(v: &Value, p: &str) -> Result<Node> {
    let a = match v {
        Value::Array(a) => a,
        other => {
            return Err(TreeError::schema(
                p,
                format!(
                    "expected a node array [\"split\"|\"similar\"|\"shape\", ...], got {}",
                    short(other)
                ),
            ))
        }
    };
    let tag = match a.first() {
        Some(Value::String(s)) => s.as_str(),
        Some(other) => {
            return Err(TreeError::schema(
                format!("{p}[0]"),
                format!("expected a node type string, got {}", short(other)),
            ))
        }
        None => return Err(TreeError::schema(p, "empty node array")),
    };
    let arity = |n: usize, form: &str| -> Result<()> {
        if a.len() == n {
            Ok(())
        } else {
            Err(TreeError::schema(
                p,
                format!(
                    "a {tag} node is {form} ({n} elements), got {} elements",
                    a.len()
                ),
            ))
        }
    };
    match tag {
        "split" => {
            arity(3, "[\"split\", left, right]")?;
            Ok(Node::split(
                node_from_value(&a[1], &format!("{p}[1]"))?,
                node_from_value(&a[2], &format!("{p}[2]"))?,
            ))
        }
        "similar" => {
            arity(3, "[\"similar\", child, params]")?;
            let params = similar_from_value(&a[2], &format!("{p}[2]"))?;
            Ok(Node::similar(
                node_from_value(&a[1], &format!("{p}[1]"))?,
                params,
            ))
        }
        "shape" => {
            arity(2, "[\"shape\", shape]")?;
            Ok(Node::Shape(leaf_from_value(&a[1], &format!("{p}[1]"))?))
        }
        other => Err(TreeError::schema(
            format!("{p}[0]"),
            format!("unknown node type \"{other}\" (expected \"split\", \"similar\" or \"shape\")"),
        )),
    }
}

fn similar_from_value(v: &Value, p: &str) -> Result<SimilarParams> {
    let o = v.as_object().ok_or_else(|| {
        TreeError::schema(
            p,
            format!("expected a similar parameter object, got {}", short(v)),
        )
    })?;
    let t = type_of(o, p)?;
    let params = match t {
        "translate1d" => {
            allow_keys(o, p, &["type", "count", "distance", "dir"])?;
            SimilarParams::Translate1D {
                count: get_count(o, p)?,
                distance: get_num(o, p, "distance")?,
                dir: get_dir(o, p, "dir")?,
            }
        }
        "translate2d" => {
            allow_keys(o, p, &["type", "count", "d1", "d2", "dir1", "dir2", "sag"])?;
            SimilarParams::Translate2D {
                count: get_count(o, p)?,
                d1: get_num(o, p, "d1")?,
                d2: get_num(o, p, "d2")?,
                dir1: get_dir(o, p, "dir1")?,
                dir2: get_dir(o, p, "dir2")?,
                sag: get_sag(o, p)?,
            }
        }
        "reflect" => {
            allow_keys(o, p, &["type", "offset", "normal"])?;
            SimilarParams::Reflect {
                offset: get_num(o, p, "offset")?,
                normal: get_dir(o, p, "normal")?,
            }
        }
        other => {
            return Err(TreeError::schema(
                format!("{p}.type"),
                format!(
                    "unknown similar type \"{other}\" (expected \"translate1d\", \
                     \"translate2d\" or \"reflect\")"
                ),
            ))
        }
    };
    params.check(p)?;
    Ok(params)
}

fn family_of(o: &Map<String, Value>, p: &str) -> Result<Option<String>> {
    let f = o.get("family");
    let l = o.get("label");
    if f.is_some() && l.is_some() {
        return Err(TreeError::schema(
            p,
            "give either \"family\" or its alias \"label\", not both",
        ));
    }
    match (f, l) {
        (Some(v), _) | (None, Some(v)) => match v {
            Value::String(s) => Ok(Some(s.clone())),
            Value::Null => Ok(None),
            other => Err(TreeError::schema(
                format!("{p}.{}", if f.is_some() { "family" } else { "label" }),
                format!("expected a family name string, got {}", short(other)),
            )),
        },
        (None, None) => Ok(None),
    }
}

fn leaf_from_value(v: &Value, p: &str) -> Result<Leaf> {
    let o = v.as_object().ok_or_else(|| {
        TreeError::schema(p, format!("expected a shape object, got {}", short(v)))
    })?;
    let t = type_of(o, p)?;
    let family = family_of(o, p)?;
    let shape = match t {
        "cuboid" => {
            allow_keys(o, p, &["type", "a", "b", "w", "h", "family", "label"])?;
            Shape::Cuboid(Cuboid {
                a: get_vec3(o, p, "a")?,
                b: get_vec3(o, p, "b")?,
                w: get_size(o, p, "w")?,
                h: get_size(o, p, "h")?,
            })
        }
        "cylinder" => {
            allow_keys(o, p, &["type", "a", "b", "r", "family", "label"])?;
            Shape::Cylinder(Cylinder {
                a: get_vec3(o, p, "a")?,
                b: get_vec3(o, p, "b")?,
                r: get_size(o, p, "r")?,
            })
        }
        "irregular" => {
            allow_keys(
                o,
                p,
                &[
                    "type",
                    "min",
                    "max",
                    "resolution",
                    "occupancy",
                    "mesh",
                    "placement",
                    "family",
                    "label",
                ],
            )?;
            Shape::Irregular(irregular_from(o, p)?)
        }
        other => {
            return Err(TreeError::schema(
                format!("{p}.type"),
                format!(
                    "unknown shape type \"{other}\" (expected \"cuboid\", \"cylinder\" or \
                     \"irregular\")"
                ),
            ))
        }
    };
    shape.check(p)?;
    Ok(Leaf { shape, family })
}

fn array<'a>(v: &'a Value, p: &str, what: &str) -> Result<&'a Vec<Value>> {
    v.as_array()
        .ok_or_else(|| TreeError::schema(p, format!("expected {what}, got {}", short(v))))
}

fn irregular_from(o: &Map<String, Value>, p: &str) -> Result<Irregular> {
    let min = get_vec3(o, p, "min")?;
    let max = get_vec3(o, p, "max")?;
    let pr = format!("{p}.resolution");
    let rv = array(field(o, p, "resolution")?, &pr, "[nx, ny, nz]")?;
    if rv.len() != 3 {
        return Err(TreeError::schema(
            &pr,
            format!("expected 3 integers, got {}", rv.len()),
        ));
    }
    let mut resolution = [0usize; 3];
    for (k, x) in rv.iter().enumerate() {
        resolution[k] = x
            .as_u64()
            .filter(|&n| n >= 1)
            .and_then(|n| usize::try_from(n).ok())
            .ok_or_else(|| {
                TreeError::invalid(
                    format!("{pr}[{k}]"),
                    format!("expected an integer >= 1, got {}", short(x)),
                )
            })?;
    }
    let po = format!("{p}.occupancy");
    let ov = array(field(o, p, "occupancy")?, &po, "an array of numbers")?;
    let mut occ = Vec::with_capacity(ov.len());
    for (i, x) in ov.iter().enumerate() {
        occ.push(num(x, &format!("{po}[{i}]"))? as f32);
    }
    let mesh = match o.get("mesh") {
        None | Some(Value::Null) => None,
        Some(m) => Some(Arc::new(mesh_from(m, &format!("{p}.mesh"))?)),
    };
    let placement = match o.get("placement") {
        None | Some(Value::Null) => Affine::IDENTITY,
        Some(m) => affine_from(m, &format!("{p}.placement"))?,
    };
    Ok(Irregular {
        bbox: Aabb { min, max },
        resolution,
        occupancy: occ.into(),
        mesh,
        placement,
    })
}

fn mesh_from(v: &Value, p: &str) -> Result<TriMesh> {
    let o = v
        .as_object()
        .ok_or_else(|| TreeError::schema(p, format!("expected a mesh object, got {}", short(v))))?;
    allow_keys(o, p, &["vertices", "faces"])?;
    let pv = format!("{p}.vertices");
    let vertices = array(field(o, p, "vertices")?, &pv, "an array of [x, y, z]")?
        .iter()
        .enumerate()
        .map(|(i, x)| vec3(x, &format!("{pv}[{i}]")))
        .collect::<Result<Vec<_>>>()?;
    let pf = format!("{p}.faces");
    let mut faces = Vec::new();
    for (i, f) in array(field(o, p, "faces")?, &pf, "an array of [i, j, k]")?
        .iter()
        .enumerate()
    {
        let pi = format!("{pf}[{i}]");
        let a = array(f, &pi, "[i, j, k]")?;
        if a.len() != 3 {
            return Err(TreeError::schema(
                &pi,
                format!("expected 3 vertex indices, got {}", a.len()),
            ));
        }
        let mut face = [0u32; 3];
        for (k, x) in a.iter().enumerate() {
            face[k] = x
                .as_u64()
                .and_then(|n| u32::try_from(n).ok())
                .filter(|&n| (n as usize) < vertices.len())
                .ok_or_else(|| {
                    TreeError::invalid(
                        format!("{pi}[{k}]"),
                        format!(
                            "expected a vertex index < {}, got {}",
                            vertices.len(),
                            short(x)
                        ),
                    )
                })?;
        }
        faces.push(face);
    }
    Ok(TriMesh { vertices, faces })
}

fn affine_from(v: &Value, p: &str) -> Result<Affine> {
    let o = v.as_object().ok_or_else(|| {
        TreeError::schema(
            p,
            format!(
                "expected {{\"linear\": [[3],[3],[3]], \"translation\": [3]}}, got {}",
                short(v)
            ),
        )
    })?;
    allow_keys(o, p, &["linear", "translation"])?;
    let pl = format!("{p}.linear");
    let rows = array(field(o, p, "linear")?, &pl, "3 rows of 3 numbers")?;
    if rows.len() != 3 {
        return Err(TreeError::schema(
            &pl,
            format!("expected 3 rows, got {}", rows.len()),
        ));
    }
    let mut linear = [[0.0; 3]; 3];
    for (r, row) in rows.iter().enumerate() {
        linear[r] = vec3(row, &format!("{pl}[{r}]"))?;
    }
    let m = Affine {
        linear,
        translation: get_vec3(o, p, "translation")?,
    };
    crate::validate::check_affine(p, "placement", &m)?;
    Ok(m)
}

fn obb_from_value(v: &Value, p: &str) -> Result<LocalFrame> {
    let o = v.as_object().ok_or_else(|| {
        TreeError::schema(
            p,
            format!(
                "expected {{\"tx\", \"ty\", \"rz\", \"dx\", \"dy\", \"tz\", \"dz\"}}, got {}",
                short(v)
            ),
        )
    })?;
    let keys = ["tx", "ty", "rz", "dx", "dy", "tz", "dz"];
    allow_keys(o, p, &keys)?;
    let mut b = [0.0; 7];
    for (i, k) in keys.iter().enumerate() {
        b[i] = get_num(o, p, k)?;
    }
    LocalFrame::from_obb7(b).map_err(|e| match e {
        TreeError::Invalid { message, .. } => TreeError::invalid(p, message),
        other => other,
    })
}

fn obb_to_value(b: &LocalFrame) -> Value {
    let keys = ["tx", "ty", "rz", "dx", "dy", "tz", "dz"];
    let mut o = Map::new();
    for (k, x) in keys.iter().zip(b.to_obb7()) {
        o.insert((*k).into(), Value::from(x));
    }
    Value::Object(o)
}

fn v3(v: [f64; 3]) -> Value {
    Value::Array(v.iter().map(|&x| Value::from(x)).collect())
}

fn node_to_value(n: &Node) -> Value {
    match n {
        Node::Split(l, r) => Value::Array(vec!["split".into(), node_to_value(l), node_to_value(r)]),
        Node::Similar(c, s) => Value::Array(vec![
            "similar".into(),
            node_to_value(c),
            similar_to_value(s),
        ]),
        Node::Shape(leaf) => Value::Array(vec![
            "shape".into(),
            shape_to_value(&leaf.shape, leaf.family.as_deref()),
        ]),
    }
}

fn similar_to_value(s: &SimilarParams) -> Value {
    let mut o = Map::new();
    o.insert("type".into(), s.similar_type().name().into());
    match *s {
        SimilarParams::Translate1D {
            count,
            distance,
            dir,
        } => {
            o.insert("count".into(), count.into());
            o.insert("distance".into(), distance.into());
            o.insert("dir".into(), v3(dir));
        }
        SimilarParams::Translate2D {
            count,
            d1,
            d2,
            dir1,
            dir2,
            sag,
        } => {
            o.insert("count".into(), count.into());
            o.insert("d1".into(), d1.into());
            o.insert("d2".into(), d2.into());
            o.insert("dir1".into(), v3(dir1));
            o.insert("dir2".into(), v3(dir2));
            if sag != [0.0, 0.0] {
                o.insert(
                    "sag".into(),
                    Value::Array(sag.iter().map(|&x| Value::from(x)).collect()),
                );
            }
        }
        SimilarParams::Reflect { offset, normal } => {
            o.insert("offset".into(), offset.into());
            o.insert("normal".into(), v3(normal));
        }
    }
    Value::Object(o)
}

fn shape_to_value(s: &Shape, family: Option<&str>) -> Value {
    let mut o = Map::new();
    o.insert("type".into(), s.kind().name().into());
    match s {
        Shape::Cuboid(c) => {
            o.insert("a".into(), v3(c.a));
            o.insert("b".into(), v3(c.b));
            o.insert("w".into(), c.w.into());
            o.insert("h".into(), c.h.into());
        }
        Shape::Cylinder(c) => {
            o.insert("a".into(), v3(c.a));
            o.insert("b".into(), v3(c.b));
            o.insert("r".into(), c.r.into());
        }
        Shape::Irregular(g) => {
            o.insert("min".into(), v3(g.bbox.min));
            o.insert("max".into(), v3(g.bbox.max));
            o.insert(
                "resolution".into(),
                Value::Array(g.resolution.iter().map(|&n| Value::from(n)).collect()),
            );
            o.insert(
                "occupancy".into(),
                Value::Array(
                    g.occupancy
                        .iter()
                        .map(|&x| Value::from(f64::from(x)))
                        .collect(),
                ),
            );
            if let Some(m) = &g.mesh {
                let mut mo = Map::new();
                mo.insert(
                    "vertices".into(),
                    Value::Array(m.vertices.iter().map(|&p| v3(p)).collect()),
                );
                mo.insert(
                    "faces".into(),
                    Value::Array(
                        m.faces
                            .iter()
                            .map(|f| Value::Array(f.iter().map(|&i| Value::from(i)).collect()))
                            .collect(),
                    ),
                );
                o.insert("mesh".into(), Value::Object(mo));
            }
            if g.placement != Affine::IDENTITY {
                let mut po = Map::new();
                po.insert(
                    "linear".into(),
                    Value::Array(g.placement.linear.iter().map(|&r| v3(r)).collect()),
                );
                po.insert("translation".into(), v3(g.placement.translation));
                o.insert("placement".into(), Value::Object(po));
            }
        }
    }
    if let Some(f) = family {
        o.insert("family".into(), f.into());
    }
    Value::Object(o)
}
