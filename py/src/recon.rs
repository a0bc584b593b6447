//! Bindings for bridgerecon-recon and bridgerecon-nn: the whole reconstruction, model
//! bundle checks, and single network runs (for parity tests against Python
//! onnxruntime). Thin: arguments are converted, the GIL is released, the crates do
//! the work.
//!
//! ONNX Runtime: `ORT_DYLIB_PATH` when set, else the `onnxruntime` package this
//! Python imports (its `capi/libonnxruntime.so.1.*`), else the crate's own search.

use bridgerecon_nn::{Bundle, NnError};
use bridgerecon_recon::{ObbMode, ReconError, ReconOptions};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;

use crate::errors;

fn nn_err(e: NnError) -> PyErr {
    let msg = e.to_string();
    match e {
        NnError::Io { .. } => errors::file(msg),
        NnError::Bundle { .. } => errors::format(msg),
        _ => errors::invalid(msg),
    }
}

fn recon_err(e: ReconError) -> PyErr {
    let msg = e.to_string();
    match e {
        ReconError::Geom(g) => errors::geom(g),
        ReconError::Nn(n) => nn_err(n),
        ReconError::Image { .. } => errors::format(msg),
        ReconError::Output { .. } => errors::file(msg),
        _ => errors::invalid(msg),
    }
}

/// Points the runtime at the `onnxruntime` package Python sees, unless
/// `ORT_DYLIB_PATH` is set (takes effect before the first load only).
fn request_python_runtime(py: Python<'_>) -> PyResult<()> {
    if std::env::var_os("ORT_DYLIB_PATH").is_some() {
        return Ok(());
    }
    let spec =
        PyModule::import(py, "importlib.util")?.call_method1("find_spec", ("onnxruntime",))?;
    if spec.is_none() {
        return Ok(());
    }
    let locs = spec.getattr("submodule_search_locations")?;
    if locs.is_none() {
        return Ok(());
    }
    for loc in locs.try_iter()? {
        let dir: PathBuf = loc?.extract()?;
        if let Some(p) = bridgerecon_nn::lib_in_package(&dir) {
            bridgerecon_nn::request_library(p);
            break;
        }
    }
    Ok(())
}

fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    PyModule::import(py, "json")?.call_method1("loads", (text,))
}

/// reconstruct(workspace, out, model=None, views=None, points=None, obb="learned",
/// num_points=None, seed=0, mask_points=None, fit=True, fit_evaluations=None,
/// tighten=True, search=True, ground=True, refine_box=True, irregular_faces=128, compare_boxes=True,
/// snap_angle=0.2, refine_length=True, second_fit=False, duplicate_tolerance=0.02, fill=True,
/// snap_reflect_angle=0.8) -> dict
///
/// Runs the whole pipeline on a COLMAP workspace and writes `out/` (model.glb,
/// tree.json, components.csv, viewer.html, report.json); returns the report.
/// `obb` is "learned", "classical" or the path of a box JSON file (tx ty rz dx dy
/// tz dz) to use as given. `fit=False` keeps the decoder's numbers (no fit of the tree
/// to the cropped cloud); `fit_evaluations` bounds the fit's cost evaluations;
/// `tighten=False` keeps an estimated box as estimated (not shrunk to its points);
/// `refine_box=False` keeps its yaw and tightened width (not turned onto the points
/// above the ground); `refine_length=False` keeps its length (not grown to the
/// deck's ends);
/// `search=False` keeps the decoded structure (no runner-up node types tried, no
/// parts pruned); `ground=False` fits to every cropped point (the terrain too);
/// `irregular_faces` bounds the triangles of the mesh each irregular shape is given
/// (0 keeps the occupancy grids); `compare_boxes=False` makes the model for the
/// refined box only (not also for the tightened one, keeping the closer model);
/// decoded directions within `snap_angle` radians of a box axis are turned onto it
/// (0 keeps them), reflection normals within `snap_reflect_angle` (0.96 = acos(1/√3) or more: every
/// normal onto its nearest axis); `second_fit=True` fits the decoded tree a second time with its
/// sections grown at most 4 times, searches both and keeps the model closer to the
/// cloud; decoded leaves repeated at least 4 times in their split group within
/// `duplicate_tolerance` (local units) keep one copy before the fit (0 keeps all);
/// `fill=False` adds no cuboids for the groups of points the model leaves
/// unexplained; with a given box the decoded panel row gets the count and length the
/// deck strip shows (`tree_set_deck_panels`; `deck_panels=False` keeps it),
/// `deck_panels_estimated=True` does that with an estimated box too; where the
/// panels are set, a box girder's segment gets the deck's section the cloud shows
/// (`box_girder=False` leaves it to the fit); with a given
/// box the decoded cable-stayed fans get the deck anchors that the points above the
/// deck show (`tree_set_cable_fans`; `cable_fans=False` keeps them,
/// `cable_fans_estimated=True` does it with an estimated box too); with a given box
/// the decoded row of auxiliary piers gets the piers the points under the deck show
/// (`tree_set_pier_rows`; `pier_rows=False` keeps it, `pier_rows_estimated=True` does
/// it with an estimated box too).
#[pyfunction]
#[pyo3(signature = (workspace, out, model=None, views=None, points=None, obb="learned", num_points=None, seed=0, mask_points=None, fit=true, fit_evaluations=None, tighten=true, search=true, ground=true, refine_box=true, irregular_faces=128, compare_boxes=true, snap_angle=0.2, refine_length=true, second_fit=false, duplicate_tolerance=0.02, fill=true, snap_reflect_angle=0.8, refine_top=true, refine_axis=true, deck_panels=true, deck_panels_estimated=false, box_girder=true, cable_fans=true, cable_fans_estimated=false, pier_rows=true, pier_rows_estimated=false))]
#[allow(clippy::too_many_arguments)]
fn reconstruct<'py>(
    py: Python<'py>,
    workspace: PathBuf,
    out: PathBuf,
    model: Option<PathBuf>,
    views: Option<usize>,
    points: Option<PathBuf>,
    obb: &str,
    num_points: Option<usize>,
    seed: u64,
    mask_points: Option<usize>,
    fit: bool,
    fit_evaluations: Option<usize>,
    tighten: bool,
    search: bool,
    ground: bool,
    refine_box: bool,
    irregular_faces: usize,
    compare_boxes: bool,
    snap_angle: f64,
    refine_length: bool,
    second_fit: bool,
    duplicate_tolerance: f64,
    fill: bool,
    snap_reflect_angle: f64,
    refine_top: bool,
    refine_axis: bool,
    deck_panels: bool,
    deck_panels_estimated: bool,
    box_girder: bool,
    cable_fans: bool,
    cable_fans_estimated: bool,
    pier_rows: bool,
    pier_rows_estimated: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let obb: ObbMode = obb.parse().map_err(recon_err)?;
    request_python_runtime(py)?;
    let d = ReconOptions::default();
    let evaluations = |f: bridgerecon_tree::FitOptions| bridgerecon_tree::FitOptions {
        max_evaluations: fit_evaluations.unwrap_or(f.max_evaluations),
        ..f
    };
    let opts = ReconOptions {
        model,
        views,
        points,
        obb,
        num_points,
        seed,
        mask_points: mask_points.unwrap_or(d.mask_points),
        fit: d.fit.clone().filter(|_| fit).map(evaluations),
        second_fit: d
            .bounded_second_fit()
            .filter(|_| fit && second_fit)
            .map(evaluations),
        tighten_box: if tighten { d.tighten_box } else { None },
        search: if search { d.search } else { None },
        fill: if fill { d.fill } else { None },
        ground: if ground { d.ground } else { None },
        refine_box: if refine_box { d.refine_box } else { None },
        refine_length: if refine_length { d.refine_length } else { None },
        refine_top: if refine_top { d.refine_top } else { None },
        refine_axis: if refine_axis { d.refine_axis } else { None },
        deck_panels: if deck_panels { d.deck_panels } else { None },
        deck_panels_estimated,
        box_girder,
        cable_fans,
        cable_fans_estimated,
        pier_rows,
        pier_rows_estimated,
        compare_boxes,
        snap_angle,
        snap_reflect_angle,
        duplicate_tolerance,
        mesh: (irregular_faces > 0).then_some(bridgerecon_tree::MeshOptions {
            max_faces: irregular_faces,
            ..bridgerecon_tree::MeshOptions::default()
        }),
        ..d
    };
    let report = py
        .detach(|| bridgerecon_recon::reconstruct(&workspace, &out, &opts))
        .map_err(recon_err)?;
    json_to_py(py, &report.to_json_string())
}

