//! The 7-DoF oriented box `B = (tx, ty, rz, dx, dy, tz, dz)` of paper §2.2.1 and
//! the bridge-local normalised frame of DESIGN.md.
//!
//! * `(tx, ty, tz)`: the box centre, world metres.
//! * `rz`: yaw about world `z`, radians, counter-clockwise seen from above; the box's
//!   local `x` axis (along the bridge, extent `dx`) is `(cos rz, sin rz, 0)`, its
//!   local `y` (across, extent `dy`) is `(−sin rz, cos rz, 0)`, local `z` is world `z`.
//! * `(dx, dy, dz)`: **full** extents, metres, all `> 0`.
//!
//! The **bridge-local normalised frame**: origin at the box centre, axes the box's
//! local axes, uniformly scaled by `1 / dz` so that the box height becomes 1:
//!
//! ```text
//! local = Rz(−rz) · (world − t) / dz,      world = t + dz · Rz(rz) · local
//! ```
//!
//! The box itself is `[−dx/2dz, dx/2dz] × [−dy/2dz, dy/2dz] × [−1/2, 1/2]` there.
//! [`Obb7::to_local`] and [`Obb7::to_world`] are the one pair of functions that map
//! between the frames.

use crate::error::RoiError;
use crate::Result;
use rayon::prelude::*;

/// The `q` and `1 − q` quantiles of `v` (reordered; lower index rounded down, upper
/// up); `None` with fewer than 16 values.
pub(crate) fn quantile_range(v: &mut [f64], q: f64) -> Option<(f64, f64)> {
    if v.len() < 16 {
        return None;
    }
    let n = v.len();
    let i = (q * (n - 1) as f64).floor() as usize;
    let j = ((1.0 - q) * (n - 1) as f64).ceil() as usize;
    let lo = *v.select_nth_unstable_by(i, f64::total_cmp).1;
    let hi = *v.select_nth_unstable_by(j, f64::total_cmp).1;
    Some((lo, hi))
}

/// The 2D box `(tx, ty, rz, dx, dy)` of the first network step (the bird view):
/// centre (world metres), yaw (radians), full extents along local x and y (metres).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Obb2 {
    pub tx: f64,
    pub ty: f64,
    pub rz: f64,
    pub dx: f64,
    pub dy: f64,
}

/// The 7-DoF box; see the [module documentation](self) for the frame conventions.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Obb7 {
    pub tx: f64,
    pub ty: f64,
    pub rz: f64,
    pub dx: f64,
    pub dy: f64,
    pub tz: f64,
    pub dz: f64,
}

/// Wraps an angle into `(−π/2, π/2]` (a box yawed by π is the same box).
pub fn wrap_half_pi(a: f64) -> f64 {
    use std::f64::consts::PI;
    let mut r = a.rem_euclid(PI); // [0, π)
    if r > PI / 2.0 {
        r -= PI;
    }
    r
}

fn check_params(v: &[f64], extents: &[usize]) -> Result<()> {
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(RoiError::InvalidBox {
            params: v.to_vec(),
            detail: format!("parameter {i} is not finite"),
        });
    }
    for &i in extents {
        if v[i] <= 0.0 {
            return Err(RoiError::InvalidBox {
                params: v.to_vec(),
                detail: format!("extent (parameter {i}) must be > 0, got {}", v[i]),
            });
        }
    }
    Ok(())
}

/// An [`Obb2`] with its yaw's sine and cosine computed once, for per-point loops.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame2 {
    tx: f64,
    ty: f64,
    s: f64,
    c: f64,
    hx: f64,
    hy: f64,
}

impl Frame2 {
    pub(crate) fn new(b: &Obb2) -> Frame2 {
        let (s, c) = b.rz.sin_cos();
        Frame2 {
            tx: b.tx,
            ty: b.ty,
            s,
            c,
            hx: 0.5 * b.dx,
            hy: 0.5 * b.dy,
        }
    }
    #[inline]
    pub(crate) fn local_xy(&self, x: f64, y: f64) -> [f64; 2] {
        let (ax, ay) = (x - self.tx, y - self.ty);
        [self.c * ax + self.s * ay, -self.s * ax + self.c * ay]
    }
    #[inline]
    pub(crate) fn inside_local(&self, l: [f64; 2]) -> bool {
        l[0].abs() <= self.hx && l[1].abs() <= self.hy
    }
    #[inline]
    pub(crate) fn contains_xy(&self, x: f64, y: f64) -> bool {
        self.inside_local(self.local_xy(x, y))
    }
}

