//! Dropping the repeats of a decoded tree: a recurrent decoder that does not close a
//! chain of splits emits the same member again and again until the depth limit (the
//! synthetic test bridges whose trees are truncated have ~180 copies of one cable,
//! coinciding to a thousandth of the box height). The same surface twice explains
//! no more of the cloud, and each copy costs the fit its moves.

use crate::node::{Node, Shape};

/// A leaf repeated at least this many times in its group (itself included) is a
/// runaway chain: its repeats go. Fewer stay — a decoded `split(X, X)` is common
/// (one repeat in 13 of the 15 untruncated synthetic test bridges' trees) and the
/// fit moves the two apart; dropping it took bridge 5 from 0.0246 to 0.0364
/// Chamfer / height.
pub const DUPLICATE_MIN_RUN: usize = 4;

/// Removes the repeats of every cuboid or cylinder leaf that appears at least
/// [`DUPLICATE_MIN_RUN`] times in its split group — the leaves reached from one node through
/// splits only, so the members a similar node copies are compared among themselves,
/// never with the copies — within `tol` (local units): both endpoints (either way
/// round) within `tol` on every axis, and each section size within `tol` or a
/// quarter of the larger; the first of them stays. A split left with one child is
/// replaced by it. Returns how many leaves were removed; `tol <= 0` removes
/// nothing.
pub fn drop_duplicate_leaves(root: &mut Node, tol: f64) -> usize {
    if tol.is_nan() || tol <= 0.0 {
        return 0;
    }
    // pass 1: each leaf's representative (the first leaf of its group it repeats)
    let mut leaves = Vec::new();
    let mut next_group = 0;
    collect(root, 0, &mut next_group, &mut leaves);
    let mut rep: Vec<usize> = (0..leaves.len()).collect();
    for i in 0..leaves.len() {
        let (g, shape) = (&leaves[i].0, leaves[i].1);
        if let Some(k) =
            (0..i).find(|&k| rep[k] == k && leaves[k].0 == *g && same(leaves[k].1, shape, tol))
        {
            rep[i] = k;
        }
    }
    let mut size = vec![0usize; leaves.len()];
    for &r in &rep {
        size[r] += 1;
    }
    let gone: Vec<bool> = (0..leaves.len())
        .map(|i| rep[i] != i && size[rep[i]] >= DUPLICATE_MIN_RUN)
        .collect();
    // pass 2: the same walk, rebuilding the tree without them
    let mut at = 0;
    let mut removed = 0;
    if let Some(kept) = prune(root.clone(), &gone, &mut at, &mut removed) {
        *root = kept;
    }
    removed
}

/// The leaves in pre-order with their split group (a similar node's child starts a
/// new one).
fn collect<'a>(n: &'a Node, group: usize, next: &mut usize, out: &mut Vec<(usize, &'a Shape)>) {
    match n {
        Node::Shape(l) => out.push((group, &l.shape)),
        Node::Similar(c, _) => {
            *next += 1;
            collect(c, *next, next, out);
        }
        Node::Split(a, b) => {
            collect(a, group, next, out);
            collect(b, group, next, out);
        }
    }
}

/// `n` without the leaves flagged in `gone` (`at` counts the leaves passed in
/// pre-order); `None` when all of it goes. A split left with one child is that child.
fn prune(n: Node, gone: &[bool], at: &mut usize, removed: &mut usize) -> Option<Node> {
    match n {
        Node::Shape(l) => {
            let drop = gone.get(*at).copied().unwrap_or(false);
            *at += 1;
            *removed += usize::from(drop);
            (!drop).then_some(Node::Shape(l))
        }
        // a group's first leaf always stays, so a similar node's child does
        Node::Similar(c, p) => prune(*c, gone, at, removed).map(|c| Node::similar(c, p)),
        Node::Split(a, b) => {
            let a = prune(*a, gone, at, removed);
            let b = prune(*b, gone, at, removed);
            match (a, b) {
                (Some(a), Some(b)) => Some(Node::split(a, b)),
                (Some(x), None) | (None, Some(x)) => Some(x),
                (None, None) => None,
            }
        }
    }
}

