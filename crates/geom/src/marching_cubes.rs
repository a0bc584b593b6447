//! Marching cubes over occupancy grids: a closed, welded, outward-oriented [`TriMesh`].
//!
//! # Grid layout
//!
//! `grid` holds `dims = [nx, ny, nz]` samples, **x fastest** (the layout of
//! `bridgerecon_tree::Irregular::occupancy`): the sample `(ix, iy, iz)` is
//! `grid[ix + nx * (iy + ny * iz)]`, i.e. a C-order numpy array of shape
//! `(nz, ny, nx)` indexed `occ[iz, iy, ix]`.
//! Samples sit at the **voxel centres** of `bbox` cut into `nx × ny × nz` voxels:
//! `p = bbox.min + (i + 0.5) · (bbox.max − bbox.min) / dims`, metres in the frame of
//! `bbox`.
//!
//! # Inside, outside, and closing at the box
//!
//! A sample is *inside* when `value >= iso` (occupancy 1 with `iso = 0.5`, or a
//! signed field positive inside with `iso = 0`). The grid is padded by one layer of
//! outside samples; a padding sample next to an inside sample mirrors it about `iso`,
//! so the surface crosses exactly at the box face there. The mesh is therefore always
//! closed, even where the shape touches the box.
//!
//! # Ambiguities, watertightness, orientation
//!
//! The case table is built (once) from the rule *"on every cube face, each inside
//! corner is cut off on its own"* — the face resolution depends only on the four
//! values of that face, so two cubes that share a face cut it identically and the
//! mesh has no cracks. Each cube's face segments chain into closed loops; a loop is
//! fanned from a vertex whose diagonals leave every cube face (or from an extra
//! centre vertex when no such vertex exists), so every mesh edge is shared by exactly
//! two triangles, once in each direction. Vertices on grid edges are welded (one
//! vertex per crossed grid edge). Triangles are counter-clockwise seen from outside
//! (normals point from inside to outside, the [`TriMesh`] convention).
//!
//! Crossing positions are linear interpolation along the edge, clamped to
//! `[1e-3, 1 − 1e-3]` of the edge so that no two vertices coincide when a sample
//! equals `iso` exactly.

use crate::{Aabb, GeomError, Result, TriMesh};
use std::collections::HashMap;
use std::sync::OnceLock;

/// Corner `c` of a cube is offset `(c & 1, (c >> 1) & 1, (c >> 2) & 1)`.
const fn corner_offset(c: usize) -> [usize; 3] {
    [c & 1, (c >> 1) & 1, (c >> 2) & 1]
}

/// The six faces, corners listed counter-clockwise about the outward normal.
const FACES: [[usize; 4]; 6] = [
    [0, 4, 6, 2], // x = 0
    [1, 3, 7, 5], // x = 1
    [0, 1, 5, 4], // y = 0
    [2, 6, 7, 3], // y = 1
    [0, 2, 3, 1], // z = 0
    [4, 5, 7, 6], // z = 1
];

/// The twelve edges as `(lower corner, axis)`; the upper corner is `lower | 1 << axis`.
const EDGES: [(usize, usize); 12] = [
    (0, 0),
    (2, 0),
    (4, 0),
    (6, 0),
    (0, 1),
    (1, 1),
    (4, 1),
    (5, 1),
    (0, 2),
    (1, 2),
    (2, 2),
    (3, 2),
];

fn edge_of(c0: usize, c1: usize) -> usize {
    let lo = c0.min(c1);
    let axis = (c0 ^ c1).trailing_zeros() as usize;
    EDGES
        .iter()
        .position(|&e| e == (lo, axis))
        .unwrap_or_default()
}

/// One polygon of a cube case: edge indices in loop order, and how to fan it.
#[derive(Debug, Clone)]
struct Loop {
    edges: Vec<u8>,
    /// `Some(k)`: fan from `edges[k]`; `None`: fan from an added centre vertex.
    root: Option<usize>,
}

