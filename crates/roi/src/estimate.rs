//! Box estimation: the [`BoxEstimator`] trait both the learned (two CNN steps, paper
//! §2.2.1) and the classical estimators implement, the classical estimator itself,
//! and the [`estimate_roi`] driver (sphere filter → bird view → footprint → front
//! view → height → crop).
//!
//! The classical estimate:
//! * footprint: the minimum-area rectangle of the `(x, y)` convex hull (Andrew's
//!   monotone chain + rotating calipers, exact for the hull); its centre and extents
//!   are then re-measured as quantiles `[trim, 1 − trim]` of the points projected
//!   on the rectangle's axes ([`ClassicalEstimator::xy_trim`], 0 = the hull itself),
//! * height: `tz, dz` from the quantiles [`ClassicalEstimator::z_quantiles`] of `z`
//!   over the points inside the footprint (robust to a few stray points),
//! * canonical form: `dx >= dy`, `rz ∈ (−π/2, π/2]`.

use crate::error::{check_points, RoiError};
use crate::obb::{Obb2, Obb7};
use crate::sphere::{sphere_filter, Sphere};
use crate::view::{bird_view, front_view, RasterOptions, View};
use crate::Result;
use rayon::prelude::*;

/// What the first step sees: the sphere-filtered cloud, its sphere and its bird view.
pub struct BirdInput<'a> {
    /// (N, 3) world metres, inside the sphere.
    pub points: &'a [[f64; 3]],
    pub sphere: &'a Sphere,
    pub view: &'a View,
}

/// What the second step sees: the points inside the footprint and the front view.
pub struct FrontInput<'a> {
    /// (M, 3) world metres, inside the footprint (any z).
    pub points: &'a [[f64; 3]],
    pub footprint: &'a Obb2,
    pub view: &'a View,
}

/// A two-step box estimator. A learned estimator reads the views and maps its
/// output back to metres through `view.map`; the classical one reads the points.
pub trait BoxEstimator {
    /// Step 1: the 2D box `(tx, ty, rz, dx, dy)`, world metres / radians.
    fn footprint(&self, input: &BirdInput<'_>) -> Result<Obb2>;
    /// Step 2: `[tz, dz]`, world metres.
    fn height(&self, input: &FrontInput<'_>) -> Result<[f64; 2]>;
}

/// The classical estimator (see the [module documentation](self)).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClassicalEstimator {
    /// Fraction trimmed from each end when measuring the footprint extents, in `[0, 0.5)`.
    pub xy_trim: f64,
    /// Lower and upper quantile of `z` that bound the box, `0 <= lo < hi <= 1`.
    pub z_quantiles: [f64; 2],
}

impl Default for ClassicalEstimator {
    fn default() -> Self {
        ClassicalEstimator {
            xy_trim: 0.0,
            z_quantiles: [0.001, 0.999],
        }
    }
}

impl BoxEstimator for ClassicalEstimator {
    fn footprint(&self, input: &BirdInput<'_>) -> Result<Obb2> {
        footprint_classical(input.points, self.xy_trim)
    }
    fn height(&self, input: &FrontInput<'_>) -> Result<[f64; 2]> {
        height_classical(input.points, self.z_quantiles)
    }
}

impl ClassicalEstimator {
    /// The whole box of `points` ((N, 3) world metres) directly (no sphere filter).
    pub fn estimate(&self, points: &[[f64; 3]]) -> Result<Obb7> {
        let fp = footprint_classical(points, self.xy_trim)?;
        let inside = fp.crop_xy(points);
        let [tz, dz] = height_classical(&inside, self.z_quantiles)?;
        Ok(fp.with_z(tz, dz))
    }
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// The convex hull of `pts`, counter-clockwise, without collinear points (Andrew's
/// monotone chain, O(n log n)).
pub fn convex_hull(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p = pts.to_vec();
    p.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for &q in &p {
        while h.len() >= 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
            h.pop();
        }
        h.push(q);
    }
    let lower = h.len() + 1;
    for &q in p.iter().rev().skip(1) {
        while h.len() >= lower && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
            h.pop();
        }
        h.push(q);
    }
    h.pop();
    h
}

/// A rectangle aligned with unit direction `e`: centre, extent along `e`, extent
/// along `n = (−e_y, e_x)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    pub center: [f64; 2],
    pub dir: [f64; 2],
    pub len_e: f64,
    pub len_n: f64,
}

