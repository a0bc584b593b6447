//! Assembly: similar expansion, distance merging, local → world.

use crate::node::{norm, Affine, Irregular, Leaf, Node, Shape, SimilarParams};
use crate::{path, Component, LocalFrame, Result, TreeError};

/// The default merge tolerance of [`AssembleOptions`]: translation distances that
/// agree within `0.005` local units (0.5 % of the OBB height) are replaced by their
/// mean. The paper's example (0.121 and 0.117 → 0.119) differs by 0.004.
pub const DEFAULT_MERGE_TOLERANCE: f64 = 0.005;
/// The default cap on the number of components an assembly may produce.
pub const DEFAULT_MAX_COMPONENTS: u64 = 10_000_000;

/// Options of [`assemble`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssembleOptions {
    /// Merge translation distances within this tolerance (local units) before
    /// expanding ([`merge_distances`]); `<= 0` turns merging off.
    pub merge_tolerance: f64,
    /// Refuse trees that would expand into more components than this.
    pub max_components: u64,
}

impl Default for AssembleOptions {
    /// The inference setting: merging at [`DEFAULT_MERGE_TOLERANCE`].
    fn default() -> Self {
        AssembleOptions {
            merge_tolerance: DEFAULT_MERGE_TOLERANCE,
            max_components: DEFAULT_MAX_COMPONENTS,
        }
    }
}

impl AssembleOptions {
    /// No merging: the tree's distances as they are (ground-truth trees).
    pub fn exact() -> Self {
        AssembleOptions {
            merge_tolerance: 0.0,
            ..AssembleOptions::default()
        }
    }
}

/// Merges near-equal translation distances in place (paper §2.3.3): all
/// translate-1D `distance`s and translate-2D `d1`, `d2` of the tree are sorted and
/// grouped greedily (a group holds values within `tol` of its smallest member, so
/// every pair in a group agrees within `tol`); the members of each group of two or
/// more are replaced by the group mean. Returns how many values changed. `tol <= 0`
/// changes nothing.
pub fn merge_distances(root: &mut Node, tol: f64) -> usize {
    if tol.is_nan() || tol <= 0.0 {
        return 0;
    }
    let mut vals: Vec<&mut f64> = Vec::new();
    collect_distances(root, &mut vals);
    let mut order: Vec<usize> = (0..vals.len()).collect();
    order.sort_by(|&i, &j| vals[i].total_cmp(vals[j]).then(i.cmp(&j)));
    let mut changed = 0;
    let mut s = 0;
    while s < order.len() {
        let first = *vals[order[s]];
        let mut e = s + 1;
        while e < order.len() && *vals[order[e]] - first <= tol {
            e += 1;
        }
        if e - s > 1 {
            let mean = order[s..e].iter().map(|&i| *vals[i]).sum::<f64>() / (e - s) as f64;
            for &i in &order[s..e] {
                if *vals[i] != mean {
                    *vals[i] = mean;
                    changed += 1;
                }
            }
        }
        s = e;
    }
    changed
}

fn collect_distances<'a>(n: &'a mut Node, out: &mut Vec<&'a mut f64>) {
    match n {
        Node::Split(l, r) => {
            collect_distances(l, out);
            collect_distances(r, out);
        }
        Node::Similar(c, p) => {
            match p {
                SimilarParams::Translate1D { distance, .. } => out.push(distance),
                SimilarParams::Translate2D { d1, d2, .. } => {
                    out.push(d1);
                    out.push(d2);
                }
                SimilarParams::Reflect { .. } => {}
            }
            collect_distances(c, out);
        }
        Node::Shape(_) => {}
    }
}

/// The number of components `root` expands into: the sum over shape leaves of the
/// product of the copy counts of the similar nodes above each (saturating).
pub fn component_count(root: &Node) -> u64 {
    match root {
        Node::Split(l, r) => component_count(l).saturating_add(component_count(r)),
        Node::Similar(c, p) => component_count(c).saturating_mul(u64::from(p.copies())),
        Node::Shape(_) => 1,
    }
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = norm(v);
    [v[0] / n, v[1] / n, v[2] / n]
}
fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// The mirror across the plane `n̂·x = offset` as an affine map
/// `x ↦ x − 2 (n̂·x − offset) n̂`.
pub fn reflection(offset: f64, normal: [f64; 3]) -> Affine {
    let n = unit(normal);
    let mut linear = [[0.0; 3]; 3];
    for (r, row) in linear.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().enumerate() {
            *x = f64::from(u8::from(r == c)) - 2.0 * n[r] * n[c];
        }
    }
    Affine {
        linear,
        translation: scale(n, 2.0 * offset),
    }
}