fn faces_of_edge(e: usize) -> [usize; 2] {
    let (lo, axis) = EDGES[e];
    let hi = lo | (1 << axis);
    let mut out = [0usize; 2];
    let mut n = 0;
    for (f, face) in FACES.iter().enumerate() {
        if face.contains(&lo) && face.contains(&hi) && n < 2 {
            out[n] = f;
            n += 1;
        }
    }
    out
}

fn share_face(a: usize, b: usize) -> bool {
    let fa = faces_of_edge(a);
    let fb = faces_of_edge(b);
    fa.iter().any(|f| fb.contains(f))
}

fn build_case(config: usize) -> Vec<Loop> {
    let inside = |c: usize| config >> c & 1 == 1;
    // next[e] = the edge the surface loop goes to after edge e.
    let mut next = [usize::MAX; 12];
    for face in FACES {
        // Crossings in counter-clockwise order, flagged true for out -> in.
        let mut xs: Vec<(usize, bool)> = Vec::with_capacity(4);
        for i in 0..4 {
            let (c0, c1) = (face[i], face[(i + 1) % 4]);
            if inside(c0) != inside(c1) {
                xs.push((edge_of(c0, c1), inside(c1)));
            }
        }
        let m = xs.len();
        for k in 0..m {
            if xs[k].1 {
                next[xs[k].0] = xs[(k + 1) % m].0;
            }
        }
    }
    let mut seen = [false; 12];
    let mut loops = Vec::new();
    for start in 0..12 {
        if next[start] == usize::MAX || seen[start] {
            continue;
        }
        let mut edges = Vec::new();
        let mut e = start;
        while !seen[e] {
            seen[e] = true;
            edges.push(e as u8);
            e = next[e];
        }
        let n = edges.len();
        let root = (0..n).find(|&r| {
            (2..n - 1).all(|j| !share_face(edges[r] as usize, edges[(r + j) % n] as usize))
        });
        loops.push(Loop { edges, root });
    }
    loops
}

fn cases() -> &'static [Vec<Loop>] {
    static CASES: OnceLock<Vec<Vec<Loop>>> = OnceLock::new();
    CASES.get_or_init(|| (0..256).map(build_case).collect())
}