/// tree_set_deck_panels(doc, strip, obb, end="box", band=None, cables=None, cables_base=0.0) -> (str, dict | None)
///
/// What recon does after snapping the decoded directions
/// (`recon::set_deck_panels`): the tree's panel row (the first translate-1D along
/// the box) given the panel count and length shown by `strip` (the deck strip of
/// the box `obb`, tx ty rz dx dy tz dz in metres: `deck_strip(local, obb)`, a
/// training sample's `strip`), its original stretched to the new length. `end`:
/// where the deck's end is taken from, `"box"` (a known box: recon with a given box,
/// the evaluation's samples) or `"strip"` (an estimated box: the last panel seen;
/// `roi::EndFrom`). Returns
/// the tree's JSON and `{"path", "count": [decoded, set], "distance": [decoded,
/// set], "period_m", "confidence", "period_from", "half_deck_m", "end", "hangers"}`
/// (`period_from`: `"joints"` where a box girder's segment joints gave the period, the
/// row's member a single cuboid, else `"spectrum"`) (`hangers`: a
/// suspension bridge's hanger and main-cable rows set to hang at every panel node up
/// to the tower, `recon::set_hangers`: `{"path", "count", "tower_m", "tower_from"}`
/// each; with `cables`, the points above the deck, `deck_cables` as in
/// `tree_set_cable_fans`, a tower standing through them places the rows' end where
/// the strip shows none), or `None` (the tree unchanged) when the strip shows no panels or the tree
/// has no such row. With `band` (the deck's band, `(z_lo, z_hi)` local: a training
/// sample's `piers_band`), a panel row whose member is a single cuboid also gets the
/// box girder's segment the cloud shows (`recon::set_box_girder`: one step long,
/// level, the section's depth and width), `"segment": {"path", "length_m",
/// "depth_m", "width_m", "z_m"}` ([decoded, set] each; None where not set), which the
/// fit then keeps whole (`bridgerecon.evaluate.read_rows`).
#[pyfunction]
#[pyo3(signature = (doc, strip, obb, end = "box", band = None, cables = None, cables_base = 0.0))]
#[allow(clippy::too_many_arguments)]
fn tree_set_deck_panels<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    strip: Vec<f32>,
    obb: Vec<f64>,
    end: &str,
    band: Option<(f64, f64)>,
    cables: Option<Vec<f32>>,
    cables_base: f64,
) -> PyResult<(String, Bound<'py, PyAny>)> {
    cables_base_arg(cables_base)?;
    let cables = cables.map(|cells| bridgerecon_roi::DeckCables {
        base_z: cables_base,
        cells,
        fine: Vec::new(),
    });
    let end_from = match end {
        "box" => bridgerecon_roi::EndFrom::Box,
        "strip" => bridgerecon_roi::EndFrom::Strip,
        _ => {
            return Err(errors::invalid(format!(
                "end: expected \"box\" or \"strip\", got {end:?}"
            )))
        }
    };
    let mut d = crate::tree::doc_arg(doc, "doc")?;
    let frame = frame_arg(&obb)?;
    if let Some(b) = band.filter(|b| !(b.0.is_finite() && b.1.is_finite() && b.1 > b.0)) {
        return Err(errors::invalid(format!(
            "band: expected a finite (z_lo, z_hi) with z_lo < z_hi, got {b:?}"
        )));
    }
    let change = py
        .detach(|| {
            let mut change = bridgerecon_recon::set_deck_panels(
                &mut d.root,
                &strip,
                cables.as_ref(),
                &frame,
                &bridgerecon_roi::DeckPanelOptions {
                    end_from,
                    ..bridgerecon_roi::DeckPanelOptions::default()
                },
            )?;
            if let (Some(c), Some(band)) = (change.as_mut(), band) {
                c.segment =
                    bridgerecon_recon::set_box_girder(&mut d.root, &c.path, &strip, band, &frame)?;
            }
            Ok::<_, ReconError>(change)
        })
        .map_err(recon_err)?;
    let info = match change {
        Some(c) => {
            let e = PyDict::new(py);
            e.set_item("path", &c.path)?;
            e.set_item("count", c.count.to_vec())?;
            e.set_item("distance", c.distance.to_vec())?;
            e.set_item("period_m", c.period_m)?;
            e.set_item("confidence", c.confidence)?;
            e.set_item("period_from", c.period_from)?;
            e.set_item("half_deck_m", c.half_deck_m)?;
            e.set_item("end", c.end)?;
            let hangers = PyList::empty(py);
            for h in &c.hangers {
                let d = PyDict::new(py);
                d.set_item("path", &h.path)?;
                d.set_item("count", h.count.to_vec())?;
                d.set_item("tower_m", h.tower_m)?;
                d.set_item("tower_from", h.tower_from)?;
                hangers.append(d)?;
            }
            e.set_item("hangers", hangers)?;
            let segment = match &c.segment {
                Some(g) => {
                    let d = PyDict::new(py);
                    d.set_item("path", &g.path)?;
                    d.set_item("length_m", g.length_m.to_vec())?;
                    d.set_item("depth_m", g.depth_m.to_vec())?;
                    d.set_item("width_m", g.width_m.to_vec())?;
                    d.set_item("z_m", g.z_m.to_vec())?;
                    d.into_any()
                }
                None => py.None().into_bound(py),
            };
            e.set_item("segment", segment)?;
            e.into_any()
        }
        None => py.None().into_bound(py),
    };
    Ok((d.to_json_string(), info))
}

