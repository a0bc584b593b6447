//! The compact training form (paper §3.1): a sparse cloud of 4k–8k points and 4–8
//! views (grey render + re-projected foreground mask) at the network's input size,
//! plus labels, all in memory.
//!
//! The cloud is the dense cloud cropped by the ground-truth OBB (terrain inside the
//! box stays, as it would at inference), subsampled, in the bridge-local normalised
//! frame. The mask of a view is roi's occupancy mask ([`bridgerecon_roi::occupancy_masks`])
//! of the cropped dense points — every pixel a point projects into (distortion and
//! roi's visibility rule included), dilated by one pixel (4-neighbourhood) — at the
//! network size, stored as bytes 0/255. Inference (recon's views stage) calls the
//! same function, so the masks are byte-for-byte those the network was trained on.

use crate::sample::{generate_sample, Preset, Sample, SynthOptions};
use crate::{Result, SynthError};
use bridgerecon_geom::camera::Camera;
use bridgerecon_geom::colmap::Image;
use bridgerecon_roi::{
    grey_view, occupancy_masks, occupancy_to_bytes, CameraView, EmptyViewPolicy,
};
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
    /// Points per probe ([`bridgerecon_roi::probe_points`] at
    /// [`bridgerecon_roi::PROBE_POSITIONS`] of the whole crop); above 0 the sample
    /// also has its profile ([`bridgerecon_roi::profile_view`]); 0: neither.
    pub probe_points: usize,
    /// With `probe_points > 0`: the sample also has its deck strip
    /// ([`bridgerecon_roi::deck_strip`] of the whole crop).
    pub deck_strip: bool,
    /// The sample also has the points above its deck
    /// ([`bridgerecon_roi::deck_cables`] of the whole crop), for the cable fans'
    /// anchors ([`bridgerecon_roi::cable_anchors`]).
    pub deck_cables: bool,
    /// The sample also has the points under and in its deck's band
    /// ([`bridgerecon_roi::deck_piers`] of the whole crop), for the pier rows.
    pub deck_piers: bool,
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
            probe_points: 0,
            deck_strip: false,
            deck_cables: false,
            deck_piers: false,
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
    /// `PROBE_POSITIONS.len() × probe_points × 3` probe coordinates (empty when
    /// `probe_points` is 0), from every cropped point, not only the `points`.
    pub probes: Vec<f32>,
    /// `2 · PROFILE_BINS × PROFILE_BINS_X` profile cells of the whole crop (empty
    /// when `probe_points` is 0).
    pub profile: Vec<f32>,
    /// `STRIP_PLANES · STRIP_ROWS × STRIP_LENGTH` deck strip cells of the whole crop (empty unless
    /// `deck_strip` and `probe_points > 0`).
    pub strip: Vec<f32>,
    /// The points above the deck (empty cells unless `deck_cables`).
    pub cables: bridgerecon_roi::DeckCables,
    /// The points under and in the deck's band (empty cells unless `deck_piers`).
    pub piers: bridgerecon_roi::DeckPiers,
    pub views: Vec<TrainingView>,
    /// The tree document (with the OBB) as JSON.
    pub tree_json: String,
    /// `(tx, ty, rz, dx, dy, tz, dz)`.
    pub obb: [f64; 7],
    /// `BridgeParams` as JSON.
    pub params_json: String,
    /// Deck panels per half deck ([`crate::BridgeParams::panels_per_half`]: the copy
    /// count of the tree's panel row).
    pub panels_per_half: u32,
    /// Number of assembled components.
    pub components: usize,
}

/// The training masks (bytes 0/255, `size × size`) of `points` (world) in every
/// view of `camera` (any size: the mask uses the scale `size/W, size/H`, as recon
/// does for a photograph): roi's occupancy masks, a view that sees nothing (or an
/// empty crop) all zero.
pub(crate) fn occupancy_bytes(
    points: &[[f64; 3]],
    camera: &Camera,
    images: &[Image],
    size: u32,
) -> Result<Vec<Vec<u8>>> {
    let (w, h) = (size as usize, size as usize);
    if points.is_empty() {
        return Ok(vec![vec![0u8; w * h]; images.len()]);
    }
    let roi_err =
        |e: bridgerecon_roi::RoiError| SynthError::Invalid(format!("training masks: {e}"));
    let views = images
        .iter()
        .map(|im| CameraView::from_colmap(im, camera))
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(roi_err)?;
    let set = occupancy_masks(points, &views, w, h, EmptyViewPolicy::Warn).map_err(roi_err)?;
    Ok(set
        .masks
        .iter()
        .map(|m| occupancy_to_bytes(&m.data))
        .collect())
}

