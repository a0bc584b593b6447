//! Readers and writers: PLY, LAS/LAZ, OBJ, glTF/GLB.
//!
//! [`read_points`] and [`read_mesh`] pick the format from the file extension.

pub mod gltf;
pub mod las;
pub mod obj;
pub mod ply;

use crate::{GeomError, PointCloud, Result, TriMesh};
use std::path::Path;

fn ext(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Reads a point cloud from PLY, LAS or LAZ (by extension). A PLY or mesh file's
/// vertices are its points.
pub fn read_points(path: &Path) -> Result<PointCloud> {
    match ext(path).as_str() {
        "ply" => Ok(ply::read_ply(path)?.cloud),
        "las" | "laz" => las::read_las(path),
        "obj" => Ok(PointCloud::from_positions(obj::read_obj(path)?.vertices)),
        "glb" | "gltf" => Ok(PointCloud::from_positions(gltf::read_gltf(path)?.vertices)),
        other => Err(GeomError::Unsupported {
            path: path.to_path_buf(),
            message: format!(
                "unknown point-cloud extension {other:?}: expected .ply, .las, .laz, .obj, .glb or .gltf"
            ),
        }),
    }
}

/// Reads a triangle mesh from PLY, OBJ, glTF or GLB (by extension).
pub fn read_mesh(path: &Path) -> Result<TriMesh> {
    match ext(path).as_str() {
        "ply" => {
            let d = ply::read_ply(path)?;
            Ok(TriMesh {
                vertices: d.cloud.positions,
                faces: d.faces,
            })
        }
        "obj" => obj::read_obj(path),
        "glb" | "gltf" => gltf::read_gltf(path),
        other => Err(GeomError::Unsupported {
            path: path.to_path_buf(),
            message: format!(
                "unknown mesh extension {other:?}: expected .ply, .obj, .glb or .gltf"
            ),
        }),
    }
}

/// True when the file's extension is a mesh format that carries faces (PLY may or may not).
pub fn is_mesh_format(path: &Path) -> bool {
    matches!(ext(path).as_str(), "obj" | "glb" | "gltf")
}
