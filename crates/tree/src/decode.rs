//! Level-batched decoding of a parse tree from a root code (paper Algorithm 1).
//!
//! The recursion of Algorithm 1 cannot be exported to ONNX, so it runs here: the
//! networks are separate heads behind the [`HeadRunner`] trait (implemented over
//! ONNX Runtime elsewhere; this crate stays free of it), and the tree is decoded
//! **level by level**: all nodes of a level go through the node classifier in one
//! batched call, then the split nodes through the split head in one call, the similar
//! nodes through the similar head, the shape nodes through the shape classifier and
//! each shape head in one call per head. At most 7 calls per level.
//!
//! **Limits** ([`DecodeOptions`]): a node at depth `max_depth` is decoded as a shape
//! whatever the classifier says, and a split or similar node whose children would
//! push the tree past `max_nodes` is decoded as a shape too. With
//! [`LimitPolicy::Error`] the first such node ends decoding with
//! [`DecodeError::Limit`] (naming the node); with [`LimitPolicy::Truncate`] the tree
//! is returned with [`Decoded::truncated`] set and a warning per forced node. Either
//! way the work is bounded by `max_nodes` head rows: a bad model cannot hang it or
//! blow up memory.
//!
//! **Outputs → tree** (all in the bridge-local normalised frame):
//! * node classifier logits `[split, similar, shape]`: the arg-max (first wins ties);
//! * similar params (16): [`SimilarParams::from_vec16`] after the copy count is
//!   clamped to `1..=max_copies`; a zero direction becomes `+x` (a repair);
//! * cuboid (8), cylinder (7): sizes `w, h, r` below `min_size` (or negative) become
//!   `max(|x|, min_size)`, a zero-length axis is lengthened to `min_size` along `+z`;
//! * irregular: the box's corners are sorted per axis and widened to `min_size`; the
//!   occupancy (`R³`, x fastest) is clamped into `[0, 1]`.
//!
//! Each repair adds a warning naming the node path ([`crate::path`]). Non-finite
//! outputs are errors ([`DecodeError::Output`]) naming the head and the node.

use crate::node::{Irregular, Node, Shape, SimilarParams};
use crate::path;
use bridgerecon_geom::{Aabb, Cuboid, Cylinder};
use std::collections::BTreeMap;

/// An error a [`HeadRunner`] returns (e.g. an ONNX Runtime error).
pub type HeadError = Box<dyn std::error::Error + Send + Sync>;

/// The decoder heads, each run on a batch of `n` codes (`codes.len() == n · code_dim`,
/// row-major) and returning one row per code, in order.
pub trait HeadRunner {
    /// Length of a node code.
    fn code_dim(&self) -> usize;
    /// Node classifier: logits `[split, similar, shape]` per code.
    fn node_cls(&mut self, codes: &[f32]) -> Result<Vec<[f32; 3]>, HeadError>;
    /// Split head: `(left, right)` child codes, each `n · code_dim`.
    fn split(&mut self, codes: &[f32]) -> Result<(Vec<f32>, Vec<f32>), HeadError>;
    /// Similar head: the child codes (`n · code_dim`) and the 16 parameters per code.
    fn similar(&mut self, codes: &[f32]) -> Result<(Vec<f32>, Vec<[f32; 16]>), HeadError>;
    /// Shape classifier: logits `[cuboid, cylinder, irregular]` per code.
    fn shape_cls(&mut self, codes: &[f32]) -> Result<Vec<[f32; 3]>, HeadError>;
    /// Cuboid head: `[a(3), b(3), w, h]` per code.
    fn cuboid(&mut self, codes: &[f32]) -> Result<Vec<[f32; 8]>, HeadError>;
    /// Cylinder head: `[a(3), b(3), r]` per code.
    fn cylinder(&mut self, codes: &[f32]) -> Result<Vec<[f32; 7]>, HeadError>;
    /// Irregular head: the box `[min(3), max(3)]` and the occupancy grid per code.
    fn irregular(&mut self, codes: &[f32]) -> Result<Vec<IrregularOutput>, HeadError>;
}

/// One row of the irregular head.
#[derive(Debug, Clone, PartialEq)]
pub struct IrregularOutput {
    /// `[min x, y, z, max x, y, z]`, bridge-local.
    pub bbox: [f32; 6],
    /// `[nx, ny, nz]` (`R, R, R` for the bundle's networks).
    pub resolution: [usize; 3],
    /// `nx·ny·nz` probabilities, x fastest (index `[z][y][x]`).
    pub occupancy: Vec<f32>,
}

/// The largest [`DecodeOptions::max_depth`] accepted (trees are built and dropped
/// recursively).
pub const MAX_DEPTH: usize = 1000;

/// What to do when a limit is reached.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LimitPolicy {
    /// Fail with [`DecodeError::Limit`].
    Error,
    /// Decode the offending nodes as shapes and flag the tree as truncated.
    #[default]
    Truncate,
}

/// Settings of [`decode`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecodeOptions {
    /// The deepest level (the root is depth 0); nodes there are shapes. Default 200:
    /// ground-truth trees of long trusses nest about 100 levels deep.
    pub max_depth: usize,
    /// The most nodes the tree may have (the root included), ≥ 1.
    pub max_nodes: usize,
    /// The largest copy count a similar node may carry (counts are clamped).
    pub max_copies: u32,
    /// The smallest size (local units) of a shape's section, radius, axis or box.
    pub min_size: f64,
    pub on_limit: LimitPolicy,
}