/// Aspect ratios of the simulated photographs (width / height): 4:3 (most UAV
/// cameras, and synth's workspaces), 3:2 and 16:9.
const ASPECTS: [(u32, u32); 3] = [(4, 3), (3, 2), (16, 9)];

/// The size a training view is rendered at before it is squeezed to `size × size`:
/// a photograph's aspect ratio (4:3 with probability 0.6, else 3:2 or 16:9), the
/// height 1.5 × `size`. Inference squeezes a real photograph the same way, with the
/// same call ([`grey_view`]) and masks at the same anisotropic scale.
fn render_size(size: u32, rng: &mut ChaCha8Rng) -> (u32, u32) {
    let u = rng.random_range(0.0..1.0f64);
    let (a, b) = ASPECTS[if u < 0.6 {
        0
    } else if u < 0.8 {
        1
    } else {
        2
    }];
    let h = (3 * size).div_ceil(2);
    ((h * a).div_ceil(b), h)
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
    training_sample_and_crop(seed, opts).map(|(t, _)| t)
}

/// [`training_sample`] and the cropped dense points (world) its masks come from.
pub(crate) fn training_sample_and_crop(
    seed: u64,
    opts: &TrainingOptions,
) -> Result<(TrainingSample, Vec<[f64; 3]>)> {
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
    let render = render_size(opts.size, &mut rng);
    let so = SynthOptions {
        image_size: render,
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
    let close = if opts.probe_points > 0 {
        bridgerecon_roi::close_ups(
            &crop,
            |p| f.to_local(p),
            [f.dx, f.dy, f.dz],
            opts.probe_points,
            opts.deck_strip,
            seed,
        )
        .map_err(|e| SynthError::Invalid(format!("training probes: {e}")))?
    } else {
        bridgerecon_roi::CloseUps::default()
    };
    let camera = s
        .reconstruction
        .cameras
        .values()
        .next()
        .cloned()
        .ok_or_else(|| SynthError::Invalid("sample without a camera".into()))?;
    let images: Vec<Image> = s
        .reconstruction
        .images
        .values()
        .map(|img| {
            let mut image = img.clone();
            image.points2d.clear();
            image
        })
        .collect();
    let masks = occupancy_bytes(&crop, &camera, &images, opts.size)?;
    let greys = s
        .renders
        .iter()
        .map(|g| grey_view(g, render.0, render.1, opts.size))
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|e| SynthError::Invalid(format!("training views: {e}")))?;
    let views = images
        .into_iter()
        .zip(greys)
        .zip(masks)
        .map(|((image, grey), mask)| TrainingView {
            grey,
            mask,
            camera: camera.clone(),
            image,
        })
        .collect();
    let local: Vec<[f32; 3]> = if opts.deck_cables || opts.deck_piers {
        crop.iter()
            .map(|&p| f.to_local(p).map(|x| x as f32))
            .collect()
    } else {
        Vec::new()
    };
    let [_, _, _, box_dx, box_dy, _, box_dz] = f.to_obb7();
    let (half_x, half_y) = (0.5 * box_dx / box_dz, 0.5 * box_dy / box_dz);
    let cables = if opts.deck_cables {
        bridgerecon_roi::deck_cables(&local, half_x, half_y, box_dz)
            .map_err(|e| SynthError::Invalid(format!("training cables: {e}")))?
    } else {
        bridgerecon_roi::DeckCables::default()
    };
    let piers = if opts.deck_piers {
        bridgerecon_roi::deck_piers(&local, half_x, half_y)
            .map_err(|e| SynthError::Invalid(format!("training piers: {e}")))?
    } else {
        bridgerecon_roi::DeckPiers::default()
    };
    let mut doc = TreeDoc::new(s.bridge.tree.clone());
    doc.obb = Some(f);
    let t = TrainingSample {
        seed,
        points,
        probes: close.probes,
        profile: close.profile,
        strip: close.strip,
        cables,
        piers,
        views,
        tree_json: doc.to_json_string(),
        obb: f.to_obb7(),
        params_json: serde_json::to_string(&s.bridge.params).unwrap_or_default(),
        panels_per_half: s.bridge.params.panels_per_half(),
        components: s.components.len(),
    };
    Ok((t, crop))
}

#[cfg(test)]
mod tests {
    use super::*;
    use bridgerecon_roi::occupancy_mask;

