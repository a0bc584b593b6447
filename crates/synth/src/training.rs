//! The compact training form (paper §3.1): a sparse cloud of 4k–8k points and 4–8
//! views (grey render + re-projected foreground mask) at the network's input size,
//! plus labels, all in memory.
//!
//! The cloud is the dense cloud cropped by the ground-truth OBB (terrain inside the
//! box stays, as it would at inference), subsampled, in the bridge-local normalised
//! frame. The mask of a view marks every pixel that a cropped dense point projects
//! into (distortion included), dilated by one pixel (4-neighbourhood).
//!
//! TODO(roi): the roi crate owns the inference-time splat (`splat_mask`); once the
//! Python side can call it, training should use that one so both are byte-identical.

use crate::sample::{generate_sample, Preset, Sample, SynthOptions};
use crate::{Result, SynthError};
use bridgerecon_geom::camera::Camera;
use bridgerecon_geom::colmap::Image;
use bridgerecon_tree::TreeDoc;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Options of [`training_sample`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingOptions {
    pub preset: Preset,
    /// Square view size (the network input), pixels.
    pub size: u32,
    /// Inclusive range of the number of views.
    pub views: [usize; 2],
    /// Inclusive range of the number of cloud points.
    pub points: [usize; 2],
    /// Bridge surface samples before thinning (feeds the masks and the cloud).
    pub dense_samples: usize,
    /// Tower occupancy grid cells per axis.
    pub tower_resolution: usize,
}

impl Default for TrainingOptions {
    /// 256² views, 4–8 of them, 4k–8k points, 60k dense samples, 32³ towers.
    fn default() -> Self {
        TrainingOptions {
            preset: Preset::Train,
            size: 256,
            views: [4, 8],
            points: [4000, 8000],
            dense_samples: 60_000,
            tower_resolution: 32,
        }
    }
}

/// One view of a training sample.
#[derive(Debug, Clone)]
pub struct TrainingView {
    /// Grey render, `size × size`, row-major.
    pub grey: Vec<u8>,
    /// Foreground mask (0 or 255), `size × size`, row-major.
    pub mask: Vec<u8>,
    pub camera: Camera,
    /// World-to-camera pose (world frame).
    pub image: Image,
}

/// A training sample: inputs and labels.
#[derive(Debug, Clone)]
pub struct TrainingSample {
    pub seed: u64,
    /// `(N, 3)` points in the bridge-local normalised frame.
    pub points: Vec<[f32; 3]>,
    pub views: Vec<TrainingView>,
    /// The tree document (with the OBB) as JSON.
    pub tree_json: String,
    /// `(tx, ty, rz, dx, dy, tz, dz)`.
    pub obb: [f64; 7],
    /// `BridgeParams` as JSON.
    pub params_json: String,
    /// Number of assembled components.
    pub components: usize,
}

/// The foreground mask of `points` (world) seen by `camera` at `image`: 255 where a
/// point projects (its pixel and the 4 neighbours), 0 elsewhere; `height × width`.
pub fn splat_mask(points: &[[f64; 3]], camera: &Camera, image: &Image) -> Vec<u8> {
    let (w, h) = (camera.width as i64, camera.height as i64);
    let mut m = vec![0u8; (w * h) as usize];
    for p in points {
        let Some(px) = camera.cam_to_pixel(image.world_to_cam(*p)) else {
            continue;
        };
        if !(px[0] >= 0.0 && px[1] >= 0.0 && px[0] < w as f64 && px[1] < h as f64) {
            continue;
        }
        let (i, j) = (px[0] as i64, px[1] as i64);
        for (di, dj) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (u, v) = (i + di, j + dj);
            if u >= 0 && v >= 0 && u < w && v < h {
                m[(v * w + u) as usize] = 255;
            }
        }
    }
    m
}

/// The dense points inside the sample's OBB (enlarged by 2 %), world frame.
pub(crate) fn crop_obb(sample: &Sample) -> Vec<[f64; 3]> {
    let f = &sample.bridge.frame;
    let half = [0.51 * f.dx / f.dz, 0.51 * f.dy / f.dz, 0.51];
    sample
        .dense
        .positions
        .iter()
        .copied()
        .filter(|&p| {
            let q = f.to_local(p);
            (0..3).all(|k| q[k].abs() <= half[k])
        })
        .collect()
}

/// Generates the training form of sample `seed`.
pub fn training_sample(seed: u64, opts: &TrainingOptions) -> Result<TrainingSample> {
    if opts.size == 0
        || opts.views[0] < 2
        || opts.views[0] > opts.views[1]
        || opts.points[0] > opts.points[1]
    {
        return Err(SynthError::Invalid(format!(
            "training options need size > 0, 2 <= views[0] <= views[1], points[0] <= points[1], got {opts:?}"
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5452_4149_4e49_4e47);
    let views = rng.random_range(opts.views[0]..=opts.views[1]);
    let n_points = rng.random_range(opts.points[0]..=opts.points[1]);
    let so = SynthOptions {
        image_size: (opts.size, opts.size),
        views,
        dense_samples: opts.dense_samples,
        sparse_points: 0,
        tower_resolution: opts.tower_resolution,
        visibility_size: (200, 200),
        terrain_cells: 64,
        ..SynthOptions::preset(opts.preset)
    };
    let s = generate_sample(seed, &so)?;
    let crop = crop_obb(&s);
    let f = s.bridge.frame;
    // subsample without replacement (partial Fisher–Yates); repeat when short
    let mut idx: Vec<usize> = (0..crop.len()).collect();
    let mut points = Vec::with_capacity(n_points);
    if !idx.is_empty() {
        for k in 0..n_points {
            let m = k % idx.len();
            if m == 0 && k > 0 {
                // a second pass over a small cloud
            }
            let j = rng.random_range(m..idx.len());
            idx.swap(m, j);
            let q = f.to_local(crop[idx[m]]);
            points.push([q[0] as f32, q[1] as f32, q[2] as f32]);
        }
    }
    let camera = s
        .reconstruction
        .cameras
        .values()
        .next()
        .cloned()
        .ok_or_else(|| SynthError::Invalid("sample without a camera".into()))?;
    let views = s
        .reconstruction
        .images
        .values()
        .zip(&s.renders)
        .map(|(img, grey)| {
            let mut image = img.clone();
            image.points2d.clear();
            TrainingView {
                grey: grey.clone(),
                mask: splat_mask(&crop, &camera, &image),
                camera: camera.clone(),
                image,
            }
        })
        .collect();
    let mut doc = TreeDoc::new(s.bridge.tree.clone());
    doc.obb = Some(f);
    Ok(TrainingSample {
        seed,
        points,
        views,
        tree_json: doc.to_json_string(),
        obb: f.to_obb7(),
        params_json: serde_json::to_string(&s.bridge.params).unwrap_or_default(),
        components: s.components.len(),
    })
}