/// The local frame of `obb` (tx ty rz dx dy tz dz, metres); an error naming `obb`.
fn frame_arg(obb: &[f64]) -> PyResult<bridgerecon_tree::LocalFrame> {
    let o: [f64; 7] = obb
        .try_into()
        .map_err(|_| errors::invalid(format!("obb: expected 7 numbers, got {}", obb.len())))?;
    bridgerecon_tree::LocalFrame::from_obb7(o).map_err(|e| errors::invalid(e.to_string()))
}

/// tree_set_cable_fans(doc, cables, cables_base, strip, obb, *, cables_fine=None) -> (str, list[dict])
///
/// What recon does after the deck's panels (`recon::set_cable_fans`): each
/// cable-stayed fan of the tree (a translate-2D whose deck anchors step along the
/// box and whose tower anchors do not) given the count, first anchor and step of the
/// deck anchors that the points above the deck show, and its tower anchors where
/// those points gather. `cables` is
/// `deck_cables`' (2, 12, 2048) counts of the box `obb` (tx ty rz dx dy tz dz in
/// metres), `cables_base` their base height (a training sample's `cables` and
/// `cables_base`), `strip` its deck strip (places a tower the cables' rows do not
/// show; empty: the decoded one), `cables_fine` the same points in quarter-metre
/// rows (a training sample's `cables_fine`, (2, 48, 2048); None: the fans are read
/// from the metre rows, which blur a dense fan's outer stays into one another).
/// Returns the tree's JSON and one `{"path", "count": [decoded, set], "first_m",
/// "step_m": [decoded, set], "anchors_m", "tower_m"}` per fan changed (`anchors_m`: the anchors seen, metres from the middle, from the
/// tower out; `tower_m`: the tower anchors' x and the first and last one's height,
/// metres, or None where the decoded ones were kept; `face_m`: [decoded, taken] the
/// tower face the fan's range starts from, `face_from`: "cables", "strip" or
/// "decoded", where it was taken from, `tower_faces_m`: both faces of that tower,
/// metres (folded; None where the decoded face was kept); `range_m`, `range_from`: the range the deck
/// anchors were looked for in, metres, and "towers" (halfway to the next tower) or
/// "decoded" (the decoded fans' reach); `fit`: the fan's mean distance from the
/// anchors seen, in steps, and the share of its anchors seen; `count_from`:
/// "anchors", its own reading, or "regular fans", the longest regular fan's count,
/// which every fan of a cable-stayed bridge shares, `recon::set_cable_fans`).
#[pyfunction]
#[pyo3(signature = (doc, cables, cables_base, strip, obb, *, cables_fine = None))]
fn tree_set_cable_fans<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    cables: Vec<f32>,
    cables_base: f64,
    strip: Vec<f32>,
    obb: Vec<f64>,
    cables_fine: Option<Vec<f32>>,
) -> PyResult<(String, Bound<'py, PyAny>)> {
    let mut d = crate::tree::doc_arg(doc, "doc")?;
    let frame = frame_arg(&obb)?;
    cables_base_arg(cables_base)?;
    let c = bridgerecon_roi::DeckCables {
        base_z: cables_base,
        cells: cables,
        fine: cables_fine.unwrap_or_default(),
    };
    let changes = py
        .detach(|| bridgerecon_recon::set_cable_fans(&mut d.root, &c, &strip, &frame))
        .map_err(recon_err)?;
    let out = PyList::empty(py);
    for ch in &changes {
        let e = PyDict::new(py);
        e.set_item("path", &ch.path)?;
        e.set_item("count", ch.count.to_vec())?;
        e.set_item("first_m", ch.first_m.to_vec())?;
        e.set_item("step_m", ch.step_m.to_vec())?;
        e.set_item("anchors_m", ch.anchors_m.clone())?;
        e.set_item("tower_m", ch.tower_m.map(|t| t.to_vec()))?;
        e.set_item("face_m", ch.face_m.to_vec())?;
        e.set_item("tower_faces_m", ch.tower_faces_m.map(|f| f.to_vec()))?;
        e.set_item("face_from", ch.face_from)?;
        e.set_item("range_m", ch.range_m.to_vec())?;
        e.set_item("range_from", ch.range_from)?;
        e.set_item("fit", ch.fit.to_vec())?;
        e.set_item("count_from", ch.count_from)?;
        out.append(e)?;
    }
    Ok((d.to_json_string(), out.into_any()))
}

