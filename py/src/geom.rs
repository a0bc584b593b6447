//! Bindings for bridgerecon-geom: Chamfer, point/mesh I/O, sampling, cameras, COLMAP.

use crate::errors;
use bridgerecon_geom as geom;
use geom::chamfer::{ChamferOptions, Precision};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// `(vertices (V, 3) f64, faces (F, 3) u32)`.
type MeshArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<u32>>);

/// Copies an (N, 3) float32 or float64 array into f64 triples.
pub fn points_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f64; 3]>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        return triples(a.shape(), a.as_array().iter().copied(), what);
    }
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f32>>() {
        return triples(a.shape(), a.as_array().iter().map(|&v| v as f64), what);
    }
    Err(errors::invalid(format!(
        "{what}: expected a numpy array of shape (N, 3) and dtype float32 or float64"
    )))
}

fn triples(shape: &[usize], it: impl Iterator<Item = f64>, what: &str) -> PyResult<Vec<[f64; 3]>> {
    if shape.len() != 2 || shape[1] != 3 {
        return Err(errors::invalid(format!(
            "{what}: expected shape (N, 3), got {shape:?}"
        )));
    }
    let flat: Vec<f64> = it.collect();
    Ok(flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// (N, 3) float64 array from triples.
pub fn points_out<'py>(py: Python<'py>, pts: &[[f64; 3]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = pts.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat)
        .reshape([pts.len(), 3])
        .expect("length is 3 × N")
}

/// chamfer(a, b, *, thresholds=(0.05, 0.1, 0.25), precision="f32") -> dict
///
/// Symmetric Chamfer distance (Euclidean, not squared) between point clouds `a`
/// (N, 3) and `b` (M, 3), float32 or float64, in the clouds' units (metres), with the
/// directional means, the squared variant, Hausdorff and F-score at each threshold —
/// all from one pass. Releases the GIL.
#[pyfunction]
#[pyo3(signature = (a, b, *, thresholds = vec![0.05, 0.1, 0.25], precision = "f32"))]
fn chamfer<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
    thresholds: Vec<f64>,
    precision: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let precision = match precision {
        "f32" => Precision::F32,
        "f64" => Precision::F64,
        other => {
            return Err(errors::invalid(format!(
                "precision must be \"f32\" or \"f64\", got {other:?}"
            )))
        }
    };
    let a = points_arg(a, "a")?;
    let b = points_arg(b, "b")?;
    let opts = ChamferOptions {
        thresholds,
        precision,
    };
    let r = py
        .detach(|| geom::chamfer(&a, &b, &opts))
        .map_err(errors::geom)?;
    let d = PyDict::new(py);
    d.set_item("n_a", r.n_a)?;
    d.set_item("n_b", r.n_b)?;
    d.set_item("chamfer", r.chamfer)?;
    d.set_item("accuracy", r.accuracy)?;
    d.set_item("completeness", r.completeness)?;
    d.set_item("chamfer_squared", r.chamfer_squared)?;
    d.set_item("hausdorff", r.hausdorff)?;
    d.set_item("max_a_to_b", r.max_a_to_b)?;
    d.set_item("max_b_to_a", r.max_b_to_a)?;
    let fs: Vec<Bound<'py, PyDict>> = r
        .fscores
        .iter()
        .map(|f| {
            let x = PyDict::new(py);
            x.set_item("tau", f.tau)?;
            x.set_item("precision", f.precision)?;
            x.set_item("recall", f.recall)?;
            x.set_item("fscore", f.fscore)?;
            Ok(x)
        })
        .collect::<PyResult<_>>()?;
    d.set_item("fscores", fs)?;
    d.set_item("build_seconds", r.build_seconds)?;
    d.set_item("query_seconds", r.query_seconds)?;
    Ok(d)
}

