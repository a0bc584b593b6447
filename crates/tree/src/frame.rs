//! The bridge-local normalised frame (DESIGN.md) and its map to the world.

use crate::node::{Affine, Node, SimilarParams};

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

/// `root`, a tree in the local frame of `from`, in the local frame of `to`: the same
/// members in the world. Frames differ by a turn about the up axis, a uniform scale
/// and a shift, so every point maps by `to.to_local(from.to_world(p))`, translation
/// directions and reflection normals turn with the yaw difference, lengths (steps,
/// sections, radii, sags along the up axis) scale by `from.dz / to.dz`, and a
/// reflection plane `n̂ · x = o` becomes `(R n̂) · x = k·o + (R n̂) · t`. Exact but for
/// one thing: a vertical cuboid's section keeps its orientation to the frame's x
/// axis (geom's `section_frame`), so a non-square vertical member turns by the yaw
/// difference about its own axis.
pub fn reframe(root: &Node, from: &LocalFrame, to: &LocalFrame) -> Node {
    let m = to.to_local_affine().compose(&from.to_world_affine());
    let k = from.dz / to.dz;
    let (s, c) = (from.rz - to.rz).sin_cos();
    let turn = |d: [f64; 3]| [c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]];
    fn go(n: &Node, m: &Affine, k: f64, turn: &dyn Fn([f64; 3]) -> [f64; 3]) -> Node {
        match n {
            Node::Split(l, r) => Node::split(go(l, m, k, turn), go(r, m, k, turn)),
            Node::Similar(ch, sp) => {
                let sp = match *sp {
                    SimilarParams::Translate1D {
                        count,
                        distance,
                        dir,
                    } => SimilarParams::Translate1D {
                        count,
                        distance: distance * k,
                        dir: turn(dir),
                    },
                    SimilarParams::Translate2D {
                        count,
                        d1,
                        d2,
                        dir1,
                        dir2,
                        sag,
                    } => SimilarParams::Translate2D {
                        count,
                        d1: d1 * k,
                        d2: d2 * k,
                        dir1: turn(dir1),
                        dir2: turn(dir2),
                        sag: [sag[0] * k, sag[1] * k],
                    },
                    SimilarParams::Reflect { offset, normal } => {
                        let len = crate::node::norm(normal);
                        let n = turn([normal[0] / len, normal[1] / len, normal[2] / len]);
                        let t = m.translation;
                        SimilarParams::Reflect {
                            offset: k * offset + n[0] * t[0] + n[1] * t[1] + n[2] * t[2],
                            normal: n,
                        }
                    }
                };
                Node::similar(go(ch, m, k, turn), sp)
            }
            Node::Shape(leaf) => {
                let mut leaf = leaf.clone();
                leaf.shape = crate::map_shape(&leaf.shape, m, k);
                Node::Shape(leaf)
            }
        }
    }
    go(root, &m, k, &turn)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{assemble, AssembleOptions, Shape};

    /// A placed shape's numbers (cuboid: a, b, w, h; cylinder: a, b, r).
    fn numbers(s: &Shape) -> Vec<f64> {
        match s {
            Shape::Cuboid(c) => [&c.a[..], &c.b[..], &[c.w, c.h]].concat(),
            Shape::Cylinder(c) => [&c.a[..], &c.b[..], &[c.r]].concat(),
            Shape::Irregular(_) => Vec::new(),
        }
    }

    /// A small bridge-like tree: a mirrored pair of translated rows of cuboids and
    /// a cable fan with sag.
    fn tree() -> Node {
        let json = r#"{"format": "bridgerecon-tree", "version": 1, "root":
          ["split",
            ["similar",
              ["similar", ["shape", {"type": "cuboid", "a": [-0.9, 0.1, 0.0], "b": [-0.7, 0.1, 0.05], "w": 0.02, "h": 0.03}],
               {"type": "translate1d", "count": 5, "distance": 0.3, "dir": [1.0, 0.02, 0.0]}],
              {"type": "reflect", "offset": 0.01, "normal": [0.0, 1.0, 0.1]}],
            ["similar", ["shape", {"type": "cylinder", "a": [0.0, 0.05, 0.4], "b": [0.3, 0.05, 0.0], "r": 0.01}],
             {"type": "translate2d", "count": 4, "d1": 0.02, "d2": 0.1, "dir1": [0.0, 0.0, -1.0], "dir2": [1.0, 0.0, 0.0], "sag": [0.001, 0.002]}]]}"#;
        crate::TreeDoc::from_json_str(json).expect("tree").root
    }

    #[test]
    fn a_reframed_tree_assembles_to_the_same_members_in_the_world() {
        let from =
            LocalFrame::from_obb7([10.0, -4.0, 0.31, 400.0, 30.0, 60.0, 120.0]).expect("from");
        let to = LocalFrame::from_obb7([12.5, -3.0, 0.29, 380.0, 26.0, 58.0, 131.0]).expect("to");
        let t = tree();
        let a = assemble(&t, &from, &AssembleOptions::default()).expect("a");
        let b = assemble(&reframe(&t, &from, &to), &to, &AssembleOptions::default()).expect("b");
        assert_eq!(a.len(), b.len());
        let mut worst = 0.0f64;
        for (x, y) in a.iter().zip(&b) {
            let (p, q) = (numbers(&x.world), numbers(&y.world));
            assert_eq!(p.len(), q.len());
            for (u, v) in p.iter().zip(&q) {
                worst = worst.max((u - v).abs());
            }
        }
        assert!(worst < 1e-9, "largest difference {worst} m");
        // and back again
        let back = reframe(&reframe(&t, &from, &to), &to, &from);
        let c = assemble(&back, &from, &AssembleOptions::default()).expect("c");
        for (x, y) in a.iter().zip(&c) {
            for (u, v) in numbers(&x.world).iter().zip(&numbers(&y.world)) {
                assert!((u - v).abs() < 1e-9);
            }
        }
    }
}
