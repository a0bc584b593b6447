//! Triangle-mesh simplification: quadric-error edge collapse (meshoptimizer's
//! `meshopt_simplify`), for the meshes marching cubes makes of irregular shapes.
//!
//! Marching cubes over a 16³ occupancy grid gives a tower ~1,000 triangles, most of
//! them on flat faces; as a grid the same shape is 4,102 numbers of the model's data
//! size. [`simplify`] collapses edges in order of the quadric error they add until
//! the mesh has at most `target_faces` triangles (or the next collapse would move
//! the surface by more than `max_error`, relative to the mesh's extent), keeps the
//! border of an open mesh fixed, and drops the vertices no face uses.

use crate::TriMesh;

/// `mesh` simplified to at most `target_faces` triangles where that moves the surface
/// by at most `max_error` of its extent (the largest side of its bounding box);
/// see the module docs. A mesh already that small comes back unchanged;
/// deterministic.
pub fn simplify(mesh: &TriMesh, target_faces: usize, max_error: f32) -> TriMesh {
    if mesh.faces.len() <= target_faces || mesh.vertices.is_empty() {
        return mesh.clone();
    }
    let positions: Vec<[f32; 3]> = mesh
        .vertices
        .iter()
        .map(|v| [v[0] as f32, v[1] as f32, v[2] as f32])
        .collect();
    let indices: Vec<u32> = mesh.faces.iter().flatten().copied().collect();
    let kept = meshopt::simplify_decoder(
        &indices,
        &positions,
        target_faces * 3,
        max_error,
        meshopt::SimplifyOptions::LockBorder,
        None,
    );
    // the vertices the faces still use, in first-use order
    let mut remap = vec![u32::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    let mut faces = Vec::with_capacity(kept.len() / 3);
    for f in kept.chunks_exact(3) {
        let mut g = [0u32; 3];
        for (k, &i) in f.iter().enumerate() {
            let r = &mut remap[i as usize];
            if *r == u32::MAX {
                *r = vertices.len() as u32;
                vertices.push(mesh.vertices[i as usize]);
            }
            g[k] = *r;
        }
        faces.push(g);
    }
    TriMesh { vertices, faces }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::marching_cubes::marching_cubes;
    use crate::Aabb;

    /// Marching cubes of a solid box inside a 16³ grid.
    fn block() -> TriMesh {
        let n = 16;
        let mut g = vec![0.0f32; n * n * n];
        for z in 2..14 {
            for y in 4..12 {
                for x in 3..13 {
                    g[x + n * (y + n * z)] = 1.0;
                }
            }
        }
        let bbox = Aabb {
            min: [0.0, 0.0, 0.0],
            max: [16.0, 16.0, 16.0],
        };
        marching_cubes(&g, [n, n, n], &bbox, 0.5).unwrap()
    }

    fn volume(m: &TriMesh) -> f64 {
        m.faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| m.vertices[i as usize]);
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum()
    }

    #[test]
    fn a_marching_cubes_block_keeps_its_volume_in_few_faces() {
        let m = block();
        assert!(m.faces.len() > 500, "{}", m.faces.len());
        let s = simplify(&m, 64, 0.05);
        assert!(
            s.faces.len() <= 64 && s.faces.len() >= 12,
            "{}",
            s.faces.len()
        );
        assert!(s.vertices.len() < m.vertices.len());
        // every vertex used, indices in range, volume within 2 %
        let mut used = vec![false; s.vertices.len()];
        for f in &s.faces {
            for &i in f {
                used[i as usize] = true;
            }
        }
        assert!(used.iter().all(|u| *u));
        let (v0, v1) = (volume(&m), volume(&s));
        assert!(v0 > 0.0 && ((v1 - v0) / v0).abs() < 0.02, "{v0} {v1}");
        // the same input gives the same mesh; a small mesh is left as it is
        assert_eq!(simplify(&m, 64, 0.05), s);
        assert_eq!(simplify(&s, 1000, 0.05), s);
    }

    #[test]
    fn the_error_bound_stops_the_collapse() {
        let m = block();
        let tight = simplify(&m, 4, 1e-6);
        let loose = simplify(&m, 4, 1.0);
        assert!(tight.faces.len() > loose.faces.len());
    }
}