fn same(x: &Shape, y: &Shape, tol: f64) -> bool {
    let near = |p: [f64; 3], q: [f64; 3]| (0..3).all(|k| (p[k] - q[k]).abs() <= tol);
    let ends = |a1, b1, a2, b2| (near(a1, a2) && near(b1, b2)) || (near(a1, b2) && near(b1, a2));
    let size = |s: f64, t: f64| (s - t).abs() <= tol.max(0.25 * s.abs().max(t.abs()));
    match (x, y) {
        (Shape::Cuboid(c), Shape::Cuboid(d)) => {
            ends(c.a, c.b, d.a, d.b) && size(c.w, d.w) && size(c.h, d.h)
        }
        (Shape::Cylinder(c), Shape::Cylinder(d)) => ends(c.a, c.b, d.a, d.b) && size(c.r, d.r),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::SimilarParams;
    use bridgerecon_geom::{Cuboid, Cylinder};

    fn cyl(x: f64, r: f64) -> Node {
        Node::shape(Shape::Cylinder(Cylinder {
            a: [x, 0.1, 0.3],
            b: [x + 0.5, 0.1, -0.1],
            r,
        }))
    }

    /// A chain of one cable and its near-repeats, beside a deck and a copied post:
    /// the repeats go (also one given the other way round), the different cable,
    /// the deck and the copies stay, and the splits left with one child close up.
    #[test]
    fn repeats_of_a_chain_go_the_rest_stays() {
        let deck = Node::shape(Shape::Cuboid(Cuboid {
            a: [-1.0, 0.0, 0.0],
            b: [1.0, 0.0, 0.0],
            w: 0.3,
            h: 0.05,
        }));
        let reversed = Node::shape(Shape::Cylinder(Cylinder {
            a: [0.505, 0.1, -0.1],
            b: [0.0, 0.1, 0.3],
            r: 0.021,
        }));
        // a post copied along the deck, its copies' template the same as a leaf of
        // the chain: compared only within the similar node, it stays
        let posts = Node::similar(
            cyl(0.0, 0.02),
            SimilarParams::Translate1D {
                count: 4,
                distance: 0.3,
                dir: [1.0, 0.0, 0.0],
            },
        );
        let chain = Node::split(
            cyl(0.0, 0.02),
            Node::split(
                cyl(0.001, 0.02),
                Node::split(
                    cyl(0.3, 0.02),
                    Node::split(reversed, Node::split(cyl(0.0, 0.024), posts)),
                ),
            ),
        );
        let mut root = Node::split(deck.clone(), chain);
        assert_eq!(drop_duplicate_leaves(&mut root, 0.02), 3);
        let want = Node::split(
            deck,
            Node::split(
                cyl(0.0, 0.02),
                Node::split(
                    cyl(0.3, 0.02),
                    Node::similar(
                        cyl(0.0, 0.02),
                        SimilarParams::Translate1D {
                            count: 4,
                            distance: 0.3,
                            dir: [1.0, 0.0, 0.0],
                        },
                    ),
                ),
            ),
        );
        assert_eq!(root, want);
        assert!(root.validate().is_ok());
        // nothing left to drop; a zero tolerance drops nothing
        assert_eq!(drop_duplicate_leaves(&mut root, 0.02), 0);
        let mut four = Node::split(
            Node::split(cyl(0.0, 0.02), cyl(0.0, 0.02)),
            Node::split(cyl(0.0, 0.02), cyl(0.0, 0.02)),
        );
        assert_eq!(drop_duplicate_leaves(&mut four, 0.0), 0);
        assert_eq!(drop_duplicate_leaves(&mut four, 0.02), 3);
        assert_eq!(four, cyl(0.0, 0.02));
        // a pair (or three) is not a runaway chain: the fit moves them apart
        let mut pair = Node::split(cyl(0.0, 0.02), cyl(0.0, 0.02));
        let before = pair.clone();
        assert_eq!(drop_duplicate_leaves(&mut pair, 0.02), 0);
        assert_eq!(pair, before);
    }
}
