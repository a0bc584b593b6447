//! Procedural bridges as ground-truth parse trees (paper Fig. 4).
//!
//! [`build_bridge`] turns [`BridgeParams`] into a [`Bridge`]:
//!
//! * `tree` — the ground-truth [`Node`] in the bridge-local normalised frame
//!   (DESIGN.md): the symmetric half by a reflect about `x = 0`, truss panels by
//!   translate-1D along x, the two truss planes (and lateral bracing diagonals) by a
//!   reflect about `y = 0`, each cable family by translate-2D (tower anchors move up,
//!   deck anchors move out), the back-stay family by a reflect about the tower plane,
//!   auxiliary piers by translate-1D. Towers are irregular shapes: an occupancy grid
//!   over the tower's box computed from its true mesh (the union of its legs and
//!   beams), with that mesh attached.
//! * `members` — the same components enumerated directly by loops (no similar
//!   nodes), the independent reference the tree must assemble to.
//! * `frame` — the OBB / local frame that places the bridge in the world.
//!
//! The bridge is first laid out in the *metre frame* (x along the bridge, origin at
//! mid-length; y across; z up with the ground at 0) and then mapped into the
//! normalised frame by `metre_to_local` (a translation and a uniform scale `1/dz`).

use crate::params::{BridgeParams, CableArrangement, TowerShape, TrussType};
use crate::vecmath::{add, scale, V3};
use crate::{Result, SynthError};
use bridgerecon_geom::{primitives::section_frame, Aabb, Cuboid, Cylinder, TriMesh};
use bridgerecon_tree::{Affine, Irregular, LocalFrame, Node, Shape, SimilarParams};
use std::sync::Arc;

/// One component of a bridge: its family label (`"top_chord"`, `"cable"`, ...) and
/// its shape in the bridge-local normalised frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Member {
    pub family: String,
    pub shape: Shape,
}

/// A generated bridge: parameters, ground-truth tree and directly enumerated
/// components (normalised frame), and its placement in the world.
#[derive(Debug, Clone)]
pub struct Bridge {
    pub params: BridgeParams,
    /// The ground-truth parse tree, normalised frame.
    pub tree: Node,
    /// The components enumerated without similar nodes, normalised frame.
    pub members: Vec<Member>,
    /// The OBB / local frame: `world = frame.to_world(local)`.
    pub frame: LocalFrame,
    /// Metre frame → normalised frame.
    pub metre_to_local: Affine,
    /// Ground level in the world frame (z of the metre frame's `z = 0`), metres.
    pub ground_z: f64,
}

/// Where the bridge goes in the world and how finely towers are voxelised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// World x, y of the bridge centre (metres).
    pub tx: f64,
    pub ty: f64,
    /// Yaw about world +z, radians.
    pub rz: f64,
    /// World z of the ground under the bridge, metres.
    pub ground_z: f64,
    /// Tower occupancy grid cells per axis.
    pub tower_resolution: usize,
}

const X: V3 = [1.0, 0.0, 0.0];
const Y: V3 = [0.0, 1.0, 0.0];
const Z: V3 = [0.0, 0.0, 1.0];

fn cub(a: V3, b: V3, w: f64, h: f64) -> Cuboid {
    Cuboid { a, b, w, h }
}

/// A member in the metre frame, before normalisation.
#[derive(Debug, Clone)]
struct M {
    family: &'static str,
    shape: Shape,
}

fn mc(family: &'static str, c: Cuboid) -> M {
    M {
        family,
        shape: Shape::Cuboid(c),
    }
}

fn mirror_x(p: V3, offset: f64) -> V3 {
    [2.0 * offset - p[0], p[1], p[2]]
}
fn mirror_y(p: V3) -> V3 {
    [p[0], -p[1], p[2]]
}

/// Applies `f` to both endpoints of a cuboid/cylinder, or composes the mirror into an
/// irregular shape's placement (used by the direct enumeration).
fn map_points(s: &Shape, f: &dyn Fn(V3) -> V3, affine: &Affine) -> Shape {
    match s {
        Shape::Cuboid(c) => Shape::Cuboid(Cuboid {
            a: f(c.a),
            b: f(c.b),
            ..*c
        }),
        Shape::Cylinder(c) => Shape::Cylinder(Cylinder {
            a: f(c.a),
            b: f(c.b),
            ..*c
        }),
        Shape::Irregular(g) => {
            let mut g = g.clone();
            g.placement = affine.compose(&g.placement);
            Shape::Irregular(g)
        }
    }
}

