//! The `.glb` writer: glTF 2.0 binary, one node per component, shared unit meshes.
//!
//! # Layout of the file
//!
//! * `scene 0` → one root node `"bridgerecon"` that converts the COLMAP world
//!   (z up, metres) to glTF's y up: rotation −90° about x (`(x, y, z) ↦ (x, z, −y)`),
//!   and translation `R · origin`. The child nodes hold positions relative to
//!   `origin` (the centre of the components' bounding box when
//!   [`GlbOptions::recenter`] is on), so f32 keeps millimetres even for
//!   UTM-sized coordinates; `origin` is stored exactly (f64) in the root's extras.
//! * one child node per component, in component order, named
//!   `"<family> <tree path>[#copies]"` ([`crate::node_name`]), with `extras`
//!   `{"kind", "family", "path", "copy"?, "parameters"}` (child `i` of the root is
//!   component `i`, the row of components.csv), `copy` the similar-copy indices
//!   (absent when the leaf has no similar node above it), `parameters` the DESIGN.md
//!   vector in world metres rounded to millimetres — cuboid
//!   `[ax, ay, az, bx, by, bz, w, h]`, cylinder `[ax, ay, az, bx, by, bz, r]`,
//!   irregular `{"bbox": {min, max}, "resolution", "placement"}`. Length and volume
//!   are in components.csv. [`NodeExtras::Compact`] leaves out
//!   `parameters` for very large models.
//! * cuboids and cylinders reference ONE unit geometry per kind (unit cuboid
//!   `[-½, ½]² × [0, 1]`, unit cylinder radius 1, `z ∈ [0, 1]`), placed by the node's
//!   TRS: rotation = the section frame `(u, v, d)` of
//!   [`bridgerecon_geom::primitives::section_frame`], scale `(w, h, L)` or
//!   `(r, r, L)`, translation `a − origin`. The geometry's accessors are shared by one
//!   glTF mesh per (kind, family), so every family has its own material.
//! * irregular components get their own mesh (their carried mesh, or marching cubes
//!   over the occupancy grid), baked into world coordinates relative to `origin`.
//! * one material per family (metallic 0, roughness 0.8, colour
//!   [`crate::family_color`]).

use crate::model::{check_component, irregular_mesh, node_name};
use crate::{ExportError, Result};
use bridgerecon_geom::primitives::section_frame;
use bridgerecon_tree::{Component, ComponentKind, Shape};
use gltf_json as json;
use json::validation::{Checked, USize64};
use json::Index;
use std::collections::BTreeMap;
use std::path::Path;

/// How much each component node's `extras` carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NodeExtras {
    /// `{"kind", "family", "path", "copy"?, "parameters"}` (the default); node `i`
    /// under the root is component `i`.
    #[default]
    Full,
    /// `{"kind", "family", "path", "copy"?}`: about 25 % smaller files for very
    /// large models. The parameters follow exactly from the node's TRS (see the
    /// module docs) and are in components.csv; node `i` is component `i`.
    Compact,
}

/// Options for [`glb_bytes`] / [`write_glb`].
#[derive(Debug, Clone, PartialEq)]
pub struct GlbOptions {
    /// What each component node's `extras` carries (default [`NodeExtras::Full`]).
    pub extras: NodeExtras,
    /// Sides of the unit cylinder (≥ 3; default 24).
    pub cylinder_segments: usize,
    /// Store positions relative to the components' bounding-box centre, with the
    /// centre in the root node (default true; see the module docs).
    pub recenter: bool,
    /// Text for `asset.generator`.
    pub generator: String,
}

impl Default for GlbOptions {
    fn default() -> Self {
        GlbOptions {
            extras: NodeExtras::Full,
            cylinder_segments: 24,
            recenter: true,
            generator: format!("bridgerecon-export {}", env!("CARGO_PKG_VERSION")),
        }
    }
}

struct Builder {
    root: json::Root,
    bin: Vec<u8>,
}

