//! Bindings for bridgerecon-roi: sphere filter, bird / front views, the 7-DoF box
//! (crop, inside, bridge-local frame, IoU, loss), the classical box estimate and mask
//! splatting. Training calls exactly these kernels, so a view or mask rasterised for
//! training is byte-for-byte the one rasterised at inference.
//!
//! Conventions: points are (N, 3) float32/float64 world metres; boxes are
//! `[tx, ty, rz, dx, dy, tz, dz]` (centre, yaw about z in radians, full extents);
//! images are float32 in [0, 1], row-major (H, W) or (C, H, W). Every call releases
//! the GIL for its kernel.

use crate::errors;
use crate::geom::points_arg;
use bridgerecon_geom::camera::{Camera, CameraModel};
use bridgerecon_roi as roi;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyUserWarning;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use roi::{Obb2, Obb7, RasterOptions, RoiError, Sphere, View};

/// Maps a roi error onto the exception tree.
fn err(e: RoiError) -> PyErr {
    match e {
        RoiError::Geom(g) => errors::geom(g),
        other => errors::invalid(other.to_string()),
    }
}

fn points_out<'py>(py: Python<'py>, pts: &[[f64; 3]]) -> PyResult<Bound<'py, PyAny>> {
    Ok(crate::geom::points_out(py, pts).into_any())
}

fn obb7_arg(v: Vec<f64>) -> PyResult<Obb7> {
    Obb7::from_slice(&v).map_err(err)
}

fn view_dict<'py>(py: Python<'py>, v: &View) -> PyResult<Bound<'py, PyDict>> {
    let (h, w) = (v.map.height, v.map.width);
    let mut flat = v.density.clone();
    let channels = if let Some(hc) = &v.height {
        flat.extend_from_slice(hc);
        2
    } else {
        1
    };
    let d = PyDict::new(py);
    d.set_item(
        "image",
        PyArray1::from_vec(py, flat).reshape([channels, h, w])?,
    )?;
    let m = PyDict::new(py);
    m.set_item("origin", v.map.origin.to_vec())?;
    m.set_item("pixel_size", v.map.pixel_size)?;
    m.set_item("width", w)?;
    m.set_item("height", h)?;
    d.set_item("map", m)?;
    d.set_item("depth_range", v.depth_range.to_vec())?;
    d.set_item("points_in_image", v.points_in_image)?;
    Ok(d)
}

/// sphere_filter(points, k=1.0) -> dict(points=(M,3) f64, keep=(N,) bool, center=(3,), sigma, k, radius)
///
/// Keeps the points with ‖p − μ‖ < kσ, σ the RMS distance to the mean μ.
#[pyfunction]
#[pyo3(signature = (points, k = 1.0))]
fn sphere_filter<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    k: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let pts = points_arg(points, "points")?;
    let (s, kept, keep) = py
        .detach(|| {
            roi::sphere_filter(&pts, k).map(|(s, kept)| {
                let keep = s.mask(&pts);
                (s, kept, keep)
            })
        })
        .map_err(err)?;
    let d = PyDict::new(py);
    d.set_item("points", points_out(py, &kept)?)?;
    d.set_item("keep", PyArray1::from_vec(py, keep))?;
    d.set_item("center", PyArray1::from_vec(py, s.center.to_vec()))?;
    d.set_item("sigma", s.sigma)?;
    d.set_item("k", s.k)?;
    d.set_item("radius", s.radius())?;
    Ok(d)
}

fn sphere_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Sphere>> {
    let Some(o) = obj else { return Ok(None) };
    if o.is_none() {
        return Ok(None);
    }
    let d = o
        .cast::<PyDict>()
        .map_err(|_| errors::invalid("sphere: expected the dict returned by sphere_filter"))?;
    let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(k)?
            .ok_or_else(|| errors::invalid(format!("sphere: missing key {k:?}")))
    };
    let c: Vec<f64> = get("center")?.extract()?;
    if c.len() != 3 {
        return Err(errors::invalid("sphere: center must have 3 values"));
    }
    Ok(Some(Sphere {
        center: [c[0], c[1], c[2]],
        sigma: get("sigma")?.extract()?,
        k: get("k")?.extract()?,
    }))
}

