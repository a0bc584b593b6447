//! A translate-1D row given a new copy count and step, its original stretched along
//! the row to the new step ([`set_row`]), and the deck's panel row found in a tree
//! ([`deck_row`]).

use crate::node::{norm, Node, Shape, SimilarParams};
use crate::{path, Affine, Result, TreeError};

/// Every similar node of the tree in pre-order (a similar node before its child, a
/// split's left child first), with its path, child and parameters.
fn each_similar(root: &Node, f: &mut impl FnMut(&str, &Node, &SimilarParams)) {
    fn go(n: &Node, at: &str, f: &mut impl FnMut(&str, &Node, &SimilarParams)) {
        match n {
            Node::Split(l, r) => {
                go(l, &path::child(at, "0"), f);
                go(r, &path::child(at, "1"), f);
            }
            Node::Similar(child, sp) => {
                f(at, child, sp);
                go(child, &path::child(at, "s"), f);
            }
            Node::Shape(_) => {}
        }
    }
    go(root, path::ROOT, f);
}

/// Whether a direction lies within 0.2 rad of the box's length axis (`±x`).
fn along_length(d: [f64; 3]) -> bool {
    let len = norm(d);
    len > 0.0 && d[0].abs() / len >= 0.2f64.cos()
}

/// The deck's panel row: the first translate-1D in pre-order (a similar node's
/// parameters before its child, a split's left child first) whose direction is
/// within 0.2 rad of the box's length axis (DESIGN.md: the panel row of the
/// symmetric half). `None` when the tree has none.
pub fn deck_row(root: &Node) -> Option<String> {
    let mut found = None;
    each_similar(root, &mut |at, _, sp| {
        if let SimilarParams::Translate1D { dir, .. } = sp {
            if found.is_none() && along_length(*dir) {
                found = Some(at.to_string());
            }
        }
    });
    found
}

/// What [`set_row`] changed.
#[derive(Debug, Clone, PartialEq)]
pub struct RowChange {
    /// The row's tree path.
    pub path: String,
    /// Copy count before and after.
    pub count: [u32; 2],
    /// Step before and after (local units).
    pub distance: [f64; 2],
}

/// The node at `at`, after checking that `count` copies `step` apart can be set on
/// it (`what`: "row" or "fan", for the message).
fn node_for_copies<'a>(
    root: &'a mut Node,
    at: &str,
    count: u32,
    step: f64,
    what: &str,
) -> Result<&'a mut Node> {
    if count == 0 || !(step.is_finite() && step > 0.0) {
        return Err(TreeError::invalid(
            at,
            format!("a {what} needs at least 1 copy and a positive step, got {count} and {step}"),
        ));
    }
    root.at_mut(at)
        .ok_or_else(|| TreeError::invalid(at, "no node at this path"))
}

/// The translate-1D at `at` — its child, count, step and direction — after checking
/// that `count` copies `step` apart can be set on it ([`node_for_copies`]).
#[allow(clippy::type_complexity)]
fn translate_1d<'a>(
    root: &'a mut Node,
    at: &str,
    count: u32,
    step: f64,
) -> Result<(&'a mut Node, &'a mut u32, &'a mut f64, &'a mut [f64; 3])> {
    let node = node_for_copies(root, at, count, step, "row")?;
    let Node::Similar(
        child,
        SimilarParams::Translate1D {
            count: c,
            distance: d,
            dir,
        },
    ) = node
    else {
        return Err(TreeError::invalid(at, "not a translate-1D node"));
    };
    Ok((child.as_mut(), c, d, dir))
}

/// Gives the translate-1D at `path` `count` copies `distance` apart, and stretches
/// its original along the row by `distance / old distance` from where the original
/// starts along it (the least of its members' endpoints along the direction), so
/// that each copy fills the new step as it filled the old: a member's endpoints move,
/// its section (a cuboid's width and height, a cylinder's radius) stays; an irregular
/// shape's placement gains the stretch; nested steps and reflection planes move
/// with it. Errors when `path` names no translate-1D, or on a count of 0 or a step
/// that is not positive and finite.
pub fn set_row(root: &mut Node, at: &str, count: u32, distance: f64) -> Result<RowChange> {
    let (child, c, d, dir) = translate_1d(root, at, count, distance)?;
    let len = norm(*dir);
    if !(len > 0.0 && *d > 0.0) {
        return Err(TreeError::invalid(
            at,
            "the row has no direction or step to stretch",
        ));
    }
    let u = [dir[0] / len, dir[1] / len, dir[2] / len];
    let s = distance / *d;
    let start = lowest_along(child, u).unwrap_or(0.0);
    // x ↦ x + (s − 1)·((x − start·u)·u)·u
    let mut linear = [[0.0; 3]; 3];
    for (r, row) in linear.iter_mut().enumerate() {
        for (k, x) in row.iter_mut().enumerate() {
            *x = f64::from(u8::from(r == k)) + (s - 1.0) * u[r] * u[k];
        }
    }
    let translation = [0, 1, 2].map(|r| -(s - 1.0) * start * u[r]);
    let m = Affine {
        linear,
        translation,
    };
    stretch(child, &m, u, s);
    let change = RowChange {
        path: at.to_string(),
        count: [*c, count],
        distance: [*d, distance],
    };
    *c = count;
    *d = distance;
    Ok(change)
}

/// What [`set_row_segment`] changed: the row's member, `[a(3), b(3), w, h]` before
/// and after.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentChange {
    /// The member's tree path (the row's child).
    pub path: String,
    /// The cuboid before and after.
    pub cuboid: [[f64; 8]; 2],
}

/// The translate-1D at `at`, its member a single cuboid (a box girder's segment), made
/// the segment the row's step implies: from where the member starts along the row
/// (the least of its endpoints along the direction) one step along it (along `x`: a
/// deck's row, [`deck_row`], runs along the box), level,
/// centred across on `y` and up on `z` and `y[1] − y[0]` wide and `z[1] − z[0]`
/// deep. `Ok(None)` when the member is not a cuboid; an error when `at` names no
/// translate-1D or the row has no direction or step, or the section is empty.
pub fn set_row_segment(
    root: &mut Node,
    at: &str,
    y: [f64; 2],
    z: [f64; 2],
) -> Result<Option<SegmentChange>> {
    if !(y.iter().chain(&z).all(|v| v.is_finite()) && y[1] > y[0] && z[1] > z[0]) {
        return Err(TreeError::invalid(
            at,
            format!(
                "a segment needs a section of positive width and depth, got y {y:?} and z {z:?}"
            ),
        ));
    }
    let Some(Node::Similar(child, SimilarParams::Translate1D { distance, dir, .. })) =
        root.at_mut(at)
    else {
        return Err(TreeError::invalid(at, "not a translate-1D node"));
    };
    let len = norm(*dir);
    if !(len > 0.0 && distance.is_finite() && *distance > 0.0) {
        return Err(TreeError::invalid(at, "the row has no direction or step"));
    }
    let Node::Shape(leaf) = child.as_mut() else {
        return Ok(None);
    };
    let Shape::Cuboid(c) = &mut leaf.shape else {
        return Ok(None);
    };
    let u = [dir[0] / len, dir[1] / len, dir[2] / len];
    let dot = |p: [f64; 3]| p[0] * u[0] + p[1] * u[1] + p[2] * u[2];
    let start = dot(c.a).min(dot(c.b));
    let before = c.to_vec8();
    let (yc, zc) = (0.5 * (y[0] + y[1]), 0.5 * (z[0] + z[1]));
    // a deck's row runs along x (tree::deck_row): the endpoints at `t` along it, on
    // the section's centre line
    let on = |t: f64| [t * u[0], yc, zc];
    c.a = on(start);
    c.b = on(start + *distance);
    c.w = y[1] - y[0];
    c.h = z[1] - z[0];
    Ok(Some(SegmentChange {
        path: path::child(at, "s"),
        cuboid: [before, c.to_vec8()],
    }))
}

