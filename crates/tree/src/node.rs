//! The parse-tree types (paper §2.3.3, Fig. 4): [`Node`], [`SimilarParams`],
//! [`Shape`], [`Irregular`], [`Affine`].
//!
//! All coordinates in a tree live in the bridge-local normalised frame
//! ([`crate::LocalFrame`]); [`crate::assemble`] maps them to the world.

use std::sync::Arc;

use bridgerecon_geom::{Aabb, Cuboid, Cylinder, TriMesh};

/// One node of the binary parse tree.
///
/// * `Split(left, right)` — the structure is the union of two parts.
/// * `Similar(child, params)` — the child subtree plus its copies ([`SimilarParams`]).
/// * `Shape(leaf)` — one component shape (a [`Leaf`]: the [`Shape`] plus an optional
///   family label such as `"chord"` or `"cable"`).
///
/// The tree is concrete (no per-node payload). A decoder that carries a 128-D code
/// per node keeps its codes beside the tree, keyed by the node's [`crate::path`].
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    Split(Box<Node>, Box<Node>),
    Similar(Box<Node>, SimilarParams),
    Shape(Leaf),
}

/// A shape leaf: the shape and an optional family label (`"family"` in JSON; the
/// family of a component defaults to its kind name when absent).
#[derive(Debug, Clone, PartialEq)]
pub struct Leaf {
    pub shape: Shape,
    pub family: Option<String>,
}

impl From<Shape> for Leaf {
    fn from(shape: Shape) -> Leaf {
        Leaf {
            shape,
            family: None,
        }
    }
}

impl Node {
    /// `Split(left, right)`.
    pub fn split(left: Node, right: Node) -> Node {
        Node::Split(Box::new(left), Box::new(right))
    }
    /// `Similar(child, params)`.
    pub fn similar(child: Node, params: SimilarParams) -> Node {
        Node::Similar(Box::new(child), params)
    }
    /// An unlabelled shape leaf.
    pub fn shape(shape: impl Into<Shape>) -> Node {
        Node::Shape(Leaf::from(shape.into()))
    }
    /// A shape leaf with a family label.
    pub fn labeled(shape: impl Into<Shape>, family: impl Into<String>) -> Node {
        Node::Shape(Leaf {
            shape: shape.into(),
            family: Some(family.into()),
        })
    }
    /// The node at a tree path (`"/"` is `self`); `None` when the path leaves the
    /// tree or is not of the path syntax.
    pub fn at(&self, path: &str) -> Option<&Node> {
        let mut n = self;
        for step in path.split('/').filter(|s| !s.is_empty()) {
            n = match (n, step) {
                (Node::Split(l, _), "0") => l,
                (Node::Split(_, r), "1") => r,
                (Node::Similar(c, _), "s") => c,
                _ => return None,
            };
        }
        Some(n)
    }
    /// [`Node::at`], mutable.
    pub fn at_mut(&mut self, path: &str) -> Option<&mut Node> {
        let mut n = self;
        for step in path.split('/').filter(|s| !s.is_empty()) {
            n = match (n, step) {
                (Node::Split(l, _), "0") => l,
                (Node::Split(_, r), "1") => r,
                (Node::Similar(c, _), "s") => c,
                _ => return None,
            };
        }
        Some(n)
    }
    /// The node's type as the node classifier sees it.
    pub fn node_type(&self) -> NodeType {
        match self {
            Node::Split(..) => NodeType::Split,
            Node::Similar(..) => NodeType::Similar,
            Node::Shape(..) => NodeType::Shape,
        }
    }
}

/// The three node classes of the node classifier (paper Algorithm 1): 0 = split,
/// 1 = similar, 2 = shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NodeType {
    Split = 0,
    Similar = 1,
    Shape = 2,
}

/// The kind of a shape (shape-decoder classes): 0 = cuboid, 1 = cylinder,
/// 2 = irregular.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ComponentKind {
    Cuboid = 0,
    Cylinder = 1,
    Irregular = 2,
}

