//! Comparing a predicted tree with a ground-truth tree (evaluation).

use std::collections::BTreeMap;

use crate::node::{ComponentKind, Node, Shape};
use crate::path;

/// Per-leaf shape error at a path where both trees have a shape node.
///
/// `error` is the Euclidean norm of the difference of the 8-float cuboid forms
/// (a cylinder counts as its square-section cuboid of side `2r`, paper §2.3.5),
/// minimised over the two endpoint orders (an axis `a→b` is the same member as
/// `b→a`); for two irregular shapes it is the norm of the difference of their placed
/// `(min, max)` corners (6 floats). Local frame units. `None` when one shape is
/// irregular and the other is not. `occupancy_iou` is the IoU of the two grids
/// thresholded at 0.5, for two irregular shapes of equal resolution.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeError {
    pub path: String,
    pub pred_kind: ComponentKind,
    pub gt_kind: ComponentKind,
    pub error: Option<f64>,
    pub occupancy_iou: Option<f64>,
}

/// The result of [`compare`].
///
/// * `matched_nodes` — tree paths present in both trees (a path exists below a node
///   only if the node's type has that child, so a wrongly typed node's subtree does
///   not match); `type_correct` of them have the same node type (split / similar /
///   shape); `node_type_accuracy = type_correct / matched_nodes`;
///   `node_type_recall = type_correct / gt_nodes`.
/// * `structure_match` — the trees are equal once every parameter is dropped
///   (same topology, node types, similar types and shape kinds).
/// * `edit_distance` — the Zhang–Shasha ordered tree edit distance with unit costs
///   (insert, delete, relabel) over the labels `split`, `similar:<type>`,
///   `shape:<kind>`; a split's children are ordered left, right.
/// * `shape_errors` for each path where both trees have a shape; `mean_shape_error`
///   over those with an `error`.
/// * `similar_errors` — `(path, |v16_pred − v16_gt|₂)` where both trees have a
///   similar node.
/// * `pred_components`, `gt_components`, `component_count_error = pred − gt`,
///   `component_count_rel_error = |pred − gt| / gt` (0 when both are 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub pred_nodes: usize,
    pub gt_nodes: usize,
    pub matched_nodes: usize,
    pub type_correct: usize,
    pub node_type_accuracy: f64,
    pub node_type_recall: f64,
    pub structure_match: bool,
    pub edit_distance: usize,
    pub shape_errors: Vec<ShapeError>,
    pub mean_shape_error: Option<f64>,
    pub similar_errors: Vec<(String, f64)>,
    pub pred_components: u64,
    pub gt_components: u64,
    pub component_count_error: i64,
    pub component_count_rel_error: f64,
}

/// Every node of a tree by path (`BTreeMap`: deterministic order).
pub fn nodes_by_path(root: &Node) -> BTreeMap<String, &Node> {
    let mut m = BTreeMap::new();
    fn go<'a>(n: &'a Node, p: String, m: &mut BTreeMap<String, &'a Node>) {
        match n {
            Node::Split(l, r) => {
                go(l, path::child(&p, "0"), m);
                go(r, path::child(&p, "1"), m);
            }
            Node::Similar(c, _) => go(c, path::child(&p, "s"), m),
            Node::Shape(_) => {}
        }
        m.insert(p, n);
    }
    go(root, path::ROOT.to_string(), &mut m);
    m
}

/// The label of a node in the edit distance: `split`, `similar:<type>`,
/// `shape:<kind>`.
pub fn node_label(n: &Node) -> String {
    match n {
        Node::Split(..) => "split".into(),
        Node::Similar(_, p) => format!("similar:{}", p.similar_type().name()),
        Node::Shape(l) => format!("shape:{}", l.shape.kind().name()),
    }
}

fn cuboid8(s: &Shape) -> Option<[f64; 8]> {
    match s {
        Shape::Cuboid(c) => Some(c.to_vec8()),
        Shape::Cylinder(c) => Some(c.as_square_cuboid().to_vec8()),
        Shape::Irregular(_) => None,
    }
}

