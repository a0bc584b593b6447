//! Bird and front views: orthographic projections of a cloud into grey images.
//!
//! * **Bird view**: the points projected along world `z` onto the `(x, y)` plane.
//! * **Front view**: the points inside a 2D box, expressed in the box's local frame
//!   and projected along its local `y` onto the `(x_local, z)` plane.
//!
//! Both are `H × W` row-major `f32` images with values in `[0, 1]`:
//!
//! * `density`: per-pixel point count divided by the largest count (or
//!   `ln(1+count)/ln(1+max)` with [`RasterOptions::log_density`]); empty pixels are 0,
//!   the densest pixel is 1.
//! * optional `height`: the largest coordinate along the projection direction
//!   (world `z` for the bird view, local `y` for the front view) in each pixel,
//!   mapped linearly from the view's depth range onto `[0, 1]`; empty pixels are 0.
//!
//! A point is binned into the pixel that contains it (no splatting); pixel `(col, row)`
//! covers `[col, col+1) × [row, row+1)` in continuous pixel coordinates.
//! The exact pixel ↔ plane mapping is kept in a [`ViewMap`].
//!
//! Counts are integers and heights are maxima, so the images do not depend on the
//! number of threads.

use crate::error::{check_points, RoiError};
use crate::obb::{Frame2, Obb2};
use crate::sphere::Sphere;
use crate::Result;
use rayon::prelude::*;

/// The affine map between continuous pixel coordinates `(u, v)` (column, row; pixel
/// corners at integers, the top-left pixel covers `[0,1)²`) and plane coordinates
/// `(a, b)` in metres (`a` to the right, `b` up):
///
/// ```text
/// a = origin[0] + u · pixel_size,      b = origin[1] − v · pixel_size
/// ```
///
/// so `origin` is the plane position of the image's top-left corner. Pixels are
/// square. For the bird view `(a, b) = (x, y)` world; for the front view
/// `(a, b) = (x_local, z)` with `x_local` along the box (metres, unscaled).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ViewMap {
    pub origin: [f64; 2],
    pub pixel_size: f64,
    pub width: usize,
    pub height: usize,
}

impl ViewMap {
    /// The map whose image (`width × height` pixels) covers the plane rectangle
    /// `a ∈ [a0, a1], b ∈ [b0, b1]` with uniform (square) pixels, centred, with a
    /// relative `margin` (e.g. 0.02) on every side of the longer axis.
    pub fn fit(
        a: [f64; 2],
        b: [f64; 2],
        width: usize,
        height: usize,
        margin: f64,
    ) -> Result<ViewMap> {
        if width == 0 || height == 0 {
            return Err(RoiError::Invalid(format!(
                "view size must be positive, got {width}x{height}"
            )));
        }
        if !(0.0..0.5).contains(&margin) {
            return Err(RoiError::Invalid(format!(
                "view margin must be in [0, 0.5), got {margin}"
            )));
        }
        let (wa, wb) = (a[1] - a[0], b[1] - b[0]);
        if !(wa.is_finite() && wb.is_finite()) || wa < 0.0 || wb < 0.0 {
            return Err(RoiError::Invalid(format!(
                "view extent must be finite and ordered, got a {a:?}, b {b:?}"
            )));
        }
        let scale = 1.0 - 2.0 * margin;
        let s = (wa / (width as f64 * scale)).max(wb / (height as f64 * scale));
        if s.is_nan() || s <= 0.0 {
            return Err(RoiError::Degenerate {
                stage: "view",
                detail: format!("the points span a single location (extent {wa} x {wb} m)"),
            });
        }
        let ca = 0.5 * (a[0] + a[1]);
        let cb = 0.5 * (b[0] + b[1]);
        Ok(ViewMap {
            origin: [ca - 0.5 * width as f64 * s, cb + 0.5 * height as f64 * s],
            pixel_size: s,
            width,
            height,
        })
    }
    /// Plane `(a, b)` metres to continuous pixel `(u, v)`.
    #[inline]
    pub fn to_pixel(&self, a: f64, b: f64) -> [f64; 2] {
        [
            (a - self.origin[0]) / self.pixel_size,
            (self.origin[1] - b) / self.pixel_size,
        ]
    }
    /// Continuous pixel `(u, v)` to plane `(a, b)` metres (pixel centres at `+0.5`).
    #[inline]
    pub fn to_plane(&self, u: f64, v: f64) -> [f64; 2] {
        [
            self.origin[0] + u * self.pixel_size,
            self.origin[1] - v * self.pixel_size,
        ]
    }
    /// The flat row-major index of the pixel containing plane point `(a, b)`.
    #[inline]
    pub fn index_of(&self, a: f64, b: f64) -> Option<usize> {
        let [u, v] = self.to_pixel(a, b);
        if u >= 0.0 && v >= 0.0 {
            let (c, r) = (u as usize, v as usize);
            if c < self.width && r < self.height {
                return Some(r * self.width + c);
            }
        }
        None
    }
}