impl ComponentKind {
    /// `"cuboid"`, `"cylinder"` or `"irregular"` (the JSON shape type names, and the
    /// default family of a component).
    pub fn name(self) -> &'static str {
        match self {
            ComponentKind::Cuboid => "cuboid",
            ComponentKind::Cylinder => "cylinder",
            ComponentKind::Irregular => "irregular",
        }
    }
}

/// The parameters of a similar node (DESIGN.md, paper §2.3.3). Direction vectors
/// need not be unit length: they are normalised where they are used (a zero vector is
/// invalid), so a move is always `distance` frame units long.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SimilarParams {
    /// `count` copies in all (the original included); copy `i = 0..count` is the
    /// subtree moved by `i · distance · dir̂`.
    Translate1D {
        count: u32,
        distance: f64,
        dir: [f64; 3],
    },
    /// `count` copies in all; copy `i` moves the first endpoint (`a`) of every shape
    /// in the subtree by `i · d1 · dir1̂` and the second (`b`) by `i · d2 · dir2̂`
    /// (a cable fan: same family, different lengths). For an irregular shape the
    /// endpoints are its box's min and max corners (see [`Irregular`]).
    ///
    /// `sag` adds a quadratic rise along the frame's up axis `ẑ`: copy `i` moves `a`
    /// further by `i² · sag[0] · ẑ` and `b` by `i² · sag[1] · ẑ` — the hangers and the
    /// segments of a suspension bridge's main cable, whose nodes lie on a parabola
    /// over equally spaced stations. `[0, 0]` is the plain translate-2D.
    Translate2D {
        count: u32,
        d1: f64,
        d2: f64,
        dir1: [f64; 3],
        dir2: [f64; 3],
        sag: [f64; 2],
    },
    /// The original plus one copy mirrored across the plane `n̂ · x = offset`,
    /// `n̂ = normal / |normal|`.
    Reflect { offset: f64, normal: [f64; 3] },
}

/// The type of a similar node, the index of its one-hot entry in the 16-vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SimilarType {
    Translate1D = 0,
    Translate2D = 1,
    Reflect = 2,
}

impl SimilarType {
    /// `"translate1d"`, `"translate2d"` or `"reflect"` (the JSON names).
    pub fn name(self) -> &'static str {
        match self {
            SimilarType::Translate1D => "translate1d",
            SimilarType::Translate2D => "translate2d",
            SimilarType::Reflect => "reflect",
        }
    }
}

impl SimilarParams {
    /// The similar type.
    pub fn similar_type(&self) -> SimilarType {
        match self {
            SimilarParams::Translate1D { .. } => SimilarType::Translate1D,
            SimilarParams::Translate2D { .. } => SimilarType::Translate2D,
            SimilarParams::Reflect { .. } => SimilarType::Reflect,
        }
    }

    /// Number of instances this node makes of its subtree (the original included):
    /// `count` for translations, 2 for a reflection.
    pub fn copies(&self) -> u32 {
        match self {
            SimilarParams::Translate1D { count, .. } | SimilarParams::Translate2D { count, .. } => {
                *count
            }
            SimilarParams::Reflect { .. } => 2,
        }
    }