impl Default for DecodeOptions {
    /// Depth 24, 4096 nodes, 256 copies, sizes ≥ 1e-4, truncate.
    fn default() -> Self {
        DecodeOptions {
            max_depth: 200,
            max_nodes: 4096,
            max_copies: 256,
            min_size: 1e-4,
            on_limit: LimitPolicy::Truncate,
        }
    }
}

/// A decoded tree and what happened on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    pub root: Node,
    /// A limit forced at least one node to be a shape.
    pub truncated: bool,
    /// Repairs and forced nodes, each naming a node path.
    pub warnings: Vec<String>,
    /// Nodes in the tree.
    pub nodes: usize,
    /// Depth of the deepest node (the root is 0).
    pub depth: usize,
    /// Levels decoded.
    pub levels: usize,
    /// Head calls made (each a batch).
    pub calls: usize,
    /// The node classifier's answer at every node it classified, in decoding order
    /// (level by level): what [`crate::search_structure`] draws its alternatives from.
    pub choices: Vec<Choice>,
}

/// The node classifier's answer at one node.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// The node's tree path.
    pub path: String,
    /// Softmax probabilities `[split, similar, shape]`.
    pub probs: [f32; 3],
    /// The type decoded (0 split, 1 similar, 2 shape): the arg-max, or the forced type.
    pub chosen: usize,
}

impl Choice {
    /// The most probable type other than the chosen one and its probability.
    pub fn runner_up(&self) -> (usize, f32) {
        let mut best = (usize::MAX, f32::NEG_INFINITY);
        for (k, &p) in self.probs.iter().enumerate() {
            if k != self.chosen && p > best.1 {
                best = (k, p);
            }
        }
        best
    }
}

fn softmax3(l: &[f32; 3]) -> [f32; 3] {
    let m = l[0].max(l[1]).max(l[2]);
    let e = l.map(|x| (x - m).exp());
    let s = e[0] + e[1] + e[2];
    e.map(|x| x / s)
}

/// Why decoding failed.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// A head returned an error.
    #[error("decoder head {head}: {source}")]
    Head {
        head: &'static str,
        #[source]
        source: HeadError,
    },
    /// A head returned the wrong number of rows, a wrong row length or a non-finite
    /// value; `path` names the first node concerned.
    #[error("decoder head {head} at node {path}: {message}")]
    Output {
        head: &'static str,
        path: String,
        message: String,
    },
    /// A limit was reached with [`LimitPolicy::Error`].
    #[error("node {path}: {message}")]
    Limit { path: String, message: String },
    /// Bad options or a bad root code.
    #[error("invalid decode input: {0}")]
    Invalid(String),
}

enum Slot {
    Split(usize, usize),
    Similar(usize, SimilarParams),
    Shape(Shape),
    Pending,
}

struct Item {
    id: usize,
    path: String,
    code: Vec<f32>,
}

fn head_err(head: &'static str) -> impl FnOnce(HeadError) -> DecodeError {
    move |source| DecodeError::Head { head, source }
}

fn check_rows<T>(head: &'static str, rows: &[T], items: &[&Item]) -> Result<(), DecodeError> {
    if rows.len() != items.len() {
        return Err(DecodeError::Output {
            head,
            path: items.first().map_or("/".into(), |i| i.path.clone()),
            message: format!("expected {} rows, got {}", items.len(), rows.len()),
        });
    }
    Ok(())
}

fn check_finite(head: &'static str, path: &str, v: &[f32]) -> Result<(), DecodeError> {
    if let Some(k) = v.iter().position(|x| !x.is_finite()) {
        return Err(DecodeError::Output {
            head,
            path: path.to_string(),
            message: format!("value {k} is {} (expected a finite number)", v[k]),
        });
    }
    Ok(())
}

fn argmax3(v: &[f32; 3]) -> usize {
    let mut t = 0;
    for k in 1..3 {
        if v[k] > v[t] {
            t = k;
        }
    }
    t
}

fn gather(items: &[&Item], dim: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(items.len() * dim);
    for it in items {
        out.extend_from_slice(&it.code);
    }
    out
}

fn split_codes(
    head: &'static str,
    flat: &[f32],
    items: &[&Item],
    dim: usize,
) -> Result<Vec<Vec<f32>>, DecodeError> {
    if flat.len() != items.len() * dim {
        return Err(DecodeError::Output {
            head,
            path: items.first().map_or("/".into(), |i| i.path.clone()),
            message: format!(
                "expected {} codes of {dim} values, got {} values",
                items.len(),
                flat.len()
            ),
        });
    }
    let rows: Vec<Vec<f32>> = flat.chunks(dim).map(<[f32]>::to_vec).collect();
    for (r, it) in rows.iter().zip(items) {
        check_finite(head, &it.path, r)?;
    }
    Ok(rows)
}

/// A node path for a warning: paths of deep nodes (hundreds of `/1`) are shortened
/// to their first and last steps and their depth.
pub fn short_path(path: &str) -> String {
    const KEEP: usize = 24;
    if path.len() <= 3 * KEEP {
        return path.to_string();
    }
    let depth = path.matches('/').count();
    format!(
        "{}…{} (depth {depth})",
        &path[..KEEP],
        &path[path.len() - KEEP..]
    )
}