impl Rect {
    pub fn area(&self) -> f64 {
        self.len_e * self.len_n
    }
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// The rectangle around `hull` with one side along hull edge `i` (O(h)).
pub fn rect_on_edge(hull: &[[f64; 2]], i: usize) -> Option<Rect> {
    let h = hull.len();
    let a = hull[i];
    let b = hull[(i + 1) % h];
    let d = [b[0] - a[0], b[1] - a[1]];
    let l = d[0].hypot(d[1]);
    if l.is_nan() || l <= 0.0 {
        return None;
    }
    let e = [d[0] / l, d[1] / l];
    let n = [-e[1], e[0]];
    let (mut e0, mut e1, mut n0, mut n1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for q in hull {
        let r = [q[0] - a[0], q[1] - a[1]];
        let (pe, pn) = (dot(r, e), dot(r, n));
        e0 = e0.min(pe);
        e1 = e1.max(pe);
        n0 = n0.min(pn);
        n1 = n1.max(pn);
    }
    let (ce, cn) = (0.5 * (e0 + e1), 0.5 * (n0 + n1));
    Some(Rect {
        center: [a[0] + ce * e[0] + cn * n[0], a[1] + ce * e[1] + cn * n[1]],
        dir: e,
        len_e: e1 - e0,
        len_n: n1 - n0,
    })
}

/// The minimum-area enclosing rectangle of a convex, counter-clockwise `hull`
/// (at least 3 non-collinear points) by rotating calipers, O(h).
pub fn min_area_rect(hull: &[[f64; 2]]) -> Option<Rect> {
    let h = hull.len();
    if h < 3 {
        return None;
    }
    let at = |k: usize| hull[k % h];
    let mut best: Option<Rect> = None;
    // Caliper indices: farthest along e (r), along n (t), against e (l).
    let (mut r, mut t, mut l) = (0usize, 0usize, 0usize);
    for i in 0..h {
        let a = at(i);
        let b = at(i + 1);
        let d = [b[0] - a[0], b[1] - a[1]];
        let len = d[0].hypot(d[1]);
        if len.is_nan() || len <= 0.0 {
            continue;
        }
        let e = [d[0] / len, d[1] / len];
        let n = [-e[1], e[0]];
        let pe = |k: usize| dot(at(k), e);
        let pn = |k: usize| dot(at(k), n);
        if i == 0 {
            r = 1;
        }
        r = r.max(i + 1);
        let mut guard = 0;
        while pe(r + 1) > pe(r) && guard < h {
            r += 1;
            guard += 1;
        }
        if i == 0 {
            t = r;
        }
        t = t.max(r);
        guard = 0;
        while pn(t + 1) > pn(t) && guard < h {
            t += 1;
            guard += 1;
        }
        if i == 0 {
            l = t;
        }
        l = l.max(t);
        guard = 0;
        while pe(l + 1) < pe(l) && guard < h {
            l += 1;
            guard += 1;
        }
        let e0 = pe(l);
        let e1 = pe(r);
        let n0 = pn(i);
        let n1 = pn(t);
        let rect = Rect {
            center: {
                let (ce, cn) = (0.5 * (e0 + e1), 0.5 * (n0 + n1));
                [ce * e[0] + cn * n[0], ce * e[1] + cn * n[1]]
            },
            dir: e,
            len_e: e1 - e0,
            len_n: n1 - n0,
        };
        if best.is_none_or(|b| rect.area() < b.area()) {
            best = Some(rect);
        }
    }
    best
}

/// `q`-quantile of `v` (nearest rank on the sorted values, `q ∈ [0, 1]`); reorders `v`.
pub(crate) fn quantile(v: &mut [f64], q: f64) -> f64 {
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    let (_, x, _) = v.select_nth_unstable_by(k.min(v.len() - 1), f64::total_cmp);
    *x
}

/// The classical footprint of `points` ((N, 3) world metres): minimum-area rectangle
/// of the `(x, y)` hull, extents re-measured with `trim`; canonical form.
///
/// Errors: empty, non-finite, fewer than 3 distinct `(x, y)`, or collinear `(x, y)`.
pub fn footprint_classical(points: &[[f64; 3]], trim: f64) -> Result<Obb2> {
    check_points("classical box", points)?;
    if !(0.0..0.5).contains(&trim) {
        return Err(RoiError::Invalid(format!(
            "classical box: xy_trim must be in [0, 0.5), got {trim}"
        )));
    }
    // Work relative to the first point (UTM-sized coordinates).
    let o = [points[0][0], points[0][1]];
    let xy: Vec<[f64; 2]> = points
        .par_iter()
        .map(|p| [p[0] - o[0], p[1] - o[1]])
        .collect();
    let hull = convex_hull(&xy);
    let degenerate = || RoiError::Degenerate {
        stage: "classical box",
        detail: format!(
            "the {} points are collinear or coincident in (x, y): no footprint",
            points.len()
        ),
    };
    if hull.len() < 3 {
        return Err(degenerate());
    }
    let rect = min_area_rect(&hull).ok_or_else(degenerate)?;
    let scale = rect.len_e.max(rect.len_n);
    if rect.area().is_nan() || rect.area() <= 1e-12 * scale * scale {
        return Err(degenerate());
    }
    let e = rect.dir;
    let n = [-e[1], e[0]];
    let (ce, cn, le, ln) = if trim > 0.0 {
        let mut pe: Vec<f64> = xy.par_iter().map(|q| dot(*q, e)).collect();
        let mut pn: Vec<f64> = xy.par_iter().map(|q| dot(*q, n)).collect();
        let (e0, e1) = (quantile(&mut pe, trim), quantile(&mut pe, 1.0 - trim));
        let (n0, n1) = (quantile(&mut pn, trim), quantile(&mut pn, 1.0 - trim));
        (0.5 * (e0 + e1), 0.5 * (n0 + n1), e1 - e0, n1 - n0)
    } else {
        (
            dot(rect.center, e),
            dot(rect.center, n),
            rect.len_e,
            rect.len_n,
        )
    };
    if !(le > 0.0 && ln > 0.0) {
        return Err(degenerate());
    }
    let c = [ce * e[0] + cn * n[0], ce * e[1] + cn * n[1]];
    Ok(Obb2 {
        tx: o[0] + c[0],
        ty: o[1] + c[1],
        rz: e[1].atan2(e[0]),
        dx: le,
        dy: ln,
    }
    .canonical())
}

/// The classical height `[tz, dz]` of `points` ((N, 3) world metres): the `z`
/// quantiles `q = [lo, hi]` bound the box.
///
/// Errors: empty, non-finite, bad quantiles, zero height (a planar cloud).
pub fn height_classical(points: &[[f64; 3]], q: [f64; 2]) -> Result<[f64; 2]> {
    check_points("classical height", points)?;
    if !(0.0 <= q[0] && q[0] < q[1] && q[1] <= 1.0) {
        return Err(RoiError::Invalid(format!(
            "classical height: quantiles must satisfy 0 <= lo < hi <= 1, got {q:?}"
        )));
    }
    let mut z: Vec<f64> = points.par_iter().map(|p| p[2]).collect();
    let lo = quantile(&mut z, q[0]);
    let hi = quantile(&mut z, q[1]);
    if hi <= lo {
        return Err(RoiError::Degenerate {
            stage: "classical height",
            detail: format!(
                "the {} points have zero height between the {:?} quantiles of z (a planar cloud)",
                points.len(),
                q
            ),
        });
    }
    Ok([0.5 * (lo + hi), hi - lo])
}

/// Settings of [`estimate_roi`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RoiConfig {
    /// Sphere filter factor (paper: 1).
    pub k: f64,
    /// Bird view raster settings.
    pub bird: RasterOptions,
    /// Front view raster settings.
    pub front: RasterOptions,
}

impl Default for RoiConfig {
    fn default() -> Self {
        RoiConfig {
            k: 1.0,
            bird: RasterOptions::default(),
            front: RasterOptions::default(),
        }
    }
}

/// Everything the region-of-interest step produced.
#[derive(Debug, Clone)]
pub struct Roi {
    pub sphere: Sphere,
    pub bird: View,
    pub front: View,
    pub obb: Obb7,
    /// The input points inside `obb`, world metres, input order.
    pub cropped: Vec<[f64; 3]>,
}

/// The 3D region of interest of paper §2.2.1 with any estimator: sphere filter,
/// bird view (over the sphere's square), footprint, front view (over the sphere's z
/// range), height, crop of the sphere-filtered cloud.
///
/// Errors from every stage, including an empty crop.
pub fn estimate_roi(
    points: &[[f64; 3]],
    estimator: &dyn BoxEstimator,
    cfg: &RoiConfig,
) -> Result<Roi> {
    let (sphere, kept) = sphere_filter(points, cfg.k)?;
    let bird = bird_view(&kept, Some(&sphere), &cfg.bird)?;
    let footprint = estimator.footprint(&BirdInput {
        points: &kept,
        sphere: &sphere,
        view: &bird,
    })?;
    footprint.validate()?;
    let r = sphere.radius();
    let zr = [sphere.center[2] - r, sphere.center[2] + r];
    let front = front_view(&kept, &footprint, Some(zr), &cfg.front)?;
    let in_fp = footprint.crop_xy(&kept);
    let [tz, dz] = estimator.height(&FrontInput {
        points: &in_fp,
        footprint: &footprint,
        view: &front,
    })?;
    let obb = footprint.with_z(tz, dz);
    obb.validate()?;
    let cropped = obb.crop(&kept);
    if cropped.is_empty() {
        return Err(RoiError::Empty {
            stage: "crop",
            detail: format!("inside the box {:?}", obb.to_array()),
        });
    }
    Ok(Roi {
        sphere,
        bird,
        front,
        obb,
        cropped,
    })
}