impl Obb2 {
    /// From `[tx, ty, rz, dx, dy]`; errors on a non-finite value or extent `<= 0`.
    pub fn from_slice(v: &[f64]) -> Result<Obb2> {
        if v.len() != 5 {
            return Err(RoiError::Invalid(format!(
                "a 2D box has 5 parameters (tx, ty, rz, dx, dy), got {}",
                v.len()
            )));
        }
        check_params(v, &[3, 4])?;
        Ok(Obb2 {
            tx: v[0],
            ty: v[1],
            rz: v[2],
            dx: v[3],
            dy: v[4],
        })
    }
    /// `[tx, ty, rz, dx, dy]`.
    pub fn to_array(&self) -> [f64; 5] {
        [self.tx, self.ty, self.rz, self.dx, self.dy]
    }
    /// Checks finiteness and positive extents.
    pub fn validate(&self) -> Result<()> {
        check_params(&self.to_array(), &[3, 4])
    }
    /// The same rectangle with `dx >= dy` and `rz` in `(−π/2, π/2]`.
    pub fn canonical(&self) -> Obb2 {
        let (rz, dx, dy) = if self.dy > self.dx {
            (self.rz + std::f64::consts::FRAC_PI_2, self.dy, self.dx)
        } else {
            (self.rz, self.dx, self.dy)
        };
        Obb2 {
            rz: wrap_half_pi(rz),
            dx,
            dy,
            ..*self
        }
    }
    /// World `(x, y)` to the box's un-scaled local `(x, y)` (metres).
    #[inline]
    pub fn xy_to_local(&self, x: f64, y: f64) -> [f64; 2] {
        Frame2::new(self).local_xy(x, y)
    }
    /// True when world `(x, y)` lies in the closed rectangle.
    #[inline]
    pub fn contains_xy(&self, x: f64, y: f64) -> bool {
        Frame2::new(self).contains_xy(x, y)
    }
    /// The points ((N, 3) world metres) whose `(x, y)` lie in the rectangle, any `z`,
    /// in input order.
    pub fn crop_xy(&self, points: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let f = Frame2::new(self);
        crate::par_filter(points, |p| f.contains_xy(p[0], p[1]))
    }
    /// The four corners, counter-clockwise, world `(x, y)` metres.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        let (s, c) = self.rz.sin_cos();
        let (hx, hy) = (0.5 * self.dx, 0.5 * self.dy);
        let mut out = [[0.0; 2]; 4];
        for (k, (a, b)) in [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
            .into_iter()
            .enumerate()
        {
            out[k] = [self.tx + c * a - s * b, self.ty + s * a + c * b];
        }
        out
    }
    /// Adds the vertical part.
    pub fn with_z(&self, tz: f64, dz: f64) -> Obb7 {
        Obb7 {
            tx: self.tx,
            ty: self.ty,
            rz: self.rz,
            dx: self.dx,
            dy: self.dy,
            tz,
            dz,
        }
    }
}

