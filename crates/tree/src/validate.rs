//! Checks on typed trees: the same rules the JSON reader applies, with tree paths.

use crate::node::{Affine, Irregular, Node, Shape};
use crate::{path, Result, TreeError};

fn finite3(path: &str, name: &str, v: [f64; 3]) -> Result<()> {
    for (k, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(TreeError::invalid(
                path,
                format!("{name}[{k}] must be finite, got {x}"),
            ));
        }
    }
    Ok(())
}

fn positive(path: &str, name: &str, x: f64) -> Result<()> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(TreeError::invalid(
            path,
            format!("{name} must be a finite size > 0, got {x}"),
        ))
    }
}

fn axis(path: &str, a: [f64; 3], b: [f64; 3]) -> Result<()> {
    finite3(path, "a", a)?;
    finite3(path, "b", b)?;
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    if crate::node::norm(d) <= 0.0 {
        return Err(TreeError::invalid(
            path,
            format!("zero-length axis: a = b = {a:?}"),
        ));
    }
    Ok(())
}

pub(crate) fn check_affine(path: &str, name: &str, m: &Affine) -> Result<()> {
    for row in &m.linear {
        finite3(path, name, *row)?;
    }
    finite3(path, name, m.translation)?;
    let d = m.determinant();
    if !(d.is_finite() && d.abs() > 1e-300) {
        return Err(TreeError::invalid(
            path,
            format!("{name} must be invertible, its determinant is {d}"),
        ));
    }
    Ok(())
}

impl Irregular {
    /// Checks the box (finite, positive extents), resolution (each ≥ 1), occupancy
    /// (length `nx·ny·nz`, values finite in `[0, 1]`), mesh and placement.
    pub fn check(&self, path: &str) -> Result<()> {
        finite3(path, "min", self.bbox.min)?;
        finite3(path, "max", self.bbox.max)?;
        let e = self.bbox.extent();
        for (k, x) in e.iter().enumerate() {
            if *x <= 0.0 {
                return Err(TreeError::invalid(
                    path,
                    format!(
                        "box extent along axis {k} must be > 0 (max > min), got {x} \
                         (min {:?}, max {:?})",
                        self.bbox.min, self.bbox.max
                    ),
                ));
            }
        }
        let [nx, ny, nz] = self.resolution;
        if nx == 0 || ny == 0 || nz == 0 {
            return Err(TreeError::invalid(
                path,
                format!(
                    "resolution must be >= 1 per axis, got {:?}",
                    self.resolution
                ),
            ));
        }
        let n = nx
            .checked_mul(ny)
            .and_then(|v| v.checked_mul(nz))
            .ok_or_else(|| {
                TreeError::invalid(path, format!("resolution {:?} overflows", self.resolution))
            })?;
        if self.occupancy.len() != n {
            return Err(TreeError::invalid(
                path,
                format!(
                    "occupancy must have nx*ny*nz = {n} values for resolution {:?}, got {}",
                    self.resolution,
                    self.occupancy.len()
                ),
            ));
        }
        if let Some(i) = self
            .occupancy
            .iter()
            .position(|v| !(v.is_finite() && (0.0..=1.0).contains(v)))
        {
            return Err(TreeError::invalid(
                path,
                format!(
                    "occupancy[{i}] must be a finite value in [0, 1], got {}",
                    self.occupancy[i]
                ),
            ));
        }
        if let Some(m) = &self.mesh {
            m.validate()
                .map_err(|e| TreeError::invalid(path, format!("mesh: {e}")))?;
        }
        check_affine(path, "placement", &self.placement)
    }
}

impl Shape {
    /// Checks finite parameters, positive sizes (`w`, `h`, `r`, box extents) and a
    /// non-zero axis; `path` names the node in the error.
    pub fn check(&self, path: &str) -> Result<()> {
        match self {
            Shape::Cuboid(c) => {
                axis(path, c.a, c.b)?;
                positive(path, "w", c.w)?;
                positive(path, "h", c.h)
            }
            Shape::Cylinder(c) => {
                axis(path, c.a, c.b)?;
                positive(path, "r", c.r)
            }
            Shape::Irregular(g) => g.check(path),
        }
    }
}

impl Node {
    /// Checks every node (the JSON reader's rules, see [`Shape::check`] and
    /// [`crate::SimilarParams::check`]); errors name the tree path (`/0/s/1`).
    pub fn validate(&self) -> Result<()> {
        validate_at(self, path::ROOT)
    }
}

fn validate_at(node: &Node, p: &str) -> Result<()> {
    match node {
        Node::Split(l, r) => {
            validate_at(l, &path::child(p, "0"))?;
            validate_at(r, &path::child(p, "1"))
        }
        Node::Similar(c, params) => {
            params.check(p)?;
            validate_at(c, &path::child(p, "s"))
        }
        Node::Shape(leaf) => leaf.shape.check(p),
    }
}

/// The cheap checks a similar copy needs (its sizes and grid are the original's):
/// a finite, non-zero axis, or an invertible placement.
pub(crate) fn check_moved(shape: &Shape, path: &str) -> Result<()> {
    match shape {
        Shape::Cuboid(c) => axis(path, c.a, c.b),
        Shape::Cylinder(c) => axis(path, c.a, c.b),
        Shape::Irregular(g) => check_affine(path, "placement", &g.placement),
    }
}
