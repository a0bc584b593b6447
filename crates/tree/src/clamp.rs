//! Keeping a decoded tree inside its box: the bridge lies inside its OBB by the OBB's
//! definition, so a translation whose later copies would leave the box (a copy count
//! decoded too large) is cut back to the copies that stay inside — or, a translate-2D
//! (a cable fan, whose steps the decoder gets less well than its count), keeps its
//! copies closer together.

use crate::node::{Node, Shape, SimilarParams};
use crate::path;
use crate::{Result, TreeError};

/// A translation that [`clamp_to_box`] kept inside the box.
#[derive(Debug, Clone, PartialEq)]
pub struct Clamp {
    /// The similar node's path.
    pub path: String,
    /// Its copy count before and after.
    pub from: u32,
    pub to: u32,
    /// The factor its steps were scaled by (1: the count was cut instead).
    pub step_scale: f64,
}

/// An axis-aligned box; `None`-free by construction (built from at least a point).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bx {
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Bx {
    fn point(p: [f64; 3]) -> Bx {
        Bx { lo: p, hi: p }
    }
    fn union(self, o: Bx) -> Bx {
        let mut r = self;
        for k in 0..3 {
            r.lo[k] = r.lo[k].min(o.lo[k]);
            r.hi[k] = r.hi[k].max(o.hi[k]);
        }
        r
    }
    fn shift(self, v: [f64; 3]) -> Bx {
        let mut r = self;
        for ((lo, hi), d) in r.lo.iter_mut().zip(r.hi.iter_mut()).zip(v) {
            *lo += d;
            *hi += d;
        }
        r
    }
    fn inside(&self, lo: &[f64; 3], hi: &[f64; 3]) -> bool {
        (0..3).all(|k| self.lo[k] >= lo[k] && self.hi[k] <= hi[k])
    }
    fn corners(&self) -> impl Iterator<Item = [f64; 3]> + '_ {
        (0..8).map(move |n| {
            let mut p = [0.0; 3];
            for (k, x) in p.iter_mut().enumerate() {
                *x = if n >> k & 1 == 1 {
                    self.hi[k]
                } else {
                    self.lo[k]
                };
            }
            p
        })
    }
}

/// The boxes of a subtree's first (`a`) and second (`b`) endpoints — what similar
/// nodes move ([`Shape::endpoints`]).
#[derive(Debug, Clone, Copy)]
struct Ends {
    a: Bx,
    b: Bx,
}

impl Ends {
    fn union(self, o: Ends) -> Ends {
        Ends {
            a: self.a.union(o.a),
            b: self.b.union(o.b),
        }
    }
    fn inside(&self, lo: &[f64; 3], hi: &[f64; 3]) -> bool {
        self.a.inside(lo, hi) && self.b.inside(lo, hi)
    }
}

/// The bounds the copies of a tree placed by `frame` must stay in (bridge-local
/// frame): the box's half extents `dx/2dz, dy/2dz, 1/2`, each widened by 5 % plus 2 %
/// of the height (0.02), so that components touching the box and small decoding
/// errors pass.
pub fn frame_bounds(frame: &crate::LocalFrame) -> ([f64; 3], [f64; 3]) {
    let half = [0.5 * frame.dx / frame.dz, 0.5 * frame.dy / frame.dz, 0.5];
    let hi = half.map(|h| 1.05 * h + 0.02);
    (hi.map(|h| -h), hi)
}

/// Keeps every translation (translate-1D and -2D, innermost first) whose copies would
/// leave `[lo, hi]` (bridge-local frame) inside: a translate-1D's count is lowered to
/// the number of leading copies that stay inside; a translate-2D keeps its count and
/// has its steps scaled (its sags by the square) so that its last copy lands where the
/// last copy inside was, `(to − 1) / (count − 1)` with `to` the copies inside (cut
/// when only the original is). A decoded cable fan's count is a median 29 % off, its
/// tower step more (a fan of 15 whose anchors climbed 2.2 times the true spacing was
/// cut to 5 against 11 true): on the synthetic test split, scaling instead of cutting
/// took the component count within 2 % from 0.12 to 0.19 of the bridges (median error
/// 0.099 → 0.069) and the Chamfer / height 0.1023 → 0.1017. A translation whose
/// original is already outside is left alone. Reflections are not changed. Returns
/// what was changed, in the order the nodes were visited (children before parents).
pub fn clamp_to_box(root: &mut Node, lo: [f64; 3], hi: [f64; 3]) -> Vec<Clamp> {
    let mut out = Vec::new();
    visit(root, path::ROOT, &lo, &hi, &mut out);
    out
}

