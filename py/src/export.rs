//! Bindings for bridgerecon-export: a tree (+ OBB) to .glb / OBJ / PLY /
//! components.csv / viewer page, and geom's marching cubes over occupancy grids.
//! Thin: arguments are converted, the GIL is released, the crates do the work.

use bridgerecon_export as export;
use bridgerecon_tree::{AssembleOptions, TreeDoc, TreeError};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::PathBuf;

use crate::errors;

fn tree_err(e: TreeError) -> PyErr {
    let msg = e.to_string();
    match e {
        TreeError::Syntax { .. } | TreeError::Schema { .. } => errors::format(msg),
        TreeError::Invalid { .. } => errors::invalid(msg),
    }
}

fn export_err(e: export::ExportError) -> PyErr {
    use export::ExportError as E;
    let msg = e.to_string();
    match e {
        E::Io { .. } => errors::file(msg),
        E::TreeJson(_) => errors::format(msg),
        E::Geom(g) => errors::geom(g),
        E::Tree(t) => tree_err(t),
        _ => errors::invalid(msg),
    }
}

/// Tree JSON text from a `str` or Python objects (`json.dumps`, NaN/Inf refused).
fn json_text(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(s.to_str()?.to_string());
    }
    let kw = PyDict::new(obj.py());
    kw.set_item("allow_nan", false)?;
    match PyModule::import(obj.py(), "json")?.call_method("dumps", (obj,), Some(&kw)) {
        Ok(s) => s.extract::<String>(),
        Err(e) => Err(errors::invalid(format!(
            "tree: cannot encode as tree JSON (NaN/Inf are not allowed): {}",
            e.value(obj.py())
        ))),
    }
}

/// export_tree(tree, obb=None, *, glb=None, obj=None, ply=None, csv=None, html=None,
///             title="bridgerecon", compact=False, cylinder_segments=24,
///             exact=True) -> dict
///
/// Assembles `tree` (tree JSON text, or the same structure as Python objects) with
/// the OBB `obb` (7 numbers `(tx, ty, rz, dx, dy, tz, dz)` or a dict; default: the
/// document's `"obb"`; neither is an `InvalidInputError`) and writes each file whose
/// path is given: `glb` (glTF 2.0 binary), `obj`, `ply`, `csv` (components.csv),
/// `html` (the self-contained viewer page; needs no `glb`). World frame (COLMAP, z
/// up), metres. `exact=False` merges near-equal translation distances first (the
/// inference setting). Returns `{"components": n, "glb_bytes": size or None,
/// "names": [node names]}`. Releases the GIL.
#[pyfunction]
#[pyo3(signature = (tree, obb=None, *, glb=None, obj=None, ply=None, csv=None, html=None,
                    title="bridgerecon".to_string(), compact=false, cylinder_segments=24, exact=true))]
#[allow(clippy::too_many_arguments)]
fn export_tree<'py>(
    py: Python<'py>,
    tree: &Bound<'py, PyAny>,
    obb: Option<&Bound<'py, PyAny>>,
    glb: Option<PathBuf>,
    obj: Option<PathBuf>,
    ply: Option<PathBuf>,
    csv: Option<PathBuf>,
    html: Option<PathBuf>,
    title: String,
    compact: bool,
    cylinder_segments: usize,
    exact: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let text = json_text(tree)?;
    let frame = crate::tree::obb_arg(obb)?;
    let (n, glb_len, names) = py
        .detach(|| -> export::Result<(usize, Option<u64>, Vec<String>)> {
            let doc = TreeDoc::from_json_str(&text)?;
            let opts = if exact {
                AssembleOptions::exact()
            } else {
                AssembleOptions::default()
            };
            let comps = export::world_components(&doc, frame, &opts, "tree")?;
            let gopts = export::GlbOptions {
                extras: if compact {
                    export::NodeExtras::Compact
                } else {
                    export::NodeExtras::Full
                },
                cylinder_segments,
                ..export::GlbOptions::default()
            };
            let mut glb_len = None;
            if glb.is_some() || html.is_some() {
                let bytes = export::glb_bytes(&comps, &gopts)?;
                if let Some(p) = &glb {
                    export::write_glb(p, &comps, &gopts)?;
                    glb_len = Some(bytes.len() as u64);
                }
                if let Some(p) = &html {
                    export::write_viewer_html(p, &bytes, Some(&text), &title)?;
                }
            }
            if let Some(p) = &obj {
                export::write_obj(p, &comps, cylinder_segments)?;
            }
            if let Some(p) = &ply {
                export::write_ply(p, &comps, cylinder_segments)?;
            }
            if let Some(p) = &csv {
                export::write_components_csv(p, &comps)?;
            }
            let names = comps.iter().map(export::node_name).collect();
            Ok((comps.len(), glb_len, names))
        })
        .map_err(export_err)?;
    let d = PyDict::new(py);
    d.set_item("components", n)?;
    d.set_item("glb_bytes", glb_len)?;
    d.set_item("names", names)?;
    Ok(d)
}

/// marching_cubes(grid, bbox_min, bbox_max, iso=0.5) -> (vertices (V, 3) float64,
///                                                      faces (F, 3) uint32)
///
/// geom's marching cubes over an occupancy (or signed) grid: `grid` is a float32
/// array of shape `(nz, ny, nx)` (x fastest in memory, the layout of tree's
/// irregular occupancy), samples at the voxel centres of the box
/// `[bbox_min, bbox_max]` (metres); inside is `value >= iso`. The mesh is closed,
/// welded, with outward counter-clockwise faces (closed at the box too).
#[pyfunction]
#[pyo3(signature = (grid, bbox_min, bbox_max, iso=0.5))]
fn marching_cubes<'py>(
    py: Python<'py>,
    grid: PyReadonlyArray3<'py, f32>,
    bbox_min: [f64; 3],
    bbox_max: [f64; 3],
    iso: f32,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let shape = grid.shape();
    let dims = [shape[2], shape[1], shape[0]];
    let data: Vec<f32> = match grid.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => grid.as_array().iter().copied().collect(),
    };
    let bbox = bridgerecon_geom::Aabb {
        min: bbox_min,
        max: bbox_max,
    };
    let m = py
        .detach(|| bridgerecon_geom::marching_cubes::marching_cubes(&data, dims, &bbox, iso))
        .map_err(errors::geom)?;
    let nv = m.vertices.len();
    let nf = m.faces.len();
    let v = PyArray1::from_vec(py, m.vertices.into_iter().flatten().collect::<Vec<f64>>())
        .reshape([nv, 3])?;
    let f = PyArray1::from_vec(py, m.faces.into_iter().flatten().collect::<Vec<u32>>())
        .reshape([nf, 3])?;
    Ok((v.into_any(), f.into_any()))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(export_tree, m)?)?;
    m.add_function(wrap_pyfunction!(marching_cubes, m)?)?;
    m.add("EXPORT_CSV_HEADER", export::CSV_HEADER)?;
    Ok(())
}
