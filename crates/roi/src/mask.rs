//! 2D regions of interest (paper §2.2.2): the cropped cloud projected into each
//! photograph with the full camera model and rasterised into a foreground mask
//! (binary occupancy, the network input) or a density splat.
//!
//! **Projection.** `p_cam = R p_world + t` (COLMAP world-to-camera pose), then
//! [`Camera::cam_to_pixel`] (distortion included, COLMAP pixel convention: the
//! top-left pixel's centre is `(0.5, 0.5)`). A point is *visible* when it is in front
//! of the camera, its normalised radius `‖(x/z, y/z)‖` is within 1.25 × the largest
//! undistorted radius of the image border (polynomial distortion folds far-off-axis
//! points back into the picture; COLMAP does not guard this, we do), and its pixel
//! lies in `[0, W) × [0, H)`.
//!
//! **Output size.** A mask of `w × h` pixels for a `W × H` photograph uses the pixel
//! `(u·w/W, v·h/H)`. That is exactly the projection of a camera whose intrinsics are
//! scaled, `fx·w/W, cx·w/W, fy·h/H, cy·h/H` (distortion acts on normalised coordinates
//! and is unchanged) — [`Camera::scaled`] for two-focal models, and for single-focal
//! models when `w/W = h/H` (with unequal factors, `Camera::scaled` uses the mean
//! focal; this module stays exact). So a mask can be splatted directly at the
//! network's input size, never resampled.
//!
//! **Density splat.** Each visible point carries weight 1, spread bilinearly over the four
//! pixel centres around it: with `x = u − 0.5, y = v − 0.5`, `i = ⌊x⌋, j = ⌊y⌋`,
//! `a = x − i, b = y − j`, pixel `(i, j)` gets `(1−a)(1−b)`, `(i+1, j)` gets `a(1−b)`,
//! `(i, j+1)` gets `(1−a)b`, `(i+1, j+1)` gets `ab` — each neighbour weighted by its
//! closeness, weights summing to 1 (the paper writes `dᵢ/Σdᵢ` with `dᵢ` the distance,
//! which taken literally favours the *farther* pixels; bilinear weights are what its
//! "distance-based accumulation" means). Weight falling on pixels outside the image
//! is dropped. The mask is the accumulation divided by its maximum: values in
//! `[0, 1]`, the brightest pixel 1.
//!
//! This *density splat* ([`splat_mask`], [`splat_masks`]) is a diagnostic of how
//! many points fall where; it is **not** what the networks see.
//!
//! **Occupancy mask** (the network input, [`occupancy_mask`], [`occupancy_masks`]).
//! The foreground mask of a view as the networks are trained on it and fed at
//! inference: with `(u, v)` the visible point's output-pixel position (above),
//! pixel `(⌊u⌋, ⌊v⌋)` and its four neighbours `(⌊u⌋±1, ⌊v⌋)`, `(⌊u⌋, ⌊v⌋±1)` are
//! set to 1 (those inside the image), every other pixel is 0 — values exactly `0.0`
//! or `1.0`. synth's training samples store it as bytes `0`/`255`
//! ([`occupancy_to_bytes`]) and training scales them by `1/255`, so a view
//! rasterised for training is byte-for-byte the view rasterised at inference.
//!
//! Accumulation runs in point order (projection is parallel), so masks are identical
//! for any number of threads; views are processed in parallel. Occupancy is an
//! order-free union, identical for any number of threads as well.

use crate::error::{check_points, RoiError};
use crate::Result;
use bridgerecon_geom::camera::Camera;
use bridgerecon_geom::colmap::Image;
use rayon::prelude::*;

/// One photograph: a name (for messages), its intrinsics and its world-to-camera pose.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraView {
    pub name: String,
    pub camera: Camera,
    /// World-to-camera rotation, row-major.
    pub rotation: [[f64; 3]; 3],
    /// World-to-camera translation.
    pub translation: [f64; 3],
    /// Largest normalised radius accepted (see the module documentation).
    max_radius: f64,
}