/// The least projection on `u` of the endpoints (an irregular's placed box corners)
/// of the subtree's members, each similar node's copies included only as its
/// original.
fn lowest_along(n: &Node, u: [f64; 3]) -> Option<f64> {
    let dot = |p: [f64; 3]| p[0] * u[0] + p[1] * u[1] + p[2] * u[2];
    match n {
        Node::Split(l, r) => match (lowest_along(l, u), lowest_along(r, u)) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        },
        Node::Similar(ch, _) => lowest_along(ch, u),
        Node::Shape(leaf) => match &leaf.shape {
            Shape::Cuboid(c) => Some(dot(c.a).min(dot(c.b))),
            Shape::Cylinder(c) => Some(dot(c.a).min(dot(c.b))),
            Shape::Irregular(g) => g.corners().into_iter().map(dot).min_by(f64::total_cmp),
        },
    }
}

fn stretch(n: &mut Node, m: &Affine, u: [f64; 3], s: f64) {
    let scaled = |v: [f64; 3]| {
        let along = (s - 1.0) * (v[0] * u[0] + v[1] * u[1] + v[2] * u[2]);
        [
            v[0] + along * u[0],
            v[1] + along * u[1],
            v[2] + along * u[2],
        ]
    };
    let step = |dist: &mut f64, dir: &mut [f64; 3]| {
        let len = norm(*dir);
        if len > 0.0 {
            let v = scaled([0, 1, 2].map(|k| *dist * dir[k] / len));
            let l = norm(v);
            if l > 0.0 {
                *dist = l;
                *dir = v.map(|x| x / l);
            }
        }
    };
    match n {
        Node::Split(l, r) => {
            stretch(l, m, u, s);
            stretch(r, m, u, s);
        }
        Node::Similar(ch, sp) => {
            match sp {
                SimilarParams::Translate1D { distance, dir, .. } => step(distance, dir),
                SimilarParams::Translate2D {
                    d1, d2, dir1, dir2, ..
                } => {
                    step(d1, dir1);
                    step(d2, dir2);
                }
                SimilarParams::Reflect { offset, normal } => {
                    // the plane n·x = o: its normal by the inverse transpose, one of
                    // its points by the map
                    let len = norm(*normal);
                    if len > 0.0 {
                        let n0 = normal.map(|x| x / len);
                        let p0 = m.apply(n0.map(|x| x * *offset));
                        let along = (1.0 / s - 1.0) * (n0[0] * u[0] + n0[1] * u[1] + n0[2] * u[2]);
                        let n1 = [0, 1, 2].map(|k| n0[k] + along * u[k]);
                        let l1 = norm(n1);
                        if l1 > 0.0 {
                            let n1 = n1.map(|x| x / l1);
                            *offset = n1[0] * p0[0] + n1[1] * p0[1] + n1[2] * p0[2];
                            *normal = n1;
                        }
                    }
                }
            }
            stretch(ch, m, u, s);
        }
        Node::Shape(leaf) => match &mut leaf.shape {
            Shape::Cuboid(c) => {
                c.a = m.apply(c.a);
                c.b = m.apply(c.b);
            }
            Shape::Cylinder(c) => {
                c.a = m.apply(c.a);
                c.b = m.apply(c.b);
            }
            Shape::Irregular(g) => g.placement = m.compose(&g.placement),
        },
    }
}

/// A translate-2D both of whose endpoints step along the box's length: a suspension
/// bridge's hangers or main-cable segments (DESIGN.md), found by [`deck_fans`].
#[derive(Debug, Clone, PartialEq)]
pub struct DeckFan {
    /// The node's tree path.
    pub path: String,
    /// Its copy count.
    pub count: u32,
    /// How far along the length its original reaches: the greatest `x` of its
    /// members' endpoints (an irregular's placed box corners), local units.
    pub first_x: f64,
}

/// The translate-2D nodes, in pre-order, whose two directions are both within 0.2 rad
/// of the box's length axis (hangers and main-cable segments; a cable-stayed fan's
/// tower anchors move up its tower, so it is not one), with copies that move along
/// `+x`.
pub fn deck_fans(root: &Node) -> Vec<DeckFan> {
    let mut out = Vec::new();
    each_similar(root, &mut |at, child, sp| {
        if let SimilarParams::Translate2D {
            count,
            d1,
            d2,
            dir1,
            dir2,
            ..
        } = sp
        {
            if along_length(*dir1)
                && along_length(*dir2)
                && d1 * dir1[0] > 0.0
                && d2 * dir2[0] > 0.0
            {
                if let Some(x) = lowest_along(child, [-1.0, 0.0, 0.0]) {
                    out.push(DeckFan {
                        path: at.to_string(),
                        count: *count,
                        first_x: -x,
                    });
                }
            }
        }
    });
    out
}

/// What [`set_fan_step`] changed.
#[derive(Debug, Clone, PartialEq)]
pub struct FanChange {
    /// The node's tree path.
    pub path: String,
    /// Copy count before and after.
    pub count: [u32; 2],
    /// The two endpoints' steps (`d1`, `d2`) before and after, local units.
    pub steps: [[f64; 2]; 2],
}

/// Gives the translate-2D at `path` `count` copies whose two endpoints each advance
/// `step` along the box's length per copy: `d_k` scaled by `s_k = step / (d_k · |u_k.x|)`
/// (`u_k` the unit direction), its sag by `s_k²`, so that each endpoint keeps the
/// curve it was decoded on, sampled at the new step (as [`crate::clamp_to_box`]
/// draws a fan together). The original is not moved. Errors when `path` names no
/// translate-2D, a direction has no part along the length, or on a count of 0 or a
/// step that is not positive and finite.
pub fn set_fan_step(root: &mut Node, at: &str, count: u32, step: f64) -> Result<FanChange> {
    let node = node_for_copies(root, at, count, step, "fan")?;
    let Node::Similar(
        _,
        SimilarParams::Translate2D {
            count: c,
            d1,
            d2,
            dir1,
            dir2,
            sag,
        },
    ) = node
    else {
        return Err(TreeError::invalid(at, "not a translate-2D node"));
    };
    let scale = |d: f64, dir: [f64; 3]| -> Option<f64> {
        let len = norm(dir);
        let along = d * dir[0].abs() / len.max(f64::MIN_POSITIVE);
        (len > 0.0 && along.is_finite() && along > 0.0).then(|| step / along)
    };
    let (Some(s1), Some(s2)) = (scale(*d1, *dir1), scale(*d2, *dir2)) else {
        return Err(TreeError::invalid(
            at,
            "an endpoint of the fan does not step along the box's length",
        ));
    };
    let change = FanChange {
        path: at.to_string(),
        count: [*c, count],
        steps: [[*d1, *d2], [*d1 * s1, *d2 * s2]],
    };
    *c = count;
    *d1 *= s1;
    *d2 *= s2;
    sag[0] *= s1 * s1;
    sag[1] *= s2 * s2;
    Ok(change)
}

/// A cable-stayed fan of the tree ([`cable_fans`]): a translate-2D whose one endpoint
/// (the deck anchor) steps along the box's length and whose other (the tower
/// anchor) does not, over a member leaf. Local units.
#[derive(Debug, Clone, PartialEq)]
pub struct CableFan {
    /// The node's tree path.
    pub path: String,
    /// Its copy count.
    pub count: u32,
    /// The tower anchors' `x` (the first copy's).
    pub tower_x: f64,
    /// The first and last copies' tower anchor heights.
    pub tower_z: [f64; 2],
    /// The first and last copies' deck anchor `x`.
    pub deck_x: [f64; 2],
    /// The first deck anchor's height.
    pub deck_z: f64,
    /// The first deck anchor's `y`.
    pub deck_y: f64,
    /// The first tower anchor's `y`.
    pub tower_y: f64,
}

