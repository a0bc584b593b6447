//! Shared synthetic-cloud helpers for the roi tests.
#![allow(dead_code)]

use bridgerecon_roi::Obb7;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Box-local metres (unscaled, centred) to world.
pub fn local_m_to_world(b: &Obb7, l: [f64; 3]) -> [f64; 3] {
    b.to_world(&[l[0] / b.dz, l[1] / b.dz, l[2] / b.dz])
}

/// `n` points uniform in the volume of `b`.
pub fn box_volume(b: &Obb7, n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            let l = [
                (r.random::<f64>() - 0.5) * b.dx,
                (r.random::<f64>() - 0.5) * b.dy,
                (r.random::<f64>() - 0.5) * b.dz,
            ];
            local_m_to_world(b, l)
        })
        .collect()
}

/// `n` points uniform on the surface of `b` (area-weighted faces), plus isotropic
/// Gaussian noise of standard deviation `noise` metres.
pub fn box_surface(b: &Obb7, n: usize, noise: f64, seed: u64) -> Vec<[f64; 3]> {
    let mut r = rng(seed);
    let d = [b.dx, b.dy, b.dz];
    let areas = [d[1] * d[2], d[0] * d[2], d[0] * d[1]];
    let total: f64 = areas.iter().sum();
    let nd = Normal::new(0.0, noise.max(1e-300)).expect("normal");
    (0..n)
        .map(|_| {
            let mut t = r.random::<f64>() * total;
            let mut axis = 0;
            while axis < 2 && t >= areas[axis] {
                t -= areas[axis];
                axis += 1;
            }
            let mut l = [0.0; 3];
            for (k, lk) in l.iter_mut().enumerate() {
                *lk = if k == axis {
                    if r.random::<bool>() {
                        0.5 * d[k]
                    } else {
                        -0.5 * d[k]
                    }
                } else {
                    (r.random::<f64>() - 0.5) * d[k]
                };
                if noise > 0.0 {
                    *lk += nd.sample(&mut r);
                }
            }
            local_m_to_world(b, l)
        })
        .collect()
}

/// `n` points uniform in the axis-aligned box `[lo, hi]`.
pub fn uniform(lo: [f64; 3], hi: [f64; 3], n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            [
                lo[0] + r.random::<f64>() * (hi[0] - lo[0]),
                lo[1] + r.random::<f64>() * (hi[1] - lo[1]),
                lo[2] + r.random::<f64>() * (hi[2] - lo[2]),
            ]
        })
        .collect()
}

/// Angle difference modulo π (a box yawed by π is the same box), radians in [0, π/2].
pub fn yaw_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::PI);
    d.min(std::f64::consts::PI - d)
}
