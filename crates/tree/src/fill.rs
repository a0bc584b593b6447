//! Parts for the cloud the tree leaves unexplained.
//!
//! The decoder sometimes leaves out a whole part of a bridge: on the synthetic test
//! bridge 11 neither abutment is in the decoded tree, and the cloud's points on
//! them, a block 10 × 20 × 40 m at each end, were half of the model's completeness
//! error. The fit only moves what the tree has and the search only swaps node types
//! or removes parts, so nothing brings them in. [`fill_unexplained`] does: the cloud
//! points farther than the fit's final truncation τ from the fitted model are
//! grouped on a grid of cells τ wide (26-connected), and each group of at least
//! [`FillOptions::min_fraction`] of the cloud, largest first, is given a cuboid
//! along the box axis it is longest on, spanning the group's 2 %–98 % quantiles per
//! axis. The cuboids join the tree as `split(decoded, split(p1, split(p2, …)))` (so
//! the decoded tree's paths all get the one prefix `/0`); only the new one is fitted
//! ([`crate::fit_subtree`], the fit's spacing), and it is kept when both the fit's
//! cost `J` and the plain distance `D` of the search ([`crate::plain_distance`])
//! fall. Deterministic: the groups are ordered by size, then by their first cell.

use crate::fit::{fit_subtree, CostModel, FitOptions};
use crate::node::{Node, Shape};
use crate::search::plain_model;
use crate::{component_count, Leaf};
use bridgerecon_geom::Cuboid;
use std::collections::{BTreeMap, BTreeSet};

/// Options of [`fill_unexplained`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FillOptions {
    /// The most parts added (groups tried, largest first).
    pub max_parts: usize,
    /// A group must hold at least this fraction of the (thinned) cloud.
    pub min_fraction: f64,
    /// Fit evaluations of each new part.
    pub evaluations: usize,
    /// Truncation of the plain distance `D` (local units): the search's
    /// [`crate::SearchOptions::plain_truncate`], so the two judge alike.
    pub plain_truncate: f64,
}

impl Default for FillOptions {
    /// At most 8 parts, groups of ≥ 0.2 % of the cloud, 300 evaluations each, `D`
    /// truncated at 0.25 (the search's).
    fn default() -> Self {
        FillOptions {
            max_parts: 8,
            min_fraction: 0.002,
            evaluations: 300,
            plain_truncate: 0.25,
        }
    }
}

/// One group of unexplained points and the part tried for it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FillPart {
    /// Cloud points in the group (of the thinned cloud).
    pub points: usize,
    /// The fitted cuboid (bridge-local): endpoints and section.
    pub a: [f64; 3],
    pub b: [f64; 3],
    pub w: f64,
    pub h: f64,
    /// `J` and `D` of the tree with it (`None`: it did not fit or assemble).
    pub cost: Option<f64>,
    pub plain: Option<f64>,
    pub accepted: bool,
}

/// What [`fill_unexplained`] did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FillReport {
    /// Cloud points farther than τ from the model, of the thinned cloud's.
    pub unexplained: usize,
    pub cloud_points: usize,
    /// Groups of at least [`FillOptions::min_fraction`] of the cloud.
    pub groups: usize,
    pub parts: Vec<FillPart>,
    /// `J` and `D` before and after.
    pub cost_before: f64,
    pub cost_after: f64,
    pub plain_before: f64,
    pub plain_after: f64,
    pub evaluations: usize,
    pub components_before: usize,
    pub components_after: usize,
}

/// The groups (indices into `pts`) of the cells of `cell` side holding `pts`,
/// 26-connected; largest first, ties by their first cell.
fn groups(pts: &[[f64; 3]], cell: f64) -> Vec<Vec<usize>> {
    let mut cells: BTreeMap<[i64; 3], Vec<usize>> = BTreeMap::new();
    for (i, p) in pts.iter().enumerate() {
        let k = [0, 1, 2].map(|j| (p[j] / cell).floor() as i64);
        cells.entry(k).or_default().push(i);
    }
    let mut left: BTreeSet<[i64; 3]> = cells.keys().copied().collect();
    let mut out = Vec::new();
    for start in cells.keys() {
        if !left.remove(start) {
            continue;
        }
        let mut group = Vec::new();
        let mut stack = vec![*start];
        while let Some(c) = stack.pop() {
            group.extend_from_slice(&cells[&c]);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let n = [c[0] + dx, c[1] + dy, c[2] + dz];
                        if left.remove(&n) {
                            stack.push(n);
                        }
                    }
                }
            }
        }
        group.sort_unstable();
        out.push(group);
    }
    // stable: equal sizes keep the order of their first cells
    out.sort_by_key(|g| std::cmp::Reverse(g.len()));
    out
}