impl CameraView {
    /// From an intrinsic camera and a COLMAP pose `qvec = (qw, qx, qy, qz)`
    /// (world-to-camera, normalised here) and `tvec`.
    pub fn new(
        name: impl Into<String>,
        camera: Camera,
        qvec: [f64; 4],
        tvec: [f64; 3],
    ) -> Result<CameraView> {
        let name = name.into();
        if camera.width == 0 || camera.height == 0 {
            return Err(RoiError::Invalid(format!(
                "view {name:?}: camera image size {}x{} is empty",
                camera.width, camera.height
            )));
        }
        let qn = qvec.iter().map(|q| q * q).sum::<f64>().sqrt();
        if !qn.is_finite() || qn <= 0.0 || !tvec.iter().all(|t| t.is_finite()) {
            return Err(RoiError::Invalid(format!(
                "view {name:?}: pose qvec {qvec:?} / tvec {tvec:?} is not a valid pose"
            )));
        }
        let [w, x, y, z] = qvec.map(|q| q / qn);
        let rotation = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
            ],
            [
                2.0 * (x * y + w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - w * x),
            ],
            [
                2.0 * (x * z - w * y),
                2.0 * (y * z + w * x),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        let (cw, ch) = (camera.width as f64, camera.height as f64);
        let mut max_radius: f64 = 0.0;
        for px in [
            [0.0, 0.0],
            [cw, 0.0],
            [0.0, ch],
            [cw, ch],
            [0.5 * cw, 0.0],
            [0.5 * cw, ch],
            [0.0, 0.5 * ch],
            [cw, 0.5 * ch],
        ] {
            let n = camera.pixel_to_cam(px);
            let r = n[0].hypot(n[1]);
            if r.is_finite() {
                max_radius = max_radius.max(r);
            }
        }
        if max_radius <= 0.0 {
            return Err(RoiError::Invalid(format!(
                "view {name:?}: the camera's image border does not undistort to finite rays"
            )));
        }
        Ok(CameraView {
            name,
            camera,
            rotation,
            translation: tvec,
            max_radius: 1.25 * max_radius,
        })
    }

    /// From a COLMAP image and its camera.
    pub fn from_colmap(image: &Image, camera: &Camera) -> Result<CameraView> {
        CameraView::new(image.name.clone(), camera.clone(), image.qvec, image.tvec)
    }

    /// World point → camera frame.
    #[inline]
    pub fn world_to_cam(&self, p: &[f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        let t = &self.translation;
        [
            r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + t[0],
            r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + t[1],
            r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + t[2],
        ]
    }

    /// World point (metres) → pixel of the native `W × H` photograph (COLMAP
    /// convention), `None` when not visible (see the module documentation).
    #[inline]
    pub fn project(&self, p: &[f64; 3]) -> Option<[f64; 2]> {
        let c = self.world_to_cam(p);
        if c[2].is_nan() || c[2] <= 0.0 {
            return None;
        }
        let (u, v) = (c[0] / c[2], c[1] / c[2]);
        let r2 = u * u + v * v;
        if r2.is_nan() || r2 > self.max_radius * self.max_radius {
            return None;
        }
        let px = self.camera.normalized_to_pixel([u, v]);
        let inside = px[0] >= 0.0
            && px[1] >= 0.0
            && px[0] < self.camera.width as f64
            && px[1] < self.camera.height as f64;
        inside.then_some(px)
    }
}

/// A mask: `height × width` row-major `f32` in `[0, 1]` (occupancy masks: exactly
/// `0.0` or `1.0`).
#[derive(Debug, Clone, PartialEq)]
pub struct Mask {
    pub name: String,
    pub width: usize,
    pub height: usize,
    pub data: Vec<f32>,
    /// Number of points that were visible in the view.
    pub visible: usize,
}

/// What to do with a view that sees none of the points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum EmptyViewPolicy {
    /// Fail with [`RoiError::EmptyView`] naming the view.
    #[default]
    Error,
    /// Return an all-zero mask and a [`RoiWarning::EmptyView`] naming the view.
    Warn,
}