/// bird_view(points, width=1024, height=1024, *, sphere=None, height_channel=False, log_density=False) -> dict
///
/// Projects along world z. Returns `image` (C, H, W) float32 in [0, 1] (channel 0:
/// density = count / max count; channel 1, if asked: highest z per pixel over
/// `depth_range`), `map` (`origin` = world (x, y) of the top-left image corner,
/// `pixel_size` metres; x = origin[0] + u·s, y = origin[1] − v·s for continuous pixel
/// (u, v), pixel centres at +0.5), `depth_range`, `points_in_image`. With `sphere` (the
/// dict from sphere_filter) the image covers the sphere's square; otherwise the
/// points' bounds with a 2 % margin.
#[pyfunction]
#[pyo3(signature = (points, width = 1024, height = 1024, *, sphere = None, height_channel = false, log_density = false))]
fn bird_view<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    width: usize,
    height: usize,
    sphere: Option<&Bound<'py, PyAny>>,
    height_channel: bool,
    log_density: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let pts = points_arg(points, "points")?;
    let s = sphere_arg(sphere)?;
    let opts = RasterOptions {
        width,
        height,
        height_channel,
        log_density,
    };
    let v = py
        .detach(|| roi::bird_view(&pts, s.as_ref(), &opts))
        .map_err(err)?;
    view_dict(py, &v)
}

/// front_view(points, footprint, width=1024, height=1024, *, z_range=None, height_channel=False, log_density=False) -> dict
///
/// The points inside the 2D box `footprint` = [tx, ty, rz, dx, dy], projected along
/// the box's local y onto (x_local, z): `map` relates pixels to (x_local metres
/// along the box from its centre, z metres). Channel 1: largest local y over
/// [−dy/2, dy/2]. `z_range` defaults to the z range of the points inside.
#[pyfunction]
#[pyo3(signature = (points, footprint, width = 1024, height = 1024, *, z_range = None, height_channel = false, log_density = false))]
#[allow(clippy::too_many_arguments)]
fn front_view<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    footprint: Vec<f64>,
    width: usize,
    height: usize,
    z_range: Option<[f64; 2]>,
    height_channel: bool,
    log_density: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let pts = points_arg(points, "points")?;
    let fp = Obb2::from_slice(&footprint).map_err(err)?;
    let opts = RasterOptions {
        width,
        height,
        height_channel,
        log_density,
    };
    let v = py
        .detach(|| roi::front_view(&pts, &fp, z_range, &opts))
        .map_err(err)?;
    view_dict(py, &v)
}

/// obb_crop(points, obb) -> (M, 3) f64: the points inside the closed box, input order.
#[pyfunction]
fn obb_crop<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = points_arg(points, "points")?;
    let b = obb7_arg(obb)?;
    let out = py.detach(|| b.crop(&pts));
    points_out(py, &out)
}

/// obb_inside(points, obb) -> (N,) bool.
#[pyfunction]
fn obb_inside<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = points_arg(points, "points")?;
    let b = obb7_arg(obb)?;
    let out = py.detach(|| b.inside(&pts));
    Ok(PyArray1::from_vec(py, out).into_any())
}

/// ground_mask(points, obb, cell=0.02, band=0.02, bottom=0.1) -> (N,) bool: the points
/// (world metres) that lie on the ground inside the box (roi's ground_mask in the box's
/// local frame: in a grid cell whose lowest point is in the box's bottom `bottom`, the
/// points within `band` above it; lengths in box heights).
#[pyfunction]
#[pyo3(signature = (points, obb, cell=0.02, band=0.02, bottom=0.1))]
fn ground_mask<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
    cell: f64,
    band: f64,
    bottom: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = points_arg(points, "points")?;
    let b = obb7_arg(obb)?;
    let opts = roi::GroundOptions { cell, band, bottom };
    let out = py.detach(|| roi::ground_mask(&b.points_to_local(&pts), &opts));
    Ok(PyArray1::from_vec(py, out).into_any())
}

