//! Bindings for bridgerecon-tree: build, parse, validate, assemble, measure and
//! compare parse trees. The training code uses these, never its own copy.
//!
//! A tree argument (`doc`) is either a JSON string or the same structure as Python
//! objects (a document dict `{"format": "bridgerecon-tree", "version": 1, "root":
//! [...]}` or a bare root list `["split", L, R]`); NaN/Inf are rejected.
//! Coordinates are in the bridge-local normalised frame unless named `world`.

use bridgerecon_tree as tree;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use tree::{AssembleOptions, LocalFrame, Node, Shape, SimilarParams, TreeDoc, TreeError};

use crate::errors;

fn tree_err(e: TreeError) -> PyErr {
    let msg = e.to_string();
    match e {
        TreeError::Syntax { .. } | TreeError::Schema { .. } => errors::format(msg),
        TreeError::Invalid { .. } => errors::invalid(msg),
    }
}

fn json_mod(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    PyModule::import(py, "json")
}

/// A JSON string from a `str` or from Python objects (`json.dumps`, no NaN/Inf).
fn json_text(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<String> {
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(s.to_str()?.to_string());
    }
    let kw = PyDict::new(obj.py());
    kw.set_item("allow_nan", false)?;
    match json_mod(obj.py())?.call_method("dumps", (obj,), Some(&kw)) {
        Ok(s) => s.extract::<String>(),
        Err(e) => Err(errors::invalid(format!(
            "{what}: cannot encode as tree JSON (NaN/Inf are not allowed): {}",
            e.value(obj.py())
        ))),
    }
}