/// Which endpoint of a fan's leaf steps along the length: `Some(true)` for the
/// second (`b`, moved by `d2`), `Some(false)` for the first; `None` when neither or
/// both do, or the child is not a member.
fn deck_end(child: &Node, dir1: [f64; 3], dir2: [f64; 3]) -> Option<bool> {
    let Node::Shape(leaf) = child else {
        return None;
    };
    if matches!(leaf.shape, Shape::Irregular(_)) {
        return None;
    }
    match (along_length(dir1), along_length(dir2)) {
        (false, true) => Some(true),
        (true, false) => Some(false),
        _ => None,
    }
}

/// The cable-stayed fans of the tree, in pre-order: translate-2D nodes over a member
/// (cylinder or cuboid) one of whose endpoints steps within 0.2 rad of the box's
/// length and the other not (a suspension bridge's hangers step along it at both
/// ends: [`deck_fans`]).
pub fn cable_fans(root: &Node) -> Vec<CableFan> {
    let mut out = Vec::new();
    each_similar(root, &mut |at, child, sp| {
        let SimilarParams::Translate2D {
            count,
            d1,
            d2,
            dir1,
            dir2,
            sag,
        } = sp
        else {
            return;
        };
        let (Some(b_is_deck), Node::Shape(leaf)) = (deck_end(child, *dir1, *dir2), child) else {
            return;
        };
        let (a, b) = leaf.shape.endpoints();
        let (tower, deck) = if b_is_deck { (a, b) } else { (b, a) };
        let (dt, ut, st, dd, ud) = if b_is_deck {
            (*d1, *dir1, sag[0], *d2, *dir2)
        } else {
            (*d2, *dir2, sag[1], *d1, *dir1)
        };
        let last = f64::from(count.saturating_sub(1));
        let (lt, ld) = (
            norm(ut).max(f64::MIN_POSITIVE),
            norm(ud).max(f64::MIN_POSITIVE),
        );
        out.push(CableFan {
            path: at.to_string(),
            count: *count,
            tower_x: tower[0],
            tower_z: [
                tower[2],
                tower[2] + last * dt * ut[2] / lt + last * last * st,
            ],
            deck_x: [deck[0], deck[0] + last * dd * ud[0] / ld],
            deck_z: deck[2],
            deck_y: deck[1],
            tower_y: tower[1],
        });
    });
    out
}

/// A cable fan's parts ([`cable_fans`]): its translate-2D's numbers, its member and
/// whether the member's `b` is the deck end.
struct FanParts<'a> {
    leaf: &'a mut crate::node::Leaf,
    count: &'a mut u32,
    d1: &'a mut f64,
    d2: &'a mut f64,
    dir1: &'a mut [f64; 3],
    dir2: &'a mut [f64; 3],
    sag: &'a mut [f64; 2],
    b_is_deck: bool,
}

/// The parts of the cable fan at `at` in `root` ([`fan_parts`]); an error naming `at`
/// when no node is there.
fn fan_at<'a>(root: &'a mut Node, at: &str) -> Result<FanParts<'a>> {
    let node = root
        .at_mut(at)
        .ok_or_else(|| TreeError::invalid(at, "no node at this path"))?;
    fan_parts(node, at)
}

/// A fan's member's tower and deck endpoints (`b_is_deck`: [`FanParts::b_is_deck`]).
fn tower_and_deck(leaf: &mut crate::node::Leaf, b_is_deck: bool) -> (&mut [f64; 3], &mut [f64; 3]) {
    let (a, b) = match &mut leaf.shape {
        Shape::Cylinder(m) => (&mut m.a, &mut m.b),
        Shape::Cuboid(m) => (&mut m.a, &mut m.b),
        Shape::Irregular(_) => unreachable!("deck_end refuses irregular leaves"),
    };
    if b_is_deck {
        (a, b)
    } else {
        (b, a)
    }
}

/// The parts of the cable fan `node` (at `at`); an error naming `at` when it is none.
fn fan_parts<'a>(node: &'a mut Node, at: &str) -> Result<FanParts<'a>> {
    let Node::Similar(
        child,
        SimilarParams::Translate2D {
            count,
            d1,
            d2,
            dir1,
            dir2,
            sag,
        },
    ) = node
    else {
        return Err(TreeError::invalid(at, "not a translate-2D node"));
    };
    let Some(b_is_deck) = deck_end(child, *dir1, *dir2) else {
        return Err(TreeError::invalid(
            at,
            "not a cable fan: no endpoint, or both, step along the box's length",
        ));
    };
    let Node::Shape(leaf) = child.as_mut() else {
        return Err(TreeError::invalid(at, "a fan over no member"));
    };
    Ok(FanParts {
        leaf,
        count,
        d1,
        d2,
        dir1,
        dir2,
        sag,
        b_is_deck,
    })
}

/// Gives the cable fan at `path` ([`cable_fans`]) `count` copies whose deck anchors
/// start at `first_x` and advance `step` (positive, away from where they advanced
/// before) along the box's length: the leaf's deck endpoint moved along `x` to
/// `first_x`, the deck step scaled to advance `step` (its sag by the square), and
/// the tower step scaled by `(old count − 1) / (count − 1)` (its sag by the square)
/// so that the first and last tower anchors stay. Errors when `path` names no cable
/// fan, or on a count of 0, a step that is not positive and finite or a `first_x`
/// that is not finite.
pub fn set_cable_fan(
    root: &mut Node,
    at: &str,
    count: u32,
    first_x: f64,
    step: f64,
) -> Result<FanChange> {
    if !first_x.is_finite() {
        return Err(TreeError::invalid(
            at,
            format!("a fan needs a finite start, got {first_x}"),
        ));
    }
    let FanParts {
        leaf,
        count: c,
        d1,
        d2,
        dir1,
        dir2,
        sag,
        b_is_deck,
    } = fan_parts(node_for_copies(root, at, count, step, "fan")?, at)?;
    let (dd, ud, k_deck) = if b_is_deck {
        (*d2, *dir2, 1)
    } else {
        (*d1, *dir1, 0)
    };
    let along = dd * ud[0].abs() / norm(ud);
    if !(along.is_finite() && along > 0.0) {
        return Err(TreeError::invalid(
            at,
            "the fan's deck anchors do not advance",
        ));
    }
    let s_deck = step / along;
    let s_tower = if count > 1 && *c > 1 {
        f64::from(*c - 1) / f64::from(count - 1)
    } else {
        1.0
    };
    let (before, old_count) = ([*d1, *d2], *c);
    tower_and_deck(leaf, b_is_deck).1[0] = first_x;
    let (s1, s2) = if k_deck == 1 {
        (s_tower, s_deck)
    } else {
        (s_deck, s_tower)
    };
    *c = count;
    *d1 *= s1;
    *d2 *= s2;
    sag[0] *= s1 * s1;
    sag[1] *= s2 * s2;
    Ok(FanChange {
        path: at.to_string(),
        count: [old_count, count],
        steps: [before, [*d1, *d2]],
    })
}

/// Gives the cable fan at `path` ([`cable_fans`]) its tower anchors at `tower_x`,
/// the first copy's (nearest the tower) at height `tower_z[0]` and the last's at
/// `tower_z[1]`, evenly between (the tower step set straight up, its sag 0), and its
/// deck anchors at height `deck_z`; the deck anchors' `x` and `y`, the count and the
/// deck step stay. Errors when `path` names no cable fan, a number is not finite, the
/// last tower anchor is below the first or a tower anchor not above `deck_z`.
pub fn set_fan_anchors(
    root: &mut Node,
    at: &str,
    tower_x: f64,
    tower_z: [f64; 2],
    deck_z: f64,
) -> Result<FanChange> {
    if !([tower_x, tower_z[0], tower_z[1], deck_z]
        .iter()
        .all(|v| v.is_finite())
        && tower_z[1] >= tower_z[0]
        && tower_z[0] > deck_z)
    {
        return Err(TreeError::invalid(
            at,
            format!(
                "a fan's anchors need finite numbers, the tower's rising from the first to the last, above the deck's: got tower x {tower_x}, heights {tower_z:?}, deck {deck_z}"
            ),
        ));
    }
    let FanParts {
        leaf,
        count,
        d1,
        d2,
        dir1,
        dir2,
        sag,
        b_is_deck,
    } = fan_at(root, at)?;
    let before = [*d1, *d2];
    let (tower, deck) = tower_and_deck(leaf, b_is_deck);
    tower[0] = tower_x;
    tower[2] = tower_z[0];
    deck[2] = deck_z;
    let rise = if *count > 1 {
        (tower_z[1] - tower_z[0]) / f64::from(*count - 1)
    } else {
        0.0
    };
    if b_is_deck {
        (*d1, *dir1, sag[0]) = (rise, [0.0, 0.0, 1.0], 0.0);
    } else {
        (*d2, *dir2, sag[1]) = (rise, [0.0, 0.0, 1.0], 0.0);
    }
    Ok(FanChange {
        path: at.to_string(),
        count: [*count, *count],
        steps: [before, [*d1, *d2]],
    })
}