/// `split(k1, split(k2, ... split(kn, last)))` of the parts `kept` and `last`.
fn chain(kept: &[Node], last: Node) -> Node {
    kept.iter()
        .rev()
        .fold(last, |acc, p| Node::split(p.clone(), acc))
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i.min(v.len() - 1)]
}

/// A cuboid along the box axis the points spread most on, spanning their 2 %–98 %
/// quantiles; sections at least `min_size`.
fn block(pts: &[[f64; 3]], idx: &[usize], min_size: f64) -> Option<Cuboid> {
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    for k in 0..3 {
        let mut v: Vec<f64> = idx.iter().map(|&i| pts[i][k]).collect();
        lo[k] = quantile(&mut v, 0.02);
        hi[k] = quantile(&mut v, 0.98);
    }
    let size = [0, 1, 2].map(|k| (hi[k] - lo[k]).max(min_size));
    let mid = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let axis = (0..3).max_by(|&i, &j| size[i].total_cmp(&size[j]).then(j.cmp(&i)))?;
    let mut a = mid;
    let mut b = mid;
    a[axis] = mid[axis] - 0.5 * size[axis];
    b[axis] = mid[axis] + 0.5 * size[axis];
    // geom::section_frame: along z, w is along x and h along y; along x, w is
    // across (y) and h up (z); along y, w is along x and h up
    let (w, h) = match axis {
        0 => (size[1], size[2]),
        1 => (size[0], size[2]),
        _ => (size[0], size[1]),
    };
    Some(Cuboid { a, b, w, h })
}

