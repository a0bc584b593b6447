//! Bindings for bridgerecon-synth: the in-memory training form and workspace writing.

use crate::errors;
use bridgerecon_geom::GeomError;
use bridgerecon_roi as roi;
use bridgerecon_synth as synth;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use synth::SynthError;

fn err(e: SynthError) -> PyErr {
    let msg = e.to_string();
    match e {
        SynthError::Io { .. } | SynthError::Image { .. } => errors::file(msg),
        SynthError::Geom {
            source: GeomError::Io { .. },
            ..
        } => errors::file(msg),
        SynthError::Geom { .. } => errors::format(msg),
        SynthError::OutOfRange { .. } | SynthError::Invalid(_) | SynthError::Tree { .. } => {
            errors::invalid(msg)
        }
    }
}

fn preset(s: &str) -> PyResult<synth::Preset> {
    synth::Preset::parse(s).map_err(err)
}

fn array<'py, T: numpy::Element>(
    py: Python<'py>,
    flat: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_vec(py, flat);
    Ok(a.reshape(shape.to_vec())?.into_any())
}

/// synth_training_sample(seed, *, size=256, views=(4, 8), points=(4000, 8000),
///     dense_samples=60000, tower_resolution=32, preset="train", probe_points=0,
///     deck_strip=False, deck_cables=False, deck_piers=False) -> dict
///
/// One training sample in memory (paper §3.1), deterministic in `seed`:
/// * `points` (N, 3) float32 — the dense cloud cropped by the ground-truth OBB and
///   subsampled to N in `points`, bridge-local normalised frame (OBB centre, x along
///   the bridge, OBB height 1).
/// * `probes` (K, probe_points, 3) float32 when `probe_points` > 0 — `probe_points`
///   of every cropped point at `PROBE_POSITIONS` (K = 4), and `profile` (32, 64)
///   float32, roi's profile_view of them; with `deck_strip` also `strip` (96, 512)
///   float32, roi's deck_strip of them.
/// * with `deck_cables`: `cables` (2, 12, 2048) float32, roi's deck_cables of every
///   cropped point (point counts above the deck: centre and side planes, metre rows
///   upwards, columns along the folded half length), `cables_fine` (2, 48, 2048)
///   float32 (the same points in quarter-metre rows, which the fans are read from),
///   and `cables_base` (float: the local height
///   its rows start at).
/// * with `deck_piers`: `piers` (12, 2048) float32, roi's deck_piers of every cropped
///   point (point counts under and in the deck's band: eighths of the clearance, then
///   quarters of the band, upwards; columns along the folded half length), and
///   `piers_band` (2,) float64 (the band's local heights).
/// * `grey`, `mask` (V, size, size) uint8 — V in `views` grey renders and their
///   re-projected foreground masks (0/255).
/// * `camera_model` str, `camera_params` (P,) float64 (COLMAP order), `width`,
///   `height`; `qvec` (V, 4) `[w, x, y, z]` and `tvec` (V, 3) world-to-camera poses
///   in the world frame (metres).
/// * `obb` (7,) float64 `(tx, ty, rz, dx, dy, tz, dz)`; `tree_json` (the
///   ground-truth tree document); `params_json`; `panels_per_half` (int: the copy
///   count of the tree's panel row); `components` (int).
///
/// Releases the GIL.
#[pyfunction]
#[pyo3(signature = (seed, *, size = 256, views = (4, 8), points = (4000, 8000), dense_samples = 60000, tower_resolution = 32, preset = "train", probe_points = 0, deck_strip = false, deck_cables = false, deck_piers = false))]
#[allow(clippy::too_many_arguments)]
fn synth_training_sample<'py>(
    py: Python<'py>,
    seed: u64,
    size: u32,
    views: (usize, usize),
    points: (usize, usize),
    dense_samples: usize,
    tower_resolution: usize,
    preset: &str,
    probe_points: usize,
    deck_strip: bool,
    deck_cables: bool,
    deck_piers: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = synth::TrainingOptions {
        preset: self::preset(preset)?,
        size,
        views: [views.0, views.1],
        points: [points.0, points.1],
        dense_samples,
        tower_resolution,
        probe_points,
        deck_strip,
        deck_cables,
        deck_piers,
    };
    let t = py
        .detach(|| synth::training_sample(seed, &opts))
        .map_err(err)?;
    let d = PyDict::new(py);
    let n = t.points.len();
    d.set_item(
        "points",
        array(
            py,
            t.points.iter().flatten().copied().collect::<Vec<f32>>(),
            &[n, 3],
        )?,
    )?;
    if probe_points > 0 {
        let k = t.probes.len() / (3 * probe_points);
        d.set_item("probes", array(py, t.probes, &[k, probe_points, 3])?)?;
        let (c, x) = (2 * roi::PROFILE_BINS, roi::PROFILE_BINS_X);
        d.set_item("profile", array(py, t.profile, &[c, x])?)?;
        if deck_strip {
            let (c, x) = (roi::STRIP_PLANES * roi::STRIP_ROWS, roi::STRIP_LENGTH);
            d.set_item("strip", array(py, t.strip, &[c, x])?)?;
        }
    }
    if deck_cables {
        let (c, r, x) = (roi::CABLE_PLANES, roi::CABLE_ROWS, roi::CABLE_LENGTH);
        d.set_item("cables", array(py, t.cables.cells, &[c, r, x])?)?;
        let f = roi::CABLE_FINE_ROWS * r;
        d.set_item("cables_fine", array(py, t.cables.fine, &[c, f, x])?)?;
        d.set_item("cables_base", t.cables.base_z)?;
    }
    if deck_piers {
        let (r, x) = (roi::PIER_ROWS, roi::PIER_LENGTH);
        d.set_item("piers", array(py, t.piers.cells, &[r, x])?)?;
        d.set_item("piers_band", PyArray1::from_vec(py, t.piers.band.to_vec()))?;
    }
    let v = t.views.len();
    let s = size as usize;
    d.set_item(
        "grey",
        array(
            py,
            t.views
                .iter()
                .flat_map(|x| x.grey.iter().copied())
                .collect::<Vec<u8>>(),
            &[v, s, s],
        )?,
    )?;
    d.set_item(
        "mask",
        array(
            py,
            t.views
                .iter()
                .flat_map(|x| x.mask.iter().copied())
                .collect::<Vec<u8>>(),
            &[v, s, s],
        )?,
    )?;
    if let Some(first) = t.views.first() {
        d.set_item("camera_model", first.camera.model.name())?;
        d.set_item(
            "camera_params",
            array(
                py,
                first.camera.params.clone(),
                &[first.camera.params.len()],
            )?,
        )?;
        d.set_item("width", first.camera.width)?;
        d.set_item("height", first.camera.height)?;
    }
    d.set_item(
        "qvec",
        array(
            py,
            t.views
                .iter()
                .flat_map(|x| x.image.qvec)
                .collect::<Vec<f64>>(),
            &[v, 4],
        )?,
    )?;
    d.set_item(
        "tvec",
        array(
            py,
            t.views
                .iter()
                .flat_map(|x| x.image.tvec)
                .collect::<Vec<f64>>(),
            &[v, 3],
        )?,
    )?;
    d.set_item("obb", array(py, t.obb.to_vec(), &[7])?)?;
    d.set_item("tree_json", t.tree_json)?;
    d.set_item("params_json", t.params_json)?;
    d.set_item("panels_per_half", t.panels_per_half)?;
    d.set_item("components", t.components)?;
    d.set_item("seed", t.seed)?;
    Ok(d)
}