    /// DESIGN.md: a view rasterised for training is byte-for-byte the view rasterised
    /// at inference. Recompute every mask as recon's views stage does (roi's
    /// `CameraView::from_colmap` of the stored camera and pose, `occupancy_masks` at
    /// the view size, then the /255 scaling of training) and compare bytes.
    #[test]
    fn training_masks_are_the_inference_masks() {
        let opts = TrainingOptions {
            size: 64,
            views: [3, 4],
            points: [500, 800],
            dense_samples: 6000,
            tower_resolution: 8,
            ..TrainingOptions::default()
        };
        let (t, crop) = training_sample_and_crop(7, &opts).expect("sample");
        assert!(!crop.is_empty());
        let cams: Vec<CameraView> = t
            .views
            .iter()
            .map(|v| CameraView::from_colmap(&v.image, &v.camera).expect("view"))
            .collect();
        let set = occupancy_masks(&crop, &cams, 64, 64, EmptyViewPolicy::Warn).expect("masks");
        assert_eq!(set.masks.len(), t.views.len());
        let mut seen = 0;
        for ((v, m), cam) in t.views.iter().zip(&set.masks).zip(&cams) {
            assert_eq!(v.mask.len(), 64 * 64);
            assert_eq!(v.grey.len(), 64 * 64);
            // rendered as a photograph (4:3, 3:2 or 16:9) and squeezed like one
            assert_eq!(v.camera.height, 96);
            assert!(v.camera.width > v.camera.height, "{}", v.camera.width);
            assert_eq!(occupancy_to_bytes(&m.data), v.mask, "view {}", v.image.name);
            // the network input, as training's collate (mask / 255) and inference see it
            let train: Vec<f32> = v.mask.iter().map(|&b| f32::from(b) / 255.0).collect();
            assert_eq!(train, m.data);
            if m.visible > 0 {
                seen += 1;
                assert_eq!(
                    m.data,
                    occupancy_mask(&crop, cam, 64, 64).expect("single").data
                );
                assert!(v.mask.contains(&255));
            }
            assert!(v.mask.iter().all(|&b| b == 0 || b == 255));
        }
        assert!(seen >= 2, "{seen} views see the bridge");
    }

    /// The probes and profile of a training sample are roi's of every cropped point
    /// in the local frame, as recon's encode stage computes them.
    #[test]
    fn training_probes_are_the_inference_probes() {
        let opts = TrainingOptions {
            size: 32,
            views: [2, 2],
            points: [100, 100],
            dense_samples: 6000,
            tower_resolution: 8,
            probe_points: 32,
            deck_strip: true,
            ..TrainingOptions::default()
        };
        let (t, crop) = training_sample_and_crop(11, &opts).expect("sample");
        let doc: serde_json::Value = serde_json::from_str(&t.tree_json).expect("json");
        assert!(doc["obb"].is_object());
        let f = bridgerecon_tree::LocalFrame::from_obb7(t.obb).expect("frame");
        let local: Vec<[f32; 3]> = crop
            .iter()
            .map(|&p| {
                let q = f.to_local(p);
                [q[0] as f32, q[1] as f32, q[2] as f32]
            })
            .collect();
        let (hx, hy) = (0.5 * f.dx / f.dz, 0.5 * f.dy / f.dz);
        let probes = bridgerecon_roi::probe_points(
            &local,
            hx,
            hy,
            &bridgerecon_roi::PROBE_POSITIONS,
            32,
            11,
        )
        .expect("probes");
        assert_eq!(t.probes, probes);
        assert_eq!(t.probes.len(), 4 * 32 * 3);
        assert_eq!(
            t.profile,
            bridgerecon_roi::profile_view(&local, hx, hy).expect("profile")
        );
        assert_eq!(
            t.strip,
            bridgerecon_roi::deck_strip(&local, hx, hy).expect("strip")
        );
        assert!(t.strip.iter().any(|&v| v > 0.0));
        // panels_per_half is the copy count of the tree's panel row (a translate-1D
        // along x, the first similar node of the tree in pre-order)
        fn first_row(n: &bridgerecon_tree::Node) -> Option<u32> {
            use bridgerecon_tree::{Node, SimilarParams};
            match n {
                Node::Similar(c, p) => match p {
                    SimilarParams::Translate1D { count, .. } => Some(*count),
                    _ => first_row(c),
                },
                Node::Split(a, b) => first_row(a).or_else(|| first_row(b)),
                Node::Shape(_) => None,
            }
        }
        let doc = bridgerecon_tree::TreeDoc::from_json_str(&t.tree_json).expect("tree");
        assert_eq!(first_row(&doc.root), Some(t.panels_per_half));
        let none = TrainingOptions {
            probe_points: 0,
            ..opts
        };
        let t0 = training_sample(11, &none).expect("sample");
        assert!(t0.probes.is_empty() && t0.profile.is_empty() && t0.strip.is_empty());
        assert_eq!(t0.points, t.points);
    }
}