fn visit(n: &mut Node, at: &str, lo: &[f64; 3], hi: &[f64; 3], out: &mut Vec<Clamp>) -> Ends {
    match n {
        Node::Split(l, r) => {
            let a = visit(l, &path::child(at, "0"), lo, hi, out);
            let b = visit(r, &path::child(at, "1"), lo, hi, out);
            a.union(b)
        }
        // an irregular shape's endpoints are two of its placed box corners: keep the
        // whole placed box in both, so every corner is checked
        Node::Shape(leaf) => match &leaf.shape {
            Shape::Irregular(g) => {
                let c = g.corners();
                let bx = c[1..]
                    .iter()
                    .fold(Bx::point(c[0]), |s, p| s.union(Bx::point(*p)));
                Ends { a: bx, b: bx }
            }
            s => {
                let (a, b) = s.endpoints();
                Ends {
                    a: Bx::point(a),
                    b: Bx::point(b),
                }
            }
        },
        Node::Similar(c, p) => {
            let child = visit(c, &path::child(at, "s"), lo, hi, out);
            // copy i's ends under `params`
            let moved = |params: &SimilarParams, i: u32| {
                crate::assemble::translation_moves(params, i).map_or(child, |(va, vb)| Ends {
                    a: child.a.shift(va),
                    b: child.b.shift(vb),
                })
            };
            match p {
                SimilarParams::Reflect { offset, normal } => {
                    let m = crate::assemble::reflection(*offset, *normal);
                    let mirror = |b: Bx| {
                        let mut c = b.corners();
                        let first = Bx::point(m.apply(c.next().unwrap_or(b.lo)));
                        c.fold(first, |s, q| s.union(Bx::point(m.apply(q))))
                    };
                    child.union(Ends {
                        a: mirror(child.a),
                        b: mirror(child.b),
                    })
                }
                SimilarParams::Translate1D { .. } | SimilarParams::Translate2D { .. } => {
                    // an original already outside is left alone
                    let check = child.inside(lo, hi);
                    let n = p.copies();
                    // the ends of the first k copies
                    let span = |params: &SimilarParams, k: u32| {
                        (1..k).fold(child, |all, i| all.union(moved(params, i)))
                    };
                    let first = *p;
                    let Some(i) = (1..n).find(|&i| check && !moved(&first, i).inside(lo, hi))
                    else {
                        return span(p, n);
                    };
                    match p {
                        SimilarParams::Translate2D { d1, d2, sag, .. } if i >= 2 => {
                            let k = f64::from(i - 1) / f64::from(n - 1);
                            *d1 *= k;
                            *d2 *= k;
                            *sag = sag.map(|s| s * k * k);
                            out.push(Clamp {
                                path: at.to_string(),
                                from: n,
                                to: n,
                                step_scale: k,
                            });
                            span(p, n)
                        }
                        SimilarParams::Translate1D { count, .. }
                        | SimilarParams::Translate2D { count, .. } => {
                            *count = i;
                            out.push(Clamp {
                                path: at.to_string(),
                                from: n,
                                to: i,
                                step_scale: 1.0,
                            });
                            span(p, i)
                        }
                        SimilarParams::Reflect { .. } => span(p, 1),
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assemble::{assemble, AssembleOptions};
    use crate::LocalFrame;
    use bridgerecon_geom::{Cuboid, Cylinder};

    fn beam(x: f64) -> Node {
        Node::shape(Cuboid {
            a: [x, -0.1, 0.0],
            b: [x + 0.1, -0.1, 0.0],
            w: 0.02,
            h: 0.02,
        })
    }

    #[test]
    fn a_runaway_count_is_cut_to_the_copies_inside() {
        // copies at x = -1.0 + 0.1 i: inside [-1.05, 1.05] while x + 0.1 <= 1.05
        let mut t = Node::split(
            Node::similar(
                beam(-1.0),
                SimilarParams::Translate1D {
                    count: 140,
                    distance: 0.1,
                    dir: [1.0, 0.0, 0.0],
                },
            ),
            beam(0.0),
        );
        let (lo, hi) = ([-1.05, -0.5, -0.5], [1.05, 0.5, 0.5]);
        let c = clamp_to_box(&mut t, lo, hi);
        assert_eq!(
            c,
            vec![Clamp {
                path: "/0".into(),
                from: 140,
                to: 20,
                step_scale: 1.0,
            }]
        );
        let comps = assemble(&t, &LocalFrame::IDENTITY, &AssembleOptions::exact()).expect("ok");
        assert_eq!(comps.len(), 21);
        for cm in &comps {
            let (a, b) = cm.local.endpoints();
            assert!(
                a[0] >= lo[0] - 1e-12 && b[0] <= hi[0] + 1e-12,
                "{a:?} {b:?}"
            );
        }
        // a second pass changes nothing
        assert!(clamp_to_box(&mut t, lo, hi).is_empty());
    }

    #[test]
    fn inner_counts_first_sag_and_reflections() {
        // a sagging fan under a reflection: the sag lifts copy i by i²·0.01, above
        // z = 0.5 from i = 8 on (0.01·64 = 0.64 > 0.5); the mirror is inside too
        let fan = Node::similar(
            Node::shape(Cylinder {
                a: [0.1, 0.0, 0.0],
                b: [0.1, 0.0, -0.2],
                r: 0.01,
            }),
            SimilarParams::Translate2D {
                count: 30,
                d1: 0.05,
                d2: 0.05,
                dir1: [1.0, 0.0, 0.0],
                dir2: [1.0, 0.0, 0.0],
                sag: [0.01, 0.0],
            },
        );
        let mut t = Node::similar(
            fan,
            SimilarParams::Reflect {
                offset: 0.0,
                normal: [1.0, 0.0, 0.0],
            },
        );
        let (lo, hi) = ([-2.0, -1.0, -0.5], [2.0, 1.0, 0.5]);
        let c = clamp_to_box(&mut t, lo, hi);
        assert_eq!(c.len(), 1);
        // the fan keeps its 30 copies, its steps scaled so that the last lands where
        // copy 7 was (k = 7/29), its sag by k²
        assert_eq!((c[0].path.as_str(), c[0].from, c[0].to), ("/s", 30, 30));
        let k = 7.0 / 29.0;
        assert!((c[0].step_scale - k).abs() < 1e-12);
        let Node::Similar(fan, _) = &t else { panic!() };
        let Node::Similar(_, SimilarParams::Translate2D { d1, d2, sag, .. }) = fan.as_ref() else {
            panic!()
        };
        assert!((d1 - 0.05 * k).abs() < 1e-12 && (d2 - 0.05 * k).abs() < 1e-12);
        assert!((sag[0] - 0.01 * k * k).abs() < 1e-12 && sag[1] == 0.0);
        let comps = assemble(&t, &LocalFrame::IDENTITY, &AssembleOptions::exact()).expect("ok");
        assert_eq!(comps.len(), 60);
        for cm in &comps {
            let (a, b) = cm.local.endpoints();
            for p in [a, b] {
                assert!(
                    (0..3).all(|j| p[j] >= lo[j] - 1e-9 && p[j] <= hi[j] + 1e-9),
                    "{p:?}"
                );
            }
        }
        // a tree already inside is untouched
        let before = t.clone();
        assert!(clamp_to_box(&mut t, [-2.0, -1.0, -0.5], [2.0, 1.0, 0.5]).is_empty());
        assert_eq!(t, before);
    }

    #[test]
    fn a_fan_whose_first_copy_leaves_is_cut_to_its_original() {
        let mut t = Node::similar(
            Node::shape(Cylinder {
                a: [0.0, 0.0, 0.4],
                b: [0.5, 0.0, -0.2],
                r: 0.01,
            }),
            SimilarParams::Translate2D {
                count: 9,
                d1: 0.2,
                d2: 0.1,
                dir1: [0.0, 0.0, 1.0],
                dir2: [1.0, 0.0, 0.0],
                sag: [0.0, 0.0],
            },
        );
        let c = clamp_to_box(&mut t, [-2.0, -1.0, -0.5], [2.0, 1.0, 0.5]);
        assert_eq!((c[0].from, c[0].to, c[0].step_scale), (9, 1, 1.0));
        assert_eq!(
            t.at("/").map(|n| match n {
                Node::Similar(_, p) => p.copies(),
                _ => 0,
            }),
            Some(1)
        );
    }
}

/// Turns every translation direction and reflection normal of a decoded tree that
/// lies within `max_angle` radians of a frame axis (±x along the bridge, ±y across,
/// ±z up) onto that axis; returns how many vectors were turned. A bridge repeats its
/// members along, across or up, but the similar head regresses the directions as
/// free 3-vectors: a deck translation 3° off x leaves a 40 m wide box after ~15 copies
/// of a 1 km deck, and [`clamp_to_box`] then cuts the deck short.
pub fn snap_directions(root: &mut Node, max_angle: f64) -> usize {
    snap_directions_with(root, max_angle, max_angle)
}

/// [`snap_directions`] with its own angle for reflection normals (`reflect_angle`;
/// translation directions take `translate_angle`). A bridge's mirror planes are its
/// box's mid-planes or planes across it, so a normal can be turned onto the nearest
/// axis from further off (0.96 = acos(1/√3) or more: always) than a translation
/// direction, which a cable fan or an inclined member may truly have. An angle of 0
/// keeps those vectors as decoded.
pub fn snap_directions_with(root: &mut Node, translate_angle: f64, reflect_angle: f64) -> usize {
    let mut turned = 0;
    let mut snap = |v: &mut [f64; 3], max_angle: f64| {
        if max_angle <= 0.0 {
            return;
        }
        let cos = max_angle.cos();
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if !(n > 0.0 && n.is_finite()) {
            return;
        }
        let k = (0..3)
            .max_by(|&i, &j| v[i].abs().total_cmp(&v[j].abs()))
            .unwrap_or(0);
        if v[k].abs() / n >= cos {
            let mut axis = [0.0; 3];
            axis[k] = v[k].signum();
            if axis != *v {
                *v = axis;
                turned += 1;
            }
        }
    };
    // (translation, reflection) angles
    fn walk(n: &mut Node, angles: (f64, f64), f: &mut dyn FnMut(&mut [f64; 3], f64)) {
        match n {
            Node::Split(l, r) => {
                walk(l, angles, f);
                walk(r, angles, f);
            }
            Node::Shape(_) => {}
            Node::Similar(c, p) => {
                match p {
                    SimilarParams::Translate1D { dir, .. } => f(dir, angles.0),
                    SimilarParams::Translate2D { dir1, dir2, .. } => {
                        f(dir1, angles.0);
                        f(dir2, angles.0);
                    }
                    SimilarParams::Reflect { normal, .. } => f(normal, angles.1),
                }
                walk(c, angles, f);
            }
        }
    }
    walk(root, (translate_angle, reflect_angle), &mut snap);
    turned
}

/// An irregular leaf that [`set_tall_heights`] stretched: its path and its placed
/// box's vertical extent before (local units).
#[derive(Debug, Clone, PartialEq)]
pub struct TallLeaf {
    pub path: String,
    pub from: [f64; 2],
}

/// Every irregular leaf of `root` whose placed box reaches over at least `min_span`
/// of the height `[lo, hi]` (local z) stretched and moved along z to span it
/// exactly; returns the leaves changed, in pre-order. The towers of a cable-stayed
/// or suspension bridge stand on the floor of the bridge's box and make its top
/// (all 200 towers of the 100 synthetic test bridges span it exactly), while a
/// fit to the cloud shortens them at both ends: their feet and tops hold few
/// points.
pub fn set_tall_heights(root: &mut Node, lo: f64, hi: f64, min_span: f64) -> Vec<TallLeaf> {
    let mut out = Vec::new();
    for leaf in tall_leaves(root, lo, hi, min_span) {
        let Some(Node::Shape(l)) = root.at_mut(&leaf.path) else {
            continue;
        };
        let Shape::Irregular(g) = &mut l.shape else {
            continue;
        };
        let from = extent(&g.corners(), 2);
        if (from[0] - lo).abs() < 1e-12 && (from[1] - hi).abs() < 1e-12 {
            continue;
        }
        stretch(g, 2, from, [lo, hi]);
        out.push(TallLeaf {
            path: leaf.path,
            from,
        });
    }
    out
}

/// An irregular leaf whose placed box reaches over at least a share of the box's
/// height ([`tall_leaves`]): a tower. Its path and its placed box's extent along the
/// bridge (local `x`, the original's: a mirrored copy lies mirrored).
#[derive(Debug, Clone, PartialEq)]
pub struct TowerLeaf {
    pub path: String,
    pub x: [f64; 2],
}

/// The irregular leaves of `root` whose placed boxes reach over at least `min_span`
/// of the height `[lo, hi]` (local z), in pre-order: the towers
/// [`set_tall_heights`] stretches.
pub fn tall_leaves(root: &Node, lo: f64, hi: f64, min_span: f64) -> Vec<TowerLeaf> {
    fn walk(n: &Node, path: &str, min: f64, out: &mut Vec<TowerLeaf>) {
        match n {
            Node::Split(l, r) => {
                walk(l, &crate::path::child(path, "0"), min, out);
                walk(r, &crate::path::child(path, "1"), min, out);
            }
            Node::Similar(c, _) => walk(c, &crate::path::child(path, "s"), min, out),
            Node::Shape(l) => {
                let Shape::Irregular(g) = &l.shape else {
                    return;
                };
                let [x, z] = [0, 2].map(|k| extent(&g.corners(), k));
                if z[1] - z[0] > 0.0 && z[1] - z[0] >= min {
                    out.push(TowerLeaf {
                        path: path.to_string(),
                        x,
                    });
                }
            }
        }
    }
    let mut out = Vec::new();
    if lo.is_finite() && hi.is_finite() && hi > lo && min_span.is_finite() {
        walk(root, crate::path::ROOT, min_span * (hi - lo), &mut out);
    }
    out
}

/// The lowest and highest of `corners` along axis `k`.
fn extent(corners: &[[f64; 3]; 8], k: usize) -> [f64; 2] {
    corners
        .iter()
        .fold([f64::INFINITY, f64::NEG_INFINITY], |e, c| {
            [e[0].min(c[k]), e[1].max(c[k])]
        })
}

/// Moves and stretches the irregular leaf at `at` along the bridge so that its placed
/// box spans `x` (local, `x[0] < x[1]`; a tower placed where the cloud shows it),
/// its shape kept; returns the extent it had. Errors when `at` names no irregular
/// leaf, or `x` is not a finite rising pair.
pub fn set_leaf_x(root: &mut Node, at: &str, x: [f64; 2]) -> Result<[f64; 2]> {
    if !(x[0].is_finite() && x[1].is_finite() && x[1] > x[0]) {
        return Err(TreeError::invalid(
            at,
            format!("a leaf's extent along the bridge must rise, got {x:?}"),
        ));
    }
    let Some(Node::Shape(l)) = root.at_mut(at) else {
        return Err(TreeError::invalid(at, "no shape leaf at this path"));
    };
    let Shape::Irregular(g) = &mut l.shape else {
        return Err(TreeError::invalid(at, "not an irregular leaf"));
    };
    let from = extent(&g.corners(), 0);
    let span = from[1] - from[0];
    if span.is_nan() || span <= 0.0 {
        return Err(TreeError::invalid(
            at,
            "the leaf has no length along the bridge",
        ));
    }
    stretch(g, 0, from, x);
    Ok(from)
}

/// Moves and stretches an irregular leaf's placement along axis `k` so that what
/// spanned `from` spans `to` (`from` not empty): `v ↦ a (v − from₀) + to₀`.
fn stretch(g: &mut crate::node::Irregular, k: usize, from: [f64; 2], to: [f64; 2]) {
    let a = (to[1] - to[0]) / (from[1] - from[0]);
    for v in g.placement.linear[k].iter_mut() {
        *v *= a;
    }
    g.placement.translation[k] = a * (g.placement.translation[k] - from[0]) + to[0];
}

/// A reflection's plane that [`set_mirror_planes`] moved: its path, the axis of its
/// normal (0 = x, 1 = y) and its place along that axis before and after (local units).
#[derive(Debug, Clone, PartialEq)]
pub struct MirrorPlane {
    pub path: String,
    pub axis: usize,
    pub from: f64,
    pub to: f64,
}

/// Every reflection of `root` whose normal is the frame axis `axis` (±, as
/// [`snap_directions_with`] turns them) and whose plane lies within `within` of `at`
/// (local units along the axis) moved onto `at` (a plane further off, as a tower's
/// own mirror, is another plane); returns the planes moved, in pre-order.
pub fn set_mirror_planes(root: &mut Node, axis: usize, at: f64, within: f64) -> Vec<MirrorPlane> {
    fn walk(
        n: &mut Node,
        path: &str,
        axis: usize,
        at: f64,
        within: f64,
        out: &mut Vec<MirrorPlane>,
    ) {
        match n {
            Node::Split(l, r) => {
                walk(l, &crate::path::child(path, "0"), axis, at, within, out);
                walk(r, &crate::path::child(path, "1"), axis, at, within, out);
            }
            Node::Shape(_) => {}
            Node::Similar(c, p) => {
                if let SimilarParams::Reflect { offset, normal } = p {
                    let on_axis = (0..3).all(|k| {
                        if k == axis {
                            normal[k].abs() == 1.0
                        } else {
                            normal[k] == 0.0
                        }
                    });
                    if on_axis {
                        // the plane n·x = offset lies at offset·n along the axis
                        let sign = normal[axis];
                        let from = *offset * sign;
                        if (from - at).abs() <= within && from != at {
                            *offset = at * sign;
                            out.push(MirrorPlane {
                                path: path.to_string(),
                                axis,
                                from,
                                to: at,
                            });
                        }
                    }
                }
                walk(c, &crate::path::child(path, "s"), axis, at, within, out);
            }
        }
    }
    let mut out = Vec::new();
    if axis < 3 && at.is_finite() && within >= 0.0 {
        walk(root, crate::path::ROOT, axis, at, within, &mut out);
    }
    out
}

#[cfg(test)]
mod mirror_tests {
    use super::*;
    use bridgerecon_geom::primitives::Cuboid;

    fn mirrored(inner: f64, normal: [f64; 3], outer: f64) -> Node {
        let beam = Node::shape(Shape::Cuboid(Cuboid {
            a: [1.0, 0.2, 0.0],
            b: [1.5, 0.2, 0.0],
            w: 0.1,
            h: 0.1,
        }));
        let tower = Node::similar(
            beam,
            SimilarParams::Reflect {
                offset: inner,
                normal,
            },
        );
        Node::similar(
            tower,
            SimilarParams::Reflect {
                offset: outer,
                normal: [-1.0, 0.0, 0.0],
            },
        )
    }

    #[test]
    fn planes_near_the_middle_move_onto_it_and_a_towers_own_stays() {
        // the whole bridge's mirror decoded at x = 0.12 (normal −x: offset −0.12), a
        // tower's at x = 1.3
        let mut t = mirrored(1.3, [1.0, 0.0, 0.0], -0.12);
        let moved = set_mirror_planes(&mut t, 0, 0.0, 0.3);
        assert_eq!(moved.len(), 1);
        assert_eq!(moved[0].path, "/");
        assert!((moved[0].from - 0.12).abs() < 1e-12 && moved[0].to == 0.0);
        match &t {
            Node::Similar(c, SimilarParams::Reflect { offset, .. }) => {
                assert_eq!(*offset, 0.0);
                assert!(
                    matches!(**c, Node::Similar(_, SimilarParams::Reflect { offset, .. }) if offset == 1.3)
                );
            }
            _ => unreachable!(),
        }
        // across the deck: only the normal-y planes, and a plane already there is no change
        let mut t = mirrored(0.07, [0.0, 1.0, 0.0], 0.0);
        let moved = set_mirror_planes(&mut t, 1, 0.01, 0.5);
        assert_eq!(moved.len(), 1);
        assert_eq!(moved[0].path, "/s");
        assert!(set_mirror_planes(&mut t, 1, 0.01, 0.5).is_empty());
        assert!(set_mirror_planes(&mut t, 0, 0.0, 0.5).is_empty());
    }
}

#[cfg(test)]
mod snap_tests {
    use super::*;
    use bridgerecon_geom::primitives::Cuboid;

    fn beam() -> Node {
        Node::shape(Shape::Cuboid(Cuboid {
            a: [0.0, 0.0, 0.0],
            b: [0.1, 0.0, 0.0],
            w: 0.1,
            h: 0.02,
        }))
    }

    #[test]
    fn near_axis_directions_turn_onto_it_others_stay() {
        let leaf = beam();
        let t = |dir| SimilarParams::Translate1D {
            count: 40,
            distance: 0.1,
            dir,
        };
        let mut root = Node::split(
            Node::similar(leaf.clone(), t([0.88, 0.057, -0.0004])),
            Node::similar(leaf, t([0.7, 0.7, 0.0])),
        );
        assert_eq!(snap_directions(&mut root, 0.1), 1);
        let Node::Split(a, b) = &root else { panic!() };
        let Node::Similar(_, SimilarParams::Translate1D { dir, .. }) = a.as_ref() else {
            panic!()
        };
        assert_eq!(*dir, [1.0, 0.0, 0.0]);
        let Node::Similar(_, SimilarParams::Translate1D { dir, .. }) = b.as_ref() else {
            panic!()
        };
        assert_eq!(*dir, [0.7, 0.7, 0.0]);
        // already on an axis: nothing to turn
        assert_eq!(snap_directions(&mut root, 0.1), 0);
    }

    #[test]
    fn reflection_normals_take_their_own_angle() {
        let leaf = beam();
        // both 0.47 rad off x (the mid-span mirror of a decoded tree)
        let off = [0.673, 0.272, -0.21];
        let mut root = Node::similar(
            Node::similar(
                leaf,
                SimilarParams::Translate1D {
                    count: 5,
                    distance: 0.1,
                    dir: off,
                },
            ),
            SimilarParams::Reflect {
                offset: 0.1,
                normal: off,
            },
        );
        let before = root.clone();
        assert_eq!(snap_directions_with(&mut root, 0.2, 0.4), 0);
        assert_eq!(root, before);
        assert_eq!(snap_directions_with(&mut root, 0.2, 0.8), 1);
        let Node::Similar(c, SimilarParams::Reflect { normal, offset }) = &root else {
            panic!()
        };
        assert_eq!((*normal, *offset), ([1.0, 0.0, 0.0], 0.1));
        let Node::Similar(_, SimilarParams::Translate1D { dir, .. }) = c.as_ref() else {
            panic!()
        };
        assert_eq!(*dir, off);
        // an angle of 0 keeps them as decoded
        let mut again = before.clone();
        assert_eq!(snap_directions_with(&mut again, 0.0, 0.0), 0);
        assert_eq!(again, before);
    }
}

#[cfg(test)]
mod tall_tests {
    use super::*;
    use crate::node::Irregular;
    use bridgerecon_geom::primitives::Cuboid;
    use bridgerecon_geom::Aabb;

    fn block(z0: f64, z1: f64) -> Node {
        Node::shape(Shape::Irregular(Irregular::new(
            Aabb {
                min: [0.2, -0.1, z0],
                max: [0.3, 0.1, z1],
            },
            [4, 4, 4],
            vec![1.0; 64],
        )))
    }

    fn z_of(n: &Node) -> [f64; 2] {
        let Node::Shape(l) = n else { panic!() };
        let Shape::Irregular(g) = &l.shape else {
            panic!()
        };
        let z = g.corners().map(|c| c[2]);
        [
            z.iter().copied().fold(f64::INFINITY, f64::min),
            z.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ]
    }

    #[test]
    fn a_tall_irregular_leaf_spans_the_box_and_others_stay() {
        let beam = Node::shape(Shape::Cuboid(Cuboid {
            a: [0.0, 0.0, -0.45],
            b: [0.0, 0.0, 0.4],
            w: 0.1,
            h: 0.1,
        }));
        let mut t = Node::split(
            Node::split(block(-0.42, 0.46), block(-0.5, -0.3)),
            beam.clone(),
        );
        let ch = set_tall_heights(&mut t, -0.5, 0.5, 0.5);
        assert_eq!(ch.len(), 1, "{ch:?}");
        assert_eq!(ch[0].path, "/0/0");
        assert!((ch[0].from[0] + 0.42).abs() < 1e-12 && (ch[0].from[1] - 0.46).abs() < 1e-12);
        let Node::Split(l, r) = &t else { panic!() };
        let Node::Split(tall, short) = &**l else {
            panic!()
        };
        let z = z_of(tall);
        assert!(
            (z[0] + 0.5).abs() < 1e-12 && (z[1] - 0.5).abs() < 1e-12,
            "{z:?}"
        );
        assert_eq!(z_of(short), [-0.5, -0.3]);
        assert_eq!(**r, beam, "a cuboid is not a tower");
        // x and y are as they were
        let Node::Shape(lf) = &**tall else { panic!() };
        let Shape::Irregular(g) = &lf.shape else {
            panic!()
        };
        let c = g.corners();
        assert!(c
            .iter()
            .all(|p| (p[0] - 0.2).abs() < 1e-12 || (p[0] - 0.3).abs() < 1e-12));
        // done once: a second call changes nothing; a bad height changes nothing
        assert!(set_tall_heights(&mut t, -0.5, 0.5, 0.5).is_empty());
        assert!(set_tall_heights(&mut t, 0.5, -0.5, 0.5).is_empty());
        assert!(set_tall_heights(&mut t, f64::NAN, 0.5, 0.5).is_empty());
    }

    #[test]
    fn a_tower_is_found_and_placed_along_the_bridge() {
        // block(z0, z1) spans x 0.2..0.3
        let mut t = Node::split(block(-0.42, 0.46), block(-0.5, -0.3));
        let towers = tall_leaves(&t, -0.5, 0.5, 0.5);
        assert_eq!(towers.len(), 1, "the short block is no tower");
        assert_eq!(towers[0].path, "/0");
        assert!((towers[0].x[0] - 0.2).abs() < 1e-12 && (towers[0].x[1] - 0.3).abs() < 1e-12);
        let from = set_leaf_x(&mut t, "/0", [0.5, 0.58]).expect("placed");
        assert!((from[0] - 0.2).abs() < 1e-12 && (from[1] - 0.3).abs() < 1e-12);
        let Node::Split(l, r) = &t else { panic!() };
        let Node::Shape(lf) = &**l else { panic!() };
        let Shape::Irregular(g) = &lf.shape else {
            panic!()
        };
        for p in g.corners() {
            // along the bridge onto the new faces, its height and width as they were
            assert!(
                (p[0] - 0.5).abs() < 1e-12 || (p[0] - 0.58).abs() < 1e-12,
                "{p:?}"
            );
            assert!(
                (p[2] + 0.42).abs() < 1e-12 || (p[2] - 0.46).abs() < 1e-12,
                "{p:?}"
            );
        }
        assert_eq!(z_of(r), [-0.5, -0.3]);
        // falling faces, no leaf, a cuboid: refused, nothing changed
        let before = t.clone();
        let e = set_leaf_x(&mut t, "/0", [0.6, 0.5]).expect_err("refused");
        assert!(
            e.to_string().contains("/0") && e.to_string().contains("rise"),
            "{e}"
        );
        assert!(set_leaf_x(&mut t, "/2", [0.5, 0.6]).is_err());
        let mut beam = Node::shape(Shape::Cuboid(Cuboid {
            a: [0.0, 0.0, -0.45],
            b: [0.0, 0.0, 0.4],
            w: 0.1,
            h: 0.1,
        }));
        assert!(set_leaf_x(&mut beam, "/", [0.5, 0.6]).is_err());
        assert_eq!(t, before);
    }
}