pub(crate) fn doc_arg(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<TreeDoc> {
    let s = json_text(obj, what)?;
    obj.py()
        .detach(|| TreeDoc::from_json_str(&s))
        .map_err(tree_err)
}

fn loads(py: Python<'_>, json: String) -> PyResult<Bound<'_, PyAny>> {
    json_mod(py)?.call_method1("loads", (json,))
}

fn frame_arg(obb: Option<&Bound<'_, PyAny>>, doc: &TreeDoc) -> PyResult<LocalFrame> {
    Ok(obb_arg(obb)?.or(doc.obb).unwrap_or_default())
}

/// An OBB argument: `None`, 7 numbers `(tx, ty, rz, dx, dy, tz, dz)` or a dict with
/// those keys (the tree, roi and export bindings all take this form).
pub(crate) fn obb_arg(o: Option<&Bound<'_, PyAny>>) -> PyResult<Option<LocalFrame>> {
    let Some(o) = o else { return Ok(None) };
    if o.is_none() {
        return Ok(None);
    }
    let b: [f64; 7] = if let Ok(d) = o.cast::<PyDict>() {
        let mut b = [0.0; 7];
        for (i, k) in ["tx", "ty", "rz", "dx", "dy", "tz", "dz"]
            .iter()
            .enumerate()
        {
            b[i] = d
                .get_item(k)?
                .ok_or_else(|| errors::invalid(format!("obb: missing key {k:?}")))?
                .extract()?;
        }
        b
    } else {
        let v: Vec<f64> = o.extract().map_err(|_| {
            errors::invalid("obb: expected 7 numbers (tx, ty, rz, dx, dy, tz, dz) or a dict")
        })?;
        v.try_into().map_err(|v: Vec<f64>| {
            errors::invalid(format!("obb: expected 7 numbers, got {}", v.len()))
        })?
    };
    LocalFrame::from_obb7(b).map(Some).map_err(tree_err)
}

fn shape_vec(s: &Shape) -> Vec<f64> {
    match s {
        Shape::Cuboid(c) => c.to_vec8().to_vec(),
        Shape::Cylinder(c) => c.to_vec7().to_vec(),
        Shape::Irregular(_) => {
            let (a, b) = s.endpoints();
            [a, b].concat()
        }
    }
}

/// tree_validate(doc) -> None
///
/// Parses and validates a tree; raises FormatError (not JSON, unknown node/shape
/// type, wrong arity, unknown key) or InvalidInputError (NaN/Inf, non-positive size,
/// copy count outside 1..=10000, zero direction) naming the JSON path.
#[pyfunction]
fn tree_validate(doc: &Bound<'_, PyAny>) -> PyResult<()> {
    doc_arg(doc, "doc").map(|_| ())
}

/// tree_from_json(doc) -> dict
///
/// The validated, canonical document as Python objects:
/// `{"format": "bridgerecon-tree", "version": 1, "obb"?: {...}, "root": [...]}`.
#[pyfunction]
fn tree_from_json<'py>(doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let d = doc_arg(doc, "doc")?;
    loads(doc.py(), d.to_json_value().to_string())
}

/// tree_to_json(doc, obb=None) -> str
///
/// Validates a tree given as Python objects (or a string) and returns its canonical
/// pretty-printed JSON (sorted keys, lossless floats, trailing newline). `obb`
/// (7 numbers or a dict) replaces the document's OBB.
#[pyfunction]
#[pyo3(signature = (doc, obb = None))]
fn tree_to_json(doc: &Bound<'_, PyAny>, obb: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    let mut d = doc_arg(doc, "doc")?;
    if obb.is_some_and(|o| !o.is_none()) {
        d.obb = Some(frame_arg(obb, &d)?);
    }
    Ok(d.to_json_string())
}

/// tree_assemble(doc, obb=None, *, merge_tolerance=0.005) -> list[dict]
///
/// Expands every similar node and maps to the world with `obb` (7 numbers
/// `(tx, ty, rz, dx, dy, tz, dz)` or a dict; default: the document's OBB, else the
/// identity). Merges translation distances within `merge_tolerance` local units
/// first (0 turns it off; use 0 for ground truth). One dict per component, in the
/// deterministic assembly order: `id`, `kind` ("cuboid" | "cylinder" |
/// "irregular"), `family`, `path` (tree path, e.g. "/0/s/1"), `copy` (list of copy
/// indices, outermost similar node first), `local` / `world` (shape dicts in the
/// tree JSON form; an irregular shape has its `placement`), and `local_vec` /
/// `world_vec` (float64 arrays: 8 for a cuboid `[a, b, w, h]`, 7 for a cylinder
/// `[a, b, r]`, 6 for an irregular shape's placed `[min corner, max corner]`).
/// Releases the GIL while assembling.
#[pyfunction]
#[pyo3(signature = (doc, obb = None, *, merge_tolerance = tree::DEFAULT_MERGE_TOLERANCE))]
fn tree_assemble<'py>(
    doc: &Bound<'py, PyAny>,
    obb: Option<&Bound<'py, PyAny>>,
    merge_tolerance: f64,
) -> PyResult<Bound<'py, PyList>> {
    let py = doc.py();
    let d = doc_arg(doc, "doc")?;
    let frame = frame_arg(obb, &d)?;
    let opts = AssembleOptions {
        merge_tolerance,
        ..AssembleOptions::default()
    };
    let comps = py
        .detach(|| tree::assemble(&d.root, &frame, &opts))
        .map_err(tree_err)?;
    let out = PyList::empty(py);
    for c in &comps {
        let x = PyDict::new(py);
        x.set_item("id", c.id)?;
        x.set_item("kind", c.kind.name())?;
        x.set_item("family", &c.family)?;
        x.set_item("path", &c.path)?;
        x.set_item("copy", c.copy.clone())?;
        x.set_item("local", loads(py, c.local.to_json_value().to_string())?)?;
        x.set_item("world", loads(py, c.world.to_json_value().to_string())?)?;
        x.set_item("local_vec", PyArray1::from_vec(py, shape_vec(&c.local)))?;
        x.set_item("world_vec", PyArray1::from_vec(py, shape_vec(&c.world)))?;
        out.append(x)?;
    }
    Ok(out)
}

/// tree_stats(doc) -> dict
///
/// `depth` (nodes on the longest root-leaf path), node counts (`nodes`, `splits`,
/// `similars`, `translate1d`, `translate2d`, `reflect`, `shapes`, `cuboids`,
/// `cylinders`, `irregulars`), counts after expansion (`components`,
/// `component_cuboids`, `component_cylinders`, `component_irregulars`) and the
/// paper's `data_size` (8 per cuboid, 7 per cylinder, 3 per mesh vertex and face).
#[pyfunction]
fn tree_stats<'py>(doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let s = doc_arg(doc, "doc")?.root.stats();
    let d = PyDict::new(doc.py());
    d.set_item("depth", s.depth)?;
    d.set_item("nodes", s.nodes)?;
    d.set_item("splits", s.splits)?;
    d.set_item("similars", s.similars)?;
    d.set_item("translate1d", s.translate1d)?;
    d.set_item("translate2d", s.translate2d)?;
    d.set_item("reflect", s.reflect)?;
    d.set_item("shapes", s.shapes)?;
    d.set_item("cuboids", s.cuboids)?;
    d.set_item("cylinders", s.cylinders)?;
    d.set_item("irregulars", s.irregulars)?;
    d.set_item("components", s.components)?;
    d.set_item("component_cuboids", s.component_cuboids)?;
    d.set_item("component_cylinders", s.component_cylinders)?;
    d.set_item("component_irregulars", s.component_irregulars)?;
    d.set_item("data_size", s.data_size)?;
    Ok(d)
}

