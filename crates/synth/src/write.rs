//! Writing samples: a COLMAP workspace with `labels/` beside it, and whole datasets
//! (rayon across samples, each written to a temporary folder and renamed when
//! complete, so an interrupted run never leaves a half sample and a re-run resumes).
//!
//! ```text
//! <sample>/images/view_000.png ...        grey renders (8-bit)
//! <sample>/sparse/0/{cameras,images,points3D}.{txt|bin}
//! <sample>/dense/fused.ply                 MVS-like cloud, float32, with colours
//! <sample>/labels/tree.json                ground-truth tree document (with OBB)
//! <sample>/labels/obb.json                 {"tx","ty","rz","dx","dy","tz","dz"}
//! <sample>/labels/components.json          assembled components (local + world)
//! <sample>/labels/params.json              BridgeParams
//! <sample>/labels/gt_mesh.ply              ground-truth mesh, world frame
//! <sample>/labels/gt_points.ply            noise-free surface samples, world frame
//! ```

use crate::sample::{generate_sample, Sample, SparseFormat, SynthOptions};
use crate::{Result, SynthError};
use bridgerecon_geom::io::ply::{
    write_ply_cloud, write_ply_mesh, PlyEncoding, PlyScalar, PlyWriteOptions,
};
use bridgerecon_geom::PointCloud;
use bridgerecon_tree::{Shape, TreeDoc};
use rayon::prelude::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn mkdir(p: &Path) -> Result<()> {
    std::fs::create_dir_all(p).map_err(|e| SynthError::io(p, e))
}
fn write(p: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(p, bytes).map_err(|e| SynthError::io(p, e))
}

fn shape_json(s: &Shape) -> Value {
    match s {
        Shape::Cuboid(c) => json!({"type": "cuboid", "a": c.a, "b": c.b, "w": c.w, "h": c.h}),
        Shape::Cylinder(c) => json!({"type": "cylinder", "a": c.a, "b": c.b, "r": c.r}),
        Shape::Irregular(g) => json!({
            "type": "irregular",
            "bbox": {"min": g.bbox.min, "max": g.bbox.max},
            "resolution": g.resolution,
            "placement": {"linear": g.placement.linear, "translation": g.placement.translation},
        }),
    }
}

/// The `labels/obb.json` object.
pub fn obb_json(sample: &Sample) -> Value {
    let f = &sample.bridge.frame;
    json!({"tx": f.tx, "ty": f.ty, "rz": f.rz, "dx": f.dx, "dy": f.dy, "tz": f.tz, "dz": f.dz})
}

/// Encodes a grey image as PNG.
pub fn png_grey(pixels: &[u8], width: u32, height: u32, path_for_errors: &Path) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let enc = image::codecs::png::PngEncoder::new(&mut out);
    image::ImageEncoder::write_image(enc, pixels, width, height, image::ExtendedColorType::L8)
        .map_err(|e| SynthError::Image {
            path: path_for_errors.to_path_buf(),
            message: e.to_string(),
        })?;
    Ok(out)
}

/// Writes `sample` as a workspace into `dir` (created; existing files replaced).
pub fn write_workspace(sample: &Sample, dir: &Path) -> Result<()> {
    let opts = &sample.options;
    let (w, h) = opts.image_size;
    let images = dir.join("images");
    let sparse = dir.join("sparse").join("0");
    let dense = dir.join("dense");
    let labels = dir.join("labels");
    for d in [&images, &sparse, &dense, &labels] {
        mkdir(d)?;
    }
    for (img, px) in sample.reconstruction.images.values().zip(&sample.renders) {
        let p = images.join(&img.name);
        write(&p, &png_grey(px, w, h, &p)?)?;
    }
    let r = &sample.reconstruction;
    match opts.sparse_format {
        SparseFormat::Text => r.write_text(&sparse),
        SparseFormat::Binary => r.write_binary(&sparse),
    }
    .map_err(|e| SynthError::geom("writing sparse/0", e))?;
    let f32le = PlyWriteOptions {
        encoding: PlyEncoding::BinaryLittleEndian,
        scalar: PlyScalar::F32,
    };
    let f64le = PlyWriteOptions {
        encoding: PlyEncoding::BinaryLittleEndian,
        scalar: PlyScalar::F64,
    };
    write_ply_cloud(&dense.join("fused.ply"), &sample.dense, f32le)
        .map_err(|e| SynthError::geom("dense/fused.ply", e))?;
    let mut doc = TreeDoc::new(sample.bridge.tree.clone());
    doc.obb = Some(sample.bridge.frame);
    write(&labels.join("tree.json"), doc.to_json_string().as_bytes())?;
    let pretty = |v: &Value| serde_json::to_string_pretty(v).unwrap_or_default() + "\n";
    write(
        &labels.join("obb.json"),
        pretty(&obb_json(sample)).as_bytes(),
    )?;
    let comps: Vec<Value> = sample
        .components
        .iter()
        .map(|c| {
            json!({
                "id": c.id, "name": c.name(), "kind": c.kind.name(), "family": c.family,
                "path": c.path, "copy": c.copy, "local": shape_json(&c.local), "world": shape_json(&c.world),
            })
        })
        .collect();
    write(
        &labels.join("components.json"),
        pretty(&Value::Array(comps)).as_bytes(),
    )?;
    let params = serde_json::to_value(&sample.bridge.params).unwrap_or(Value::Null);
    write(
        &labels.join("params.json"),
        pretty(&json!({"seed": sample.seed, "params": params})).as_bytes(),
    )?;
    write_ply_mesh(&labels.join("gt_mesh.ply"), &sample.gt_mesh, f64le)
        .map_err(|e| SynthError::geom("gt_mesh.ply", e))?;
    write_ply_cloud(
        &labels.join("gt_points.ply"),
        &PointCloud::from_positions(sample.gt_points.clone()),
        f64le,
    )
    .map_err(|e| SynthError::geom("gt_points.ply", e))?;
    Ok(())
}

/// The folder of sample `index` inside a dataset: `sample_000042`.
pub fn sample_dir(out: &Path, index: usize) -> PathBuf {
    out.join(format!("sample_{index:06}"))
}

/// The seed of sample `index` of a dataset with seed `seed` (a SplitMix64 step, so
/// neighbouring indices give unrelated bridges).
pub fn sample_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed.wrapping_add((index as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Writes samples `0..count` of the dataset `seed` into `out` as workspaces, in
/// parallel (rayon). Samples whose folder already exists are skipped (resume);
/// each is built in `.sample_XXXXXX.partial` and renamed when complete. `progress`
/// is called with the number of samples finished so far (skipped ones included).
/// Returns how many samples were written by this call.
pub fn generate_dataset(
    out: &Path,
    count: usize,
    seed: u64,
    opts: &SynthOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<usize> {
    mkdir(out)?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let written = std::sync::atomic::AtomicUsize::new(0);
    (0..count).into_par_iter().try_for_each(|i| -> Result<()> {
        let fin = sample_dir(out, i);
        if !fin.is_dir() {
            let tmp = out.join(format!(".sample_{i:06}.partial"));
            if tmp.exists() {
                std::fs::remove_dir_all(&tmp).map_err(|e| SynthError::io(&tmp, e))?;
            }
            let s = generate_sample(sample_seed(seed, i), opts)?;
            write_workspace(&s, &tmp)?;
            std::fs::rename(&tmp, &fin).map_err(|e| SynthError::io(&fin, e))?;
            written.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(n);
        Ok(())
    })?;
    Ok(written.into_inner())
}
