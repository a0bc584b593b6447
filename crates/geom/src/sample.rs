//! Seeded, area-weighted surface sampling of triangle meshes.
//!
//! Deterministic: the samples depend only on the mesh, `n` and `seed` (not on the
//! number of threads) — sample `i` belongs to chunk `i / CHUNK`, whose generator is
//! seeded from `(seed, chunk)`.

use crate::{GeomError, Result, TriMesh};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

const CHUNK: usize = 1 << 16;

/// `n` points uniformly distributed over the surface of `mesh` (area-weighted
/// triangle choice, uniform barycentric position), f64 metres.
pub fn sample_surface(mesh: &TriMesh, n: usize, seed: u64) -> Result<Vec<[f64; 3]>> {
    mesh.validate()?;
    let mut cdf = Vec::with_capacity(mesh.faces.len());
    let mut acc = 0.0;
    for f in &mesh.faces {
        acc += mesh.triangle_area(f);
        cdf.push(acc);
    }
    if acc.is_nan() || acc <= 0.0 {
        return Err(GeomError::Invalid(
            "cannot sample a mesh with zero surface area".into(),
        ));
    }
    let total = acc;
    let mut out = vec![[0.0; 3]; n];
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(ci, chunk)| {
            let mut rng =
                ChaCha8Rng::seed_from_u64(seed ^ (ci as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            rng.set_stream(ci as u64);
            for slot in chunk.iter_mut() {
                let t = rng.random::<f64>() * total;
                let k = cdf.partition_point(|&c| c <= t).min(cdf.len() - 1);
                let f = mesh.faces[k];
                let (a, b, c) = (
                    mesh.vertices[f[0] as usize],
                    mesh.vertices[f[1] as usize],
                    mesh.vertices[f[2] as usize],
                );
                let r1: f64 = rng.random::<f64>().sqrt();
                let r2: f64 = rng.random();
                let (wa, wb, wc) = (1.0 - r1, r1 * (1.0 - r2), r1 * r2);
                *slot = [0, 1, 2].map(|i| wa * a[i] + wb * b[i] + wc * c[i]);
            }
        });
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Cuboid;

    #[test]
    fn samples_lie_on_the_surface_and_are_area_weighted() {
        let c = Cuboid {
            a: [0.0, 0.0, 0.0],
            b: [10.0, 0.0, 0.0],
            w: 1.0,
            h: 1.0,
        };
        let m = c.to_mesh().expect("mesh");
        let pts = sample_surface(&m, 200_000, 7).expect("sample");
        // End caps are 2 of 42 m² of area.
        let caps = pts
            .iter()
            .filter(|p| p[0] < 1e-9 || p[0] > 10.0 - 1e-9)
            .count() as f64
            / pts.len() as f64;
        assert!((caps - 2.0 / 42.0).abs() < 0.005, "{caps}");
        for p in &pts {
            let on_side = (p[1].abs() - 0.5).abs() < 1e-9 || (p[2].abs() - 0.5).abs() < 1e-9;
            assert!(on_side || p[0] < 1e-9 || p[0] > 10.0 - 1e-9);
        }
        assert_eq!(pts, sample_surface(&m, 200_000, 7).expect("again"));
        assert_ne!(pts[..10], sample_surface(&m, 10, 8).expect("other")[..]);
    }

    #[test]
    fn degenerate_mesh_is_an_error() {
        let m = TriMesh {
            vertices: vec![[0.0; 3]; 3],
            faces: vec![[0, 1, 2]],
        };
        assert!(sample_surface(&m, 10, 1).is_err());
    }
}