/// tree_pier_rows(doc) -> list
///
/// `tree::pier_rows`: the rows of blocks along the box other than the deck's panel
/// row (a bridge's auxiliary piers), in pre-order, each `{"path", "count",
/// "distance", "centre_x", "lowest_z"}` (local units: the step, the original's
/// centre along x, its members' lowest endpoint).
#[pyfunction]
fn tree_pier_rows<'py>(doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyList>> {
    let root = doc_arg(doc, "doc")?.root;
    let out = PyList::empty(doc.py());
    for r in tree::pier_rows(&root) {
        let d = PyDict::new(doc.py());
        d.set_item("path", &r.path)?;
        d.set_item("count", r.count)?;
        d.set_item("distance", r.distance)?;
        d.set_item("centre_x", r.centre_x)?;
        d.set_item("lowest_z", r.lowest_z)?;
        out.append(d)?;
    }
    Ok(out)
}

/// tree_compare(pred, gt) -> dict
///
/// Evaluation of a predicted tree against ground truth: `node_type_accuracy`
/// (over tree paths present in both), `node_type_recall` (over ground-truth nodes),
/// `matched_nodes`, `type_correct`, `pred_nodes`, `gt_nodes`, `structure_match`
/// (equal once parameters are dropped), `edit_distance` (Zhang–Shasha, unit costs),
/// `shape_errors` (list of {path, pred_kind, gt_kind, error, occupancy_iou}: L2 of
/// the 8-float cuboid forms, cylinders as square cuboids, endpoint order free),
/// `mean_shape_error`, `similar_errors` (list of (path, L2 of the 16-vectors)),
/// `pred_components`, `gt_components`, `component_count_error` (pred − gt),
/// `component_count_rel_error`.
#[pyfunction]
fn tree_compare<'py>(
    pred: &Bound<'py, PyAny>,
    gt: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let py = pred.py();
    let p = doc_arg(pred, "pred")?;
    let g = doc_arg(gt, "gt")?;
    let c = py.detach(|| tree::compare(&p.root, &g.root));
    let d = PyDict::new(py);
    d.set_item("pred_nodes", c.pred_nodes)?;
    d.set_item("gt_nodes", c.gt_nodes)?;
    d.set_item("matched_nodes", c.matched_nodes)?;
    d.set_item("type_correct", c.type_correct)?;
    d.set_item("node_type_accuracy", c.node_type_accuracy)?;
    d.set_item("node_type_recall", c.node_type_recall)?;
    d.set_item("structure_match", c.structure_match)?;
    d.set_item("edit_distance", c.edit_distance)?;
    let se = PyList::empty(py);
    for e in &c.shape_errors {
        let x = PyDict::new(py);
        x.set_item("path", &e.path)?;
        x.set_item("pred_kind", e.pred_kind.name())?;
        x.set_item("gt_kind", e.gt_kind.name())?;
        x.set_item("error", e.error)?;
        x.set_item("occupancy_iou", e.occupancy_iou)?;
        se.append(x)?;
    }
    d.set_item("shape_errors", se)?;
    d.set_item("mean_shape_error", c.mean_shape_error)?;
    d.set_item("similar_errors", c.similar_errors.clone())?;
    d.set_item("pred_components", c.pred_components)?;
    d.set_item("gt_components", c.gt_components)?;
    d.set_item("component_count_error", c.component_count_error)?;
    d.set_item("component_count_rel_error", c.component_count_rel_error)?;
    Ok(d)
}