/// A `cables_base` argument (the top of the deck's band, local units): finite.
fn cables_base_arg(cables_base: f64) -> PyResult<()> {
    if cables_base.is_finite() {
        Ok(())
    } else {
        Err(errors::invalid(format!(
            "cables_base: expected a finite height, got {cables_base}"
        )))
    }
}

/// A bridge-local cloud argument (`points`, (N, 3)) as the readings take it: f32, every
/// coordinate finite.
fn local_cloud_arg(points: &Bound<'_, PyAny>) -> PyResult<Vec<[f32; 3]>> {
    let pts = crate::geom::points_arg(points, "points")?;
    if pts.iter().flatten().any(|v| !v.is_finite()) {
        return Err(errors::invalid("points: NaN or Inf in the cloud"));
    }
    Ok(pts.iter().map(|p| p.map(|x| x as f32)).collect())
}

/// tree_set_fan_planes(doc, points, cables_base, obb) -> (str, list[dict])
///
/// recon's `set_fan_planes`: every cable fan's stays laid in the plane across the
/// bridge that the points along them show (run after `tree_set_cable_fans`, which
/// places them along the bridge and up the tower). `points` is the cloud in the
/// bridge-local frame of the box `obb` (tx ty rz dx dy tz dz in metres; a training
/// sample's `fit_cloud`), `cables_base` the top of its deck's band (a sample's
/// `cables_base`). Returns the tree's JSON and one `{"path", "plane": "middle" |
/// "sides", "deck_y_m": [decoded, set], "tower_y_m": [decoded, set], "points"}` per
/// fan laid (metres from the middle).
#[pyfunction]
fn tree_set_fan_planes<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
    cables_base: f64,
    obb: Vec<f64>,
) -> PyResult<(String, Bound<'py, PyList>)> {
    let mut d = crate::tree::doc_arg(doc, "doc")?;
    let frame = frame_arg(&obb)?;
    cables_base_arg(cables_base)?;
    let local = local_cloud_arg(points)?;
    let changes = py
        .detach(|| bridgerecon_recon::set_fan_planes(&mut d.root, &local, cables_base, &frame))
        .map_err(recon_err)?;
    let out = PyList::empty(py);
    for ch in &changes {
        let e = PyDict::new(py);
        e.set_item("path", &ch.path)?;
        e.set_item("plane", ch.plane)?;
        e.set_item("deck_y_m", ch.deck_y_m.to_vec())?;
        e.set_item("tower_y_m", ch.tower_y_m.to_vec())?;
        e.set_item("points", ch.points)?;
        out.append(e)?;
    }
    Ok((d.to_json_string(), out))
}

/// tree_set_tower_places(doc, cable_fans, obb) -> (str, list[dict])
///
/// recon's `set_tower_places`: the towers (irregular leaves over half the box's
/// height) moved and stretched along the bridge onto the towers the cable fans were
/// read against. `cable_fans` is `tree_set_cable_fans`' list (each fan's `path` and
/// `tower_faces_m` are read; a fan whose `tower_faces_m` is None gives none), `obb`
/// the box (tx ty rz dx dy tz dz in metres). Returns the tree's JSON and one
/// `{"path", "x_m": [[decoded low, high], [set low, high]], "fan"}` per tower placed
/// (metres from the middle); `tree_fit_to_points` keeps them there when `path + "@x"`
/// is in its `keep`.
#[pyfunction]
fn tree_set_tower_places<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    cable_fans: &Bound<'py, PyAny>,
    obb: Vec<f64>,
) -> PyResult<(String, Bound<'py, PyList>)> {
    let mut d = crate::tree::doc_arg(doc, "doc")?;
    let frame = frame_arg(&obb)?;
    let mut fans = Vec::new();
    for (i, f) in cable_fans.try_iter()?.enumerate() {
        let f = f?;
        let field = |k: &str| {
            f.get_item(k).map_err(|_| {
                errors::invalid(format!("cable_fans[{i}]: expected a dict with {k:?}"))
            })
        };
        let path: String = field("path")?.extract().map_err(|_| {
            errors::invalid(format!("cable_fans[{i}][\"path\"]: expected a string"))
        })?;
        let faces: Option<[f64; 2]> = field("tower_faces_m")?.extract().map_err(|_| {
            errors::invalid(format!(
                "cable_fans[{i}][\"tower_faces_m\"]: expected two numbers or None"
            ))
        })?;
        if let Some(t) = faces {
            fans.push((path, t));
        }
    }
    let changes = py
        .detach(|| bridgerecon_recon::set_tower_places(&mut d.root, &fans, &frame))
        .map_err(recon_err)?;
    let out = PyList::empty(py);
    for ch in &changes {
        let e = PyDict::new(py);
        e.set_item("path", &ch.path)?;
        e.set_item("x_m", ch.x_m.iter().map(|x| x.to_vec()).collect::<Vec<_>>())?;
        e.set_item("fan", &ch.fan)?;
        out.append(e)?;
    }
    Ok((d.to_json_string(), out))
}