/// `shape` under a rigid-or-similarity map `m` whose linear part is `k · Q` with `Q`
/// orthogonal (a mirror, a rotation about z, a uniform scale by `k`): endpoints are
/// mapped, sizes scaled by `k`, an irregular shape's placement is composed.
///
/// The cuboid's section frame is re-derived from its new axis (DESIGN.md), so this
/// is exact for maps that keep the vertical a principal direction — rotations about
/// z, mirrors in vertical or horizontal planes, uniform scales — and keeps `w`, `h`
/// but not the section's roll for oblique mirror planes.
pub fn map_shape(shape: &Shape, m: &Affine, k: f64) -> Shape {
    match shape {
        Shape::Cuboid(c) => Shape::Cuboid(bridgerecon_geom::Cuboid {
            a: m.apply(c.a),
            b: m.apply(c.b),
            w: c.w * k,
            h: c.h * k,
        }),
        Shape::Cylinder(c) => Shape::Cylinder(bridgerecon_geom::Cylinder {
            a: m.apply(c.a),
            b: m.apply(c.b),
            r: c.r * k,
        }),
        Shape::Irregular(g) => Shape::Irregular(Irregular {
            placement: m.compose(&g.placement),
            ..g.clone()
        }),
    }
}

/// `shape` with its first endpoint moved by `da` and its second by `db`
/// (translate-2D). For an irregular shape the endpoints are the placed min and max
/// box corners; its placement gains the affine shear
/// `x ↦ x + da + (db − da) · (w·(x − min))`, `w = (max − min)/|max − min|²`
/// (in grid coordinates), which moves exactly those two corners as asked and is a
/// plain translation when `da = db`.
pub fn move_endpoints(shape: &Shape, da: [f64; 3], db: [f64; 3]) -> Shape {
    match shape {
        Shape::Cuboid(c) => Shape::Cuboid(bridgerecon_geom::Cuboid {
            a: add(c.a, da),
            b: add(c.b, db),
            ..*c
        }),
        Shape::Cylinder(c) => Shape::Cylinder(bridgerecon_geom::Cylinder {
            a: add(c.a, da),
            b: add(c.b, db),
            ..*c
        }),
        Shape::Irregular(g) => {
            let e = g.bbox.extent();
            let e2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
            let w = scale(e, 1.0 / e2);
            let dd = [db[0] - da[0], db[1] - da[1], db[2] - da[2]];
            let wmin = w[0] * g.bbox.min[0] + w[1] * g.bbox.min[1] + w[2] * g.bbox.min[2];
            let mut p = g.placement;
            for (r, row) in p.linear.iter_mut().enumerate() {
                for (x, wc) in row.iter_mut().zip(w) {
                    *x += dd[r] * wc;
                }
                p.translation[r] += da[r] - dd[r] * wmin;
            }
            Shape::Irregular(Irregular {
                placement: p,
                ..g.clone()
            })
        }
    }
}

/// How copy `i` of a translation moves the first and second endpoints of every shape
/// (DESIGN.md; translate-2D's `sag` included); `None` for a reflection.
pub fn translation_moves(p: &SimilarParams, i: u32) -> Option<([f64; 3], [f64; 3])> {
    let fi = f64::from(i);
    match *p {
        SimilarParams::Translate1D { distance, dir, .. } => {
            let d = scale(unit(dir), fi * distance);
            Some((d, d))
        }
        SimilarParams::Translate2D {
            d1,
            d2,
            dir1,
            dir2,
            sag,
            ..
        } => {
            let q = fi * fi;
            Some((
                add(scale(unit(dir1), fi * d1), [0.0, 0.0, q * sag[0]]),
                add(scale(unit(dir2), fi * d2), [0.0, 0.0, q * sag[1]]),
            ))
        }
        SimilarParams::Reflect { .. } => None,
    }
}

/// Copy `i` of `shape` under similar node `p` (copy 0 is the shape itself).
pub fn similar_copy(shape: &Shape, p: &SimilarParams, i: u32) -> Shape {
    if i == 0 {
        return shape.clone();
    }
    match *p {
        SimilarParams::Translate1D { .. } => {
            let (d, _) = translation_moves(p, i).unwrap_or_default();
            map_shape(shape, &Affine::translation(d), 1.0)
        }
        SimilarParams::Translate2D { .. } => {
            let (da, db) = translation_moves(p, i).unwrap_or_default();
            move_endpoints(shape, da, db)
        }
        SimilarParams::Reflect { offset, normal } => {
            map_shape(shape, &reflection(offset, normal), 1.0)
        }
    }
}

/// A shape in the world frame of `frame`.
pub fn shape_to_world(shape: &Shape, frame: &LocalFrame) -> Shape {
    map_shape(shape, &frame.to_world_affine(), frame.scale())
}

/// A world-frame shape back in the local frame of `frame`.
pub fn shape_to_local(shape: &Shape, frame: &LocalFrame) -> Shape {
    map_shape(shape, &frame.to_local_affine(), 1.0 / frame.scale())
}

