//! What every writer needs from a component: checks, its world mesh, its volume,
//! its display name, and its family colour.

use crate::{ExportError, Result};
use bridgerecon_geom::{marching_cubes::marching_cubes, TriMesh};
use bridgerecon_tree::{Component, Irregular, Shape};

/// The iso level used for occupancy grids without a mesh (occupancy in `[0, 1]`).
pub const OCCUPANCY_ISO: f32 = bridgerecon_tree::OCCUPANCY_ISO;

/// Checks a name (family, tree path, title): not empty, no control characters.
pub fn check_name(what: &str, name: &str) -> Result<()> {
    if name.is_empty() {
        return Err(ExportError::Name {
            what: what.to_string(),
            message: "is empty".to_string(),
        });
    }
    if let Some(c) = name.chars().find(|c| c.is_control()) {
        return Err(ExportError::Name {
            what: what.to_string(),
            message: format!("{name:?} holds the control character {c:?}"),
        });
    }
    Ok(())
}

/// A name from raw bytes (e.g. a family label read from a foreign file): must be
/// valid UTF-8 and pass [`check_name`]; the error gives the offending byte offset.
pub fn name_from_bytes(what: &str, bytes: &[u8]) -> Result<String> {
    let s = std::str::from_utf8(bytes).map_err(|e| ExportError::Name {
        what: what.to_string(),
        message: format!(
            "is not valid UTF-8 (bad byte at offset {}: {:?})",
            e.valid_up_to(),
            String::from_utf8_lossy(bytes)
        ),
    })?;
    check_name(what, s)?;
    Ok(s.to_string())
}

fn finite3(p: [f64; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// Checks a component's world shape and names; the error names its id and tree path.
pub fn check_component(c: &Component) -> Result<()> {
    check_name(&format!("component {} family", c.id), &c.family)?;
    check_name(&format!("component {} tree path", c.id), &c.path)?;
    let axis = |a: [f64; 3], b: [f64; 3]| -> Result<()> {
        if !(finite3(a) && finite3(b)) {
            return Err(ExportError::component(
                c,
                format!("non-finite endpoints a = {a:?}, b = {b:?}"),
            ));
        }
        let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
        if l.is_nan() || l <= 0.0 {
            return Err(ExportError::component(
                c,
                format!("zero-length axis: a = b = {a:?}"),
            ));
        }
        Ok(())
    };
    match &c.world {
        Shape::Cuboid(q) => {
            axis(q.a, q.b)?;
            if !(q.w.is_finite() && q.h.is_finite() && q.w > 0.0 && q.h > 0.0) {
                return Err(ExportError::component(
                    c,
                    format!(
                        "cuboid section must be positive, got w = {}, h = {}",
                        q.w, q.h
                    ),
                ));
            }
        }
        Shape::Cylinder(y) => {
            axis(y.a, y.b)?;
            if !(y.r.is_finite() && y.r > 0.0) {
                return Err(ExportError::component(
                    c,
                    format!("cylinder radius must be positive, got r = {}", y.r),
                ));
            }
        }
        Shape::Irregular(g) => {
            let n: usize = g.resolution.iter().product();
            if n == 0 || g.occupancy.len() != n {
                return Err(ExportError::component(
                    c,
                    format!(
                        "occupancy grid has {} values for resolution {:?}",
                        g.occupancy.len(),
                        g.resolution
                    ),
                ));
            }
            let det = g.placement.determinant();
            if !(det.is_finite() && det != 0.0) {
                return Err(ExportError::component(
                    c,
                    format!("irregular placement is singular (det = {det})"),
                ));
            }
        }
    }
    Ok(())
}

/// The display name of a component: `"<family> <path>[#copies]"`, e.g.
/// `"cable /1/s/0#3"`. Unique within one assembly.
pub fn node_name(c: &Component) -> String {
    format!("{} {}", c.family, c.name())
}

/// An irregular shape's mesh in the frame it is placed in: its carried mesh, or
/// marching cubes over its occupancy (iso [`OCCUPANCY_ISO`]); placement applied,
/// faces flipped for mirroring placements so they stay outward.
pub fn irregular_mesh(c: &Component, g: &Irregular) -> Result<TriMesh> {
    if let Some(m) = g.placed_mesh() {
        return Ok(m);
    }
    let local = marching_cubes(&g.occupancy, g.resolution, &g.bbox, OCCUPANCY_ISO)
        .map_err(|e| ExportError::component(c, e.to_string()))?;
    let flip = g.placement.determinant() < 0.0;
    Ok(TriMesh {
        vertices: local
            .vertices
            .iter()
            .map(|&v| g.placement.apply(v))
            .collect(),
        faces: local
            .faces
            .iter()
            .map(|f| if flip { [f[0], f[2], f[1]] } else { *f })
            .collect(),
    })
}

/// A component's closed world mesh (cylinders with `segments` sides).
pub fn component_mesh(c: &Component, segments: usize) -> Result<TriMesh> {
    check_component(c)?;
    match &c.world {
        Shape::Cuboid(q) => q
            .to_mesh()
            .map_err(|e| ExportError::component(c, e.to_string())),
        Shape::Cylinder(y) => y
            .to_mesh(segments)
            .map_err(|e| ExportError::component(c, e.to_string())),
        Shape::Irregular(g) => irregular_mesh(c, g),
    }
}

/// The axis length (m): `|b − a|` for cuboids and cylinders, the placed box
/// diagonal for irregular shapes.
pub fn length(shape: &Shape) -> f64 {
    let (a, b) = shape.endpoints();
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
}

/// The volume (m³): `w·h·L`, `π r² L`, or for irregular shapes the occupied voxels
/// (`value >= 0.5`) times the placed voxel volume.
pub fn volume(shape: &Shape) -> f64 {
    match shape {
        Shape::Cuboid(q) => q.volume(),
        Shape::Cylinder(y) => y.volume(),
        Shape::Irregular(g) => {
            let e = g.bbox.extent();
            let n: usize = g.resolution.iter().product();
            let voxel = e[0] * e[1] * e[2] / n.max(1) as f64;
            let inside = g.occupancy.iter().filter(|&&v| v >= OCCUPANCY_ISO).count();
            inside as f64 * voxel * g.placement.determinant().abs()
        }
    }
}

/// A stable colour per family name (linear RGB in `[0, 1]`): a few well-known
/// families get fixed colours, others a hue from a hash of the name.
pub fn family_color(family: &str) -> [f32; 3] {
    let fixed: &[(&str, [f32; 3])] = &[
        ("deck", [0.50, 0.52, 0.56]),
        ("girder", [0.45, 0.47, 0.52]),
        ("chord", [0.80, 0.25, 0.15]),
        ("tower", [0.60, 0.55, 0.45]),
        ("pier", [0.55, 0.50, 0.40]),
        ("cable", [0.10, 0.35, 0.85]),
        ("hanger", [0.15, 0.65, 0.80]),
        ("beam", [0.85, 0.60, 0.10]),
    ];
    if let Some((_, c)) = fixed.iter().find(|(n, _)| *n == family) {
        return *c;
    }
    // FNV-1a → hue; fixed saturation and value.
    let mut h: u32 = 0x811c_9dc5;
    for b in family.bytes() {
        h ^= u32::from(b);
        h = h.wrapping_mul(0x0100_0193);
    }
    let hue = (h % 360) as f32 / 60.0;
    let (s, v) = (0.65f32, 0.8f32);
    let c = v * s;
    let x = c * (1.0 - (hue % 2.0 - 1.0).abs());
    let (r, g, b) = match hue as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r + m, g + m, b + m]
}
