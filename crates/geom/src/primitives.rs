//! The parameter forms of DESIGN.md and their meshes.
//!
//! * [`Cuboid`] (8 floats): axis endpoints `a`, `b` and section `w`, `h`. The section
//!   frame is right-handed `(u, v, d)` with `d = normalize(b - a)`,
//!   `u = normalize(d × ẑ)` (or `x̂` when the axis is vertical) carrying `w`, and
//!   `v = d × u` carrying `h`.
//! * [`Cylinder`] (7 floats): endpoints `a`, `b` and radius `r`. For the shape loss a
//!   cylinder is the cuboid with square section `2r` ([`Cylinder::as_square_cuboid`]).

use crate::{GeomError, Result, TriMesh};
use nalgebra::Vector3;

/// A cuboid member: axis from `a` to `b`, section `w` × `h` (metres, or the
/// bridge-local normalised frame's units).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cuboid {
    pub a: [f64; 3],
    pub b: [f64; 3],
    pub w: f64,
    pub h: f64,
}

/// A cylindrical member (a cable, a hanger, a round pier): endpoints and radius.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cylinder {
    pub a: [f64; 3],
    pub b: [f64; 3],
    pub r: f64,
}

fn v3(p: [f64; 3]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], p[2])
}
fn arr(v: Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// The right-handed section frame `(u, v, d)` of an axis from `a` to `b`; `None` for a
/// zero-length or non-finite axis.
pub fn section_frame(a: [f64; 3], b: [f64; 3]) -> Option<[Vector3<f64>; 3]> {
    let axis = v3(b) - v3(a);
    let len = axis.norm();
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    let d = axis / len;
    let c = d.cross(&Vector3::z());
    let u = if c.norm() < 1e-9 {
        Vector3::x()
    } else {
        c.normalize()
    };
    let v = d.cross(&u);
    Some([u, v, d])
}

impl Cuboid {
    /// From the 8-float vector `[a(3), b(3), w, h]`.
    pub fn from_vec8(v: &[f64]) -> Result<Cuboid> {
        if v.len() != 8 {
            return Err(GeomError::Invalid(format!(
                "a cuboid has 8 parameters [a(3), b(3), w, h], got {}",
                v.len()
            )));
        }
        Ok(Cuboid {
            a: [v[0], v[1], v[2]],
            b: [v[3], v[4], v[5]],
            w: v[6],
            h: v[7],
        })
    }
    /// The 8-float vector `[a(3), b(3), w, h]`.
    pub fn to_vec8(&self) -> [f64; 8] {
        [
            self.a[0], self.a[1], self.a[2], self.b[0], self.b[1], self.b[2], self.w, self.h,
        ]
    }
    /// Axis length `|b - a|`.
    pub fn length(&self) -> f64 {
        (v3(self.b) - v3(self.a)).norm()
    }
    /// Volume `w · h · length`.
    pub fn volume(&self) -> f64 {
        self.w * self.h * self.length()
    }
    /// The 8 corners: indices `0..4` around `a`, `4..8` around `b`, in the order
    /// `(-u,-v), (+u,-v), (+u,+v), (-u,+v)`. `None` for a zero-length axis.
    pub fn corners(&self) -> Option<[[f64; 3]; 8]> {
        let [u, v, _d] = section_frame(self.a, self.b)?;
        let hu = u * (0.5 * self.w);
        let hv = v * (0.5 * self.h);
        let offs = [-hu - hv, hu - hv, hu + hv, -hu + hv];
        let mut out = [[0.0; 3]; 8];
        for (i, o) in offs.iter().enumerate() {
            out[i] = arr(v3(self.a) + o);
            out[i + 4] = arr(v3(self.b) + o);
        }
        Some(out)
    }
    /// A closed 8-vertex, 12-triangle mesh with outward faces.
    pub fn to_mesh(&self) -> Result<TriMesh> {
        let c = self.corners().ok_or_else(|| {
            GeomError::Invalid(format!("cuboid with zero-length axis a = b = {:?}", self.a))
        })?;
        // (u, v, d) is right-handed: the a-end cap faces -d, the b-end cap +d.
        let faces = vec![
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ];
        Ok(TriMesh {
            vertices: c.to_vec(),
            faces,
        })
    }
}

impl Cylinder {
    /// From the 7-float vector `[a(3), b(3), r]`.
    pub fn from_vec7(v: &[f64]) -> Result<Cylinder> {
        if v.len() != 7 {
            return Err(GeomError::Invalid(format!(
                "a cylinder has 7 parameters [a(3), b(3), r], got {}",
                v.len()
            )));
        }
        Ok(Cylinder {
            a: [v[0], v[1], v[2]],
            b: [v[3], v[4], v[5]],
            r: v[6],
        })
    }
    /// The 7-float vector `[a(3), b(3), r]`.
    pub fn to_vec7(&self) -> [f64; 7] {
        [
            self.a[0], self.a[1], self.a[2], self.b[0], self.b[1], self.b[2], self.r,
        ]
    }
    /// Axis length.
    pub fn length(&self) -> f64 {
        (v3(self.b) - v3(self.a)).norm()
    }
    /// Volume `π r² length`.
    pub fn volume(&self) -> f64 {
        std::f64::consts::PI * self.r * self.r * self.length()
    }
    /// The square-section cuboid of side `2r` used by the shape loss (paper 2.3.5).
    pub fn as_square_cuboid(&self) -> Cuboid {
        Cuboid {
            a: self.a,
            b: self.b,
            w: 2.0 * self.r,
            h: 2.0 * self.r,
        }
    }
    /// A closed mesh with `segments` (≥ 3) sides and flat caps, outward faces.
    pub fn to_mesh(&self, segments: usize) -> Result<TriMesh> {
        let n = segments.max(3);
        let [u, v, _d] = section_frame(self.a, self.b).ok_or_else(|| {
            GeomError::Invalid(format!(
                "cylinder with zero-length axis a = b = {:?}",
                self.a
            ))
        })?;
        let (a, b) = (v3(self.a), v3(self.b));
        let mut vertices = Vec::with_capacity(2 * n + 2);
        for i in 0..n {
            let t = std::f64::consts::TAU * i as f64 / n as f64;
            let o = (u * t.cos() + v * t.sin()) * self.r;
            vertices.push(arr(a + o));
            vertices.push(arr(b + o));
        }
        let ca = (2 * n) as u32;
        let cb = ca + 1;
        vertices.push(self.a);
        vertices.push(self.b);
        let mut faces = Vec::with_capacity(4 * n);
        for i in 0..n {
            let j = (i + 1) % n;
            let (a0, b0, a1, b1) = (
                2 * i as u32,
                2 * i as u32 + 1,
                2 * j as u32,
                2 * j as u32 + 1,
            );
            faces.push([a0, a1, b1]);
            faces.push([a0, b1, b0]);
            faces.push([ca, a1, a0]);
            faces.push([cb, b0, b1]);
        }
        Ok(TriMesh { vertices, faces })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signed_volume(m: &TriMesh) -> f64 {
        m.faces
            .iter()
            .map(|f| {
                let a = v3(m.vertices[f[0] as usize]);
                let b = v3(m.vertices[f[1] as usize]);
                let c = v3(m.vertices[f[2] as usize]);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn cuboid_mesh_is_closed_and_outward() {
        let c = Cuboid {
            a: [1.0, 2.0, 3.0],
            b: [4.0, 6.0, 3.0],
            w: 0.5,
            h: 2.0,
        };
        let m = c.to_mesh().unwrap();
        assert!((signed_volume(&m) - c.volume()).abs() < 1e-9);
        assert!((c.length() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn vertical_cuboid_uses_x_for_width() {
        let c = Cuboid {
            a: [0.0, 0.0, 0.0],
            b: [0.0, 0.0, 10.0],
            w: 2.0,
            h: 1.0,
        };
        let k = c.corners().unwrap();
        assert_eq!(k[0], [-1.0, -0.5, 0.0]);
        assert_eq!(k[2], [1.0, 0.5, 0.0]);
        let m = c.to_mesh().unwrap();
        assert!((signed_volume(&m) - 20.0).abs() < 1e-9);
    }

    #[test]
    fn cylinder_mesh_volume_approaches_pi_r2_l() {
        let c = Cylinder {
            a: [0.0, 0.0, 0.0],
            b: [3.0, 0.0, 4.0],
            r: 0.5,
        };
        let m = c.to_mesh(256).unwrap();
        let rel = (signed_volume(&m) - c.volume()).abs() / c.volume();
        assert!(rel < 1e-3, "{rel}");
        assert_eq!(c.as_square_cuboid().w, 1.0);
    }

    #[test]
    fn zero_axis_is_an_error() {
        let c = Cuboid {
            a: [1.0; 3],
            b: [1.0; 3],
            w: 1.0,
            h: 1.0,
        };
        assert!(c.to_mesh().is_err());
    }

    #[test]
    fn vectors_round_trip() {
        let c = Cuboid::from_vec8(&[1., 2., 3., 4., 5., 6., 7., 8.]).unwrap();
        assert_eq!(c.to_vec8(), [1., 2., 3., 4., 5., 6., 7., 8.]);
        let y = Cylinder::from_vec7(&[1., 2., 3., 4., 5., 6., 7.]).unwrap();
        assert_eq!(y.to_vec7(), [1., 2., 3., 4., 5., 6., 7.]);
        assert!(Cylinder::from_vec7(&[1.0]).is_err());
    }
}