/// refine_box(points, obb, widen=1.5, range=0.06, step=0.001, q=0.005, width_density=0.05) -> dict | None:
/// roi's refine_yaw — the box turned (by at most `range` radians, in steps of `step`)
/// to where the points above the ground around it (world metres, the whole cloud) are
/// most concentrated across (a 64-bin histogram), its width and lateral centre set to
/// the outermost of 128 strips along the bridge with a cell (of 64 along it) holding
/// `width_density` of the fullest cell's points (with `width_density=0`, to their
/// `q` / `1 - q` quantiles), searched within `widen` times its width. Returns {"obb": [tx, ty, rz,
/// dx, dy, tz, dz], "yaw_change", "width_before", "width_after", "points"}, or None when
/// too few points lie above the ground or the options are not usable.
#[pyfunction]
#[pyo3(signature = (points, obb, widen=1.5, range=0.06, step=0.001, q=0.005, width_density=0.05))]
#[allow(clippy::too_many_arguments)]
fn refine_box<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
    widen: f64,
    range: f64,
    step: f64,
    q: f64,
    width_density: f64,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let pts = points_arg(points, "points")?;
    let b = obb7_arg(obb)?;
    let opts = roi::RefineOptions {
        widen,
        range,
        step,
        q,
        width_density,
        ..roi::RefineOptions::default()
    };
    let Some(r) = py.detach(|| roi::refine_yaw(&b, &pts, &opts)) else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("obb", r.obb.to_array().to_vec())?;
    d.set_item("yaw_change", r.yaw_change)?;
    d.set_item("width_before", r.width_before)?;
    d.set_item("width_after", r.width_after)?;
    d.set_item("points", r.points)?;
    Ok(Some(d))
}

/// refine_length(points, obb, max_grow=0.3, band=0.03, density=0.15, beside=0.3) -> dict | None:
/// roi's refine_length — the box grown along its axis (by at most `max_grow` of its
/// length per end, in hundredths of it) to where the deck's points (world metres, the
/// whole cloud) end: slices at the deck level (±`band` box heights) holding at least
/// `density` of the middle half's median slice within the box's width and fewer than
/// `beside` of that beside it. Returns {"obb", "grown": [metres at -x, at +x],
/// "deck_level", "slice_points"}, or None when no deck level is found or the options
/// are not usable.
#[pyfunction]
#[pyo3(signature = (points, obb, max_grow=0.3, band=0.03, density=0.15, beside=0.3))]
fn refine_length<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
    max_grow: f64,
    band: f64,
    density: f64,
    beside: f64,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let pts = points_arg(points, "points")?;
    let b = obb7_arg(obb)?;
    let opts = roi::LengthOptions {
        max_grow,
        band,
        density,
        beside,
        ..roi::LengthOptions::default()
    };
    let Some(r) = py.detach(|| roi::refine_length(&b, &pts, &opts)) else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("obb", r.obb.to_array().to_vec())?;
    d.set_item("grown", r.grown.to_vec())?;
    d.set_item("deck_level", r.deck_level)?;
    d.set_item("slice_points", r.slice_points)?;
    Ok(Some(d))
}

/// `obb` turned onto the long axis of the points above the ground (world metres, the
/// whole cloud; those in the square of side max(dx, dy) about the box's centre) when
/// that axis lies more than `min_angle` radians off the box's length and their
/// variance ratio along / across it is at least `min_ratio`, about its centre (its
/// extents and heights kept). Returns {"obb", "yaw_change", "ratio",
/// "points"}, or None when the box is not turned.
#[pyfunction]
#[pyo3(signature = (points, obb, min_angle=std::f64::consts::FRAC_PI_4, min_ratio=1.5))]
fn refine_axis<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
    min_angle: f64,
    min_ratio: f64,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let pts = points_arg(points, "points")?;
    let b = obb7_arg(obb)?;
    let opts = roi::AxisOptions {
        min_angle,
        min_ratio,
        ..roi::AxisOptions::default()
    };
    let Some(r) = py.detach(|| roi::refine_axis(&b, &pts, &opts)) else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("obb", r.obb.to_array().to_vec())?;
    d.set_item("yaw_change", r.yaw_change)?;
    d.set_item("ratio", r.ratio)?;
    d.set_item("points", r.points)?;
    Ok(Some(d))
}