/// Adds cuboids for the groups of cloud points the fitted `root` leaves
/// unexplained; see the module docs. `points` and `fit_opts` are the fit's (its
/// cloud in the bridge-local frame and options), `spacing` its
/// [`crate::FitReport::spacing`]. The tree changes only where `J` and `D` both
/// fall; a tree that does not assemble comes back as it was.
pub fn fill_unexplained(
    root: &mut Node,
    points: &[[f64; 3]],
    fit_opts: &FitOptions,
    spacing: f64,
    opts: &FillOptions,
) -> FillReport {
    let n0 = component_count(root) as usize;
    let tau = fit_opts.truncate;
    let mut report = FillReport {
        unexplained: 0,
        cloud_points: 0,
        groups: 0,
        parts: Vec::new(),
        cost_before: f64::NAN,
        cost_after: f64::NAN,
        plain_before: f64::NAN,
        plain_after: f64::NAN,
        evaluations: 0,
        components_before: n0,
        components_after: n0,
    };
    let Ok(cm) = CostModel::new(points, fit_opts, spacing, tau) else {
        return report;
    };
    let (Some((j0, d)), Some(plain)) = (
        cm.cost_and_distances(root),
        plain_model(points, fit_opts, spacing, opts.plain_truncate),
    ) else {
        return report;
    };
    let Some(d0) = plain.cost(root) else {
        return report;
    };
    report.evaluations += 2;
    report.cost_before = j0;
    report.cost_after = j0;
    report.plain_before = d0;
    report.plain_after = d0;
    let cloud = cm.points();
    report.cloud_points = cloud.len();
    let far: Vec<[f64; 3]> = cloud
        .iter()
        .zip(&d)
        .filter(|(_, &di)| di >= tau * (1.0 - 1e-9))
        .map(|(c, _)| *c)
        .collect();
    report.unexplained = far.len();
    let min_points = ((opts.min_fraction * cloud.len() as f64).ceil() as usize).max(8);
    let big: Vec<Vec<usize>> = groups(&far, tau)
        .into_iter()
        .filter(|g| g.len() >= min_points)
        .collect();
    report.groups = big.len();
    let sub = FitOptions {
        max_evaluations: opts.evaluations,
        ..fit_opts.clone()
    };
    // the parts kept so far: the tree is `split(decoded, split(p1, split(p2, ... pn)))`,
    // so the decoded tree's paths all get the one prefix `/0`
    let decoded = root.clone();
    let mut kept: Vec<Node> = Vec::new();
    for g in big.iter().take(opts.max_parts) {
        let Some(c) = block(&far, g, 0.5 * tau) else {
            continue;
        };
        let new = Node::Shape(Leaf::from(Shape::Cuboid(c)));
        let mut trial = Node::split(decoded.clone(), chain(&kept, new));
        let at = format!("/1{}", "/1".repeat(kept.len()));
        let fitted = fit_subtree(&mut trial, points, &at, Some(spacing), &sub, &[]);
        if let Ok(f) = &fitted {
            report.evaluations += f.evaluations;
        }
        let (cost, pl) = match fitted {
            Ok(_) => (cm.cost(&trial), plain.cost(&trial)),
            Err(_) => (None, None),
        };
        report.evaluations += 2;
        let part = trial.at(&at).cloned();
        let placed = match &part {
            Some(Node::Shape(l)) => match &l.shape {
                Shape::Cuboid(c) => *c,
                _ => c,
            },
            _ => c,
        };
        let accepted = matches!((cost, pl), (Some(j), Some(p))
            if j < report.cost_after - 1e-12 && p < report.plain_after - 1e-12);
        report.parts.push(FillPart {
            points: g.len(),
            a: placed.a,
            b: placed.b,
            w: placed.w,
            h: placed.h,
            cost,
            plain: pl,
            accepted,
        });
        if let (true, Some(part)) = (accepted, part) {
            report.cost_after = cost.unwrap_or(report.cost_after);
            report.plain_after = pl.unwrap_or(report.plain_after);
            kept.push(part);
            *root = trial;
        }
    }
    report.components_after = component_count(root) as usize;
    report
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::fit::surface_points;
    use crate::{assemble, AssembleOptions, LocalFrame};

    fn cuboid(a: [f64; 3], b: [f64; 3], w: f64, h: f64) -> Node {
        Node::shape(Cuboid { a, b, w, h })
    }

    fn cloud_of(root: &Node) -> Vec<[f64; 3]> {
        let comps = assemble(root, &LocalFrame::default(), &AssembleOptions::default()).unwrap();
        let mut pts = Vec::new();
        for c in &comps {
            surface_points(&c.local, 0.005, usize::MAX, &mut pts);
        }
        pts
    }

    #[test]
    fn groups_are_connected_cells_largest_first() {
        let pts = [
            [0.0, 0.0, 0.0],
            [0.15, 0.0, 0.0],
            [0.25, 0.05, 0.0],
            [1.0, 1.0, 1.0],
            [0.05, 0.0, 0.0],
        ];
        let g = groups(&pts, 0.1);
        assert_eq!(g, vec![vec![0, 1, 2, 4], vec![3]]);
    }

    #[test]
    fn fill_adds_the_block_the_tree_left_out() {
        // a deck and an abutment block at its end; the tree has the deck only
        let deck = cuboid([-0.5, 0.0, 0.0], [0.5, 0.0, 0.0], 0.1, 0.02);
        let block = cuboid([0.55, 0.0, -0.3], [0.55, 0.0, 0.0], 0.08, 0.12);
        let truth = Node::split(deck.clone(), block);
        let cloud = cloud_of(&truth);
        let fo = FitOptions::default();
        let mut root = deck.clone();
        let r = fill_unexplained(&mut root, &cloud, &fo, 0.01, &FillOptions::default());
        assert!(r.groups >= 1, "{r:?}");
        assert!(r.parts[0].accepted, "{r:?}");
        assert_eq!(r.components_after, 2);
        assert!(r.plain_after < r.plain_before);
        // the part is the block: vertical, at its place, its section about right
        let p = &r.parts[0];
        let (lo, hi) = if p.a[2] < p.b[2] {
            (p.a, p.b)
        } else {
            (p.b, p.a)
        };
        assert!((lo[2] + 0.3).abs() < 0.03 && hi[2].abs() < 0.03, "{p:?}");
        assert!((lo[0] - 0.55).abs() < 0.03 && lo[1].abs() < 0.03, "{p:?}");
        assert!(
            (p.w - 0.08).abs() < 0.03 && (p.h - 0.12).abs() < 0.03,
            "{p:?}"
        );
        // the decoded tree is kept whole under /0, the part beside it
        assert_eq!(root.at("/0"), Some(&deck));
        // a block at each end: both come, the larger first, as split(p1, p2) at /1
        let other = cuboid([-0.56, 0.0, -0.2], [-0.56, 0.0, 0.0], 0.06, 0.06);
        let both = Node::split(truth.clone(), other);
        let mut root = deck.clone();
        let r = fill_unexplained(
            &mut root,
            &cloud_of(&both),
            &fo,
            0.01,
            &FillOptions::default(),
        );
        assert_eq!(r.components_after, 3, "{r:?}");
        assert_eq!(root.at("/0"), Some(&deck));
        let x = |p: &str| match root.at(p) {
            Some(Node::Shape(l)) => match &l.shape {
                Shape::Cuboid(c) => 0.5 * (c.a[0] + c.b[0]),
                _ => f64::NAN,
            },
            _ => f64::NAN,
        };
        assert!((x("/1/0") - 0.55).abs() < 0.03 && (x("/1/1") + 0.56).abs() < 0.03);
        // a tree that explains the cloud gets nothing
        let mut whole = truth.clone();
        let r = fill_unexplained(&mut whole, &cloud, &fo, 0.01, &FillOptions::default());
        assert_eq!(r.groups, 0, "{r:?}");
        assert_eq!(whole, truth);
    }
}