fn sized(x: f64, min: f64, what: &str, path: &str, warnings: &mut Vec<String>) -> f64 {
    if x >= min {
        x
    } else {
        let y = x.abs().max(min);
        warnings.push(format!("{}: {what} {x} repaired to {y}", short_path(path)));
        y
    }
}

fn axis_ends(
    a: [f64; 3],
    mut b: [f64; 3],
    min: f64,
    path: &str,
    warnings: &mut Vec<String>,
) -> ([f64; 3], [f64; 3]) {
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    if crate::node::norm(d) < min {
        b = [a[0], a[1], a[2] + min];
        warnings.push(format!(
            "{path}: zero-length axis lengthened to {min} along +z"
        ));
    }
    (a, b)
}

fn to_f64<const N: usize>(v: &[f32; N]) -> [f64; N] {
    v.map(f64::from)
}

fn similar_params(
    raw: &[f32; 16],
    opts: &DecodeOptions,
    path: &str,
    warnings: &mut Vec<String>,
) -> Result<SimilarParams, DecodeError> {
    let mut v = to_f64(raw);
    let t = argmax3(&[raw[0], raw[1], raw[2]]);
    if t < 2 {
        let c = v[3].round();
        let hi = f64::from(opts.max_copies.max(1));
        if !(1.0..=hi).contains(&c) {
            let cc = c.clamp(1.0, hi);
            warnings.push(format!("{path}: copy count {} clamped to {cc}", v[3]));
            v[3] = cc;
        }
    }
    // start index of each direction vector of the type
    let dirs: &[usize] = match t {
        0 => &[5],
        1 => &[6, 9],
        _ => &[4],
    };
    for &k in dirs {
        let d = &mut v[k..k + 3];
        if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() <= crate::node::MIN_DIR_NORM {
            warnings.push(format!("{path}: zero direction vector replaced by +x"));
            d.copy_from_slice(&[1.0, 0.0, 0.0]);
        }
    }
    SimilarParams::from_vec16(&v).map_err(|e| DecodeError::Output {
        head: "similar",
        path: path.to_string(),
        message: e.to_string(),
    })
}

/// Decodes a tree from `root_code` (`code_dim` values) with `heads`; see the module
/// documentation for the order of calls, the limits and the repairs.
pub fn decode(
    heads: &mut dyn HeadRunner,
    root_code: &[f32],
    opts: &DecodeOptions,
) -> Result<Decoded, DecodeError> {
    decode_forced(heads, root_code, opts, &BTreeMap::new())
}