/// similar_to_vec16(params) -> numpy.ndarray (16,) float64
///
/// The paper's similar vector `[one-hot(3) | body(13)]` of a similar-parameter dict
/// (`{"type": "translate1d", "count", "distance", "dir"}`, `{"type": "translate2d",
/// "count", "d1", "d2", "dir1", "dir2", optional "sag"}` or `{"type": "reflect", "offset",
/// "normal"}`), unused entries 0.
#[pyfunction]
fn similar_to_vec16<'py>(params: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let s = json_text(params, "params")?;
    let p = SimilarParams::from_json_str(&s).map_err(tree_err)?;
    Ok(PyArray1::from_vec(params.py(), p.to_vec16().to_vec()))
}

/// tree_clamp_to_box(doc, obb) -> (str, list[dict])
///
/// Keeps translations whose copies would leave the box `obb` inside (tx ty rz dx dy tz dz;
/// only dx, dy, dz matter: the tree is in the box's local frame) with recon's margin
/// (`tree::frame_bounds`): a translate-1D's count cut, a translate-2D's steps scaled
/// (`tree::clamp_to_box`); returns the clamped tree's JSON and
/// `[{"path", "from", "to", "step_scale"}]`.
#[pyfunction]
fn tree_clamp_to_box<'py>(
    py: Python<'py>,
    doc: &Bound<'py, PyAny>,
    obb: Vec<f64>,
) -> PyResult<(String, Bound<'py, PyAny>)> {
    let mut d = doc_arg(doc, "doc")?;
    let o: [f64; 7] = obb
        .as_slice()
        .try_into()
        .map_err(|_| errors::invalid(format!("obb: expected 7 numbers, got {}", obb.len())))?;
    let frame = LocalFrame::from_obb7(o).map_err(tree_err)?;
    let (lo, hi) = tree::frame_bounds(&frame);
    let c = tree::clamp_to_box(&mut d.root, lo, hi);
    let list = PyList::empty(py);
    for x in &c {
        let e = PyDict::new(py);
        e.set_item("path", &x.path)?;
        e.set_item("from", x.from)?;
        e.set_item("to", x.to)?;
        e.set_item("step_scale", x.step_scale)?;
        list.append(e)?;
    }
    Ok((d.to_json_string(), list.into_any()))
}

/// tree_snap_directions(doc, max_angle=0.2, reflect_angle=None) -> (str, int)
///
/// Turns translation directions within `max_angle` radians of a frame axis onto it,
/// and reflection normals within `reflect_angle` (default: `max_angle`)
/// (`tree::snap_directions_with`, what recon does before clamping); returns the
/// tree's JSON and how many vectors were turned.
#[pyfunction]
#[pyo3(signature = (doc, max_angle=0.2, reflect_angle=None))]
fn tree_snap_directions(
    doc: &Bound<'_, PyAny>,
    max_angle: f64,
    reflect_angle: Option<f64>,
) -> PyResult<(String, usize)> {
    let mut d = doc_arg(doc, "doc")?;
    let n = tree::snap_directions_with(&mut d.root, max_angle, reflect_angle.unwrap_or(max_angle));
    Ok((d.to_json_string(), n))
}

/// tree_drop_duplicate_leaves(doc, tol=0.02) -> (str, int)
///
/// Drops the repeats of the cuboid and cylinder leaves that appear at least 4 times
/// in their split group within `tol` (`tree::drop_duplicate_leaves`, what recon does
/// after decoding); returns the tree's JSON and how many leaves were dropped.
#[pyfunction]
#[pyo3(signature = (doc, tol=0.02))]
fn tree_drop_duplicate_leaves(doc: &Bound<'_, PyAny>, tol: f64) -> PyResult<(String, usize)> {
    let mut d = doc_arg(doc, "doc")?;
    let n = tree::drop_duplicate_leaves(&mut d.root, tol);
    Ok((d.to_json_string(), n))
}

/// similar_from_vec16(v) -> dict
///
/// The inverse of `similar_to_vec16`; accepts decoder output too (type = arg-max of
/// the first 3 entries, count rounded). Raises InvalidInputError on a wrong length,
/// NaN/Inf, a count outside 1..=10000 or a zero direction.
#[pyfunction]
fn similar_from_vec16<'py>(py: Python<'py>, v: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
    let p = SimilarParams::from_vec16(&v).map_err(tree_err)?;
    loads(py, p.to_json_value().to_string())
}

