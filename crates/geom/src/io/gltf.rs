//! glTF 2.0 / GLB mesh reading for evaluation input: every triangle primitive of the
//! default scene, with node transforms applied, converted from glTF's y-up to the
//! z-up world: `(x, y, z)_world = (x, -z, y)_glTF`. bridgerecon's own `.glb` files
//! place the z-up world under a root node that applies the inverse, so reading one
//! back gives world coordinates.

use crate::{GeomError, Result, TriMesh};
use nalgebra::{Matrix4, Vector4};
use std::path::Path;

/// Reads all triangles of a `.gltf` or `.glb` file into one mesh in the z-up world.
pub fn read_gltf(path: &Path) -> Result<TriMesh> {
    let (doc, buffers, _images) = gltf::import(path).map_err(|e| match e {
        gltf::Error::Io(io) => GeomError::io(path, io),
        other => GeomError::parse(path, "glTF", other.to_string()),
    })?;
    let mut mesh = TriMesh::default();
    let scene = doc.default_scene().or_else(|| doc.scenes().next());
    let roots: Vec<gltf::Node> = match scene {
        Some(s) => s.nodes().collect(),
        None => doc.nodes().collect(),
    };
    let y_up_to_z_up = Matrix4::new(
        1.0, 0.0, 0.0, 0.0, //
        0.0, 0.0, -1.0, 0.0, //
        0.0, 1.0, 0.0, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    );
    let mut stack: Vec<(gltf::Node, Matrix4<f64>)> =
        roots.into_iter().map(|n| (n, y_up_to_z_up)).collect();
    let mut visited = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visited += 1;
        if visited > 10_000_000 {
            return Err(GeomError::parse(
                path,
                "nodes",
                "node hierarchy too large or cyclic",
            ));
        }
        let local = Matrix4::from_fn(|r, c| node.transform().matrix()[c][r] as f64);
        let world = parent * local;
        if let Some(m) = node.mesh() {
            for prim in m.primitives() {
                if prim.mode() != gltf::mesh::Mode::Triangles {
                    continue;
                }
                let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
                let Some(pos) = reader.read_positions() else {
                    continue;
                };
                let base = mesh.vertices.len() as u32;
                let mut count = 0u32;
                for p in pos {
                    let v = world * Vector4::new(p[0] as f64, p[1] as f64, p[2] as f64, 1.0);
                    mesh.vertices.push([v.x, v.y, v.z]);
                    count += 1;
                }
                match reader.read_indices() {
                    Some(ix) => {
                        let ix: Vec<u32> = ix.into_u32().collect();
                        for t in ix.chunks_exact(3) {
                            if t.iter().any(|&k| k >= count) {
                                return Err(GeomError::parse(
                                    path,
                                    format!("mesh {:?}", m.name().unwrap_or("")),
                                    "index out of range",
                                ));
                            }
                            mesh.faces.push([base + t[0], base + t[1], base + t[2]]);
                        }
                    }
                    None => {
                        for k in (0..count.saturating_sub(2)).step_by(3) {
                            mesh.faces.push([base + k, base + k + 1, base + k + 2]);
                        }
                    }
                }
            }
        }
        for c in node.children() {
            stack.push((c, world));
        }
    }
    Ok(mesh)
}