    /// The paper's 16-float vector `[one-hot(3) | body(13)]`, unused entries 0:
    ///
    /// | type | one-hot | body (indices 3..) |
    /// |---|---|---|
    /// | translate-1D | `1 0 0` | `count, distance, dir(3)` |
    /// | translate-2D | `0 1 0` | `count, d1, d2, dir1(3), dir2(3), sag(2)` |
    /// | reflect | `0 0 1` | `offset, normal(3)` |
    pub fn to_vec16(&self) -> [f64; 16] {
        let mut v = [0.0; 16];
        v[self.similar_type() as usize] = 1.0;
        match *self {
            SimilarParams::Translate1D {
                count,
                distance,
                dir,
            } => {
                v[3] = f64::from(count);
                v[4] = distance;
                v[5..8].copy_from_slice(&dir);
            }
            SimilarParams::Translate2D {
                count,
                d1,
                d2,
                dir1,
                dir2,
                sag,
            } => {
                v[3] = f64::from(count);
                v[4] = d1;
                v[5] = d2;
                v[6..9].copy_from_slice(&dir1);
                v[9..12].copy_from_slice(&dir2);
                v[12..14].copy_from_slice(&sag);
            }
            SimilarParams::Reflect { offset, normal } => {
                v[3] = offset;
                v[4..7].copy_from_slice(&normal);
            }
        }
        v
    }

    /// The inverse of [`SimilarParams::to_vec16`]; exact on its output. A decoder's
    /// output is accepted too: the type is the arg-max of the first three entries
    /// (the first wins a tie) and the count is rounded to the nearest integer. The
    /// entries the type does not use are ignored. The result is checked with
    /// [`SimilarParams::check`] (finite values, count in `1..=10_000`, non-zero
    /// directions).
    pub fn from_vec16(v: &[f64]) -> crate::Result<SimilarParams> {
        if v.len() != 16 {
            return Err(crate::TreeError::invalid(
                "similar vector",
                format!(
                    "expected 16 floats [one-hot(3) | body(13)], got {}",
                    v.len()
                ),
            ));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(crate::TreeError::invalid(
                format!("similar vector[{i}]"),
                format!("expected a finite number, got {}", v[i]),
            ));
        }
        let mut t = 0;
        for k in 1..3 {
            if v[k] > v[t] {
                t = k;
            }
        }
        let count = |x: f64| -> crate::Result<u32> {
            let r = x.round();
            if !(1.0..=f64::from(MAX_COPIES)).contains(&r) {
                return Err(crate::TreeError::invalid(
                    "similar vector[3]",
                    format!("copy count must be in 1..={MAX_COPIES}, got {x}"),
                ));
            }
            Ok(r as u32)
        };
        let p = match t {
            0 => SimilarParams::Translate1D {
                count: count(v[3])?,
                distance: v[4],
                dir: [v[5], v[6], v[7]],
            },
            1 => SimilarParams::Translate2D {
                count: count(v[3])?,
                d1: v[4],
                d2: v[5],
                dir1: [v[6], v[7], v[8]],
                dir2: [v[9], v[10], v[11]],
                sag: [v[12], v[13]],
            },
            _ => SimilarParams::Reflect {
                offset: v[3],
                normal: [v[4], v[5], v[6]],
            },
        };
        p.check("similar vector")?;
        Ok(p)
    }

    /// Checks finite values, `1 <= count <= 10_000` and non-zero directions; `path`
    /// names the node in the error.
    pub fn check(&self, path: &str) -> crate::Result<()> {
        let fin = |name: &str, x: f64| -> crate::Result<()> {
            if x.is_finite() {
                Ok(())
            } else {
                Err(crate::TreeError::invalid(
                    path,
                    format!("{name} must be finite, got {x}"),
                ))
            }
        };
        let dirv = |name: &str, d: [f64; 3]| -> crate::Result<()> {
            for (k, x) in d.iter().enumerate() {
                fin(&format!("{name}[{k}]"), *x)?;
            }
            if norm(d) <= MIN_DIR_NORM {
                return Err(crate::TreeError::invalid(
                    path,
                    format!("{name} must be a non-zero direction vector, got {d:?}"),
                ));
            }
            Ok(())
        };
        let cnt = |c: u32| -> crate::Result<()> {
            if (1..=MAX_COPIES).contains(&c) {
                Ok(())
            } else {
                Err(crate::TreeError::invalid(
                    path,
                    format!("copy count must be in 1..={MAX_COPIES}, got {c}"),
                ))
            }
        };
        match *self {
            SimilarParams::Translate1D {
                count,
                distance,
                dir,
            } => {
                cnt(count)?;
                fin("distance", distance)?;
                dirv("dir", dir)
            }
            SimilarParams::Translate2D {
                count,
                d1,
                d2,
                dir1,
                dir2,
                sag,
            } => {
                cnt(count)?;
                fin("d1", d1)?;
                fin("d2", d2)?;
                fin("sag[0]", sag[0])?;
                fin("sag[1]", sag[1])?;
                dirv("dir1", dir1)?;
                dirv("dir2", dir2)
            }
            SimilarParams::Reflect { offset, normal } => {
                fin("offset", offset)?;
                dirv("normal", normal)
            }
        }
    }
}