/// tree_merge_distances(doc, tolerance=0.005) -> (str, int)
///
/// The paper's merging of near-equal translation distances: returns the merged
/// tree's canonical JSON and how many distances changed.
#[pyfunction]
#[pyo3(signature = (doc, tolerance = tree::DEFAULT_MERGE_TOLERANCE))]
fn tree_merge_distances(doc: &Bound<'_, PyAny>, tolerance: f64) -> PyResult<(String, usize)> {
    let mut d = doc_arg(doc, "doc")?;
    let n = tree::merge_distances(&mut d.root, tolerance);
    Ok((d.to_json_string(), n))
}

/// tree_flatten(doc) -> list[dict]
///
/// The nodes in level order (breadth first, left before right), the form the
/// level-batched decoder and its losses use. Each dict: `index`, `path`, `level`
/// (root 0), `parent` (index, -1 for the root), `type` (0 split, 1 similar, 2
/// shape), `children` (list of indices), and for similar nodes `similar` (float64
/// (16,)), for shapes `shape_kind` (0 cuboid, 1 cylinder, 2 irregular), `shape_vec`
/// (8 / 7 / 6 floats as in `tree_assemble`) and `family` (or None).
#[pyfunction]
fn tree_flatten<'py>(doc: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyList>> {
    let py = doc.py();
    let d = doc_arg(doc, "doc")?;
    let mut nodes: Vec<(&Node, String, usize, i64)> =
        vec![(&d.root, tree::path::ROOT.to_string(), 0, -1)];
    let mut children: Vec<Vec<usize>> = Vec::new();
    let mut i = 0;
    while i < nodes.len() {
        let (n, p, level, _) = (nodes[i].0, nodes[i].1.clone(), nodes[i].2, nodes[i].3);
        let mut kids = Vec::new();
        match n {
            Node::Split(l, r) => {
                kids.push(nodes.len());
                nodes.push((l, tree::path::child(&p, "0"), level + 1, i as i64));
                kids.push(nodes.len());
                nodes.push((r, tree::path::child(&p, "1"), level + 1, i as i64));
            }
            Node::Similar(c, _) => {
                kids.push(nodes.len());
                nodes.push((c, tree::path::child(&p, "s"), level + 1, i as i64));
            }
            Node::Shape(_) => {}
        }
        children.push(kids);
        i += 1;
    }
    let out = PyList::empty(py);
    for (i, (n, p, level, parent)) in nodes.iter().enumerate() {
        let x = PyDict::new(py);
        x.set_item("index", i)?;
        x.set_item("path", p)?;
        x.set_item("level", level)?;
        x.set_item("parent", parent)?;
        x.set_item("type", n.node_type() as u8)?;
        x.set_item("children", children[i].clone())?;
        match n {
            Node::Similar(_, s) => {
                x.set_item("similar", PyArray1::from_vec(py, s.to_vec16().to_vec()))?;
            }
            Node::Shape(leaf) => {
                x.set_item("shape_kind", leaf.shape.kind() as u8)?;
                x.set_item("shape_vec", PyArray1::from_vec(py, shape_vec(&leaf.shape)))?;
                x.set_item("family", leaf.family.clone())?;
            }
            Node::Split(..) => {}
        }
        out.append(x)?;
    }
    Ok(out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(tree_validate, m)?)?;
    m.add_function(wrap_pyfunction!(tree_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(tree_to_json, m)?)?;
    m.add_function(wrap_pyfunction!(tree_assemble, m)?)?;
    m.add_function(wrap_pyfunction!(tree_stats, m)?)?;
    m.add_function(wrap_pyfunction!(tree_compare, m)?)?;
    m.add_function(wrap_pyfunction!(tree_pier_rows, m)?)?;
    m.add_function(wrap_pyfunction!(tree_merge_distances, m)?)?;
    m.add_function(wrap_pyfunction!(tree_clamp_to_box, m)?)?;
    m.add_function(wrap_pyfunction!(tree_snap_directions, m)?)?;
    m.add_function(wrap_pyfunction!(tree_drop_duplicate_leaves, m)?)?;
    m.add_function(wrap_pyfunction!(tree_flatten, m)?)?;
    m.add_function(wrap_pyfunction!(similar_to_vec16, m)?)?;
    m.add_function(wrap_pyfunction!(similar_from_vec16, m)?)?;
    m.add("TREE_FORMAT", tree::FORMAT)?;
    m.add("TREE_VERSION", tree::VERSION)?;
    m.add("DEFAULT_MERGE_TOLERANCE", tree::DEFAULT_MERGE_TOLERANCE)?;
    Ok(())
}