/// tree_set_pier_rows(doc, piers, piers_band, cables, cables_base, obb) -> (str, list)
///
/// recon's `set_pier_rows`: the decoded tree's first row of piers (a translate-1D
/// of blocks along the box other than the deck's panel row, its members reaching
/// below the top of the deck's band) given the count, first place and step of the
/// auxiliary piers that the points under the deck show beyond the outermost tower;
/// a tree without a row gets one put in before its abutment, a row where the cloud
/// shows no pier past the tower is taken out. `piers` is
/// `deck_piers`' (12, 2048) counts of the box `obb` (tx ty rz dx dy tz dz in metres),
/// `piers_band` their band's heights (a training sample's `piers` and `piers_band`),
/// `cables` and `cables_base` its `deck_cables` (they mark the towers). Returns the
/// tree's JSON and one `{"path", "edit": "set" | "added" | "removed", "count":
/// [decoded, set], "first_m", "step_m": [decoded, set], "tower_m", "piers_m"}` per
/// row changed (at most one; metres from the middle, folded; 0 for no row).
#[pyfunction]
fn tree_set_pier_rows<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    piers: Vec<f32>,
    piers_band: (f64, f64),
    cables: Vec<f32>,
    cables_base: f64,
    obb: Vec<f64>,
) -> PyResult<(String, Bound<'py, PyAny>)> {
    let mut d = crate::tree::doc_arg(doc, "doc")?;
    let frame = frame_arg(&obb)?;
    let (p, c) = under_deck(piers, piers_band, cables, cables_base)?;
    let changes = py
        .detach(|| bridgerecon_recon::set_pier_rows(&mut d.root, &p, &c, &frame))
        .map_err(recon_err)?;
    let out = PyList::empty(py);
    for ch in &changes {
        let e = PyDict::new(py);
        e.set_item("path", &ch.path)?;
        e.set_item(
            "edit",
            match ch.edit {
                bridgerecon_recon::PierRowEdit::Set => "set",
                bridgerecon_recon::PierRowEdit::Added => "added",
                bridgerecon_recon::PierRowEdit::Removed => "removed",
            },
        )?;
        e.set_item("count", ch.count.to_vec())?;
        e.set_item("first_m", ch.first_m.to_vec())?;
        e.set_item("step_m", ch.step_m.to_vec())?;
        e.set_item("tower_m", ch.tower_m)?;
        e.set_item("piers_m", ch.piers_m.clone())?;
        out.append(e)?;
    }
    Ok((d.to_json_string(), out.into_any()))
}

/// tree_set_abutment(doc, piers, piers_band, cables, cables_base, obb, half_deck_m=None) -> (str, dict | None)
///
/// recon's `set_abutment`: the decoded tree's abutment (the single block reaching the
/// box's bottom farthest along the bridge) set upright under the deck's end
/// (arguments as `tree_set_pier_rows`): with `half_deck_m` (the half deck's length in
/// metres, `tree_set_deck_panels`' `half_deck_m`), from 1 m inside it to 7 m on or the
/// box's end; without, where the points under the deck show the deck ending on a
/// column. Returns the tree's JSON and `{"path", "faces_m": [decoded, set], "top_m",
/// "faces_from"}` (metres from the middle, folded; the top above the box's bottom;
/// `"deck end"` or `"column"`), or None where nothing was set.
#[pyfunction]
#[pyo3(signature = (doc, piers, piers_band, cables, cables_base, obb, half_deck_m=None))]
#[allow(clippy::too_many_arguments)]
fn tree_set_abutment<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    piers: Vec<f32>,
    piers_band: (f64, f64),
    cables: Vec<f32>,
    cables_base: f64,
    obb: Vec<f64>,
    half_deck_m: Option<f64>,
) -> PyResult<(String, Bound<'py, PyAny>)> {
    let mut d = crate::tree::doc_arg(doc, "doc")?;
    let frame = frame_arg(&obb)?;
    let (p, c) = under_deck(piers, piers_band, cables, cables_base)?;
    let deck_end = half_deck_m.map(|m| m / frame.dz);
    let change = py
        .detach(|| bridgerecon_recon::set_abutment(&mut d.root, &p, &c, &frame, deck_end))
        .map_err(recon_err)?;
    let out = match change {
        Some(ch) => {
            let e = PyDict::new(py);
            e.set_item("path", &ch.path)?;
            e.set_item("faces_m", ch.faces_m.map(|f| f.to_vec()).to_vec())?;
            e.set_item("top_m", ch.top_m)?;
            e.set_item("faces_from", ch.faces_from)?;
            e.into_any()
        }
        None => py.None().into_bound(py),
    };
    Ok((d.to_json_string(), out))
}

/// tree_set_mirror_planes(doc, points, obb) -> (str, list[dict])
///
/// recon's `set_mirror_planes`: the decoded tree's reflections across the bridge near
/// its middle set onto the box's mid-plane (`obb` taken as given, as a training
/// sample's), those along it onto the plane about which
/// `points` ((N, 3), bridge-local, as `tree_fit_to_points` takes them) are their own
/// mirror image. Returns the tree's
/// JSON and, per plane moved, `{"path", "axis": "x" | "y", "plane_m": [decoded, set]}`
/// (metres from the box's middle); `tree_fit_to_points` keeps them when their paths
/// are in its `keep`.
#[pyfunction]
fn tree_set_mirror_planes<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
) -> PyResult<(String, Bound<'py, PyList>)> {
    let mut d = crate::tree::doc_arg(doc, "doc")?;
    let frame = frame_arg(&obb)?;
    let local = local_cloud_arg(points)?;
    let changes = py
        .detach(|| bridgerecon_recon::set_mirror_planes(&mut d.root, &local, &frame, true))
        .map_err(recon_err)?;
    let out = PyList::empty(py);
    for ch in &changes {
        let e = PyDict::new(py);
        e.set_item("path", &ch.path)?;
        e.set_item("axis", ch.axis)?;
        e.set_item("plane_m", ch.plane_m.to_vec())?;
        out.append(e)?;
    }
    Ok((d.to_json_string(), out))
}