/// Largest copy count a translation may carry.
pub const MAX_COPIES: u32 = 10_000;
/// Direction vectors shorter than this are "zero".
pub const MIN_DIR_NORM: f64 = 1e-12;

pub(crate) fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// A component shape. Cuboid (8) and cylinder (7) are geom's parameter forms
/// (DESIGN.md); irregular shapes (towers) are an occupancy grid in a placed box.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Cuboid(Cuboid),
    Cylinder(Cylinder),
    Irregular(Irregular),
}

impl From<Cuboid> for Shape {
    fn from(c: Cuboid) -> Shape {
        Shape::Cuboid(c)
    }
}
impl From<Cylinder> for Shape {
    fn from(c: Cylinder) -> Shape {
        Shape::Cylinder(c)
    }
}
impl From<Irregular> for Shape {
    fn from(c: Irregular) -> Shape {
        Shape::Irregular(c)
    }
}

impl Shape {
    /// The shape's kind.
    pub fn kind(&self) -> ComponentKind {
        match self {
            Shape::Cuboid(_) => ComponentKind::Cuboid,
            Shape::Cylinder(_) => ComponentKind::Cylinder,
            Shape::Irregular(_) => ComponentKind::Irregular,
        }
    }
    /// The two endpoints `(a, b)` that similar nodes move: the axis endpoints of a
    /// cuboid or cylinder, the placed min and max box corners of an irregular shape.
    pub fn endpoints(&self) -> ([f64; 3], [f64; 3]) {
        match self {
            Shape::Cuboid(c) => (c.a, c.b),
            Shape::Cylinder(c) => (c.a, c.b),
            Shape::Irregular(g) => (g.placement.apply(g.bbox.min), g.placement.apply(g.bbox.max)),
        }
    }
}

/// An irregular shape (a tower): an occupancy grid over an axis-aligned box, with an
/// optional mesh, placed by an affine map.
///
/// * `bbox` — the grid's box in the *grid frame* (6 numbers: min, max corner).
/// * `resolution` — `[nx, ny, nz]` cells (64³ in the paper), each ≥ 1.
/// * `occupancy` — `nx·ny·nz` values in `[0, 1]` (1 = inside), **x fastest**: cell
///   `(i, j, k)` is `occupancy[i + nx·(j + ny·k)]`, i.e. a C-order numpy array of
///   shape `(nz, ny, nx)`. Cell `(i, j, k)` covers
///   `min + ([i, i+1], [j, j+1], [k, k+1]) · extent / resolution`.
/// * `mesh` — an optional surface (e.g. from marching cubes), vertices in the grid
///   frame.
/// * `placement` — maps the grid frame into the frame the shape lives in (the
///   bridge-local frame in a tree, the world for [`crate::Component::world`]). It is
///   the identity for shapes read from JSON without a `"placement"`; similar copies
///   (reflections, translate-2D shears) and the world map compose into it. Apply it
///   to `mesh` ([`Irregular::placed_mesh`]) or use it as a glTF node matrix.
///
/// `occupancy` and `mesh` are shared (`Arc`) so copies are cheap.
#[derive(Debug, Clone, PartialEq)]
pub struct Irregular {
    pub bbox: Aabb,
    pub resolution: [usize; 3],
    pub occupancy: Arc<[f32]>,
    pub mesh: Option<Arc<TriMesh>>,
    pub placement: Affine,
}