fn mirror_x_affine(offset: f64) -> Affine {
    Affine {
        linear: [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [2.0 * offset, 0.0, 0.0],
    }
}
fn mirror_y_affine() -> Affine {
    Affine {
        linear: [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    }
}

fn leaf(m: &M) -> Node {
    Node::labeled(m.shape.clone(), m.family)
}

/// `split(a, split(b, ...))`; `None` for an empty list.
fn split_all(mut nodes: Vec<Node>) -> Option<Node> {
    let mut acc = nodes.pop()?;
    while let Some(n) = nodes.pop() {
        acc = Node::split(n, acc);
    }
    Some(acc)
}

fn reflect_x(child: Node, offset: f64) -> Node {
    Node::similar(child, SimilarParams::Reflect { offset, normal: X })
}
fn reflect_y(child: Node) -> Node {
    Node::similar(
        child,
        SimilarParams::Reflect {
            offset: 0.0,
            normal: Y,
        },
    )
}

/// Derived layout numbers shared by the tree builder and the direct enumeration.
struct Layout {
    l_half: f64,
    n_panels: u32,
    panel: f64,
    zb: f64,
    zt: f64,
    half_b: f64,
    z_top: f64,
    tower_x: Vec<f64>,
}

fn layout(p: &BridgeParams) -> Layout {
    let l_half = 0.5 * p.deck_length();
    let n_panels = p.panels_per_half();
    let zb = p.clearance;
    let zt = zb + p.deck_depth();
    Layout {
        l_half,
        n_panels,
        panel: l_half / n_panels as f64,
        zb,
        zt,
        half_b: 0.5 * p.deck_width,
        z_top: zt + p.tower_height(),
        tower_x: p.tower_x(),
    }
}

/// Members of one truss plane's panel `[x0, x0 + panel]` at `y = +B/2`, including the
/// lateral bracing diagonals whose mirror is the other diagonal of the X.
fn panel_plane(p: &BridgeParams, l: &Layout, x0: f64) -> Vec<M> {
    let (y, zb, zt, pl) = (l.half_b, l.zb, l.zt, l.panel);
    let x1 = x0 + pl;
    let (c, wb) = (p.chord_size, p.web_size);
    let mut v = vec![
        mc("top_chord", cub([x0, y, zt], [x1, y, zt], c, c)),
        mc("bottom_chord", cub([x0, y, zb], [x1, y, zb], c, c)),
    ];
    match p.truss_type {
        TrussType::Warren => {
            let xm = x0 + 0.5 * pl;
            v.push(mc("diagonal", cub([x0, y, zb], [xm, y, zt], wb, wb)));
            v.push(mc("diagonal", cub([xm, y, zt], [x1, y, zb], wb, wb)));
            if p.verticals {
                v.push(mc("vertical", cub([xm, y, zb], [xm, y, zt], wb, wb)));
            }
        }
        TrussType::Pratt => {
            v.push(mc("vertical", cub([x1, y, zb], [x1, y, zt], wb, wb)));
            v.push(mc("diagonal", cub([x0, y, zt], [x1, y, zb], wb, wb)));
        }
        TrussType::K => {
            let zm = 0.5 * (zb + zt);
            v.push(mc("vertical", cub([x1, y, zb], [x1, y, zt], wb, wb)));
            v.push(mc("diagonal", cub([x1, y, zm], [x0, y, zt], wb, wb)));
            v.push(mc("diagonal", cub([x1, y, zm], [x0, y, zb], wb, wb)));
        }
    }
    let bs = p.bracing_size;
    v.push(mc(
        "lateral_bracing",
        cub([x0, y, zb], [x1, -y, zb], bs, bs),
    ));
    if p.top_bracing {
        v.push(mc(
            "lateral_bracing",
            cub([x0, y, zt], [x1, -y, zt], bs, bs),
        ));
    }
    v
}

/// One box-girder segment `[x0, x0 + panel]` (the full deck width, plus 1 m each side).
fn box_segment(p: &BridgeParams, l: &Layout, x0: f64) -> M {
    let zc = 0.5 * (l.zb + l.zt);
    mc(
        "box_girder",
        cub(
            [x0, 0.0, zc],
            [x0 + l.panel, 0.0, zc],
            p.deck_width + 2.0,
            p.girder_depth,
        ),
    )
}

fn is_truss(p: &BridgeParams) -> bool {
    p.family.is_truss()
}

/// Suspension bridges: the main cable (straight segments between hanger nodes, then
/// the back-stay to the anchorage) and the hangers of the half `x > 0` in the plane
/// `y = +yc`, the centre hanger at `x = 0`, and the anchorage block.
///
/// Returns the half's cable members (the direct enumeration), the subtree of the
/// same members, the centre hanger and the anchorage. The hanger nodes lie on the
/// parabola `zc(x) = zs − f + f·(x/xt)²` over stations `x_i = i·p`, so the node
/// height of station `i` is `zc(0) + κ·i²` with `κ = f·p²/xt²`: the hangers (copy
/// `j` is station `j + 1`) are one translate-2D whose top endpoint moves by
/// `j·(p, 0, 2κ) + j²·κ·ẑ` and whose deck endpoint moves by `j·p·x̂`; the segments
/// (copy `j` joins stations `j` and `j + 1`) one whose endpoints move by
/// `j·p·x̂ + j²·κ·ẑ` and `j·(p, 0, 2κ) + j²·κ·ẑ` (DESIGN.md, translate-2D `sag`).
fn suspension_parts(p: &BridgeParams, l: &Layout, yc: f64) -> (Vec<M>, Node, M, M) {
    let xt = 0.5 * p.main_span;
    let zs = l.z_top - 1.0;
    let f = p.sag_ratio * p.main_span;
    let zc = |x: f64| zs - f * (1.0 - (x / xt).powi(2));
    let (rm, rh) = (p.main_cable_radius, p.cable_radius);
    let cyl = |family: &'static str, a: V3, b: V3, r: f64| M {
        family,
        shape: Shape::Cylinder(Cylinder { a, b, r }),
    };
    let mut xs = vec![0.0];
    while xs.len() as f64 * l.panel < xt - 0.5 * l.panel {
        xs.push(xs.len() as f64 * l.panel);
    }
    let mut half = Vec::new();
    for w in xs.windows(2) {
        half.push(cyl(
            "main_cable",
            [w[0], yc, zc(w[0])],
            [w[1], yc, zc(w[1])],
            rm,
        ));
    }
    let last = xs.last().copied().unwrap_or(0.0);
    let to_tower = cyl("main_cable", [last, yc, zc(last)], [xt, yc, zs], rm);
    half.push(to_tower.clone());
    for &x in &xs[1..] {
        half.push(cyl("hanger", [x, yc, zc(x) - rm], [x, l.half_b, l.zt], rh));
    }
    let xa = l.l_half + p.abutment_length + 15.0;
    let za = l.zb + 10.0;
    let back_stay = cyl("main_cable", [xt, yc, zs], [xa, yc, za], rm);
    half.push(back_stay.clone());
    // the same members as a subtree: segment and hanger families, then the two
    // single segments
    let n = (xs.len() - 1) as u32; // segments between stations = hangers off centre
    let pn = l.panel;
    let kappa = f * pn * pn / (xt * xt);
    let rise = [pn, 0.0, 2.0 * kappa];
    let rise_len = (pn * pn + 4.0 * kappa * kappa).sqrt();
    let fam = |m: &M, d1: f64, dir1: V3, d2: f64, dir2: V3, sag: [f64; 2]| {
        Node::similar(
            leaf(m),
            SimilarParams::Translate2D {
                count: n,
                d1,
                d2,
                dir1,
                dir2,
                sag,
            },
        )
    };
    let mut nodes = Vec::new();
    if n > 0 {
        nodes.push(fam(&half[0], pn, X, rise_len, rise, [kappa, kappa]));
        nodes.push(fam(&half[xs.len()], rise_len, rise, pn, X, [kappa, 0.0]));
    }
    nodes.push(leaf(&to_tower));
    nodes.push(leaf(&back_stay));
    let tree = split_all(nodes).unwrap_or_else(|| leaf(&to_tower));
    let centre = cyl("hanger", [0.0, yc, zc(0.0) - rm], [0.0, l.half_b, l.zt], rh);
    let anchorage = mc(
        "anchorage",
        cub(
            [xa + 5.0, 0.0, l.zb - 3.0],
            [xa + 5.0, 0.0, za],
            30.0,
            2.0 * yc + 12.0,
        ),
    );
    (half, tree, centre, anchorage)
}

/// The floor beam at the panel's far node `x0 + panel`.
fn floor_beam(p: &BridgeParams, l: &Layout, x: f64) -> M {
    mc(
        "floor_beam",
        cub(
            [x, -l.half_b, l.zb],
            [x, l.half_b, l.zb],
            0.8 * p.chord_size,
            p.floor_beam_depth,
        ),
    )
}

fn end_post(p: &BridgeParams, l: &Layout) -> Option<M> {
    (is_truss(p) && p.truss_type == TrussType::Warren).then(|| {
        let (x, y) = (l.l_half, l.half_b);
        mc(
            "vertical",
            cub([x, y, l.zb], [x, y, l.zt], p.web_size, p.web_size),
        )
    })
}

fn centre_vertical(p: &BridgeParams, l: &Layout) -> Option<M> {
    (is_truss(p) && p.truss_type != TrussType::Warren).then(|| {
        let y = l.half_b;
        mc(
            "vertical",
            cub([0.0, y, l.zb], [0.0, y, l.zt], p.web_size, p.web_size),
        )
    })
}

/// Legs and beams of a tower at `x = xt`, metre frame.
fn tower_parts(p: &BridgeParams, l: &Layout, xt: f64) -> (Vec<Cuboid>, f64) {
    let (lw, ld) = (p.tower_leg_width, p.tower_leg_depth);
    let ht = p.tower_height();
    let yd = l.half_b + 1.5 + 0.5 * lw; // leg centre that clears the deck
    let (zb, zt, top) = (l.zb, l.zt, l.z_top);
    let beam_h = (0.6 * lw).max(2.5);
    let under = zb - 0.5 * p.chord_size - 0.5 * beam_h - 1.0;
    let beam = |y0: f64, y1: f64, z: f64| cub([xt, y0, z], [xt, y1, z], 0.8 * ld, beam_h);
    let leg = |y0: f64, z0: f64, y1: f64, z1: f64| cub([xt, y0, z0], [xt, y1, z1], ld, lw);
    let mut parts = Vec::new();
    let anchor_y = match p.tower_shape {
        TowerShape::H { cross_beams } => {
            for s in [-1.0, 1.0] {
                parts.push(leg(s * yd, 0.0, s * yd, top));
            }
            parts.push(beam(-yd, yd, under));
            let zs: &[f64] = match cross_beams {
                1 => &[0.94],
                2 => &[0.94, 0.45],
                _ => &[0.94, 0.62, 0.32],
            };
            for f in zs {
                parts.push(beam(-yd, yd, zt + f * ht));
            }
            yd
        }
        TowerShape::A | TowerShape::InvertedY => {
            let head = if p.tower_shape == TowerShape::A {
                (p.anchor_zone + 0.08) * ht
            } else {
                0.5 * ht
            };
            let z_apex = top - head;
            let zk = zt + 2.0;
            for s in [-1.0, 1.0] {
                parts.push(leg(s * yd, 0.0, s * yd, zk));
                parts.push(leg(s * yd, zk, 0.0, z_apex));
            }
            parts.push(leg(0.0, z_apex, 0.0, top));
            parts.push(beam(-yd, yd, under));
            0.0
        }
        TowerShape::Diamond => {
            let z_split = top - 0.45 * ht;
            let zk = under;
            // the upper legs must clear the deck at the top chord level
            let yk = yd * (z_split - zk) / (z_split - (zt + 1.0));
            let yf = 0.35 * yk;
            for s in [-1.0, 1.0] {
                parts.push(leg(s * yf, 0.0, s * yk, zk));
                parts.push(leg(s * yk, zk, 0.0, z_split));
            }
            parts.push(leg(0.0, z_split, 0.0, top));
            parts.push(beam(-yk, yk, zk));
            0.0
        }
        TowerShape::SinglePylon => {
            parts.push(cub([xt, 0.0, 0.0], [xt, 0.0, top], ld, 1.2 * lw));
            0.0
        }
    };
    (parts, anchor_y)
}

fn inside_cuboid(c: &Cuboid, q: V3) -> bool {
    let Some([u, v, d]) = section_frame(c.a, c.b) else {
        return false;
    };
    let r = [q[0] - c.a[0], q[1] - c.a[1], q[2] - c.a[2]];
    let (pu, pv, pd) = (
        u.x * r[0] + u.y * r[1] + u.z * r[2],
        v.x * r[0] + v.y * r[1] + v.z * r[2],
        d.x * r[0] + d.y * r[1] + d.z * r[2],
    );
    pu.abs() <= 0.5 * c.w && pv.abs() <= 0.5 * c.h && pd >= 0.0 && pd <= c.length()
}

/// The occupancy grid (cell centres inside the union of `parts`) over the parts' box.
pub(crate) fn voxelise(parts: &[Cuboid], res: usize) -> Result<(Aabb, Vec<f32>, TriMesh)> {
    let mut mesh = TriMesh::default();
    for c in parts {
        mesh.append(&c.to_mesh().map_err(|e| SynthError::geom("tower part", e))?);
    }
    let bbox = mesh
        .aabb()
        .ok_or_else(|| SynthError::Invalid("a tower without parts".into()))?;
    let ext = bbox.extent();
    let n = res.max(1);
    let mut occ = vec![0f32; n * n * n];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let q = [
                    bbox.min[0] + (i as f64 + 0.5) * ext[0] / n as f64,
                    bbox.min[1] + (j as f64 + 0.5) * ext[1] / n as f64,
                    bbox.min[2] + (k as f64 + 0.5) * ext[2] / n as f64,
                ];
                if parts.iter().any(|c| inside_cuboid(c, q)) {
                    occ[i + n * (j + n * k)] = 1.0;
                }
            }
        }
    }
    Ok((bbox, occ, mesh))
}