/// tree_set_tall_heights(doc, min_span=0.5) -> (str, list[dict])
///
/// The irregular leaves (the towers) whose placed boxes span at least `min_span` of
/// the box's height stretched to span all of it (local z from -0.5 to 0.5). Returns
/// the tree's JSON and, per leaf changed, `{"path", "z": [low, high] before}`;
/// `tree_fit_to_points` keeps their heights when `path + "@z"` is in its `keep`.
#[pyfunction]
#[pyo3(signature = (doc, min_span=0.5))]
fn tree_set_tall_heights<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    min_span: f64,
) -> PyResult<(String, Bound<'py, PyList>)> {
    let mut d = crate::tree::doc_arg(doc, "doc")?;
    if !(min_span.is_finite() && min_span > 0.0 && min_span <= 1.0) {
        return Err(errors::invalid(format!(
            "min_span: expected a number in (0, 1], got {min_span}"
        )));
    }
    let changes = bridgerecon_tree::set_tall_heights(&mut d.root, -0.5, 0.5, min_span);
    let out = PyList::empty(py);
    for ch in &changes {
        let e = PyDict::new(py);
        e.set_item("path", &ch.path)?;
        e.set_item("z", ch.from.to_vec())?;
        out.append(e)?;
    }
    Ok((d.to_json_string(), out))
}

/// The points under and above a deck from a training sample's arrays, checked.
fn under_deck(
    piers: Vec<f32>,
    piers_band: (f64, f64),
    cables: Vec<f32>,
    cables_base: f64,
) -> PyResult<(bridgerecon_roi::DeckPiers, bridgerecon_roi::DeckCables)> {
    if !(piers_band.0.is_finite() && piers_band.1.is_finite() && cables_base.is_finite()) {
        return Err(errors::invalid(format!(
            "piers_band and cables_base: expected finite heights, got {piers_band:?} and {cables_base}"
        )));
    }
    Ok((
        bridgerecon_roi::DeckPiers {
            band: [piers_band.0, piers_band.1],
            cells: piers,
        },
        bridgerecon_roi::DeckCables {
            base_z: cables_base,
            cells: cables,
            fine: Vec::new(),
        },
    ))
}

/// tree_fit_to_points(doc, points, obb, *, cloud_points=24000, max_evaluations=10000,
///     max_section_growth=inf, min_row_fill=None, ground=True, keep=(),
///     truncate=None, model_truncate=None, area_weighted=None) -> (str, dict)
///
/// What recon does with a decoded tree before its structure search: the tree's
/// numbers fitted to a cloud (`tree::fit_to_points`: coordinate descent on the
/// truncated two-sided distance, its structure kept, its cost never raised; copy
/// counts may move), its cuboid and cylinder leaves bounded by the box `obb` (tx ty
/// rz dx dy tz dz, metres: `tree::frame_bounds`). `points` (N, 3) lie in the tree's
/// bridge-local frame (a training sample's `points`); with `ground` the points roi's
/// `ground_mask` takes for the terrain are left out first, as recon does;
/// `min_row_fill` is the least a row's step over its copy's extent may become
/// (`FitOptions::min_row_fill`, None: its default; 0: no limit); the translations at
/// the tree paths in `keep` keep their copy counts and steps
/// (`tree::fit_to_points_keeping`: recon keeps those the cloud gave, the paths of
/// `tree_set_deck_panels`' row and hangers and `tree_set_cable_fans`' fans; a kept
/// reflection keeps its plane, as `tree_set_mirror_planes`' are kept; a leaf's path
/// with `@z` keeps its height, as `tree_set_tall_heights`' towers, with `@x` its
/// place along the bridge, as `tree_set_tower_places`' towers); `truncate`,
/// `model_truncate` and `area_weighted` set the cost's final truncation,
/// the model side's truncation and its area weighting (`FitOptions`; None: the
/// defaults recon fits with). `views` (a dict as `synth_training_sample` gives its
/// cameras: `qvec` (V, 4), `tvec` (V, 3), `camera_model`, `camera_params`, `width`,
/// `height`; world frame, `obb` takes them into the tree's) lets the model's surface
/// points that no two cameras see leave the model's side of the cost
/// (`FitOptions::views`; depth maps from all of `points`, ground included), with
/// `visibility` a dict of `VisibilityOptions` (`resolution`, `min_views`,
/// `occlusion`, `margin`, `splat`, `hidden_weight`; None: the defaults recon fits
/// with). Returns
/// the fitted tree's JSON and {"cost_before", "cost_after", "evaluations",
/// "accepted", "cloud_points", "spacing", "surface_points", "components_before",
/// "components_after", "ground_points"}. Raises InvalidInputError on a tree of more
/// than 50,000 components (recon keeps the decoder's numbers there), an empty cloud
/// or bad options.
#[pyfunction]
#[pyo3(signature = (doc, points, obb, *, cloud_points=bridgerecon_tree::FitOptions::default().cloud_points, max_evaluations=10_000,
    max_section_growth=f64::INFINITY, min_row_fill=None, ground=true, keep=Vec::new(),
    truncate=None, model_truncate=None, area_weighted=None, views=None, visibility=None))]