struct Proto<'a> {
    leaf: &'a Leaf,
    path: std::rc::Rc<str>,
    copy: Vec<u32>,
    shape: Shape,
}

fn expand<'a>(n: &'a Node, p: &str, out: &mut Vec<Proto<'a>>) -> Result<()> {
    match n {
        Node::Split(l, r) => {
            expand(l, &path::child(p, "0"), out)?;
            expand(r, &path::child(p, "1"), out)
        }
        Node::Shape(leaf) => {
            out.push(Proto {
                leaf,
                path: p.into(),
                copy: Vec::new(),
                shape: leaf.shape.clone(),
            });
            Ok(())
        }
        Node::Similar(c, params) => {
            let start = out.len();
            expand(c, &path::child(p, "s"), out)?;
            let end = out.len();
            for q in &mut out[start..end] {
                q.copy.insert(0, 0);
            }
            let copies = params.copies();
            out.reserve((end - start) * (copies as usize).saturating_sub(1));
            for i in 1..copies {
                for j in start..end {
                    let q = &out[j];
                    let shape = similar_copy(&q.shape, params, i);
                    if let Err(e) = crate::validate::check_moved(&shape, &q.path) {
                        return Err(TreeError::invalid(
                            q.path.to_string(),
                            format!(
                                "copy {i} of the similar node at {p} is degenerate: {}",
                                match e {
                                    TreeError::Invalid { message, .. } => message,
                                    other => other.to_string(),
                                }
                            ),
                        ));
                    }
                    let mut copy = q.copy.clone();
                    copy[0] = i;
                    let (leaf, path) = (q.leaf, q.path.clone());
                    out.push(Proto {
                        leaf,
                        path,
                        copy,
                        shape,
                    });
                }
            }
            Ok(())
        }
    }
}

/// Assembles a tree into its ordered component list (see [`Component`] for the
/// order and fields): validates the tree, merges translation distances
/// (`opts.merge_tolerance`), expands every similar node recursively (nested similar
/// nodes compose: an outer node copies its whole expanded subtree) and maps each
/// component to the world with `frame`. Deterministic.
///
/// Errors: an invalid tree, more than `opts.max_components` components, or a
/// similar copy that degenerates a shape (e.g. a translate-2D copy that collapses an
/// axis), each with the tree path.
pub fn assemble(root: &Node, frame: &LocalFrame, opts: &AssembleOptions) -> Result<Vec<Component>> {
    frame.check("obb")?;
    let w = frame.to_world_affine();
    let k = frame.scale();
    let mut id = 0;
    expand_checked(root, opts, |q| {
        let kind = q.shape.kind();
        let c = Component {
            id,
            kind,
            family: q
                .leaf
                .family
                .clone()
                .unwrap_or_else(|| kind.name().to_string()),
            path: q.path.to_string(),
            copy: q.copy,
            world: map_shape(&q.shape, &w, k),
            local: q.shape,
        };
        id += 1;
        c
    })
}

/// The expanded shapes of `root` in its own (local) frame, each with its leaf's path,
/// in [`assemble`]'s order; merging as `opts` says, the same checks. For callers
/// that assemble many candidate trees (the fit) and need neither the world frame
/// nor the component records.
pub(crate) fn expand_local(
    root: &Node,
    opts: &AssembleOptions,
) -> Result<Vec<(std::rc::Rc<str>, Shape)>> {
    expand_checked(root, opts, |q| (q.path, q.shape))
}

/// The checks, merging and expansion shared by [`assemble`] and [`expand_local`]:
/// validates `root`, refuses more than `opts.max_components` components, merges
/// distances on a copy, expands, and maps every expanded shape through `f` in order.
fn expand_checked<T>(
    root: &Node,
    opts: &AssembleOptions,
    f: impl FnMut(Proto<'_>) -> T,
) -> Result<Vec<T>> {
    root.validate()?;
    let n = component_count(root);
    if n > opts.max_components {
        return Err(TreeError::invalid(
            path::ROOT,
            format!(
                "the tree expands into {n} components, more than the limit of {}",
                opts.max_components
            ),
        ));
    }
    let merged;
    let tree = if opts.merge_tolerance > 0.0 {
        let mut t = root.clone();
        merge_distances(&mut t, opts.merge_tolerance);
        merged = t;
        &merged
    } else {
        root
    };
    let mut protos = Vec::with_capacity(usize::try_from(n).unwrap_or(0));
    expand(tree, path::ROOT, &mut protos)?;
    Ok(protos.into_iter().map(f).collect())
}

/// [`assemble`] for a document: uses its OBB, or the identity frame when it has none.
pub fn assemble_doc(doc: &crate::TreeDoc, opts: &AssembleOptions) -> Result<Vec<Component>> {
    assemble(&doc.root, &doc.obb.unwrap_or_default(), opts)
}