/// One cable family: the first cable `a0 → b0` and the translate-2D moves.
struct Family {
    a0: V3,
    b0: V3,
    count: u32,
    d1: f64,
    d2: f64,
    dir2: V3,
}

impl Family {
    fn cable(&self, i: u32, r: f64) -> Cylinder {
        let t = i as f64;
        Cylinder {
            a: add(self.a0, scale(Z, t * self.d1)),
            b: add(self.b0, scale(self.dir2, t * self.d2)),
            r,
        }
    }
    fn node(&self, r: f64) -> Node {
        Node::similar(
            Node::labeled(self.cable(0, r), "cable"),
            SimilarParams::Translate2D {
                count: self.count,
                d1: self.d1,
                d2: self.d2,
                dir1: Z,
                dir2: self.dir2,
                sag: [0.0, 0.0],
            },
        )
    }
}

/// The cable family of the tower at `xt` going towards `s = ±1` in the plane whose
/// deck anchors are at `yb` and tower anchors at `ya`.
fn family(p: &BridgeParams, l: &Layout, xt: f64, s: f64, ya: f64, yb: f64) -> Family {
    let ht = p.tower_height();
    let n = p.cables_per_side as u32;
    let reach = 0.92
        * match p.towers {
            1 => 0.5 * p.main_span,
            _ => (0.5 * p.main_span).min(p.side_span()),
        };
    let za_top = l.z_top - 0.03 * ht;
    let (za0, d1, c0) = match p.arrangement {
        CableArrangement::Fan => (za_top, 0.0, 0.1 * reach + 0.5 * p.tower_leg_depth + 3.0),
        CableArrangement::SemiFan => {
            let zone = p.anchor_zone * ht;
            (
                za_top - zone,
                zone / (n - 1) as f64,
                0.1 * reach + 0.5 * p.tower_leg_depth + 3.0,
            )
        }
        CableArrangement::Harp => {
            let za0 = l.zt + 0.25 * ht;
            let t = reach / (za_top - l.zt);
            (za0, (za_top - za0) / (n - 1) as f64, t * (za0 - l.zt))
        }
    };
    Family {
        a0: [xt + s * 0.5 * p.tower_leg_depth, ya, za0],
        b0: [xt + s * c0, yb, l.zt],
        count: n,
        d1,
        d2: (reach - c0) / (n - 1) as f64,
        dir2: [s, 0.0, 0.0],
    }
}