#[allow(clippy::too_many_arguments)]
fn tree_fit_to_points<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    points: &Bound<'py, PyAny>,
    obb: Vec<f64>,
    cloud_points: usize,
    max_evaluations: usize,
    max_section_growth: f64,
    min_row_fill: Option<f64>,
    ground: bool,
    keep: Vec<String>,
    truncate: Option<f64>,
    model_truncate: Option<f64>,
    area_weighted: Option<bool>,
    views: Option<Bound<'py, PyDict>>,
    visibility: Option<Bound<'py, PyDict>>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let mut d = crate::tree::doc_arg(doc, "doc")?;
    let pts = crate::geom::points_arg(points, "points")?;
    let frame = frame_arg(&obb)?;
    let cameras = views.as_ref().map(views_arg).transpose()?;
    let vis_opts = visibility
        .as_ref()
        .map(visibility_arg)
        .transpose()?
        .unwrap_or_default();
    if cloud_points == 0 || max_evaluations == 0 {
        return Err(errors::invalid(
            "cloud_points and max_evaluations: expected at least 1",
        ));
    }
    if max_section_growth.is_nan() || max_section_growth < 1.0 {
        return Err(errors::invalid(format!(
            "max_section_growth: expected at least 1 (inf: unbounded), got {max_section_growth}"
        )));
    }
    let min_row_fill = min_row_fill.unwrap_or(bridgerecon_tree::FitOptions::default().min_row_fill);
    if !(min_row_fill.is_finite() && min_row_fill >= 0.0) {
        return Err(errors::invalid(format!(
            "min_row_fill: expected a finite number >= 0, got {min_row_fill}"
        )));
    }
    if pts.iter().flatten().any(|v| !v.is_finite()) {
        return Err(errors::invalid("points: NaN or Inf in the cloud"));
    }
    let defaults = bridgerecon_tree::FitOptions::default();
    let truncate = truncate.unwrap_or(defaults.truncate);
    let model_truncate = model_truncate.unwrap_or(defaults.model_truncate);
    if !(truncate.is_finite() && truncate > 0.0 && truncate <= defaults.truncate_start) {
        return Err(errors::invalid(format!(
            "truncate: expected a number in (0, {}], got {truncate}",
            defaults.truncate_start
        )));
    }
    if !(model_truncate.is_finite() && model_truncate >= 0.0) {
        return Err(errors::invalid(format!(
            "model_truncate: expected a finite number >= 0, got {model_truncate}"
        )));
    }
    let n = bridgerecon_tree::component_count(&d.root);
    if n > bridgerecon_recon::FIT_MAX_COMPONENTS {
        return Err(errors::invalid(format!(
            "doc: the tree expands into {n} components, more than the fit handles ({})",
            bridgerecon_recon::FIT_MAX_COMPONENTS
        )));
    }
    let (rep, ground_points) = py
        .detach(|| {
            let ground = ground.then(bridgerecon_roi::GroundOptions::default);
            // the depth maps see the ground too: it hides what it buries
            let views = match &cameras {
                Some(c) => Some(std::sync::Arc::new(bridgerecon_tree::Visibility::new(
                    &c.iter().map(|(a, b)| (a, b)).collect::<Vec<_>>(),
                    &frame,
                    &pts,
                    &vis_opts,
                )?)),
                None => None,
            };
            let (local, ground_points) =
                bridgerecon_recon::fit_cloud(pts, ground.as_ref(), cloud_points);
            let opts = bridgerecon_tree::FitOptions {
                views,
                cloud_points,
                max_evaluations,
                max_section_growth,
                min_row_fill,
                truncate,
                model_truncate,
                area_weighted: area_weighted.unwrap_or(defaults.area_weighted),
                bounds: Some(bridgerecon_tree::frame_bounds(&frame)),
                ..defaults
            };
            bridgerecon_tree::fit_to_points_keeping(&mut d.root, &local, &opts, &keep)
                .map(|r| (r, ground_points))
        })
        .map_err(|e| errors::invalid(format!("fitting the tree to the cloud: {e}")))?;
    let e = PyDict::new(py);
    e.set_item("cost_before", rep.cost_before)?;
    e.set_item("cost_after", rep.cost_after)?;
    e.set_item("evaluations", rep.evaluations)?;
    e.set_item("accepted", rep.accepted)?;
    e.set_item("cloud_points", rep.cloud_points)?;
    e.set_item("spacing", rep.spacing)?;
    e.set_item("surface_points", rep.surface_points)?;
    e.set_item("components_before", rep.components_before)?;
    e.set_item("components_after", rep.components_after)?;
    e.set_item("ground_points", ground_points)?;
    Ok((d.to_json_string(), e))
}

/// The `VisibilityOptions` of a `visibility=` dict (by name; the others default).
fn visibility_arg(v: &Bound<'_, PyDict>) -> PyResult<bridgerecon_tree::VisibilityOptions> {
    fn named<'py, T: pyo3::conversion::FromPyObjectOwned<'py>>(
        x: &Bound<'py, PyAny>,
        k: &str,
        what: &str,
    ) -> PyResult<T> {
        x.extract()
            .map_err(|_| errors::invalid(format!("visibility[{k:?}]: expected {what}")))
    }
    let mut o = bridgerecon_tree::VisibilityOptions::default();
    for (k, x) in v.iter() {
        let k: String = k.extract()?;
        match k.as_str() {
            "resolution" => o.resolution = named(&x, &k, "a whole number")?,
            "min_views" => o.min_views = named(&x, &k, "a whole number")?,
            "occlusion" => o.occlusion = named(&x, &k, "True or False")?,
            "margin" => o.margin = named(&x, &k, "a number")?,
            "splat" => o.splat = named(&x, &k, "a number")?,
            "hidden_weight" => o.hidden_weight = named(&x, &k, "a number")?,
            _ => {
                return Err(errors::invalid(format!(
                    "visibility: unknown option {k:?} (resolution, min_views, occlusion, \
                     margin, splat, hidden_weight)"
                )))
            }
        }
    }
    Ok(o)
}

