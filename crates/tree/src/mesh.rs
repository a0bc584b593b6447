//! Irregular shapes as meshes.
//!
//! The decoder gives an irregular shape (a tower, an anchorage) as a box and an
//! occupancy grid, which the fit moves and scales. As output, a 16³ grid is 4,102
//! numbers of the model's data size (6 + 16³), more than 500 cuboids; the paper
//! stores irregular shapes as meshes. [`mesh_irregulars`] gives every irregular leaf
//! without a mesh the marching-cubes surface of its grid (iso [`OCCUPANCY_ISO`], the
//! surface the export draws), simplified to at most [`MeshOptions::max_faces`]
//! triangles ([`bridgerecon_geom::simplify`]). Run it last: a later change of the
//! shape's box would not move the mesh.

use crate::node::{Node, Shape};
use crate::{path, Result, TreeError};
use bridgerecon_geom::marching_cubes::marching_cubes;
use bridgerecon_geom::simplify;
use std::sync::Arc;

/// The occupancy level of an irregular shape's surface.
pub const OCCUPANCY_ISO: f32 = 0.5;

/// Settings of [`mesh_irregulars`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshOptions {
    /// The most triangles a mesh keeps.
    pub max_faces: usize,
    /// The largest surface change a simplification step may make, relative to the
    /// mesh's extent.
    pub max_error: f32,
}

impl Default for MeshOptions {
    /// 128 triangles (3·V + 3·F ≈ 590 numbers of data size), steps of up to 5 % of
    /// the shape's extent.
    fn default() -> Self {
        MeshOptions {
            max_faces: 128,
            max_error: 0.05,
        }
    }
}

/// Meshes every irregular leaf of `root` that has none (see the module docs);
/// returns how many were meshed. Errors name the leaf whose grid cannot be meshed.
pub fn mesh_irregulars(root: &mut Node, opts: &MeshOptions) -> Result<usize> {
    let mut n = 0;
    visit(root, path::ROOT, opts, &mut n)?;
    Ok(n)
}

fn visit(node: &mut Node, at: &str, opts: &MeshOptions, n: &mut usize) -> Result<()> {
    match node {
        Node::Split(l, r) => {
            visit(l, &path::child(at, "0"), opts, n)?;
            visit(r, &path::child(at, "1"), opts, n)
        }
        Node::Similar(c, _) => visit(c, &path::child(at, "s"), opts, n),
        Node::Shape(leaf) => {
            if let Shape::Irregular(g) = &mut leaf.shape {
                if g.mesh.is_none() {
                    let m = marching_cubes(&g.occupancy, g.resolution, &g.bbox, OCCUPANCY_ISO)
                        .map_err(|e| TreeError::invalid(at, format!("irregular mesh: {e}")))?;
                    g.mesh = Some(Arc::new(simplify(&m, opts.max_faces, opts.max_error)));
                    *n += 1;
                }
            }
            Ok(())
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::node::{Irregular, SimilarParams};
    use crate::shape_data_size;
    use bridgerecon_geom::{Aabb, Cuboid};

    fn tower() -> Irregular {
        let r = 16;
        let mut occ = vec![0.0f32; r * r * r];
        // two legs and a cross beam
        for z in 0..16 {
            for y in 6..10 {
                for x in (2..5).chain(11..14) {
                    occ[x + r * (y + r * z)] = 0.9;
                }
            }
        }
        for z in 10..12 {
            for y in 6..10 {
                for x in 2..14 {
                    occ[x + r * (y + r * z)] = 0.9;
                }
            }
        }
        let bbox = Aabb {
            min: [-0.1, -0.05, -0.5],
            max: [0.1, 0.05, 0.3],
        };
        Irregular::new(bbox, [r, r, r], occ)
    }

    #[test]
    fn irregular_leaves_get_small_meshes_and_cuboids_stay() {
        let cub = Node::shape(Cuboid {
            a: [0.0; 3],
            b: [1.0, 0.0, 0.0],
            w: 0.1,
            h: 0.1,
        });
        let mut t = Node::split(
            cub.clone(),
            Node::similar(
                Node::shape(Shape::Irregular(tower())),
                SimilarParams::Translate1D {
                    count: 2,
                    distance: 1.0,
                    dir: [1.0, 0.0, 0.0],
                },
            ),
        );
        let grid_size = shape_data_size(&Shape::Irregular(tower()));
        assert_eq!(grid_size, 6 + 4096);
        assert_eq!(mesh_irregulars(&mut t, &MeshOptions::default()).unwrap(), 1);
        let Node::Split(l, r) = &t else { panic!() };
        assert_eq!(**l, cub);
        let Node::Similar(c, _) = &**r else { panic!() };
        let Node::Shape(leaf) = &**c else { panic!() };
        let Shape::Irregular(g) = &leaf.shape else {
            panic!()
        };
        let m = g.mesh.as_ref().unwrap();
        assert!(
            !m.faces.is_empty() && m.faces.len() <= 128,
            "{}",
            m.faces.len()
        );
        // inside the shape's box, and far smaller than the grid
        for v in &m.vertices {
            for (k, x) in v.iter().enumerate() {
                assert!(*x >= g.bbox.min[k] - 1e-9 && *x <= g.bbox.max[k] + 1e-9);
            }
        }
        assert!(shape_data_size(&leaf.shape) < grid_size / 5);
        // a second call has nothing left to do
        assert_eq!(mesh_irregulars(&mut t, &MeshOptions::default()).unwrap(), 0);
    }
}