/// Cable planes: `(deck y, tower y, mirrored about y = 0)`.
fn planes(p: &BridgeParams, l: &Layout, anchor_y: f64) -> Vec<(f64, f64, bool)> {
    let side = (l.half_b, anchor_y, true);
    let centre = (0.0, 0.0, false);
    match p.cable_planes {
        1 => vec![centre],
        2 => vec![side],
        _ => vec![centre, side],
    }
}

fn pier_parts(p: &BridgeParams, l: &Layout, x: f64) -> (M, M) {
    let cap_h = 1.5;
    let z_cap = l.zb - 0.5 * p.chord_size - 0.5 * cap_h;
    let ps = p.pier_size;
    let col = mc(
        "pier",
        cub(
            [x, l.half_b, 0.0],
            [x, l.half_b, z_cap - 0.5 * cap_h],
            ps,
            ps,
        ),
    );
    let y = l.half_b + 0.5 * ps;
    let cap = mc("pier_cap", cub([x, -y, z_cap], [x, y, z_cap], ps, cap_h));
    (col, cap)
}

/// Auxiliary pier positions in the half `x > 0`: first position and spacing.
fn aux_piers(p: &BridgeParams, l: &Layout) -> Option<(f64, f64)> {
    if p.aux_piers == 0 {
        return None;
    }
    let x_out = l.tower_x.iter().copied().fold(0.0, f64::max);
    let dx = (l.l_half - x_out) / (p.aux_piers as f64 + 1.0);
    Some((x_out + dx, dx))
}