/// The cameras of a `views=` dict: `qvec` (V, 4) and `tvec` (V, 3) (COLMAP poses,
/// world → camera), `camera_model` (a COLMAP model name), `camera_params`, `width`
/// and `height` (one intrinsic camera for all), as `synth_training_sample` gives them.
fn views_arg(
    v: &Bound<'_, PyDict>,
) -> PyResult<Vec<(bridgerecon_geom::Camera, bridgerecon_geom::Image)>> {
    let get = |k: &str| {
        v.get_item(k)?
            .ok_or_else(|| errors::invalid(format!("views: missing {k:?}")))
    };
    // numbers of any dtype: a numpy array's list, else the sequence itself
    let listed = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        let x = get(k)?;
        Ok(x.call_method0("tolist").unwrap_or(x))
    };
    let rows = |k: &str, n: usize| -> PyResult<Vec<Vec<f64>>> {
        let a: Vec<Vec<f64>> = listed(k)?
            .extract()
            .map_err(|_| errors::invalid(format!("views[{k:?}]: expected (V, {n}) numbers")))?;
        if let Some(r) = a
            .iter()
            .find(|r| r.len() != n || r.iter().any(|x| !x.is_finite()))
        {
            return Err(errors::invalid(format!(
                "views[{k:?}]: expected rows of {n} finite numbers, got {r:?}"
            )));
        }
        Ok(a)
    };
    let (q, t) = (rows("qvec", 4)?, rows("tvec", 3)?);
    if q.len() != t.len() || q.is_empty() {
        return Err(errors::invalid(format!(
            "views: qvec and tvec need the same number of rows (at least 1), got {} and {}",
            q.len(),
            t.len()
        )));
    }
    let name: String = get("camera_model")?.extract()?;
    let params: Vec<f64> = listed("camera_params")?
        .extract()
        .map_err(|_| errors::invalid("views[\"camera_params\"]: expected numbers"))?;
    let (w, h): (u64, u64) = (get("width")?.extract()?, get("height")?.extract()?);
    if w == 0 || h == 0 {
        return Err(errors::invalid(format!("views: image size {w} x {h}")));
    }
    let camera = crate::geom::camera_arg(&name, w, h, params)?;
    Ok(q.into_iter()
        .zip(t)
        .enumerate()
        .map(|(i, (q, t))| {
            let image = bridgerecon_geom::Image {
                id: i as u32 + 1,
                qvec: [q[0], q[1], q[2], q[3]],
                tvec: [t[0], t[1], t[2]],
                camera_id: camera.id,
                name: format!("view_{i:03}"),
                points2d: Vec::new(),
            };
            (camera.clone(), image)
        })
        .collect())
}

/// model_verify(bundle) -> dict: checks manifest.json (format, version, inputs,
/// networks) and every file's SHA-256 without loading ONNX Runtime; returns the
/// manifest.
#[pyfunction]
fn model_verify<'py>(py: Python<'py>, bundle: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let m = py
        .detach(|| bridgerecon_nn::verify(&bundle))
        .map_err(nn_err)?;
    json_to_py(py, &m.raw.to_string())
}

/// model_run(bundle, network, inputs) -> dict[str, ndarray]: opens the bundle (all
/// checks) and runs one network on float32 arrays `{input name: array}`.
#[pyfunction]
fn model_run<'py>(
    py: Python<'py>,
    bundle: PathBuf,
    network: String,
    inputs: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    request_python_runtime(py)?;
    let mut owned: Vec<(String, Vec<usize>, Vec<f32>)> = Vec::new();
    for (k, v) in inputs.iter() {
        let name: String = k.extract()?;
        let a: PyReadonlyArrayDyn<'py, f32> = v.extract().map_err(|_| {
            errors::invalid(format!("input {name:?}: expected a float32 numpy array"))
        })?;
        let shape = a.shape().to_vec();
        let data = a.as_array().iter().copied().collect();
        owned.push((name, shape, data));
    }
    let outs = py
        .detach(|| -> bridgerecon_nn::Result<_> {
            let b = Bundle::open(&bundle)?;
            let refs: Vec<(&str, &[usize], &[f32])> = owned
                .iter()
                .map(|(n, s, d)| (n.as_str(), s.as_slice(), d.as_slice()))
                .collect();
            b.net(&network)?.run(&refs)
        })
        .map_err(nn_err)?;
    let d = PyDict::new(py);
    for (k, t) in outs {
        let a: Bound<'py, PyArrayDyn<f32>> = PyArray1::from_vec(py, t.data).reshape(t.shape)?;
        d.set_item(k, a)?;
    }
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(reconstruct, m)?)?;
    m.add_function(wrap_pyfunction!(model_verify, m)?)?;
    m.add_function(wrap_pyfunction!(tree_set_deck_panels, m)?)?;
    m.add_function(wrap_pyfunction!(tree_set_cable_fans, m)?)?;
    m.add_function(wrap_pyfunction!(tree_set_fan_planes, m)?)?;
    m.add_function(wrap_pyfunction!(tree_set_tower_places, m)?)?;
    m.add_function(wrap_pyfunction!(tree_set_pier_rows, m)?)?;
    m.add_function(wrap_pyfunction!(tree_set_abutment, m)?)?;
    m.add_function(wrap_pyfunction!(tree_set_mirror_planes, m)?)?;
    m.add_function(wrap_pyfunction!(tree_set_tall_heights, m)?)?;
    m.add_function(wrap_pyfunction!(tree_fit_to_points, m)?)?;
    m.add_function(wrap_pyfunction!(model_run, m)?)?;
    Ok(())
}