/// Lays the stays of the cable fan at `path` ([`cable_fans`]) in the plane across
/// the bridge that meets the deck at `deck_y` and the tower at `tower_y`
/// (as recon reads it from the cloud): a fan of the middle (`centre`) gets
/// them as they are; a fan of the sides, mirrored about the middle, keeps the side
/// its deck anchors are on and gets their distances from the middle. The steps
/// between its copies lose their part across the bridge (each copy advances along
/// and up as far as before), so every stay lies in the plane. Errors when `path`
/// names no cable fan, or an offset is not finite (or, for the sides, negative).
pub fn set_fan_plane(
    root: &mut Node,
    at: &str,
    deck_y: f64,
    tower_y: f64,
    centre: bool,
) -> Result<FanChange> {
    if !(deck_y.is_finite() && tower_y.is_finite() && (centre || deck_y.min(tower_y) >= 0.0)) {
        return Err(TreeError::invalid(
            at,
            format!(
                "a fan's plane needs finite offsets (the sides' not negative), got deck {deck_y}, tower {tower_y}"
            ),
        ));
    }
    let FanParts {
        leaf,
        count,
        d1,
        d2,
        dir1,
        dir2,
        b_is_deck,
        ..
    } = fan_at(root, at)?;
    let before = [*d1, *d2];
    let (tower, deck) = tower_and_deck(leaf, b_is_deck);
    let side = if deck[1] < 0.0 { -1.0 } else { 1.0 };
    let (dy, ty) = if centre {
        (deck_y, tower_y)
    } else {
        (side * deck_y, side * tower_y)
    };
    deck[1] = dy;
    tower[1] = ty;
    for (d, u) in [(&mut *d1, &mut *dir1), (&mut *d2, &mut *dir2)] {
        let (full, flat) = (norm(*u), u[0].hypot(u[2]));
        if flat > 0.0 && full > 0.0 {
            *d *= flat / full;
            *u = [u[0] / flat, 0.0, u[2] / flat];
        }
    }
    Ok(FanChange {
        path: at.to_string(),
        count: [*count, *count],
        steps: [before, [*d1, *d2]],
    })
}

/// Whether the node at `at` lies in the subtree at `of` (below it).
fn within(at: &str, of: &str) -> bool {
    of == path::ROOT || at.strip_prefix(of).is_some_and(|r| r.starts_with('/'))
}

/// A row of piers found by [`pier_rows`].
#[derive(Debug, Clone, PartialEq)]
pub struct PierRowAt {
    /// The row's tree path.
    pub path: String,
    /// Its copy count and step (local units).
    pub count: u32,
    pub distance: f64,
    /// Its original's centre along `x` (the middle of its members' endpoints'
    /// least and greatest `x`) and the lowest of its members' endpoints' `z`.
    pub centre_x: f64,
    pub lowest_z: f64,
}

/// The least and greatest projections on `u` of a subtree's members' endpoints,
/// each similar node's copies included only as its original.
fn extent_along(n: &Node, u: [f64; 3]) -> Option<[f64; 2]> {
    let lo = lowest_along(n, u)?;
    let hi = -lowest_along(n, u.map(|x| -x))?;
    Some([lo, hi])
}

/// Whether every leaf of a subtree is a cuboid.
fn blocks_only(n: &Node) -> bool {
    match n {
        Node::Split(l, r) => blocks_only(l) && blocks_only(r),
        Node::Similar(ch, _) => blocks_only(ch),
        Node::Shape(leaf) => matches!(leaf.shape, Shape::Cuboid(_)),
    }
}

/// The translate-1D rows of blocks (every leaf a cuboid) along the box's length
/// (within 0.2 rad of `±x`) other than the deck's panel row ([`deck_row`]) and not
/// within another such row (of any members), in pre-order: a bridge's auxiliary
/// piers (DESIGN.md; on the synthetic families the only such rows; a decoded row of
/// cables along the bridge is not one).
pub fn pier_rows(root: &Node) -> Vec<PierRowAt> {
    let deck = deck_row(root);
    let mut inside: Vec<String> = Vec::new();
    let mut out = Vec::new();
    each_similar(root, &mut |at, child, sp| {
        let SimilarParams::Translate1D {
            count,
            distance,
            dir,
        } = sp
        else {
            return;
        };
        if !along_length(*dir) || inside.iter().any(|p| within(at, p)) {
            return;
        }
        inside.push(at.to_string());
        if deck.as_deref() == Some(at) || !blocks_only(child) {
            return;
        }
        let (Some(x), Some(z)) = (
            extent_along(child, [1.0, 0.0, 0.0]),
            lowest_along(child, [0.0, 0.0, 1.0]),
        ) else {
            return;
        };
        out.push(PierRowAt {
            path: at.to_string(),
            count: *count,
            distance: *distance,
            centre_x: 0.5 * (x[0] + x[1]),
            lowest_z: z,
        });
    });
    out
}

/// Gives the row at `path` ([`pier_rows`]) `count` copies `distance` apart along
/// `±x`, its original moved along `x` so that its centre (as [`pier_rows`] reads
/// it) is at `centre_x`; the copies step away from the middle (`+x` for a centre
/// at `x >= 0`). Its members keep their lengths and sections. Errors when `path`
/// names no translate-1D, or on a count of 0, a step that is not positive and
/// finite or a centre that is not finite.
pub fn set_pier_row(
    root: &mut Node,
    at: &str,
    count: u32,
    centre_x: f64,
    distance: f64,
) -> Result<RowChange> {
    if !centre_x.is_finite() {
        return Err(TreeError::invalid(
            at,
            format!("a row's centre must be finite, got {centre_x}"),
        ));
    }
    let (child, c, d, dir) = translate_1d(root, at, count, distance)?;
    let Some(x) = extent_along(child, [1.0, 0.0, 0.0]) else {
        return Err(TreeError::invalid(at, "the row has no members"));
    };
    crate::fit::shift_subtree(child, [centre_x - 0.5 * (x[0] + x[1]), 0.0, 0.0]);
    let change = RowChange {
        path: at.to_string(),
        count: [*c, count],
        distance: [*d, distance],
    };
    *dir = [if centre_x < 0.0 { -1.0 } else { 1.0 }, 0.0, 0.0];
    *c = count;
    *d = distance;
    Ok(change)
}

/// The greatest `|y|` the deck's panel row's original ([`deck_row`]) reaches, its
/// members' sections included (cuboid corners, cylinder endpoints plus radius,
/// irregular boxes' corners): the deck's half width. `None` without a panel row.
pub fn deck_half_width(root: &Node) -> Option<f64> {
    fn reach(n: &Node) -> Option<f64> {
        match n {
            Node::Split(l, r) => match (reach(l), reach(r)) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            },
            Node::Similar(ch, _) => reach(ch),
            Node::Shape(leaf) => match &leaf.shape {
                Shape::Cuboid(c) => c
                    .corners()
                    .map(|k| k.iter().map(|p| p[1].abs()).fold(0.0, f64::max)),
                Shape::Cylinder(c) => Some(c.a[1].abs().max(c.b[1].abs()) + c.r),
                Shape::Irregular(g) => {
                    Some(g.corners().iter().map(|p| p[1].abs()).fold(0.0, f64::max))
                }
            },
        }
    }
    let at = deck_row(root)?;
    match root.at(&at)? {
        Node::Similar(child, _) => reach(child),
        _ => None,
    }
}