/// What to rasterise.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RasterOptions {
    /// Image width and height in pixels (the paper uses 1024 × 1024).
    pub width: usize,
    pub height: usize,
    /// Also produce the height channel.
    pub height_channel: bool,
    /// `ln(1+count)/ln(1+max)` instead of `count/max` for the density.
    pub log_density: bool,
}

impl Default for RasterOptions {
    fn default() -> Self {
        RasterOptions {
            width: 1024,
            height: 1024,
            height_channel: false,
            log_density: false,
        }
    }
}

/// A rasterised view: channels are `height × width` row-major `f32` in `[0, 1]`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct View {
    /// Pixel ↔ plane mapping.
    pub map: ViewMap,
    /// Normalised density.
    pub density: Vec<f32>,
    /// Normalised maximum depth coordinate, when asked for.
    pub height: Option<Vec<f32>>,
    /// The depth range `[lo, hi]` (metres) that `height` maps onto `[0, 1]`.
    pub depth_range: [f64; 2],
    /// How many points landed inside the image.
    pub points_in_image: usize,
}

/// Rasterises `points` through `plane`, which maps a world point to `(a, b, depth)`
/// or `None` to skip it.
///
/// The points are cut into one contiguous part per thread; each part bins into its
/// own count (u32) and maximum-depth (f32, relative to `depth_range[0]`) buffers,
/// which are then merged pixel-parallel. Integer sums and maxima do not depend on
/// the split.
fn rasterise<F>(
    points: &[[f64; 3]],
    map: ViewMap,
    opts: &RasterOptions,
    depth_range: [f64; 2],
    plane: F,
) -> View
where
    F: Fn(&[f64; 3]) -> Option<[f64; 3]> + Sync,
{
    let npix = map.width * map.height;
    let want_d = opts.height_channel;
    let lo = depth_range[0];
    let parts = rayon::current_num_threads().clamp(1, 64);
    let per = points.len().div_ceil(parts).max(1);
    let accs: Vec<(Vec<u32>, Vec<f32>, usize)> = points
        .par_chunks(per)
        .map(|c| {
            let mut count = vec![0u32; npix];
            let mut maxd = if want_d {
                vec![f32::NEG_INFINITY; npix]
            } else {
                Vec::new()
            };
            let mut n = 0usize;
            for p in c {
                if let Some([a, b, d]) = plane(p) {
                    if let Some(i) = map.index_of(a, b) {
                        count[i] += 1;
                        n += 1;
                        if want_d {
                            let d = (d - lo) as f32;
                            if d > maxd[i] {
                                maxd[i] = d;
                            }
                        }
                    }
                }
            }
            (count, maxd, n)
        })
        .collect();
    let n: usize = accs.iter().map(|a| a.2).sum();
    const PIX: usize = 1 << 14;
    let mut count = vec![0u32; npix];
    count.par_chunks_mut(PIX).enumerate().for_each(|(k, out)| {
        let (off, len) = (k * PIX, out.len());
        for a in &accs {
            for (o, v) in out.iter_mut().zip(&a.0[off..off + len]) {
                *o += *v;
            }
        }
    });
    let max = count.par_iter().copied().max().unwrap_or(0);
    let density: Vec<f32> = if max == 0 {
        vec![0.0; npix]
    } else if opts.log_density {
        let l = (1.0 + max as f64).ln();
        count
            .par_iter()
            .map(|&c| ((1.0 + c as f64).ln() / l) as f32)
            .collect()
    } else {
        count
            .par_iter()
            .map(|&c| (c as f64 / max as f64) as f32)
            .collect()
    };
    let height = want_d.then(|| {
        let span = depth_range[1] - lo;
        let span = if span > 0.0 { span } else { 1.0 };
        let mut h = vec![0.0f32; npix];
        h.par_chunks_mut(PIX).enumerate().for_each(|(k, out)| {
            let off = k * PIX;
            for (j, o) in out.iter_mut().enumerate() {
                let i = off + j;
                if count[i] > 0 {
                    let d = accs
                        .iter()
                        .map(|a| a.1[i])
                        .fold(f32::NEG_INFINITY, f32::max);
                    *o = (d as f64 / span).clamp(0.0, 1.0) as f32;
                }
            }
        });
        h
    });
    View {
        map,
        density,
        height,
        depth_range,
        points_in_image: n,
    }
}

