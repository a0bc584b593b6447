//! A translate-1D row given a new copy count and step, its original stretched along
//! the row to the new step ([`set_row`]), and the deck's panel row found in a tree
//! ([`deck_row`]).

use crate::node::{norm, Node, Shape, SimilarParams};
use crate::{path, Affine, Result, TreeError};

/// The deck's panel row: the first translate-1D in pre-order (a similar node's
/// parameters before its child, a split's left child first) whose direction is
/// within 0.2 rad of the box's length axis (DESIGN.md: the panel row of the
/// symmetric half). `None` when the tree has none.
pub fn deck_row(root: &Node) -> Option<String> {
    fn go(n: &Node, at: &str) -> Option<String> {
        match n {
            Node::Split(l, r) => {
                go(l, &path::child(at, "0")).or_else(|| go(r, &path::child(at, "1")))
            }
            Node::Similar(child, sp) => {
                if let SimilarParams::Translate1D { dir, .. } = sp {
                    let len = norm(*dir);
                    if len > 0.0 && dir[0].abs() / len >= 0.2f64.cos() {
                        return Some(at.to_string());
                    }
                }
                go(child, &path::child(at, "s"))
            }
            Node::Shape(_) => None,
        }
    }
    go(root, path::ROOT)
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

/// Gives the translate-1D at `path` `count` copies `distance` apart, and stretches
/// its original along the row by `distance / old distance` from where the original
/// starts along it (the least of its members' endpoints along the direction), so
/// that each copy fills the new step as it filled the old: a member's endpoints move,
/// its section (a cuboid's width and height, a cylinder's radius) stays; an irregular
/// shape's placement gains the stretch; nested steps and reflection planes move
/// with it. Errors when `path` names no translate-1D, or on a count of 0 or a step
/// that is not positive and finite.
pub fn set_row(root: &mut Node, at: &str, count: u32, distance: f64) -> Result<RowChange> {
    if count == 0 || !(distance.is_finite() && distance > 0.0) {
        return Err(TreeError::invalid(
            at,
            format!("a row needs at least 1 copy and a positive step, got {count} and {distance}"),
        ));
    }
    let node = root
        .at_mut(at)
        .ok_or_else(|| TreeError::invalid(at, "no node at this path"))?;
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
}