/// A non-fatal problem, reported beside the result.
#[derive(Debug, Clone, PartialEq)]
pub enum RoiWarning {
    /// The view saw none of the points; its mask is all zero.
    EmptyView { view: String, points: usize },
}

impl std::fmt::Display for RoiWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RoiWarning::EmptyView { view, points } => write!(
                f,
                "view {view:?} sees none of the {points} points; its mask is empty"
            ),
        }
    }
}

/// Masks for several views, with the warnings raised on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct MaskSet {
    pub masks: Vec<Mask>,
    pub warnings: Vec<RoiWarning>,
}

fn check_size(width: usize, height: usize) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(RoiError::Invalid(format!(
            "mask size must be positive, got {width}x{height}"
        )));
    }
    Ok(())
}

/// The projected positions in output-pixel coordinates (`NaN` when not visible), in
/// point order.
fn project_scaled(
    points: &[[f64; 3]],
    view: &CameraView,
    width: usize,
    height: usize,
) -> Vec<[f64; 2]> {
    let sx = width as f64 / view.camera.width as f64;
    let sy = height as f64 / view.camera.height as f64;
    points
        .par_iter()
        .with_min_len(1 << 14)
        .map(|p| match view.project(p) {
            Some(px) => [px[0] * sx, px[1] * sy],
            None => [f64::NAN, f64::NAN],
        })
        .collect()
}

/// Adds one point at output-pixel position `q` to `acc` (`width × height`).
#[inline]
fn splat_one(acc: &mut [f64], width: usize, height: usize, q: [f64; 2]) {
    let (wi, hi) = (width as i64, height as i64);
    let (x, y) = (q[0] - 0.5, q[1] - 0.5);
    let (fi, fj) = (x.floor(), y.floor());
    let (a, b) = (x - fi, y - fj);
    let (i, j) = (fi as i64, fj as i64);
    let w = [
        (0, 0, (1.0 - a) * (1.0 - b)),
        (1, 0, a * (1.0 - b)),
        (0, 1, (1.0 - a) * b),
        (1, 1, a * b),
    ];
    for (di, dj, wt) in w {
        let (c, r) = (i + di, j + dj);
        if c >= 0 && r >= 0 && c < wi && r < hi {
            acc[(r * wi + c) as usize] += wt;
        }
    }
}

/// A per-point rule: adds a position (output-pixel coordinates) into a
/// `height × width` raster — the bilinear splat ([`splat_one`], weights) or the
/// occupancy mark ([`occupy_one`]).
type Put<T> = fn(&mut [T], usize, usize, [f64; 2]);

/// `put` of every finite position (`NaN` = skip) into a zero raster, in input order;
/// returns it and the number of positions put.
fn rasterise<T: Copy + Default>(
    pos: &[[f64; 2]],
    width: usize,
    height: usize,
    put: Put<T>,
) -> (Vec<T>, usize) {
    let mut acc = vec![T::default(); width * height];
    let mut n = 0usize;
    for q in pos {
        if q[0].is_finite() && q[1].is_finite() {
            n += 1;
            put(&mut acc, width, height, *q);
        }
    }
    (acc, n)
}

/// One view, one thread: project and `put` in a single pass (same arithmetic and
/// order as `project_scaled` + [`rasterise`]).
fn rasterise_fused<T: Copy + Default>(
    points: &[[f64; 3]],
    view: &CameraView,
    width: usize,
    height: usize,
    put: Put<T>,
) -> (Vec<T>, usize) {
    let sx = width as f64 / view.camera.width as f64;
    let sy = height as f64 / view.camera.height as f64;
    let mut acc = vec![T::default(); width * height];
    let mut n = 0usize;
    for p in points {
        if let Some(px) = view.project(p) {
            n += 1;
            put(&mut acc, width, height, [px[0] * sx, px[1] * sy]);
        }
    }
    (acc, n)
}