fn abutment(p: &BridgeParams, l: &Layout) -> M {
    let x = l.l_half + 0.5 * p.abutment_length - 1.0;
    mc(
        "abutment",
        cub(
            [x, 0.0, 0.0],
            [x, 0.0, l.zb - 0.5 * p.chord_size],
            p.abutment_length,
            p.deck_width + 4.0,
        ),
    )
}

struct Tower {
    x: f64,
    shape: Shape,
    anchor_y: f64,
}

fn towers(p: &BridgeParams, l: &Layout, res: usize) -> Result<Vec<Tower>> {
    let mut out = Vec::new();
    for &xt in &l.tower_x {
        let (parts, anchor_y) = tower_parts(p, l, xt);
        let (bbox, occ, mesh) = voxelise(&parts, res)?;
        let mut g = Irregular::new(bbox, [res; 3], occ);
        g.mesh = Some(Arc::new(mesh));
        out.push(Tower {
            x: xt,
            shape: Shape::Irregular(g),
            anchor_y,
        });
    }
    Ok(out)
}

/// The ground-truth tree in the metre frame.
fn tree_metres(p: &BridgeParams, l: &Layout, towers: &[Tower]) -> Result<Node> {
    let none = || SynthError::Invalid("empty subtree".into());
    // deck: one panel, repeated along +x, mirrored about x = 0 by the root
    let panel = if is_truss(p) {
        let plane =
            split_all(panel_plane(p, l, 0.0).iter().map(leaf).collect()).ok_or_else(none)?;
        Node::split(reflect_y(plane), leaf(&floor_beam(p, l, l.panel)))
    } else {
        leaf(&box_segment(p, l, 0.0))
    };
    let mut half = vec![Node::similar(
        panel,
        SimilarParams::Translate1D {
            count: l.n_panels,
            distance: l.panel,
            dir: X,
        },
    )];
    if let Some(e) = end_post(p, l) {
        half.push(reflect_y(leaf(&e)));
    }
    let mut middle = Vec::new();
    if is_truss(p) {
        middle.push(leaf(&floor_beam(p, l, 0.0)));
    }
    if let Some(v) = centre_vertical(p, l) {
        middle.push(reflect_y(leaf(&v)));
    }
    for t in towers {
        let tower = Node::labeled(t.shape.clone(), "tower");
        if t.x > 0.0 {
            half.push(tower);
        } else if t.x == 0.0 {
            middle.push(tower);
        } else {
            continue;
        }
        if p.family.is_suspension() {
            continue;
        }
        for (yb, ya, mirrored) in planes(p, l, t.anchor_y) {
            let fam = if t.x == 0.0 {
                family(p, l, 0.0, 1.0, ya, yb).node(p.cable_radius)
            } else {
                reflect_x(family(p, l, t.x, -1.0, ya, yb).node(p.cable_radius), t.x)
            };
            half.push(if mirrored { reflect_y(fam) } else { fam });
        }
    }
    if p.family.is_suspension() {
        let yc = towers.iter().map(|t| t.anchor_y).fold(0.0, f64::max);
        let (_, cables, centre, anchorage) = suspension_parts(p, l, yc);
        half.push(reflect_y(cables));
        half.push(leaf(&anchorage));
        middle.push(reflect_y(leaf(&centre)));
    }
    if let Some((x0, dx)) = aux_piers(p, l) {
        let (col, cap) = pier_parts(p, l, x0);
        let unit = Node::split(reflect_y(leaf(&col)), leaf(&cap));
        half.push(Node::similar(
            unit,
            SimilarParams::Translate1D {
                count: p.aux_piers as u32,
                distance: dx,
                dir: X,
            },
        ));
    }
    half.push(leaf(&abutment(p, l)));
    let half = reflect_x(split_all(half).ok_or_else(none)?, 0.0);
    Ok(match split_all(middle) {
        Some(m) => Node::split(half, m),
        None => half,
    })
}