impl Irregular {
    /// An unplaced (identity) irregular shape without a mesh.
    pub fn new(bbox: Aabb, resolution: [usize; 3], occupancy: Vec<f32>) -> Irregular {
        Irregular {
            bbox,
            resolution,
            occupancy: occupancy.into(),
            mesh: None,
            placement: Affine::IDENTITY,
        }
    }
    /// The 8 box corners in the shape's frame (placement applied), index bit `k` of the
    /// corner number picks max (1) or min (0) along axis `k`.
    pub fn corners(&self) -> [[f64; 3]; 8] {
        let mut out = [[0.0; 3]; 8];
        for (n, o) in out.iter_mut().enumerate() {
            let mut p = [0.0; 3];
            for (k, pk) in p.iter_mut().enumerate() {
                *pk = if n >> k & 1 == 1 {
                    self.bbox.max[k]
                } else {
                    self.bbox.min[k]
                };
            }
            *o = self.placement.apply(p);
        }
        out
    }
    /// The mesh with the placement applied; faces are flipped when the placement
    /// mirrors (negative determinant) so they stay outward.
    pub fn placed_mesh(&self) -> Option<TriMesh> {
        let m = self.mesh.as_ref()?;
        let flip = self.placement.determinant() < 0.0;
        Some(TriMesh {
            vertices: m
                .vertices
                .iter()
                .map(|&v| self.placement.apply(v))
                .collect(),
            faces: m
                .faces
                .iter()
                .map(|f| if flip { [f[0], f[2], f[1]] } else { *f })
                .collect(),
        })
    }
}

/// An affine map `x ↦ L·x + t`; `linear` is row-major (`linear[r][c]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    pub linear: [[f64; 3]; 3],
    pub translation: [f64; 3],
}

impl Default for Affine {
    fn default() -> Self {
        Affine::IDENTITY
    }
}

impl Affine {
    /// The identity.
    pub const IDENTITY: Affine = Affine {
        linear: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };
    /// A pure translation.
    pub fn translation(t: [f64; 3]) -> Affine {
        Affine {
            translation: t,
            ..Affine::IDENTITY
        }
    }
    /// `L·p + t`.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let mut out = self.translation;
        for (r, o) in out.iter_mut().enumerate() {
            *o += self.linear[r][0] * p[0] + self.linear[r][1] * p[1] + self.linear[r][2] * p[2];
        }
        out
    }
    /// `L·v` (no translation).
    pub fn apply_vector(&self, v: [f64; 3]) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (r, o) in out.iter_mut().enumerate() {
            *o = self.linear[r][0] * v[0] + self.linear[r][1] * v[1] + self.linear[r][2] * v[2];
        }
        out
    }
    /// `self ∘ inner`: first `inner`, then `self`.
    pub fn compose(&self, inner: &Affine) -> Affine {
        let mut linear = [[0.0; 3]; 3];
        for (r, row) in linear.iter_mut().enumerate() {
            for (c, x) in row.iter_mut().enumerate() {
                *x = (0..3).map(|k| self.linear[r][k] * inner.linear[k][c]).sum();
            }
        }
        Affine {
            linear,
            translation: self.apply(inner.translation),
        }
    }
    /// `det L`.
    pub fn determinant(&self) -> f64 {
        let m = &self.linear;
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }
    /// The row-major 4×4 homogeneous matrix.
    pub fn to_matrix4(&self) -> [[f64; 4]; 4] {
        let l = &self.linear;
        let t = &self.translation;
        [
            [l[0][0], l[0][1], l[0][2], t[0]],
            [l[1][0], l[1][1], l[1][2], t[1]],
            [l[2][0], l[2][1], l[2][2], t[2]],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }
}
