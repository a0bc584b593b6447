//! Compact shards of training samples (the `--format shards` output).
//!
//! A shard `shard_XXXXXX.brs` holds up to `per_shard` [`TrainingSample`]s:
//!
//! ```text
//! b"BRSHARD1"                      8 bytes magic
//! u64 little-endian                header length H
//! H bytes of JSON                  {"format": "bridgerecon-shard", "version": 1,
//!                                   "samples": [{"seed", "components", "obb": [7],
//!                                   "tree": <tree document>, "params": {...},
//!                                   "camera": {"model", "width", "height", "params"},
//!                                   "points" | "grey" | "mask" | "qvec" | "tvec":
//!                                     {"offset", "shape", "dtype"}}, ...]}
//! payload                          raw little-endian arrays; offsets from the payload start
//! ```
//!
//! `points` (N, 3) float32 normalised frame; `grey`, `mask` (V, S, S) uint8;
//! `qvec` (V, 4), `tvec` (V, 3) float64 world-to-camera. numpy reads an array as
//! `np.frombuffer(payload, dtype, count, offset).reshape(shape)`.

use crate::training::{training_sample, TrainingOptions, TrainingSample};
use crate::write::sample_seed;
use crate::{Result, SynthError};
use rayon::prelude::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The shard magic.
pub const SHARD_MAGIC: &[u8; 8] = b"BRSHARD1";

fn put(payload: &mut Vec<u8>, bytes: &[u8], shape: &[usize], dtype: &str) -> Value {
    // keep every array 8-byte aligned
    while payload.len() & 7 != 0 {
        payload.push(0);
    }
    let off = payload.len();
    payload.extend_from_slice(bytes);
    json!({"offset": off, "shape": shape, "dtype": dtype})
}

/// Encodes samples as one shard (format in the module docs).
pub fn encode_shard(samples: &[TrainingSample]) -> Vec<u8> {
    let mut payload = Vec::new();
    let mut metas = Vec::with_capacity(samples.len());
    for s in samples {
        let v = s.views.len();
        // views are square (the network size); the camera is the photograph's
        let size = s
            .views
            .first()
            .map(|x| (x.grey.len() as f64).sqrt().round() as usize)
            .unwrap_or(0);
        let pts: Vec<u8> = s
            .points
            .iter()
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let grey: Vec<u8> = s
            .views
            .iter()
            .flat_map(|x| x.grey.iter().copied())
            .collect();
        let mask: Vec<u8> = s
            .views
            .iter()
            .flat_map(|x| x.mask.iter().copied())
            .collect();
        let q: Vec<u8> = s
            .views
            .iter()
            .flat_map(|x| x.image.qvec)
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let t: Vec<u8> = s
            .views
            .iter()
            .flat_map(|x| x.image.tvec)
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let camera = s.views.first().map(|x| {
            json!({"model": x.camera.model.name(), "width": x.camera.width, "height": x.camera.height, "params": x.camera.params})
        });
        metas.push(json!({
            "seed": s.seed,
            "components": s.components,
            "obb": s.obb,
            "tree": serde_json::from_str::<Value>(&s.tree_json).unwrap_or(Value::Null),
            "params": serde_json::from_str::<Value>(&s.params_json).unwrap_or(Value::Null),
            "camera": camera,
            "points": put(&mut payload, &pts, &[s.points.len(), 3], "float32"),
            "grey": put(&mut payload, &grey, &[v, size, size], "uint8"),
            "mask": put(&mut payload, &mask, &[v, size, size], "uint8"),
            "qvec": put(&mut payload, &q, &[v, 4], "float64"),
            "tvec": put(&mut payload, &t, &[v, 3], "float64"),
        }));
    }
    let header = json!({"format": "bridgerecon-shard", "version": 1, "samples": metas}).to_string();
    let mut out = Vec::with_capacity(16 + header.len() + payload.len());
    out.extend_from_slice(SHARD_MAGIC);
    out.extend_from_slice(&(header.len() as u64).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(&payload);
    out
}

/// The path of shard `index`: `shard_000042.brs`.
pub fn shard_path(out: &Path, index: usize) -> PathBuf {
    out.join(format!("shard_{index:06}.brs"))
}

/// Writes training samples `0..count` of dataset `seed` (sample `i` has seed
/// `sample_seed(seed, i)`, as in [`crate::generate_dataset`]) as shards of
/// `per_shard` samples into `out`, in parallel. Existing shards are kept (resume);
/// each is written to `.shard_XXXXXX.brs.partial` and renamed when complete.
/// `progress` gets the number of samples finished so far. Returns the number of
/// shards written by this call.
pub fn generate_shards(
    out: &Path,
    count: usize,
    seed: u64,
    per_shard: usize,
    opts: &TrainingOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<usize> {
    if per_shard == 0 {
        return Err(SynthError::Invalid("per_shard must be >= 1".into()));
    }
    std::fs::create_dir_all(out).map_err(|e| SynthError::io(out, e))?;
    let n_shards = count.div_ceil(per_shard);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let written = std::sync::atomic::AtomicUsize::new(0);
    (0..n_shards)
        .into_par_iter()
        .try_for_each(|k| -> Result<()> {
            let range = k * per_shard..((k + 1) * per_shard).min(count);
            let n = range.len();
            let path = shard_path(out, k);
            if !path.is_file() {
                let samples: Vec<TrainingSample> = range
                    .map(|i| training_sample(sample_seed(seed, i), opts))
                    .collect::<Result<_>>()?;
                let tmp = out.join(format!(".shard_{k:06}.brs.partial"));
                std::fs::write(&tmp, encode_shard(&samples))
                    .map_err(|e| SynthError::io(&tmp, e))?;
                std::fs::rename(&tmp, &path).map_err(|e| SynthError::io(&path, e))?;
                written.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            progress(done.fetch_add(n, std::sync::atomic::Ordering::Relaxed) + n);
            Ok(())
        })?;
    Ok(written.into_inner())
}