impl Obb7 {
    /// From `[tx, ty, rz, dx, dy, tz, dz]`; errors on a non-finite value or extent `<= 0`.
    pub fn from_slice(v: &[f64]) -> Result<Obb7> {
        if v.len() != 7 {
            return Err(RoiError::Invalid(format!(
                "a 3D box has 7 parameters (tx, ty, rz, dx, dy, tz, dz), got {}",
                v.len()
            )));
        }
        check_params(v, &[3, 4, 6])?;
        Ok(Obb7 {
            tx: v[0],
            ty: v[1],
            rz: v[2],
            dx: v[3],
            dy: v[4],
            tz: v[5],
            dz: v[6],
        })
    }
    /// `[tx, ty, rz, dx, dy, tz, dz]`, the paper's order.
    pub fn to_array(&self) -> [f64; 7] {
        [
            self.tx, self.ty, self.rz, self.dx, self.dy, self.tz, self.dz,
        ]
    }
    /// Checks finiteness and positive extents.
    pub fn validate(&self) -> Result<()> {
        check_params(&self.to_array(), &[3, 4, 6])
    }
    /// The box shrunk to the points inside it: along each of its axes, the extent
    /// from the `q` to the `1 − q` quantile of the points' coordinates (`q` in
    /// `[0, 0.5)`; the yaw is kept). `inside` are points in the box (e.g. its
    /// [`Obb7::crop`]); `None` with fewer than 16 of them, a bad `q`, or an extent
    /// that collapses. A box estimate that is too long or too wide (a learned box
    /// often is) comes back to where the points are.
    pub fn tighten(&self, inside: &[[f64; 3]], q: f64) -> Option<Obb7> {
        if inside.len() < 16 || !(0.0..0.5).contains(&q) {
            return None;
        }
        let f = Frame2::new(&self.footprint());
        let mut axes: [Vec<f64>; 3] = Default::default();
        for p in inside {
            let l = f.local_xy(p[0], p[1]);
            axes[0].push(l[0]);
            axes[1].push(l[1]);
            axes[2].push(p[2]);
        }
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        for (k, v) in axes.iter_mut().enumerate() {
            (lo[k], hi[k]) = quantile_range(v, q)?;
        }
        let (mx, my) = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]));
        let (s, c) = self.rz.sin_cos();
        let b = Obb7 {
            tx: self.tx + c * mx - s * my,
            ty: self.ty + s * mx + c * my,
            rz: self.rz,
            dx: hi[0] - lo[0],
            dy: hi[1] - lo[1],
            tz: 0.5 * (lo[2] + hi[2]),
            dz: hi[2] - lo[2],
        };
        b.validate().ok().map(|_| b)
    }
    /// The footprint `(tx, ty, rz, dx, dy)`.
    pub fn footprint(&self) -> Obb2 {
        Obb2 {
            tx: self.tx,
            ty: self.ty,
            rz: self.rz,
            dx: self.dx,
            dy: self.dy,
        }
    }
    /// The same box with `dx >= dy` and `rz` in `(−π/2, π/2]`.
    pub fn canonical(&self) -> Obb7 {
        self.footprint().canonical().with_z(self.tz, self.dz)
    }
    /// Centre, world metres.
    pub fn center(&self) -> [f64; 3] {
        [self.tx, self.ty, self.tz]
    }
    /// `dx · dy · dz`, m³.
    pub fn volume(&self) -> f64 {
        self.dx * self.dy * self.dz
    }
    /// True when world point `p` lies in the closed box.
    #[inline]
    pub fn contains(&self, p: &[f64; 3]) -> bool {
        (p[2] - self.tz).abs() <= 0.5 * self.dz && self.footprint().contains_xy(p[0], p[1])
    }
    /// One flag per point ((N, 3) world metres): inside or not.
    pub fn inside(&self, points: &[[f64; 3]]) -> Vec<bool> {
        let f = Frame2::new(&self.footprint());
        let (z0, hz) = (self.tz, 0.5 * self.dz);
        points
            .par_iter()
            .with_min_len(1 << 12)
            .map(|p| (p[2] - z0).abs() <= hz && f.contains_xy(p[0], p[1]))
            .collect()
    }
    /// The points inside the box, in input order.
    pub fn crop(&self, points: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let f = Frame2::new(&self.footprint());
        let (z0, hz) = (self.tz, 0.5 * self.dz);
        crate::par_filter(points, |p| {
            (p[2] - z0).abs() <= hz && f.contains_xy(p[0], p[1])
        })
    }
    /// World point (metres) to the bridge-local normalised frame.
    #[inline]
    pub fn to_local(&self, p: &[f64; 3]) -> [f64; 3] {
        let l = self.footprint().xy_to_local(p[0], p[1]);
        let s = 1.0 / self.dz;
        [l[0] * s, l[1] * s, (p[2] - self.tz) * s]
    }
    /// Bridge-local normalised point to world metres (inverse of [`Obb7::to_local`]).
    #[inline]
    pub fn to_world(&self, q: &[f64; 3]) -> [f64; 3] {
        let (s, c) = self.rz.sin_cos();
        let (a, b) = (q[0] * self.dz, q[1] * self.dz);
        [
            self.tx + c * a - s * b,
            self.ty + s * a + c * b,
            self.tz + q[2] * self.dz,
        ]
    }
    /// [`Obb7::to_local`] over many points.
    pub fn points_to_local(&self, points: &[[f64; 3]]) -> Vec<[f64; 3]> {
        points.par_iter().map(|p| self.to_local(p)).collect()
    }
    /// [`Obb7::to_world`] over many points.
    pub fn points_to_world(&self, points: &[[f64; 3]]) -> Vec<[f64; 3]> {
        points.par_iter().map(|p| self.to_world(p)).collect()
    }
    /// The eight corners, world metres: bottom face counter-clockwise, then top.
    pub fn corners(&self) -> [[f64; 3]; 8] {
        let c2 = self.footprint().corners();
        let mut out = [[0.0; 3]; 8];
        for k in 0..4 {
            out[k] = [c2[k][0], c2[k][1], self.tz - 0.5 * self.dz];
            out[k + 4] = [c2[k][0], c2[k][1], self.tz + 0.5 * self.dz];
        }
        out
    }
    /// Exact 3D intersection-over-union with `other`: the area of the intersection of
    /// the two yawed rectangles (convex polygon clipping) times the overlap in `z`,
    /// over the union volume. 0 for disjoint boxes, 1 for equal ones.
    pub fn iou(&self, other: &Obb7) -> Result<f64> {
        self.validate()?;
        other.validate()?;
        let zo = (self.tz + 0.5 * self.dz).min(other.tz + 0.5 * other.dz)
            - (self.tz - 0.5 * self.dz).max(other.tz - 0.5 * other.dz);
        if zo <= 0.0 {
            return Ok(0.0);
        }
        let inter = rect_intersection_area(&self.footprint(), &other.footprint()) * zo;
        let union = self.volume() + other.volume() - inter;
        Ok((inter / union).clamp(0.0, 1.0))
    }
}