fn l2(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// The shape error of two shapes (see [`ShapeError`]): `(error, occupancy_iou)`.
pub fn shape_error(pred: &Shape, gt: &Shape) -> (Option<f64>, Option<f64>) {
    if let (Some(p), Some(g)) = (cuboid8(pred), cuboid8(gt)) {
        let mut swapped = p;
        swapped[..3].copy_from_slice(&p[3..6]);
        swapped[3..6].copy_from_slice(&p[..3]);
        return (Some(l2(&p, &g).min(l2(&swapped, &g))), None);
    }
    if let (Shape::Irregular(p), Shape::Irregular(g)) = (pred, gt) {
        let (pa, pb) = pred.endpoints();
        let (ga, gb) = gt.endpoints();
        let e = l2(&[pa, pb].concat(), &[ga, gb].concat());
        let iou =
            (p.resolution == g.resolution && p.occupancy.len() == g.occupancy.len()).then(|| {
                let (mut inter, mut uni) = (0usize, 0usize);
                for (a, b) in p.occupancy.iter().zip(g.occupancy.iter()) {
                    let (a, b) = (*a >= 0.5, *b >= 0.5);
                    inter += usize::from(a && b);
                    uni += usize::from(a || b);
                }
                if uni == 0 {
                    1.0
                } else {
                    inter as f64 / uni as f64
                }
            });
        return (Some(e), iou);
    }
    (None, None)
}

fn same_structure(a: &Node, b: &Node) -> bool {
    match (a, b) {
        (Node::Split(al, ar), Node::Split(bl, br)) => {
            same_structure(al, bl) && same_structure(ar, br)
        }
        (Node::Similar(ac, ap), Node::Similar(bc, bp)) => {
            ap.similar_type() == bp.similar_type() && same_structure(ac, bc)
        }
        (Node::Shape(a), Node::Shape(b)) => a.shape.kind() == b.shape.kind(),
        _ => false,
    }
}

/// Compares a predicted tree with a ground-truth tree (see [`Comparison`]).
pub fn compare(pred: &Node, gt: &Node) -> Comparison {
    let pm = nodes_by_path(pred);
    let gm = nodes_by_path(gt);
    let mut matched = 0;
    let mut correct = 0;
    let mut shape_errors = Vec::new();
    let mut similar_errors = Vec::new();
    for (p, g) in &gm {
        let Some(q) = pm.get(p) else { continue };
        matched += 1;
        if q.node_type() == g.node_type() {
            correct += 1;
        }
        match (q, g) {
            (Node::Shape(a), Node::Shape(b)) => {
                let (error, occupancy_iou) = shape_error(&a.shape, &b.shape);
                shape_errors.push(ShapeError {
                    path: p.clone(),
                    pred_kind: a.shape.kind(),
                    gt_kind: b.shape.kind(),
                    error,
                    occupancy_iou,
                });
            }
            (Node::Similar(_, a), Node::Similar(_, b)) => {
                similar_errors.push((p.clone(), l2(&a.to_vec16(), &b.to_vec16())));
            }
            _ => {}
        }
    }
    let errs: Vec<f64> = shape_errors.iter().filter_map(|e| e.error).collect();
    let mean_shape_error = (!errs.is_empty()).then(|| errs.iter().sum::<f64>() / errs.len() as f64);
    let pc = crate::component_count(pred);
    let gc = crate::component_count(gt);
    let diff = i128::from(pc) - i128::from(gc);
    Comparison {
        pred_nodes: pm.len(),
        gt_nodes: gm.len(),
        matched_nodes: matched,
        type_correct: correct,
        node_type_accuracy: if matched == 0 {
            0.0
        } else {
            correct as f64 / matched as f64
        },
        node_type_recall: correct as f64 / gm.len().max(1) as f64,
        structure_match: same_structure(pred, gt),
        edit_distance: tree_edit_distance(pred, gt),
        shape_errors,
        mean_shape_error,
        similar_errors,
        pred_components: pc,
        gt_components: gc,
        component_count_error: i64::try_from(diff).unwrap_or(if diff > 0 {
            i64::MAX
        } else {
            i64::MIN
        }),
        component_count_rel_error: if gc == 0 {
            if pc == 0 {
                0.0
            } else {
                f64::INFINITY
            }
        } else {
            (diff.unsigned_abs() as f64) / gc as f64
        },
    }
}

/// An ordered labelled tree in post-order: `labels[i]` and `leftmost[i]` (index of
/// the leftmost leaf descendant of node `i`), 0-based.
#[derive(Debug, Clone, Default)]
pub(crate) struct PostOrder {
    pub labels: Vec<String>,
    pub leftmost: Vec<usize>,
}

/// A general ordered tree (label, children), the input of the edit distance.
#[derive(Debug, Clone)]
pub(crate) struct Gen {
    pub label: String,
    pub children: Vec<Gen>,
}

impl PostOrder {
    pub(crate) fn from_gen(t: &Gen) -> PostOrder {
        fn go(t: &Gen, out: &mut PostOrder) -> usize {
            let mut lm = None;
            for c in &t.children {
                let i = go(c, out);
                if lm.is_none() {
                    lm = Some(out.leftmost[i]);
                }
            }
            let me = out.labels.len();
            out.labels.push(t.label.clone());
            out.leftmost.push(lm.unwrap_or(me));
            me
        }
        let mut out = PostOrder::default();
        go(t, &mut out);
        out
    }
}

pub(crate) fn to_gen(n: &Node) -> Gen {
    let children = match n {
        Node::Split(l, r) => vec![to_gen(l), to_gen(r)],
        Node::Similar(c, _) => vec![to_gen(c)],
        Node::Shape(_) => vec![],
    };
    Gen {
        label: node_label(n),
        children,
    }
}

/// Zhang & Shasha (1989) ordered tree edit distance, unit costs. Time
/// `O(n₁ n₂ min(depth₁, leaves₁) min(depth₂, leaves₂))`, memory `O(n₁ n₂)`.
pub(crate) fn zhang_shasha(a: &PostOrder, b: &PostOrder) -> usize {
    let (n1, n2) = (a.labels.len(), b.labels.len());
    if n1 == 0 || n2 == 0 {
        return n1 + n2;
    }
    let keyroots = |t: &PostOrder| -> Vec<usize> {
        let n = t.labels.len();
        let mut seen = vec![false; n];
        let mut kr = Vec::new();
        for i in (0..n).rev() {
            if !seen[t.leftmost[i]] {
                seen[t.leftmost[i]] = true;
                kr.push(i);
            }
        }
        kr.sort_unstable();
        kr
    };
    let (k1, k2) = (keyroots(a), keyroots(b));
    // 1-based tables: index 0 is the empty forest.
    let w = n2 + 1;
    let mut td = vec![0usize; (n1 + 1) * w];
    let mut fd = vec![0usize; (n1 + 1) * w];
    let l1: Vec<usize> = a.leftmost.iter().map(|x| x + 1).collect();
    let l2: Vec<usize> = b.leftmost.iter().map(|x| x + 1).collect();
    for &i0 in &k1 {
        for &j0 in &k2 {
            let (i, j) = (i0 + 1, j0 + 1);
            let (li, lj) = (l1[i0], l2[j0]);
            fd[(li - 1) * w + (lj - 1)] = 0;
            for di in li..=i {
                fd[di * w + (lj - 1)] = fd[(di - 1) * w + (lj - 1)] + 1;
            }
            for dj in lj..=j {
                fd[(li - 1) * w + dj] = fd[(li - 1) * w + dj - 1] + 1;
            }
            for di in li..=i {
                for dj in lj..=j {
                    let del = fd[(di - 1) * w + dj] + 1;
                    let ins = fd[di * w + dj - 1] + 1;
                    if l1[di - 1] == li && l2[dj - 1] == lj {
                        let cost = usize::from(a.labels[di - 1] != b.labels[dj - 1]);
                        let rel = fd[(di - 1) * w + dj - 1] + cost;
                        let v = del.min(ins).min(rel);
                        fd[di * w + dj] = v;
                        td[di * w + dj] = v;
                    } else {
                        let sub = fd[(l1[di - 1] - 1) * w + (l2[dj - 1] - 1)] + td[di * w + dj];
                        fd[di * w + dj] = del.min(ins).min(sub);
                    }
                }
            }
        }
    }
    td[n1 * w + n2]
}

/// The Zhang–Shasha tree edit distance between two parse trees (see [`Comparison`]).
pub fn tree_edit_distance(a: &Node, b: &Node) -> usize {
    zhang_shasha(
        &PostOrder::from_gen(&to_gen(a)),
        &PostOrder::from_gen(&to_gen(b)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(label: &str, children: Vec<Gen>) -> Gen {
        Gen {
            label: label.into(),
            children,
        }
    }
    fn zs(a: &Gen, b: &Gen) -> usize {
        zhang_shasha(&PostOrder::from_gen(a), &PostOrder::from_gen(b))
    }

    #[test]
    fn zhang_shasha_paper_example() {
        // Zhang & Shasha 1989, Fig. 1-like example: f(d(a, c(b)), e) vs f(c(d(a, b)), e) = 2.
        let a = t(
            "f",
            vec![
                t("d", vec![t("a", vec![]), t("c", vec![t("b", vec![])])]),
                t("e", vec![]),
            ],
        );
        let b = t(
            "f",
            vec![
                t("c", vec![t("d", vec![t("a", vec![]), t("b", vec![])])]),
                t("e", vec![]),
            ],
        );
        assert_eq!(zs(&a, &b), 2);
        assert_eq!(zs(&b, &a), 2);
        assert_eq!(zs(&a, &a), 0);
    }

    #[test]
    fn zhang_shasha_small_cases() {
        let leaf = |s: &str| t(s, vec![]);
        assert_eq!(zs(&leaf("a"), &leaf("b")), 1);
        assert_eq!(zs(&leaf("a"), &t("a", vec![leaf("b")])), 1);
        assert_eq!(zs(&t("a", vec![leaf("b"), leaf("c")]), &leaf("a")), 2);
        // a(b, c) vs a(c, b): ordered trees, two relabels.
        assert_eq!(
            zs(
                &t("a", vec![leaf("b"), leaf("c")]),
                &t("a", vec![leaf("c"), leaf("b")])
            ),
            2
        );
        // Removing an inner node keeps its children: a(x(b, c)) vs a(b, c) = 1.
        assert_eq!(
            zs(
                &t("a", vec![t("x", vec![leaf("b"), leaf("c")])]),
                &t("a", vec![leaf("b"), leaf("c")])
            ),
            1
        );
    }
}
