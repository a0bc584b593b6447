//! OBJ (one group per component) and PLY (one mesh, a component id per face).
//! Both in world coordinates (COLMAP frame, z up, metres), f64 precision.

use crate::model::{component_mesh, node_name};
use crate::Result;
use bridgerecon_tree::Component;
use std::path::Path;

/// OBJ names cannot hold whitespace (it becomes `_`) or `#` (a comment: `@`).
fn obj_name(c: &Component) -> String {
    node_name(c)
        .chars()
        .map(|ch| match ch {
            '#' => '@',
            ch if ch.is_whitespace() => '_',
            ch => ch,
        })
        .collect()
}

/// Writes a Wavefront OBJ: an object and group `o`/`g <family>_<path>[@copies]` per
/// component (tools split on either), its
/// closed mesh (cylinders with `cylinder_segments` sides, irregular shapes from their
/// mesh or marching cubes), faces counter-clockwise seen from outside. Atomic
/// (temporary file + rename). Errors name the component that cannot be meshed.
pub fn write_obj(path: &Path, components: &[Component], cylinder_segments: usize) -> Result<()> {
    let meshes = components
        .iter()
        .map(|c| component_mesh(c, cylinder_segments))
        .collect::<Result<Vec<_>>>()?;
    crate::atomic::write_atomic(path, |w| {
        writeln!(w, "# bridgerecon-export {}", env!("CARGO_PKG_VERSION"))?;
        writeln!(
            w,
            "# COLMAP world frame, z up, metres; {} components",
            components.len()
        )?;
        let mut base = 1usize;
        for (c, m) in components.iter().zip(&meshes) {
            let name = obj_name(c);
            writeln!(w, "o {name}")?;
            writeln!(w, "g {name}")?;
            for v in &m.vertices {
                writeln!(w, "v {} {} {}", v[0], v[1], v[2])?;
            }
            for f in &m.faces {
                writeln!(
                    w,
                    "f {} {} {}",
                    f[0] as usize + base,
                    f[1] as usize + base,
                    f[2] as usize + base
                )?;
            }
            base += m.vertices.len();
        }
        Ok(())
    })
}

/// Writes a binary little-endian PLY mesh of all components: `vertex` (double x, y,
/// z) and `face` (`list uchar int vertex_indices`, `int component` = the component
/// id). Atomic (temporary file + rename).
pub fn write_ply(path: &Path, components: &[Component], cylinder_segments: usize) -> Result<()> {
    let meshes = components
        .iter()
        .map(|c| component_mesh(c, cylinder_segments))
        .collect::<Result<Vec<_>>>()?;
    let nv: usize = meshes.iter().map(|m| m.vertices.len()).sum();
    let nf: usize = meshes.iter().map(|m| m.faces.len()).sum();
    if nv > i32::MAX as usize {
        return Err(crate::ExportError::TooLarge(format!(
            "{nv} vertices do not fit PLY int indices"
        )));
    }
    crate::atomic::write_atomic(path, |w| {
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment bridgerecon-export {}\n\
             comment COLMAP world frame, z up, metres\n\
             element vertex {nv}\nproperty double x\nproperty double y\nproperty double z\n\
             element face {nf}\nproperty list uchar int vertex_indices\nproperty int component\n\
             end_header\n",
            env!("CARGO_PKG_VERSION")
        )?;
        for m in &meshes {
            for v in &m.vertices {
                for x in v {
                    w.write_all(&x.to_le_bytes())?;
                }
            }
        }
        let mut base = 0i32;
        for (c, m) in components.iter().zip(&meshes) {
            for f in &m.faces {
                w.write_all(&[3u8])?;
                for &i in f {
                    w.write_all(&(i as i32 + base).to_le_bytes())?;
                }
                w.write_all(&(c.id as i32).to_le_bytes())?;
            }
            base += m.vertices.len() as i32;
        }
        Ok(())
    })
}