#[allow(clippy::too_many_arguments)]
fn options(
    preset: &str,
    image_size: (u32, u32),
    views: usize,
    dense_samples: usize,
    sparse_points: usize,
    tower_resolution: usize,
    sparse_format: &str,
) -> PyResult<synth::SynthOptions> {
    let sparse_format = match sparse_format {
        "text" => synth::SparseFormat::Text,
        "binary" => synth::SparseFormat::Binary,
        o => {
            return Err(errors::invalid(format!(
                "sparse_format must be \"text\" or \"binary\", got {o:?}"
            )))
        }
    };
    Ok(synth::SynthOptions {
        image_size,
        views,
        dense_samples,
        sparse_points,
        tower_resolution,
        sparse_format,
        ..synth::SynthOptions::preset(self::preset(preset)?)
    })
}

/// synth_write_sample(out_dir, seed, *, preset="test", image_size=(1024, 768), views=24,
///     dense_samples=300000, sparse_points=12000, tower_resolution=32,
///     sparse_format="text") -> dict
///
/// Generates sample `seed` and writes it as a COLMAP workspace with `labels/`
/// (layout in the crate docs) into `out_dir`. Returns counts: `images`, `points3d`,
/// `dense_points`, `components`. Releases the GIL.
#[pyfunction]
#[pyo3(signature = (out_dir, seed, *, preset = "test", image_size = (1024, 768), views = 24, dense_samples = 300000, sparse_points = 12000, tower_resolution = 32, sparse_format = "text"))]
#[allow(clippy::too_many_arguments)]
fn synth_write_sample<'py>(
    py: Python<'py>,
    out_dir: PathBuf,
    seed: u64,
    preset: &str,
    image_size: (u32, u32),
    views: usize,
    dense_samples: usize,
    sparse_points: usize,
    tower_resolution: usize,
    sparse_format: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = options(
        preset,
        image_size,
        views,
        dense_samples,
        sparse_points,
        tower_resolution,
        sparse_format,
    )?;
    let s = py
        .detach(|| {
            let s = synth::generate_sample(seed, &opts)?;
            synth::write_workspace(&s, &out_dir)?;
            Ok::<_, SynthError>(s)
        })
        .map_err(err)?;
    let d = PyDict::new(py);
    d.set_item("images", s.reconstruction.images.len())?;
    d.set_item("points3d", s.reconstruction.points3d.len())?;
    d.set_item("dense_points", s.dense.len())?;
    d.set_item("components", s.components.len())?;
    Ok(d)
}

