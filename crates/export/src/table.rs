//! `components.csv`: one row per component.

use crate::model::{check_component, length, node_name, volume};
use crate::Result;
use bridgerecon_tree::{Component, Shape};
use std::path::Path;

/// The CSV header.
pub const CSV_HEADER: &str = "id,kind,family,path,name,ax,ay,az,bx,by,bz,w,h,radius,length,volume";

fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The CSV text (RFC 4180, `\n` line ends): columns [`CSV_HEADER`]. World metres:
/// endpoints `a`, `b` (axis endpoints; an irregular shape's placed box min/max
/// corners), section `w`, `h` (cuboids), `radius` (cylinders), `length` (m), `volume`
/// (m³; irregular: occupied voxels). Empty cells where a column does not apply.
pub fn components_csv(components: &[Component]) -> Result<String> {
    let mut out = String::with_capacity(64 + 160 * components.len());
    out.push_str(CSV_HEADER);
    out.push('\n');
    for c in components {
        check_component(c)?;
        let (a, b) = c.world.endpoints();
        let (w, h, r) = match &c.world {
            Shape::Cuboid(q) => (q.w.to_string(), q.h.to_string(), String::new()),
            Shape::Cylinder(y) => (String::new(), String::new(), y.r.to_string()),
            Shape::Irregular(_) => (String::new(), String::new(), String::new()),
        };
        let row = [
            c.id.to_string(),
            c.kind.name().to_string(),
            quote(&c.family),
            quote(&c.path),
            quote(&node_name(c)),
            a[0].to_string(),
            a[1].to_string(),
            a[2].to_string(),
            b[0].to_string(),
            b[1].to_string(),
            b[2].to_string(),
            w,
            h,
            r,
            length(&c.world).to_string(),
            volume(&c.world).to_string(),
        ];
        out.push_str(&row.join(","));
        out.push('\n');
    }
    Ok(out)
}

/// Writes [`components_csv`] to `path` (atomic).
pub fn write_components_csv(path: &Path, components: &[Component]) -> Result<()> {
    let text = components_csv(components)?;
    crate::atomic::write_atomic(path, |w| w.write_all(text.as_bytes()))
}