/// `obb` with its top set to the highest column top of `points` (world metres, the
/// whole cloud) over its footprint: `along` × `across` columns, each column's top its
/// `k`-th highest point between the box's bottom and `reach` box heights above its
/// top. Returns {"obb", "top_before", "top_after", "columns"}, or None when no column
/// holds `k` points or the options are not usable.
#[pyfunction]
#[pyo3(signature = (points, obb, along=64, across=8, k=4, reach=2.0))]
fn refine_top<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
    along: usize,
    across: usize,
    k: usize,
    reach: f64,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    let pts = points_arg(points, "points")?;
    let b = obb7_arg(obb)?;
    let opts = roi::TopOptions {
        along,
        across,
        k,
        reach,
    };
    let Some(r) = py.detach(|| roi::refine_top(&b, &pts, &opts)) else {
        return Ok(None);
    };
    let d = PyDict::new(py);
    d.set_item("obb", r.obb.to_array().to_vec())?;
    d.set_item("top_before", r.top_before)?;
    d.set_item("top_after", r.top_after)?;
    d.set_item("columns", r.columns)?;
    Ok(Some(d))
}

/// `local` (N, 3) as f32 and the box's half length and half width in local units
/// (`dx / 2dz`, `dy / 2dz`): the arguments of roi's close-ups.
fn local_in_box(local: &Bound<'_, PyAny>, obb: Vec<f64>) -> PyResult<(Vec<[f32; 3]>, f64, f64)> {
    let pts = points_arg(local, "local")?
        .iter()
        .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
        .collect();
    let a = obb7_arg(obb)?.to_array();
    Ok((pts, 0.5 * a[3] / a[6], 0.5 * a[4] / a[6]))
}

/// probe_points(local, obb, n=512, seed=0) -> (K, n, 3) float32: roi's probes, the
/// encoder's close-ups — `local` (N, 3) in the bridge-local normalised frame of `obb`
/// (`obb_to_local`), the slabs across the bridge at `PROBE_POSITIONS` (K = 4) of its
/// half length, each as long as the box is wide, `n` points each normalised to the
/// slab (zeros for an empty slab).
#[pyfunction]
#[pyo3(signature = (local, obb, n=512, seed=0))]
fn probe_points<'py>(
    py: Python<'py>,
    local: &Bound<'py, PyAny>,
    obb: Vec<f64>,
    n: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyAny>> {
    let (pts, hx, hy) = local_in_box(local, obb)?;
    let k = roi::PROBE_POSITIONS.len();
    let out = py
        .detach(|| roi::probe_points(&pts, hx, hy, &roi::PROBE_POSITIONS, n, seed))
        .map_err(err)?;
    Ok(PyArray1::from_vec(py, out).reshape([k, n, 3])?.into_any())
}

/// deck_piers(local, obb) -> (cells (12, 2048) float32, band (z_lo, z_hi)): roi's
/// deck piers — `local` (N, 3) in the bridge-local normalised frame of `obb`; the
/// points that are not ground under and in the deck's band, folded about x = 0 into
/// 2048 columns along the half length: 8 rows for the eighths of the clearance under
/// the band, then 4 for the quarters of the band, upwards (all zeros and (0, 0) with
/// no deck).
#[pyfunction]
fn deck_piers<'py>(
    py: Python<'py>,
    local: &Bound<'py, PyAny>,
    obb: Vec<f64>,
) -> PyResult<(Bound<'py, PyAny>, (f64, f64))> {
    let (pts, hx, hy) = local_in_box(local, obb)?;
    let out = py.detach(|| roi::deck_piers(&pts, hx, hy)).map_err(err)?;
    Ok((
        PyArray1::from_vec(py, out.cells)
            .reshape([roi::PIER_ROWS, roi::PIER_LENGTH])?
            .into_any(),
        (out.band[0], out.band[1]),
    ))
}