/// Bilinear splat of pixel positions (output-pixel coordinates, `NaN` = skip) into a
/// `height × width` accumulation; returns it and the number of positions splatted.
pub fn splat_positions(pos: &[[f64; 2]], width: usize, height: usize) -> (Vec<f64>, usize) {
    rasterise(pos, width, height, splat_one)
}

/// The un-normalised splat of `points` ((N, 3) world metres) into `view` at
/// `width × height`: total weight per pixel, and the number of visible points.
/// Each visible point adds exactly 1 to the total unless part of its weight falls
/// outside the image border.
pub fn splat_accumulate(
    points: &[[f64; 3]],
    view: &CameraView,
    width: usize,
    height: usize,
) -> Result<(Vec<f64>, usize)> {
    check_size(width, height)?;
    check_points("mask", points)?;
    let pos = project_scaled(points, view, width, height);
    Ok(splat_positions(&pos, width, height))
}

fn normalise(acc: Vec<f64>) -> Vec<f32> {
    let max = acc.iter().copied().fold(0.0f64, f64::max);
    if max > 0.0 {
        acc.iter().map(|&a| (a / max) as f32).collect()
    } else {
        vec![0.0; acc.len()]
    }
}

/// The mask of `points` in one view: `put` of every visible point, then `finish`
/// (normalisation, or none).
fn mask_with<T: Copy + Default>(
    points: &[[f64; 3]],
    view: &CameraView,
    width: usize,
    height: usize,
    put: Put<T>,
    finish: fn(Vec<T>) -> Vec<f32>,
) -> Result<Mask> {
    check_size(width, height)?;
    check_points("mask", points)?;
    let pos = project_scaled(points, view, width, height);
    let (acc, visible) = rasterise(&pos, width, height, put);
    if visible == 0 {
        return Err(empty_view(points, view));
    }
    Ok(Mask {
        name: view.name.clone(),
        width,
        height,
        data: finish(acc),
        visible,
    })
}

/// [`mask_with`] for every view, in parallel, then `policy` for the views that see
/// nothing.
fn masks_with<T: Copy + Default + Send>(
    points: &[[f64; 3]],
    views: &[CameraView],
    width: usize,
    height: usize,
    policy: EmptyViewPolicy,
    put: Put<T>,
    finish: fn(Vec<T>) -> Vec<f32>,
) -> Result<MaskSet> {
    check_size(width, height)?;
    check_points("mask", points)?;
    // Enough views to keep every thread busy: one view per task, fused; otherwise
    // project each view's points in parallel. Both give identical masks.
    let fused = views.len() >= rayon::current_num_threads();
    let masks: Vec<Mask> = views
        .par_iter()
        .map(|v| {
            let (acc, visible) = if fused {
                rasterise_fused(points, v, width, height, put)
            } else {
                let pos = project_scaled(points, v, width, height);
                rasterise(&pos, width, height, put)
            };
            Mask {
                name: v.name.clone(),
                width,
                height,
                data: finish(acc),
                visible,
            }
        })
        .collect();
    apply_policy(masks, points, views, policy)
}

fn as_is(occ: Vec<f32>) -> Vec<f32> {
    occ
}

/// The normalised mask of `points` ((N, 3) world metres, usually the cropped cloud)
/// in one view at `width × height` pixels.
///
/// Errors: empty or non-finite points, a zero size, and [`RoiError::EmptyView`] when
/// the view sees none of the points.
pub fn splat_mask(
    points: &[[f64; 3]],
    view: &CameraView,
    width: usize,
    height: usize,
) -> Result<Mask> {
    mask_with(points, view, width, height, splat_one, normalise)
}