/// Min and max of `f` over `points`.
fn range_of(points: &[[f64; 3]], f: impl Fn(&[f64; 3]) -> f64 + Sync) -> [f64; 2] {
    points
        .par_iter()
        .map(|p| {
            let v = f(p);
            [v, v]
        })
        .reduce(
            || [f64::INFINITY, f64::NEG_INFINITY],
            |a, b| [a[0].min(b[0]), a[1].max(b[1])],
        )
}

/// The bird view of `points` ((N, 3) world metres): projected along world `z`.
///
/// The image covers the square `[μx − r, μx + r] × [μy − r, μy + r]` of `sphere`
/// (`r = kσ`) when one is given — the same frame for every cloud filtered by that
/// sphere, which is what the box network is trained on — and otherwise the points'
/// `(x, y)` bounds with a 2 % margin. The height channel maps `z` over the sphere's
/// (or the points') `z` range.
///
/// Errors: empty input, non-finite coordinates, a bad size, all points at one `(x, y)`
/// (without a sphere), no point inside the image.
pub fn bird_view(
    points: &[[f64; 3]],
    sphere: Option<&Sphere>,
    opts: &RasterOptions,
) -> Result<View> {
    check_points("bird view", points)?;
    let (map, zr) = match sphere {
        Some(s) => {
            let r = s.radius();
            let c = s.center;
            let map = ViewMap::fit(
                [c[0] - r, c[0] + r],
                [c[1] - r, c[1] + r],
                opts.width,
                opts.height,
                0.0,
            )?;
            (map, [c[2] - r, c[2] + r])
        }
        None => {
            let xr = range_of(points, |p| p[0]);
            let yr = range_of(points, |p| p[1]);
            let map = ViewMap::fit(xr, yr, opts.width, opts.height, 0.02)?;
            (map, range_of(points, |p| p[2]))
        }
    };
    let v = rasterise(points, map, opts, zr, |p| Some(*p));
    if v.points_in_image == 0 {
        return Err(RoiError::Empty {
            stage: "bird view",
            detail: format!("inside the image (of {} input points)", points.len()),
        });
    }
    Ok(v)
}

/// The front view of the points inside the 2D box `footprint`: each point goes to the
/// box's local frame (unscaled metres) and is projected along local `y` onto
/// `(x_local, z)`.
///
/// The image spans `x_local ∈ [−dx/2, dx/2]` and `z ∈ z_range` (default: the `z`
/// range of the points inside the footprint), uniformly scaled and centred, with a
/// 2 % margin. The height channel maps local `y` from `[−dy/2, dy/2]` onto `[0, 1]`.
///
/// Errors: non-finite coordinates, an invalid box, no point inside the footprint.
pub fn front_view(
    points: &[[f64; 3]],
    footprint: &Obb2,
    z_range: Option<[f64; 2]>,
    opts: &RasterOptions,
) -> Result<View> {
    check_points("front view", points)?;
    footprint.validate()?;
    let fp = *footprint;
    let frame = Frame2::new(&fp);
    let inside = |p: &[f64; 3]| frame.contains_xy(p[0], p[1]);
    let zr = match z_range {
        Some(z) => z,
        None => points
            .par_iter()
            .filter(|p| inside(p))
            .map(|p| [p[2], p[2]])
            .reduce(
                || [f64::INFINITY, f64::NEG_INFINITY],
                |a, b| [a[0].min(b[0]), a[1].max(b[1])],
            ),
    };
    if zr[0] > zr[1] {
        return Err(RoiError::Empty {
            stage: "front view",
            detail: format!(
                "inside the 2D box {:?} (of {} input points)",
                footprint.to_array(),
                points.len()
            ),
        });
    }
    let map = ViewMap::fit(
        [-0.5 * fp.dx, 0.5 * fp.dx],
        zr,
        opts.width,
        opts.height,
        0.02,
    )?;
    let v = rasterise(points, map, opts, [-0.5 * fp.dy, 0.5 * fp.dy], |p| {
        let l = frame.local_xy(p[0], p[1]);
        frame.inside_local(l).then_some([l[0], p[2], l[1]])
    });
    if v.points_in_image == 0 {
        return Err(RoiError::Empty {
            stage: "front view",
            detail: format!(
                "inside the 2D box {:?} and the z range {:?}",
                footprint.to_array(),
                zr
            ),
        });
    }
    Ok(v)
}