/// synth_generate_dataset(out_dir, count, seed, *, preset="train", image_size=(1024, 768),
///     views=24, dense_samples=300000, sparse_points=12000, tower_resolution=32,
///     sparse_format="text") -> int
///
/// Writes samples `0..count` as `out_dir/sample_XXXXXX/` workspaces in parallel;
/// existing samples are kept (resume). Returns how many were written.
#[pyfunction]
#[pyo3(signature = (out_dir, count, seed, *, preset = "train", image_size = (1024, 768), views = 24, dense_samples = 300000, sparse_points = 12000, tower_resolution = 32, sparse_format = "text"))]
#[allow(clippy::too_many_arguments)]
fn synth_generate_dataset(
    py: Python<'_>,
    out_dir: PathBuf,
    count: usize,
    seed: u64,
    preset: &str,
    image_size: (u32, u32),
    views: usize,
    dense_samples: usize,
    sparse_points: usize,
    tower_resolution: usize,
    sparse_format: &str,
) -> PyResult<usize> {
    let opts = options(
        preset,
        image_size,
        views,
        dense_samples,
        sparse_points,
        tower_resolution,
        sparse_format,
    )?;
    py.detach(|| synth::generate_dataset(&out_dir, count, seed, &opts, &|_| {}))
        .map_err(err)
}

/// synth_generate_shards(out_dir, count, seed, *, per_shard=64, size=256, views=(4, 8),
///     points=(4000, 8000), dense_samples=60000, tower_resolution=32, preset="train") -> int
///
/// Writes training samples `0..count` (the form of [`synth_training_sample`]) as
/// `out_dir/shard_XXXXXX.brs` files of `per_shard` samples (format: the synth crate's
/// `shard` module docs); existing shards are kept (resume). Returns how many shards
/// were written. Releases the GIL.
#[pyfunction]
#[pyo3(signature = (out_dir, count, seed, *, per_shard = 64, size = 256, views = (4, 8), points = (4000, 8000), dense_samples = 60000, tower_resolution = 32, preset = "train"))]
#[allow(clippy::too_many_arguments)]
fn synth_generate_shards(
    py: Python<'_>,
    out_dir: PathBuf,
    count: usize,
    seed: u64,
    per_shard: usize,
    size: u32,
    views: (usize, usize),
    points: (usize, usize),
    dense_samples: usize,
    tower_resolution: usize,
    preset: &str,
) -> PyResult<usize> {
    let opts = synth::TrainingOptions {
        preset: self::preset(preset)?,
        size,
        views: [views.0, views.1],
        points: [points.0, points.1],
        dense_samples,
        tower_resolution,
        probe_points: 0,
        deck_strip: false,
        deck_cables: false,
        deck_piers: false,
    };
    py.detach(|| synth::generate_shards(&out_dir, count, seed, per_shard, &opts, &|_| {}))
        .map_err(err)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(synth_generate_shards, m)?)?;
    m.add_function(wrap_pyfunction!(synth_training_sample, m)?)?;
    m.add_function(wrap_pyfunction!(synth_write_sample, m)?)?;
    m.add_function(wrap_pyfunction!(synth_generate_dataset, m)?)?;
    Ok(())
}