/// The same components by plain loops, metre frame.
fn members_metres(p: &BridgeParams, l: &Layout, towers: &[Tower]) -> Vec<M> {
    let mut out: Vec<M> = Vec::new();
    let push_xy = |out: &mut Vec<M>, m: &M, xs: bool, ys: bool| {
        for mx in [false, true] {
            if mx && !xs {
                continue;
            }
            for my in [false, true] {
                if my && !ys {
                    continue;
                }
                let f = |q: V3| {
                    let q = if my { mirror_y(q) } else { q };
                    if mx {
                        mirror_x(q, 0.0)
                    } else {
                        q
                    }
                };
                let mut aff = Affine::IDENTITY;
                if my {
                    aff = mirror_y_affine().compose(&aff);
                }
                if mx {
                    aff = mirror_x_affine(0.0).compose(&aff);
                }
                out.push(M {
                    family: m.family,
                    shape: map_points(&m.shape, &f, &aff),
                });
            }
        }
    };
    for i in 0..l.n_panels {
        let x0 = i as f64 * l.panel;
        if !is_truss(p) {
            push_xy(&mut out, &box_segment(p, l, x0), true, false);
            continue;
        }
        for m in panel_plane(p, l, x0) {
            push_xy(&mut out, &m, true, true);
        }
        push_xy(&mut out, &floor_beam(p, l, x0 + l.panel), true, false);
    }
    if let Some(e) = end_post(p, l) {
        push_xy(&mut out, &e, true, true);
    }
    if is_truss(p) {
        out.push(floor_beam(p, l, 0.0));
    }
    if let Some(v) = centre_vertical(p, l) {
        push_xy(&mut out, &v, false, true);
    }
    for t in towers {
        let shape = if t.x < 0.0 {
            // the tower at -x is the mirror of the one at +x
            let Some(twin) = towers.iter().find(|u| u.x == -t.x) else {
                continue;
            };
            map_points(&twin.shape, &|q| q, &mirror_x_affine(0.0))
        } else {
            t.shape.clone()
        };
        out.push(M {
            family: "tower",
            shape,
        });
        if p.family.is_suspension() {
            continue;
        }
        for (yb, ya, mirrored) in planes(p, l, t.anchor_y) {
            for s in [1.0, -1.0] {
                let ys = if mirrored { vec![1.0, -1.0] } else { vec![1.0] };
                for sy in ys {
                    let f = family(p, l, t.x, s, sy * ya, sy * yb);
                    for i in 0..f.count {
                        out.push(M {
                            family: "cable",
                            shape: Shape::Cylinder(f.cable(i, p.cable_radius)),
                        });
                    }
                }
            }
        }
    }
    if p.family.is_suspension() {
        let yc = towers.iter().map(|t| t.anchor_y).fold(0.0, f64::max);
        let (cables, _, centre, anchorage) = suspension_parts(p, l, yc);
        for m in &cables {
            push_xy(&mut out, m, true, true);
        }
        push_xy(&mut out, &centre, false, true);
        push_xy(&mut out, &anchorage, true, false);
    }
    if let Some((x0, dx)) = aux_piers(p, l) {
        for k in 0..p.aux_piers {
            let (col, cap) = pier_parts(p, l, x0 + k as f64 * dx);
            push_xy(&mut out, &col, true, true);
            push_xy(&mut out, &cap, true, false);
        }
    }
    push_xy(&mut out, &abutment(p, l), true, false);
    out
}