/// deck_strip(local, obb) -> (96, 512) float32: roi's deck strip — `local` (N, 3) in
/// the bridge-local normalised frame of `obb`; the points of the deck's band (the
/// heights that reach along the whole bridge, above the terrain), folded about x = 0
/// into 512 columns along the half length: 32 rows up the band (channels 0..32), and
/// 32 across the box for the band's lower half (32..64) and its upper half (64..96),
/// scaled as the profile.
#[pyfunction]
fn deck_strip<'py>(
    py: Python<'py>,
    local: &Bound<'py, PyAny>,
    obb: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let (pts, hx, hy) = local_in_box(local, obb)?;
    let out = py.detach(|| roi::deck_strip(&pts, hx, hy)).map_err(err)?;
    Ok(PyArray1::from_vec(py, out)
        .reshape([roi::STRIP_PLANES * roi::STRIP_ROWS, roi::STRIP_LENGTH])?
        .into_any())
}

/// profile_view(local, obb) -> (32, 64) float32: roi's profile — `local` (N, 3) in
/// the bridge-local normalised frame of `obb`, folded about x = 0 into 64 columns along
/// the half length, each a 16-cell histogram up (channels 0..16) and across (16..32),
/// scaled by a quarter of the mean non-empty cell (any density gives the same view).
#[pyfunction]
fn profile_view<'py>(
    py: Python<'py>,
    local: &Bound<'py, PyAny>,
    obb: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let (pts, hx, hy) = local_in_box(local, obb)?;
    let out = py.detach(|| roi::profile_view(&pts, hx, hy)).map_err(err)?;
    Ok(PyArray1::from_vec(py, out)
        .reshape([2 * roi::PROFILE_BINS, roi::PROFILE_BINS_X])?
        .into_any())
}

/// obb_to_local(points, obb) -> (N, 3) f64: world metres to the bridge-local normalised
/// frame (origin at the box centre, x along the box, z up, scaled by 1/dz).
#[pyfunction]
fn obb_to_local<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = points_arg(points, "points")?;
    let b = obb7_arg(obb)?;
    let out = py.detach(|| b.points_to_local(&pts));
    points_out(py, &out)
}

/// obb_to_world(points, obb) -> (N, 3) f64: the inverse of obb_to_local.
#[pyfunction]
fn obb_to_world<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = points_arg(points, "points")?;
    let b = obb7_arg(obb)?;
    let out = py.detach(|| b.points_to_world(&pts));
    points_out(py, &out)
}

/// Rows of a (N, k) float64 array, or one row from a 1-D sequence; `true` when batched.
fn rows_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<(Vec<Vec<f64>>, bool)> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        let s = a.shape().to_vec();
        let flat: Vec<f64> = a.as_array().iter().copied().collect();
        let k = s[1].max(1);
        return Ok((flat.chunks(k).map(<[f64]>::to_vec).collect(), true));
    }
    let v: Vec<f64> = obj.extract().map_err(|_| {
        errors::invalid(format!(
            "{what}: expected a sequence of floats or a (N, k) float64 array"
        ))
    })?;
    Ok((vec![v], false))
}

fn scalar_or_batch<'py>(
    py: Python<'py>,
    v: Vec<f64>,
    batched: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if batched {
        Ok(PyArray1::from_vec(py, v).into_any())
    } else {
        Ok(v.first()
            .copied()
            .unwrap_or(f64::NAN)
            .into_pyobject(py)?
            .into_any())
    }
}