impl Builder {
    fn view(&mut self, bytes: &[u8], target: json::buffer::Target) -> Index<json::buffer::View> {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.root.push(json::buffer::View {
            buffer: Index::new(0),
            byte_length: USize64(bytes.len() as u64),
            byte_offset: Some(USize64(offset as u64)),
            byte_stride: None,
            name: None,
            target: Some(Checked::Valid(target)),
            extensions: None,
            extras: None,
        })
    }

    fn vec3(&mut self, data: &[[f32; 3]], with_bounds: bool) -> Index<json::Accessor> {
        let mut bytes = Vec::with_capacity(data.len() * 12);
        let mut min = [f32::INFINITY; 3];
        let mut max = [f32::NEG_INFINITY; 3];
        for p in data {
            for k in 0..3 {
                bytes.extend_from_slice(&p[k].to_le_bytes());
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        let view = self.view(&bytes, json::buffer::Target::ArrayBuffer);
        let (min, max) = if with_bounds {
            (Some(serde_json::json!(min)), Some(serde_json::json!(max)))
        } else {
            (None, None)
        };
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64(data.len() as u64),
            component_type: Checked::Valid(json::accessor::GenericComponentType(
                json::accessor::ComponentType::F32,
            )),
            extensions: None,
            extras: None,
            type_: Checked::Valid(json::accessor::Type::Vec3),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    fn indices(&mut self, faces: &[[u32; 3]]) -> Index<json::Accessor> {
        let mut bytes = Vec::with_capacity(faces.len() * 12);
        for f in faces {
            for i in f {
                bytes.extend_from_slice(&i.to_le_bytes());
            }
        }
        let view = self.view(&bytes, json::buffer::Target::ElementArrayBuffer);
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64(3 * faces.len() as u64),
            component_type: Checked::Valid(json::accessor::GenericComponentType(
                json::accessor::ComponentType::U32,
            )),
            extensions: None,
            extras: None,
            type_: Checked::Valid(json::accessor::Type::Scalar),
            min: None,
            max: None,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    fn mesh(
        &mut self,
        name: String,
        geometry: Geometry,
        material: Index<json::Material>,
    ) -> Index<json::Mesh> {
        let mut attributes = BTreeMap::new();
        attributes.insert(
            Checked::Valid(json::mesh::Semantic::Positions),
            geometry.positions,
        );
        if let Some(n) = geometry.normals {
            attributes.insert(Checked::Valid(json::mesh::Semantic::Normals), n);
        }
        self.root.push(json::Mesh {
            extensions: None,
            extras: None,
            name: Some(name),
            primitives: vec![json::mesh::Primitive {
                attributes,
                extensions: None,
                extras: None,
                indices: Some(geometry.indices),
                material: Some(material),
                mode: Checked::Valid(json::mesh::Mode::Triangles),
                targets: None,
            }],
            weights: None,
        })
    }
}

#[derive(Clone, Copy)]
struct Geometry {
    positions: Index<json::Accessor>,
    normals: Option<Index<json::Accessor>>,
    indices: Index<json::Accessor>,
}

/// Positions, normals, triangles.
type UnitMesh = (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<[u32; 3]>);

/// The unit cuboid `[-½, ½] × [-½, ½] × [0, 1]`: 24 vertices (flat normals), 12
/// outward triangles.
pub(crate) fn unit_cuboid() -> UnitMesh {
    let mut pos = Vec::with_capacity(24);
    let mut nor = Vec::with_capacity(24);
    let mut tri = Vec::with_capacity(12);
    for k in 0..3 {
        for s in [-1.0f32, 1.0] {
            let mut n = [0.0f32; 3];
            n[k] = s;
            let (mut t1, mut t2) = ((k + 1) % 3, (k + 2) % 3);
            if s < 0.0 {
                std::mem::swap(&mut t1, &mut t2);
            }
            let base = pos.len() as u32;
            for (a, b) in [(-0.5f32, -0.5f32), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)] {
                let mut p = [0.0f32; 3];
                p[k] = 0.5 * s;
                p[t1] = a;
                p[t2] = b;
                p[2] += 0.5;
                pos.push(p);
                nor.push(n);
            }
            tri.push([base, base + 1, base + 2]);
            tri.push([base, base + 2, base + 3]);
        }
    }
    (pos, nor, tri)
}

/// The unit cylinder: radius 1, `z ∈ [0, 1]`, `n` sides with smooth normals and flat
/// caps; outward triangles.
pub(crate) fn unit_cylinder(n: usize) -> UnitMesh {
    let n = n.max(3);
    let mut pos = Vec::with_capacity(4 * n + 2);
    let mut nor = Vec::with_capacity(4 * n + 2);
    let mut tri = Vec::with_capacity(4 * n);
    let ring: Vec<(f32, f32)> = (0..n)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / n as f64;
            (t.cos() as f32, t.sin() as f32)
        })
        .collect();
    // Side: vertex 2i at z = 0, 2i + 1 at z = 1.
    for &(c, s) in &ring {
        pos.push([c, s, 0.0]);
        nor.push([c, s, 0.0]);
        pos.push([c, s, 1.0]);
        nor.push([c, s, 0.0]);
    }
    for i in 0..n as u32 {
        let j = (i + 1) % n as u32;
        let (a0, b0, a1, b1) = (2 * i, 2 * i + 1, 2 * j, 2 * j + 1);
        tri.push([a0, a1, b1]);
        tri.push([a0, b1, b0]);
    }
    // Caps: centre then ring, per end.
    for (z, nz) in [(0.0f32, -1.0f32), (1.0, 1.0)] {
        let centre = pos.len() as u32;
        pos.push([0.0, 0.0, z]);
        nor.push([0.0, 0.0, nz]);
        for &(c, s) in &ring {
            pos.push([c, s, z]);
            nor.push([0.0, 0.0, nz]);
        }
        for i in 0..n as u32 {
            let (p, q) = (centre + 1 + i, centre + 1 + (i + 1) % n as u32);
            tri.push(if nz < 0.0 {
                [centre, q, p]
            } else {
                [centre, p, q]
            });
        }
    }
    (pos, nor, tri)
}

fn rotation_quaternion(u: [f64; 3], v: [f64; 3], d: [f64; 3]) -> [f32; 4] {
    let m = nalgebra::Matrix3::new(u[0], v[0], d[0], u[1], v[1], d[1], u[2], v[2], d[2]);
    let r = nalgebra::Rotation3::from_matrix_unchecked(m);
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&r);
    let c = q.coords; // (i, j, k, w)
    let n = c.norm();
    // 7 decimals: unit length to ~1e-7, and short JSON.
    let r = |x: f64| ((x / n) * 1e7).round() as f32 / 1e7;
    [r(c[0]), r(c[1]), r(c[2]), r(c[3])]
}