/// A row of auxiliary piers as the synthetic families build one (DESIGN.md), local
/// units: [`PierRowSpec::count`] copies [`PierRowSpec::step`] apart along `x`, away
/// from the middle, of a unit of two square columns (mirrored across `y = 0`) and the
/// cap across them under the deck.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PierRowSpec {
    pub count: u32,
    /// The first pier's centre along `x` (its sign picks the half) and the step.
    pub first_x: f64,
    pub step: f64,
    /// The columns' section (square) and their centres' `|y|`.
    pub size: f64,
    pub y: f64,
    /// The columns' foot, the cap's bottom and top (`bottom < cap[0] < cap[1]`).
    pub bottom_z: f64,
    pub cap: [f64; 2],
}

/// The row of [`PierRowSpec`] as a tree: `translate1d(split(reflect_y(column), cap))`.
/// Errors (naming `at`, where it is to go) on a count of 0, a step or size that is
/// not positive and finite, or heights out of order.
pub fn pier_row_node(spec: &PierRowSpec, at: &str) -> Result<Node> {
    let PierRowSpec {
        count,
        first_x: x,
        step,
        size,
        y,
        bottom_z,
        cap,
    } = *spec;
    let positive = |v: f64| v.is_finite() && v > 0.0;
    let ok = count > 0 && positive(step) && positive(size) && x.is_finite() && y.is_finite();
    if !ok {
        return Err(TreeError::invalid(
            at,
            format!("a row of piers needs copies, a positive step and size, got {count}, {step} and {size}"),
        ));
    }
    if !(bottom_z.is_finite() && bottom_z < cap[0] && cap[0] < cap[1] && cap[1].is_finite()) {
        return Err(TreeError::invalid(
            at,
            format!("a row of piers needs its foot under its cap, got {bottom_z} and {cap:?}"),
        ));
    }
    let column = bridgerecon_geom::Cuboid {
        a: [x, y.abs(), bottom_z],
        b: [x, y.abs(), cap[0]],
        w: size,
        h: size,
    };
    let reach = y.abs() + 0.5 * size;
    let cap_z = 0.5 * (cap[0] + cap[1]);
    let beam = bridgerecon_geom::Cuboid {
        a: [x, -reach, cap_z],
        b: [x, reach, cap_z],
        w: size,
        h: cap[1] - cap[0],
    };
    let unit = Node::split(
        Node::similar(
            Node::shape(column),
            SimilarParams::Reflect {
                offset: 0.0,
                normal: [0.0, 1.0, 0.0],
            },
        ),
        Node::shape(beam),
    );
    Ok(Node::similar(
        unit,
        SimilarParams::Translate1D {
            count,
            distance: step,
            dir: [if x < 0.0 { -1.0 } else { 1.0 }, 0.0, 0.0],
        },
    ))
}

/// Puts `node` before the node at `at`: that node becomes `split(node, it)`. Returns
/// the path of `node` (`at/0`). Errors when `at` names no node.
pub fn insert_before(root: &mut Node, at: &str, node: Node) -> Result<String> {
    let Some(slot) = root.at_mut(at) else {
        return Err(TreeError::invalid(at, "no node at this path"));
    };
    let old = slot.clone();
    *slot = Node::split(node, old);
    Ok(path::child(at, "0"))
}

/// Takes the node at `at`, a split's child, out of the tree: the split becomes its
/// other child. Returns the node taken. Errors when `at`'s parent is not a split.
pub fn remove_from_split(root: &mut Node, at: &str) -> Result<Node> {
    let (parent, side) = match at.rsplit_once('/') {
        Some((p, s)) if s == "0" || s == "1" => (if p.is_empty() { path::ROOT } else { p }, s),
        _ => return Err(TreeError::invalid(at, "not a split's child")),
    };
    let Some(slot) = root.at_mut(parent) else {
        return Err(TreeError::invalid(at, "no node at this path"));
    };
    let Node::Split(l, r) = slot else {
        return Err(TreeError::invalid(at, "not a split's child"));
    };
    let (taken, kept) = if side == "0" {
        ((**l).clone(), (**r).clone())
    } else {
        ((**r).clone(), (**l).clone())
    };
    *slot = kept;
    Ok(taken)
}