/// obb_iou(a, b) -> float | (N,) f64: exact 3D IoU of yawed boxes (7,) or batches (N, 7).
#[pyfunction]
fn obb_iou<'py>(
    py: Python<'py>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let (ra, ba) = rows_arg(a, "a")?;
    let (rb, bb) = rows_arg(b, "b")?;
    if ra.len() != rb.len() {
        return Err(errors::invalid(format!(
            "obb_iou: {} boxes in a, {} in b",
            ra.len(),
            rb.len()
        )));
    }
    let out = py
        .detach(|| -> roi::Result<Vec<f64>> {
            ra.iter()
                .zip(&rb)
                .map(|(x, y)| Obb7::from_slice(x)?.iou(&Obb7::from_slice(y)?))
                .collect()
        })
        .map_err(err)?;
    scalar_or_batch(py, out, ba || bb)
}

/// obb_loss(pred, gt) -> float | (N,) f64: the paper's ‖(pred − gt) / gt‖₂ per box, any
/// parameter count (5: bird step, 2: front step, 7: whole box).
#[pyfunction]
fn obb_loss<'py>(
    py: Python<'py>,
    pred: &Bound<'py, PyAny>,
    gt: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let (rp, bp) = rows_arg(pred, "pred")?;
    let (rg, bg) = rows_arg(gt, "gt")?;
    if rp.len() != rg.len() {
        return Err(errors::invalid(format!(
            "obb_loss: {} predictions, {} ground truths",
            rp.len(),
            rg.len()
        )));
    }
    let out: Vec<f64> = rp
        .iter()
        .zip(&rg)
        .map(|(p, g)| roi::obb_loss(p, g))
        .collect::<roi::Result<_>>()
        .map_err(err)?;
    scalar_or_batch(py, out, bp || bg)
}

/// estimate_obb_classical(points, *, k=None, xy_trim=0.0, z_quantiles=(0.001, 0.999)) -> (7,) f64
///
/// Minimum-area rectangle of the (x, y) hull (rotating calipers) and z quantiles;
/// canonical (dx >= dy, rz in (−π/2, π/2]). With `k`, the sphere filter runs first.
#[pyfunction]
#[pyo3(signature = (points, *, k = None, xy_trim = 0.0, z_quantiles = (0.001, 0.999)))]
fn estimate_obb_classical<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    k: Option<f64>,
    xy_trim: f64,
    z_quantiles: (f64, f64),
) -> PyResult<Bound<'py, PyAny>> {
    let pts = points_arg(points, "points")?;
    let est = roi::ClassicalEstimator {
        xy_trim,
        z_quantiles: [z_quantiles.0, z_quantiles.1],
    };
    let b = py
        .detach(|| match k {
            Some(k) => roi::sphere_filter(&pts, k).and_then(|(_, kept)| est.estimate(&kept)),
            None => est.estimate(&pts),
        })
        .map_err(err)?;
    Ok(PyArray1::from_vec(py, b.to_array().to_vec()).into_any())
}

/// A view from a dict with `model`, `width`, `height`, `params`, `qvec` (qw, qx, qy, qz,
/// world-to-camera), `tvec` and optionally `name` (the keys of read_colmap's camera
/// and image dicts merged).
fn view_arg(obj: &Bound<'_, PyAny>, index: usize) -> PyResult<roi::CameraView> {
    let d = obj.cast::<PyDict>().map_err(|_| {
        errors::invalid(format!(
            "view {index}: expected a dict with model, width, height, params, qvec, tvec"
        ))
    })?;
    let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(k)?
            .ok_or_else(|| errors::invalid(format!("view {index}: missing key {k:?}")))
    };
    let name: String = match d.get_item("name")? {
        Some(n) => n.extract()?,
        None => format!("view {index}"),
    };
    let model: String = get("model")?.extract()?;
    let m = CameraModel::from_name(&model).ok_or_else(|| {
        let names: Vec<&str> = CameraModel::all().iter().map(|m| m.name()).collect();
        errors::invalid(format!(
            "view {name:?}: unknown camera model {model:?}; supported: {}",
            names.join(", ")
        ))
    })?;
    let cam = Camera::new(
        0,
        m,
        get("width")?.extract()?,
        get("height")?.extract()?,
        get("params")?.extract()?,
    )
    .map_err(errors::geom)?;
    let q: [f64; 4] = get("qvec")?.extract()?;
    let t: [f64; 3] = get("tvec")?.extract()?;
    roi::CameraView::new(name, cam, q, t).map_err(err)
}