/// [`decode`] with the node type at some paths given instead of the classifier's
/// arg-max (`forced`: path → 0 split, 1 similar, 2 shape). Everything outside the
/// subtrees of the forced nodes decodes exactly as [`decode`] does (a node's code
/// depends only on its ancestors). The limits still apply.
pub fn decode_forced(
    heads: &mut dyn HeadRunner,
    root_code: &[f32],
    opts: &DecodeOptions,
    forced: &BTreeMap<String, usize>,
) -> Result<Decoded, DecodeError> {
    if let Some((p, t)) = forced.iter().find(|(_, &t)| t > 2) {
        return Err(DecodeError::Invalid(format!(
            "forced node type {t} at {p} (0 split, 1 similar, 2 shape)"
        )));
    }
    let dim = heads.code_dim();
    if dim == 0 || root_code.len() != dim {
        return Err(DecodeError::Invalid(format!(
            "root code has {} values, the heads take codes of {dim}",
            root_code.len()
        )));
    }
    if opts.max_nodes == 0
        || opts.max_depth > MAX_DEPTH
        || !(opts.min_size.is_finite() && opts.min_size > 0.0)
    {
        return Err(DecodeError::Invalid(format!(
            "need 1 <= max_nodes, max_depth <= {MAX_DEPTH} and min_size > 0, got {}, {} and {}",
            opts.max_nodes, opts.max_depth, opts.min_size
        )));
    }
    check_finite("encoder", path::ROOT, root_code)?;
    let mut slots: Vec<Slot> = vec![Slot::Pending];
    let mut warnings = Vec::new();
    let mut truncated = false;
    let mut calls = 0usize;
    let mut choices = Vec::new();
    let mut levels = 0usize;
    let mut depth = 0usize;
    let mut frontier = vec![Item {
        id: 0,
        path: path::ROOT.to_string(),
        code: root_code.to_vec(),
    }];
    while !frontier.is_empty() {
        depth = levels;
        levels += 1;
        // 1. node types (forced to shape at the depth limit)
        let at_limit = depth >= opts.max_depth;
        let mut types: Vec<usize> = if at_limit {
            vec![2; frontier.len()]
        } else {
            let refs: Vec<&Item> = frontier.iter().collect();
            let logits = heads
                .node_cls(&gather(&refs, dim))
                .map_err(head_err("node_cls"))?;
            calls += 1;
            check_rows("node_cls", &logits, &refs)?;
            let mut types = Vec::with_capacity(refs.len());
            for (l, it) in logits.iter().zip(&refs) {
                check_finite("node_cls", &it.path, l)?;
                let chosen = forced.get(&it.path).copied().unwrap_or_else(|| argmax3(l));
                choices.push(Choice {
                    path: it.path.clone(),
                    probs: softmax3(l),
                    chosen,
                });
                types.push(chosen);
            }
            types
        };
        if at_limit {
            // nodes that would have been inner nodes are not known without the
            // classifier; the depth limit itself is the flag
            if opts.on_limit == LimitPolicy::Error {
                return Err(DecodeError::Limit {
                    path: frontier[0].path.clone(),
                    message: format!(
                        "depth limit {} reached with {} nodes still to decode",
                        opts.max_depth,
                        frontier.len()
                    ),
                });
            }
            truncated = true;
            warnings.push(format!(
                "depth limit {} reached: {} nodes at that depth decoded as shapes (e.g. {})",
                opts.max_depth,
                frontier.len(),
                short_path(&frontier[0].path)
            ));
        }
        // 2. node budget: children of split (2) and similar (1) nodes
        let mut budget = opts.max_nodes.saturating_sub(slots.len());
        for (t, it) in types.iter_mut().zip(&frontier) {
            let need = match *t {
                0 => 2,
                1 => 1,
                _ => 0,
            };
            if need > budget {
                if opts.on_limit == LimitPolicy::Error {
                    return Err(DecodeError::Limit {
                        path: it.path.clone(),
                        message: format!(
                            "node limit {} reached (the tree would grow past it here)",
                            opts.max_nodes
                        ),
                    });
                }
                truncated = true;
                warnings.push(format!(
                    "{}: node limit {} reached, decoded as a shape",
                    it.path, opts.max_nodes
                ));
                *t = 2;
            } else {
                budget -= need;
            }
        }
        let group = |k: usize| -> Vec<&Item> {
            frontier
                .iter()
                .zip(&types)
                .filter(|(_, &t)| t == k)
                .map(|(it, _)| it)
                .collect()
        };
        let (splits, similars, shapes) = (group(0), group(1), group(2));
        let mut next = Vec::new();
        // 3. split head
        if !splits.is_empty() {
            let (l, r) = heads
                .split(&gather(&splits, dim))
                .map_err(head_err("split"))?;
            calls += 1;
            let l = split_codes("split", &l, &splits, dim)?;
            let r = split_codes("split", &r, &splits, dim)?;
            for ((it, lc), rc) in splits.iter().zip(l).zip(r) {
                let (li, ri) = (slots.len(), slots.len() + 1);
                slots.push(Slot::Pending);
                slots.push(Slot::Pending);
                slots[it.id] = Slot::Split(li, ri);
                next.push(Item {
                    id: li,
                    path: path::child(&it.path, "0"),
                    code: lc,
                });
                next.push(Item {
                    id: ri,
                    path: path::child(&it.path, "1"),
                    code: rc,
                });
            }
        }
        // 4. similar head
        if !similars.is_empty() {
            let (c, p) = heads
                .similar(&gather(&similars, dim))
                .map_err(head_err("similar"))?;
            calls += 1;
            let c = split_codes("similar", &c, &similars, dim)?;
            check_rows("similar", &p, &similars)?;
            for ((it, cc), pp) in similars.iter().zip(c).zip(&p) {
                check_finite("similar", &it.path, pp)?;
                let params = similar_params(pp, opts, &it.path, &mut warnings)?;
                let ci = slots.len();
                slots.push(Slot::Pending);
                slots[it.id] = Slot::Similar(ci, params);
                next.push(Item {
                    id: ci,
                    path: path::child(&it.path, "s"),
                    code: cc,
                });
            }
        }
        // 5. shapes: classifier, then one call per shape head
        if !shapes.is_empty() {
            let logits = heads
                .shape_cls(&gather(&shapes, dim))
                .map_err(head_err("shape_cls"))?;
            calls += 1;
            check_rows("shape_cls", &logits, &shapes)?;
            for (l, it) in logits.iter().zip(&shapes) {
                check_finite("shape_cls", &it.path, l)?;
            }
            let kinds: Vec<usize> = logits.iter().map(argmax3).collect();
            let sub = |k: usize| -> Vec<&Item> {
                shapes
                    .iter()
                    .zip(&kinds)
                    .filter(|(_, &t)| t == k)
                    .map(|(it, _)| *it)
                    .collect()
            };
            let (cub, cyl, irr) = (sub(0), sub(1), sub(2));
            let m = opts.min_size;
            if !cub.is_empty() {
                let rows = heads
                    .cuboid(&gather(&cub, dim))
                    .map_err(head_err("cuboid"))?;
                calls += 1;
                check_rows("cuboid", &rows, &cub)?;
                for (row, it) in rows.iter().zip(&cub) {
                    check_finite("cuboid", &it.path, row)?;
                    let v = to_f64(row);
                    let (a, b) = axis_ends(
                        [v[0], v[1], v[2]],
                        [v[3], v[4], v[5]],
                        m,
                        &it.path,
                        &mut warnings,
                    );
                    let w = sized(v[6], m, "cuboid w", &it.path, &mut warnings);
                    let h = sized(v[7], m, "cuboid h", &it.path, &mut warnings);
                    slots[it.id] = Slot::Shape(Shape::Cuboid(Cuboid { a, b, w, h }));
                }
            }
            if !cyl.is_empty() {
                let rows = heads
                    .cylinder(&gather(&cyl, dim))
                    .map_err(head_err("cylinder"))?;
                calls += 1;
                check_rows("cylinder", &rows, &cyl)?;
                for (row, it) in rows.iter().zip(&cyl) {
                    check_finite("cylinder", &it.path, row)?;
                    let v = to_f64(row);
                    let (a, b) = axis_ends(
                        [v[0], v[1], v[2]],
                        [v[3], v[4], v[5]],
                        m,
                        &it.path,
                        &mut warnings,
                    );
                    let r = sized(v[6], m, "cylinder r", &it.path, &mut warnings);
                    slots[it.id] = Slot::Shape(Shape::Cylinder(Cylinder { a, b, r }));
                }
            }
            if !irr.is_empty() {
                let rows = heads
                    .irregular(&gather(&irr, dim))
                    .map_err(head_err("irregular"))?;
                calls += 1;
                check_rows("irregular", &rows, &irr)?;
                for (row, it) in rows.iter().zip(&irr) {
                    check_finite("irregular", &it.path, &row.bbox)?;
                    check_finite("irregular", &it.path, &row.occupancy)?;
                    let [nx, ny, nz] = row.resolution;
                    if nx == 0 || ny == 0 || nz == 0 || row.occupancy.len() != nx * ny * nz {
                        return Err(DecodeError::Output {
                            head: "irregular",
                            path: it.path.clone(),
                            message: format!(
                                "occupancy has {} values for resolution {:?}",
                                row.occupancy.len(),
                                row.resolution
                            ),
                        });
                    }
                    let v = to_f64(&row.bbox);
                    let mut min = [0.0; 3];
                    let mut max = [0.0; 3];
                    for k in 0..3 {
                        let (lo, hi) = (v[k].min(v[k + 3]), v[k].max(v[k + 3]));
                        min[k] = lo;
                        max[k] = if hi - lo < m {
                            warnings.push(format!(
                                "{}: irregular box extent {} along axis {k} widened to {m}",
                                it.path,
                                hi - lo
                            ));
                            lo + m
                        } else {
                            hi
                        };
                    }
                    let occ: Vec<f32> = row.occupancy.iter().map(|p| p.clamp(0.0, 1.0)).collect();
                    slots[it.id] = Slot::Shape(Shape::Irregular(Irregular::new(
                        Aabb { min, max },
                        row.resolution,
                        occ,
                    )));
                }
            }
        }
        frontier = next;
    }
    let nodes = slots.len();
    let root = build(&mut slots, 0)?;
    Ok(Decoded {
        root,
        truncated,
        warnings,
        nodes,
        depth,
        levels,
        calls,
        choices,
    })
}