/// read_points(path) -> dict(positions=(N,3) f64, colors=(N,3) u8 | None, normals=(N,3) f32 | None)
///
/// Reads PLY, LAS/LAZ (or the vertices of OBJ/glTF/GLB).
#[pyfunction]
fn read_points<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let c = py
        .detach(|| geom::io::read_points(&path))
        .map_err(errors::geom)?;
    let d = PyDict::new(py);
    d.set_item("positions", points_out(py, &c.positions))?;
    match &c.colors {
        Some(col) => {
            let flat: Vec<u8> = col.iter().flatten().copied().collect();
            d.set_item(
                "colors",
                PyArray1::from_vec(py, flat).reshape([col.len(), 3])?,
            )?
        }
        None => d.set_item("colors", py.None())?,
    }
    match &c.normals {
        Some(n) => {
            let flat: Vec<f32> = n.iter().flatten().copied().collect();
            d.set_item(
                "normals",
                PyArray1::from_vec(py, flat).reshape([n.len(), 3])?,
            )?
        }
        None => d.set_item("normals", py.None())?,
    }
    Ok(d)
}

/// read_mesh(path) -> (vertices (V,3) f64, faces (F,3) u32). PLY, OBJ, glTF or GLB
/// (glTF's y-up converted to the z-up world).
#[pyfunction]
fn read_mesh<'py>(py: Python<'py>, path: PathBuf) -> PyResult<MeshArrays<'py>> {
    let m = py
        .detach(|| geom::io::read_mesh(&path))
        .map_err(errors::geom)?;
    let flat: Vec<u32> = m.faces.iter().flatten().copied().collect();
    Ok((
        points_out(py, &m.vertices),
        PyArray1::from_vec(py, flat).reshape([m.faces.len(), 3])?,
    ))
}

fn faces_arg(faces: PyReadonlyArray2<'_, i64>) -> PyResult<Vec<[u32; 3]>> {
    let s = faces.shape();
    if s.len() != 2 || s[1] != 3 {
        return Err(errors::invalid(format!(
            "faces: expected shape (F, 3), got {s:?}"
        )));
    }
    let v: Vec<i64> = faces.as_array().iter().copied().collect();
    v.chunks_exact(3)
        .map(|c| {
            let t = |x: i64| {
                u32::try_from(x)
                    .map_err(|_| errors::invalid(format!("faces: index {x} out of range")))
            };
            Ok([t(c[0])?, t(c[1])?, t(c[2])?])
        })
        .collect()
}

/// write_ply(path, positions, faces=None, *, ascii=False, double=False)
///
/// Writes a point cloud or (with `faces`, int64 (F, 3)) a mesh; written to a temporary
/// name and renamed when complete.
#[pyfunction]
#[pyo3(signature = (path, positions, faces = None, *, ascii = false, double = false))]
fn write_ply(
    py: Python<'_>,
    path: PathBuf,
    positions: &Bound<'_, PyAny>,
    faces: Option<PyReadonlyArray2<'_, i64>>,
    ascii: bool,
    double: bool,
) -> PyResult<()> {
    use geom::io::ply::{PlyEncoding, PlyScalar, PlyWriteOptions};
    let pts = points_arg(positions, "positions")?;
    let opts = PlyWriteOptions {
        encoding: if ascii {
            PlyEncoding::Ascii
        } else {
            PlyEncoding::BinaryLittleEndian
        },
        scalar: if double {
            PlyScalar::F64
        } else {
            PlyScalar::F32
        },
    };
    match faces {
        Some(f) => {
            let mesh = geom::TriMesh {
                vertices: pts,
                faces: faces_arg(f)?,
            };
            py.detach(|| geom::io::ply::write_ply_mesh(&path, &mesh, opts))
        }
        None => {
            let c = geom::PointCloud::from_positions(pts);
            py.detach(|| geom::io::ply::write_ply_cloud(&path, &c, opts))
        }
    }
    .map_err(errors::geom)
}