/// Marching cubes over an occupancy (or signed) grid; see the [module docs](self) for
/// the index order, sample positions and the inside rule (`value >= iso`).
///
/// * `grid`: `nx·ny·nz` values, x fastest: `grid[ix + nx * (iy + ny * iz)]`.
/// * `dims`: `[nx, ny, nz]`, each ≥ 1.
/// * `bbox`: the box the voxels tile (metres, any frame; the mesh is in that frame).
/// * `iso`: the threshold.
///
/// Returns a closed, welded mesh with outward counter-clockwise faces; an all-outside
/// grid gives an empty mesh. Errors on a length mismatch, a zero dimension, a
/// non-finite or inverted box, a non-finite `iso`, or a NaN sample.
pub fn marching_cubes(grid: &[f32], dims: [usize; 3], bbox: &Aabb, iso: f32) -> Result<TriMesh> {
    let [nx, ny, nz] = dims;
    let n = nx
        .checked_mul(ny)
        .and_then(|v| v.checked_mul(nz))
        .ok_or_else(|| GeomError::Invalid(format!("grid dims {dims:?} overflow")))?;
    if n == 0 {
        return Err(GeomError::Invalid(format!(
            "marching cubes: grid dims {dims:?} have a zero dimension"
        )));
    }
    if grid.len() != n {
        return Err(GeomError::Invalid(format!(
            "marching cubes: grid has {} values, dims {dims:?} need {n}",
            grid.len()
        )));
    }
    if !iso.is_finite() {
        return Err(GeomError::Invalid(format!(
            "marching cubes: iso {iso} is not finite"
        )));
    }
    let ext = bbox.extent();
    if !(0..3).all(|k| bbox.min[k].is_finite() && bbox.max[k].is_finite() && ext[k] > 0.0) {
        return Err(GeomError::Invalid(format!(
            "marching cubes: box {bbox:?} must be finite with max > min on every axis"
        )));
    }
    if let Some(i) = grid.iter().position(|v| v.is_nan()) {
        return Err(GeomError::Invalid(format!(
            "marching cubes: grid value {i} is NaN"
        )));
    }
    let h = [ext[0] / nx as f64, ext[1] / ny as f64, ext[2] / nz as f64];
    let isod = f64::from(iso);
    let dimsi = [nx as isize, ny as isize, nz as isize];
    // Padded value at integer sample coordinates in [-1, n].
    let value = |p: [isize; 3]| -> f64 {
        let mut outside = 0;
        let mut q = [0usize; 3];
        for k in 0..3 {
            if p[k] < 0 || p[k] >= dimsi[k] {
                outside += 1;
            }
            q[k] = p[k].clamp(0, dimsi[k] - 1) as usize;
        }
        let v = f64::from(grid[q[0] + nx * (q[1] + ny * q[2])]);
        match outside {
            0 => v,
            1 if v >= isod => isod - (v - isod).max(1e-6),
            1 => v,
            _ => isod - 1.0,
        }
    };
    let pos = |p: [isize; 3], k: usize| bbox.min[k] + (p[k] as f64 + 0.5) * h[k];

    let cases = cases();
    let mut mesh = TriMesh::default();
    let mut welded: HashMap<(isize, isize, isize, usize), u32> = HashMap::new();
    // Cube (cx, cy, cz) has its lower corner at sample (cx, cy, cz), cx in -1..nx.
    let mut vals = [0f64; 8];
    for cx in -1..dimsi[0] {
        for cy in -1..dimsi[1] {
            for cz in -1..dimsi[2] {
                let mut config = 0usize;
                for (c, val) in vals.iter_mut().enumerate() {
                    let o = corner_offset(c);
                    *val = value([cx + o[0] as isize, cy + o[1] as isize, cz + o[2] as isize]);
                    if *val >= isod {
                        config |= 1 << c;
                    }
                }
                if config == 0 || config == 255 {
                    continue;
                }
                for lp in &cases[config] {
                    let mut ids: Vec<u32> = Vec::with_capacity(lp.edges.len());
                    for &e in &lp.edges {
                        let (lo, axis) = EDGES[e as usize];
                        let o = corner_offset(lo);
                        let p0 = [cx + o[0] as isize, cy + o[1] as isize, cz + o[2] as isize];
                        let key = (p0[0], p0[1], p0[2], axis);
                        let id = match welded.get(&key) {
                            Some(&id) => id,
                            None => {
                                let v0 = vals[lo];
                                let v1 = vals[lo | (1 << axis)];
                                let t = ((isod - v0) / (v1 - v0)).clamp(1e-3, 1.0 - 1e-3);
                                let mut v = [pos(p0, 0), pos(p0, 1), pos(p0, 2)];
                                v[axis] += t * h[axis];
                                let id = mesh.vertices.len() as u32;
                                mesh.vertices.push(v);
                                welded.insert(key, id);
                                id
                            }
                        };
                        ids.push(id);
                    }
                    let m = ids.len();
                    match lp.root {
                        Some(r) => {
                            for j in 1..m - 1 {
                                mesh.faces
                                    .push([ids[r], ids[(r + j) % m], ids[(r + j + 1) % m]]);
                            }
                        }
                        None => {
                            let mut c = [0.0; 3];
                            for &id in &ids {
                                let v = mesh.vertices[id as usize];
                                for k in 0..3 {
                                    c[k] += v[k] / m as f64;
                                }
                            }
                            let ci = mesh.vertices.len() as u32;
                            mesh.vertices.push(c);
                            for j in 0..m {
                                mesh.faces.push([ci, ids[j], ids[(j + 1) % m]]);
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::HashMap;

    /// Every directed edge once and its reverse once: closed, oriented, manifold edges.
    fn check_closed_oriented(m: &TriMesh) -> std::result::Result<(), String> {
        let mut directed: HashMap<(u32, u32), usize> = HashMap::new();
        for f in &m.faces {
            if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
                return Err(format!("degenerate face {f:?}"));
            }
            for k in 0..3 {
                *directed.entry((f[k], f[(k + 1) % 3])).or_default() += 1;
            }
        }
        for (&(a, b), &n) in &directed {
            if n != 1 {
                return Err(format!("directed edge {a}->{b} used {n} times"));
            }
            if directed.get(&(b, a)) != Some(&1) {
                return Err(format!("edge {a}->{b} has no twin"));
            }
        }
        Ok(())
    }

    fn signed_volume(m: &TriMesh) -> f64 {
        m.faces
            .iter()
            .map(|f| {
                let a = m.vertices[f[0] as usize];
                let b = m.vertices[f[1] as usize];
                let c = m.vertices[f[2] as usize];
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum()
    }

    fn euler(m: &TriMesh) -> i64 {
        let mut edges = std::collections::HashSet::new();
        for f in &m.faces {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                edges.insert((a.min(b), a.max(b)));
            }
        }
        m.vertices.len() as i64 - edges.len() as i64 + m.faces.len() as i64
    }

    fn sphere_grid(n: usize, r: f64, binary: bool) -> (Vec<f32>, Aabb) {
        let bbox = Aabb {
            min: [-1.0, -1.2, 0.5],
            max: [1.0, 0.8, 2.5],
        };
        let c = bbox.center();
        let h = 2.0 / n as f64;
        let mut g = Vec::with_capacity(n * n * n);
        for iz in 0..n {
            for iy in 0..n {
                for ix in 0..n {
                    let p = [
                        bbox.min[0] + (ix as f64 + 0.5) * h,
                        bbox.min[1] + (iy as f64 + 0.5) * h,
                        bbox.min[2] + (iz as f64 + 0.5) * h,
                    ];
                    let d = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2))
                        .sqrt();
                    g.push(if binary {
                        f32::from(d < r)
                    } else {
                        (r - d) as f32
                    });
                }
            }
        }
        (g, bbox)
    }

    #[test]
    fn smooth_sphere_area_and_volume_near_analytic() {
        let r = 0.8;
        let (g, bbox) = sphere_grid(48, r, false);
        let m = marching_cubes(&g, [48, 48, 48], &bbox, 0.0).expect("mc");
        m.validate().expect("valid");
        check_closed_oriented(&m).expect("closed");
        assert_eq!(euler(&m), 2);
        let vol = signed_volume(&m);
        let vol_ref = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let area_ref = 4.0 * std::f64::consts::PI * r * r;
        assert!((vol - vol_ref).abs() / vol_ref < 0.01, "{vol} vs {vol_ref}");
        let area = m.surface_area();
        assert!(
            (area - area_ref).abs() / area_ref < 0.01,
            "{area} vs {area_ref}"
        );
        // Every vertex lies close to the sphere.
        let c = bbox.center();
        for v in &m.vertices {
            let d = ((v[0] - c[0]).powi(2) + (v[1] - c[1]).powi(2) + (v[2] - c[2]).powi(2)).sqrt();
            assert!((d - r).abs() < 0.01, "vertex at radius {d}");
        }
    }

    #[test]
    fn binary_sphere_is_closed_and_near_analytic() {
        let r = 0.8;
        let (g, bbox) = sphere_grid(64, r, true);
        let m = marching_cubes(&g, [64, 64, 64], &bbox, 0.5).expect("mc");
        check_closed_oriented(&m).expect("closed");
        assert_eq!(euler(&m), 2);
        let vol = signed_volume(&m);
        let vol_ref = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((vol - vol_ref).abs() / vol_ref < 0.03, "{vol} vs {vol_ref}");
        let area = m.surface_area();
        let area_ref = 4.0 * std::f64::consts::PI * r * r;
        // The staircase surface of a binary grid overestimates area by a known
        // ~8.5 % (it does not shrink with resolution); smooth fields have no bias.
        assert!(
            area > area_ref && area < 1.12 * area_ref,
            "{area} vs {area_ref}"
        );
    }

    #[test]
    fn full_grid_closes_at_the_box() {
        let bbox = Aabb {
            min: [0.0, 0.0, 0.0],
            max: [2.0, 3.0, 4.0],
        };
        let g = vec![1.0f32; 2 * 3 * 4];
        let m = marching_cubes(&g, [2, 3, 4], &bbox, 0.5).expect("mc");
        check_closed_oriented(&m).expect("closed");
        let mb = m.aabb().expect("non-empty");
        for k in 0..3 {
            assert!((mb.min[k] - bbox.min[k]).abs() < 1e-9);
            assert!((mb.max[k] - bbox.max[k]).abs() < 1e-9);
        }
        // A box with its edges and corners chamfered by half a voxel.
        let vol = signed_volume(&m);
        assert!(vol > 0.8 * 24.0 && vol < 24.0, "{vol}");
    }

    #[test]
    fn single_voxel_is_an_octahedron() {
        let bbox = Aabb {
            min: [0.0; 3],
            max: [1.0; 3],
        };
        let m = marching_cubes(&[1.0], [1, 1, 1], &bbox, 0.5).expect("mc");
        check_closed_oriented(&m).expect("closed");
        assert_eq!(m.vertices.len(), 6);
        assert_eq!(m.faces.len(), 8);
        assert!((signed_volume(&m) - 1.0 / 6.0).abs() < 1e-9);
    }

    #[test]
    fn empty_grid_gives_empty_mesh_and_bad_input_errors() {
        let bbox = Aabb {
            min: [0.0; 3],
            max: [1.0; 3],
        };
        let m = marching_cubes(&[0.0; 8], [2, 2, 2], &bbox, 0.5).expect("mc");
        assert!(m.faces.is_empty() && m.vertices.is_empty());
        assert!(marching_cubes(&[0.0; 7], [2, 2, 2], &bbox, 0.5).is_err());
        assert!(marching_cubes(&[], [0, 2, 2], &bbox, 0.5).is_err());
        assert!(marching_cubes(&[f32::NAN], [1, 1, 1], &bbox, 0.5).is_err());
        assert!(marching_cubes(&[1.0], [1, 1, 1], &bbox, f32::NAN).is_err());
        let flat = Aabb {
            min: [0.0; 3],
            max: [1.0, 0.0, 1.0],
        };
        assert!(marching_cubes(&[1.0], [1, 1, 1], &flat, 0.5).is_err());
    }

    #[test]
    fn every_case_is_closed_on_its_own() {
        // Each of the 256 cube configurations, as a 2x2x2 grid, gives a closed mesh.
        let bbox = Aabb {
            min: [0.0; 3],
            max: [2.0; 3],
        };
        for config in 0..256usize {
            let mut g = vec![0.0f32; 8];
            for (c, v) in g.iter_mut().enumerate() {
                // Grid index c = ix + 2 (iy + 2 iz): the cube corner numbering.
                if config >> c & 1 == 1 {
                    *v = 1.0;
                }
            }
            let m = marching_cubes(&g, [2, 2, 2], &bbox, 0.5).expect("mc");
            check_closed_oriented(&m).unwrap_or_else(|e| panic!("config {config}: {e}"));
            if config != 0 {
                assert!(signed_volume(&m) > 0.0, "config {config}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn random_grids_are_closed_and_oriented(
            nx in 1usize..6, ny in 1usize..6, nz in 1usize..6,
            seed in any::<u64>(), smooth in any::<bool>(),
        ) {
            let mut s = seed | 1;
            let mut g = Vec::with_capacity(nx * ny * nz);
            for _ in 0..nx * ny * nz {
                s ^= s << 13; s ^= s >> 7; s ^= s << 17;
                let u = (s >> 40) as f32 / (1u64 << 24) as f32;
                g.push(if smooth { u } else { f32::from(u < 0.5) });
            }
            let bbox = Aabb { min: [-1.0, 2.0, 0.0], max: [3.0, 2.5, 1.0] };
            let m = marching_cubes(&g, [nx, ny, nz], &bbox, 0.5).expect("mc");
            m.validate().expect("valid");
            prop_assert!(check_closed_oriented(&m).is_ok(), "{:?}", check_closed_oriented(&m));
            if g.iter().any(|&v| v >= 0.5) {
                prop_assert!(signed_volume(&m) > 0.0);
            }
            // Vertices stay inside the box.
            for v in &m.vertices {
                for (k, x) in v.iter().enumerate() {
                    prop_assert!(*x >= bbox.min[k] - 1e-9 && *x <= bbox.max[k] + 1e-9);
                }
            }
        }
    }
}
