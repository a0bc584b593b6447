//! The bridge-local normalised frame (DESIGN.md) and its map to the world.

use crate::node::Affine;

/// The placement of the bridge-local normalised frame in the world, built from the
/// 7-DoF OBB `B = (tx, ty, rz, dx, dy, tz, dz)`: centre `(tx, ty, tz)` (world
/// metres), yaw `rz` (radians, counter-clockwise about world +z), full extents
/// `dx` (along the bridge), `dy` (across), `dz` (height).
///
/// The local frame has its origin at the OBB centre, x along the bridge, y across,
/// z up, and is scaled uniformly by the height so the OBB is
/// `[-dx/2dz, dx/2dz] × [-dy/2dz, dy/2dz] × [-1/2, 1/2]`:
///
/// ```text
/// world = R(rz) · (dz · local) + (tx, ty, tz)
/// local = R(rz)ᵀ · (world − (tx, ty, tz)) / dz
/// ```
///
/// This mirrors the roi crate's OBB (which owns the real OBB type); tree does not
/// depend on roi, so it keeps these seven numbers itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    pub tx: f64,
    pub ty: f64,
    pub rz: f64,
    pub dx: f64,
    pub dy: f64,
    pub tz: f64,
    pub dz: f64,
}

impl Default for LocalFrame {
    /// The identity map: a unit-height OBB at the origin with no yaw.
    fn default() -> Self {
        LocalFrame::IDENTITY
    }
}

impl LocalFrame {
    /// The identity (`dz = 1`, `dx = dy = 1`, no yaw, centre at the origin).
    pub const IDENTITY: LocalFrame = LocalFrame {
        tx: 0.0,
        ty: 0.0,
        rz: 0.0,
        dx: 1.0,
        dy: 1.0,
        tz: 0.0,
        dz: 1.0,
    };

    /// From the 7 numbers `(tx, ty, rz, dx, dy, tz, dz)` in that order; checks that
    /// all are finite and `dz > 0` (`dx`, `dy` must be ≥ 0: they do not enter the map).
    pub fn from_obb7(b: [f64; 7]) -> crate::Result<LocalFrame> {
        let f = LocalFrame {
            tx: b[0],
            ty: b[1],
            rz: b[2],
            dx: b[3],
            dy: b[4],
            tz: b[5],
            dz: b[6],
        };
        f.check("obb")?;
        Ok(f)
    }
    /// `(tx, ty, rz, dx, dy, tz, dz)`.
    pub fn to_obb7(&self) -> [f64; 7] {
        [
            self.tx, self.ty, self.rz, self.dx, self.dy, self.tz, self.dz,
        ]
    }
    pub(crate) fn check(&self, path: &str) -> crate::Result<()> {
        let names = ["tx", "ty", "rz", "dx", "dy", "tz", "dz"];
        for (n, v) in names.iter().zip(self.to_obb7()) {
            if !v.is_finite() {
                return Err(crate::TreeError::invalid(
                    path,
                    format!("OBB {n} must be finite, got {v}"),
                ));
            }
        }
        if self.dz <= 0.0 {
            return Err(crate::TreeError::invalid(
                path,
                format!("OBB height dz must be > 0, got {}", self.dz),
            ));
        }
        if self.dx < 0.0 || self.dy < 0.0 {
            return Err(crate::TreeError::invalid(
                path,
                format!(
                    "OBB extents must be >= 0, got dx = {}, dy = {}",
                    self.dx, self.dy
                ),
            ));
        }
        Ok(())
    }
    /// The scale `s = dz` (world metres per local unit).
    pub fn scale(&self) -> f64 {
        self.dz
    }
    /// Local → world as an affine map.
    pub fn to_world_affine(&self) -> Affine {
        let (s, c) = self.rz.sin_cos();
        let k = self.dz;
        Affine {
            linear: [[c * k, -s * k, 0.0], [s * k, c * k, 0.0], [0.0, 0.0, k]],
            translation: [self.tx, self.ty, self.tz],
        }
    }
    /// World → local as an affine map.
    pub fn to_local_affine(&self) -> Affine {
        let (s, c) = self.rz.sin_cos();
        let k = 1.0 / self.dz;
        let rt = Affine {
            linear: [[c * k, s * k, 0.0], [-s * k, c * k, 0.0], [0.0, 0.0, k]],
            translation: [0.0; 3],
        };
        rt.compose(&Affine::translation([-self.tx, -self.ty, -self.tz]))
    }
    /// A local point in the world.
    pub fn to_world(&self, p: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.rz.sin_cos();
        let q = [p[0] * self.dz, p[1] * self.dz, p[2] * self.dz];
        [
            c * q[0] - s * q[1] + self.tx,
            s * q[0] + c * q[1] + self.ty,
            q[2] + self.tz,
        ]
    }
    /// A world point in the local frame.
    pub fn to_local(&self, p: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.rz.sin_cos();
        let q = [p[0] - self.tx, p[1] - self.ty, p[2] - self.tz];
        [
            (c * q[0] + s * q[1]) / self.dz,
            (-s * q[0] + c * q[1]) / self.dz,
            q[2] / self.dz,
        ]
    }
}