/// The cuboid leaves that no translation copies (reflections may), in pre-order,
/// with their paths and bounding boxes (their corners' least and greatest
/// coordinates): a bridge's single blocks — abutments, anchorages — among them.
pub fn single_cuboids(root: &Node) -> Vec<(String, [[f64; 3]; 2])> {
    fn go(n: &Node, at: &str, out: &mut Vec<(String, [[f64; 3]; 2])>) {
        match n {
            Node::Split(l, r) => {
                go(l, &path::child(at, "0"), out);
                go(r, &path::child(at, "1"), out);
            }
            Node::Similar(c, SimilarParams::Reflect { .. }) => go(c, &path::child(at, "s"), out),
            Node::Similar(..) => {}
            Node::Shape(leaf) => {
                if let Shape::Cuboid(c) = &leaf.shape {
                    if let Some(k) = c.corners() {
                        let lo =
                            [0, 1, 2].map(|i| k.iter().map(|p| p[i]).fold(f64::INFINITY, f64::min));
                        let hi = [0, 1, 2]
                            .map(|i| k.iter().map(|p| p[i]).fold(f64::NEG_INFINITY, f64::max));
                        out.push((at.to_string(), [lo, hi]));
                    }
                }
            }
        }
    }
    let mut out = Vec::new();
    go(root, path::ROOT, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{assemble, AssembleOptions, LocalFrame, TreeDoc};

    /// Half a deck: a row of 4 panels of 0.5 (a chord and a post each, mirrored
    /// across the deck), the whole mirrored about x = 0, and a tower.
    fn deck() -> Node {
        let json = r#"{"format": "bridgerecon-tree", "version": 1, "root":
          ["split",
            ["similar",
              ["similar",
                ["similar",
                  ["split",
                    ["shape", {"type": "cuboid", "a": [0.0, 0.2, -0.3], "b": [0.5, 0.2, -0.3], "w": 0.02, "h": 0.02}],
                    ["shape", {"type": "cuboid", "a": [0.5, 0.2, -0.3], "b": [0.5, 0.2, -0.1], "w": 0.02, "h": 0.02}]],
                  {"type": "reflect", "offset": 0.0, "normal": [0.0, 1.0, 0.0]}],
                {"type": "translate1d", "count": 4, "distance": 0.5, "dir": [1.0, 0.0, 0.0]}],
              {"type": "reflect", "offset": 0.0, "normal": [1.0, 0.0, 0.0]}],
            ["shape", {"type": "cylinder", "a": [1.0, 0.0, -0.5], "b": [1.0, 0.0, 0.5], "r": 0.05}]]}"#;
        TreeDoc::from_json_str(json).expect("tree").root
    }

    fn ends(root: &Node) -> Vec<([f64; 3], [f64; 3])> {
        let mut v: Vec<_> = assemble(root, &LocalFrame::IDENTITY, &AssembleOptions::exact())
            .expect("assemble")
            .iter()
            .filter_map(|c| match &c.local {
                Shape::Cuboid(q) => Some((q.a, q.b)),
                _ => None,
            })
            .collect();
        v.sort_by(|a, b| {
            (a.0[0], a.0[1], a.0[2])
                .partial_cmp(&(b.0[0], b.0[1], b.0[2]))
                .expect("finite")
        });
        v
    }

    /// The half deck of [`deck`] beside a row of 1 pier (a column mirrored across the
    /// deck and its cap, at x = 1.3 reaching the box's bottom), the whole mirrored
    /// about x = 0.
    fn deck_and_piers() -> Node {
        let json = r#"{"format": "bridgerecon-tree", "version": 1, "root":
          ["similar",
            ["split",
              ["similar",
                ["split",
                  ["shape", {"type": "cuboid", "a": [0.0, 0.2, -0.3], "b": [0.5, 0.2, -0.3], "w": 0.02, "h": 0.02}],
                  ["similar",
                    ["shape", {"type": "cuboid", "a": [0.1, 0.2, -0.3], "b": [0.2, 0.2, -0.3], "w": 0.01, "h": 0.01}],
                    {"type": "translate1d", "count": 2, "distance": 0.2, "dir": [1.0, 0.0, 0.0]}]],
                {"type": "translate1d", "count": 4, "distance": 0.5, "dir": [1.0, 0.0, 0.0]}],
              ["similar",
                ["split",
                  ["similar",
                    ["shape", {"type": "cuboid", "a": [1.3, 0.2, -0.5], "b": [1.3, 0.2, -0.32], "w": 0.04, "h": 0.04}],
                    {"type": "reflect", "offset": 0.0, "normal": [0.0, 1.0, 0.0]}],
                  ["shape", {"type": "cuboid", "a": [1.3, -0.22, -0.315], "b": [1.3, 0.22, -0.315], "w": 0.04, "h": 0.01}]],
                {"type": "translate1d", "count": 1, "distance": 0.3, "dir": [1.0, 0.0, 0.0]}]],
            {"type": "reflect", "offset": 0.0, "normal": [1.0, 0.0, 0.0]}]}"#;
        TreeDoc::from_json_str(json).expect("tree").root
    }

    #[test]
    fn a_girder_segment_is_made_one_step_long_level_and_of_the_section_given() {
        // a segment decoded 0.7 steps long, tilted, deep and off-centre, in a row of 6
        // stepping towards -x from x = 0.05
        let json = r#"{"format": "bridgerecon-tree", "version": 1, "root":
          ["split",
            ["similar",
              ["shape", {"type": "cuboid", "a": [0.05, 0.03, -0.2], "b": [-0.02, -0.01, -0.25], "w": 0.3, "h": 0.08}],
              {"type": "translate1d", "count": 6, "distance": 0.1, "dir": [-1.0, 0.0, 0.0]}],
            ["similar",
              ["split",
                ["shape", {"type": "cuboid", "a": [0.0, 0.0, 0.0], "b": [0.1, 0.0, 0.0], "w": 0.1, "h": 0.1}],
                ["shape", {"type": "cuboid", "a": [0.0, 0.1, 0.0], "b": [0.1, 0.1, 0.0], "w": 0.1, "h": 0.1}]],
              {"type": "translate1d", "count": 3, "distance": 0.1, "dir": [1.0, 0.0, 0.0]}]]}"#;
        let mut t = TreeDoc::from_json_str(json).expect("tree").root;
        let ch = set_row_segment(&mut t, "/0", [-0.12, 0.08], [-0.24, -0.22])
            .expect("set")
            .expect("a cuboid");
        assert_eq!(ch.path, "/0/s");
        assert_eq!(
            ch.cuboid[0],
            [0.05, 0.03, -0.2, -0.02, -0.01, -0.25, 0.3, 0.08]
        );
        // from x = 0.05 (its end farthest back along -x) one step along -x
        let want = [0.05, -0.02, -0.23, -0.05, -0.02, -0.23, 0.2, 0.02];
        for (g, w) in ch.cuboid[1].iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{:?}", ch.cuboid[1]);
        }
        let Some(Node::Shape(leaf)) = t.at("/0/s") else {
            panic!("a leaf")
        };
        let Shape::Cuboid(c) = &leaf.shape else {
            panic!("a cuboid")
        };
        assert_eq!(c.to_vec8(), ch.cuboid[1]);
        // a row of a split is not a segment; a split or a bad section is named
        assert_eq!(
            set_row_segment(&mut t, "/1", [-0.1, 0.1], [-0.2, -0.1]).expect("ok"),
            None
        );
        assert!(set_row_segment(&mut t, "/1/s", [-0.1, 0.1], [-0.2, -0.1]).is_err());
        assert!(set_row_segment(&mut t, "/0", [0.1, -0.1], [-0.2, -0.1]).is_err());
        assert!(set_row_segment(&mut t, "/0", [-0.1, 0.1], [f64::NAN, -0.1]).is_err());
    }

    #[test]
    fn the_single_cuboids_are_those_no_translation_copies() {
        let json = r#"{"format": "bridgerecon-tree", "version": 1, "root":
          ["split",
            ["similar",
              ["shape", {"type": "cuboid", "a": [0.0, 0.0, 0.0], "b": [0.5, 0.0, 0.0], "w": 0.1, "h": 0.1}],
              {"type": "translate1d", "count": 3, "distance": 0.5, "dir": [1.0, 0.0, 0.0]}],
            ["similar",
              ["shape", {"type": "cuboid", "a": [1.9, 0.05, -0.5], "b": [1.9, 0.05, -0.1], "w": 0.04, "h": 0.3}],
              {"type": "reflect", "offset": 0.0, "normal": [1.0, 0.0, 0.0]}]]}"#;
        let t = TreeDoc::from_json_str(json).expect("tree").root;
        let blocks = single_cuboids(&t);
        assert_eq!(blocks.len(), 1, "{blocks:?}");
        let (path, [lo, hi]) = &blocks[0];
        assert_eq!(path, "/1/s");
        // upright: its w along x, its h along y
        let want = ([1.88, -0.1, -0.5], [1.92, 0.2, -0.1]);
        for k in 0..3 {
            assert!(
                (lo[k] - want.0[k]).abs() < 1e-12 && (hi[k] - want.1[k]).abs() < 1e-12,
                "{lo:?} {hi:?}"
            );
        }
    }

    #[test]
    fn the_pier_rows_are_the_rows_along_the_bridge_beside_the_deck() {
        let t = deck_and_piers();
        // the deck row and the row within it are none
        let rows = pier_rows(&t);
        assert_eq!(rows.len(), 1, "{rows:?}");
        let r = &rows[0];
        assert_eq!((r.path.as_str(), r.count, r.distance), ("/s/1", 1, 0.3));
        assert!((r.centre_x - 1.3).abs() < 1e-12 && (r.lowest_z + 0.5).abs() < 1e-12);
        assert!(pier_rows(&deck()).is_empty());
    }

    /// The row of [`deck_and_piers`] built from its numbers is the same tree; taken
    /// out of the split and put back before the deck's half's other part, it is found
    /// where it went; a row of cables is no row of piers.
    #[test]
    fn a_row_of_piers_is_built_taken_out_and_put_in() {
        let t = deck_and_piers();
        let Some(Node::Similar(half, _)) = t.at("/") else {
            panic!("no half")
        };
        let Node::Split(_, row) = &**half else {
            panic!("no split")
        };
        let spec = PierRowSpec {
            count: 1,
            first_x: 1.3,
            step: 0.3,
            size: 0.04,
            y: 0.2,
            bottom_z: -0.5,
            cap: [-0.32, -0.31],
        };
        let built = pier_row_node(&spec, "/s/1").expect("row");
        // the cap reaches the columns' outer faces; the tree's also stands 0.02 past
        // them in the test tree, which this one does not: compare the rest
        let Node::Similar(unit, sp) = &built else {
            panic!("not a row")
        };
        let Node::Similar(orig_unit, orig_sp) = &**row else {
            panic!("not a row")
        };
        assert_eq!(sp, orig_sp);
        let (Node::Split(col, cap), Node::Split(orig_col, _)) = (&**unit, &**orig_unit) else {
            panic!("not a unit")
        };
        assert_eq!(col, orig_col);
        let Node::Shape(crate::Leaf {
            shape: Shape::Cuboid(c),
            ..
        }) = &**cap
        else {
            panic!("no cap")
        };
        assert_eq!(
            (c.a, c.b, c.w),
            ([1.3, -0.22, -0.315], [1.3, 0.22, -0.315], 0.04)
        );
        assert!((c.h - 0.01).abs() < 1e-12);
        // to the other half: the copies step along -x
        let left = pier_row_node(
            &PierRowSpec {
                first_x: -1.3,
                count: 2,
                ..spec
            },
            "/",
        )
        .expect("row");
        assert!(matches!(
            left,
            Node::Similar(_, SimilarParams::Translate1D { count: 2, dir, .. }) if dir == [-1.0, 0.0, 0.0]
        ));
        for bad in [
            PierRowSpec { count: 0, ..spec },
            PierRowSpec { step: 0.0, ..spec },
            PierRowSpec {
                size: f64::NAN,
                ..spec
            },
            PierRowSpec {
                cap: [-0.3, -0.32],
                ..spec
            },
            PierRowSpec {
                bottom_z: -0.31,
                ..spec
            },
        ] {
            let e = pier_row_node(&bad, "/s/1").expect_err("bad row");
            assert_eq!(e.path(), "/s/1", "{e}");
        }
        // out and back in
        let mut u = t.clone();
        let taken = remove_from_split(&mut u, "/s/1").expect("taken");
        assert_eq!(&taken, &**row);
        assert!(pier_rows(&u).is_empty());
        assert!(matches!(u.at("/s"), Some(Node::Similar(..))));
        // before an abutment beside the deck
        let block = Node::shape(bridgerecon_geom::Cuboid {
            a: [1.8, 0.0, -0.5],
            b: [1.8, 0.0, -0.3],
            w: 0.1,
            h: 0.5,
        });
        let mut v = Node::split(deck(), block.clone());
        let at = insert_before(&mut v, "/1", taken.clone()).expect("put in");
        assert_eq!(at, "/1/0");
        assert_eq!(v, Node::split(deck(), Node::split(taken, block)));
        assert_eq!(pier_rows(&v)[0].path, "/1/0");
        assert!(remove_from_split(&mut u, "/s/0/s").is_err());
        assert!(remove_from_split(&mut u, "/").is_err());
        assert!(insert_before(&mut u, "/1/1/1", built).is_err());
        // the deck's half width: its chord at y = 0.2, 0.02 wide
        assert!((deck_half_width(&t).expect("a deck") - 0.21).abs() < 1e-12);
        // cylinders along the bridge are cables, not piers
        let json = r#"{"format": "bridgerecon-tree", "version": 1, "root":
          ["similar",
            ["shape", {"type": "cylinder", "a": [1.3, 0.2, -0.5], "b": [1.3, 0.2, -0.32], "r": 0.01}],
            {"type": "translate1d", "count": 3, "distance": 0.3, "dir": [1.0, 0.0, 0.0]}]}"#;
        let cables = TreeDoc::from_json_str(json).expect("tree").root;
        assert!(pier_rows(&Node::split(deck(), cables)).is_empty());
    }

    #[test]
    fn a_pier_row_is_moved_to_its_first_pier_and_given_its_count_and_step() {
        let mut t = deck_and_piers();
        let ch = set_pier_row(&mut t, "/s/1", 2, 1.2, 0.4).expect("set");
        assert_eq!((ch.count, ch.distance), ([1, 2], [0.3, 0.4]));
        let piers: Vec<_> = ends(&t)
            .into_iter()
            .filter(|(a, b)| a[2] <= -0.3 && b[2] <= -0.3 && a[0] == b[0] && a[0].abs() > 1.0)
            .collect();
        // 2 piers each side, 2 columns and a cap each: 12 cuboids at |x| = 1.2, 1.6
        assert_eq!(piers.len(), 12, "{piers:?}");
        for (a, b) in &piers {
            let x = a[0].abs();
            assert!((x - 1.2).abs() < 1e-9 || (x - 1.6).abs() < 1e-9, "{a:?}");
            // the members keep their lengths
            let len = (b[1] - a[1]).abs() + (b[2] - a[2]).abs();
            assert!(
                (len - 0.18).abs() < 1e-9 || (len - 0.44).abs() < 1e-9,
                "{a:?} {b:?}"
            );
        }
        // on the half at x < 0 the copies step towards -x
        let mut u = deck_and_piers();
        let ch = set_pier_row(&mut u, "/s/1", 3, -1.0, 0.3).expect("set");
        assert_eq!(ch.count, [1, 3]);
        let Some(Node::Similar(_, SimilarParams::Translate1D { dir, .. })) = u.at_mut("/s/1")
        else {
            panic!()
        };
        assert_eq!(*dir, [-1.0, 0.0, 0.0]);
        // no translate-1D there, or bad numbers: an error, nothing changed
        let mut v = deck_and_piers();
        assert!(set_pier_row(&mut v, "/s/1/0", 2, 1.2, 0.4).is_err());
        assert!(set_pier_row(&mut v, "/s/1", 0, 1.2, 0.4).is_err());
        assert!(set_pier_row(&mut v, "/s/1", 2, f64::NAN, 0.4).is_err());
        assert!(set_pier_row(&mut v, "/s/1", 2, 1.2, -0.4).is_err());
        assert_eq!(v, deck_and_piers());
    }

    #[test]
    fn the_deck_row_is_the_first_row_along_the_bridge() {
        assert_eq!(deck_row(&deck()).as_deref(), Some("/0/s"));
        let tower = Node::shape(bridgerecon_geom::Cylinder {
            a: [0.0; 3],
            b: [0.0, 0.0, 1.0],
            r: 0.1,
        });
        assert_eq!(deck_row(&tower), None);
    }

    #[test]
    fn a_stretched_row_places_every_copy_at_the_new_step() {
        let mut t = deck();
        let ch = set_row(&mut t, "/0/s", 5, 0.4).expect("set");
        assert_eq!(ch.count, [4, 5]);
        assert_eq!(ch.distance, [0.5, 0.4]);
        let e = ends(&t);
        // 5 panels each side, 2 chords and 2 posts each: 40 cuboids
        assert_eq!(e.len(), 40);
        for (a, b) in &e {
            // chords 0.4 long from a panel node, posts at a node; sections kept
            let along = (b[0] - a[0]).abs();
            assert!((along - 0.4).abs() < 1e-9 || along < 1e-9, "{a:?} {b:?}");
            let k = a[0].abs().min(b[0].abs()) / 0.4;
            assert!((k - k.round()).abs() < 1e-9, "{a:?}");
            assert!(a[1].abs() == 0.2 && (a[2] + 0.3).abs() < 1e-12);
        }
        // the deck's far end stays at 2.0 (4 x 0.5 = 5 x 0.4); the tower stays
        let far = e
            .iter()
            .map(|(a, b)| a[0].max(b[0]))
            .fold(f64::MIN, f64::max);
        assert!((far - 2.0).abs() < 1e-9);
        let Node::Split(_, tower) = &t else { panic!() };
        let Node::Shape(l) = tower.as_ref() else {
            panic!()
        };
        assert!(matches!(&l.shape, Shape::Cylinder(c) if c.a[0] == 1.0));
    }

    #[test]
    fn a_row_that_is_not_there_or_a_bad_count_is_an_error() {
        let mut t = deck();
        assert!(set_row(&mut t, "/1", 3, 0.5).is_err());
        assert!(set_row(&mut t, "/0/s/s/s/s", 3, 0.5).is_err());
        assert!(set_row(&mut t, "/0/s", 0, 0.5).is_err());
        assert!(set_row(&mut t, "/0/s", 3, f64::NAN).is_err());
        assert_eq!(t, deck(), "nothing changed");
    }

    /// A hanger family (top endpoint on a rising, sagging curve; deck endpoint along
    /// the deck) beside a cable-stayed fan (tower anchors up the tower).
    fn hangers_and_fan() -> Node {
        let hangers = Node::similar(
            Node::shape(bridgerecon_geom::Cylinder {
                a: [0.1, 0.0, 0.3],
                b: [0.1, 0.0, -0.2],
                r: 0.01,
            }),
            SimilarParams::Translate2D {
                count: 5,
                d1: 0.12,
                d2: 0.11,
                dir1: [1.0, 0.0, 0.05],
                dir2: [1.0, 0.0, 0.0],
                sag: [0.001, 0.0],
            },
        );
        let fan = Node::similar(
            Node::shape(bridgerecon_geom::Cylinder {
                a: [2.0, 0.0, 0.4],
                b: [1.5, 0.0, -0.2],
                r: 0.01,
            }),
            SimilarParams::Translate2D {
                count: 9,
                d1: 0.02,
                d2: 0.1,
                dir1: [0.0, 0.0, 1.0],
                dir2: [-1.0, 0.0, 0.0],
                sag: [0.0, 0.0],
            },
        );
        Node::split(hangers, fan)
    }

    #[test]
    fn hangers_set_to_a_step_keep_their_curve() {
        let mut t = hangers_and_fan();
        let fans = deck_fans(&t);
        assert_eq!(fans.len(), 1, "the cable-stayed fan is not a deck fan");
        assert_eq!(fans[0].path, "/0");
        assert_eq!(fans[0].count, 5);
        assert!((fans[0].first_x - 0.1).abs() < 1e-12);
        let ch = set_fan_step(&mut t, "/0", 8, 0.1).expect("set");
        assert_eq!(ch.count, [5, 8]);
        let u1 = 1.0 / (1.0f64 + 0.05 * 0.05).sqrt();
        assert!((ch.steps[1][0] - 0.1 / u1).abs() < 1e-12 && (ch.steps[1][1] - 0.1).abs() < 1e-12);
        let cyl: Vec<_> = assemble(&t, &LocalFrame::IDENTITY, &AssembleOptions::exact())
            .expect("assemble")
            .into_iter()
            .filter_map(|c| match c.local {
                Shape::Cylinder(q) if q.b[2] == -0.2 && q.a[0] < 1.5 => Some(q),
                _ => None,
            })
            .collect();
        assert_eq!(cyl.len(), 8);
        for (i, c) in cyl.iter().enumerate() {
            let x = 0.1 + 0.1 * i as f64;
            // both endpoints at the new step along the deck
            assert!(
                (c.a[0] - x).abs() < 1e-12 && (c.b[0] - x).abs() < 1e-12,
                "{c:?}"
            );
            // the top on the curve it was decoded on: copy t of the old step at x
            let tt = (x - 0.1) / (0.12 * u1);
            let z = 0.3 + tt * 0.12 * 0.05 * u1 + tt * tt * 0.001;
            assert!((c.a[2] - z).abs() < 1e-12, "{i}: {} against {z}", c.a[2]);
        }
        // the fan beside it is unchanged
        assert_eq!(t.at("/1"), hangers_and_fan().at("/1"));
    }

    #[test]
    fn a_fans_anchors_move_and_its_deck_anchors_stay() {
        let mut t = hangers_and_fan();
        let before = cable_fans(&t);
        assert_eq!(before.len(), 1);
        set_fan_anchors(&mut t, "/1", 2.1, [0.3, 0.46], -0.25).expect("set");
        let fan = &cable_fans(&t)[0];
        assert_eq!(fan.count, 9);
        assert!((fan.tower_x - 2.1).abs() < 1e-12);
        assert!((fan.tower_z[0] - 0.3).abs() < 1e-12 && (fan.tower_z[1] - 0.46).abs() < 1e-12);
        assert!((fan.deck_z + 0.25).abs() < 1e-12);
        assert_eq!(fan.deck_x, before[0].deck_x);
        let cyl: Vec<_> = assemble(&t, &LocalFrame::IDENTITY, &AssembleOptions::exact())
            .expect("assemble")
            .into_iter()
            .filter_map(|c| match c.local {
                Shape::Cylinder(q) if q.a[0] > 2.0 => Some(q),
                _ => None,
            })
            .collect();
        assert_eq!(cyl.len(), 9);
        for (i, c) in cyl.iter().enumerate() {
            // every tower anchor on the tower at its height, every deck anchor in place
            let z = 0.3 + 0.02 * i as f64;
            assert!(
                (c.a[0] - 2.1).abs() < 1e-12 && (c.a[2] - z).abs() < 1e-12,
                "{c:?}"
            );
            assert!((c.b[0] - (1.5 - 0.1 * i as f64)).abs() < 1e-12 && c.b[2] == -0.25);
        }
        // the hangers are no cable fan; anchors falling or below the deck are refused
        let mut u = hangers_and_fan();
        assert!(set_fan_anchors(&mut u, "/0", 2.1, [0.3, 0.46], -0.25).is_err());
        assert!(set_fan_anchors(&mut u, "/1", 2.1, [0.46, 0.3], -0.25).is_err());
        assert!(set_fan_anchors(&mut u, "/1", 2.1, [0.3, 0.46], 0.35).is_err());
        assert!(set_fan_anchors(&mut u, "/1", f64::NAN, [0.3, 0.46], -0.25).is_err());
        assert_eq!(u, hangers_and_fan(), "nothing changed");
    }

    #[test]
    fn a_fans_stays_are_laid_in_the_plane_read() {
        // the fan's deck anchors on the side y < 0, its copies drifting across
        let mut t = hangers_and_fan();
        if let Some(Node::Similar(child, SimilarParams::Translate2D { dir2, .. })) = t.at_mut("/1")
        {
            *dir2 = [-1.0, 0.1, 0.0];
            if let Node::Shape(l) = child.as_mut() {
                if let Shape::Cylinder(c) = &mut l.shape {
                    c.b[1] = -0.2;
                }
            }
        }
        let advance = |t: &Node| {
            let cyl: Vec<_> = assemble(t, &LocalFrame::IDENTITY, &AssembleOptions::exact())
                .expect("assemble")
                .into_iter()
                .filter_map(|c| match c.local {
                    Shape::Cylinder(q) if q.a[0] > 1.9 => Some(q),
                    _ => None,
                })
                .collect::<Vec<_>>();
            cyl
        };
        let before = advance(&t);
        set_fan_plane(&mut t, "/1", 0.12, 0.03, false).expect("set");
        let after = advance(&t);
        assert_eq!(after.len(), 9);
        for (b, a) in before.iter().zip(&after) {
            // every stay in the plane, on the deck anchors' side, as far along and up
            assert!(
                (a.b[1] + 0.12).abs() < 1e-12 && (a.a[1] + 0.03).abs() < 1e-12,
                "{a:?}"
            );
            assert!((a.b[0] - b.b[0]).abs() < 1e-12 && (a.a[2] - b.a[2]).abs() < 1e-12);
        }
        assert!((cable_fans(&t)[0].tower_y + 0.03).abs() < 1e-12);
        // a fan of the middle gets the offsets as read
        set_fan_plane(&mut t, "/1", 0.01, -0.02, true).expect("set");
        let fan = &cable_fans(&t)[0];
        assert!((fan.deck_y - 0.01).abs() < 1e-12 && (fan.tower_y + 0.02).abs() < 1e-12);
        // no fan, an offset not finite, a side's offset negative: refused, nothing changed
        let mut u = hangers_and_fan();
        assert!(set_fan_plane(&mut u, "/0", 0.1, 0.0, false).is_err());
        assert!(set_fan_plane(&mut u, "/1", f64::NAN, 0.0, true).is_err());
        let e = set_fan_plane(&mut u, "/1", 0.1, -0.01, false).expect_err("refused");
        assert!(
            e.to_string().contains("not negative") && e.to_string().contains("/1"),
            "{e}"
        );
        assert_eq!(u, hangers_and_fan());
    }

    #[test]
    fn a_fan_step_on_the_wrong_node_or_a_bad_count_is_an_error() {
        let mut t = hangers_and_fan();
        assert!(set_fan_step(&mut t, "/0/s", 3, 0.1).is_err(), "a shape");
        assert!(set_fan_step(&mut t, "/2", 3, 0.1).is_err(), "no node");
        assert!(set_fan_step(&mut t, "/0", 0, 0.1).is_err());
        assert!(set_fan_step(&mut t, "/0", 3, -0.1).is_err());
        // the cable-stayed fan's tower anchors do not step along the length
        assert!(set_fan_step(&mut t, "/1", 3, 0.1).is_err());
        assert_eq!(t, hangers_and_fan(), "nothing changed");
    }
}