/// project_points(points, view) -> (N, 2) f64: native-resolution pixels (COLMAP
/// convention, distortion included); NaN where not visible.
#[pyfunction]
fn project_points<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    view: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = points_arg(points, "points")?;
    let v = view_arg(view, 0)?;
    let flat: Vec<f64> = py.detach(|| {
        pts.iter()
            .flat_map(|p| v.project(p).unwrap_or([f64::NAN; 2]))
            .collect()
    });
    Ok(PyArray1::from_vec(py, flat)
        .reshape([pts.len(), 2])?
        .into_any())
}

/// splat_mask(points, view, width=None, height=None) -> (H, W) float32 in [0, 1]
///
/// Projects the points with the full camera model and splats bilinearly, directly at
/// `width × height` (default: the camera's size; equivalent to scaling fx, cx by
/// width/W and fy, cy by height/H). Raises InvalidInputError naming the view when it
/// sees none of the points.
#[pyfunction]
#[pyo3(signature = (points, view, width = None, height = None))]
fn splat_mask<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    view: &Bound<'py, PyAny>,
    width: Option<usize>,
    height: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    mask_call(py, points, view, width, height, roi::splat_mask)
}

/// splat_masks(points, views, width, height, *, on_empty="error") -> (V, H, W) float32
///
/// Masks for every view (a list of view dicts) in parallel. A view that sees none of
/// the points raises InvalidInputError naming it, or with `on_empty="warn"` gets an
/// all-zero mask and a UserWarning naming it.
#[pyfunction]
#[pyo3(signature = (points, views, width, height, *, on_empty = "error"))]
fn splat_masks<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    views: &Bound<'py, PyList>,
    width: usize,
    height: usize,
    on_empty: &str,
) -> PyResult<Bound<'py, PyAny>> {
    masks_call(py, points, views, width, height, on_empty, roi::splat_masks)
}

/// occupancy_mask(points, view, width=None, height=None) -> (H, W) float32, 0 or 1
///
/// The binary foreground mask the networks see (training and inference): each
/// visible point marks the pixel it falls in, `(floor(u), floor(v))` at
/// `width × height`, and its 4 neighbours. Training samples store it as uint8
/// 0/255. Raises InvalidInputError naming the view when it sees none of the points.
#[pyfunction]
#[pyo3(signature = (points, view, width = None, height = None))]
fn occupancy_mask<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    view: &Bound<'py, PyAny>,
    width: Option<usize>,
    height: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    mask_call(py, points, view, width, height, roi::occupancy_mask)
}

type MaskFn = fn(&[[f64; 3]], &roi::CameraView, usize, usize) -> roi::Result<roi::Mask>;

/// One view's mask by `f` at `width × height` (default: the camera's size), (H, W).
fn mask_call<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    view: &Bound<'py, PyAny>,
    width: Option<usize>,
    height: Option<usize>,
    f: MaskFn,
) -> PyResult<Bound<'py, PyAny>> {
    let pts = points_arg(points, "points")?;
    let v = view_arg(view, 0)?;
    let w = width.unwrap_or(v.camera.width as usize);
    let h = height.unwrap_or(v.camera.height as usize);
    let m = py.detach(|| f(&pts, &v, w, h)).map_err(err)?;
    Ok(PyArray1::from_vec(py, m.data).reshape([h, w])?.into_any())
}