/// Maps a metre-frame tree by `p ↦ k·(p − c)` (uniform scale, so directions keep).
fn map_tree(n: &Node, a: &Affine, c: V3, k: f64) -> Node {
    match n {
        Node::Split(l, r) => Node::split(map_tree(l, a, c, k), map_tree(r, a, c, k)),
        Node::Similar(ch, sp) => {
            let sp = match *sp {
                SimilarParams::Translate1D {
                    count,
                    distance,
                    dir,
                } => SimilarParams::Translate1D {
                    count,
                    distance: distance * k,
                    dir,
                },
                SimilarParams::Translate2D {
                    count,
                    d1,
                    d2,
                    dir1,
                    dir2,
                    sag,
                } => SimilarParams::Translate2D {
                    count,
                    d1: d1 * k,
                    d2: d2 * k,
                    dir1,
                    dir2,
                    sag: [sag[0] * k, sag[1] * k],
                },
                SimilarParams::Reflect { offset, normal } => {
                    let nn = crate::vecmath::normalize(normal);
                    SimilarParams::Reflect {
                        offset: (offset - crate::vecmath::dot(nn, c)) * k,
                        normal: nn,
                    }
                }
            };
            Node::similar(map_tree(ch, a, c, k), sp)
        }
        Node::Shape(leaf) => {
            let mut leaf = leaf.clone();
            leaf.shape = bridgerecon_tree::map_shape(&leaf.shape, a, k);
            Node::Shape(leaf)
        }
    }
}

/// The metre-frame mesh of a shape (cylinders with `segments` sides).
pub(crate) fn shape_mesh(s: &Shape, segments: usize) -> Result<TriMesh> {
    match s {
        Shape::Cuboid(c) => c.to_mesh().map_err(|e| SynthError::geom("cuboid mesh", e)),
        Shape::Cylinder(c) => c
            .to_mesh(segments)
            .map_err(|e| SynthError::geom("cylinder mesh", e)),
        Shape::Irregular(g) => g
            .placed_mesh()
            .ok_or_else(|| SynthError::Invalid("irregular shape without a mesh".into())),
    }
}