/// Masks of `points` in every view (in parallel), all at `width × height`.
/// A view that sees none of the points fails the call or, with
/// [`EmptyViewPolicy::Warn`], gets an all-zero mask and a warning naming it.
pub fn splat_masks(
    points: &[[f64; 3]],
    views: &[CameraView],
    width: usize,
    height: usize,
    policy: EmptyViewPolicy,
) -> Result<MaskSet> {
    masks_with(points, views, width, height, policy, splat_one, normalise)
}

/// Applies `policy` to the views that see none of the points.
fn apply_policy(
    masks: Vec<Mask>,
    points: &[[f64; 3]],
    views: &[CameraView],
    policy: EmptyViewPolicy,
) -> Result<MaskSet> {
    let mut warnings = Vec::new();
    for (m, v) in masks.iter().zip(views) {
        if m.visible == 0 {
            match policy {
                EmptyViewPolicy::Error => return Err(empty_view(points, v)),
                EmptyViewPolicy::Warn => warnings.push(RoiWarning::EmptyView {
                    view: v.name.clone(),
                    points: points.len(),
                }),
            }
        }
    }
    Ok(MaskSet { masks, warnings })
}

fn empty_view(points: &[[f64; 3]], view: &CameraView) -> RoiError {
    RoiError::EmptyView {
        view: view.name.clone(),
        points: points.len(),
        width: view.camera.width as u32,
        height: view.camera.height as u32,
    }
}

/// Marks the pixel under output-pixel position `q` and its 4-neighbourhood (those
/// inside `width × height`) in `occ`.
#[inline]
fn occupy_one(occ: &mut [f32], width: usize, height: usize, q: [f64; 2]) {
    let (wi, hi) = (width as i64, height as i64);
    let (i, j) = (q[0].floor() as i64, q[1].floor() as i64);
    for (di, dj) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
        let (c, r) = (i + di, j + dj);
        if c >= 0 && r >= 0 && c < wi && r < hi {
            occ[(r * wi + c) as usize] = 1.0;
        }
    }
}

/// Occupancy of pixel positions (output-pixel coordinates, `NaN` = skip) in a
/// `height × width` mask (see the module documentation); returns it and the number
/// of positions marked.
pub fn occupancy_positions(pos: &[[f64; 2]], width: usize, height: usize) -> (Vec<f32>, usize) {
    rasterise(pos, width, height, occupy_one)
}

/// The binary occupancy mask of `points` ((N, 3) world metres, usually the cropped
/// cloud) in one view at `width × height` pixels: 1 at the pixel each visible point
/// falls in and its 4 neighbours, 0 elsewhere (see the module documentation). This
/// is the foreground mask the networks are trained on and fed.
///
/// Errors: empty or non-finite points, a zero size, and [`RoiError::EmptyView`] when
/// the view sees none of the points.
pub fn occupancy_mask(
    points: &[[f64; 3]],
    view: &CameraView,
    width: usize,
    height: usize,
) -> Result<Mask> {
    mask_with(points, view, width, height, occupy_one, as_is)
}

/// Occupancy masks ([`occupancy_mask`]) of `points` in every view (in parallel), all
/// at `width × height`. A view that sees none of the points fails the call or, with
/// [`EmptyViewPolicy::Warn`], gets an all-zero mask and a warning naming it.
pub fn occupancy_masks(
    points: &[[f64; 3]],
    views: &[CameraView],
    width: usize,
    height: usize,
    policy: EmptyViewPolicy,
) -> Result<MaskSet> {
    masks_with(points, views, width, height, policy, occupy_one, as_is)
}

/// An occupancy mask as bytes: `255` where it is set, `0` elsewhere (the form synth's
/// training samples store; `byte / 255` gives the mask back exactly).
pub fn occupancy_to_bytes(data: &[f32]) -> Vec<u8> {
    data.iter()
        .map(|&v| if v > 0.0 { 255 } else { 0 })
        .collect()
}