fn arr(v: nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Rounds to millimetres (extras only: keeps the JSON small; photogrammetric
/// reconstructions are accurate to centimetres at best, and the exact values are in
/// components.csv).
fn mm(v: f64) -> f64 {
    (v * 1e3).round() / 1e3
}

fn parameters(shape: &Shape) -> serde_json::Value {
    match shape {
        Shape::Cuboid(q) => serde_json::json!(q.to_vec8().map(mm)),
        Shape::Cylinder(y) => serde_json::json!(y.to_vec7().map(mm)),
        Shape::Irregular(g) => serde_json::json!({
            "bbox": {"min": g.bbox.min, "max": g.bbox.max},
            "resolution": g.resolution,
            "placement": g.placement.to_matrix4(),
        }),
    }
}

fn node_extras(c: &Component, level: NodeExtras) -> serde_json::Value {
    // The component id is the node's position among the root's children.
    let mut m = serde_json::Map::new();
    m.insert("kind".into(), c.kind.name().into());
    m.insert("family".into(), c.family.clone().into());
    m.insert("path".into(), c.path.clone().into());
    if !c.copy.is_empty() {
        m.insert("copy".into(), serde_json::json!(c.copy));
    }
    if level == NodeExtras::Full {
        m.insert("parameters".into(), parameters(&c.world));
    }
    serde_json::Value::Object(m)
}

fn raw(v: &serde_json::Value) -> json::extras::Extras {
    serde_json::value::to_raw_value(v).ok()
}

/// The bounding-box centre of the components' endpoints (world metres), `[0; 3]` for
/// no components.
fn centre(components: &[Component]) -> [f64; 3] {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for c in components {
        let (a, b) = c.world.endpoints();
        for k in 0..3 {
            lo[k] = lo[k].min(a[k]).min(b[k]);
            hi[k] = hi[k].max(a[k]).max(b[k]);
        }
    }
    if components.is_empty() {
        return [0.0; 3];
    }
    [
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.5 * (lo[2] + hi[2]),
    ]
}

/// The `.glb` bytes of `components` (their `world` shapes, metres). See the module
/// docs for the layout. Errors name the component (id, tree path) that cannot be
/// exported: zero-length axis, non-positive section, bad names or grids.
pub fn glb_bytes(components: &[Component], opts: &GlbOptions) -> Result<Vec<u8>> {
    for c in components {
        check_component(c)?;
    }
    let origin = if opts.recenter {
        centre(components)
    } else {
        [0.0; 3]
    };
    let mut b = Builder {
        root: json::Root {
            asset: json::Asset {
                generator: Some(opts.generator.clone()),
                ..Default::default()
            },
            ..Default::default()
        },
        bin: Vec::new(),
    };

    // Materials, one per family, in sorted order (deterministic).
    let mut materials: BTreeMap<&str, Index<json::Material>> = BTreeMap::new();
    let families: std::collections::BTreeSet<&str> =
        components.iter().map(|c| c.family.as_str()).collect();
    for fam in families {
        let [r, g, bl] = crate::model::family_color(fam);
        let m = b.root.push(json::Material {
            name: Some(fam.to_string()),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor([r, g, bl, 1.0]),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(0.8),
                ..Default::default()
            },
            ..Default::default()
        });
        materials.insert(fam, m);
    }

    let mut unit: BTreeMap<ComponentKind, Geometry> = BTreeMap::new();
    let mut meshes: BTreeMap<(ComponentKind, &str), Index<json::Mesh>> = BTreeMap::new();
    let mut children = Vec::with_capacity(components.len());
    for c in components {
        let material = materials[c.family.as_str()];
        let mut node = json::Node {
            name: Some(node_name(c)),
            extras: raw(&node_extras(c, opts.extras)),
            ..Default::default()
        };
        match &c.world {
            Shape::Cuboid(_) | Shape::Cylinder(_) => {
                let (a, bb, scale) = match &c.world {
                    Shape::Cuboid(q) => (q.a, q.b, [q.w, q.h, q.length()]),
                    Shape::Cylinder(y) => (y.a, y.b, [y.r, y.r, y.length()]),
                    Shape::Irregular(_) => unreachable_shape(c)?,
                };
                let kind = c.world.kind();
                let [u, v, d] = section_frame(a, bb)
                    .ok_or_else(|| ExportError::component(c, "zero-length axis"))?;
                let geometry = match unit.get(&kind) {
                    Some(g) => *g,
                    None => {
                        let (p, n, t) = if kind == ComponentKind::Cuboid {
                            unit_cuboid()
                        } else {
                            unit_cylinder(opts.cylinder_segments)
                        };
                        let g = Geometry {
                            positions: b.vec3(&p, true),
                            normals: Some(b.vec3(&n, false)),
                            indices: b.indices(&t),
                        };
                        unit.insert(kind, g);
                        g
                    }
                };
                let mesh = match meshes.get(&(kind, c.family.as_str())) {
                    Some(m) => *m,
                    None => {
                        let m = b.mesh(format!("{}:{}", kind.name(), c.family), geometry, material);
                        meshes.insert((kind, c.family.as_str()), m);
                        m
                    }
                };
                node.mesh = Some(mesh);
                node.rotation = Some(json::scene::UnitQuaternion(rotation_quaternion(
                    arr(u),
                    arr(v),
                    arr(d),
                )));
                node.scale = Some([scale[0] as f32, scale[1] as f32, scale[2] as f32]);
                node.translation = Some([
                    (a[0] - origin[0]) as f32,
                    (a[1] - origin[1]) as f32,
                    (a[2] - origin[2]) as f32,
                ]);
            }
            Shape::Irregular(g) => {
                let m = irregular_mesh(c, g)?;
                if !m.faces.is_empty() {
                    let p: Vec<[f32; 3]> = m
                        .vertices
                        .iter()
                        .map(|v| {
                            [
                                (v[0] - origin[0]) as f32,
                                (v[1] - origin[1]) as f32,
                                (v[2] - origin[2]) as f32,
                            ]
                        })
                        .collect();
                    let geometry = Geometry {
                        positions: b.vec3(&p, true),
                        normals: None,
                        indices: b.indices(&m.faces),
                    };
                    node.mesh =
                        Some(b.mesh(format!("irregular:{}", node_name(c)), geometry, material));
                }
            }
        }
        children.push(b.root.push(node));
    }

    // z-up → y-up: −90° about x.
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let root_node = b.root.push(json::Node {
        name: Some("bridgerecon".to_string()),
        children: if children.is_empty() {
            None
        } else {
            Some(children)
        },
        rotation: Some(json::scene::UnitQuaternion([-h as f32, 0.0, 0.0, h as f32])),
        translation: Some([origin[0] as f32, origin[2] as f32, (-origin[1]) as f32]),
        extras: raw(&serde_json::json!({
            "frame": "COLMAP world, z up, metres; this node rotates it to glTF y up",
            "origin": origin,
            "components": components.len(),
        })),
        ..Default::default()
    });
    let scene = b.root.push(json::Scene {
        extensions: None,
        extras: None,
        name: Some("bridge".to_string()),
        nodes: vec![root_node],
    });
    b.root.scene = Some(scene);
    while b.bin.len() % 4 != 0 {
        b.bin.push(0);
    }
    if !b.bin.is_empty() {
        b.root.push(json::Buffer {
            byte_length: USize64(b.bin.len() as u64),
            name: None,
            uri: None,
            extensions: None,
            extras: None,
        });
    }
    let mut js = b
        .root
        .to_vec()
        .map_err(|e| ExportError::TooLarge(format!("glTF JSON did not serialise: {e}")))?;
    while js.len() % 4 != 0 {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + if b.bin.is_empty() { 0 } else { 8 + b.bin.len() };
    let total32 = u32::try_from(total)
        .map_err(|_| ExportError::TooLarge(format!("{total} bytes exceed the 4 GiB of a .glb")))?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    if !b.bin.is_empty() {
        out.extend_from_slice(&(b.bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&b.bin);
    }
    Ok(out)
}

fn unreachable_shape<T>(c: &Component) -> Result<T> {
    Err(ExportError::component(
        c,
        "internal: irregular shape in the primitive branch",
    ))
}

/// Writes [`glb_bytes`] to `path` (temporary file in the same folder, then rename);
/// returns the bytes written. Nothing is written when the components are invalid.
pub fn write_glb(path: &Path, components: &[Component], opts: &GlbOptions) -> Result<u64> {
    let bytes = glb_bytes(components, opts)?;
    crate::atomic::write_atomic(path, |w| w.write_all(&bytes))?;
    Ok(bytes.len() as u64)
}