/// sample_surface(vertices (V,3), faces (F,3) int64, n, seed) -> (n, 3) f64
///
/// Area-weighted uniform samples on the mesh surface; same seed, same points.
#[pyfunction]
fn sample_surface<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    faces: PyReadonlyArray2<'py, i64>,
    n: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let mesh = geom::TriMesh {
        vertices: points_arg(vertices, "vertices")?,
        faces: faces_arg(faces)?,
    };
    let pts = py
        .detach(|| geom::sample::sample_surface(&mesh, n, seed))
        .map_err(errors::geom)?;
    Ok(points_out(py, &pts))
}

pub(crate) fn camera_arg(
    model: &str,
    width: u64,
    height: u64,
    params: Vec<f64>,
) -> PyResult<geom::Camera> {
    let m = geom::CameraModel::from_name(model).ok_or_else(|| {
        let names: Vec<&str> = geom::CameraModel::all().iter().map(|m| m.name()).collect();
        errors::invalid(format!(
            "unknown camera model {model:?}; supported: {}",
            names.join(", ")
        ))
    })?;
    geom::Camera::new(0, m, width, height, params).map_err(errors::geom)
}

/// project(model, width, height, params, points_cam (N,3)) -> (N,2) f64 pixels
///
/// Camera-frame points to distorted pixels with COLMAP's model; points with z <= 0
/// give NaN.
#[pyfunction]
fn project<'py>(
    py: Python<'py>,
    model: &str,
    width: u64,
    height: u64,
    params: Vec<f64>,
    points_cam: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let cam = camera_arg(model, width, height, params)?;
    let pts = points_arg(points_cam, "points_cam")?;
    let flat: Vec<f64> = pts
        .iter()
        .flat_map(|p| cam.cam_to_pixel(*p).unwrap_or([f64::NAN; 2]))
        .collect();
    PyArray1::from_vec(py, flat).reshape([pts.len(), 2])
}

/// unproject(model, width, height, params, pixels (N,2)) -> (N,2) undistorted normalised coordinates
#[pyfunction]
fn unproject<'py>(
    py: Python<'py>,
    model: &str,
    width: u64,
    height: u64,
    params: Vec<f64>,
    pixels: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let cam = camera_arg(model, width, height, params)?;
    let s = pixels.shape();
    if s.len() != 2 || s[1] != 2 {
        return Err(errors::invalid(format!(
            "pixels: expected shape (N, 2), got {s:?}"
        )));
    }
    let v: Vec<f64> = pixels.as_array().iter().copied().collect();
    let flat: Vec<f64> = v
        .chunks_exact(2)
        .flat_map(|c| cam.pixel_to_cam([c[0], c[1]]))
        .collect();
    PyArray1::from_vec(py, flat).reshape([s[0], 2])
}

/// read_colmap(path) -> dict with "cameras", "images", "points3D" (lists of dicts)
///
/// Reads a COLMAP sparse model folder (text or binary).
#[pyfunction]
fn read_colmap<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let r = py
        .detach(|| geom::Reconstruction::read(&path))
        .map_err(errors::geom)?;
    recon_to_py(py, &r)
}

