//! Tree statistics (paper Table: components and data size).

use crate::node::{Node, Shape, SimilarParams};

/// Counts of a tree, before and after expansion.
///
/// * `depth` — nodes on the longest root-to-leaf path (a lone shape has depth 1).
/// * `nodes`, `splits`, `similars` (`translate1d` + `translate2d` + `reflect`),
///   `shapes` (`cuboids` + `cylinders` + `irregulars`) — node counts of the tree.
/// * `components` and `component_{cuboids,cylinders,irregulars}` — after expansion
///   (the product of the copy counts above each leaf; saturating).
/// * `data_size` — the paper's output data size of the expanded model (§3, Table
///   "evaluation"): 8 per cuboid, 7 per cylinder, and per irregular shape 3 per mesh
///   vertex + 3 per mesh face when it carries a mesh, else its box and grid
///   (6 + nx·ny·nz).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TreeStats {
    pub depth: usize,
    pub nodes: usize,
    pub splits: usize,
    pub similars: usize,
    pub translate1d: usize,
    pub translate2d: usize,
    pub reflect: usize,
    pub shapes: usize,
    pub cuboids: usize,
    pub cylinders: usize,
    pub irregulars: usize,
    pub components: u64,
    pub component_cuboids: u64,
    pub component_cylinders: u64,
    pub component_irregulars: u64,
    pub data_size: u64,
}

/// The paper's data size of one shape (see [`TreeStats::data_size`]).
pub fn shape_data_size(s: &Shape) -> u64 {
    match s {
        Shape::Cuboid(_) => 8,
        Shape::Cylinder(_) => 7,
        Shape::Irregular(g) => match &g.mesh {
            Some(m) => 3 * (m.vertices.len() as u64) + 3 * (m.faces.len() as u64),
            None => 6 + g.occupancy.len() as u64,
        },
    }
}

impl Node {
    /// The statistics of this tree.
    pub fn stats(&self) -> TreeStats {
        let mut s = TreeStats::default();
        walk(self, 1, 1, &mut s);
        s
    }
}

fn walk(n: &Node, level: usize, mult: u64, s: &mut TreeStats) {
    s.nodes += 1;
    s.depth = s.depth.max(level);
    match n {
        Node::Split(l, r) => {
            s.splits += 1;
            walk(l, level + 1, mult, s);
            walk(r, level + 1, mult, s);
        }
        Node::Similar(c, p) => {
            s.similars += 1;
            match p {
                SimilarParams::Translate1D { .. } => s.translate1d += 1,
                SimilarParams::Translate2D { .. } => s.translate2d += 1,
                SimilarParams::Reflect { .. } => s.reflect += 1,
            }
            walk(c, level + 1, mult.saturating_mul(u64::from(p.copies())), s);
        }
        Node::Shape(leaf) => {
            s.shapes += 1;
            s.components = s.components.saturating_add(mult);
            match &leaf.shape {
                Shape::Cuboid(_) => {
                    s.cuboids += 1;
                    s.component_cuboids = s.component_cuboids.saturating_add(mult);
                }
                Shape::Cylinder(_) => {
                    s.cylinders += 1;
                    s.component_cylinders = s.component_cylinders.saturating_add(mult);
                }
                Shape::Irregular(_) => {
                    s.irregulars += 1;
                    s.component_irregulars = s.component_irregulars.saturating_add(mult);
                }
            }
            s.data_size = s
                .data_size
                .saturating_add(mult.saturating_mul(shape_data_size(&leaf.shape)));
        }
    }
}
