//! Point clouds, triangle meshes and boxes.

use crate::{GeomError, Result};

/// An axis-aligned box, `min <= max` componentwise. Metres, in whatever frame the
/// points it bounds are in.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Aabb {
    /// The smallest box around `points`; `None` when `points` is empty.
    pub fn from_points(points: &[[f64; 3]]) -> Option<Aabb> {
        let first = *points.first()?;
        let mut b = Aabb {
            min: first,
            max: first,
        };
        for p in points {
            for (k, &v) in p.iter().enumerate() {
                b.min[k] = b.min[k].min(v);
                b.max[k] = b.max[k].max(v);
            }
        }
        Some(b)
    }
    /// Full extents `max - min`.
    pub fn extent(&self) -> [f64; 3] {
        [
            self.max[0] - self.min[0],
            self.max[1] - self.min[1],
            self.max[2] - self.min[2],
        ]
    }
    /// Centre `(min + max) / 2`.
    pub fn center(&self) -> [f64; 3] {
        [
            0.5 * (self.max[0] + self.min[0]),
            0.5 * (self.max[1] + self.min[1]),
            0.5 * (self.max[2] + self.min[2]),
        ]
    }
}

/// A point cloud: `positions` (N, 3) f64 metres, with optional per-point colours
/// (N, 3) u8 and unit normals (N, 3) f32. Optional arrays, when present, have length N.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    pub positions: Vec<[f64; 3]>,
    pub colors: Option<Vec<[u8; 3]>>,
    pub normals: Option<Vec<[f32; 3]>>,
}

impl PointCloud {
    /// A cloud of positions only.
    pub fn from_positions(positions: Vec<[f64; 3]>) -> Self {
        PointCloud {
            positions,
            colors: None,
            normals: None,
        }
    }
    /// Number of points.
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    /// True when the cloud has no points.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
    /// Bounding box, `None` for an empty cloud.
    pub fn aabb(&self) -> Option<Aabb> {
        Aabb::from_points(&self.positions)
    }
    /// Checks that optional arrays match the positions and that no coordinate is NaN/Inf.
    pub fn validate(&self) -> Result<()> {
        let n = self.positions.len();
        if let Some(c) = &self.colors {
            if c.len() != n {
                return Err(GeomError::Invalid(format!(
                    "point cloud has {n} positions but {} colours",
                    c.len()
                )));
            }
        }
        if let Some(nr) = &self.normals {
            if nr.len() != n {
                return Err(GeomError::Invalid(format!(
                    "point cloud has {n} positions but {} normals",
                    nr.len()
                )));
            }
        }
        if let Some(i) = self
            .positions
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(GeomError::Invalid(format!(
                "point {i} has a non-finite coordinate {:?}",
                self.positions[i]
            )));
        }
        Ok(())
    }
}

/// An indexed triangle mesh: `vertices` (V, 3) f64 metres, `faces` (F, 3) u32 indices,
/// counter-clockwise seen from outside (outward normals by the right-hand rule).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<[f64; 3]>,
    pub faces: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Appends `other`, re-indexing its faces.
    pub fn append(&mut self, other: &TriMesh) {
        let off = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.faces.extend(
            other
                .faces
                .iter()
                .map(|f| [f[0] + off, f[1] + off, f[2] + off]),
        );
    }
    /// Total surface area, m².
    pub fn surface_area(&self) -> f64 {
        self.faces.iter().map(|f| self.triangle_area(f)).sum()
    }
    /// Area of one face.
    pub fn triangle_area(&self, f: &[u32; 3]) -> f64 {
        let a = self.vertices[f[0] as usize];
        let b = self.vertices[f[1] as usize];
        let c = self.vertices[f[2] as usize];
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let x = u[1] * v[2] - u[2] * v[1];
        let y = u[2] * v[0] - u[0] * v[2];
        let z = u[0] * v[1] - u[1] * v[0];
        0.5 * (x * x + y * y + z * z).sqrt()
    }
    /// Bounding box of the vertices.
    pub fn aabb(&self) -> Option<Aabb> {
        Aabb::from_points(&self.vertices)
    }
    /// Checks face indices and vertex finiteness.
    pub fn validate(&self) -> Result<()> {
        let n = self.vertices.len() as u32;
        if let Some((i, f)) = self
            .faces
            .iter()
            .enumerate()
            .find(|(_, f)| f.iter().any(|&k| k >= n))
        {
            return Err(GeomError::Invalid(format!(
                "face {i} {f:?} indexes past the {n} vertices"
            )));
        }
        if let Some(i) = self
            .vertices
            .iter()
            .position(|p| !p.iter().all(|v| v.is_finite()))
        {
            return Err(GeomError::Invalid(format!(
                "vertex {i} has a non-finite coordinate"
            )));
        }
        Ok(())
    }
}
