//! LAS/LAZ reading (x y z, rgb where present) through the pure-Rust `las` crate.

use crate::{GeomError, PointCloud, Result};
use std::path::Path;

/// Reads every point of a LAS or LAZ file: positions in metres (scale and offset
/// applied, f64), colours (16-bit LAS colours scaled to 8 bits) when the point format
/// has them.
pub fn read_las(path: &Path) -> Result<PointCloud> {
    let mut reader = las::Reader::from_path(path).map_err(|e| las_err(path, e))?;
    let data = reader.read_all().map_err(|e| las_err(path, e))?;
    let positions: Vec<[f64; 3]> = data
        .x()
        .zip(data.y())
        .zip(data.z())
        .map(|((x, y), z)| [x, y, z])
        .collect();
    if let Some(i) = positions
        .iter()
        .position(|p| !p.iter().all(|v| v.is_finite()))
    {
        return Err(GeomError::parse(
            path,
            format!("point {i}"),
            "non-finite coordinate",
        ));
    }
    let colors = data.rgb().map(|it| {
        let c: Vec<(u16, u16, u16)> = it.collect();
        // LAS colours are 16-bit; files that store 8-bit values in them are detected.
        let eight_bit = c.iter().all(|&(r, g, b)| r <= 255 && g <= 255 && b <= 255);
        c.iter()
            .map(|&(r, g, b)| [r, g, b].map(|v| if eight_bit { v as u8 } else { (v >> 8) as u8 }))
            .collect()
    });
    Ok(PointCloud {
        positions,
        colors,
        normals: None,
    })
}

fn las_err(path: &Path, e: las::Error) -> GeomError {
    match e {
        las::Error::Io(io) => GeomError::io(path, io),
        other => GeomError::parse(path, "header", other.to_string()),
    }
}