/// Area (m²) of the intersection of two yawed rectangles, by Sutherland–Hodgman
/// clipping of one by the other (both convex). Coordinates are taken relative to the
/// first centre so large world offsets do not cost precision.
pub fn rect_intersection_area(a: &Obb2, b: &Obb2) -> f64 {
    let o = [a.tx, a.ty];
    let shift = |c: [[f64; 2]; 4]| -> Vec<[f64; 2]> {
        c.iter().map(|p| [p[0] - o[0], p[1] - o[1]]).collect()
    };
    let mut poly = shift(a.corners());
    let clip = shift(b.corners());
    for k in 0..4 {
        if poly.is_empty() {
            return 0.0;
        }
        let p0 = clip[k];
        let p1 = clip[(k + 1) % 4];
        let e = [p1[0] - p0[0], p1[1] - p0[1]];
        // Inside = left of the CCW edge: cross(e, q − p0) >= 0.
        let side = |q: &[f64; 2]| e[0] * (q[1] - p0[1]) - e[1] * (q[0] - p0[0]);
        let mut out = Vec::with_capacity(poly.len() + 4);
        for i in 0..poly.len() {
            let cur = poly[i];
            let nxt = poly[(i + 1) % poly.len()];
            let sc = side(&cur);
            let sn = side(&nxt);
            if sc >= 0.0 {
                out.push(cur);
            }
            if (sc >= 0.0) != (sn >= 0.0) {
                let t = sc / (sc - sn);
                out.push([
                    cur[0] + t * (nxt[0] - cur[0]),
                    cur[1] + t * (nxt[1] - cur[1]),
                ]);
            }
        }
        poly = out;
    }
    polygon_area(&poly).abs()
}

/// Signed shoelace area of a polygon (positive when counter-clockwise).
pub fn polygon_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..n {
        let p = poly[i];
        let q = poly[(i + 1) % n];
        s += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * s
}

/// The paper's relative-error box loss `E = ‖(B_pred − B_gt) / B_gt‖₂` (element-wise
/// division), for a box of any parameter count (5 for the bird step, 2 for the
/// front step, 7 for the whole box; same order in both).
///
/// Errors when the lengths differ, a value is not finite, or a ground-truth component
/// is zero (the relative error is undefined there; choose a world origin so that no
/// ground-truth centre coordinate or yaw is exactly 0, or train on extents only).
pub fn obb_loss(pred: &[f64], gt: &[f64]) -> Result<f64> {
    if pred.len() != gt.len() || gt.is_empty() {
        return Err(RoiError::Invalid(format!(
            "box loss: prediction has {} parameters, ground truth {}",
            pred.len(),
            gt.len()
        )));
    }
    let mut s = 0.0;
    for (i, (&p, &g)) in pred.iter().zip(gt).enumerate() {
        if !(p.is_finite() && g.is_finite()) {
            return Err(RoiError::Invalid(format!(
                "box loss: parameter {i} is not finite (pred {p}, gt {g})"
            )));
        }
        if g == 0.0 {
            return Err(RoiError::Invalid(format!(
                "box loss: ground-truth parameter {i} is 0, the relative error is undefined"
            )));
        }
        let r = (p - g) / g;
        s += r * r;
    }
    Ok(s.sqrt())
}