/// Builds the bridge: validates `params`, lays it out, computes its OBB, and maps the
/// tree and the members into the normalised frame.
pub fn build_bridge(params: &BridgeParams, place: &Placement) -> Result<Bridge> {
    params.validate()?;
    let l = layout(params);
    let tw = towers(params, &l, place.tower_resolution)?;
    let tree_m = tree_metres(params, &l, &tw)?;
    let members_m = members_metres(params, &l, &tw);
    let mut all = TriMesh::default();
    for m in &members_m {
        all.append(&shape_mesh(&m.shape, 8)?);
    }
    let bb = all
        .aabb()
        .ok_or_else(|| SynthError::Invalid("a bridge without members".into()))?;
    let c = bb.center();
    let e = bb.extent();
    let k = 1.0 / e[2];
    let metre_to_local = Affine {
        linear: [[k, 0.0, 0.0], [0.0, k, 0.0], [0.0, 0.0, k]],
        translation: [-c[0] * k, -c[1] * k, -c[2] * k],
    };
    let tree = map_tree(&tree_m, &metre_to_local, c, k);
    let members = members_m
        .iter()
        .map(|m| Member {
            family: m.family.to_string(),
            shape: bridgerecon_tree::map_shape(&m.shape, &metre_to_local, k),
        })
        .collect();
    let frame = LocalFrame {
        tx: place.tx,
        ty: place.ty,
        rz: place.rz,
        dx: e[0],
        dy: e[1],
        tz: place.ground_z + c[2],
        dz: e[2],
    };
    Ok(Bridge {
        params: params.clone(),
        tree,
        members,
        frame,
        metre_to_local,
        ground_z: place.ground_z,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voxelised_cuboid_matches_its_volume_and_brute_force() {
        // an inclined leg: cell-centre occupancy ≈ exact volume, and each cell agrees
        // with a direct inside test in the leg's own frame
        let c = cub([0.0, -10.0, 0.0], [0.0, 0.0, 60.0], 4.0, 3.0);
        let (bbox, occ, mesh) = voxelise(&[c], 32).expect("voxelise");
        assert_eq!(mesh.faces.len(), 12);
        let e = bbox.extent();
        let cell = e[0] * e[1] * e[2] / (32.0f64).powi(3);
        let vol: f64 = occ.iter().map(|&o| o as f64).sum::<f64>() * cell;
        assert!(
            (vol - c.volume()).abs() / c.volume() < 0.1,
            "{vol} vs {}",
            c.volume()
        );
        let len = c.length();
        let d = [0.0, 10.0 / len, 60.0 / len];
        for k in (0..32).step_by(5) {
            for j in 0..32 {
                for i in 0..32 {
                    let q = [
                        bbox.min[0] + (i as f64 + 0.5) * e[0] / 32.0,
                        bbox.min[1] + (j as f64 + 0.5) * e[1] / 32.0,
                        bbox.min[2] + (k as f64 + 0.5) * e[2] / 32.0,
                    ];
                    // brute force: u = x, v = d × u, distances along each
                    let r = [q[0] - c.a[0], q[1] - c.a[1], q[2] - c.a[2]];
                    let along = r[1] * d[1] + r[2] * d[2];
                    let v = [0.0, d[2], -d[1]];
                    let inside = r[0].abs() <= 2.0
                        && (r[1] * v[1] + r[2] * v[2]).abs() <= 1.5
                        && (0.0..=len).contains(&along);
                    assert_eq!(
                        occ[i + 32 * (j + 32 * k)] == 1.0,
                        inside,
                        "cell {i} {j} {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn towers_are_irregular_with_true_meshes() {
        use rand::SeedableRng;
        for seed in 0..10 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let p = BridgeParams::sample(&mut rng);
            let place = Placement {
                tx: 0.0,
                ty: 0.0,
                rz: 0.0,
                ground_z: 0.0,
                tower_resolution: 8,
            };
            let b = build_bridge(&p, &place).expect("bridge");
            let towers: Vec<_> = b.members.iter().filter(|m| m.family == "tower").collect();
            assert_eq!(towers.len(), p.towers as usize);
            for t in towers {
                let Shape::Irregular(g) = &t.shape else {
                    panic!("tower must be irregular")
                };
                assert_eq!(g.resolution, [8, 8, 8]);
                assert!(g.occupancy.contains(&1.0));
                let m = g.placed_mesh().expect("mesh");
                // the tower reaches from the ground to the top in the normalised frame
                let bb = m.aabb().expect("aabb");
                assert!(
                    (bb.extent()[2] - 1.0).abs() < 1e-9,
                    "tower height {}",
                    bb.extent()[2]
                );
            }
        }
    }
}