fn recon_to_py<'py>(py: Python<'py>, r: &geom::Reconstruction) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let cams: Vec<Bound<'py, PyDict>> = r
        .cameras
        .values()
        .map(|c| {
            let x = PyDict::new(py);
            x.set_item("id", c.id)?;
            x.set_item("model", c.model.name())?;
            x.set_item("width", c.width)?;
            x.set_item("height", c.height)?;
            x.set_item("params", c.params.clone())?;
            Ok(x)
        })
        .collect::<PyResult<_>>()?;
    let imgs: Vec<Bound<'py, PyDict>> = r
        .images
        .values()
        .map(|im| {
            let x = PyDict::new(py);
            x.set_item("id", im.id)?;
            x.set_item("qvec", im.qvec.to_vec())?;
            x.set_item("tvec", im.tvec.to_vec())?;
            x.set_item("camera_id", im.camera_id)?;
            x.set_item("name", &im.name)?;
            let xy: Vec<f64> = im.points2d.iter().flat_map(|p| p.xy).collect();
            x.set_item(
                "xys",
                PyArray1::from_vec(py, xy).reshape([im.points2d.len(), 2])?,
            )?;
            let ids: Vec<i64> = im
                .points2d
                .iter()
                .map(|p| p.point3d_id.map(|v| v as i64).unwrap_or(-1))
                .collect();
            x.set_item("point3D_ids", PyArray1::from_vec(py, ids))?;
            Ok(x)
        })
        .collect::<PyResult<_>>()?;
    let ids: Vec<u64> = r.points3d.keys().copied().collect();
    let xyz: Vec<[f64; 3]> = r.points3d.values().map(|p| p.xyz).collect();
    let rgb: Vec<u8> = r.points3d.values().flat_map(|p| p.rgb).collect();
    let err: Vec<f64> = r.points3d.values().map(|p| p.error).collect();
    let tracks: Vec<Vec<(u32, u32)>> = r.points3d.values().map(|p| p.track.clone()).collect();
    let p = PyDict::new(py);
    p.set_item("ids", PyArray1::from_vec(py, ids))?;
    p.set_item("xyz", points_out(py, &xyz))?;
    p.set_item("rgb", PyArray1::from_vec(py, rgb).reshape([xyz.len(), 3])?)?;
    p.set_item("error", PyArray1::from_vec(py, err))?;
    p.set_item("tracks", tracks)?;
    d.set_item("cameras", cams)?;
    d.set_item("images", imgs)?;
    d.set_item("points3D", p)?;
    d.set_item("rig_files", r.rig_files.clone())?;
    Ok(d)
}

/// open_workspace(path) -> dict(root, sparse_dir, sparse_format, images_dir, dense_ply, found, missing, warnings, model)
#[pyfunction]
fn open_workspace<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let ws = py
        .detach(|| geom::Workspace::open(&path))
        .map_err(errors::geom)?;
    let d = PyDict::new(py);
    d.set_item("root", ws.root.clone())?;
    d.set_item("sparse_dir", ws.sparse_dir.clone())?;
    d.set_item(
        "sparse_format",
        format!("{:?}", ws.sparse_format).to_lowercase(),
    )?;
    d.set_item("images_dir", ws.images_dir.clone())?;
    d.set_item("dense_ply", ws.dense_ply.clone())?;
    d.set_item("found", ws.report.found.clone())?;
    d.set_item("missing", ws.report.missing.clone())?;
    d.set_item("warnings", ws.report.warnings.clone())?;
    d.set_item("model", recon_to_py(py, &ws.reconstruction)?)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(chamfer, m)?)?;
    m.add_function(wrap_pyfunction!(read_points, m)?)?;
    m.add_function(wrap_pyfunction!(read_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(write_ply, m)?)?;
    m.add_function(wrap_pyfunction!(sample_surface, m)?)?;
    m.add_function(wrap_pyfunction!(project, m)?)?;
    m.add_function(wrap_pyfunction!(unproject, m)?)?;
    m.add_function(wrap_pyfunction!(read_colmap, m)?)?;
    m.add_function(wrap_pyfunction!(open_workspace, m)?)?;
    m.add_function(wrap_pyfunction!(convert_colmap, m)?)?;
    Ok(())
}

/// convert_colmap(src, dst, fmt) — read a sparse model, write it as "text" or "binary".
#[pyfunction]
pub fn convert_colmap(py: Python<'_>, src: PathBuf, dst: PathBuf, fmt: &str) -> PyResult<()> {
    let f = match fmt {
        "text" => geom::colmap::ModelFormat::Text,
        "binary" => geom::colmap::ModelFormat::Binary,
        other => {
            return Err(errors::invalid(format!(
                "fmt must be \"text\" or \"binary\", got {other:?}"
            )))
        }
    };
    py.detach(|| geom::Reconstruction::read(&src).and_then(|r| r.write(&dst, f)))
        .map_err(errors::geom)
}