/// Builds the typed tree from the slots (recursion depth ≤ `max_depth + 1`).
fn build(slots: &mut [Slot], id: usize) -> Result<Node, DecodeError> {
    match std::mem::replace(&mut slots[id], Slot::Pending) {
        Slot::Split(l, r) => Ok(Node::split(build(slots, l)?, build(slots, r)?)),
        Slot::Similar(c, p) => Ok(Node::similar(build(slots, c)?, p)),
        Slot::Shape(s) => Ok(Node::shape(s)),
        Slot::Pending => Err(DecodeError::Invalid(format!(
            "internal: node {id} was never decoded"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::SimilarParams;

    #[test]
    fn deep_paths_are_shortened_in_warnings() {
        assert_eq!(short_path("/0/s/1"), "/0/s/1");
        let deep = format!("/0/s{}", "/1".repeat(200));
        let s = short_path(&deep);
        assert!(s.len() < 80, "{s}");
        assert!(
            s.starts_with("/0/s/1/1") && s.ends_with("/1/1 (depth 202)"),
            "{s}"
        );
    }

    /// A scripted model: code[0] is a node id; `script[id]` says what the heads
    /// answer for that node. Records the batch size of every call.
    #[derive(Clone)]
    enum Step {
        Split(usize, usize),
        Similar(usize, [f32; 16]),
        Cuboid([f32; 8]),
        Cylinder([f32; 7]),
        Irregular([f32; 6]),
    }
    struct Scripted {
        script: Vec<Step>,
        calls: Vec<(&'static str, usize)>,
        /// always answer "split" with fresh ids (a runaway model)
        runaway: bool,
        next_id: f32,
        /// the cuboid head answers [`STAND_IN`] for a node the script does not make
        /// a cuboid (else NaN)
        stand_in: bool,
    }
    const D: usize = 4;
    fn code(id: usize) -> Vec<f32> {
        vec![id as f32, 0.5, -0.25, 1.0]
    }
    impl Scripted {
        fn new(script: Vec<Step>) -> Self {
            Scripted {
                script,
                calls: Vec::new(),
                runaway: false,
                next_id: 1.0,
                stand_in: false,
            }
        }
        fn ids(&self, codes: &[f32]) -> Vec<usize> {
            codes.chunks(D).map(|c| c[0] as usize).collect()
        }
    }
    fn onehot(k: usize) -> [f32; 3] {
        let mut v = [-1.0; 3];
        v[k] = 2.0;
        v
    }
    impl HeadRunner for Scripted {
        fn code_dim(&self) -> usize {
            D
        }
        fn node_cls(&mut self, codes: &[f32]) -> Result<Vec<[f32; 3]>, HeadError> {
            self.calls.push(("node_cls", codes.len() / D));
            if self.runaway {
                return Ok(vec![onehot(0); codes.len() / D]);
            }
            Ok(self
                .ids(codes)
                .iter()
                .map(|&i| match self.script[i] {
                    Step::Split(..) => onehot(0),
                    Step::Similar(..) => onehot(1),
                    _ => onehot(2),
                })
                .collect())
        }
        fn split(&mut self, codes: &[f32]) -> Result<(Vec<f32>, Vec<f32>), HeadError> {
            self.calls.push(("split", codes.len() / D));
            let (mut l, mut r) = (Vec::new(), Vec::new());
            for i in self.ids(codes) {
                if self.runaway {
                    l.extend(code(self.next_id as usize));
                    r.extend(code(self.next_id as usize + 1));
                    self.next_id += 2.0;
                    continue;
                }
                let Step::Split(a, b) = self.script[i] else {
                    return Err(format!("node {i} is not a split").into());
                };
                l.extend(code(a));
                r.extend(code(b));
            }
            Ok((l, r))
        }
        fn similar(&mut self, codes: &[f32]) -> Result<(Vec<f32>, Vec<[f32; 16]>), HeadError> {
            self.calls.push(("similar", codes.len() / D));
            let (mut c, mut p) = (Vec::new(), Vec::new());
            for i in self.ids(codes) {
                let Step::Similar(ch, params) = self.script[i] else {
                    return Err(format!("node {i} is not similar").into());
                };
                c.extend(code(ch));
                p.push(params);
            }
            Ok((c, p))
        }
        fn shape_cls(&mut self, codes: &[f32]) -> Result<Vec<[f32; 3]>, HeadError> {
            self.calls.push(("shape_cls", codes.len() / D));
            if self.runaway {
                return Ok(vec![onehot(0); codes.len() / D]);
            }
            Ok(self
                .ids(codes)
                .iter()
                .map(|&i| match self.script[i] {
                    Step::Cylinder(..) => onehot(1),
                    Step::Irregular(..) => onehot(2),
                    _ => onehot(0),
                })
                .collect())
        }
        fn cuboid(&mut self, codes: &[f32]) -> Result<Vec<[f32; 8]>, HeadError> {
            self.calls.push(("cuboid", codes.len() / D));
            if self.runaway {
                return Ok(vec![
                    [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.1, 0.1];
                    codes.len() / D
                ]);
            }
            Ok(self
                .ids(codes)
                .iter()
                .map(|&i| match self.script[i] {
                    Step::Cuboid(p) => p,
                    // an inner node decoded as a shape (forced): a stand-in cuboid
                    _ if self.stand_in => STAND_IN,
                    _ => [f32::NAN; 8],
                })
                .collect())
        }
        fn cylinder(&mut self, codes: &[f32]) -> Result<Vec<[f32; 7]>, HeadError> {
            self.calls.push(("cylinder", codes.len() / D));
            Ok(self
                .ids(codes)
                .iter()
                .map(|&i| match self.script[i] {
                    Step::Cylinder(p) => p,
                    _ => [f32::NAN; 7],
                })
                .collect())
        }
        fn irregular(&mut self, codes: &[f32]) -> Result<Vec<IrregularOutput>, HeadError> {
            self.calls.push(("irregular", codes.len() / D));
            Ok(self
                .ids(codes)
                .iter()
                .map(|&i| match self.script[i] {
                    Step::Irregular(b) => IrregularOutput {
                        bbox: b,
                        resolution: [2, 2, 2],
                        occupancy: (0..8).map(|k| k as f32 / 8.0).collect(),
                    },
                    _ => IrregularOutput {
                        bbox: [f32::NAN; 6],
                        resolution: [2, 2, 2],
                        occupancy: vec![0.0; 8],
                    },
                })
                .collect())
        }
    }

    const STAND_IN: [f32; 8] = [0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.1, 0.1];

    /// Forcing a node's type changes its subtree only; every classified node's
    /// probabilities and decoded type are recorded.
    #[test]
    fn forced_types_replace_one_subtree_and_choices_are_recorded() {
        let mut r = Scripted::new(script());
        let free = decode(&mut r, &code(0), &DecodeOptions::default()).expect("decodes");
        assert_eq!(free.root, expected());
        let paths: Vec<&str> = free.choices.iter().map(|c| c.path.as_str()).collect();
        // level by level; in a level the splits' children come before the similars'
        assert_eq!(paths, ["/", "/0", "/1", "/1/0", "/1/1", "/0/s", "/1/0/s"]);
        let e = (2.0f32).exp();
        let sure = e / (e + 2.0 * (-1.0f32).exp());
        for (c, t) in free.choices.iter().zip([0, 1, 0, 1, 2, 2, 2]) {
            assert_eq!(c.chosen, t, "{}", c.path);
            assert!((c.probs[t] - sure).abs() < 1e-6, "{:?}", c.probs);
            assert!((c.probs.iter().sum::<f32>() - 1.0).abs() < 1e-6);
            let (k, p) = c.runner_up();
            assert!(k != t && (p - (1.0 - sure) / 2.0).abs() < 1e-6);
        }
        let mut r = Scripted::new(script());
        r.stand_in = true;
        let forced = BTreeMap::from([("/1".to_string(), 2)]);
        let d =
            decode_forced(&mut r, &code(0), &DecodeOptions::default(), &forced).expect("decodes");
        let Node::Split(l, rr) = &d.root else {
            panic!("{:?}", d.root)
        };
        assert_eq!(Some(&**l), expected().at("/0"));
        let f = |x: f32| f64::from(x);
        assert_eq!(
            **rr,
            Node::shape(Cuboid {
                a: [0.0; 3],
                b: [f(0.3), 0.0, 0.0],
                w: f(0.1),
                h: f(0.1)
            })
        );
        let c: Vec<(&str, usize)> = d
            .choices
            .iter()
            .map(|c| (c.path.as_str(), c.chosen))
            .collect();
        assert_eq!(c, [("/", 0), ("/0", 1), ("/1", 2), ("/0/s", 2)]);
        assert_eq!(d.nodes, 4);
        let bad = BTreeMap::from([("/0".to_string(), 3)]);
        let e =
            decode_forced(&mut r, &code(0), &DecodeOptions::default(), &bad).expect_err("type 3");
        assert!(e.to_string().contains("forced node type 3 at /0"), "{e}");
    }

    #[test]
    fn nodes_are_found_by_path() {
        let mut t = expected();
        assert_eq!(t.at("/"), Some(&t));
        assert!(matches!(t.at("/1/0/s"), Some(Node::Shape(_))));
        assert!(matches!(t.at("/1/0"), Some(Node::Similar(..))));
        for bad in ["/2", "/0/1", "/0/s/s", "/1/0/0", "x"] {
            assert_eq!(t.at(bad), None, "{bad}");
        }
        *t.at_mut("/1/1").expect("node") = Node::shape(Cuboid {
            a: [0.0; 3],
            b: [1.0, 0.0, 0.0],
            w: 0.1,
            h: 0.1,
        });
        assert!(
            matches!(t.at("/1/1"), Some(Node::Shape(l)) if matches!(l.shape, Shape::Cuboid(_)))
        );
        assert_eq!(t.at("/0"), expected().at("/0"));
    }

    fn t1d(count: f32, dist: f32) -> [f32; 16] {
        let mut p = [0.0; 16];
        p[0] = 3.0;
        p[3] = count;
        p[4] = dist;
        p[5] = 1.0;
        p
    }

    /// A bridge-like tree: split(similar(cuboid), split(cylinder, irregular)),
    /// with a reflect on the cylinder side.
    fn script() -> Vec<Step> {
        let mut refl = [0.0; 16];
        refl[2] = 5.0;
        refl[3] = 0.0;
        refl[5] = 1.0;
        vec![
            Step::Split(1, 2),                                         // 0 "/"
            Step::Similar(3, t1d(4.2, 0.25)),                          // 1 "/0"
            Step::Split(4, 5),                                         // 2 "/1"
            Step::Cuboid([-1.0, 0.0, 0.0, -0.5, 0.0, 0.0, 0.1, 0.05]), // 3 "/0/s"
            Step::Similar(6, refl),                                    // 4 "/1/0"
            Step::Irregular([-0.1, -0.1, -0.5, 0.1, 0.1, 0.5]),        // 5 "/1/1"
            Step::Cylinder([0.0, 0.1, 0.0, 0.5, 0.1, 0.4, 0.01]),      // 6 "/1/0/s"
        ]
    }

    fn expected() -> Node {
        let f = |x: f32| f64::from(x);
        let cub = Cuboid {
            a: [-1.0, 0.0, 0.0],
            b: [-0.5, 0.0, 0.0],
            w: f(0.1),
            h: f(0.05),
        };
        let cyl = Cylinder {
            a: [0.0, f(0.1), 0.0],
            b: [0.5, f(0.1), f(0.4)],
            r: f(0.01),
        };
        let irr = Irregular::new(
            Aabb {
                min: [f(-0.1), f(-0.1), -0.5],
                max: [f(0.1), f(0.1), 0.5],
            },
            [2, 2, 2],
            (0..8).map(|k| k as f32 / 8.0).collect(),
        );
        Node::split(
            Node::similar(
                Node::shape(cub),
                SimilarParams::Translate1D {
                    count: 4,
                    distance: f(0.25),
                    dir: [1.0, 0.0, 0.0],
                },
            ),
            Node::split(
                Node::similar(
                    Node::shape(cyl),
                    SimilarParams::Reflect {
                        offset: 0.0,
                        normal: [0.0, 1.0, 0.0],
                    },
                ),
                Node::shape(irr),
            ),
        )
    }

    #[test]
    fn decodes_a_known_tree_exactly_level_by_level() {
        let mut r = Scripted::new(script());
        let d = decode(&mut r, &code(0), &DecodeOptions::default()).expect("decode");
        assert_eq!(d.root, expected());
        assert!(!d.truncated);
        assert!(d.warnings.is_empty(), "{:?}", d.warnings);
        assert_eq!((d.nodes, d.depth, d.levels), (7, 3, 4));
        // one node_cls call per level with all of that level's nodes
        let cls: Vec<usize> = r
            .calls
            .iter()
            .filter(|c| c.0 == "node_cls")
            .map(|c| c.1)
            .collect();
        assert_eq!(cls, vec![1, 2, 3, 1]);
        // level 1 = ["/0" similar, "/1" split]: one split call and one similar call
        assert_eq!(r.calls[3..5].to_vec(), vec![("split", 1), ("similar", 1)]);
        // level 2 has two shapes (cuboid /0/s, irregular /1/1): one classifier call
        // with both, then one call per head
        assert!(r.calls.contains(&("shape_cls", 2)));
        assert_eq!(d.calls, r.calls.len());
        // the tree validates
        d.root.validate().expect("valid");
    }

    #[test]
    fn runaway_model_is_truncated_within_the_node_limit() {
        let mut r = Scripted::new(Vec::new());
        r.runaway = true;
        let opts = DecodeOptions {
            max_depth: 50,
            max_nodes: 101,
            ..DecodeOptions::default()
        };
        let d = decode(&mut r, &code(0), &opts).expect("decode");
        assert!(d.truncated);
        assert!(d.nodes <= 101, "{}", d.nodes);
        assert!(d.warnings.iter().any(|w| w.contains("node limit 101")));
        d.root.validate().expect("valid");
        let total_rows: usize = r.calls.iter().map(|c| c.1).sum();
        assert!(total_rows < 10 * 101, "{total_rows}");
        // depth limit
        let mut r = Scripted::new(Vec::new());
        r.runaway = true;
        let opts = DecodeOptions {
            max_depth: 3,
            ..DecodeOptions::default()
        };
        let d = decode(&mut r, &code(0), &opts).expect("decode");
        assert!(d.truncated);
        assert_eq!((d.depth, d.nodes), (3, 15));
        assert!(d.warnings[0].contains("depth limit 3"));
    }

    #[test]
    fn limits_with_error_policy_name_the_node() {
        let mut r = Scripted::new(Vec::new());
        r.runaway = true;
        let opts = DecodeOptions {
            max_depth: 3,
            on_limit: LimitPolicy::Error,
            ..DecodeOptions::default()
        };
        let e = decode(&mut r, &code(0), &opts).expect_err("limit");
        assert!(matches!(e, DecodeError::Limit { .. }));
        assert!(
            e.to_string().contains("/0/0/0") && e.to_string().contains("depth limit 3"),
            "{e}"
        );
        let mut r = Scripted::new(Vec::new());
        r.runaway = true;
        let opts = DecodeOptions {
            max_nodes: 6,
            on_limit: LimitPolicy::Error,
            ..DecodeOptions::default()
        };
        let e = decode(&mut r, &code(0), &opts)
            .expect_err("limit")
            .to_string();
        assert!(e.contains("node /1:") && e.contains("node limit 6"), "{e}");
    }

    #[test]
    fn bad_outputs_are_errors_naming_head_and_node() {
        // a NaN in the cylinder head's row of node /1/0/s
        let mut s = script();
        s[6] = Step::Cylinder([0.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, 0.1]);
        let mut r = Scripted::new(s);
        let e = decode(&mut r, &code(0), &DecodeOptions::default()).expect_err("nan");
        let m = e.to_string();
        assert!(
            m.contains("cylinder") && m.contains("/1/0/s") && m.contains("NaN"),
            "{m}"
        );
        // wrong root code length
        let mut r = Scripted::new(script());
        let e = decode(&mut r, &[0.0; 3], &DecodeOptions::default()).expect_err("len");
        assert!(matches!(e, DecodeError::Invalid(_)));
        // a similar chain 0 → 0 → 0 ...
        let mut r = Scripted::new(vec![Step::Similar(0, t1d(2.0, 0.1))]);
        let opts = DecodeOptions {
            max_depth: 2,
            ..DecodeOptions::default()
        };
        // similar chain 0 → 0 → 0: truncated at depth 2 as a shape; node 0's cuboid row is NaN
        let e = decode(&mut r, &code(0), &opts).expect_err("nan cuboid");
        assert!(e.to_string().contains("/s/s"), "{e}");
    }

    #[test]
    fn repairs_sizes_counts_and_boxes_with_warnings() {
        let mut p = t1d(1e9, 0.1);
        p[5] = 0.0; // zero direction
        let s = vec![
            Step::Split(1, 2),
            Step::Similar(3, p),
            Step::Irregular([0.1, -0.1, 0.5, -0.1, 0.1, 0.5]), // swapped x, flat z
            Step::Cuboid([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.2, 0.0]),
        ];
        let mut r = Scripted::new(s);
        let d = decode(&mut r, &code(0), &DecodeOptions::default()).expect("decode");
        let w = d.warnings.join("\n");
        assert!(
            w.contains("/0: copy count") && w.contains("clamped to 256"),
            "{w}"
        );
        assert!(w.contains("/0: zero direction"), "{w}");
        assert!(w.contains("/0/s: zero-length axis"), "{w}");
        assert!(
            w.contains("/0/s: cuboid w -0.2") && w.contains("/0/s: cuboid h 0"),
            "{w}"
        );
        assert!(w.contains("/1: irregular box extent 0 along axis 2"), "{w}");
        d.root.validate().expect("valid after repair");
        let Node::Split(l, _) = &d.root else {
            panic!("split")
        };
        let Node::Similar(c, SimilarParams::Translate1D { count, dir, .. }) = l.as_ref() else {
            panic!("similar")
        };
        assert_eq!((*count, *dir), (256, [1.0, 0.0, 0.0]));
        let Node::Shape(leaf) = c.as_ref() else {
            panic!("shape")
        };
        let Shape::Cuboid(cb) = &leaf.shape else {
            panic!("cuboid")
        };
        assert_eq!(
            (cb.w, cb.h, cb.b),
            (f64::from(0.2f32), 1e-4, [0.0, 0.0, 1e-4])
        );
    }
}