/// occupancy_masks(points, views, width, height, *, on_empty="error") -> (V, H, W)
/// float32, 0 or 1
///
/// Occupancy masks (see occupancy_mask) for every view in parallel; `on_empty` as
/// in splat_masks.
#[pyfunction]
#[pyo3(signature = (points, views, width, height, *, on_empty = "error"))]
fn occupancy_masks<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    views: &Bound<'py, PyList>,
    width: usize,
    height: usize,
    on_empty: &str,
) -> PyResult<Bound<'py, PyAny>> {
    masks_call(
        py,
        points,
        views,
        width,
        height,
        on_empty,
        roi::occupancy_masks,
    )
}

type MasksFn = fn(
    &[[f64; 3]],
    &[roi::CameraView],
    usize,
    usize,
    roi::EmptyViewPolicy,
) -> roi::Result<roi::MaskSet>;

/// The many-view mask bindings: arguments, the call without the GIL, warnings.
fn masks_call<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    views: &Bound<'py, PyList>,
    width: usize,
    height: usize,
    on_empty: &str,
    f: MasksFn,
) -> PyResult<Bound<'py, PyAny>> {
    let policy = match on_empty {
        "error" => roi::EmptyViewPolicy::Error,
        "warn" => roi::EmptyViewPolicy::Warn,
        other => {
            return Err(errors::invalid(format!(
                "on_empty must be \"error\" or \"warn\", got {other:?}"
            )))
        }
    };
    let pts = points_arg(points, "points")?;
    let vs: Vec<roi::CameraView> = views
        .iter()
        .enumerate()
        .map(|(i, v)| view_arg(&v, i))
        .collect::<PyResult<_>>()?;
    let set = py
        .detach(|| f(&pts, &vs, width, height, policy))
        .map_err(err)?;
    for w in &set.warnings {
        let cat = py.get_type::<PyUserWarning>();
        let msg = std::ffi::CString::new(w.to_string()).unwrap_or_default();
        PyErr::warn(py, &cat, &msg, 1)?;
    }
    let n = set.masks.len();
    let flat: Vec<f32> = set.masks.into_iter().flat_map(|m| m.data).collect();
    Ok(PyArray1::from_vec(py, flat)
        .reshape([n, height, width])?
        .into_any())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sphere_filter, m)?)?;
    m.add_function(wrap_pyfunction!(bird_view, m)?)?;
    m.add_function(wrap_pyfunction!(front_view, m)?)?;
    m.add_function(wrap_pyfunction!(obb_crop, m)?)?;
    m.add_function(wrap_pyfunction!(obb_inside, m)?)?;
    m.add_function(wrap_pyfunction!(ground_mask, m)?)?;
    m.add_function(wrap_pyfunction!(refine_box, m)?)?;
    m.add_function(wrap_pyfunction!(refine_length, m)?)?;
    m.add_function(wrap_pyfunction!(refine_top, m)?)?;
    m.add_function(wrap_pyfunction!(refine_axis, m)?)?;
    m.add_function(wrap_pyfunction!(probe_points, m)?)?;
    m.add_function(wrap_pyfunction!(profile_view, m)?)?;
    m.add_function(wrap_pyfunction!(deck_strip, m)?)?;
    m.add_function(wrap_pyfunction!(deck_piers, m)?)?;
    m.add_function(wrap_pyfunction!(obb_to_local, m)?)?;
    m.add_function(wrap_pyfunction!(obb_to_world, m)?)?;
    m.add_function(wrap_pyfunction!(obb_iou, m)?)?;
    m.add_function(wrap_pyfunction!(obb_loss, m)?)?;
    m.add_function(wrap_pyfunction!(estimate_obb_classical, m)?)?;
    m.add_function(wrap_pyfunction!(project_points, m)?)?;
    m.add_function(wrap_pyfunction!(splat_mask, m)?)?;
    m.add_function(wrap_pyfunction!(splat_masks, m)?)?;
    m.add_function(wrap_pyfunction!(occupancy_mask, m)?)?;
    m.add_function(wrap_pyfunction!(occupancy_masks, m)?)?;
    Ok(())
}
